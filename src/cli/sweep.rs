//! `stickslip sweep KIND`: the paper's sweeps around a design, as CSV and SVG plots.

use super::quantity::{quantity, Si};
use super::{write_stdout, DesignArgs, InputError};
use crate::figures::Fig;
use crate::files::{commit_all, AtomicFile};
use crate::model::spec;
use crate::model::text::{cut, short_number};
use crate::model::units::Quantity;
use crate::report::plots::{line_plot, typeset, AxisSpec, Plot, Scale, Series, DEFAULT_SIZE};
use crate::sweep::{
    part_positions, run_rows, to_csv, Axis, Options, Row, Shard, Starts, BAND_FIGURES,
};
use std::f64::consts::PI;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// What to sweep.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// f over 5–20 kHz for V ∈ {20, 40, …, 160} V (the paper's Figs. 13–14).
    FrequencyAmplitude,
    /// φh over [0, 2π] with φv = 0 (Figs. 15–16).
    Phase,
    /// μ over [0.02, 1] (Figs. 17–18).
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
    /// Start of the swept range: SI, or with a unit of the key (`5kHz`, `0.25pi`); defaults:
    /// the paper's ranges.
    // Hyphen values so that `-inf` reaches our check instead of clap's "unexpected argument".
    #[arg(long, allow_hyphen_values = true)]
    from: Option<String>,
    /// End of the swept range: SI, or with a unit of the key.
    #[arg(long, allow_hyphen_values = true)]
    to: Option<String>,
    /// Points in the swept range, ends included.
    #[arg(long)]
    steps: Option<usize>,
    /// Amplitudes of the frequency-amplitude sweep, comma separated, units allowed (a bare
    /// number is volts).
    #[arg(
        long,
        allow_hyphen_values = true,
        value_delimiter = ',',
        value_parser = quantity(Quantity::Voltage),
        default_value = "20,40,60,80,100,120,140,160"
    )]
    amplitudes: Vec<Si>,
    /// Folder for sweep.csv and the SVG plots.
    #[arg(long, default_value = "sweep-out")]
    out: PathBuf,
    /// Width of the plots in pixels (default 900).
    #[arg(long, value_parser = clap::value_parser!(u32).range(400..=10_000))]
    width: Option<u32>,
    /// Height of the plots in pixels (default 560).
    #[arg(long, value_parser = clap::value_parser!(u32).range(300..=10_000))]
    height: Option<u32>,
    /// Compute only the I-th of N interleaved parts of the grid (`3/8`): sweep.csv holds its
    /// rows and shard.json what `stickslip merge` needs to join the parts.
    #[arg(long, value_name = "I/N", value_parser = Shard::parse)]
    shard: Option<Shard>,
    /// Add each point's robust band (mean, p05, p95, separation probability) under this file's
    /// `[uncertainty]` section (default: the preset's, if it has one).
    #[arg(long, value_name = "FILE")]
    uncertainty: Option<PathBuf>,
    /// Start every point from the steady guess instead of its neighbour's steady state
    /// (the baseline the warm chains are measured against; figures agree within the accuracy
    /// test's tolerances, not to the bit).
    #[arg(long)]
    cold: bool,
    /// Print the summary as one JSON object (designs, separated_designs, failed, seconds, wrote).
    #[arg(long)]
    json: bool,
}

/// The file of a part that says which sweep it belongs to and which part it is.
pub(super) const SHARD_FILE: &str = "shard.json";

/// The plots of a whole sweep.
pub(super) const PLOT_FILES: [&str; 3] = ["velocity.svg", "power.svg", "min_normal_force.svg"];

/// What makes two parts parts of the same sweep: the axes, every setting of the base design,
/// the plot size, the uncertainty and the points per warm-start chain (1 for `--cold`).
pub(super) fn identity(
    axes: &[Axis],
    design: &crate::Design,
    size: (u32, u32),
    uncertainty: &serde_json::Value,
    chain: usize,
) -> serde_json::Value {
    let settings: serde_json::Map<String, serde_json::Value> = crate::model::PARAMS
        .iter()
        .filter_map(|p| Some((p.key.to_string(), design.get(p.key)?.into())))
        .collect();
    let axes: Vec<serde_json::Value> = axes
        .iter()
        .map(|a| serde_json::json!({"key": a.key, "values": a.values}))
        .collect();
    serde_json::json!({
        "axes": axes, "settings": settings, "size": [size.0, size.1], "uncertainty": uncertainty,
        "chain": chain,
    })
}

/// A sweep's default range (`from`, `to`), when it has one.
type DefaultRange = Option<(f64, f64)>;

