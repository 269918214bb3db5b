//! `stickslip fit`: synthetic data made by the simulator at known μ and b are fitted back within
//! their standard errors, which halve with the noise; data that cannot tell two parameters apart
//! are flagged; headers with units read as SI; bad data are refused naming row and column, with
//! nothing written; the result does not depend on the thread count.

use crate::support::stickslip;
use std::f64::consts::PI;
use std::path::Path;
use stickslip::fit::data::{self, Role};
use stickslip::fit::stats::NOT_IDENTIFIABLE;
use stickslip::fit::{fit, Free, Settings};
use stickslip::model::{preset, spec, Design, Named};
use stickslip_test_support::run::Output;

const TRUE_MU: f64 = 0.35;
const TRUE_B: f64 = 300.0;

fn prototype() -> Design {
    Design::named(Named::Prototype)
}

/// (amplitude, phase) of a Fig. 20-like set (V = 20…160 V in 10 V steps at φ = π/2) and a
/// Fig. 21-like set (φ over [0.1π, 0.9π] in π/20 steps at 100 V). Near φ = 0 and π v̄ is near
/// 0, and 3 % of it would be an sd so small that those rows alone would set the fit. So many
/// rows because v̄ depends on b only weakly.
fn fig20_and_21() -> Vec<(f64, f64)> {
    let mut rows: Vec<(f64, f64)> = (2..=16).map(|k| (10.0 * k as f64, 0.5 * PI)).collect();
    rows.extend((2..=18).map(|k| (100.0, k as f64 * PI / 20.0)));
    rows
}

/// CSV of v̄ simulated at the true μ and b, with seeded relative noise `noise` and that sd.
fn synthetic(rows: &[(f64, f64)], noise: f64, seed: u64) -> String {
    stickslip_test_support::fixtures::synthetic_velocities(rows, TRUE_MU, TRUE_B, noise, seed)
}

fn free_mu_b() -> Vec<Free> {
    ["friction_coefficient", "damping"]
        .map(|k| Free::over_range(spec(k).unwrap()))
        .to_vec()
}

/// (value, standard error) of μ and b fitted to `csv`.
fn fit_mu_b(csv: &str) -> [(f64, f64); 2] {
    let base = prototype();
    let data = data::read(csv, "synthetic", &base).unwrap();
    let free = free_mu_b();
    let f = fit(
        &base,
        &data,
        &free,
        &Settings::for_parameters(2, 1),
        &|_| {},
    )
    .unwrap();
    let s = &f.statistics;
    assert!(s.warnings.is_empty(), "{:?} {:?}", s.warnings, s.parameters);
    let chi2 = s.reduced_chi2.unwrap();
    assert!(
        chi2 > 0.2 && chi2 < 2.5,
        "reduced chi2 {chi2}: the noise is 1 sd"
    );
    [0, 1].map(|j| {
        (
            s.parameters[j].value,
            s.parameters[j].standard_error.unwrap(),
        )
    })
}

#[test]
fn synthetic_data_recover_mu_and_b_and_errors_halve_with_the_noise() {
    let rows = fig20_and_21();
    let [(mu, se_mu), (b, se_b)] = fit_mu_b(&synthetic(&rows, 0.03, 11));
    assert!((mu - TRUE_MU).abs() < 3.0 * se_mu, "mu {mu} ± {se_mu}");
    assert!((b - TRUE_B).abs() < 3.0 * se_b, "b {b} ± {se_b}");
    // μ is well determined by these data (a few %), b much less (v̄ barely depends on it).
    assert!(se_mu < 0.05 * TRUE_MU, "se mu {se_mu}");
    let [(mu2, se_mu2), (b2, se_b2)] = fit_mu_b(&synthetic(&rows, 0.015, 11));
    assert!((mu2 - TRUE_MU).abs() < 3.0 * se_mu2, "mu {mu2} ± {se_mu2}");
    assert!((b2 - TRUE_B).abs() < 3.0 * se_b2, "b {b2} ± {se_b2}");
    for (half, full, key) in [(se_mu2, se_mu, "mu"), (se_b2, se_b, "b")] {
        let ratio = half / full;
        assert!(
            ratio > 0.4 && ratio < 0.6,
            "{key}: se ratio {ratio} for half the noise"
        );
    }
}

