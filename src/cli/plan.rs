//! `stickslip plan --velocity V`: the least-power drive that reaches a wanted velocity.

use super::{write_stdout, DesignArgs, InputError};
use crate::figures::Fig;
use crate::model::text::{cut, short_number};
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
    #[arg(long, default_value_t = 160.0, allow_hyphen_values = true)]
    max_amplitude: f64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Start every evaluation from the steady guess instead of the previous bisection
    /// step's steady state (the baseline the warm start is measured against).
    #[arg(long)]
    cold: bool,
}

fn drive_json(d: &Drive) -> serde_json::Value {
    let e = &d.evaluation;
    let mut out = json!({"amplitude": d.amplitude, "frequency": d.frequency, "phase": d.phase});
    for id in [Fig::MeanVelocity, Fig::MeanPower, Fig::MinNormalForce] {
        out[id.key()] = json!(id.figure().of(e));
    }
    out[Fig::Separated.key()] = json!(e.separated);
    out
}

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let design = args.design.design()?;
    let target = parse_velocity(&args.velocity)
        .map_err(|e| InputError(format!("--velocity {}", cut_quoted(&e.to_string()))))?;
    // The amplitude's own range (the verified region), and more than nothing.
    super::check_option("max-amplitude", "amplitude", Some(args.max_amplitude))?;
    if args.max_amplitude <= 0.0 {
        return Err(InputError(format!(
            "--max-amplitude {}: must be above 0 V",
            short_number(args.max_amplitude)
        ))
        .into());
    }
    let limits = Limits {
        max_amplitude: args.max_amplitude,
        warm: !args.cold,
        ..Limits::default()
    };
    let started = Instant::now();
    let answer = plan(&design, target, &limits);
    let seconds = started.elapsed().as_secs_f64();
    let direction = if target > 0.0 { "forward" } else { "backward" };
    match answer {
        Plan::Reached(d) => {
            let text = if args.json {
                let mut o = drive_json(&d);
                o["reachable"] = json!(true);
                o["target_velocity"] = json!(target);
                o["seconds"] = json!(seconds);
                format!("{o}\n")
            } else {
                reached_text(&d, target, direction, seconds, &base_options(&args.design))
            };
            write_stdout(&text)?;
            Ok(ExitCode::SUCCESS)
        }
        Plan::OutOfReach(fastest) => {
            if args.json {
                let o = json!({
                    "reachable": false, "target_velocity": target,
                    "fastest": fastest.as_ref().map(drive_json), "seconds": seconds,
                });
                write_stdout(&format!("{o}\n"))?;
            }
            match fastest {
                Some(d) => eprintln!(
                    "error: {} mm/s is out of reach without separation at up to {} V; the fastest {direction} drive found reaches {:.6} mm/s (V {:.2} V, f {:.0} Hz, phi {:.3}pi)",
                    short_number(target * 1e3), short_number(args.max_amplitude), d.evaluation.mean_velocity * 1e3, d.amplitude, d.frequency, d.phase / std::f64::consts::PI
                ),
                None => eprintln!("error: no drive up to {} V moves this robot {direction} without separation", short_number(args.max_amplitude)),
            }
            Ok(ExitCode::from(1))
        }
    }
}

/// The user's own `--preset` and `--set` options, as a command line repeats them, so that the
/// suggested `simulate` runs the planned robot and not the built-in one (shell-quoted).
fn base_options(args: &super::DesignArgs) -> String {
    let quote = |t: &str| format!("'{}'", t.replace('\'', r"'\''"));
    let mut out = String::new();
    if let Some(p) = &args.preset {
        out.push_str(&format!(" --preset {}", quote(&p.to_string_lossy())));
    }
    // The planner chooses the drive itself (one amplitude for both stacks): the user's drive
    // settings are left out so that the suggestion's own ones hold.
    let drive = [
        "amplitude",
        "horizontal_amplitude",
        "vertical_amplitude",
        "frequency",
        "phase",
    ];
    let is_drive = |a: &str| {
        let key = a.split('=').next().unwrap_or("").trim();
        drive.contains(&key.strip_prefix("drive.").unwrap_or(key))
    };
    for a in args.set.iter().filter(|a| !is_drive(a)) {
        out.push_str(&format!(" --set {}", quote(a)));
    }
    out
}

/// The text answer for a reached velocity.
fn reached_text(d: &Drive, target: f64, direction: &str, seconds: f64, base: &str) -> String {
    let e = &d.evaluation;
    let pi = std::f64::consts::PI;
    [
        format!("target velocity     {:.6} mm/s ({direction})", target * 1e3),
        format!(
            "drive               V {:.3} V, f {:.1} Hz, phi {:.4}pi ({:.4} rad)",
            d.amplitude,
            d.frequency,
            d.phase / pi,
            d.phase
        ),
        format!(
            "reaches             {:.6} mm/s with {:.6} mW of friction power",
            e.mean_velocity * 1e3,
            e.mean_power * 1e3
        ),
        format!(
            "least normal force  {:.4} N (no separation)",
            e.min_normal_force
        ),
        format!(
            "use it              stickslip simulate{base} --set amplitude={} --set frequency={} --set phase={}",
            d.amplitude, d.frequency, d.phase
        ),
        format!("planned in          {seconds:.2} s\n"),
    ]
    .join("\n")
}

/// The message with each `quoted` piece of user text cut, since the planner echoes the velocity
/// (and its number) whole.
fn cut_quoted(message: &str) -> String {
    message
        .split('`')
        .enumerate()
        .map(|(i, part)| {
            if i % 2 == 1 {
                cut(part)
            } else {
                part.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("`")
}
