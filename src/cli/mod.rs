//! The command line: argument parsing (clap) and one function per subcommand. `main.rs` only
//! calls [`main`].

pub mod evaluate;
mod evaluator;
mod explore;
mod fit;
mod lock;
mod merge;
mod optimize;
mod plan;
mod process_group;
mod quantity;
mod shell;
mod simulate;
mod sweep;

use crate::model::text::cut;
use crate::model::{preset, Design};
use crate::study::Study;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The file name that stands for standard input or output, as in most Unix tools.
pub const STDIO: &str = "-";

/// The name that messages give standard input, where they would name a file.
pub const STDIN_NAME: &str = "<stdin>";

/// Whether a file option names standard input or output (`-`).
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == STDIO
}

/// Standard output could not be written (a closed pipe, a full disk).
#[derive(Debug, thiserror::Error)]
#[error("cannot write to stdout: {0}")]
pub struct StdoutError(pub std::io::Error);

/// Writes `text` to stdout and flushes it: the one way the commands print results. Unlike
/// `print!`, a failure is an error, not a panic; [`main`] ends quietly on a closed pipe.
pub fn write_stdout(text: &str) -> Result<(), StdoutError> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(StdoutError)
}

/// Refuses an option outside the range of its preset key, so that the command line and presets
/// allow the same values.
pub(crate) fn check_option(option: &str, key: &str, value: Option<f64>) -> Result<(), InputError> {
    let Some(v) = value else { return Ok(()) };
    let s = crate::model::spec(key).expect("options are checked against known preset keys");
    s.check(v)
        .map_err(|e| InputError(format!("--{option}: {e}")))
}

/// Refuses an `--out` that exists and is not a folder, before any work (bad input, exit 2).
pub(crate) fn check_out_folder(path: &std::path::Path) -> Result<(), InputError> {
    // `-` is stdin or stdout everywhere else; a folder of that name is surely not what is meant.
    if is_stdio(path) {
        return Err(InputError(
            "--out -: --out takes a folder (its files cannot go to stdout)".into(),
        ));
    }
    if path.exists() && !path.is_dir() {
        return Err(InputError(format!(
            "--out {}: exists and is not a folder",
            crate::model::text::cut(&path.to_string_lossy())
        )));
    }
    Ok(())
}

/// Input the user must fix (bad preset, bad value, bad range): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

#[derive(Parser)]
#[command(
    name = "stickslip",
    version,
    about = "Design, simulate and optimise piezo-actuated stick-slip microrobots",
    long_about = "Design, simulate and optimise the 2DOF piezo-actuated stick-slip microrobot of \
Saadabad, Moradi and Vossoughi (2019). Without a subcommand, opens the explorer on the built-in \
Table 4 design.",
    after_help = "Options written before a subcommand are that subcommand's: \
`stickslip --set frequency=1e4 simulate` is `stickslip simulate --set frequency=1e4`. \
A FILE of `-` is standard input (`--preset -`) or output (`--trace -`)."
)]
#[command(args_conflicts_with_subcommands = true, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// The explorer's options, when no subcommand is given.
    #[command(flatten)]
    explore: explore::Args,
}

