//! Robust figures: agreement with brute-force Monte Carlo, common random numbers, determinism
//! across thread counts, failed samples counted, and the command line (`--uncertainty`, the
//! preset's `[uncertainty]`, bad input).

use crate::support::stickslip;
use rand::{Rng, SeedableRng};
use stickslip::metrics::EvalError;
use stickslip::robust::{self, percentile, Stats};
use stickslip::Design;
use stickslip_test_support::run::Output;

const MU_UNIFORM: &str = "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\n";

fn uncertainty(text: &str) -> robust::Uncertainty {
    robust::from_preset(text, "test.toml").unwrap().unwrap()
}

/// The issue's check: Table 4, μ uniform in [0.3, 0.7], 512 Latin-hypercube samples against
/// 2,000 independent plain evaluations at uniformly random μ.
#[test]
fn latin_hypercube_statistics_agree_with_brute_force_monte_carlo() {
    let u = uncertainty(&format!("{MU_UNIFORM}samples = 512\nseed = 5\n"));
    let r = robust::evaluate(&Design::table4(), &u).unwrap();
    assert_eq!((r.samples, r.failed), (512, 0));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    let mut velocities: Vec<f64> = (0..2000)
        .map(|_| {
            let mut d = Design::table4();
            d.robot.friction_coefficient = rng.random_range(0.3..0.7);
            stickslip::evaluate(&d).unwrap().mean_velocity
        })
        .collect();
    velocities.sort_by(f64::total_cmp);
    let brute = Stats::of(&velocities);
    let lhs = r.stats(stickslip::figures::Fig::MeanVelocity).unwrap();
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    let (p05, p95) = (percentile(&velocities, 0.05), percentile(&velocities, 0.95));
    println!(
        "v̄ LHS 512: {lhs:?}; brute force 2000: mean {} p05 {p05} p95 {p95}",
        brute.mean
    );
    assert!(rel(lhs.mean, brute.mean) < 0.01, "{lhs:?} vs {brute:?}");
    assert!(
        rel(lhs.p05, percentile(&velocities, 0.05)) < 0.02,
        "{lhs:?} vs {brute:?}"
    );
    assert!(
        rel(lhs.p95, percentile(&velocities, 0.95)) < 0.02,
        "{lhs:?} vs {brute:?}"
    );
    // Not a degenerate spread: μ over 0.3–0.7 moves v̄ by several percent (README, Fig. 17).
    assert!(lhs.p95 / lhs.p05 > 1.05, "{lhs:?}");
    assert_eq!(r.separation_probability, 0.0);
}

#[test]
fn the_same_samples_for_every_design_and_thread_count() {
    let u = uncertainty(&format!(
        "{MU_UNIFORM}vertical_mass = {{ relative = 0.05 }}\nsamples = 24\n"
    ));
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let d = Design::table4();
    let a = one.install(|| robust::evaluate(&d, &u).unwrap());
    let b = two.install(|| robust::evaluate(&d, &u).unwrap());
    assert_eq!(a, b);
    // Common random numbers: another design sees the same μ values, mv scaled with its own.
    let mut heavier = d;
    heavier.robot.vertical_mass = 0.004;
    let (s, t) = (u.designs(&d).unwrap(), u.designs(&heavier).unwrap());
    for (x, y) in s.iter().zip(&t) {
        assert_eq!(x.robot.friction_coefficient, y.robot.friction_coefficient);
        let scale = y.robot.vertical_mass / x.robot.vertical_mass;
        assert!((scale - 0.004 / 0.0036).abs() < 1e-9, "{scale}");
    }
}

#[test]
fn a_failed_sample_is_counted_and_left_out_of_every_statistic() {
    let e = |mu: f64| {
        let mut d = Design::table4();
        d.robot.friction_coefficient = mu;
        stickslip::evaluate(&d)
    };
    let bad: Result<_, EvalError> = Err(EvalError::Unsettled { periods: 7 });
    let with = robust::summarise(&[e(0.4), bad.clone(), e(0.6)], 0.0).unwrap();
    let without = robust::summarise(&[e(0.4), e(0.6)], 0.0).unwrap();
    assert_eq!((with.samples, with.failed), (3, 1));
    assert_eq!(with.figures, without.figures);
    assert!(with.first_error.unwrap().contains("not steady after 7"));
    let too_few = robust::summarise(&[e(0.4), bad], 0.0)
        .unwrap_err()
        .to_string();
    assert!(too_few.contains("only 1 of 2 samples"), "{too_few}");
}

