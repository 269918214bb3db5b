//! Reliability reproducers: the engine. Outside the verified region a value is refused (exit 2);
//! inside it every evaluation settles, closes its energy balance and agrees with a refined
//! reference; a failed evaluation is an error everywhere, never a number.

use super::support::{stickslip, BIN};
use rayon::prelude::*;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use stickslip::dynamics::Start;
use stickslip::dynamics::{steady_min_normal_force, SimError};
use stickslip::metrics::{evaluate, evaluate_cancellable, evaluate_with, EvalError};
use stickslip::settle::Settle;
use stickslip::Design;
use stickslip_test_support::fixtures::{
    long_stick, near_lift_off, paper_box, verified_region, waveform_box,
};
use stickslip_test_support::run::Run;

/// The audit's values that gave NaN, infinite or absurd figures with exit 0, or hung.
const OUTSIDE: [&str; 11] = [
    "damping=1e9",
    "damping=1e5",
    "stiffness=1e-300",
    "stiffness=1e15",
    "vertical_mass=1e-7",
    "vertical_mass=1e-6",
    "frequency=0.001",
    "frequency=1e-300",
    "horizontal_mass=1e-20",
    "window_periods=1e6",
    "amplitude=1e5",
];

#[test]
fn values_outside_the_verified_region_are_refused_naming_the_range() {
    for set in OUTSIDE {
        let out = stickslip()
            .args(["simulate", "--json", "--set", set])
            .output();
        let err = out.stderr_text();
        let key = set.split('=').next().unwrap();
        assert_eq!(out.code(), Some(2), "{set}: {err}");
        assert!(
            err.contains(key) && err.contains("must lie in"),
            "{set}: {err}"
        );
        assert!(out.stdout_text().is_empty(), "{set}: nothing on stdout");
    }
}

#[test]
fn sweep_and_plan_refuse_values_outside_the_region_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("sweep");
    let out = stickslip()
        .args(
            [
                "sweep", "key", "--key", "damping", "--from", "1e5", "--to", "1e9", "--steps", "5",
                "--out",
            ]
            .into_iter()
            .chain([out_dir.to_str().unwrap()])
            .collect::<Vec<_>>(),
        )
        .output();
    out.assert_exit(2);
    assert!(
        out.stderr_text().contains("damping"),
        "{}",
        out.stderr_text()
    );
    assert!(!out_dir.exists(), "nothing may be written on bad input");

    let out = stickslip()
        .args([
            "plan",
            "--velocity",
            "0.05mm/s",
            "--set",
            "damping=1e6",
            "--json",
        ])
        .output();
    out.assert_exit(2);
    assert!(!out.stdout_text().contains("reachable"));
}

#[test]
fn evaluate_refuses_a_line_outside_the_region_without_hanging() {
    let line = br#"{"horizontal_mass":1e-6,"frequency":100,"stiffness":1e15}"#;
    let out = stickslip().args(["evaluate"]).stdin(line).output();
    out.assert_exit(1);
    let v: serde_json::Value = serde_json::from_str(out.stdout_text().trim()).unwrap();
    let e = v["error"].as_str().unwrap();
    assert!(e.starts_with("line 1:") && e.contains("must lie in"), "{e}");
    assert!(v.get("mean_velocity").is_none());
}