#[test]
fn headers_with_units_read_as_si() {
    let c = data::column("mean_velocity_mm_per_s").unwrap();
    assert_eq!(
        c.role,
        Role::Measured(stickslip::figures::figure("mean_velocity").unwrap())
    );
    assert_eq!(c.unit.symbol, "mm/s");
    let c = data::column("mean_velocity_sd_um_per_s").unwrap();
    assert!(matches!(c.role, Role::Sd(f) if f.key == "mean_velocity"));
    assert_eq!(data::column("amplitude_V").unwrap().unit.symbol, "V");
    assert_eq!(data::column("frequency_kHz").unwrap().unit.factor, 1e3);
    assert!(data::column("amplitude_kg")
        .unwrap_err()
        .to_string()
        .contains("unknown column `amplitude_kg`"));
    let base = prototype();
    let with_units = "amplitude_V,frequency_kHz,phase_deg,mean_velocity_mm_per_s\n100,6,90,0.065\n";
    let si = format!(
        "amplitude,frequency,phase,mean_velocity\n100,6000,{},6.5e-5\n",
        0.5 * PI
    );
    let a = data::read(with_units, "a", &base).unwrap();
    let b = data::read(&si, "b", &base).unwrap();
    assert_eq!(a.rows, b.rows);
    assert!((a.measured[0].values[0] - 6.5e-5).abs() < 1e-18);
    assert!(a.measured[0].sd.is_none() && !a.has_sd());
}

/// Runs `stickslip ARGS` in `dir` on `threads` threads, reading `stdin` to its end.
fn run_in(dir: &Path, args: &[&str], stdin: &str, threads: &str) -> Output {
    let out = stickslip()
        .args(args)
        .dir(dir)
        .env("RAYON_NUM_THREADS", threads)
        .stdin(stdin)
        .output();
    out.assert_stdin_written();
    out
}

/// A folder with the prototype preset as `proto.toml`.
fn folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let toml = preset::to_toml(&prototype(), "prototype");
    std::fs::write(dir.path().join("proto.toml"), toml).unwrap();
    dir
}

const FIT: [&str; 6] = [
    "fit",
    "--preset",
    "proto.toml",
    "--free",
    "friction_coefficient,damping",
    "--data",
];

#[test]
fn velocity_at_one_amplitude_only_is_not_identifiable() {
    let dir = folder();
    let csv = synthetic(&[(100.0, 0.5 * PI); 5], 0.03, 5);
    let args: Vec<&str> = FIT.iter().copied().chain(["-", "--json"]).collect();
    let out = run_in(dir.path(), &args, &csv, "2");
    out.assert_exit(0);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let warnings = report["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains(NOT_IDENTIFIABLE)),
        "{warnings:?}"
    );
}