/// Where a design comes from: a preset file and overrides.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct DesignArgs {
    /// Preset TOML file, `-` for stdin (default: the built-in Table 4 design).
    #[arg(long, value_name = "FILE")]
    pub preset: Option<PathBuf>,
    /// Override a preset key, e.g. `--set frequency=7000` or `--set phase=0.5pi`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl DesignArgs {
    /// Loads the preset and applies the overrides.
    pub fn design(&self) -> Result<Design, InputError> {
        Ok(self.load()?.0)
    }

    /// The design, and the study of the preset's `[study]` section if it has one (around the
    /// design after `--set`, whose `normal_force_margin` the default study uses). The preset is
    /// read once, so `--preset -` works too.
    pub fn load(&self) -> Result<(Design, Option<Study>), InputError> {
        self.load_with_text().map(|(d, study, _)| (d, study))
    }

    /// [`DesignArgs::load`], and the preset's text for the other sections it may hold
    /// (`[uncertainty]`).
    pub fn load_with_text(&self) -> Result<(Design, Option<Study>, String), InputError> {
        let name = self.source_name();
        let text = match self.preset.as_deref() {
            Some(path) if is_stdio(path) => stdin_text(),
            // A built-in name (`--preset table1`) where no file of that name is.
            Some(path) if !path.exists() && built_in_name(path).is_some() => {
                Ok(built_in_name(path)
                    .and_then(built_in_preset)
                    .unwrap_or_default())
            }
            Some(path) => preset::read_text(path),
            None => Ok(preset::BUILTIN_TABLE4.to_string()),
        }
        .map_err(|e| InputError(e.to_string()))?;
        let mut d = preset::parse(&text, &name).map_err(|e| InputError(e.to_string()))?;
        let mut given = crate::model::GivenKeys::default();
        for a in &self.set {
            d.apply_assignment_once(a, &mut given)
                .map_err(|e| InputError(format!("--set {}: {e}", cut(a))))?;
        }
        d.check_consistency().map_err(InputError)?;
        let study =
            crate::study::from_preset(&text, &name, &d).map_err(|e| InputError(e.to_string()))?;
        Ok((d, study, text))
    }

    /// Where the design comes from, as messages and the explorer name it.
    pub fn source_name(&self) -> String {
        match self.preset.as_deref() {
            None => "built-in Table 4".to_string(),
            Some(path) if is_stdio(path) => STDIN_NAME.to_string(),
            Some(path) if !path.exists() && built_in_name(path).is_some() => {
                format!("built-in {}", path.display())
            }
            Some(path) => path.display().to_string(),
        }
    }
}

/// The name of a built-in design that `path` spells, if it does.
fn built_in_name(path: &Path) -> Option<&str> {
    let name = path.to_str()?;
    BUILT_IN.iter().any(|(n, _, _)| *n == name).then_some(name)
}

/// The text of a preset on standard input (`--preset -`, at most
/// [`crate::files::READ_LIMIT`] bytes); errors name `<stdin>` and the line, as they name a
/// file's.
fn stdin_text() -> Result<String, preset::PresetError> {
    let bytes =
        crate::files::read_limited(std::io::stdin().lock()).map_err(|e| preset::PresetError {
            source_name: STDIN_NAME.to_string(),
            line: None,
            message: format!("cannot read: {e}"),
        })?;
    preset::utf8_text(bytes, STDIN_NAME)
}

#[derive(Subcommand)]
enum Command {
    /// Open the explorer (the default): live simulation, optimizer and Pareto front.
    Tui(explore::Args),
    /// Simulate one design and print v̄, P̄, N_min, sticking and the energy balance.
    Simulate(simulate::Args),
    /// Evaluate designs given as JSON lines on stdin, in parallel, one JSON line out per line in.
    Evaluate(evaluate::Args),
    /// Optimise with NSGA-II: the microrobot (the paper's Section 3) or a benchmark problem.
    Optimize(optimize::Args),
    /// The paper's sweeps around a design: CSV and SVG plots.
    Sweep(sweep::Args),
    /// Join the parts of a sweep run with `sweep --shard I/N` into one sweep.csv and its plots.
    Merge(merge::Args),
    /// Fit model parameters (friction, damping, ...) to measured velocities, with uncertainties.
    Fit(fit::Args),
    /// Plan the least-power drive (V, f, φ) that reaches a wanted velocity without separation.
    Plan(plan::Args),
    /// Print a named design of the paper as a preset TOML (table1, table4, prototype).
    Preset {
        /// table1, table4 or prototype.
        name: String,
    },
    /// Print a shell completion script to stdout (README, "Install", says where it goes).
    Completions {
        /// The shell whose script to print.
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff) to stdout: the program's, or one subcommand's.
    Man {
        /// The subcommand whose page to print (its page is `stickslip-NAME(1)`).
        subcommand: Option<String>,
    },
}

/// Reports what clap refused (exit 2), or prints help and version (exit 0). clap echoes the
/// offending value whole, so each line of its message is cut like any echoed user text.
fn parse_failure(e: clap::Error) -> ExitCode {
    if !e.use_stderr() {
        let _ = write_stdout(&e.render().to_string());
        return ExitCode::SUCCESS;
    }
    let text = e.render().to_string();
    let lines: Vec<String> = text.lines().map(cut_line).collect();
    eprintln!("{}", lines.join("\n"));
    ExitCode::from(2)
}