/// presets/uncertainty.toml, the README's robust run's uncertainty.
fn preset_uncertainty() -> robust::Uncertainty {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/presets/uncertainty.toml");
    uncertainty(&std::fs::read_to_string(path).unwrap())
}

/// A design on the edge of lift-off: near the default study's optimum (mh 11 g, mv 2 g,
/// 18.5 kHz, 0.458π).
fn edge() -> Design {
    let mut edge = Design::table4();
    for (k, v) in [
        ("horizontal_mass", 0.011),
        ("vertical_mass", 0.002),
        ("frequency", 18_500.0),
        ("phase", 0.458 * std::f64::consts::PI),
    ] {
        edge.set(k, v).unwrap();
    }
    edge
}

/// The premise of counting lift-off without simulating: on 256 samples around the design on
/// the edge (half of them lift off), the steady state's least normal force is the simulated
/// window's, to 2e-5 of the weight, and so is the verdict wherever N_min is farther from 0.
#[test]
fn the_steady_verdict_on_lift_off_is_the_simulated_one() {
    use stickslip::dynamics::steady_min_normal_force;
    let mut u = preset_uncertainty();
    u = robust::Uncertainty::sampled(u.keys, 256, 3, robust::Sampling::Random);
    let (mut lifting, mut compared) = (0, 0);
    for d in u.designs(&edge()).unwrap() {
        let (e, steady) = (
            stickslip::evaluate(&d).unwrap(),
            steady_min_normal_force(&d),
        );
        let weight = (d.robot.main_mass + d.robot.vertical_mass) * d.robot.gravity;
        let off = (e.min_normal_force - steady).abs() / weight;
        assert!(off < 2e-5, "{off:e}: {} vs {steady}", e.min_normal_force);
        if steady.abs() > 2e-5 * weight {
            assert_eq!(e.separated, steady <= 0.0, "{d:?}");
            compared += 1;
        }
        lifting += usize::from(e.separated);
    }
    assert!(
        compared > 250 && (80..180).contains(&lifting),
        "{compared}, {lifting}"
    );
}

/// The README's robust run selected this design when the probability was counted among its
/// 32 samples: none of them lifted off, but 1.58 % of 4,000 fresh robots did. Counted on
/// 4,096 robots' steady states, it is over the 1 % bound, and it is their share.
#[test]
fn a_design_clear_on_32_samples_but_not_on_fresh_robots_is_over_the_bound() {
    let mut d = Design::table4();
    for (k, v) in [
        ("horizontal_mass", 0.01367279),
        ("vertical_mass", 0.00208098),
        ("frequency", 16983.58),
        ("phase", 1.352074),
    ] {
        d.set(k, v).unwrap();
    }
    let u = preset_uncertainty();
    let r = robust::evaluate(&d, &u).unwrap();
    let p = r.separation_probability;
    assert!((0.012..0.025).contains(&p), "{p}");
    let flags = u.separations(&d).unwrap();
    assert_eq!(flags.len(), robust::SEPARATION_ROBOTS);
    assert_eq!(p, flags.iter().sum::<f64>() / flags.len() as f64);
    let samples = u.designs(&d).unwrap();
    let simulated = samples.iter().map(|s| stickslip::evaluate(s).unwrap());
    assert_eq!(simulated.filter(|e| e.separated).count(), 0);
}

