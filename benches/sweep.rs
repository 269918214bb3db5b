//! Warm starts along sweeps and the planner: the paper's frequency × amplitude sweep (61 × 8
//! around Table 4) in warm chains against `--cold` starts and against the settling before
//! issue 13 (plain periods from the steady guess), and `plan --velocity 0.05mm/s` warm against
//! `--cold`, in the same run on the same machine with the ratio.
//!
//! `cargo bench --bench sweep` (`SWEEP_BENCH_PAIRS=n` pairs each, default 7 for the sweep and 3
//! for the plan). The two methods run in turn, warm then cold, and the ratio is taken pair by
//! pair, so that a machine whose speed drifts (other work on it) moves both alike; the table
//! quotes medians.

use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use stickslip::dynamics::{Start, State};
use stickslip::metrics::{evaluate, evaluate_keeping_state, evaluate_with};
use stickslip::plan::{plan, Limits};
use stickslip::settle::Settle;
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

/// The grid's designs: Table 4 at each (amplitude, frequency).
fn grid_designs(axes: &[Axis]) -> Vec<Design> {
    stickslip::sweep::grid(axes)
        .iter()
        .map(|p| {
            let mut d = Design::table4();
            d.set("amplitude", p[0]).unwrap();
            d.set("frequency", p[1]).unwrap();
            d
        })
        .collect()
}

/// The warm sweep against the method before issue 13, kept as [`Settle::Plain`]: every point
/// from the steady guess, settled period by period, in parallel over the points.
fn plain_baseline_row(axes: &[Axis]) {
    let designs = grid_designs(axes);
    // Mean settling periods and failures, from the first (unmeasured) run.
    let mut seen: Option<(f64, usize)> = None;
    let (w, c, r) = paired(
        pairs(7),
        &mut || drop(black_box(sweep(axes, Starts::Warm))),
        &mut || {
            let settled: Vec<u64> = designs
                .par_iter()
                .filter_map(|d| evaluate_with(d, Start::SteadyGuess, Settle::Plain).ok())
                .map(|e| e.settle_periods)
                .collect();
            seen.get_or_insert((
                settled.iter().sum::<u64>() as f64 / settled.len().max(1) as f64,
                designs.len() - settled.len(),
            ));
        },
    );
    let (periods, failed) = seen.unwrap_or((f64::NAN, 0));
    println!("| the warm sweep against plain settling from the steady guess (the method before issue 13) | {w:.3} | {c:.3} ({periods:.2} a point, {failed} failed) | {r:.2}x |");
}

/// The floor of any warm start: every point of the grid from its own steady state (computed
/// beforehand, untimed) against the cold start, in parallel over the points.
fn exact_start_row(axes: &[Axis]) {
    let designs = grid_designs(axes);
    let steady: Vec<State> = designs
        .par_iter()
        .map(|d| evaluate_keeping_state(d, Start::SteadyGuess).unwrap().1)
        .collect();
    let from_steady = || -> Vec<u64> {
        designs
            .par_iter()
            .zip(&steady)
            .map(|(d, z)| {
                evaluate_keeping_state(d, Start::From(*z))
                    .unwrap()
                    .0
                    .settle_periods
            })
            .collect()
    };
    let periods = from_steady().iter().sum::<u64>() as f64 / designs.len() as f64;
    let (w, c, r) = paired(
        pairs(7),
        &mut || drop(black_box(from_steady())),
        &mut || {
            drop(black_box(
                designs.par_iter().map(evaluate).collect::<Vec<_>>(),
            ))
        },
    );
    println!("| the same, each point from its own steady state (the floor) | {w:.3} ({periods:.2} a point) | {c:.3} | {r:.2}x |");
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
    exact_start_row(&axes);
    plain_baseline_row(&axes);
    let base = Design::table4();
    let warm = Limits::default();
    let cold = Limits {
        warm: false,
        ..warm
    };
    let (w, c, r) = paired(
        pairs(3),
        &mut || {
            black_box(plan(&base, 0.05e-3, &warm));
        },
        &mut || {
            black_box(plan(&base, 0.05e-3, &cold));
        },
    );
    println!("| plan --velocity 0.05mm/s | {w:.3} | {c:.3} | {r:.2}x |");
}