#[test]
fn the_fit_is_the_same_on_one_and_two_threads_and_writes_its_files() {
    let dir = folder();
    let rows: Vec<(f64, f64)> = fig20_and_21().into_iter().step_by(2).collect();
    let csv = synthetic(&rows, 0.03, 2);
    let mut args: Vec<&str> = FIT.iter().copied().chain(["-", "--json"]).collect();
    let one = run_in(dir.path(), &args, &csv, "1");
    args.extend(["--out", "out"]);
    let two = run_in(dir.path(), &args, &csv, "2");
    two.assert_exit(0);
    let json = |o: &Output| {
        let mut v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v.as_object_mut().unwrap().remove("seconds");
        v
    };
    let (a, b) = (json(&one), json(&two));
    assert_eq!(a, b);
    assert_eq!(a["rows"], rows.len());
    // fitted.toml is a preset with the fitted values, exactly.
    let out = dir.path().join("out");
    let fitted = preset::load(&out.join("fitted.toml")).unwrap();
    assert_eq!(
        fitted.robot.friction_coefficient,
        a["parameters"]["friction_coefficient"]["value"]
            .as_f64()
            .unwrap()
    );
    assert_eq!(
        fitted.robot.damping,
        a["parameters"]["damping"]["value"].as_f64().unwrap()
    );
    assert_eq!(fitted.robot.main_mass, prototype().robot.main_mass);
    // residuals.csv: one line per row; the residual is model − measured.
    let residuals = std::fs::read_to_string(out.join("residuals.csv")).unwrap();
    let lines: Vec<&str> = residuals.lines().collect();
    assert_eq!(lines.len(), rows.len() + 1);
    assert!(lines[0].starts_with("row,amplitude,phase,mean_velocity_measured,mean_velocity_model"));
    let cells: Vec<f64> = lines[1].split(',').map(|c| c.parse().unwrap()).collect();
    assert!((cells[5] - (cells[4] - cells[3])).abs() <= 1e-12 * cells[3].abs());
    // fit.svg: error bars and both curves, text of at least 14 px.
    let svg = std::fs::read_to_string(out.join("fit.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    for t in doc.descendants().filter(|n| n.has_tag_name("text")) {
        assert!(t.attribute("font-size").unwrap().parse::<f64>().unwrap() >= 14.0);
    }
    let dots = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .count();
    assert!(dots >= 4, "{dots} points drawn");
    assert!(svg.contains("prior model") && svg.contains("fitted model"));
    assert_fit_svg_is_a_line_plot(&doc);
}

/// fit.svg is drawn by the sweeps' line plot: its groups, one entry per series in the legend,
/// every point with an error bar in the points' colour, the fitted curve solid and the prior
/// dashed, each in a colour of its own.
fn assert_fit_svg_is_a_line_plot(doc: &roxmltree::Document) {
    let class = |n: &roxmltree::Node| n.attribute("class").unwrap_or("").to_string();
    let groups: Vec<String> = doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("g"))
        .map(|n| class(&n))
        .collect();
    assert_eq!(
        groups,
        ["grid", "frame", "x-ticks", "y-ticks", "captions", "data", "legend"]
    );
    let group = |name: &str| {
        doc.root_element()
            .children()
            .find(|n| class(n) == name)
            .unwrap()
    };
    let legend: Vec<&str> = group("legend")
        .children()
        .filter_map(|n| n.text())
        .filter(|t| !t.trim().is_empty())
        .collect();
    assert_eq!(
        legend,
        ["measured ± sd", "fitted model", "prior model (preset)"]
    );
    let data = group("data");
    let lines: Vec<_> = data
        .children()
        .filter(|n| n.has_tag_name("polyline"))
        .collect();
    let dots = data.children().filter(|n| n.has_tag_name("circle")).count();
    let dot_color = data
        .children()
        .find(|n| n.has_tag_name("circle"))
        .unwrap()
        .attribute("fill");
    let bars = lines
        .iter()
        .filter(|n| n.attribute("stroke") == dot_color)
        .count();
    assert_eq!(bars, 3 * dots, "a bar and two caps per point");
    let curves = lines.iter().filter(|n| n.attribute("stroke") != dot_color);
    let (prior, fitted): (Vec<&roxmltree::Node>, Vec<&roxmltree::Node>) =
        curves.partition(|n| n.attribute("stroke-dasharray").is_some());
    assert!(
        !prior.is_empty() && !fitted.is_empty(),
        "{prior:?} {fitted:?}"
    );
    assert_ne!(prior[0].attribute("stroke"), fitted[0].attribute("stroke"));
}

/// Runs `fit` on `csv` with `--out out` and extra options; returns (exit code, stderr) and
/// checks that nothing was written.
fn refused(csv: &str, extra: &[&str]) -> (Option<i32>, String) {
    let dir = folder();
    let args: Vec<&str> = FIT
        .iter()
        .copied()
        .chain(["-", "--out", "out"])
        .chain(extra.iter().copied())
        .collect();
    let out = run_in(dir.path(), &args, csv, "2");
    assert!(out.stdout.is_empty(), "{}", out.stdout_text());
    assert!(
        !dir.path().join("out").exists(),
        "a refused fit wrote its folder"
    );
    (out.status.code(), out.stderr_text())
}

