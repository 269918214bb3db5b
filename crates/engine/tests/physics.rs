//! The checks of model.md: reference values, symmetries, conservation, the closed-form normal
//! force, the energy balance, convergence and independence of the window and the start.

use std::f64::consts::PI;
use stickslip_engine::dynamics::{steady_min_normal_force, Start};
use stickslip_engine::fixtures::{heavy, paper_box as box_designs};
use stickslip_engine::metrics::{evaluate, evaluate_from, evaluate_keeping_state, Evaluation};
use stickslip_engine::trace::time_response;
use stickslip_engine::Design;

fn eval(d: &Design) -> Evaluation {
    evaluate(d).expect("simulation runs")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn table4_reproduces_reference_values() {
    let e = eval(&Design::table4());
    assert!(
        rel(e.mean_velocity, 0.0776e-3) < 0.01,
        "v = {}",
        e.mean_velocity
    );
    assert!(rel(e.mean_power, 0.0731e-3) < 0.01, "P = {}", e.mean_power);
    assert!(
        rel(e.min_normal_force, 0.2956) < 0.01,
        "N = {}",
        e.min_normal_force
    );
    assert!(!e.separated && e.settled);
}

/// Without friction momentum is conserved, so every drift is a steady state and v̄ would be
/// whatever the start gave: μ = 0 is outside the region, and the least μ gives the limit.
#[test]
fn no_friction_is_outside_the_region() {
    let mut d = Design::table4();
    let err = d.set("friction_coefficient", 0.0).unwrap_err();
    assert!(err.to_string().contains("friction_coefficient"), "{err}");
    d.set("friction_coefficient", 1e-4).unwrap();
    assert!(eval(&d).mean_velocity > 0.5 * eval(&Design::table4()).mean_velocity);
}

#[test]
fn no_vertical_drive_means_no_net_motion() {
    for base in [Design::table4(), heavy()] {
        let mut d = base;
        d.drive.vertical_amplitude = Some(0.0);
        let e = eval(&d);
        assert!(
            e.mean_velocity.abs() < 1e-5 * 0.0776e-3,
            "v = {}",
            e.mean_velocity
        );
        assert!(e.mean_power > 0.0, "the contacts still slide and heat");
    }
}

#[test]
fn shifting_phase_by_pi_reverses_motion_only() {
    for (i, base) in box_designs(6, 7)
        .into_iter()
        .chain([Design::table4()])
        .enumerate()
    {
        let mut d = base;
        let a = eval(&d);
        d.drive.phase += PI;
        let b = eval(&d);
        let scale = a.mean_velocity.abs().max(1e-9);
        assert!(
            (a.mean_velocity + b.mean_velocity).abs() < 1e-4 * scale,
            "design {i}: {} vs {}",
            a.mean_velocity,
            b.mean_velocity
        );
        assert!(rel(b.mean_power, a.mean_power) < 1e-4, "design {i}");
        assert!(
            rel(b.min_normal_force, a.min_normal_force) < 1e-6,
            "design {i}"
        );
    }
}

#[test]
fn min_normal_force_matches_closed_form() {
    for (i, d) in box_designs(20, 3)
        .iter()
        .chain([&Design::table4(), &heavy()])
        .enumerate()
    {
        let e = eval(d);
        let exact = steady_min_normal_force(d);
        let scale = (d.robot.main_mass + d.robot.vertical_mass) * d.robot.gravity;
        assert!(
            (e.min_normal_force - exact).abs() < 1e-4 * scale,
            "design {i}: {} vs {exact}",
            e.min_normal_force
        );
        assert_eq!(e.separated, exact <= 0.0, "design {i}");
    }
}

#[test]
fn energy_balance_closes_over_steady_periods() {
    for (i, d) in box_designs(20, 5)
        .iter()
        .chain([&Design::table4(), &heavy()])
        .enumerate()
    {
        let e = eval(d);
        let en = e.energy;
        assert!(
            en.residual.abs() < 1e-3,
            "design {i}: residual {}",
            en.residual
        );
        assert!(
            en.steady_residual.abs() < 1e-3,
            "design {i}: steady residual {}",
            en.steady_residual
        );
        assert!(en.friction_main >= 0.0 && en.friction_aux >= 0.0 && en.damper > 0.0);
    }
}

#[test]
fn table4_at_160v_and_20khz_separates() {
    let mut d = Design::table4();
    d.drive.amplitude = 160.0;
    d.drive.frequency = 20e3;
    let e = eval(&d);
    assert!(
        e.separated && e.min_normal_force < 0.0,
        "N_min = {}",
        e.min_normal_force
    );
}

/// The settings of a reference run: four times finer steps, much tighter settling, a longer window.
fn refined(d: &Design) -> Design {
    let mut r = *d;
    r.simulation.steps_per_cycle = 32.0;
    r.simulation.settle_tolerance = 1e-10;
    r.simulation.min_settle_periods = 20.0;
    r.simulation.window_periods = 8.0;
    r
}

#[test]
fn default_settings_are_converged_across_the_box() {
    let designs: Vec<Design> = box_designs(40, 11)
        .into_iter()
        .chain([Design::table4(), heavy()])
        .collect();
    for (i, d) in designs.iter().enumerate() {
        let (a, b) = (eval(d), eval(&refined(d)));
        let v_scale = b.mean_velocity.abs().max(1e-3 * 0.0776e-3);
        assert!(
            (a.mean_velocity - b.mean_velocity).abs() < 5e-3 * v_scale,
            "design {i}: v {} vs {}",
            a.mean_velocity,
            b.mean_velocity
        );
        assert!(
            rel(a.mean_power, b.mean_power) < 5e-3,
            "design {i}: P {} vs {}",
            a.mean_power,
            b.mean_power
        );
        assert!(
            rel(a.min_normal_force, b.min_normal_force) < 1e-3,
            "design {i}: N"
        );
    }
}

#[test]
fn refining_the_step_stops_moving_the_answer() {
    let d = Design::table4();
    let at = |steps: f64| {
        let mut x = refined(&d);
        x.simulation.steps_per_cycle = steps;
        eval(&x)
    };
    let (coarse, mid, fine) = (at(8.0), at(16.0), at(64.0));
    // The stepping is exact, so v barely moves; P and N converge with the window's quadrature
    // and sampling.
    assert!(rel(coarse.mean_velocity, fine.mean_velocity) < 1e-6);
    assert!(
        rel(mid.mean_power, fine.mean_power) <= rel(coarse.mean_power, fine.mean_power) + 1e-12
    );
    assert!(rel(coarse.mean_power, fine.mean_power) < 1e-5);
    assert!(rel(coarse.min_normal_force, fine.min_normal_force) < 1e-5);
    assert!(fine.energy.residual.abs() < coarse.energy.residual.abs());
}

#[test]
fn longer_settling_or_window_changes_nothing() {
    for d in [Design::table4(), heavy()] {
        let base = eval(&d);
        let mut longer = d;
        longer.simulation.min_settle_periods = base.settle_periods as f64 + 50.0;
        longer.simulation.window_periods = 10.0;
        let l = eval(&longer);
        assert!(
            rel(l.mean_velocity, base.mean_velocity) < 1e-4,
            "{} vs {}",
            l.mean_velocity,
            base.mean_velocity
        );
        assert!(rel(l.mean_power, base.mean_power) < 1e-4);
        assert!(rel(l.min_normal_force, base.min_normal_force) < 1e-5);
    }
}

#[test]
fn steady_state_does_not_depend_on_the_start() {
    for d in [
        Design::table4(),
        heavy(),
        Design::named(stickslip_engine::model::Named::Prototype),
    ] {
        let a = evaluate_from(&d, Start::SteadyGuess).unwrap();
        let b = evaluate_from(&d, Start::Rest).unwrap();
        assert!(
            rel(a.mean_velocity, b.mean_velocity) < 1e-4,
            "{} vs {}",
            a.mean_velocity,
            b.mean_velocity
        );
        assert!(rel(a.mean_power, b.mean_power) < 1e-4);
    }
}

#[test]
fn from_rest_the_normal_force_stays_positive_after_the_first_millisecond() {
    let samples = time_response(&Design::table4(), Start::Rest, 3e-3, 2e6).unwrap();
    assert_eq!(samples.len(), 6001);
    let late_min = samples
        .iter()
        .filter(|s| s.t >= 1e-3)
        .map(|s| s.normal_force)
        .fold(f64::INFINITY, f64::min);
    assert!(late_min > 0.0, "N dips to {late_min} after 1 ms");
    // At rest the body weighs (M + mv) g on the substrate.
    let first = samples[0].normal_force;
    assert!(rel(first, (0.050 + 0.0036) * 9.81) < 1e-9, "N(0) = {first}");
    // The robot moves forward on average over the last 2 ms.
    let last = samples.last().unwrap();
    assert!(last.x > samples[2000].x);
}

#[test]
fn stuck_contact_does_not_creep() {
    // A tiny drive cannot overcome static friction: nothing may move at all.
    let mut d = Design::table4();
    d.drive.amplitude = 1e-6;
    let samples = time_response(&d, Start::Rest, 1e-3, 1e5).unwrap();
    for s in &samples {
        assert_eq!(s.x, 0.0);
        assert_eq!(s.u, 0.0);
    }
    let e = eval(&d);
    assert_eq!(e.stick_share_main, 1.0);
    assert_eq!(e.stick_share_aux, 1.0);
    assert_eq!(e.mean_velocity, 0.0);
}

/// A warm start reaches the cold start's steady state. Newton's settling takes a cold start
/// (the steady guess with its drift) to 2–3 periods, so a warm one is not always sooner for a
/// single design (sweeps, where warm starts pay on average, are tested in tests/sweep.rs); it
/// may cost at most the one period a speculation that missed costs.
#[test]
fn a_warm_start_from_a_neighbour_reaches_the_same_steady_state() {
    for d in [Design::table4(), heavy()] {
        let mut near = d;
        near.drive.frequency *= 1.01;
        let (_, steady) = evaluate_keeping_state(&near, Start::SteadyGuess).unwrap();
        let cold = eval(&d);
        let warm = evaluate_from(&d, Start::From(steady)).unwrap();
        assert!(
            rel(warm.mean_velocity, cold.mean_velocity) < 1e-4,
            "{} vs {}",
            warm.mean_velocity,
            cold.mean_velocity
        );
        assert!(rel(warm.mean_power, cold.mean_power) < 1e-4);
        assert!(rel(warm.min_normal_force, cold.min_normal_force) < 1e-6);
        assert!(
            warm.settle_periods <= cold.settle_periods + 1,
            "warm {} periods, cold {}",
            warm.settle_periods,
            cold.settle_periods
        );
    }
}

/// Under almost no friction the centre of mass's drift contracts by 3e-9 a period, and where
/// Newton's steps land depends on their path (μ = 1e-9 ended at v̄ 0.128 mm/s against the
/// 0.0792 that μ = 1e-7 to 1e-4 settle at): friction below the region's 1e-4 is refused, by
/// `--set` and preset alike.
#[test]
fn almost_no_friction_is_refused() {
    let mut d = Design::table4();
    for mu in [1e-9, 1e-5, 9.99e-5] {
        let err = d.set("friction_coefficient", mu).unwrap_err().to_string();
        assert!(err.contains("[0.0001, 1.5]"), "{err}");
    }
    let text = "[robot]\nfriction_coefficient = 1e-9\n";
    assert!(stickslip_engine::model::preset::parse(text, "p.toml").is_err());
}
