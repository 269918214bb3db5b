//! `stickslip` / `stickslip tui`: the explorer, or its headless summary when stdout is not a
//! terminal.

use super::{check_option, DesignArgs, InputError};
use crate::app::workers::OptimizerOptions;
use crate::robust::{self, Uncertainty};
use crate::study::Study;
use crate::tui::render::Theme;
use crate::{metrics, report, tui};
use anyhow::Context;
use ratatui::symbols::Marker;
use std::io::IsTerminal;
use std::process::ExitCode;

/// Options of the explorer.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Args {
    #[command(flatten)]
    design: DesignArgs,
    /// The study the explorer's optimizer runs: `--vary`, `--objective`, `--constraint` as on
    /// `optimize`, over the preset's `[study]`.
    #[command(flatten)]
    study: super::optimize::StudyArgs,
    /// Plot marker: braille (finest), halfblock, dot or block (for fonts or tmux without braille).
    #[arg(long, value_enum, default_value_t = MarkerArg::Braille)]
    marker: MarkerArg,
    /// Population of the explorer's optimizer (default: the preset's).
    #[arg(long)]
    population: Option<usize>,
    /// Generations of the explorer's optimizer (default: the preset's).
    #[arg(long)]
    generations: Option<u64>,
    /// Do not run the optimizer.
    #[arg(long)]
    no_optimizer: bool,
    /// Show the robust figures under this file's `[uncertainty]` section (default: the
    /// preset's, if it has one).
    #[arg(long, value_name = "FILE")]
    uncertainty: Option<std::path::PathBuf>,
}

/// Plot markers.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default)]
pub enum MarkerArg {
    /// Braille dots (2×4 per cell).
    #[default]
    Braille,
    /// Half blocks (1×2 per cell).
    Halfblock,
    /// A dot per cell.
    Dot,
    /// A full block per cell.
    Block,
}

/// The design, the study (the preset's `[study]`, or the default around the design, with the
/// command line's lists in place of its own) and the uncertainty, as `simulate` takes it.
fn design_and_study(
    args: &Args,
) -> Result<(crate::Design, Study, Option<Uncertainty>), InputError> {
    let (design, preset_study, text) = args.design.load_with_text()?;
    let uncertainty =
        super::simulate::uncertainty(&args.design, &text, args.uncertainty.as_deref())?;
    let overrides = args.study.overrides();
    if overrides.select.is_some() {
        return Err(InputError(
            "--select is optimize's: the explorer's front lists members by v/P, v, P or Nmin (o)"
                .into(),
        ));
    }
    let study = preset_study.unwrap_or_else(|| Study::constrained(&design));
    let study = overrides
        .apply(study)
        .map_err(|e| InputError(e.to_string()))?;
    if let Some(m) = study.measures().find(|m| m.is_robust()) {
        return Err(InputError(format!(
            "the explorer's optimizer runs nominal studies; `{}` is a statistic over samples: run the robust study with `stickslip optimize` and open its selected.toml here",
            m.key()
        )));
    }
    Ok((design, study, uncertainty))
}

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let (design, study, uncertainty) = design_and_study(args)?;
    check_option(
        "population",
        "population",
        args.population.map(|n| n as f64),
    )?;
    check_option(
        "generations",
        "generations",
        args.generations.map(|n| n as f64),
    )?;
    let source = args.design.source_name();
    if !std::io::stdout().is_terminal() {
        eprintln!(
            "stdout is not a terminal: printing the headless summary instead of the explorer"
        );
        let e = metrics::evaluate(&design).context("simulation failed")?;
        let mut text = report::summary(&design, &e);
        if let Some(u) = &uncertainty {
            let r = robust::evaluate(&design, u).context("robust figures failed")?;
            text += &robust::to_text(&r);
        }
        super::write_stdout(&text)?;
        return Ok(ExitCode::SUCCESS);
    }
    let marker = match args.marker {
        MarkerArg::Braille => Marker::Braille,
        MarkerArg::Halfblock => Marker::HalfBlock,
        MarkerArg::Dot => Marker::Dot,
        MarkerArg::Block => Marker::Block,
    };
    let color = std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
    let options = tui::Options {
        theme: Theme { marker, color },
        optimizer: OptimizerOptions {
            enabled: !args.no_optimizer,
            population: args.population,
            generations: args.generations,
            study: Some(study),
        },
        uncertainty,
    };
    tui::run(design, &source, options)?;
    Ok(ExitCode::SUCCESS)
}
