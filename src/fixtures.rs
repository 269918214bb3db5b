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

/// The text of a rendered terminal buffer, row by row (for tests of what the explorer shows).
#[cfg(feature = "cli")]
pub fn buffer_text(buf: &ratatui::buffer::Buffer) -> String {
    let mut s = String::new();
    for y in 0..buf.area.height {
        for x in 0..buf.area.width {
            s.push_str(buf[(x, y)].symbol());
        }
        s.push('\n');
    }
    s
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
