//! `stickslip plan --velocity V`: the least-power drive that reaches a wanted velocity.

use super::{DesignArgs, InputError};
use crate::plan::{parse_velocity, plan, Drive, Limits, Plan};
use serde_json::json;
use std::process::ExitCode;
use std::time::Instant;

/// Options of `plan`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Wanted mean velocity with a unit (negative to go backward): 0.05mm/s, -50um/s, 5e-5m/s.
    #[arg(long, allow_hyphen_values = true)]
    velocity: String,
    #[command(flatten)]
    design: DesignArgs,
    /// Largest amplitude the planner may use (V).
    #[arg(long, default_value_t = 160.0)]
    max_amplitude: f64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn drive_json(d: &Drive) -> serde_json::Value {
    let e = &d.evaluation;
    json!({
        "amplitude": d.amplitude, "frequency": d.frequency, "phase": d.phase,
        "mean_velocity": e.mean_velocity, "mean_power": e.mean_power,
        "min_normal_force": e.min_normal_force, "separated": e.separated,
    })
}

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let design = args.design.design()?;
    let target =
        parse_velocity(&args.velocity).map_err(|e| InputError(format!("--velocity {e}")))?;
    if !(args.max_amplitude > 0.0 && args.max_amplitude <= 1e5) {
        return Err(InputError(format!(
            "--max-amplitude {}: allowed (0, 100000] V",
            args.max_amplitude
        ))
        .into());
    }
    let limits = Limits {
        max_amplitude: args.max_amplitude,
        ..Limits::default()
    };
    let started = Instant::now();
    let answer = plan(&design, target, &limits);
    let seconds = started.elapsed().as_secs_f64();
    let direction = if target > 0.0 { "forward" } else { "backward" };
    match answer {
        Plan::Reached(d) => {
            if args.json {
                let mut o = drive_json(&d);
                o["reachable"] = json!(true);
                o["target_velocity"] = json!(target);
                o["seconds"] = json!(seconds);
                println!("{o}");
            } else {
                let e = &d.evaluation;
                println!("target velocity     {:.6} mm/s ({direction})", target * 1e3);
                println!(
                    "drive               V {:.3} V, f {:.1} Hz, phi {:.4}pi ({:.4} rad)",
                    d.amplitude,
                    d.frequency,
                    d.phase / std::f64::consts::PI,
                    d.phase
                );
                println!(
                    "reaches             {:.6} mm/s with {:.6} mW of friction power",
                    e.mean_velocity * 1e3,
                    e.mean_power * 1e3
                );
                println!(
                    "least normal force  {:.4} N (no separation)",
                    e.min_normal_force
                );
                println!("use it              stickslip simulate --set amplitude={} --set frequency={} --set phase={}", d.amplitude, d.frequency, d.phase);
                println!("planned in          {seconds:.2} s");
            }
            Ok(ExitCode::SUCCESS)
        }
        Plan::OutOfReach(fastest) => {
            if args.json {
                println!(
                    "{}",
                    json!({
                        "reachable": false, "target_velocity": target,
                        "fastest": fastest.as_ref().map(drive_json), "seconds": seconds,
                    })
                );
            }
            match fastest {
                Some(d) => eprintln!(
                    "error: {:.6} mm/s is out of reach without separation at up to {} V; the fastest {direction} drive found reaches {:.6} mm/s (V {:.2} V, f {:.0} Hz, phi {:.3}pi)",
                    target * 1e3, args.max_amplitude, d.evaluation.mean_velocity * 1e3, d.amplitude, d.frequency, d.phase / std::f64::consts::PI
                ),
                None => eprintln!("error: no drive up to {} V moves this robot {direction} without separation", args.max_amplitude),
            }
            Ok(ExitCode::from(1))
        }
    }
}
