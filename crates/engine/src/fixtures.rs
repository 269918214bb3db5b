//! Designs shared by the tests and the benchmarks, so that both draw from one definition:
//! the paper's box, the verified region of every key, and the heavy corner.

use crate::model::{spec, Design};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Designs drawn uniformly, seeded, from the box around the paper's variables (mh 10–100 g,
/// mv 2–20 g, M 30–70 g, f 5–20 kHz, φ 0–π, V 20–160 V, μ 0.05–1, b 50–300 N·s/m).
pub fn paper_box(count: usize, seed: u64) -> Vec<Design> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let mut d = Design::table4();
            d.robot.horizontal_mass = rng.random_range(0.010..0.100);
            d.robot.vertical_mass = rng.random_range(0.002..0.020);
            d.robot.main_mass = rng.random_range(0.030..0.070);
            d.drive.frequency = rng.random_range(5e3..20e3);
            d.drive.phase = rng.random_range(0.0..PI);
            d.drive.amplitude = rng.random_range(20.0..160.0);
            d.robot.friction_coefficient = rng.random_range(0.05..1.0);
            d.robot.damping = rng.random_range(50.0..300.0);
            d
        })
        .collect()
}

/// [`paper_box`] designs with waveforms other than the sine, seeded: each stack a sawtooth,
/// a trapezoid or a Fourier series of up to three harmonics (drawn in turn, so that every
/// shape meets every other), rise fractions 0.1–0.9, holds up to what the rise leaves, and
/// harmonics falling as 1/n.
pub fn waveform_box(count: usize, seed: u64) -> Vec<Design> {
    use crate::model::Shape;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x77617665);
    let shapes = [
        Shape::Sine,
        Shape::Sawtooth,
        Shape::Trapezoid,
        Shape::Fourier,
    ];
    paper_box(count, seed)
        .into_iter()
        .enumerate()
        .map(|(i, mut d)| {
            let (h, v) = (shapes[1 + i % 3], shapes[(i / 3) % 4]);
            for (wave, shape) in [
                (&mut d.drive.horizontal_wave, h),
                (&mut d.drive.vertical_wave, v),
            ] {
                wave.shape = Some(shape);
                let rise: f64 = rng.random_range(0.1..0.9);
                wave.rise = Some(if shape == Shape::Trapezoid {
                    rise / 2.0
                } else {
                    rise
                });
                wave.hold = Some(rng.random::<f64>() * (1.0 - 2.0 * wave.rise()).max(0.0));
                for n in 0..3 {
                    let size = 1.0 / (n + 1) as f64;
                    wave.harmonics[n] = [
                        Some(rng.random_range(-size..size)),
                        Some(rng.random_range(-size..size) + if n == 0 { 1.0 } else { 0.0 }),
                    ];
                }
            }
            d
        })
        .collect()
}

/// Keys drawn log-uniformly over their whole allowed range in [`verified_region`].
pub const LOG_UNIFORM_KEYS: [&str; 8] = [
    "main_mass",
    "horizontal_mass",
    "vertical_mass",
    "stiffness",
    "damping",
    "voltage_coefficient",
    "gravity",
    "frequency",
];

/// Keys drawn uniformly over their whole allowed range (φ over one turn).
pub const UNIFORM_KEYS: [&str; 3] = [
    "friction_coefficient",
    "horizontal_amplitude",
    "vertical_amplitude",
];

/// A value anywhere in a key's allowed range: log-uniform where the range is positive (scales
/// spanning decades), uniform where it starts at zero.
pub fn draw(rng: &mut ChaCha8Rng, key: &str) -> f64 {
    let p = spec(key).expect("a known key");
    let v = if p.min > 0.0 {
        rng.random_range(p.min.ln()..=p.max.ln()).exp()
    } else {
        rng.random_range(p.min..=p.max)
    };
    v.clamp(p.min, p.max)
}

/// Designs drawn, seeded, from every robot and drive key's whole allowed range: the region in
/// which the engine is verified (README, "Verified region"). Positive scale keys are
/// log-uniform, μ and the two amplitudes uniform, φ uniform over [0, 2π).
pub fn verified_region(count: usize, seed: u64) -> Vec<Design> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let mut d = Design::table4();
            for key in LOG_UNIFORM_KEYS.iter().chain(&UNIFORM_KEYS) {
                let v = draw(&mut rng, key);
                d.set(key, v).expect("inside the range");
            }
            d.drive.phase = rng.random_range(0.0..2.0 * PI);
            d
        })
        .collect()
}