#[test]
fn bad_data_are_refused_naming_row_and_column() {
    let good = "amplitude,mean_velocity\n20,3e-6\n60,2.4e-5\n100,6.5e-5\n";
    let cases: [(&str, &[&str], &str); 12] = [
        ("amplitude\n20\n60\n100\n", &[], "no measurement column"),
        ("amplitude,speed\n20,1\n", &[], "unknown column `speed`"),
        (
            "amplitude,mean_velocity\n20,3e-6\n60,fast\n",
            &[],
            "row 2 (line 3), column `mean_velocity`: `fast` is not a number",
        ),
        (
            "amplitude,mean_velocity\n20,NaN\n",
            &[],
            "row 1 (line 2), column `mean_velocity`",
        ),
        (
            "amplitude,mean_velocity,mean_velocity_sd\n20,3e-6,0\n60,2e-5,1e-6\n",
            &[],
            "row 1 (line 2), column `mean_velocity_sd`: a standard deviation must be above 0",
        ),
        (
            "amplitude_V,mean_velocity\n20,3e-6\n900,2e-5\n",
            &[],
            "row 2 (line 3), column `amplitude_V`: `amplitude` must lie in [0, 200] V",
        ),
        (
            "amplitude,mean_velocity\n20,3e-6\n",
            &[],
            "1 rows cannot determine 2 free parameters",
        ),
        (
            "amplitude,mean_velocity,mean_power\n20,3e-6,1e-5\n40,1e-5,2e-5\n60,2e-5,3e-5\n",
            &[],
            "need each its `_sd` column",
        ),
        (
            good,
            &["--free", "population"],
            "--free population: `population` is a [optimizer] setting",
        ),
        (
            good,
            &["--free", "description"],
            "--free description: unknown key `description`",
        ),
        (
            good,
            &["--bounds", "damping=500..50"],
            "--bounds damping=500..50: the lower bound must be below the upper",
        ),
        (
            good,
            &["--max-evaluations", "14"],
            "--max-evaluations 14: a fit needs at least 15 (one point and its Jacobian: 5 points of 3 rows)",
        ),
    ];
    for (csv, extra, message) in cases {
        let (code, stderr) = refused(csv, extra);
        assert_eq!(code, Some(2), "{message}: {stderr}");
        assert!(
            stderr.contains(message),
            "expected `{message}` in: {stderr}"
        );
        assert!(
            stderr.contains("<stdin>") || stderr.contains("--"),
            "{stderr}"
        );
    }
}

#[test]
fn without_sds_the_errors_are_scaled_by_the_residuals() {
    // The same measurements once with one sd for every row and once with none: the same fit,
    // and the errors without sds are those with them times sqrt(reduced chi2).
    let rows: Vec<(f64, f64)> = fig20_and_21().into_iter().step_by(3).collect();
    let with_sd = synthetic(&rows, 0.03, 4);
    let sd = 2e-6;
    let mut lines: Vec<String> = with_sd.lines().map(str::to_string).collect();
    let same_sd: Vec<String> = lines[1..]
        .iter()
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            format!("{},{},{},{sd:e}", c[0], c[1], c[2])
        })
        .collect();
    let no_sd: Vec<String> = same_sd
        .iter()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string())
        .collect();
    lines.truncate(1);
    let same_sd = format!("{}\n{}\n", lines[0], same_sd.join("\n"));
    // A spreadsheet's byte-order mark before the header is ignored.
    let no_sd = format!(
        "\u{feff}amplitude,phase,mean_velocity\n{}\n",
        no_sd.join("\n")
    );
    let base = prototype();
    let run = |csv: &str| {
        let data = data::read(csv, "t", &base).unwrap();
        fit(
            &base,
            &data,
            &free_mu_b(),
            &Settings::for_parameters(2, 1),
            &|_| {},
        )
        .unwrap()
    };
    let (a, b) = (run(&same_sd), run(&no_sd));
    assert!(a.statistics.sd_given && !b.statistics.sd_given);
    let scale = a.statistics.reduced_chi2.unwrap().sqrt();
    for (pa, pb) in a.statistics.parameters.iter().zip(&b.statistics.parameters) {
        let (ea, eb) = (pa.standard_error.unwrap(), pb.standard_error.unwrap());
        // The same optimum up to rounding (LM's path differs only in the residuals' scale).
        let moved = (pa.value - pb.value).abs();
        assert!(
            moved < 1e-4 * ea,
            "{}: {} vs {}",
            pa.key,
            pa.value,
            pb.value
        );
        let ratio = eb / (ea * scale);
        assert!(
            (ratio - 1.0).abs() < 1e-3,
            "{}: {eb} vs {ea} × {scale}",
            pa.key
        );
    }
    assert!(
        (b.statistics.reduced_chi2.unwrap() / (sd * sd) - scale * scale).abs()
            < 1e-6 * scale * scale
    );
}

