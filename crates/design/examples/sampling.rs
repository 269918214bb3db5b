//! How well each sampling scheme estimates a design's robust figures for its number of samples:
//! the root-mean-square error, over independent seeds, of the mean, p05 and p95 of v̄ and of the
//! separation probability, against a 40,000-robot brute force; the same error of the
//! separation probability a robust study counts (the steady state on
//! [`robust::SEPARATION_ROBOTS`] Sobol' points, over the same seeds); and what a warm start from
//! the nominal design's steady state saves each sample in settling periods.
//!
//! ```sh
//! cargo run --release -p stickslip-design --example sampling -- \
//!     presets/uncertainty.toml [DESIGN.toml ...] > sampling.json
//! ```
//!
//! Without designs it studies Table 4. The JSON goes to stdout, progress to stderr; docs/results.sh
//! runs it for docs/robust.md.

use rayon::prelude::*;
use serde_json::{json, Value};
use std::path::Path;
use stickslip_design::robust::{self, Sampling, Stats, Uncertainty};
use stickslip_engine::dynamics::{steady_guess, Start};
use stickslip_engine::metrics::{evaluate, evaluate_from, evaluate_keeping_state, Evaluation};
use stickslip_engine::model::{preset, Design};

/// Robots of the brute force.
const REFERENCE_SAMPLES: usize = 40_000;
/// Sample counts compared.
const COUNTS: [usize; 4] = [8, 16, 32, 64];
/// Independent seeds per scheme and count.
const REPLICATIONS: u64 = 64;
/// Robots of the warm-start comparison.
const WARM_SAMPLES: usize = 2_000;