/// The swept key, the paper's default range and steps.
fn defaults(kind: Kind, key: Option<&str>) -> Result<(String, DefaultRange, usize), InputError> {
    Ok(match kind {
        Kind::FrequencyAmplitude => ("frequency".into(), Some((5e3, 20e3)), 61),
        Kind::Phase => ("phase".into(), Some((0.0, 2.0 * PI)), 73),
        // The paper's μ = 0, 0.02, …, 1 without 0, which has no steady state of its own
        // (without friction every drift is one) and is outside the region.
        Kind::Friction => ("friction_coefficient".into(), Some((0.02, 1.0)), 50),
        Kind::Amplitude => ("amplitude".into(), Some((10.0, 160.0)), 31),
        Kind::Key => {
            let key = key.ok_or_else(|| InputError("sweep key needs --key NAME".into()))?;
            let s = crate::model::spec_or_error(key).map_err(|e| InputError(e.to_string()))?;
            if !s.section.is_design() {
                return Err(InputError(format!(
                    "--key {}: only [robot] and [drive] keys can be swept",
                    cut(key)
                )));
            }
            (s.key.to_string(), None, 41)
        }
    })
}

/// How a key is shown on a plot axis, and the factor from SI to the axis unit.
fn display(key: &str) -> (AxisSpec, f64) {
    let axis = |name: &str, unit: &str, scale| AxisSpec {
        name: name.into(),
        unit: unit.into(),
        scale,
    };
    match key {
        "frequency" => (axis("frequency f", "kHz", Scale::Linear), 1e-3),
        "phase" => (axis("phase φ", "rad", Scale::Pi), 1.0),
        "friction_coefficient" => (axis("friction coefficient μ", "", Scale::Linear), 1.0),
        "amplitude" => (axis("amplitude V", "V", Scale::Linear), 1.0),
        "main_mass" | "horizontal_mass" | "vertical_mass" => (axis(key, "g", Scale::Linear), 1e3),
        other => {
            let unit = spec(other).map_or("", |s| s.unit);
            (axis(other, unit, Scale::Linear), 1.0)
        }
    }
}

pub(super) fn run_sweep(args: &Args) -> anyhow::Result<ExitCode> {
    super::check_out_folder(&args.out)?;
    let (design, _, text) = args.design.load_with_text()?;
    let uncertainty =
        super::simulate::uncertainty(&args.design, &text, args.uncertainty.as_deref())?;
    let axes = axes(args)?;
    // Every point sets the axes' keys on the base design, so one point stands for all.
    let first: Vec<f64> = axes.iter().map(|a| a.values[0]).collect();
    let point = crate::sweep::point_design(&design, &axes, &first)
        .map_err(|e| InputError(e.to_string()))?;
    super::simulate::check_uncertainty(uncertainty.as_ref(), &point)?;
    // The folder is made and held before the (possibly long) run, so that a bad or busy --out
    // fails at once; one this run made and left empty is removed again.
    let _lock = super::lock::hold(&args.out)?;
    let grid_size = axes.iter().map(|a| a.values.len()).product::<usize>();
    let starts = if args.cold {
        Starts::Cold
    } else {
        Starts::Warm
    };
    let total = part_positions(&axes, starts.chain(), args.shard).len() as u64;
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} designs {per_sec}")
            .expect("valid template"),
    );
    let started = Instant::now();
    let options = Options {
        shard: args.shard,
        uncertainty: uncertainty.as_ref(),
        starts,
    };
    let rows = run_rows(&design, &axes, &options, &|| bar.inc(1));
    let banded = uncertainty.is_some();
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    let size = (
        args.width.unwrap_or(DEFAULT_SIZE.0),
        args.height.unwrap_or(DEFAULT_SIZE.1),
    );
    let base = base_name(&args.design);
    let contents = match args.shard {
        None => whole_files(
            &axes,
            &rows,
            size,
            banded,
            &base_caption(&base, &design, &axes),
        )?,
        Some(shard) => {
            let part = serde_json::json!({
                "shard": shard.index, "of": shard.count, "points": grid_size, "base": base,
                "sweep": identity(&axes, &design, size, &uncertainty.as_ref().map(crate::robust::describe).into(), starts.chain()),
            });
            let text = serde_json::to_string_pretty(&part)? + "\n";
            vec![
                ("sweep.csv", to_csv(&axes, &rows, banded)?),
                (SHARD_FILE, text.into_bytes()),
            ]
        }
    };
    let written = write_outputs(&args.out, contents)?;
    crate::provenance::write(&args.out, &crate::provenance::record(None, &design, &[]))?;
    report(&rows, seconds, &written, args.json)
}

