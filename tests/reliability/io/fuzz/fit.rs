//! Fit's data: CSV headers of keys, figures and sds with units, cells as typed, and the
//! options that go with them (`--free`, `--bounds` reaching μ's minimum, `--max-evaluations`).
//! Accepted data have a few rows, so that a fit through the binary stays short.

use super::tally::{cases, Defect, Tally};
use super::{check_short, finite_numbers, json_of, judge, key_text, value_text, CORRUPT, SEED};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use stickslip::fit::{self, data, Settings};
use stickslip::model::Design;
use stickslip_test_support::run::Output;

/// Input columns with a typical value in the header's unit.
const INPUTS: [(&str, f64); 9] = [
    ("amplitude", 100.0),
    ("amplitude_V", 100.0),
    ("phase", 1.57),
    ("phase_pi", 0.5),
    ("phase_deg", 90.0),
    ("frequency", 9306.0),
    ("frequency_kHz", 9.3),
    ("main_mass_g", 50.0),
    ("damping", 150.0),
];

/// Measured columns with a typical value, and their sd columns with one.
const MEASURED: [(&str, f64, &str, f64); 5] = [
    ("mean_velocity", 5e-5, "mean_velocity_sd", 2e-6),
    (
        "mean_velocity_mm_per_s",
        0.05,
        "mean_velocity_sd_mm_per_s",
        0.002,
    ),
    ("mean_power", 1e-6, "mean_power_sd", 5e-8),
    ("mean_power_mW", 1e-3, "mean_power_sd_mW", 5e-5),
    ("min_normal_force", 0.3, "min_normal_force_sd", 0.01),
];

/// Columns that are wrong.
const WRONG: [&str; 4] = [
    "speed",
    "amplitude_kg",
    "mean_velocity_sd_V",
    "mean_velocity_sd",
];

/// A header and its columns' typical values: 1–2 inputs, 1–2 figures with or without their
/// sds, and unless `clean` sometimes a wrong, repeated or mistyped column.
fn columns(rng: &mut ChaCha8Rng, clean: bool) -> Vec<(String, f64)> {
    let mut cols: Vec<(String, f64)> = Vec::new();
    for _ in 0..rng.random_range(1..=2) {
        let (name, v) = INPUTS[rng.random_range(0..INPUTS.len())];
        let key = |n: &str| n.split('_').next().unwrap_or(n).to_string();
        if !(clean && cols.iter().any(|(c, _)| key(c) == key(name))) {
            cols.push((name.into(), v));
        }
    }
    // Two figures need each its sd (their units differ).
    let figures = if rng.random_bool(0.8) { 1 } else { 2 };
    let with_sd = (clean && figures == 2) || rng.random_bool(0.6);
    for _ in 0..figures {
        let (name, v, sd, s) = MEASURED[rng.random_range(0..MEASURED.len())];
        cols.push((name.into(), v));
        if with_sd {
            cols.push((sd.into(), s));
        }
    }
    match if clean { 9 } else { rng.random_range(0..10) } {
        0 => cols.push((WRONG[rng.random_range(0..WRONG.len())].into(), 1.0)),
        1 => cols.push((key_text(rng), 1.0)),
        2 => cols.push(cols[0].clone()),
        _ => {}
    }
    cols
}

/// A cell: the typical value moved a little, and (unless `clean`) now and then wrong.
fn cell(rng: &mut ChaCha8Rng, typical: f64, clean: bool) -> String {
    match if clean { 39 } else { rng.random_range(0..12) } {
        0 => CORRUPT[rng.random_range(0..CORRUPT.len())].to_string(),
        1 => value_text(rng),
        2 => format!("{} V", typical),
        3 => "1,2".to_string(),
        4 => format!("\"{typical}\""),
        _ => format!("{}", typical * rng.random_range(0.6..1.6)),
    }
}

/// A CSV of 3–8 rows (0–8 unless `clean`), with a byte-order mark, CRLF or blank lines now and
/// then, and unless `clean` sometimes spoilt as a whole: a byte that is not UTF-8, or cut short.
fn csv(rng: &mut ChaCha8Rng, clean: bool) -> Vec<u8> {
    let cols = columns(rng, clean);
    let header: Vec<&str> = cols.iter().map(|(n, _)| n.as_str()).collect();
    let mut lines = vec![header.join(",")];
    for _ in 0..rng.random_range(if clean { 3 } else { 0 }..=8) {
        let cells: Vec<String> = cols.iter().map(|&(_, v)| cell(rng, v, clean)).collect();
        lines.push(cells.join(","));
    }
    let mut text = lines.join("\n") + "\n";
    match rng.random_range(0..12) {
        0 => text.insert(0, '\u{feff}'),
        1 => text = text.replace('\n', "\r\n"),
        2 => text = text.replace('\n', "\n\n"),
        _ => {}
    }
    let mut bytes = text.into_bytes();
    // Cut short anywhere, in the middle of a character too.
    if !clean && rng.random_range(0..12) == 0 {
        bytes.truncate(bytes.len() * rng.random_range(0..100) / 100);
    }
    if !clean && rng.random_range(0..8) == 0 && !bytes.is_empty() {
        let at = rng.random_range(0..bytes.len());
        bytes.insert(at, 0xff);
    }
    bytes
}

