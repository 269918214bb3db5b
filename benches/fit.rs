//! `fit`'s speed: 30 rows of v̄ (a Fig. 20-like amplitude set and a Fig. 21-like phase set on the
//! prototype, simulated at μ = 0.35, b = 300 N·s/m with 3 % seeded noise), μ and b free, on one
//! thread and on two; the issue asks for at most 5 s on 2 cores. Median of 3 runs each.
//!
//! `cargo bench --bench fit` (about 15 s).

use std::f64::consts::PI;
use std::time::Instant;
use stickslip::fit::{data, fit, Free, Settings};
use stickslip::model::{spec, Design, Named};
use stickslip_test_support::fixtures::synthetic_velocities;

/// The 30 rows as CSV: V = 20…160 V in 10 V steps at φ = π/2, φ over [0.1π, 0.8π] at 100 V.
fn data_csv() -> String {
    let mut rows: Vec<(f64, f64)> = (2..=16).map(|k| (10.0 * k as f64, 0.5 * PI)).collect();
    rows.extend((0..15).map(|k| (100.0, (0.1 + 0.05 * k as f64) * PI)));
    synthetic_velocities(&rows, 0.35, 300.0, 0.03, 1)
}

fn main() {
    let base = Design::named(Named::Prototype);
    let data = data::read(&data_csv(), "bench", &base).unwrap();
    let free: Vec<Free> = ["friction_coefficient", "damping"]
        .map(|k| Free::over_range(spec(k).unwrap()))
        .to_vec();
    println!("| threads | rows | free | evaluations | seconds (median of 3) |");
    println!("|---|---|---|---|---|");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut times = Vec::new();
        let mut evaluations = 0;
        for _ in 0..3 {
            let started = Instant::now();
            let f = pool
                .install(|| {
                    fit(
                        &base,
                        &data,
                        &free,
                        &Settings::for_parameters(2, 1),
                        &|_| {},
                    )
                })
                .unwrap();
            times.push(started.elapsed().as_secs_f64());
            evaluations = f.solution.evaluations;
        }
        times.sort_by(f64::total_cmp);
        let rows = data.rows.len();
        println!(
            "| {threads} | {rows} | 2 | {evaluations} | {:.2} |",
            times[1]
        );
    }
}