#[test]
fn the_optimum_on_the_edge_of_lift_off_separates_under_uncertainty() {
    // The issue's measurement: the default optimum separates in about 44 % of robots whose kV
    // and mv vary by 5 % and μ over 0.3–0.7; Table 4 in none.
    let u = uncertainty(&format!(
        "{MU_UNIFORM}voltage_coefficient = {{ relative = 0.05 }}\nvertical_mass = {{ relative = 0.05 }}\nsamples = 128\n"
    ));
    let p = robust::evaluate(&edge(), &u)
        .unwrap()
        .separation_probability;
    assert!((0.3..0.6).contains(&p), "{p}");
    let r = robust::evaluate(&Design::table4(), &u).unwrap();
    assert_eq!(r.separation_probability, 0.0);
    assert_eq!(r.statistic("separation_probability"), Some(0.0));
    assert_eq!(
        r.statistic("mean_velocity.p05"),
        Some(r.stats(stickslip::figures::Fig::MeanVelocity).unwrap().p05)
    );
    assert_eq!(r.statistic("mean_velocity.median"), None);
}

#[test]
fn simulate_and_evaluate_add_the_robust_object_from_the_preset_or_the_option() {
    let dir = tempfile::tempdir().unwrap();
    let preset = format!("[drive]\nfrequency = 9306\n{MU_UNIFORM}samples = 16\n");
    std::fs::write(dir.path().join("p.toml"), &preset).unwrap();
    let out = stickslip()
        .dir(dir.path())
        .args(["simulate", "--preset", "p.toml", "--json"])
        .output();
    out.assert_success();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &v["robust"];
    assert_eq!(r["samples"], 16);
    assert_eq!(r["separation_probability"], 0.0);
    for f in ["mean_velocity", "mean_power", "min_normal_force"] {
        let (p05, mean, p95) = (
            r[f]["p05"].as_f64(),
            r[f]["mean"].as_f64(),
            r[f]["p95"].as_f64(),
        );
        assert!(
            p05 < mean && mean < p95 && r[f]["sd"].as_f64() > Some(0.0),
            "{f}: {r}"
        );
    }
    // The nominal figures are unchanged beside it.
    let nominal = stickslip::evaluate(&Design::table4()).unwrap();
    assert_eq!(v["mean_velocity"].as_f64(), Some(nominal.mean_velocity));
    // `evaluate --uncertainty` on the built-in design gives the same object per line.
    let lines = "{}\n{\"frequency\": 7000}\n";
    let out = stickslip()
        .dir(dir.path())
        .args(["evaluate", "--uncertainty", "p.toml"])
        .stdin(lines)
        .output();
    out.assert_success();
    let text = String::from_utf8(out.stdout).unwrap();
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(first["robust"], *r);
    // Text output has a robust block.
    let out = stickslip()
        .dir(dir.path())
        .args(["simulate", "--uncertainty", "p.toml"])
        .output();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("robust              16 samples (0 failed), separation probability 0.0000"),
        "{text}"
    );
}

#[test]
fn bad_uncertainty_is_exit_2_naming_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("u.toml"),
        "[uncertainty]\ndamping = { normal = [150.0, -1] }\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("none.toml"), "[drive]\nphase = 1\n").unwrap();
    for (file, says) in [
        (
            "u.toml",
            "u.toml:2: [uncertainty] `damping` normal needs sd > 0, got -1",
        ),
        ("none.toml", "none.toml: no [uncertainty] section"),
    ] {
        for cmd in ["simulate", "evaluate"] {
            let out = stickslip()
                .dir(dir.path())
                .args([cmd, "--uncertainty", file])
                .stdin("{}\n")
                .output();
            let err = out.stderr_text();
            assert_eq!(out.status.code(), Some(2), "{cmd} {file}: {err}");
            assert!(err.contains(says), "{cmd} {file}: {err}");
            assert!(out.stdout.is_empty());
        }
    }
}

