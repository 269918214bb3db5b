//! The paper's sweeps and the drive planner: physics of the sweeps, valid SVG plots, the plan's
//! answer checked by simulating it again, and clear errors for bad ranges.

use crate::support::stickslip;
use std::f64::consts::PI;
use stickslip::dynamics::steady_min_normal_force;
use stickslip::plan::{plan, Limits, Plan};
use stickslip::sweep::{chains, run, run_rows, Axis, Options, Row, RowFigures, Starts, CHAIN};
use stickslip::Design;

fn figures(points: &[stickslip::sweep::Point]) -> Vec<stickslip::Evaluation> {
    points
        .iter()
        .map(|p| p.result.clone().expect("simulation runs"))
        .collect()
}

/// Fig. 17: v̄ rises from 0 to its largest value as soon as there is any friction (the steady
/// drift is where the mean friction force vanishes, whatever its size, while both contacts
/// slide), stays nearly flat, then falls as friction holds M back; P̄ grows with μ (Fig. 18).
#[test]
fn friction_sweep_is_flat_near_zero_and_falls_beyond() {
    let axis = Axis::linear("friction_coefficient", 1e-4, 1.0, 11).unwrap();
    let e = figures(&run(&Design::table4(), &[axis], &|| {}));
    let v = |i: usize| e[i].mean_velocity;
    assert!(
        v(0) > 0.0 && (v(0) - v(1)).abs() < 0.1 * v(1),
        "{} {}",
        v(0),
        v(1)
    );
    assert!(v(10) < 0.7 * v(5) && v(5) > 0.0, "{} {}", v(10), v(5));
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

#[test]
fn frequency_amplitude_sweep_writes_csv_and_valid_svg_with_a_series_per_amplitude() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = stickslip()
        .args([
            "sweep",
            "frequency-amplitude",
            "--steps",
            "13",
            "--out",
            out,
        ])
        .output();
    run.assert_success();
    let csv = std::fs::read_to_string(dir.path().join("sweep.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "amplitude,frequency,mean_velocity,mean_power,min_normal_force,separated,settle_periods,error"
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
        let r = stickslip().args(args).output();
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = r.stderr_text();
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
    let r = stickslip()
        .args(["plan", "--velocity", "5mm/s", "--max-amplitude", "60"])
        .output();
    r.assert_exit(1);
    let err = r.stderr_text();
    assert!(
        err.contains("out of reach") && err.contains("fastest forward drive"),
        "{err}"
    );
    // A bare number is m/s: 0.05 m/s is far out of reach, not a missing unit.
    stickslip()
        .args(["plan", "--velocity", "0.05"])
        .output()
        .assert_exit(1);
    let r = stickslip().args(["plan", "--velocity", "0mm/s"]).output();
    r.assert_exit(2);
    r.assert_stderr_contains("not zero");
}

/// The paper's frequency × amplitude grid (61 × 8) around Table 4.
fn frequency_amplitude() -> [Axis; 2] {
    let amplitudes = (1..=8).map(|i| 20.0 * i as f64).collect();
    [
        Axis::list("amplitude", amplitudes).unwrap(),
        Axis::linear("frequency", 5e3, 20e3, 61).unwrap(),
    ]
}

fn rows(axes: &[Axis], starts: Starts, u: Option<&stickslip::robust::Uncertainty>) -> Vec<Row> {
    let options = Options {
        shard: None,
        uncertainty: u,
        starts,
    };
    run_rows(&Design::table4(), axes, &options, &|| {})
}

fn ok(r: &Row) -> &RowFigures {
    r.result.as_ref().expect("every point evaluates")
}

/// Whether a warm figure agrees with the cold one within the box accuracy test's tolerances:
/// 0.5 % v̄ (of at least a thousandth of Table 4's), 0.5 % P̄, 0.1 % N_min.
fn agree(warm: [f64; 3], cold: [f64; 3]) -> bool {
    let v_scale = cold[0].abs().max(1e-3 * 0.0776e-3);
    (warm[0] - cold[0]).abs() < 5e-3 * v_scale
        && (warm[1] - cold[1]).abs() < 5e-3 * cold[1].abs()
        && (warm[2] - cold[2]).abs() < 1e-3 * cold[2].abs()
}

#[test]
fn a_warm_sweep_agrees_with_the_cold_one_and_settles_in_fewer_periods() {
    let axes = frequency_amplitude();
    let (warm, cold) = (
        rows(&axes, Starts::Warm, None),
        rows(&axes, Starts::Cold, None),
    );
    assert_eq!(warm.len(), 61 * 8);
    for (w, c) in warm.iter().zip(&cold) {
        assert_eq!(w.values, c.values);
        let (w, c) = (ok(w), ok(c));
        let figures = |e: &RowFigures| [e.mean_velocity, e.mean_power, e.min_normal_force];
        assert!(agree(figures(w), figures(c)), "{w:?} vs {c:?}");
        assert_eq!(w.separated, c.separated);
    }
    // Each chain's first point starts cold, so it is the cold point bit for bit.
    for r in chains(&axes, CHAIN) {
        assert_eq!(warm[r.start], cold[r.start]);
        assert!(r.len() <= CHAIN);
    }
    let periods = |rows: &[Row]| rows.iter().map(|r| ok(r).settle_periods).sum::<u64>();
    // On this grid warm points settle in 2.71 periods on average, cold ones (from the steady
    // guess with its drift) in 3.17; before the drift, cold ones took 5.6.
    let (pw, pc) = (periods(&warm), periods(&cold));
    assert!(pw * 10 < pc * 9, "warm {pw} settle periods, cold {pc}");
}

#[test]
fn a_warm_sweep_is_the_same_on_one_thread_and_two() {
    let axes = [Axis::linear("phase", 0.0, 2.0 * PI, 19).unwrap()];
    let u = stickslip::robust::from_preset(
        "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\nsamples = 4\n",
        "u.toml",
    )
    .unwrap()
    .unwrap();
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| rows(&axes, Starts::Warm, Some(&u)))
    };
    let one = on(1);
    assert_eq!(one, on(2));
    // The band's samples start warm too, and agree with cold starts.
    let cold = rows(&axes, Starts::Cold, Some(&u));
    for (w, c) in one.iter().zip(&cold) {
        let (wb, cb) = (ok(w).band.unwrap(), ok(c).band.unwrap());
        for stat in ["mean", "p05", "p95"] {
            let of = |b: &stickslip::sweep::RowBand| {
                stickslip::sweep::BAND_FIGURES.map(|f| b.get(f, stat).unwrap())
            };
            assert!(agree(of(&wb), of(&cb)), "{stat}: {wb:?} vs {cb:?}");
        }
        assert_eq!(wb.separation_probability, cb.separation_probability);
    }
    // A phase step turns the orbit, so the neighbour's steady state is no nearer than the
    // steady guess: the warm start settles in about as many periods as the cold one (54 and
    // 53 over these 19 points), not more than one more a point.
    let periods = |rows: &[Row]| rows.iter().map(|r| ok(r).settle_periods).sum::<u64>();
    assert!(
        periods(&one) <= periods(&cold) + one.len() as u64,
        "{} vs {}",
        periods(&one),
        periods(&cold)
    );
}