fn main() {
    if let Err(e) = run() {
        eprintln!("sampling: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (uncertainty, designs) = args
        .split_first()
        .ok_or("usage: sampling UNCERTAINTY.toml [DESIGN.toml ...]")?;
    let u = robust::from_file(Path::new(uncertainty)).map_err(|e| e.to_string())?;
    let mut named = vec![("table4".to_string(), Design::table4())];
    for path in designs {
        let d = preset::load(Path::new(path)).map_err(|e| e.to_string())?;
        named.push((path.clone(), d));
    }
    let studies: Vec<Value> = named
        .iter()
        .map(|(name, d)| study(name, d, &u))
        .collect::<Result<_, _>>()?;
    let out = json!({"reference_samples": REFERENCE_SAMPLES, "replications": REPLICATIONS,
        "uncertainty": robust::describe(&u), "designs": studies});
    println!(
        "{}",
        serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
    );
    Ok(())
}

/// The four estimates a robust study relies on most.
#[derive(Clone, Copy)]
struct Estimate {
    mean: f64,
    p05: f64,
    p95: f64,
    separation: f64,
}

impl Estimate {
    fn of(runs: &[Evaluation]) -> Estimate {
        let v: Vec<f64> = runs.iter().map(|e| e.mean_velocity).collect();
        let s = Stats::of(&v);
        let separated = runs.iter().filter(|e| e.separated).count();
        Estimate {
            mean: s.mean,
            p05: s.p05,
            p95: s.p95,
            separation: separated as f64 / runs.len() as f64,
        }
    }
}

/// Every sample of `u` around `design`, evaluated; a failed one is an error (the study's numbers
/// would otherwise leave it out silently).
fn robots(design: &Design, u: &Uncertainty) -> Result<Vec<Evaluation>, String> {
    let designs = u.designs(design).map_err(|e| e.to_string())?;
    designs
        .par_iter()
        .map(|d| evaluate(d).map_err(|e| e.to_string()))
        .collect()
}

fn with(u: &Uncertainty, samples: usize, seed: u64, sampling: Sampling) -> Uncertainty {
    Uncertainty::sampled(u.keys.clone(), samples, seed, sampling)
}

fn study(name: &str, design: &Design, u: &Uncertainty) -> Result<Value, String> {
    eprintln!("sampling: {name}: {REFERENCE_SAMPLES} robots");
    let reference = Estimate::of(&robots(
        design,
        &with(u, REFERENCE_SAMPLES, 1_000_003, Sampling::Latin),
    )?);
    let mut rows = Vec::new();
    for sampling in Sampling::ALL {
        for n in COUNTS {
            eprintln!("sampling: {name}: {} x {n}", sampling.name());
            let estimates: Vec<Estimate> = (1..=REPLICATIONS)
                .map(|seed| robots(design, &with(u, n, seed, sampling)).map(|r| Estimate::of(&r)))
                .collect::<Result<_, _>>()?;
            rows.push(errors(sampling, n, &estimates, &reference));
        }
    }
    let steady: Vec<f64> = (1..=REPLICATIONS)
        .map(|seed| with(u, 2, seed, Sampling::Sobol).separation_probability(design))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let steady_error = steady
        .iter()
        .map(|p| (p - reference.separation).powi(2))
        .sum::<f64>()
        / REPLICATIONS as f64;
    Ok(json!({
        "design": name,
        "steady_separation": {"robots": robust::SEPARATION_ROBOTS,
            "separation_probability": steady_error.sqrt()},
        "reference": {"mean_velocity.mean": reference.mean, "mean_velocity.p05": reference.p05,
            "mean_velocity.p95": reference.p95, "separation_probability": reference.separation},
        "errors": rows,
        "warm_start": warm_start(design, u)?,
    }))
}

/// Root-mean-square errors against the reference: of v̄'s statistics as a share of its mean,
/// of the separation probability in probability.
fn errors(sampling: Sampling, n: usize, estimates: &[Estimate], reference: &Estimate) -> Value {
    let rms = |f: &dyn Fn(&Estimate) -> f64| {
        let sum: f64 = estimates.iter().map(|e| f(e).powi(2)).sum();
        (sum / estimates.len() as f64).sqrt()
    };
    let scale = reference.mean.abs();
    json!({
        "sampling": sampling.name(),
        "samples": n,
        "mean_velocity.mean": rms(&|e| (e.mean - reference.mean) / scale),
        "mean_velocity.p05": rms(&|e| (e.p05 - reference.p05) / scale),
        "mean_velocity.p95": rms(&|e| (e.p95 - reference.p95) / scale),
        "separation_probability": rms(&|e| e.separation - reference.separation),
    })
}

/// Settling periods per sample from the steady guess, from the nominal design's steady state,
/// and from the sample's own guess corrected by the nominal guess's error; and the largest change
/// of v̄ between the first two (all settle to the same orbit).
fn warm_start(design: &Design, u: &Uncertainty) -> Result<Value, String> {
    let (_, steady) =
        evaluate_keeping_state(design, Start::SteadyGuess).map_err(|e| e.to_string())?;
    let correction = steady - steady_guess(design);
    let designs = with(u, WARM_SAMPLES, 7, Sampling::Latin)
        .designs(design)
        .map_err(|e| e.to_string())?;
    let pairs: Vec<(Evaluation, Evaluation, Evaluation)> = designs
        .par_iter()
        .map(|d| {
            let cold = evaluate(d).map_err(|e| e.to_string())?;
            let warm = evaluate_from(d, Start::From(steady)).map_err(|e| e.to_string())?;
            let corrected = Start::From(steady_guess(d) + correction);
            let corrected = evaluate_from(d, corrected).map_err(|e| e.to_string())?;
            Ok((cold, warm, corrected))
        })
        .collect::<Result<_, String>>()?;
    let mean = |f: &dyn Fn(&(Evaluation, Evaluation, Evaluation)) -> f64| {
        pairs.iter().map(f).sum::<f64>() / pairs.len() as f64
    };
    let change = pairs
        .iter()
        .map(|(c, w, _)| ((c.mean_velocity - w.mean_velocity) / c.mean_velocity).abs())
        .fold(0.0, f64::max);
    Ok(json!({
        "samples": WARM_SAMPLES,
        "cold_settle_periods": mean(&|p| p.0.settle_periods as f64),
        "warm_settle_periods": mean(&|p| p.1.settle_periods as f64),
        "corrected_settle_periods": mean(&|p| p.2.settle_periods as f64),
        "largest_velocity_change": change,
    }))
}