#[test]
fn a_sweep_under_uncertainty_writes_the_band_columns_and_draws_the_band() {
    let dir = tempfile::tempdir().unwrap();
    let preset = format!("{MU_UNIFORM}samples = 8\n");
    std::fs::write(dir.path().join("p.toml"), preset).unwrap();
    // Cold starts, so that each row is bit for bit its design's own evaluation (warm chains
    // agree within the accuracy tolerances: tests/sweep.rs).
    let args = [
        "sweep", "phase", "--steps", "5", "--cold", "--preset", "p.toml", "--out", "s",
    ];
    let out = stickslip().dir(dir.path()).args(args).output();
    out.assert_success();
    let csv = std::fs::read_to_string(dir.path().join("s/sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let u = uncertainty(&format!("{MU_UNIFORM}samples = 8\n"));
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let num = |name: &str| cells[col(name)].parse::<f64>().unwrap();
        // Each row's band is the robust figures of its design.
        let mut d = Design::table4();
        d.drive.phase = num("phase");
        let r = robust::evaluate(&d, &u).unwrap();
        let v = r.stats(stickslip::figures::Fig::MeanVelocity).unwrap();
        assert_eq!(
            (
                num("mean_velocity_mean"),
                num("mean_velocity_p05"),
                num("mean_velocity_p95")
            ),
            (v.mean, v.p05, v.p95)
        );
        assert_eq!(num("separation_probability"), r.separation_probability);
        assert_eq!(
            num("mean_velocity"),
            stickslip::evaluate(&d).unwrap().mean_velocity
        );
    }
    let svg = std::fs::read_to_string(dir.path().join("s/velocity.svg")).unwrap();
    assert!(svg.contains(">p05–p95 band<"), "no band in the legend");
    // One shaded polygon under the one curve: 5 points along p05 and back along p95.
    let data = svg.split("<g class=\"data\">").nth(1).unwrap();
    let data = data.split("</g>").next().unwrap();
    let polygons: Vec<&str> = data.matches("<polygon").collect();
    assert_eq!(polygons.len(), 1, "{data}");
    let points = data
        .split("points=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    assert_eq!(points.split(' ').count(), 10, "{points}");
}

/// A small robust run in `dir`: 8 designs × `generations`, 4 samples each.
fn robust_run(dir: &std::path::Path, out: &str, generations: &str) -> Output {
    std::fs::write(
        dir.join("u.toml"),
        "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\n\
         vertical_mass = { relative = 0.05 }\nsamples = 4\n",
    )
    .unwrap();
    let args = [
        "optimize",
        "--robust",
        "--uncertainty",
        "u.toml",
        "--population",
        "8",
        "--generations",
        generations,
        "--out",
        out,
    ];
    stickslip().dir(dir).args(args).output()
}

/// The rows of a CSV file as maps from column to text.
fn csv_rows(path: &std::path::Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| header.iter().cloned().zip(l.split(',').map(String::from)));
    rows.map(|r| r.collect()).collect()
}

#[test]
fn a_robust_study_writes_its_statistics_and_simulate_gives_the_same_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let out = robust_run(dir.path(), "r", "2");
    let stderr = out.stderr_text();
    assert!(out.status.success(), "{stderr}");
    let text = out.stdout_text();
    assert!(
        text.contains("(120 simulations: each design and its 4 samples)"),
        "{text}"
    );
    assert!(text.contains("robust, p05–p95     4 samples: v̄ "), "{text}");
    let rows = csv_rows(&dir.path().join("r/front.csv"));
    let feasible: Vec<_> = rows.iter().filter(|r| r["feasible"] == "true").collect();
    assert!(!feasible.is_empty(), "no feasible member");
    for row in &feasible {
        let p: f64 = row["separation_probability"].parse().unwrap();
        assert!(
            p <= 0.01,
            "a feasible member separates in {p} of the samples"
        );
    }
    // The first row's statistics, recomputed by `simulate` for its design, are the same f64s.
    let row = &rows[0];
    let sets: Vec<String> = ["horizontal_mass", "vertical_mass", "frequency", "phase"]
        .iter()
        .flat_map(|k| ["--set".to_string(), format!("{k}={}", row[*k])])
        .collect();
    let mut args = vec!["simulate", "--uncertainty", "u.toml", "--json"];
    args.extend(sets.iter().map(String::as_str));
    let sim = stickslip().dir(dir.path()).args(&args).output();
    let v: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let number = |text: &str| text.parse::<f64>().unwrap();
    let r = &v["robust"];
    assert_eq!(
        r["mean_velocity"]["p05"].as_f64(),
        Some(number(&row["mean_velocity.p05"]))
    );
    assert_eq!(
        r["mean_power"]["mean"].as_f64(),
        Some(number(&row["mean_power.mean"]))
    );
    let p05 = number(&row["mean_velocity.p05"]);
    assert_eq!(number(&row["inverse_velocity.p05"]), 1.0 / p05);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["runs_per_evaluation"], 5);
    assert_eq!(summary["uncertainty"]["samples"], 4);
}