/// The JSON report of a fit without its timing.
fn report(o: &Output) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", o.stdout_text()));
    v.as_object_mut().unwrap().remove("seconds");
    v
}

#[test]
fn a_fit_at_its_evaluation_budget_exits_1_with_the_best_fit_so_far() {
    let dir = folder();
    let rows: Vec<(f64, f64)> = fig20_and_21().into_iter().step_by(2).collect();
    let csv = synthetic(&rows, 0.03, 2);
    let base: Vec<&str> = FIT.iter().copied().chain(["-", "--json"]).collect();
    let full = run_in(dir.path(), &base, &csv, "2");
    full.assert_exit(0);
    let full = report(&full);
    assert_eq!(full["converged"], true);
    // The least budget (the prior and its Jacobian), one that cuts the starts short, and one
    // that stops Levenberg–Marquardt after a few steps.
    let n = rows.len();
    for budget in [5 * n, 12 * n, 40 * n] {
        let budget_text = budget.to_string();
        let mut args = base.clone();
        args.extend(["--max-evaluations", &budget_text]);
        let one = run_in(dir.path(), &args, &csv, "1");
        args.extend(["--out", "out"]);
        let two = run_in(dir.path(), &args, &csv, "2");
        for o in [&one, &two] {
            assert_eq!(o.status.code(), Some(1), "{budget}: {}", o.stderr_text());
            let named = format!("budget of {budget} evaluations (--max-evaluations)");
            assert!(o.stderr_text().contains(&named), "{}", o.stderr_text());
        }
        let (a, b) = (report(&one), report(&two));
        assert_eq!(a, b, "the same on one and two threads");
        assert_eq!(a["converged"], false);
        assert!(a["evaluations"].as_u64().unwrap() <= budget as u64, "{a}");
        let warning = a["warnings"][0].as_str().unwrap();
        assert!(warning.starts_with("not converged"), "{warning}");
        assert!(a["chi2"].as_f64().unwrap() >= full["chi2"].as_f64().unwrap());
        // The files hold the same best-so-far point, marked as not converged.
        let out = dir.path().join("out");
        let toml = std::fs::read_to_string(out.join("fitted.toml")).unwrap();
        assert!(toml.contains("# warning: not converged"), "{toml}");
        let fitted = preset::load(&out.join("fitted.toml")).unwrap();
        let mu = &a["parameters"]["friction_coefficient"]["value"];
        assert_eq!(fitted.robot.friction_coefficient, mu.as_f64().unwrap());
        let residuals = std::fs::read_to_string(out.join("residuals.csv")).unwrap();
        assert_eq!(residuals.lines().count(), n + 1);
        assert!(out.join("fit.svg").exists());
    }
    // The default budget is the most the search can spend: a fit given it is not cut short.
    let most = Settings::for_parameters(2, 1).most_evaluations(2, n);
    assert!(full["evaluations"].as_u64().unwrap() <= most);
    let most_text = most.to_string();
    let mut args = base.clone();
    args.extend(["--max-evaluations", &most_text]);
    let same = run_in(dir.path(), &args, &csv, "2");
    same.assert_exit(0);
    assert_eq!(report(&same), full);
}
