//! `stickslip` / `stickslip tui`: the explorer, or its headless summary when stdout is not a
//! terminal.

use super::{check_option, DesignArgs};
use crate::app::workers::OptimizerOptions;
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

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let design = args.design.design()?;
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
        super::write_stdout(&report::summary(&design, &e))?;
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
        },
    };
    tui::run(design, &source, options)?;
    Ok(ExitCode::SUCCESS)
}