/// `simulate` with settings that make the Table 4 run fail one of its checks.
fn failing_simulate(sets: &[&str]) -> (Option<i32>, String, String) {
    let mut args = vec!["simulate", "--json"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let out = stickslip().args(&args).output();
    (out.code(), out.stdout_text(), out.stderr_text())
}

#[test]
fn a_failed_check_is_exit_1_with_the_reason_and_no_figures() {
    let cases: [(&[&str], &str); 4] = [
        (
            // Table 4 settles in 2 periods of 106 steps: ten measured need more.
            &["max_steps=1000", "window_periods=10"],
            "needs more than 1000 integration steps",
        ),
        (
            &["max_events=100", "window_periods=100"],
            "needs more than 100 friction events",
        ),
        (
            &["max_settle_periods=3", "settle_tolerance=1e-12"],
            "not steady after 3 periods",
        ),
        (&["energy_tolerance=1e-9"], "energy balance fails"),
    ];
    for (sets, why) in cases {
        let (status, out, err) = failing_simulate(sets);
        assert_eq!(status, Some(1), "{sets:?}: {err}");
        assert!(err.contains(why), "{sets:?}: {err}");
        assert!(out.is_empty(), "{sets:?}: no figures on stdout: {out}");
    }
}

#[test]
fn evaluate_reports_a_failed_check_as_an_error_object() {
    let lines =
        b"{\"max_steps\": 1000, \"window_periods\": 10}\n{}\n{\"energy_tolerance\": 1e-9}\n";
    let out = stickslip().args(["evaluate"]).stdin(lines).output();
    out.assert_exit(1);
    let rows: Vec<serde_json::Value> = out
        .stdout_text()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 3);
    let e0 = rows[0]["error"].as_str().unwrap();
    assert!(
        e0.contains("line 1") && e0.contains("needs more than"),
        "{e0}"
    );
    assert!(rows[1]["mean_velocity"].as_f64().unwrap() > 0.0);
    let e2 = rows[2]["error"].as_str().unwrap();
    assert!(e2.contains("energy balance fails"), "{e2}");
    assert!(rows[2].get("mean_velocity").is_none());
}

#[test]
fn a_failed_sweep_row_carries_its_reason_and_no_number() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("s");
    let out = stickslip()
        .args([
            "sweep",
            "key",
            "--key",
            "frequency",
            "--from",
            "1000",
            "--to",
            "9306",
            "--steps",
            "2",
            // 1 kHz (990 steps a period) needs about 3,000 steps, Table 4's 9.3 kHz (106 a
            // period) about 530.
            "--set",
            "max_steps=1000",
            "--out",
            out_dir.to_str().unwrap(),
        ])
        .output();
    let csv = std::fs::read_to_string(out_dir.join("sweep.csv")).unwrap_or_default();
    assert_eq!(out.code(), Some(1), "{}\n{csv}", out.stderr_text());
    let said = out.stdout_text() + &out.stderr_text();
    assert!(said.contains("1 failed"), "{said}");
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 3, "{csv}");
    assert!(rows[1].contains("needs more than 1000"), "{csv}");
    assert!(!csv.to_lowercase().contains("nan"), "{csv}");
    assert!(
        rows[2].ends_with(','),
        "an evaluated row has an empty error: {csv}"
    );
}

#[test]
fn plan_counts_failed_evaluations_as_out_of_reach() {
    let out = stickslip()
        .args([
            "plan",
            "--velocity",
            "0.05mm/s",
            "--set",
            "energy_tolerance=1e-9",
            "--json",
        ])
        .output();
    out.assert_exit(1);
    let v: serde_json::Value = serde_json::from_str(out.stdout_text().trim()).unwrap();
    assert_eq!(v["reachable"], false, "{v}");
}

#[test]
fn a_cancelled_run_stops_with_cancelled() {
    let flag = Arc::new(AtomicBool::new(true));
    let r = evaluate_cancellable(&Design::table4(), &flag);
    assert_eq!(r.unwrap_err(), EvalError::Sim(SimError::Cancelled));
    flag.store(false, std::sync::atomic::Ordering::Relaxed);
    assert_eq!(
        evaluate_cancellable(&Design::table4(), &flag).unwrap(),
        evaluate(&Design::table4()).unwrap()
    );
}

/// The weight on the main contact, the scale of normal forces.
fn weight(d: &Design) -> f64 {
    (d.robot.main_mass + d.robot.vertical_mass) * d.robot.gravity
}

/// Runs `f` on a pool of its own, so that these long parallel tests never hold up the explorer
/// tests' workers on rayon's global pool (which would make those depend on scheduling).
fn own_pool<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .build()
        .expect("a thread pool")
        .install(f)
}

