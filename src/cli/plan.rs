//! `stickslip plan --velocity V`: the least-power drive that reaches a wanted velocity.

use super::quantity::{quantity, Si};
use super::{write_stdout, DesignArgs, InputError};
use crate::figures::Fig;
use crate::model::text::{cut, short_number};
use crate::model::units::Quantity;
use crate::plan::{check_velocity, plan, Drive, Limits, Plan};
use serde_json::json;
use std::process::ExitCode;
use std::time::Instant;

/// Options of `plan`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Wanted mean velocity, units allowed (negative to go backward): 0.05mm/s, -50um/s;
    /// a bare number is m/s.
    #[arg(long, value_name = "VELOCITY", value_parser = quantity(Quantity::Velocity), allow_hyphen_values = true)]
    velocity: Si,
    #[command(flatten)]
    design: DesignArgs,
    /// Largest amplitude the planner may use, units allowed (a bare number is volts).
    #[arg(long, value_name = "VOLTAGE", default_value = "160", value_parser = quantity(Quantity::Voltage), allow_hyphen_values = true)]
    max_amplitude: Si,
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
    let target = check_velocity(args.velocity.0)
        .map_err(|e| InputError(format!("--velocity {}", cut_quoted(&e.to_string()))))?;
    // The amplitude's own range (the verified region), and more than nothing.
    super::check_option("max-amplitude", "amplitude", Some(args.max_amplitude.0))?;
    if args.max_amplitude.0 <= 0.0 {
        return Err(InputError(format!(
            "--max-amplitude {}: must be above 0 V",
            short_number(args.max_amplitude.0)
        ))
        .into());
    }
    let limits = Limits {
        max_amplitude: args.max_amplitude.0,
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
                    "error: {} mm/s is out of reach without separation at up to {} V; the fastest {direction} drive found reaches {:.6} mm/s ({})",
                    short_number(target * 1e3), short_number(args.max_amplitude.0), d.evaluation.mean_velocity * 1e3, drive_text(&d)
                ),
                None => eprintln!("error: no drive up to {} V moves this robot {direction} without separation", short_number(args.max_amplitude.0)),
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

/// A drive as every design line shows it: each key by its label, in its display unit
/// (`V 25.3431 V, f 20 kHz, phi 0.370378 pi rad`).
fn drive_text(d: &Drive) -> String {
    let show = |key: &str, v: f64| {
        let spec = crate::model::spec(key).expect("drive keys are keys");
        format!("{} {}", spec.label, spec.show(v))
    };
    [
        show("amplitude", d.amplitude),
        show("frequency", d.frequency),
        show("phase", d.phase),
    ]
    .join(", ")
}

/// The text answer for a reached velocity.
fn reached_text(d: &Drive, target: f64, direction: &str, seconds: f64, base: &str) -> String {
    let e = &d.evaluation;
    [
        format!("target velocity     {:.6} mm/s ({direction})", target * 1e3),
        format!("drive               {}", drive_text(d)),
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