/// What `fit` is asked for besides the data.
struct Options {
    free: String,
    bounds: Vec<String>,
    max_evaluations: Option<u64>,
}

/// The options: right, or (unless `clean`) now and then wrong.
fn options(rng: &mut ChaCha8Rng, clean: bool) -> Options {
    let free = match rng.random_range(0..if clean { 7 } else { 10 }) {
        0..=3 => "friction_coefficient,damping",
        4 | 5 => "friction_coefficient",
        6 => "damping",
        7 => "amplitude",
        8 => "friction_coefficient,friction_coefficient",
        _ => ["population", "frictio", "seed", "friction_coefficient,"][rng.random_range(0..4)],
    };
    let mut bounds = Vec::new();
    // μ's bounds reach its minimum, where settling is slowest.
    let free_mu = free.contains("friction_coefficient");
    if rng.random_bool(0.5) && (free_mu || !clean) {
        let hi = ["1e-3", "1e-2", "0.1", "1.5", "2", "1e-4"]
            [rng.random_range(0..if clean { 4 } else { 6 })];
        bounds.push(format!("friction_coefficient=1e-4..{hi}"));
    }
    if rng.random_bool(0.2) && (free.contains("damping") || !clean) {
        let b = [
            "10..100",
            "100..1000",
            "50N*s/m..500N*s/m",
            "500..50",
            "0..1",
        ];
        bounds.push(format!(
            "damping={}",
            b[rng.random_range(0..if clean { 3 } else { 5 })]
        ));
    }
    let max_evaluations = rng
        .random_bool(0.15)
        .then(|| [100, 400, 1000, 1, 10][rng.random_range(0..if clean { 3 } else { 5 })]);
    Options {
        free: free.into(),
        bounds,
        max_evaluations,
    }
}

/// Whether `fit` should accept these data and options (Ok), or why it refuses: as the command
/// line reads them, on the Table 4 design.
fn expected(bytes: &[u8], name: &str, o: &Options) -> Result<(), String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "not UTF-8".to_string())?;
    let base = Design::table4();
    let d = data::read(text, name, &base)?;
    let keys: Vec<String> = o.free.split(',').map(String::from).collect();
    let free = fit::free_parameters(&keys, &o.bounds, &d)?;
    fit::check_counts(&d, &free)?;
    let least = Settings::least_evaluations(free.len(), d.rows.len());
    match o.max_evaluations {
        Some(n) if n < least => Err(format!("--max-evaluations {n} below {least}")),
        _ => Ok(()),
    }
}

/// Accepted data hold what they promise: each row's design in range and consistent, each
/// measurement finite, each sd above 0.
fn check_dataset(tally: &mut Tally, bytes: &[u8], input: &str) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let base = Design::table4();
    let Ok(d) = data::read(text, "d.csv", &base) else {
        return;
    };
    for i in 0..d.rows.len() {
        let design = d.design(&base, i);
        let inputs_ok = d
            .inputs
            .iter()
            .zip(&d.rows[i])
            .all(|(p, &v)| p.check(v).is_ok());
        tally.check(
            inputs_ok && design.check_consistency().is_ok(),
            Defect::Other,
            || format!("row {} out of range from {input:.300}", i + 1),
        );
    }
    for s in &d.measured {
        let sd_ok = s.sd.iter().flatten().all(|&x| x.is_finite() && x > 0.0);
        let ok = s.values.iter().all(|v| v.is_finite()) && sd_ok;
        tally.check(ok, Defect::Other, || {
            format!("{} not finite from {input:.300}", s.figure.key)
        });
    }
}

#[test]
fn fit_data_in_process() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ 6);
    let mut tally = Tally::new("fit CSVs (in process)");
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..cases(3000) {
        let clean = rng.random_bool(0.5);
        let bytes = csv(&mut rng, clean);
        let o = options(&mut rng, clean);
        let input = format!("{} --free {}", String::from_utf8_lossy(&bytes), o.free);
        match judge(&mut tally, &input, || expected(&bytes, "d.csv", &o)) {
            Some(Ok(())) => {
                check_dataset(&mut tally, &bytes, &input);
                tally.accepted(1);
                accepted += 1;
            }
            Some(Err(())) => refused += 1,
            None => {}
        }
    }
    tally.finish();
    assert!(
        accepted > cases(600) && refused > cases(600),
        "{accepted} accepted, {refused} refused"
    );
}