#[test]
fn a_run_cancelled_midway_stops_with_cancelled() {
    // A long run: at least 100,000 periods of settling (about ten million steps, seconds).
    let mut d = Design::table4();
    d.simulation.min_settle_periods = 100_000.0;
    let flag = Arc::new(AtomicBool::new(false));
    let worker = {
        let flag = flag.clone();
        std::thread::spawn(move || evaluate_cancellable(&d, &flag))
    };
    std::thread::sleep(std::time::Duration::from_millis(20));
    flag.store(true, std::sync::atomic::Ordering::Relaxed);
    let result = worker.join().expect("no panic");
    assert_eq!(result.unwrap_err(), EvalError::Sim(SimError::Cancelled));
}

#[test]
fn every_design_of_the_verified_region_evaluates_and_closes_its_energy_balance() {
    let designs = verified_region(2000, 3);
    let failures: Vec<String> = own_pool(|| {
        designs
            .par_iter()
            .enumerate()
            .filter_map(|(i, d)| match evaluate(d) {
                Err(e) => Some(format!("design {i}: {e}")),
                Ok(e) => {
                    // N_min of the steady state in closed form: the vertical part is linear.
                    let closed = steady_min_normal_force(d);
                    let scale = weight(d).max(closed.abs());
                    let off = (e.min_normal_force - closed).abs() / scale;
                    (off > 1e-3 || !e.settled || e.energy.residual.abs() > 1e-3)
                        .then(|| format!("design {i}: N_min off by {off:.1e}, {e:?}"))
                }
            })
            .collect()
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A reference run: 8× finer steps, a 10⁴ times tighter settling, an 8-orbit window.
fn reference(d: &Design) -> Design {
    let mut r = *d;
    r.simulation.steps_per_cycle *= 8.0;
    r.simulation.settle_tolerance = 1e-9;
    r.simulation.min_settle_periods = 20.0;
    r.simulation.window_periods = 8.0;
    r.simulation.max_settle_periods = 1e6;
    r.simulation.max_steps = 1e10;
    r
}

#[test]
fn the_verified_region_agrees_with_a_refined_reference() {
    let designs = verified_region(80, 2);
    let failures: Vec<String> = own_pool(|| {
        designs
            .par_iter()
            .enumerate()
            .filter_map(|(i, d)| {
                let (a, b) = (evaluate(d).unwrap(), evaluate(&reference(d)).unwrap());
                let v_scale = b.mean_velocity.abs().max(1e-6);
                let dv = (a.mean_velocity - b.mean_velocity).abs() / v_scale;
                let dp = (a.mean_power - b.mean_power).abs() / b.mean_power;
                let dn = (a.min_normal_force - b.min_normal_force).abs()
                    / weight(d).max(b.min_normal_force.abs());
                (dv > 5e-3 || dp > 5e-3 || dn > 1e-3)
                    .then(|| format!("design {i}: v {dv:.1e}, P {dp:.1e}, N {dn:.1e}"))
            })
            .collect()
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Sawtooth, trapezoid and Fourier drives (the waveform box) against the same refined reference
/// and bars as the verified region's: exact between the corners of a piecewise-linear drive
/// and with every harmonic carried, the grid's fineness moves nothing beyond them; and each
/// window's energy balance closes with the new waveforms' input work.
#[test]
fn the_waveform_box_agrees_with_a_refined_reference() {
    let designs = waveform_box(60, 4);
    let worst = std::sync::Mutex::new([0.0f64; 4]);
    let failures: Vec<String> = own_pool(|| {
        designs
            .par_iter()
            .enumerate()
            .filter_map(|(i, d)| {
                let (a, b) = match (evaluate(d), evaluate(&reference(d))) {
                    (Ok(a), Ok(b)) => (a, b),
                    (a, b) => return Some(format!("design {i}: {a:?} / {b:?}")),
                };
                let v_scale = b.mean_velocity.abs().max(1e-6);
                let dv = (a.mean_velocity - b.mean_velocity).abs() / v_scale;
                let dp = (a.mean_power - b.mean_power).abs() / b.mean_power;
                let dn = (a.min_normal_force - b.min_normal_force).abs()
                    / weight(d).max(b.min_normal_force.abs());
                let residual = a.energy.residual.abs().max(b.energy.residual.abs());
                let mut w = worst.lock().expect("no panic holds it");
                for (w, x) in w.iter_mut().zip([dv, dp, dn, residual]) {
                    *w = w.max(x);
                }
                (dv > 5e-3 || dp > 5e-3 || dn > 1e-3 || residual > 1e-3).then(|| {
                    format!("design {i}: v {dv:.1e}, P {dp:.1e}, N {dn:.1e}, energy {residual:.1e}")
                })
            })
            .collect()
    });
    let [v, p, n, e] = *worst.lock().expect("no panic holds it");
    eprintln!("waveform box, worst: v {v:.1e}, P {p:.1e}, N {n:.1e}, energy {e:.1e}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The default settling (Newton's, with Anderson and speculative windows) against a reference
/// that settles the plain way, with 8× finer steps, 1e-10 settling and an 8-period window
/// (period-2 orbits measured whole: 8 is even), over the 400 seeded box designs, 40 with a long
/// stick phase and 40 near lift-off; and the energy balance of every window.
#[test]
fn accelerated_settling_agrees_with_a_plain_refined_reference_across_the_box() {
    let sticking = long_stick(40, 21);
    assert_eq!(sticking.len(), 40, "enough long-stick designs in the draw");
    let lifting = near_lift_off(40, 22);
    let designs: Vec<Design> = paper_box(400, 1)
        .into_iter()
        .chain(sticking)
        .chain(lifting.iter().copied())
        .collect();
    for d in &lifting {
        let n = steady_min_normal_force(d);
        assert!(n > 0.0 && n < 0.02, "near lift-off: N_min {n}");
    }
    let failures: Vec<String> = own_pool(|| {
        designs
            .par_iter()
            .enumerate()
            .filter_map(|(i, d)| {
                let mut r = reference(d);
                r.simulation.settle_tolerance = 1e-10;
                let a = evaluate(d).unwrap();
                let b = evaluate_with(&r, Start::SteadyGuess, Settle::Plain).unwrap();
                let v_scale = b.mean_velocity.abs().max(1e-6);
                let dv = (a.mean_velocity - b.mean_velocity).abs() / v_scale;
                let dp = (a.mean_power - b.mean_power).abs() / b.mean_power;
                let dn = (a.min_normal_force - b.min_normal_force).abs()
                    / weight(d).max(b.min_normal_force.abs());
                // The window's rule of degree 5 closes the energy balance to 4e-6 here
                // (Simpson's rule on twice the steps left up to 7e-5).
                let de = a.energy.residual.abs();
                (dv > 5e-3 || dp > 5e-3 || dn > 1e-3 || de > 1e-5).then(|| {
                    format!("design {i}: v {dv:.1e}, P {dp:.1e}, N {dn:.1e}, energy {de:.1e}")
                })
            })
            .collect()
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn evaluations_are_bit_identical_on_one_thread_and_two() {
    let designs = paper_box(40, 1);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool")
            .install(|| designs.par_iter().map(evaluate).collect::<Vec<_>>())
    };
    assert_eq!(on(1), on(2));
}

#[test]
fn plans_suggested_command_runs_the_planned_robot() {
    let out = stickslip()
        .args(["plan", "--velocity", "0.05mm/s", "--set", "main_mass=0.06"])
        .output();
    out.assert_exit(0);
    let text = out.stdout_text();
    let line = text.lines().find(|l| l.starts_with("use it")).unwrap();
    let command = line.trim_start_matches("use it").trim();
    assert!(command.contains("main_mass=0.06"), "{command}");
    // Run the suggestion as a user would paste it, through the shell.
    let shell = command.replacen("stickslip", BIN, 1);
    let sim = Run::new("sh")
        .args(["-c", &format!("{shell} --json")])
        .output();
    sim.assert_success();
    let v: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let speed = v["mean_velocity"].as_f64().unwrap();
    assert!((speed - 0.05e-3).abs() < 1e-3 * 0.05e-3, "{speed}");
}