/// A line of a message, cut to twice the echo limit (a line also holds the message's own words).
fn cut_line(line: &str) -> String {
    let limit = 2 * crate::model::text::ECHO_LIMIT;
    match line.char_indices().nth(limit) {
        Some((end, _)) => format!("{}…", &line[..end]),
        None => line.to_string(),
    }
}

/// Runs the command line; the exit code is 0, 1 (runtime failure) or 2 (bad input).
pub fn main() -> ExitCode {
    let args = shell::hoist_options(std::env::args_os().collect(), &Cli::command());
    let parsed = Cli::command()
        .try_get_matches_from(args)
        .and_then(|m| Cli::from_arg_matches(&m).map(|cli| (m, cli)));
    let (matches, cli) = match parsed {
        Ok(parsed) => parsed,
        Err(e) => return parse_failure(e),
    };
    let result = check_stdin_use(&matches)
        .map_err(anyhow::Error::from)
        .and_then(|()| run(cli));
    exit_code(result)
}

/// `evaluate` reads its designs from stdin, so its preset cannot come from there too.
fn check_stdin_use(matches: &clap::ArgMatches) -> Result<(), InputError> {
    let preset = matches
        .subcommand_matches("evaluate")
        .and_then(|m| m.get_one::<PathBuf>("preset"));
    match preset {
        Some(path) if is_stdio(path) => Err(InputError(
            "--preset -: evaluate reads its designs from stdin; give the preset as a file".into(),
        )),
        _ => Ok(()),
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Some(Command::Simulate(args)) => simulate::run(&args),
        Some(Command::Evaluate(args)) => evaluate::run(&args),
        Some(Command::Optimize(args)) => optimize::run(&args),
        Some(Command::Sweep(args)) => sweep::run_sweep(&args),
        Some(Command::Merge(args)) => merge::run(&args),
        Some(Command::Plan(args)) => plan::run(&args),
        Some(Command::Fit(args)) => fit::run(&args),
        Some(Command::Preset { name }) => print_preset(&name),
        Some(Command::Completions { shell }) => shell::completions(shell, Cli::command()),
        Some(Command::Man { subcommand }) => shell::man(subcommand.as_deref(), Cli::command()),
        Some(Command::Tui(args)) => explore::run(&args),
        None => explore::run(&cli.explore),
    }
}

/// The exit code of a run's result, with its error reported on stderr.
fn exit_code(result: anyhow::Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        // A reader that stops reading (`| head`, `| true`) is not a failure: end quietly, as
        // Unix filters do.
        Err(e) if is_closed_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<InputError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

fn is_closed_pipe(e: &anyhow::Error) -> bool {
    e.downcast_ref::<StdoutError>()
        .is_some_and(|StdoutError(io)| io.kind() == std::io::ErrorKind::BrokenPipe)
}

/// The paper's designs by name, with the title their preset carries.
const BUILT_IN: [(&str, crate::model::Named, &str); 3] = [
    (
        "table1",
        crate::model::Named::Table1,
        "Table 1: the paper's initial design",
    ),
    (
        "table4",
        crate::model::Named::Table4,
        "Table 4: the paper's optimised design (built-in default)",
    ),
    (
        "prototype",
        crate::model::Named::Prototype,
        "Section 6: the fabricated prototype",
    ),
];

/// The preset text of a built-in design by name.
fn built_in_preset(name: &str) -> Option<String> {
    let (_, which, title) = BUILT_IN.iter().find(|(n, _, _)| *n == name)?;
    Some(preset::to_toml(&Design::named(*which), title))
}

fn print_preset(name: &str) -> anyhow::Result<ExitCode> {
    let Some(text) = built_in_preset(name) else {
        let known: Vec<&str> = BUILT_IN.iter().map(|(n, _, _)| *n).collect();
        let message = format!(
            "unknown preset `{}`; known: {}",
            cut(name),
            known.join(", ")
        );
        return Err(InputError(message).into());
    };
    write_stdout(&text)?;
    Ok(ExitCode::SUCCESS)
}
