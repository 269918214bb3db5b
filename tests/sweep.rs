//! The paper's sweeps and the drive planner: physics of the sweeps, valid SVG plots, the plan's
//! answer checked by simulating it again, and clear errors for bad ranges.

use std::f64::consts::PI;
use std::process::Command;
use stickslip::dynamics::steady_min_normal_force;
use stickslip::plan::{plan, Limits, Plan};
use stickslip::sweep::{run, Axis};
use stickslip::Design;

fn figures(points: &[stickslip::sweep::Point]) -> Vec<stickslip::Evaluation> {
    points
        .iter()
        .map(|p| p.result.clone().expect("simulation runs"))
        .collect()
}

#[test]
fn friction_sweep_starts_at_rest() {
    let axis = Axis::linear("friction_coefficient", 0.0, 1.0, 11).unwrap();
    let e = figures(&run(&Design::table4(), &[axis], &|| {}));
    assert!(
        e[0].mean_velocity.abs() < 1e-6 * e[5].mean_velocity,
        "v(mu=0) = {}",
        e[0].mean_velocity
    );
    assert!(e[5].mean_velocity > 0.0);
    // P grows with mu (Fig. 18).
    assert!(e[10].mean_power > e[5].mean_power && e[5].mean_power > e[1].mean_power);
}

#[test]
fn phase_sweep_is_antisymmetric() {
    let axis = Axis::linear("phase", 0.0, 2.0 * PI, 37).unwrap();
    let e = figures(&run(&Design::table4(), &[axis], &|| {}));
    let scale = e.iter().map(|x| x.mean_velocity.abs()).fold(0.0, f64::max);
    for i in 0..18 {
        let (a, b) = (&e[i], &e[i + 18]);
        assert!(
            (a.mean_velocity + b.mean_velocity).abs() < 1e-4 * scale,
            "phase index {i}"
        );
        assert!((a.mean_power - b.mean_power).abs() < 1e-4 * a.mean_power);
    }
}

#[test]
fn separated_points_agree_with_the_closed_form() {
    let axes = [
        Axis::list("amplitude", vec![20.0, 60.0, 100.0, 160.0]).unwrap(),
        Axis::linear("frequency", 5e3, 20e3, 16).unwrap(),
    ];
    let points = run(&Design::table4(), &axes, &|| {});
    let mut separated = 0;
    for p in &points {
        let mut d = Design::table4();
        d.drive.amplitude = p.values[0];
        d.drive.frequency = p.values[1];
        let e = p.result.as_ref().unwrap();
        assert_eq!(
            e.separated,
            steady_min_normal_force(&d) <= 0.0,
            "{:?}",
            p.values
        );
        separated += usize::from(e.separated);
    }
    assert!(separated > 0 && separated < points.len());
}

fn stickslip(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_stickslip"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn frequency_amplitude_sweep_writes_csv_and_valid_svg_with_a_series_per_amplitude() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = stickslip(&[
        "sweep",
        "frequency-amplitude",
        "--steps",
        "13",
        "--out",
        out,
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let csv = std::fs::read_to_string(dir.path().join("sweep.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "amplitude,frequency,mean_velocity,mean_power,min_normal_force,separated,error"
    );
    assert_eq!(csv.lines().count(), 1 + 8 * 13);
    for file in ["velocity.svg", "power.svg", "min_normal_force.svg"] {
        let svg = std::fs::read_to_string(dir.path().join(file)).unwrap();
        let doc = roxmltree::Document::parse(&svg)
            .unwrap_or_else(|e| panic!("{file} is not valid SVG: {e}"));
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        let lines = doc
            .descendants()
            .filter(|n| n.tag_name().name() == "polyline")
            .count();
        assert!(lines >= 8, "{file}: {lines} polylines");
        let texts: Vec<&str> = doc.descendants().filter_map(|n| n.text()).collect();
        for v in [20, 40, 60, 80, 100, 120, 140, 160] {
            assert!(
                texts.iter().any(|t| t.trim() == format!("{v} V")),
                "{file}: no series {v} V"
            );
        }
        assert!(
            texts.iter().any(|t| t.contains("frequency f (kHz)")),
            "{file}: no axis unit"
        );
        assert!(
            texts.iter().any(|t| t.contains("separated")),
            "{file}: separated points not marked"
        );
    }
}

#[test]
fn bad_ranges_get_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let out = out.to_str().unwrap();
    let cases: [(&[&str], &str); 4] = [
        (
            &["sweep", "phase", "--from", "3", "--to", "1", "--out", out],
            "--from 3 must be below --to 1",
        ),
        (
            &["sweep", "friction", "--steps", "0", "--out", out],
            "at least 2 steps",
        ),
        (&["sweep", "key", "--out", out], "needs --key"),
        (
            &[
                "sweep",
                "key",
                "--key",
                "main_mass",
                "--from",
                "-1",
                "--to",
                "0.1",
                "--out",
                out,
            ],
            "main_mass",
        ),
    ];
    for (args, needle) in cases {
        let r = stickslip(args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            !dir.path().join("x").exists(),
            "nothing written on bad input"
        );
    }
}

#[test]
fn the_plan_reaches_the_velocity_without_separation() {
    for target in [0.05e-3, -0.03e-3] {
        let Plan::Reached(d) = plan(&Design::table4(), target, &Limits::default()) else {
            panic!("{target} should be reachable");
        };
        let mut check = Design::table4();
        check.drive.amplitude = d.amplitude;
        check.drive.frequency = d.frequency;
        check.drive.phase = d.phase;
        let e = stickslip::evaluate(&check).unwrap();
        assert!(
            (e.mean_velocity - target).abs() < 0.01 * target.abs(),
            "{} vs {target}",
            e.mean_velocity
        );
        assert!(!e.separated && e.min_normal_force > 0.0);
        assert!(d.amplitude <= 160.0);
    }
}

#[test]
fn an_unreachable_velocity_is_reported_with_the_fastest_reachable() {
    let r = stickslip(&["plan", "--velocity", "5mm/s", "--max-amplitude", "60"]);
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("out of reach") && err.contains("fastest forward drive"),
        "{err}"
    );
    let r = stickslip(&["plan", "--velocity", "0.05"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("unit"));
}
