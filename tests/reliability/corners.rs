//! The corners of the verified region and designs drawn from all of it, against a refined
//! reference: each evaluation agrees with it or fails, never a wrong number.
//!
//! The suite checks a seeded sample; the full check (all 2¹⁰ corners and 2,000 region designs)
//! is `STICKSLIP_CORNERS=all cargo test --release --test reliability corners -- --nocapture`
//! (docs/accuracy.md gives its figures).

use rayon::prelude::*;
use stickslip::metrics::{evaluate, Evaluation};
use stickslip::Design;
use stickslip_test_support::fixtures::{region_corner, verified_region};

/// The reference: 8× finer steps, settled 10⁴ times tighter after at least 20 periods, a window
/// 4× longer. (At 1e-11 some corners' vertical motion, stiff and heavily damped, changes by
/// rounding more than the plain rule allows, and the reference never settles.)
fn reference(d: &Design) -> Design {
    let mut r = *d;
    r.simulation.steps_per_cycle *= 8.0;
    r.simulation.settle_tolerance = 1e-9;
    r.simulation.min_settle_periods = 20.0;
    r.simulation.window_periods *= 4.0;
    // Work enough for 10⁵ periods of most designs, not for stiff corners that never settle to
    // the tighter tolerance (they have no reference, which the check reports).
    r.simulation.max_settle_periods = 1e5;
    r.simulation.max_steps = 3e8;
    r.simulation.max_events = 1e8;
    r
}

/// How far `a` is from the reference `b`: `None` within 0.5 % v̄ (or 1e-9 m/s), 0.5 % P̄ (or
/// 1e-6 of the input power: a contact on the edge of breaking away slides for a shrinking
/// moment each period as it settles, and stopping at the tolerance leaves P̄ at 2.6e-10 of the
/// input where the reference has 0), and, in N_min, 0.1 % of the weight on the main contact or of N_min itself where
/// that is larger (a vertical stack that lifts M off with 10⁴ times its weight sets the scale
/// of the normal force, and its N_min is known to the settling tolerance of that scale).
fn disagreement(d: &Design, a: &Evaluation, b: &Evaluation) -> Option<String> {
    let weight = (d.robot.main_mass + d.robot.vertical_mass) * d.robot.gravity;
    let weight = weight.max(b.min_normal_force.abs());
    let dv = (a.mean_velocity - b.mean_velocity).abs() / (5e-3 * b.mean_velocity.abs()).max(1e-9);
    let dp = (a.mean_power - b.mean_power).abs()
        / (5e-3 * b.mean_power.abs()).max(1e-6 * b.input_power.abs());
    let dn = (a.min_normal_force - b.min_normal_force).abs() / (1e-3 * weight);
    (dv > 1.0 || dp > 1.0 || dn > 1.0).then(|| {
        format!(
            "v {:.6e} vs {:.6e}, P {:.6e} vs {:.6e}, N {:.6e} vs {:.6e} ({} settle periods)",
            a.mean_velocity,
            b.mean_velocity,
            a.mean_power,
            b.mean_power,
            a.min_normal_force,
            b.min_normal_force,
            a.settle_periods
        )
    })
}

/// What checking `d` found.
enum Outcome {
    Agrees,
    /// The evaluation failed: an error, not a number.
    Failed(String),
    /// The reference could not be computed.
    NoReference(String),
    Wrong(String),
}

fn check(d: &Design) -> Outcome {
    let a = match evaluate(d) {
        Ok(a) => a,
        Err(e) => return Outcome::Failed(e.to_string()),
    };
    let b = match evaluate(&reference(d)) {
        Ok(b) => b,
        Err(e) => return Outcome::NoReference(e.to_string()),
    };
    let dissipated = [
        a.energy.friction_main,
        a.energy.friction_aux,
        a.energy.damper,
    ];
    if dissipated.iter().any(|&e| e < 0.0) || a.mean_power < 0.0 {
        return Outcome::Wrong(format!("a negative dissipation: {:?}", a.energy));
    }
    match disagreement(d, &a, &b) {
        Some(why) => Outcome::Wrong(why),
        None => Outcome::Agrees,
    }
}

/// Checks every design and returns the report of each that is wrong, failed or has no
/// reference, printing the counts.
fn check_all(label: &str, designs: &[Design]) -> (Vec<String>, Vec<String>) {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let outcomes: Vec<Outcome> = designs
        .par_iter()
        .map(|d| {
            let o = check(d);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if n.is_multiple_of(100) {
                eprintln!("{label}: {n} of {} checked", designs.len());
            }
            o
        })
        .collect();
    let (mut wrong, mut other) = (Vec::new(), Vec::new());
    for (i, (o, d)) in outcomes.iter().zip(designs).enumerate() {
        match o {
            Outcome::Agrees => {}
            Outcome::Wrong(w) => wrong.push(format!("{label} {i}: {w}\n  {d:?}")),
            Outcome::Failed(e) => other.push(format!("{label} {i} failed: {e}")),
            Outcome::NoReference(e) => other.push(format!("{label} {i} has no reference: {e}")),
        }
    }
    eprintln!(
        "{label}: {} designs, {} wrong, {} failed or without reference",
        designs.len(),
        wrong.len(),
        other.len()
    );
    (wrong, other)
}