/// The keys whose extremes make the corners of the verified region ([`region_corner`]) besides
/// the scale keys of [`LOG_UNIFORM_KEYS`]: 2¹⁰ corners in all.
pub const CORNER_KEYS: [&str; 2] = ["friction_coefficient", "horizontal_amplitude"];

/// Corner `index` (0 to 2¹⁰ − 1) of the verified region: bit `i` of `index` puts the `i`-th of
/// [`LOG_UNIFORM_KEYS`] and then [`CORNER_KEYS`] at the top of its range, else at the bottom; the vertical amplitude and
/// the phase, which have no corner that means more than another, are drawn (seeded by `index`).
pub fn region_corner(index: u32) -> Design {
    let mut rng = ChaCha8Rng::seed_from_u64(u64::from(index));
    let mut d = Design::table4();
    for (i, key) in LOG_UNIFORM_KEYS.iter().chain(&CORNER_KEYS).enumerate() {
        let p = spec(key).expect("a known key");
        let top = index >> i & 1 == 1;
        d.set(key, if top { p.max } else { p.min })
            .expect("inside the range");
    }
    d.set("vertical_amplitude", draw(&mut rng, "vertical_amplitude"))
        .expect("inside the range");
    d.drive.phase = rng.random_range(0.0..2.0 * PI);
    d
}

/// The heavy corner of the paper's box, slowest to settle there (mh 100 g, mv 20 g, 5 kHz,
/// b 50 N·s/m).
pub fn heavy() -> Design {
    let mut d = Design::table4();
    d.robot.horizontal_mass = 0.1;
    d.robot.vertical_mass = 0.02;
    d.drive.frequency = 5000.0;
    d.robot.damping = 50.0;
    d
}

/// Box designs where a contact sticks for more than a fifth of the period (long stick phases
/// are where the once-per-period map is flattest and events crowd): the first `count` of a
/// seeded draw from [`paper_box`] that qualify.
pub fn long_stick(count: usize, seed: u64) -> Vec<Design> {
    let sticks = |d: &Design| {
        crate::metrics::evaluate(d).is_ok_and(|e| e.stick_share_main.max(e.stick_share_aux) > 0.2)
    };
    let mut out = Vec::with_capacity(count);
    for batch in 0u64.. {
        out.extend(
            paper_box(200, seed.wrapping_add(batch))
                .into_iter()
                .filter(sticks),
        );
        if out.len() >= count || batch > 100 {
            break;
        }
    }
    out.truncate(count);
    out
}

/// Box designs near lift-off: the amplitude of each seeded [`paper_box`] design is set so that
/// the steady least normal force (closed form) is a random 1 to 20 mN, inside the box's
/// 20–160 V (designs that cannot reach it there are skipped).
pub fn near_lift_off(count: usize, seed: u64) -> Vec<Design> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let mut d = paper_box(1, rng.random())[0];
        let weight = (d.robot.main_mass + d.robot.vertical_mass) * d.robot.gravity;
        // N_min falls linearly with the amplitude from the weight at 0 V.
        d.drive.amplitude = 1.0;
        let drop_per_volt = weight - crate::dynamics::steady_min_normal_force(&d);
        let target = rng.random_range(0.001..0.02);
        let volts = (weight - target) / drop_per_volt;
        if (20.0..=160.0).contains(&volts) {
            d.drive.amplitude = volts;
            out.push(d);
        }
    }
    out
}

/// Measured-looking v̄ data for `fit`'s tests and bench: for each (amplitude V, phase rad) of
/// `rows`, the prototype with μ and b set is simulated and its v̄ given seeded Gaussian noise of
/// relative sd `noise` (Box–Muller, so no distribution crate), as CSV with that sd column.
pub fn synthetic_velocities(rows: &[(f64, f64)], mu: f64, b: f64, noise: f64, seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut csv = String::from("amplitude,phase,mean_velocity,mean_velocity_sd\n");
    for &(v, phi) in rows {
        let mut d = Design::named(crate::model::Named::Prototype);
        (d.drive.amplitude, d.drive.phase) = (v, phi);
        (d.robot.friction_coefficient, d.robot.damping) = (mu, b);
        let truth = crate::metrics::evaluate(&d)
            .expect("the prototype evaluates")
            .mean_velocity;
        let (u, w): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
        let gauss = (-2.0 * u.ln()).sqrt() * (2.0 * PI * w).cos();
        let sd = noise * truth.abs();
        csv.push_str(&format!("{v},{phi},{:e},{sd:e}\n", truth + sd * gauss));
    }
    csv
}