/// The closing line of a sweep or merge; exit 1 when a point failed.
pub(super) fn report(
    rows: &[Row],
    seconds: f64,
    written: &[String],
    json: bool,
) -> anyhow::Result<ExitCode> {
    let failed = rows.iter().filter(|p| p.result.is_err()).count();
    let separated = rows
        .iter()
        .filter(|p| p.result.as_ref().is_ok_and(|e| e.separated))
        .count();
    let text = if json {
        let summary = serde_json::json!({
            "designs": rows.len(), "separated_designs": separated, "failed": failed,
            "seconds": seconds, "wrote": written,
        });
        format!("{summary}\n")
    } else {
        format!(
            "{} designs in {seconds:.2} s ({separated} separated, {failed} failed); wrote {}\n",
            rows.len(),
            written.join(", ")
        )
    };
    write_stdout(&text)?;
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// sweep.csv and the plots of a whole sweep, `subtitle` under each plot's title.
pub(super) fn whole_files(
    axes: &[Axis],
    rows: &[Row],
    size: (u32, u32),
    banded: bool,
    subtitle: &str,
) -> anyhow::Result<Vec<(&'static str, Vec<u8>)>> {
    let mut contents = vec![("sweep.csv", to_csv(axes, rows, banded)?)];
    contents.extend(plots(axes, rows, size, subtitle));
    Ok(contents)
}

/// Where the base design came from, as the figures name it: `built-in Table 4`, the preset's
/// path, and `with --set` when options changed it (its values are in the subtitle).
fn base_name(design: &DesignArgs) -> String {
    match design.set.is_empty() {
        true => design.source_name(),
        false => format!("{} with --set", design.source_name()),
    }
}

/// The keys of the base design a figure's subtitle shows, when not swept: the bodies, friction
/// and damping (what the paper varies and what is least known), then the drive (the stack
/// amplitudes only when set).
const BASE_KEYS: [&str; 10] = [
    "main_mass",
    "horizontal_mass",
    "vertical_mass",
    "friction_coefficient",
    "damping",
    "amplitude",
    "horizontal_amplitude",
    "vertical_amplitude",
    "frequency",
    "phase",
];

/// A sweep's subtitle: `base: NAME (M 50 g, mh 14.7 g, …)`, the base design's values of
/// [`BASE_KEYS`] and of its waveform keys ([`crate::report::wave_keys`]) not swept, with the
/// parameter table's labels and display units, so that a figure says what it was computed
/// around.
pub(super) fn base_caption(name: &str, design: &crate::Design, axes: &[Axis]) -> String {
    let swept = |key: &str| axes.iter().any(|a| a.key == key);
    let mut values: Vec<String> = BASE_KEYS
        .iter()
        .filter(|key| !swept(key))
        .filter_map(|key| {
            let s = spec(key)?;
            Some(typeset(&format!("{} {}", s.label, s.show(s.get(design)?))))
        })
        .collect();
    let waves = crate::report::wave_keys(design);
    let unswept = waves.iter().filter(|key| !swept(key));
    values.extend(unswept.filter_map(|key| Some(typeset(&crate::report::key_text(design, key)?))));
    format!("base: {name} ({})", values.join(", "))
}

/// The swept axes from the options, every value checked: bad input is exit 2 before any run.
fn axes(args: &Args) -> Result<Vec<Axis>, InputError> {
    let (key, range, steps) = defaults(args.kind, args.key.as_deref())?;
    let read = |option: &str, text: &Option<String>| -> Result<Option<f64>, InputError> {
        let s = crate::model::spec_or_error(&key).map_err(|e| InputError(e.to_string()))?;
        text.as_deref()
            .map(|t| {
                s.parse(t)
                    .map_err(|e| InputError(format!("--{option}: {e}")))
            })
            .transpose()
    };
    let (from, to) = (read("from", &args.from)?, read("to", &args.to)?);
    let (from, to) = match (from, to, range) {
        (Some(from), Some(to), _) => (from, to),
        (from, to, Some((f, t))) => (from.unwrap_or(f), to.unwrap_or(t)),
        _ => {
            return Err(InputError(format!(
                "sweep key needs --from and --to for `{key}`"
            )))
        }
    };
    check_value(&format!("--from {}", short_number(from)), &key, from)?;
    check_value(&format!("--to {}", short_number(to)), &key, to)?;
    let steps = args.steps.unwrap_or(steps);
    let x_axis = Axis::linear(&key, from, to, steps).map_err(|e| InputError(e.to_string()))?;
    if args.kind != Kind::FrequencyAmplitude {
        return Ok(vec![x_axis]);
    }
    for &Si(v) in &args.amplitudes {
        check_value(&format!("--amplitudes {}", short_number(v)), "amplitude", v)?;
    }
    let amplitudes = Axis::list("amplitude", args.amplitudes.iter().map(|a| a.0).collect())
        .map_err(|e| InputError(e.to_string()))?;
    Ok(vec![amplitudes, x_axis])
}

/// A swept value must be allowed for its key, e.g. "--from nan: `phase` must be a finite number".
fn check_value(option: &str, key: &str, value: f64) -> Result<(), InputError> {
    let s = crate::model::spec_or_error(key).map_err(|e| InputError(e.to_string()))?;
    s.check(value)
        .map_err(|e| InputError(format!("{option}: `{}` {e}", s.key)))
}

/// Writes the files of a sweep (or part) as one set: every file goes to a temporary first, and
/// they are renamed only when all were written, so the folder never mixes a new CSV with old
/// plots. The files of the other kind (a part's shard.json, a whole sweep's plots) left by an
/// earlier run are then removed, so that the folder holds one kind.
pub(super) fn write_outputs(
    dir: &Path,
    contents: Vec<(&'static str, Vec<u8>)>,
) -> anyhow::Result<Vec<String>> {
    let mut files = Vec::new();
    for (name, bytes) in &contents {
        let mut file = AtomicFile::create(&dir.join(name))?;
        file.write_all(bytes).map_err(|e| file.error(e))?;
        files.push(file);
    }
    let written = files
        .iter()
        .map(|f| f.path().display().to_string())
        .collect();
    commit_all(files)?;
    for stale in PLOT_FILES.iter().chain([&SHARD_FILE]) {
        if !contents.iter().any(|(name, _)| name == stale) {
            let _ = std::fs::remove_file(dir.join(stale));
        }
    }
    Ok(written)
}

/// velocity.svg, power.svg and min_normal_force.svg of `size` pixels: against the last axis,
/// one series per value of the first axis when there are two, a separated point a cross in its
/// series' colour; under uncertainty each curve has its p05–p95 band shaded in its colour.
fn plots(
    axes: &[Axis],
    points: &[Row],
    size: (u32, u32),
    subtitle: &str,
) -> Vec<(&'static str, Vec<u8>)> {
    let x = axes.last().expect("one axis at least");
    let (x_axis, x_scale) = display(&x.key);
    let groups: Vec<(String, &[Row])> = if axes.len() == 2 {
        axes[0]
            .values
            .iter()
            .zip(points.chunks(x.values.len()))
            .map(|(v, chunk)| (format!("{v} V"), chunk))
            .collect()
    } else {
        vec![("simulation".to_string(), points)]
    };
    let banded = points
        .iter()
        .any(|p| p.result.as_ref().is_ok_and(|e| e.band.is_some()));
    // Quantity, unit, and the factor from SI to that unit, of each of BAND_FIGURES (the
    // figures of PLOT_FILES, in order).
    let looks = [
        ("mean velocity v\u{304}", "mm/s", 1e3),
        ("mean friction power P\u{304}", "mW", 1e3),
        ("least normal force Nₘᵢₙ", "N", 1.0),
    ];
    let mut svgs = Vec::new();
    let figures = PLOT_FILES.into_iter().zip(BAND_FIGURES).zip(looks);
    for ((file, key), (quantity, unit, factor)) in figures {
        let x_of = |p: &Row| p.values[p.values.len() - 1] * x_scale;
        let curve = |label: &String, chunk: &[Row]| Series {
            label: label.clone(),
            points: chunk
                .iter()
                .map(|p| match p.result.as_ref() {
                    Ok(e) => (x_of(p), row_value(e, key) * factor, e.separated),
                    Err(_) => (x_of(p), f64::NAN, false),
                })
                .collect(),
            band: match banded {
                true => chunk
                    .iter()
                    .map(|p| band_at(p, key, factor, x_of(p)))
                    .collect(),
                false => Vec::new(),
            },
            ..Series::default()
        };
        let series = groups.iter().map(|(l, chunk)| curve(l, chunk)).collect();
        let plot = Plot {
            title: format!("{quantity} against {}", x_axis.name),
            subtitle: subtitle.to_string(),
            x: x_axis.clone(),
            y: AxisSpec {
                name: quantity.into(),
                unit: unit.into(),
                scale: Scale::Linear,
            },
            series,
            size,
        };
        svgs.push((file, line_plot(&plot).into_bytes()));
    }
    svgs
}

/// A row's (x, p05, p95) of a figure in plot units; NaN ends where it has no band.
fn band_at(p: &Row, key: Fig, factor: f64, x: f64) -> (f64, f64, f64) {
    let band = p.result.as_ref().ok().and_then(|e| e.band);
    let at = |s: &str| {
        band.and_then(|b| b.get(key, s))
            .map_or(f64::NAN, |v| v * factor)
    };
    (x, at("p05"), at("p95"))
}

/// A nominal figure of a row by key (SI).
fn row_value(e: &crate::sweep::RowFigures, key: Fig) -> f64 {
    match key {
        Fig::MeanVelocity => e.mean_velocity,
        Fig::MeanPower => e.mean_power,
        _ => e.min_normal_force,
    }
}
