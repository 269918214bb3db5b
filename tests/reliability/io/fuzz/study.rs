//! Study strings: `--vary`, `--objective`, `--constraint`, `--select` and a preset's `[study]`
//! section. Accepted studies vary keys over parts of the verified region, so that their designs
//! settle; the optimizer runs its smallest population for at most one generation.

use super::tally::{cases, Defect, Tally};
use super::{
    anywhere_in_range, check_short, finite_numbers, json_of, judge, key_text, robot_and_drive,
    value_text, SEED,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use stickslip::figures::FIGURES;
use stickslip::model::{preset, Design};
use stickslip::study::{from_preset, Overrides, Study, StudyText, STATISTICS};
use stickslip_test_support::run::Output;

/// One of `items`.
fn pick<'a>(rng: &mut ChaCha8Rng, items: &[&'a str]) -> &'a str {
    items[rng.random_range(0..items.len())]
}

/// A robot or drive key.
fn design_key(rng: &mut ChaCha8Rng) -> &'static str {
    let keys: Vec<&str> = robot_and_drive().collect();
    keys[rng.random_range(0..keys.len())]
}

/// Bounds within a key's range, in order (equal by chance only).
fn bounds_in_range(rng: &mut ChaCha8Rng, key: &str) -> (f64, f64) {
    let (a, b) = (anywhere_in_range(rng, key), anywhere_in_range(rng, key));
    (a.min(b), a.max(b))
}

/// `KEY=LO..HI` as it might be typed: right, with units, or (unless `clean`) wrong in some way.
fn vary_text(rng: &mut ChaCha8Rng, clean: bool) -> String {
    let key = design_key(rng);
    match if clean { 0 } else { rng.random_range(0..8) } {
        0..=3 => {
            let (lo, hi) = bounds_in_range(rng, key);
            format!("{key}={lo:?}..{hi:?}")
        }
        4 => format!("{key}={}..{}", value_text(rng), value_text(rng)),
        5 => format!("{}=0.5..1", key_text(rng)),
        6 => pick(
            rng,
            &[
                "frequency=5kHz..20kHz",
                "phase=0.1pi..0.9pi",
                "main_mass=30g..70g",
                "frequency=20kHz..5kHz",
                "seed=1..2",
                "damping=50..50",
                "friction_coefficient=0..1",
                "friction_coefficient=1e-4..2e-4",
                "amplitude=20V..160mV",
                "vertical_amplitude=50..100",
            ],
        )
        .to_string(),
        _ => format!(
            "{key}{}",
            pick(rng, &["", "=", "=..", "=1..", "=..2", "=1...2", "=1..2..3"])
        ),
    }
}

/// A figure, or (unless `clean`) a statistic of one or a name that is neither.
fn measure_text(rng: &mut ChaCha8Rng, clean: bool) -> String {
    let figure = FIGURES[rng.random_range(0..FIGURES.len())].key;
    match if clean { 0 } else { rng.random_range(0..8) } {
        0..=3 => figure.to_string(),
        4 => format!("{figure}.{}", pick(rng, &STATISTICS)),
        5 => format!("{figure}.{}", pick(rng, &["p50", "", "mean.mean"])),
        6 => "separation_probability".to_string(),
        _ => key_text(rng),
    }
}

/// `max:FIGURE` or `min FIGURE` as it might be typed.
fn objective_text(rng: &mut ChaCha8Rng, clean: bool) -> String {
    let (sense, separator) = if clean {
        (pick(rng, &["max", "min"]), pick(rng, &[":", " "]))
    } else {
        let sense = pick(rng, &["max", "min", "MAX", "maximise", ""]);
        (sense, pick(rng, &[":", " ", "  ", "::", "="]))
    };
    format!("{sense}{separator}{}", measure_text(rng, clean))
}

/// `FIGURE>=NUMBER` as it might be typed: a plausible bound, or (unless `clean`) a unit, a
/// huge or a wrong one.
fn constraint_text(rng: &mut ChaCha8Rng, clean: bool) -> String {
    let op = if clean {
        pick(rng, &[">=", "<=", " >= ", " <= "])
    } else {
        pick(rng, &[">=", "<=", "=>", "<", "=", ""])
    };
    let bound = match if clean { 0 } else { rng.random_range(0..4) } {
        0 | 1 => format!(
            "{}",
            rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-9..3))
        ),
        2 => pick(
            rng,
            &[
                "0.1N", "88uW", "1mm/s", "5 mW", "2 kg", "1e305", "-1e305", "1e300", "nan",
            ],
        )
        .to_string(),
        _ => value_text(rng),
    };
    format!("{}{op}{bound}", measure_text(rng, clean))
}

