//! A design checked on fresh robots: plain Monte Carlo draws of an uncertainty (independent of
//! any run's samples), each simulated, and the share that lifts off counted from the
//! simulations themselves, beside v̄'s and P̄'s statistics over them; and the share the steady
//! state gives on the same robots, which a robust study's `separation_probability` counts.
//!
//! ```sh
//! cargo run --release -p stickslip-design --example fresh -- \
//!     DESIGN.toml presets/uncertainty.toml [ROBOTS [SEED]] > fresh.json
//! ```
//!
//! ROBOTS defaults to 4000 and SEED to 2; docs/results.sh runs it for docs/results.md.

use rayon::prelude::*;
use serde_json::json;
use std::path::Path;
use stickslip_design::robust::{self, Sampling, Stats, Uncertainty};
use stickslip_engine::dynamics::steady_min_normal_force;
use stickslip_engine::figures::Fig;
use stickslip_engine::metrics::{evaluate, Evaluation};
use stickslip_engine::model::preset;

fn main() {
    if let Err(e) = run() {
        eprintln!("fresh: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [design, uncertainty, rest @ ..] = &args[..] else {
        return Err("usage: fresh DESIGN.toml UNCERTAINTY.toml [ROBOTS [SEED]]".into());
    };
    let number = |i: usize, default: u64| -> Result<u64, String> {
        rest.get(i).map_or(Ok(default), |t| {
            t.parse().map_err(|_| format!("not a count: `{t}`"))
        })
    };
    let (robots, seed) = (number(0, 4000)? as usize, number(1, 2)?);
    let design = preset::load(Path::new(design)).map_err(|e| e.to_string())?;
    let u = robust::from_file(Path::new(uncertainty)).map_err(|e| e.to_string())?;
    let fresh = Uncertainty::sampled(u.keys.clone(), robots, seed, Sampling::Random);
    let designs = fresh.designs(&design).map_err(|e| e.to_string())?;
    let runs: Vec<Evaluation> = designs
        .par_iter()
        .map(|d| evaluate(d).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let share = |n: usize| n as f64 / robots as f64;
    let separated = runs.iter().filter(|e| e.separated).count();
    let steady = designs
        .iter()
        .filter(|d| steady_min_normal_force(d) <= 0.0)
        .count();
    let stats = |f: Fig| {
        let f = f.figure();
        json!(Stats::of(&runs.iter().map(|e| f.of(e)).collect::<Vec<_>>()))
    };
    let design_share = u.separation_probability(&design);
    let mut out = json!({
        "robots": robots,
        "seed": seed,
        "sampling": Sampling::Random.name(),
        "lifting_robots": separated,
        "separation_probability": share(separated),
        "steady_separation_probability": share(steady),
        "design_separation_probability": design_share.map_err(|e| e.to_string())?,
    });
    for f in [Fig::MeanVelocity, Fig::MeanPower] {
        out[f.key()] = stats(f);
    }
    println!(
        "{}",
        serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
    );
    Ok(())
}
