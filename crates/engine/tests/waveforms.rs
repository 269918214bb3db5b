//! The oracles of the drive waveforms (docs/model.md, "Drive waveforms"): a Fourier series of
//! the sine alone is the sine; with the vertical stack idle the symmetry of a sine stops the
//! robot, a sawtooth moves it and its mirror image moves it back; time scaling holds for every
//! shape; the corners of a piecewise-linear drive fall where the waveform puts them.

use stickslip_engine::dynamics::{drive, Integrator};
use stickslip_engine::fixtures::{paper_box, waveform_box};
use stickslip_engine::metrics::{evaluate, Evaluation};
use stickslip_engine::model::{Shape, Wave};
use stickslip_engine::Design;

fn eval(d: &Design) -> Evaluation {
    evaluate(d).unwrap_or_else(|e| panic!("{e}: {d:?}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn shaped(mut d: Design, shape: Shape, rise: f64) -> Design {
    d.drive.horizontal_wave.shape = Some(shape);
    d.drive.horizontal_wave.rise = Some(rise);
    d
}

/// `fourier` with only b₁ = 1 (its default) on both stacks is the sine, to rounding. Carried
/// beside a zero higher harmonic, in the longer state of a real Fourier drive, it is the sine
/// to the finer window such a drive is measured on (P̄ and N_min) and to settling (v̄).
#[test]
fn a_fourier_series_of_the_sine_alone_is_the_sine() {
    for d in paper_box(12, 31).into_iter().chain([Design::table4()]) {
        let sine = eval(&d);
        let mut fourier = d;
        fourier.drive.horizontal_wave.shape = Some(Shape::Fourier);
        fourier.drive.vertical_wave.shape = Some(Shape::Fourier);
        let mut longer = fourier;
        longer.drive.horizontal_wave.harmonics[4] = [Some(0.0), Some(1e-300)];
        assert_eq!(drive::dimension(&fourier), 9);
        assert!(drive::dimension(&longer) > 9);
        let weight = (d.robot.main_mass + d.robot.vertical_mass) * d.robot.gravity;
        for (other, settling, window) in [(fourier, 1e-9, 1e-9), (longer, 1e-5, 1e-4)] {
            let e = eval(&other);
            let scale = sine.mean_velocity.abs().max(1e-9);
            let dv = (e.mean_velocity - sine.mean_velocity).abs() / scale;
            assert!(dv < settling, "v off by {dv:.1e}: {d:?}");
            let dp = rel(e.mean_power, sine.mean_power);
            assert!(dp < window, "P off by {dp:.1e}: {d:?}");
            let dn = (e.min_normal_force - sine.min_normal_force).abs() / weight;
            assert!(dn < window, "N off by {dn:.1e}: {d:?}");
        }
    }
}

/// The impact drive: with the vertical stack idle the normal force is constant and the model
/// is symmetric under x → −x, so a sine (odd in its half period) moves nowhere, a sawtooth of
/// rise 0.9 moves the Table 4 robot, and the sawtooth of rise 0.1 (its mirror image, −w₀.₉
/// shifted) moves it back at the same speed. The prototype's bodies weigh the same on either
/// side of the stack (M + mv = mh = 35 g, the same friction limit), so swapping them is a
/// symmetry too and no waveform moves it.
#[test]
fn an_idle_vertical_stack_stops_a_sine_and_a_sawtooth_moves_it_both_ways() {
    let prototype = Design::named(stickslip_engine::model::Named::Prototype);
    for (base, moves) in [(Design::table4(), true), (prototype, false)] {
        let mut d = base;
        d.drive.vertical_amplitude = Some(0.0);
        let sine = eval(&d);
        let forward = eval(&shaped(d, Shape::Sawtooth, 0.9));
        let backward = eval(&shaped(d, Shape::Sawtooth, 0.1));
        assert!(
            sine.mean_velocity.abs() < 1e-12,
            "sine: {}",
            sine.mean_velocity
        );
        if !moves {
            assert!(
                forward.mean_velocity.abs() < 1e-12,
                "{}",
                forward.mean_velocity
            );
            assert!(
                backward.mean_velocity.abs() < 1e-12,
                "{}",
                backward.mean_velocity
            );
            continue;
        }
        assert!(
            forward.mean_velocity.abs() > 1e-7,
            "{}",
            forward.mean_velocity
        );
        assert!(
            rel(-backward.mean_velocity, forward.mean_velocity) < 1e-4,
            "{} against {}",
            backward.mean_velocity,
            forward.mean_velocity
        );
        assert!(rel(backward.mean_power, forward.mean_power) < 1e-4);
    }
}

/// Time scaling: masses / a², damping / a, frequency · a and gravity · a² give the same motion
/// a times faster, so v̄ and P̄ scale by a and N_min stays, for every shape.
#[test]
fn time_scaling_holds_for_every_shape() {
    let a = 1.5;
    let mut designs = waveform_box(9, 17);
    designs.push(Design::table4());
    designs.push(shaped(Design::table4(), Shape::Trapezoid, 0.3));
    for d in designs {
        let mut s = d;
        s.robot.main_mass /= a * a;
        s.robot.horizontal_mass /= a * a;
        s.robot.vertical_mass /= a * a;
        s.robot.damping /= a;
        s.robot.gravity *= a * a;
        s.drive.frequency *= a;
        let (e, f) = (eval(&d), eval(&s));
        let v_scale = e.mean_velocity.abs().max(1e-9);
        assert!(
            (f.mean_velocity - a * e.mean_velocity).abs() < 1e-5 * v_scale,
            "{} against {}: {d:?}",
            f.mean_velocity,
            a * e.mean_velocity
        );
        assert!(rel(f.mean_power, a * e.mean_power) < 1e-5, "{d:?}");
        let weight = (d.robot.main_mass + d.robot.vertical_mass) * d.robot.gravity;
        let n_scale = weight.max(e.min_normal_force.abs());
        assert!(
            (f.min_normal_force - e.min_normal_force).abs() < 1e-6 * n_scale,
            "{d:?}"
        );
    }
}

/// After whole periods with corners on the way, a piecewise-linear drive's values in the
/// state are the waveform's at the period's start, and half a period on the horizontal one is
/// the waveform's at θ = π + φ: the corners were passed where the waveform puts them, and the
/// ramps between them are exact. (At a corner on the period's boundary the slope entry may be
/// either side's until the next step starts.)
#[test]
fn the_ramps_pass_their_corners_where_the_waveform_has_them() {
    for (shape, rise, hold) in [(Shape::Sawtooth, 0.9, 0.0), (Shape::Trapezoid, 0.2, 0.35)] {
        let mut d = Design::table4();
        d.drive.horizontal_wave = Wave {
            shape: Some(shape),
            rise: Some(rise),
            hold: Some(hold),
            ..Wave::default()
        };
        d.drive.vertical_wave = d.drive.horizontal_wave;
        d.drive.vertical_wave.rise = Some(rise / 2.0);
        const N: usize = 11;
        assert_eq!(drive::dimension(&d), N);
        let mut integ = Integrator::<N>::sized(&d, stickslip_engine::dynamics::Start::SteadyGuess);
        let start = *integ.state();
        integ.advance_periods(7, None).unwrap();
        for slot in [6, 8] {
            let (end, start) = (integ.state()[slot], start[slot]);
            assert!(
                (end - start).abs() < 1e-9,
                "{shape:?}: entry {slot}: {end} against {start}"
            );
        }
        let t = integ.time() + 0.5 / d.drive.frequency;
        integ.advance_to(t, None).unwrap();
        let theta = std::f64::consts::PI + d.drive.phase;
        let (w, _) = d.drive.horizontal_wave.value_and_slope(theta);
        let now = integ.state()[6];
        assert!((now - w).abs() < 1e-9, "{shape:?}: {now} against {w}");
    }
}

/// Every evaluation carries its stacks' electrical load: a sine's current is C·A·ω at its
/// peak and C·A·ω/√2 in RMS on each stack, its voltage ±A, and the apparent power is the sum
/// of V_rms·I_rms; a sawtooth's peak is its steep edge's.
#[test]
fn a_sine_draws_c_a_omega_from_each_stack() {
    let mut d = Design::table4();
    d.robot.vertical_capacitance = Some(2.5e-9);
    d.drive.vertical_amplitude = Some(80.0);
    let e = eval(&d);
    let w = d.drive.omega();
    let (ch, cv) = (d.robot.capacitance_of_stacks(), 2.5e-9);
    assert!(rel(e.horizontal_peak_current, ch * 100.0 * w) < 1e-15);
    assert!(rel(e.horizontal_rms_current, ch * 100.0 * w / 2f64.sqrt()) < 1e-15);
    assert!(rel(e.vertical_peak_current, cv * 80.0 * w) < 1e-15);
    assert!(rel(e.vertical_rms_current, cv * 80.0 * w / 2f64.sqrt()) < 1e-15);
    assert_eq!(
        (e.vertical_min_voltage, e.vertical_max_voltage),
        (-80.0, 80.0)
    );
    let s = 100.0 / 2f64.sqrt() * e.horizontal_rms_current
        + 80.0 / 2f64.sqrt() * e.vertical_rms_current;
    assert!(rel(e.apparent_power, s) < 1e-15);
    let saw = eval(&shaped(d, Shape::Sawtooth, 0.9));
    let edge = 2.0 / (2.0 * std::f64::consts::PI * 0.1);
    assert!(rel(saw.horizontal_peak_current, ch * 100.0 * w * edge) < 1e-12);
}

/// The steady N_min without simulating (`steady_min_normal_force`: the vertical oscillator's
/// exact periodic response) is the simulated window's, for every shape of the vertical stack,
/// on box designs and on the same designs with the vertical amplitude set to put N_min near
/// zero (a random −5 % to 5 % of the weight: N − weight is linear in that amplitude), where
/// the verdict `separated` matters.
#[test]
fn the_steady_least_normal_force_is_the_simulated_one_for_every_shape() {
    use rand::{Rng, SeedableRng};
    use stickslip_engine::dynamics::steady_min_normal_force;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(41);
    let (mut worst, mut verdicts) = (0.0f64, 0);
    for d in waveform_box(96, 41) {
        let weight = (d.robot.main_mass + d.robot.vertical_mass) * d.robot.gravity;
        let mut edge = d;
        let target = weight * rng.random_range(-0.05..0.05);
        let swing = weight - steady_min_normal_force(&d);
        edge.drive.vertical_amplitude = Some(d.drive.vertical() * (weight - target) / swing);
        for design in [d, edge] {
            let (e, exact) = (eval(&design), steady_min_normal_force(&design));
            // The window's error grows with the swing of N about the weight.
            let scale = weight.max(weight - exact);
            let off = (e.min_normal_force - exact).abs() / scale;
            worst = worst.max(off);
            assert!(
                off < 2e-5,
                "N_min off by {off:e}: {e:?} vs {exact}: {design:?}"
            );
            if exact.abs() > 2e-5 * scale {
                assert_eq!(e.separated, exact <= 0.0, "{design:?}");
                verdicts += 1;
            }
        }
    }
    assert!(verdicts > 180, "{verdicts} verdicts compared");
    eprintln!("worst {worst:e} of the weight or the swing");
}