#[test]
fn the_region_corners_agree_with_a_refined_reference_or_fail() {
    let all = std::env::var("STICKSLIP_CORNERS").is_ok_and(|v| v == "all");
    let corners: Vec<Design> = match all {
        true => (0..1024).map(region_corner).collect(),
        false => (0..1024).step_by(16).map(region_corner).collect(),
    };
    let region = verified_region(if all { 2000 } else { 32 }, 26);
    let (mut wrong, mut other) = check_all("corner", &corners);
    let (w, o) = check_all("region", &region);
    wrong.extend(w);
    other.extend(o);
    for line in &other {
        eprintln!("{line}");
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// The audit's corner: μ 0.05 on a light, stiff robot at 50 kHz, whose drift contracts by 0.2 %
/// a period. Settling stopped after 3,130 periods at v̄ 3.7827e-7 m/s, 8.8 % above the steady
/// 3.4767e-7: Newton refused the step that slow a mode needs as too far, and the bound it left
/// for the plain rule measured the state only, not the step per period.
#[test]
fn a_slowly_drifting_corner_settles_to_its_steady_velocity() {
    let mut d = Design::table4();
    for (key, value) in [
        ("main_mass", 0.01),
        ("horizontal_mass", 0.059263487198968685),
        ("vertical_mass", 0.0005),
        ("stiffness", 1e11),
        ("damping", 63.9682940687256),
        ("voltage_coefficient", 6.903811099674755),
        ("friction_coefficient", 0.05),
        ("gravity", 2.4040408561852096),
        ("frequency", 50000.0),
        ("phase", 0.022497240890596255),
        ("horizontal_amplitude", 200.0),
        ("vertical_amplitude", 1.0),
    ] {
        d.set(key, value).unwrap();
    }
    let (a, b) = (evaluate(&d).unwrap(), evaluate(&reference(&d)).unwrap());
    assert!(
        disagreement(&d, &a, &b).is_none(),
        "{}",
        disagreement(&d, &a, &b).unwrap()
    );
    assert!((b.mean_velocity - 3.4767e-7).abs() < 1e-10, "{b:?}");
}

/// Designs on the edge of what the engine resolves, each of which failed instead of giving its
/// number: friction down to the region's 1e-4 (ran to the work limit below 1e-5), drives of 1e-15 to 1e-9 V (failed the
/// energy balance), and no horizontal drive on a robot that lifts off (failed as degenerate).
#[test]
fn edge_designs_of_the_region_give_their_numbers() {
    let table4 = |key: &str, value: f64| {
        let mut d = Design::table4();
        d.set(key, value).unwrap();
        d
    };
    let mut designs: Vec<(String, Design)> = Vec::new();
    for mu in [1e-4, 1e-3, 1e-2] {
        designs.push((format!("mu {mu}"), table4("friction_coefficient", mu)));
    }
    for volts in [1e-15, 1e-12, 1e-9] {
        designs.push((format!("V {volts}"), table4("amplitude", volts)));
    }
    let mut lifting = region_corner(0);
    for (key, value) in [
        ("stiffness", 1e8),
        ("damping", 10.0),
        ("voltage_coefficient", 10.0),
        ("gravity", 25.0),
        ("friction_coefficient", 1.5),
        ("horizontal_amplitude", 0.0),
        ("vertical_amplitude", 177.0),
    ] {
        lifting.set(key, value).unwrap();
    }
    designs.push(("lift-off, no horizontal drive".into(), lifting));
    for (label, d) in &designs {
        let e = evaluate(d).unwrap_or_else(|e| panic!("{label}: {e}"));
        assert!(e.settle_periods < 100, "{label}: {e:?}");
        assert!(
            e.mean_power >= 0.0 && e.energy.damper >= 0.0,
            "{label}: {e:?}"
        );
    }
    // No drive moves nothing; friction's size does not set the steady drift (its balance does).
    let e = evaluate(&designs[6].1).unwrap();
    assert!(e.separated && e.mean_velocity.abs() < 1e-20, "{e:?}");
    let v = |i: usize| evaluate(&designs[i].1).unwrap().mean_velocity;
    assert!((v(0) - v(2)).abs() < 1e-2 * v(2).abs(), "{} {}", v(0), v(2));
}