#[test]
fn robust_runs_refuse_what_they_cannot_do_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: [(&[&str], &str); 4] = [
        (
            &["optimize", "--robust", "--out", "a"],
            "a statistic over samples, but there is no uncertainty",
        ),
        (
            &[
                "optimize",
                "--objective",
                "max:mean_velocity.p50",
                "--out",
                "a",
            ],
            "unknown statistic `p50`; allowed: mean, sd, p05, p95",
        ),
        (
            &[
                "optimize",
                "--problem",
                "zdt1",
                "--uncertainty",
                "u.toml",
                "--out",
                "a",
            ],
            "apply to the microrobot only",
        ),
        (
            &[
                "optimize",
                "--robust",
                "--formulation",
                "paper",
                "--out",
                "a",
            ],
            "cannot be used with",
        ),
    ];
    std::fs::write(
        d.join("u.toml"),
        "[uncertainty]\nsamples = 4\ndamping = { relative = 0.1 }\n",
    )
    .unwrap();
    for (args, says) in cases {
        let out = stickslip().dir(d).args(args).output();
        let stderr = out.stderr_text();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!d.join("a").exists(), "{args:?} wrote a folder");
    }
}

#[test]
fn a_resume_under_another_uncertainty_is_refused_and_the_same_one_continues() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(robust_run(d, "r", "2").status.success());
    std::fs::write(
        d.join("v.toml"),
        "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.6] }\n\
         vertical_mass = { relative = 0.05 }\nsamples = 4\n",
    )
    .unwrap();
    let args = ["optimize", "--resume", "--out", "r", "--generations", "3"];
    let other = [&args[..], &["--uncertainty", "v.toml"]].concat();
    let out = stickslip().dir(d).args(&other).output();
    let stderr = out.stderr_text();
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let says = "uncertainty friction_coefficient = { uniform = [0.3, 0.7] }, \
        not friction_coefficient = { uniform = [0.3, 0.6] }";
    assert!(stderr.contains(says), "{stderr}");
    // Naming the robust study again takes the recorded uncertainty.
    let again = [&args[..], &["--robust"]].concat();
    let out = stickslip().dir(d).args(&again).output();
    out.assert_success();
    // Three generations in one go give the same front as two and a resumed third.
    assert!(robust_run(d, "s", "3").status.success());
    let front = |f: &str| std::fs::read_to_string(d.join(f).join("front.csv")).unwrap();
    assert_eq!(front("r"), front("s"));
}

/// `sampling` changes the robots, travels with the checkpoint, and a resume under another
/// scheme is refused naming it.
#[test]
fn the_sampling_scheme_changes_the_robots_and_a_resume_keeps_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\nsamples = 16\n";
    let mean = |scheme: &str| {
        let u = uncertainty(&format!("{text}sampling = \"{scheme}\"\n"));
        let r = robust::evaluate(&Design::table4(), &u).unwrap();
        r.stats(stickslip::figures::Fig::MeanVelocity).unwrap().mean
    };
    let (latin, sobol, random) = (mean("latin"), mean("sobol"), mean("random"));
    assert!(latin != sobol && sobol != random && latin != random);
    // The default is the Latin hypercube.
    let plain = robust::evaluate(&Design::table4(), &uncertainty(text)).unwrap();
    assert_eq!(
        plain
            .stats(stickslip::figures::Fig::MeanVelocity)
            .unwrap()
            .mean,
        latin
    );

    assert!(robust_run(d, "r", "2").status.success());
    let sobol_file = "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\n\
         vertical_mass = { relative = 0.05 }\nsamples = 4\nsampling = \"sobol\"\n";
    std::fs::write(d.join("s.toml"), sobol_file).unwrap();
    let args = ["optimize", "--resume", "--out", "r", "--generations", "3"];
    let out = (stickslip().dir(d))
        .args([&args[..], &["--uncertainty", "s.toml"]].concat())
        .output();
    let stderr = out.stderr_text();
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("uncertainty none, not sampling = \"sobol\""),
        "{stderr}"
    );
}
