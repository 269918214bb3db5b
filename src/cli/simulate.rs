//! `stickslip simulate`: one design, its figures, and optionally its time response as CSV.

use super::quantity::{quantity, Si};
use super::{is_stdio, write_stdout, DesignArgs, InputError, StdoutError};
use crate::dynamics::Start;
use crate::files::AtomicFile;
use crate::model::text::short_number;
use crate::model::units::Quantity;
use crate::robust::{self, Uncertainty};
use crate::trace::TraceError;
use crate::{metrics, report, trace};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Options of `simulate`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Args {
    #[command(flatten)]
    design: DesignArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Write the time response (t, x, u, v, N, contact states) to this CSV file; `-` writes it
    /// to stdout, and the figures then go to stderr.
    #[arg(long, value_name = "FILE.csv")]
    trace: Option<PathBuf>,
    /// Samples per second of the trace, units allowed (`1MHz`; a bare number is Hz).
    // Hyphen values so that `-inf` or `-1` reach our check instead of clap's "unexpected argument".
    #[arg(
        long,
        value_name = "RATE",
        default_value = "1e6",
        value_parser = quantity(Quantity::Frequency),
        allow_hyphen_values = true
    )]
    trace_rate: Si,
    /// Duration of the trace, units allowed (`10ms`; a bare number is seconds); the paper's
    /// figures show the first 3 ms.
    #[arg(
        long,
        value_name = "TIME",
        default_value = "3ms",
        value_parser = quantity(Quantity::Time),
        allow_hyphen_values = true
    )]
    trace_duration: Si,
    /// Start the trace from the steady-state guess instead of from rest.
    #[arg(long)]
    trace_steady: bool,
    /// Add the robust figures under this file's `[uncertainty]` section (default: the
    /// preset's, if it has one).
    #[arg(long, value_name = "FILE")]
    uncertainty: Option<PathBuf>,
}

/// The uncertainty of `--uncertainty FILE`, else of the preset's `[uncertainty]` section.
pub(super) fn uncertainty(
    design: &DesignArgs,
    preset_text: &str,
    file: Option<&Path>,
) -> Result<Option<Uncertainty>, InputError> {
    let found = match file {
        Some(path) => robust::from_file(path).map(Some),
        None => robust::from_preset(preset_text, &design.source_name()),
    };
    found.map_err(|e| InputError(e.to_string()))
}

/// Refuses an uncertainty that cannot be applied to `design`, naming its file and line
/// ([`Uncertainty::check_design`]).
pub(super) fn check_uncertainty(
    uncertainty: Option<&Uncertainty>,
    design: &crate::Design,
) -> Result<(), InputError> {
    uncertainty.map_or(Ok(()), |u| {
        u.check_design(design)
            .map_err(|e| InputError(e.to_string()))
    })
}

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let (design, _, text) = args.design.load_with_text()?;
    let uncertainty = uncertainty(&args.design, &text, args.uncertainty.as_deref())?;
    check_uncertainty(uncertainty.as_ref(), &design)?;
    if args.trace.is_some() {
        check_trace_options(args)?;
    }
    let eval = metrics::evaluate(&design).context("simulation failed")?;
    let robust = uncertainty
        .map(|u| robust::evaluate(&design, &u))
        .transpose()
        .context("robust figures failed")?;
    if let Some(path) = &args.trace {
        write_trace(args, &design, path)?;
    }
    let text = if args.json {
        let mut obj = report::evaluation_json(&eval);
        obj.insert("design".into(), report::design_json(&design).into());
        if let Some(r) = &robust {
            obj.insert("robust".into(), robust::to_json(r).into());
        }
        format!("{}\n", serde_json::Value::Object(obj))
    } else {
        let mut text = report::summary(&design, &eval);
        if let Some(r) = &robust {
            text += &robust::to_text(r);
        }
        if let Some(path) = &args.trace {
            let name = if is_stdio(path) {
                "stdout".to_string()
            } else {
                path.display().to_string()
            };
            text += &format!(
                "trace               {name} ({} s at {} samples/s)\n",
                args.trace_duration.0, args.trace_rate.0
            );
        }
        text
    };
    // With `--trace -` stdout carries the CSV alone, so that it stays a valid file.
    if args.trace.as_deref().is_some_and(is_stdio) {
        use std::io::Write;
        std::io::stderr()
            .write_all(text.as_bytes())
            .context("cannot write the figures to stderr")?;
    } else {
        write_stdout(&text)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Streams the time response into `path` (atomically: a failed trace leaves no file).
fn write_trace(args: &Args, design: &crate::Design, path: &Path) -> anyhow::Result<()> {
    let start = if args.trace_steady {
        Start::SteadyGuess
    } else {
        Start::Rest
    };
    let samples = trace::samples(design, start, args.trace_duration.0, args.trace_rate.0);
    if is_stdio(path) {
        // A stream cannot be taken back: a failure part-way leaves the rows so far, and exit 1.
        return match trace::write_csv(std::io::stdout().lock(), samples) {
            Err(TraceError::Write(e)) => Err(StdoutError(e).into()),
            other => Ok(other?),
        };
    }
    let mut file = AtomicFile::create_given(path)?;
    match trace::write_csv(&mut file, samples) {
        Ok(()) => Ok(file.commit()?),
        Err(TraceError::Write(e)) => Err(file.error(e).into()),
        Err(e) => Err(e.into()),
    }
}

fn check_trace_options(args: &Args) -> Result<(), InputError> {
    let rate_ok =
        args.trace_rate.0.is_finite() && args.trace_rate.0 > 0.0 && args.trace_rate.0 <= 1e9;
    if !rate_ok {
        return Err(InputError(format!(
            "--trace-rate {}: allowed (0, 1e9] samples/s",
            short_number(args.trace_rate.0)
        )));
    }
    let samples = args.trace_duration.0 * args.trace_rate.0;
    if !(args.trace_duration.0 > 0.0 && args.trace_duration.0.is_finite()) || samples > 5e7 {
        return Err(InputError(format!(
            "--trace-duration {}: must be positive and give at most 5e7 samples at --trace-rate {}",
            short_number(args.trace_duration.0),
            short_number(args.trace_rate.0)
        )));
    }
    Ok(())
}