/// A study string generator: its text, right only when `clean` is.
type Text = fn(&mut ChaCha8Rng, bool) -> String;

/// Up to `most` texts (none: the preset's list stays), each spoilt (unless `clean`) one time
/// in four.
fn texts(rng: &mut ChaCha8Rng, f: Text, most: usize, clean: bool) -> Vec<String> {
    let n = if rng.random_bool(0.4) {
        0
    } else {
        rng.random_range(1..=most)
    };
    (0..n)
        .map(|_| {
            let right = clean || rng.random_bool(0.75);
            f(rng, right)
        })
        .collect()
}

/// What the command line says about a study: each list empty or 1 to 4 long (3 for the
/// objectives when `clean`, the most a study takes).
fn overrides(rng: &mut ChaCha8Rng, clean: bool) -> Overrides {
    Overrides {
        vary: texts(rng, vary_text, 4, clean),
        objectives: texts(rng, objective_text, if clean { 3 } else { 4 }, clean),
        constraints: texts(rng, constraint_text, 3, clean),
        select: rng.random_bool(0.2).then(|| {
            let right = clean || rng.random_bool(0.75);
            objective_text(rng, right)
        }),
    }
}

/// A TOML string.
fn quoted(text: &str) -> String {
    serde_json::to_string(text).expect("a string serialises")
}

/// A `[study]` section: its entries right, or (unless `clean`) wrong in type, or unknown.
fn study_section(rng: &mut ChaCha8Rng, clean: bool) -> String {
    let mut lines = vec!["[study]".to_string()];
    if rng.random_bool(0.7) {
        let vars: Vec<String> = (0..rng.random_range(1..4))
            .map(|_| {
                let key = design_key(rng);
                let (lo, hi) = bounds_in_range(rng, key);
                match if clean { 0 } else { rng.random_range(0..5) } {
                    0..=2 => format!("{key} = [{lo:?}, {hi:?}]"),
                    3 => format!("{key} = [{}, {}]", value_text(rng), value_text(rng)),
                    _ => format!("{} = {}", quoted(&key_text(rng)), value_text(rng)),
                }
            })
            .collect();
        lines.push(format!("variables = {{ {} }}", vars.join(", ")));
    }
    let list = |rng: &mut ChaCha8Rng, f: Text, most: usize| {
        let items: Vec<String> = texts(rng, f, most, clean)
            .iter()
            .map(|t| quoted(t))
            .collect();
        format!("[{}]", items.join(", "))
    };
    if rng.random_bool(0.5) {
        lines.push(format!("objectives = {}", list(rng, objective_text, 3)));
    }
    if rng.random_bool(0.5) {
        lines.push(format!("constraints = {}", list(rng, constraint_text, 3)));
    }
    if rng.random_bool(0.2) {
        let v = pick(
            rng,
            &["true", "false", "\"yes\"", "1"][..if clean { 2 } else { 4 }],
        );
        lines.push(format!("allow_separation = {v}"));
    }
    if rng.random_bool(0.2) {
        lines.push(format!("select = {}", quoted(&objective_text(rng, clean))));
    }
    if !clean && rng.random_bool(0.2) {
        lines.push(format!("{} = {}", key_text(rng), value_text(rng)));
    }
    lines.join("\n") + "\n"
}

/// The Table 4 preset, with a `[study]` section sometimes.
fn preset_with_study(rng: &mut ChaCha8Rng, clean: bool) -> String {
    let mut text = preset::to_toml(&Design::table4(), "fuzz");
    if rng.random_bool(0.4) {
        text.push('\n');
        text.push_str(&study_section(rng, clean));
    }
    text
}

/// The study `optimize` should run for this preset and these options, or why it refuses: the
/// preset's study (or the default), the options in its place, no statistics without an
/// uncertainty.
fn expected_study(text: &str, o: &Overrides) -> Result<Study, String> {
    let base = preset::parse(text, "p.toml").map_err(|e| e.to_string())?;
    base.check_consistency()?;
    let from = from_preset(text, "p.toml", &base).map_err(|e| e.to_string())?;
    let study = o.apply(from.unwrap_or_else(|| Study::constrained(&base)))?;
    study.check_uncertainty(&base, None)?;
    Ok(study)
}