#[test]
fn fit_data_through_the_binary() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ 7);
    let mut tally = Tally::new("fit CSVs (binary fit)");
    let mut accepted = 0;
    for _ in 0..cases(60) {
        let dir = tempfile::tempdir().unwrap();
        let clean = rng.random_bool(0.5);
        let bytes = csv(&mut rng, clean);
        let o = options(&mut rng, clean);
        let stdin = rng.random_bool(0.2);
        let out_dir = rng.random_bool(0.5);
        let mut args = vec![
            "fit".to_string(),
            format!("--free={}", o.free),
            "--json".into(),
        ];
        args.push(if stdin { "--data=-" } else { "--data=d.csv" }.into());
        args.extend(o.bounds.iter().map(|b| format!("--bounds={b}")));
        args.extend(o.max_evaluations.map(|n| format!("--max-evaluations={n}")));
        if out_dir {
            args.push("--out=out".into());
        }
        if !stdin {
            std::fs::write(dir.path().join("d.csv"), &bytes).unwrap();
        }
        let input = format!("{} {args:?}", String::from_utf8_lossy(&bytes));
        tally.inputs(1);
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = tally.run(Some(dir.path()), &argv, stdin.then_some(&bytes[..]), &input);
        let want = expected(&bytes, "d.csv", &o);
        accepted += usize::from(want.is_ok());
        tally.accepted(usize::from(want.is_ok()));
        let inputs: &[&str] = if stdin { &[] } else { &["d.csv"] };
        let run = Run {
            dir: dir.path(),
            inputs,
            out_dir,
            input: &input,
        };
        check_run(&mut tally, &run, &out, want.is_ok());
    }
    tally.finish();
    assert!(
        accepted > cases(12) && accepted < cases(50),
        "{accepted} of {} accepted",
        cases(60)
    );
}

/// Where a fit ran and what it was given.
struct Run<'a> {
    dir: &'a std::path::Path,
    inputs: &'a [&'a str],
    out_dir: bool,
    input: &'a str,
}

/// A run of `fit`: refused (exit 2, nothing written) exactly when the input is; accepted,
/// either a converged fit of finite numbers (exit 0), one stopped at its budget (exit 1, its
/// files written and marked), or a failure (exit 1, nothing written).
fn check_run(tally: &mut Tally, run: &Run, out: &Output, accepted: bool) {
    let c = out.code();
    let right = if accepted {
        matches!(c, Some(0 | 1))
    } else {
        c == Some(2)
    };
    tally.check(right, Defect::WrongExit, || {
        format!("{c:?} for {:.400}: {}", run.input, out.stderr_text())
    });
    let budget = c == Some(1) && out.stderr_text().contains("(--max-evaluations)");
    if c != Some(0) && !budget {
        tally.nothing_written(run.dir, run.inputs, run.input);
        check_short(tally, &out.stderr_text(), run.input);
        return;
    }
    let report = json_of(&out.stdout_text());
    let finite = report
        .as_ref()
        .map_err(Clone::clone)
        .and_then(|v| finite_numbers(v, "report"));
    tally.check(finite.is_ok(), Defect::NonFinite, || {
        format!("{finite:?} for {:.300}", run.input)
    });
    // serde_json writes a NaN as null: the figures that are never undefined must be numbers.
    let numbers = report.as_ref().is_ok_and(|v| {
        let values = v["parameters"].as_object().into_iter().flatten();
        let mut all = values
            .map(|(_, p)| &p["value"])
            .chain([&v["chi2"], &v["rms"]]);
        all.all(|x| x.as_f64().is_some_and(f64::is_finite))
    });
    tally.check(numbers, Defect::NonFinite, || {
        format!("{report:?} for {:.300}", run.input)
    });
    let converged = report.map(|v| v["converged"].clone());
    tally.check(converged == Ok((!budget).into()), Defect::Other, || {
        format!(
            "converged {converged:?} with exit {c:?}: {:.300}",
            run.input
        )
    });
    if run.out_dir {
        check_files(tally, &run.dir.join("out"), run.input);
    }
}

/// `fit --out`'s files: all three, `fitted.toml` a preset, `residuals.csv` finite numbers.
fn check_files(tally: &mut Tally, out: &std::path::Path, input: &str) {
    let all = ["fitted.toml", "residuals.csv", "fit.svg"]
        .iter()
        .all(|f| out.join(f).exists());
    if !tally.check(all, Defect::Other, || {
        format!("files missing: {input:.300}")
    }) {
        return;
    }
    let preset = stickslip::model::preset::load(&out.join("fitted.toml"));
    tally.check(preset.is_ok(), Defect::Other, || {
        format!("fitted.toml: {preset:?} ({input:.300})")
    });
    let residuals = std::fs::read_to_string(out.join("residuals.csv")).unwrap_or_default();
    let finite = residuals
        .lines()
        .skip(1)
        .flat_map(|l| l.split(','))
        .all(|c| c.parse::<f64>().is_ok_and(f64::is_finite));
    tally.check(finite, Defect::NonFinite, || {
        format!("residuals.csv: {residuals:.300} ({input:.300})")
    });
}
