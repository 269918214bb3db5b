//! `stickslip sweep KIND`: the paper's sweeps around a design, as CSV and SVG plots.

use super::{DesignArgs, InputError};
use crate::model::preset::write_atomic;
use crate::model::spec;
use crate::report::plots::{line_plot, Series};
use crate::sweep::{run, to_csv, Axis, Point};
use anyhow::Context;
use std::f64::consts::PI;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// What to sweep.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// f over 5–20 kHz for V ∈ {20, 40, …, 160} V (the paper's Figs. 13–14).
    FrequencyAmplitude,
    /// φh over [0, 2π] with φv = 0 (Figs. 15–16).
    Phase,
    /// μ over [0, 1] (Figs. 17–18).
    Friction,
    /// V over a range (the prototype's Fig. 20, simulation side).
    Amplitude,
    /// Any numeric preset key, named with --key.
    Key,
}

/// Options of `sweep`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// frequency-amplitude, phase, friction, amplitude or key.
    #[arg(value_enum)]
    kind: Kind,
    #[command(flatten)]
    design: DesignArgs,
    /// The key to sweep (with `key`).
    #[arg(long)]
    key: Option<String>,
    /// Start of the swept range, SI units (defaults: the paper's ranges).
    #[arg(long, allow_negative_numbers = true)]
    from: Option<f64>,
    /// End of the swept range, SI units.
    #[arg(long, allow_negative_numbers = true)]
    to: Option<f64>,
    /// Points in the swept range, ends included.
    #[arg(long)]
    steps: Option<usize>,
    /// Amplitudes of the frequency-amplitude sweep (V), comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "20,40,60,80,100,120,140,160"
    )]
    amplitudes: Vec<f64>,
    /// Folder for sweep.csv and the SVG plots.
    #[arg(long, default_value = "sweep-out")]
    out: PathBuf,
}

/// The swept key, the paper's default range and steps.
fn defaults(kind: Kind, key: Option<&str>) -> Result<(String, f64, f64, usize), InputError> {
    Ok(match kind {
        Kind::FrequencyAmplitude => ("frequency".into(), 5e3, 20e3, 61),
        Kind::Phase => ("phase".into(), 0.0, 2.0 * PI, 73),
        Kind::Friction => ("friction_coefficient".into(), 0.0, 1.0, 51),
        Kind::Amplitude => ("amplitude".into(), 10.0, 160.0, 31),
        Kind::Key => {
            let key = key.ok_or_else(|| InputError("sweep key needs --key NAME".into()))?;
            let s = spec(key).ok_or_else(|| InputError(crate::model::unknown_key_message(key)))?;
            if s.section != "robot" && s.section != "drive" {
                return Err(InputError(format!(
                    "--key {key}: only [robot] and [drive] keys can be swept"
                )));
            }
            (s.key.to_string(), f64::NAN, f64::NAN, 41)
        }
    })
}

/// How a key is shown on a plot axis: label and factor from SI.
fn display(key: &str) -> (String, f64) {
    match key {
        "frequency" => ("frequency f (kHz)".into(), 1e-3),
        "phase" => ("phase phi_h (rad), phi_v = 0".into(), 1.0),
        "friction_coefficient" => ("friction coefficient mu".into(), 1.0),
        "amplitude" => ("amplitude V (V)".into(), 1.0),
        "main_mass" | "horizontal_mass" | "vertical_mass" => (format!("{key} (g)"), 1e3),
        other => {
            let unit = spec(other).map_or("", |s| s.unit);
            (format!("{other} ({unit})"), 1.0)
        }
    }
}

pub(super) fn run_sweep(args: &Args) -> anyhow::Result<ExitCode> {
    let design = args.design.design()?;
    let (key, from, to, steps) = defaults(args.kind, args.key.as_deref())?;
    let from = args.from.unwrap_or(from);
    let to = args.to.unwrap_or(to);
    if from.is_nan() || to.is_nan() {
        return Err(InputError(format!("sweep key needs --from and --to for `{key}`")).into());
    }
    let steps = args.steps.unwrap_or(steps);
    let x_axis = Axis::linear(&key, from, to, steps).map_err(InputError)?;
    let axes = if args.kind == Kind::FrequencyAmplitude {
        vec![
            Axis::list("amplitude", args.amplitudes.clone()).map_err(InputError)?,
            x_axis,
        ]
    } else {
        vec![x_axis]
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let total = axes.iter().map(|a| a.values.len()).product::<usize>() as u64;
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} designs {per_sec}")
            .expect("valid template"),
    );
    let started = Instant::now();
    let points = run(&design, &axes, &|| bar.inc(1));
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    write_atomic(&args.out.join("sweep.csv"), &to_csv(&axes, &points)?)?;
    let written = write_plots(&args.out, &axes, &points)?;
    let failed = points.iter().filter(|p| p.result.is_err()).count();
    let separated = points
        .iter()
        .filter(|p| p.result.as_ref().is_ok_and(|e| e.separated))
        .count();
    println!(
        "{} designs in {seconds:.2} s ({separated} separated, {failed} failed); wrote {} and {}",
        points.len(),
        args.out.join("sweep.csv").display(),
        written.join(", ")
    );
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// velocity.svg, power.svg and min_normal_force.svg: against the last axis, one series per
/// value of the first axis when there are two.
fn write_plots(
    dir: &std::path::Path,
    axes: &[Axis],
    points: &[Point],
) -> anyhow::Result<Vec<String>> {
    let x = axes.last().expect("one axis at least");
    let (x_label, x_scale) = display(&x.key);
    let groups: Vec<(String, &[Point])> = if axes.len() == 2 {
        axes[0]
            .values
            .iter()
            .zip(points.chunks(x.values.len()))
            .map(|(v, chunk)| (format!("{v} V"), chunk))
            .collect()
    } else {
        vec![("simulation".to_string(), points)]
    };
    /// File, title, axis label, and the value plotted.
    type Figure = (
        &'static str,
        &'static str,
        &'static str,
        fn(&crate::metrics::Evaluation) -> f64,
    );
    let figures: [Figure; 3] = [
        (
            "velocity.svg",
            "mean velocity",
            "mean velocity v (mm/s)",
            |e| e.mean_velocity * 1e3,
        ),
        (
            "power.svg",
            "mean friction power",
            "mean friction power P (mW)",
            |e| e.mean_power * 1e3,
        ),
        (
            "min_normal_force.svg",
            "least normal force",
            "least normal force N_min (N)",
            |e| e.min_normal_force,
        ),
    ];
    let mut written = Vec::new();
    for (file, what, y_label, value) in figures {
        let series: Vec<Series> = groups
            .iter()
            .map(|(label, chunk)| Series {
                label: label.clone(),
                points: chunk
                    .iter()
                    .map(|p| {
                        let xv = p.values[p.values.len() - 1] * x_scale;
                        match &p.result {
                            Ok(e) => (xv, value(e), e.separated),
                            Err(_) => (xv, f64::NAN, false),
                        }
                    })
                    .collect(),
            })
            .collect();
        let title = format!(
            "{what} against {}",
            x_label.split(" (").next().unwrap_or(&x.key)
        );
        let svg = line_plot(&title, &x_label, y_label, &series).map_err(anyhow::Error::msg)?;
        let path = dir.join(file);
        write_atomic(&path, svg.as_bytes())?;
        written.push(path.display().to_string());
    }
    Ok(written)
}
