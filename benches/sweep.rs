//! Warm starts along sweeps and the planner: the paper's frequency × amplitude sweep (61 × 8
//! around Table 4) in warm chains against `--cold` starts, and `plan --velocity 0.05mm/s` warm
//! against `--cold`, in the same run on the same machine with the ratio.
//!
//! `cargo bench --bench sweep` (`SWEEP_BENCH_PAIRS=n` pairs each, default 7 for the sweep and 3
//! for the plan). The two methods run in turn, warm then cold, and the ratio is taken pair by
//! pair, so that a machine whose speed drifts (other work on it) moves both alike; the table
//! quotes medians.

use std::hint::black_box;
use std::time::Instant;
use stickslip::plan::{plan, Limits};
use stickslip::sweep::{run_rows, Axis, Options, Row, Starts};
use stickslip::Design;

/// The paper's grid: f over 5–20 kHz in 61 steps for V ∈ {20, 40, …, 160} V.
fn frequency_amplitude() -> Vec<Axis> {
    let amplitudes = (1..=8).map(|i| 20.0 * i as f64).collect();
    vec![
        Axis::list("amplitude", amplitudes).unwrap(),
        Axis::linear("frequency", 5e3, 20e3, 61).unwrap(),
    ]
}

/// The sweep's rows from `starts`.
fn sweep(axes: &[Axis], starts: Starts) -> Vec<Row> {
    let options = Options {
        shard: None,
        uncertainty: None,
        starts,
    };
    run_rows(&Design::table4(), axes, &options, &|| {})
}

/// Seconds of one call of `f`.
fn seconds(f: &mut dyn FnMut()) -> f64 {
    let start = Instant::now();
    f();
    start.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `warm` and `cold` in turn `pairs` times after one unmeasured pair; the median seconds of
/// each and the median of the pairwise ratios cold / warm.
fn paired(pairs: usize, warm: &mut dyn FnMut(), cold: &mut dyn FnMut()) -> (f64, f64, f64) {
    warm();
    cold();
    let (mut w, mut c, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..pairs {
        let (a, b) = (seconds(warm), seconds(cold));
        w.push(a);
        c.push(b);
        ratio.push(b / a);
    }
    (median(w), median(c), median(ratio))
}

fn pairs(default: usize) -> usize {
    std::env::var("SWEEP_BENCH_PAIRS")
        .ok()
        .and_then(|n| n.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(default)
}

fn main() {
    let threads = rayon::current_num_threads();
    println!("\n{threads} threads; medians of paired runs (warm, then cold)\n");
    println!("| run | warm: s (settle periods) | cold: s (settle periods) | cold / warm |");
    println!("|---|---|---|---|");
    let axes = frequency_amplitude();
    let periods = |rows: &[Row]| {
        let sum: u64 = rows
            .iter()
            .map(|r| r.result.as_ref().map_or(0, |e| e.settle_periods))
            .sum();
        sum as f64 / rows.len() as f64
    };
    let (pw, pc) = (
        periods(&sweep(&axes, Starts::Warm)),
        periods(&sweep(&axes, Starts::Cold)),
    );
    let (w, c, r) = paired(
        pairs(7),
        &mut || drop(black_box(sweep(&axes, Starts::Warm))),
        &mut || drop(black_box(sweep(&axes, Starts::Cold))),
    );
    println!(
        "| sweep frequency-amplitude (61 × 8) | {w:.3} ({pw:.2} a point) | {c:.3} ({pc:.2} a point) | {r:.2}x |"
    );
    let base = Design::table4();
    let warm = Limits::default();
    let cold = Limits {
        warm: false,
        ..warm
    };
    let (w, c, r) = paired(
        pairs(3),
        &mut || drop(black_box(plan(&base, 0.05e-3, &warm))),
        &mut || drop(black_box(plan(&base, 0.05e-3, &cold))),
    );
    println!("| plan --velocity 0.05mm/s | {w:.3} | {c:.3} | {r:.2}x |");
}