/// An accepted study keeps its promises: variables of design keys within their ranges, in
/// order, 1 to 3 objectives, finite bounds, and it reads back from its text unchanged (the text
/// is what a checkpoint and a run's record hold).
fn check_study(tally: &mut Tally, study: &Study, input: &str) {
    for v in &study.variables {
        let ok = v.spec.check(v.lo).is_ok() && v.spec.check(v.hi).is_ok() && v.lo < v.hi;
        tally.check(ok, Defect::Other, || {
            format!("{} over {}..{} from {input:.300}", v.spec.key, v.lo, v.hi)
        });
    }
    let counts = (1..=3).contains(&study.objectives.len());
    tally.check(counts, Defect::Other, || {
        format!("objectives of {input:.300}")
    });
    let finite = study.constraints.iter().all(|c| c.bound.is_finite());
    tally.check(finite, Defect::Other, || format!("a bound of {input:.300}"));
    let again = StudyText::from(study).study();
    tally.check(again.as_ref() == Ok(study), Defect::Other, || {
        format!("{again:?} read back from {input:.300}")
    });
}

/// The options as `optimize` takes them.
fn option_args(o: &Overrides) -> Vec<String> {
    let mut args = Vec::new();
    let each = |args: &mut Vec<String>, name: &str, texts: &[String]| {
        args.extend(texts.iter().map(|t| format!("--{name}={t}")));
    };
    each(&mut args, "vary", &o.vary);
    each(&mut args, "objective", &o.objectives);
    each(&mut args, "constraint", &o.constraints);
    each(&mut args, "select", o.select.as_slice());
    args
}

#[test]
fn study_strings_in_process() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ 4);
    let mut tally = Tally::new("study strings (in process)");
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..cases(3000) {
        let clean = rng.random_bool(0.5);
        let text = preset_with_study(&mut rng, clean);
        let o = overrides(&mut rng, clean);
        let input = format!("{text} {:?}", option_args(&o));
        match judge(&mut tally, &input, || expected_study(&text, &o)) {
            Some(Ok(study)) => {
                check_study(&mut tally, &study, &input);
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
fn study_strings_through_the_binary() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ 5);
    let mut tally = Tally::new("study strings (binary optimize)");
    let mut accepted = 0;
    for _ in 0..cases(80) {
        let dir = tempfile::tempdir().unwrap();
        let clean = rng.random_bool(0.5);
        let text = preset_with_study(&mut rng, clean);
        std::fs::write(dir.path().join("p.toml"), &text).unwrap();
        let o = overrides(&mut rng, clean);
        let generations = rng.random_range(0..2).to_string();
        let seed = rng.random_range(0..1000).to_string();
        let mut args: Vec<String> = [
            "optimize",
            "--preset",
            "p.toml",
            "--population",
            "4",
            "--out",
            "o",
            "--json",
        ]
        .map(String::from)
        .to_vec();
        args.extend(["--generations".into(), generations, "--seed".into(), seed]);
        args.extend(option_args(&o));
        let input = format!("{text} {args:?}");
        tally.inputs(1);
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = tally.run(Some(dir.path()), &argv, None, &input);
        let want = expected_study(&text, &o);
        accepted += usize::from(want.is_ok());
        tally.accepted(usize::from(want.is_ok()));
        check_run(&mut tally, dir.path(), &out, want.is_ok(), &input);
    }
    tally.finish();
    assert!(
        accepted > cases(16) && accepted < cases(70),
        "{accepted} of {} accepted",
        cases(80)
    );
}

/// A run of `optimize`: refused (exit 2, nothing written) exactly when the study is; accepted,
/// either a summary of finite numbers (exit 0) or nothing written (exit 1: every design
/// failed).
fn check_run(tally: &mut Tally, dir: &std::path::Path, out: &Output, accepted: bool, input: &str) {
    let c = out.code();
    let right = if accepted {
        matches!(c, Some(0 | 1))
    } else {
        c == Some(2)
    };
    tally.check(right, Defect::WrongExit, || {
        format!("{c:?} for {input:.400}: {}", out.stderr_text())
    });
    if c != Some(0) {
        tally.nothing_written(dir, &["p.toml"], input);
        check_short(tally, &out.stderr_text(), input);
        return;
    }
    let summary = json_of(&out.stdout_text()).and_then(|v| finite_numbers(&v, "summary"));
    tally.check(summary.is_ok(), Defect::NonFinite, || {
        format!("{summary:?} for {input:.300}")
    });
    let written = dir.join("o").join("summary.json").exists();
    tally.check(written, Defect::Other, || {
        format!("no summary.json: {input:.300}")
    });
}
