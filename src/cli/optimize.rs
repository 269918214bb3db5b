//! `stickslip optimize`: NSGA-II on the microrobot or a benchmark problem, with a progress bar,
//! checkpoint and resume, and result files written atomically.

use super::lock::{self, FolderLock};
use super::quantity::{quantity, Si};
use super::{DesignArgs, InputError};
use crate::files::write_atomic;
use crate::model::units::Quantity;
use crate::optimize::{
    Nsga2, Observer, ObserverError, Problem, RunError, Settings, Snapshot, Stopped, Tracked, Until,
};
use crate::results::{self, Finished, HistoryRow};
use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

mod checkpoint;
mod heartbeat;

use checkpoint::{RunFile, RunRecord};
use heartbeat::{Heartbeat, LOG_EVERY};

/// Options of `optimize`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// microrobot (the default), zdt1, zdt2, zdt3, dtlz2, bnh, srn, tnk or osy.
    #[arg(long)]
    problem: Option<String>,
    #[command(flatten)]
    design: DesignArgs,
    /// Individuals per generation (microrobot default: the preset's, 400; benchmarks: 100).
    #[arg(long)]
    population: Option<usize>,
    /// Generations to run in total (default: the preset's, 200).
    #[arg(long)]
    generations: Option<u64>,
    /// Random seed (default: the preset's).
    #[arg(long)]
    seed: Option<u64>,
    /// Mutation probability per variable (microrobot default: the preset's 0.02; benchmarks 1/n).
    #[arg(long)]
    mutation_rate: Option<f64>,
    /// Microrobot: `constrained` (the default: 1/v̄ and P̄, no separation allowed), `paper`
    /// (the paper's three objectives: 1/v̄, P̄ and the separation penalty) or `robust` (see
    /// `--robust`).
    #[arg(long)]
    formulation: Option<String>,
    #[command(flatten)]
    study: StudyArgs,
    /// The robust study (shorthand for `--formulation robust`): maximise p05 of v̄, minimise
    /// mean P̄, separation probability at most 1 %; it needs an uncertainty.
    #[arg(long, conflicts_with = "formulation")]
    robust: bool,
    /// Take a robust study's statistics over this file's `[uncertainty]` section (default: the
    /// preset's, if it has one).
    #[arg(long, value_name = "FILE")]
    uncertainty: Option<PathBuf>,
    /// Evaluate each generation with this command instead of in process: the designs go to its
    /// stdin as `evaluate` lines and the results come back in order on its stdout, e.g.
    /// `--evaluator "parallel --pipe -k -N 64 -S host1,host2 stickslip evaluate"`.
    #[arg(long, value_name = "CMD")]
    evaluator: Option<String>,
    /// End the evaluator command (its process group: SIGTERM, then SIGKILL) when a generation
    /// takes longer than this, units allowed (`90s`, `500ms`; a bare number is seconds), and
    /// fail the generation; default: no limit.
    #[arg(long, value_name = "DURATION", requires = "evaluator", value_parser = quantity(Quantity::Time))]
    evaluator_timeout: Option<Si>,
    /// Run a generation whose evaluator command failed or timed out again, the same designs
    /// in the same order, up to N times (0 to 100); after the last, the run stops
    /// with a checkpoint and exit 1.
    #[arg(long, value_name = "N", requires = "evaluator", default_value_t = 0,
          value_parser = clap::value_parser!(u32).range(0..=100))]
    evaluator_retries: u32,
    /// Folder for front.csv, history.csv, summary.json, selected.toml and checkpoint.json.
    #[arg(long, default_value = "optimize-out")]
    out: PathBuf,
    /// Continue the run saved in the folder's checkpoint; options that contradict it are refused.
    #[arg(long)]
    resume: bool,
    /// Print summary.json's object as one JSON line instead of the text summary.
    #[arg(long)]
    json: bool,
}

/// The study on the command line; each list given replaces the preset's (`[study]`).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct StudyArgs {
    /// Vary a robot or drive key within bounds, units allowed: `frequency=5kHz..20kHz`
    /// (repeat for each variable; default: the paper's mh, mv, f, phi).
    #[arg(long, value_name = "KEY=LO..HI", allow_hyphen_values = true)]
    vary: Vec<String>,
    /// An objective: `max:mean_velocity`, `min:input_power`, or a statistic over the
    /// uncertainty's samples, `max:mean_velocity.p05` (mean, sd, p05, p95) (1 to 3; default:
    /// max v̄, min P̄).
    #[arg(long, value_name = "max|min:FIGURE")]
    objective: Vec<String>,
    /// A constraint: `'min_normal_force>=0.1N'`, `'mean_power<=88uW'`,
    /// `'separation_probability<=0.01'` (repeatable).
    #[arg(long, value_name = "LIMIT", allow_hyphen_values = true)]
    constraint: Vec<String>,
    /// How the one design is chosen from the front: `max:FIGURE` or `min:FIGURE` (default:
    /// the largest v̄/P̄).
    #[arg(long, value_name = "max|min:FIGURE")]
    select: Option<String>,
}

impl StudyArgs {
    /// The options as study overrides.
    pub fn overrides(&self) -> crate::study::Overrides {
        crate::study::Overrides {
            vary: self.vary.clone(),
            objectives: self.objective.clone(),
            constraints: self.constraint.clone(),
            select: self.select.clone(),
        }
    }
}

/// A run in progress: the engine and what is written beside it.
struct Run {
    engine: Nsga2,
    record: RunRecord,
    generations: u64,
    history: Vec<HistoryRow>,
    seconds: f64,
    /// The output folder, held as long as the run exists.
    _lock: FolderLock,
    /// Lines while a generation is evaluated, when logging: started before the initial
    /// population, and kept to the end, so that no gap between lines exceeds [`LOG_EVERY`].
    heartbeat: Option<Heartbeat>,
}

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    super::check_out_folder(&args.out)?;
    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // ctrlc takes one handler per process; failing to set one only means Ctrl-C kills the
        // run without a checkpoint, so the error is not fatal.
        // The first signal (SIGINT, SIGTERM, SIGHUP) asks for a checkpoint at the end of the
        // generation; a second one, for a user who cannot wait that long, ends the run at once.
        // Either ends an `--evaluator` command and all it started (a terminal's Ctrl-C does not
        // reach its process group), so that its generation fails at once and nothing outlives
        // the run; the list stays locked until the exit, so that no command starts meanwhile.
        let _ = ctrlc::set_handler(move || {
            let again = flag.swap(true, Ordering::SeqCst);
            let _running = super::process_group::end_all();
            if again {
                eprintln!("interrupted again: stopped at once; checkpoint.json, if there is one, is from an earlier generation");
                std::process::exit(130);
            }
        });
    }
    let checkpoint_path = args.out.join("checkpoint.json");
    let run = if args.resume {
        resume(args, &checkpoint_path, &interrupted)?
    } else {
        let Some(run) = fresh(args, &interrupted)? else {
            eprintln!("interrupted during the initial population: nothing written");
            return Ok(ExitCode::from(130));
        };
        run
    };
    advance(run, &args.out, &interrupted, args.json)
}

/// Whether progress goes to a log as lines (stderr is not a terminal) rather than to a bar.
fn logging() -> bool {
    use std::io::IsTerminal;
    !std::io::stderr().is_terminal()
}

/// A new run: checks the options, holds the folder, evaluates the initial population
/// (interruptibly), and only then clears the folder of the previous run's results.
fn fresh(args: &Args, interrupted: &Arc<AtomicBool>) -> anyhow::Result<Option<Run>> {
    let record = RunRecord::from_args(args)?;
    let problem = record
        .build(evaluator(args, interrupted)?)
        .map_err(|e| InputError(format!("--{}", e.0)))?;
    let settings = settings_of(args, &record.base, problem.as_ref())?;
    let generations = args
        .generations
        .unwrap_or(record.base.optimizer.generations);
    check_generations(generations)
        .map_err(|e| InputError(format!("--generations {generations}: {e}")))?;
    let folder = lock::hold(&args.out)?;
    eprintln!(
        "evaluating the initial population of {}",
        settings.population
    );
    let heartbeat = logging().then(|| Heartbeat::start(0, generations));
    let started = Instant::now();
    let stop = || interrupted.load(Ordering::SeqCst);
    let engine = match Nsga2::try_new_unless(problem, settings, &stop) {
        // An evaluator command ended by the signal: the interruption is what is reported.
        Err(_) if stop() => return Ok(None),
        Err(e) => Err(anyhow::anyhow!(e)).context("the initial population: nothing written")?,
        Ok(None) => return Ok(None),
        Ok(Some(engine)) => engine,
    };
    check_some_evaluated(&engine)?;
    results::remove_results(&args.out)?;
    let history = vec![HistoryRow::of(&engine.snapshot())];
    Ok(Some(Run {
        engine,
        record,
        generations,
        history,
        seconds: started.elapsed().as_secs_f64(),
        _lock: folder,
        heartbeat,
    }))
}

/// Refuses to go on from an initial population none of whose designs evaluated: offspring of
/// failures only are a random search among failures, and a finished run would report an empty
/// front as if the study had none. The error (exit 1, nothing written) gives the most common
/// reason, which is what to fix.
fn check_some_evaluated(engine: &Nsga2) -> anyhow::Result<()> {
    let reasons = engine.problem().report().failure_reasons();
    let failed: u64 = reasons.iter().map(|(_, n)| n).sum();
    let population = engine.population().len() as u64;
    match reasons.first() {
        Some((why, n)) if failed >= population => Err(anyhow::anyhow!(
            "every design of the initial population failed ({failed} of {population}), so nothing was written; the most common reason ({n} of them): {why}"
        )),
        _ => Ok(()),
    }
}

/// The `--evaluator` command, if given, with its time limit and retries (the run's record does
/// not hold them: results are the same whoever evaluates, so a resume may use another); a retry
/// never follows a signal (`interrupted`).
fn evaluator(
    args: &Args,
    interrupted: &Arc<AtomicBool>,
) -> Result<Option<Arc<dyn crate::study::evaluator::Evaluator>>, InputError> {
    let Some(command) = &args.evaluator else {
        return Ok(None);
    };
    let timeout = args.evaluator_timeout.map(evaluator_timeout).transpose()?;
    let external = super::evaluator::External::new(command)
        .map_err(InputError)?
        .with_timeout(timeout)
        .with_retries(args.evaluator_retries, Arc::clone(interrupted));
    Ok(Some(Arc::new(external)))
}

/// The longest `--evaluator-timeout`: a year, far past any generation.
const MAX_EVALUATOR_TIMEOUT: f64 = 365.0 * 24.0 * 3600.0;

/// `--evaluator-timeout` as a duration: positive and at most [`MAX_EVALUATOR_TIMEOUT`].
fn evaluator_timeout(Si(seconds): Si) -> Result<std::time::Duration, InputError> {
    if seconds > 0.0 && seconds <= MAX_EVALUATOR_TIMEOUT {
        return Ok(std::time::Duration::from_secs_f64(seconds));
    }
    Err(InputError(format!(
        "--evaluator-timeout {}: must be more than 0 s and at most {} s (a year)",
        crate::model::text::short_number(seconds),
        MAX_EVALUATOR_TIMEOUT
    )))
}

/// Continues the run saved in `path`, refusing a damaged file or contradicting options; the
/// folder is held before the checkpoint is read.
fn resume(args: &Args, path: &Path, interrupted: &Arc<AtomicBool>) -> anyhow::Result<Run> {
    let folder = lock::hold(&args.out)?;
    let file: RunFile = checkpoint::load(path, args)?;
    let problem = file.run.build(evaluator(args, interrupted)?)?;
    let generations = args.generations.unwrap_or(file.generations);
    check_generations(generations)
        .map_err(|e| InputError(format!("--generations {generations}: {e}")))?;
    if generations < file.engine.generation {
        return Err(InputError(format!(
            "--generations {generations}: the checkpoint is at generation {} already",
            file.engine.generation
        ))
        .into());
    }
    let engine = Nsga2::from_checkpoint(problem, file.engine)
        .map_err(|e| InputError(format!("--resume: {}: {e}", path.display())))?;
    let heartbeat = logging().then(|| Heartbeat::start(engine.generation() + 1, generations));
    Ok(Run {
        engine,
        record: file.run,
        generations,
        history: file.history,
        seconds: file.seconds,
        _lock: folder,
        heartbeat,
    })
}

/// The observer that keeps the history and writes the checkpoint every 10 generations.
struct Recorder<'a> {
    path: &'a Path,
    record: &'a RunRecord,
    generations: u64,
    history: &'a mut Vec<HistoryRow>,
    /// Run time before this session, and when this session started.
    seconds: f64,
    started: Instant,
}

impl Recorder<'_> {
    fn seconds(&self) -> f64 {
        self.seconds + self.started.elapsed().as_secs_f64()
    }
}

impl Observer for Recorder<'_> {
    fn observe(&mut self, s: &Snapshot) -> Result<(), ObserverError> {
        self.history.push(HistoryRow::of(s));
        if s.generation.is_multiple_of(10) {
            let file = RunFile {
                format: checkpoint::FORMAT,
                run: self.record.clone(),
                engine: s.engine().checkpoint(),
                generations: self.generations,
                history: self.history.clone(),
                seconds: self.seconds(),
            };
            write_atomic(self.path, serde_json::to_string(&file)?.as_bytes())?;
        }
        Ok(())
    }
}

/// The observer that shows a run's progress: on a terminal a bar with the generation, the
/// rate, the front, the hypervolume, the tracked figure and the time left; elsewhere (a log
/// under nohup or a batch scheduler) the same as a line after the first generation, then at
/// least every [`LOG_EVERY`], and at the end.
struct Progress {
    bar: indicatif::ProgressBar,
    tracked: Option<Tracked>,
    generations: u64,
    /// When this session started, and its generation then.
    start: (Instant, u64),
    /// When the last generation ended, and the evaluations by then.
    since: (Instant, u64),
    /// When a line was last logged.
    logged: Option<Instant>,
    /// Lines while a generation is evaluated, when logging.
    heartbeat: Option<Heartbeat>,
}

impl Progress {
    fn new(generations: u64, engine: &Nsga2, heartbeat: Option<Heartbeat>) -> Self {
        if let Some(h) = &heartbeat {
            h.next(engine.generation() + 1);
        }
        let terminal = !logging();
        let bar = if terminal {
            indicatif::ProgressBar::new(generations)
        } else {
            indicatif::ProgressBar::hidden()
        };
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:10} {pos}/{len} {msg}")
                .expect("valid template"),
        );
        bar.set_position(engine.generation());
        let now = (Instant::now(), engine.generation());
        Progress {
            bar,
            tracked: engine.problem().report().tracked(),
            generations,
            start: now,
            since: (now.0, engine.evaluations()),
            logged: None,
            heartbeat,
        }
    }

    /// The time left at this session's pace, once a generation has run.
    fn eta(&self, generation: u64) -> String {
        let done = generation.saturating_sub(self.start.1);
        if done == 0 {
            return "-".into();
        }
        let per = self.start.0.elapsed().as_secs_f64() / done as f64;
        let left = (per * self.generations.saturating_sub(generation) as f64).round() as u64;
        match left {
            0..60 => format!("{left}s"),
            60..3600 => format!("{}m{:02}s", left / 60, left % 60),
            _ => format!("{}h{:02}m", left / 3600, left / 60 % 60),
        }
    }

    /// What the bar's message and a log line say, but the generation.
    fn status(&self, s: &Snapshot, rate: f64) -> String {
        let tracked = match (self.tracked, s.tracked) {
            (Some(t), Some(v)) => format!("  {} {v:.4} {}", t.label, t.unit),
            _ => String::new(),
        };
        format!(
            "{rate:.0}/s  hv {:.5}{tracked}  ETA {}",
            s.hypervolume,
            self.eta(s.generation)
        )
    }

    /// A log line when none was written for [`LOG_EVERY`], at the first generation and at the
    /// last.
    fn log(&mut self, s: &Snapshot, status: &str) {
        let Some(heartbeat) = &self.heartbeat else {
            return;
        };
        heartbeat.next(s.generation + 1);
        let due = self.logged.is_none_or(|t| t.elapsed() >= LOG_EVERY);
        if !(due || s.generation >= self.generations) {
            return;
        }
        eprintln!(
            "generation {}/{}  front {}  {status}",
            s.generation, self.generations, s.front_size
        );
        heartbeat.logged();
        self.logged = Some(Instant::now());
    }
}

impl Observer for Progress {
    fn observe(&mut self, s: &Snapshot) -> Result<(), ObserverError> {
        let (at, before) = self.since;
        let rate = (s.evaluations - before) as f64 / at.elapsed().as_secs_f64().max(1e-9);
        self.since = (Instant::now(), s.evaluations);
        let status = self.status(s, rate);
        self.bar.set_position(s.generation);
        self.bar.set_message(status.clone());
        self.log(s, &status);
        Ok(())
    }
}

/// Runs the remaining generations with a progress bar, checkpointing every 10; on Ctrl-C writes
/// the checkpoint and the results so far and exits with 130.
fn advance(
    mut run: Run,
    out: &Path,
    interrupted: &AtomicBool,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let checkpoint_path = out.join("checkpoint.json");
    let mut progress = Progress::new(run.generations, &run.engine, run.heartbeat.take());
    let until = Until::generation(run.generations).or_flag(interrupted);
    let Run {
        engine,
        record,
        generations,
        history,
        seconds,
        ..
    } = &mut run;
    let mut recorder = Recorder {
        path: &checkpoint_path,
        record,
        generations: *generations,
        history,
        seconds: *seconds,
        started: Instant::now(),
    };
    let stopped = engine.run(until, &mut [&mut progress, &mut recorder]);
    // Nothing is evaluated from here on.
    progress.heartbeat = None;
    *seconds = recorder.seconds();
    // Only an evaluator's failure leaves a generation to save; other errors are the files'.
    let stopped = match stopped {
        Ok(stopped) => Ok(stopped),
        Err(RunError::Evaluation(failed)) => Err(failed),
        Err(RunError::Observer(other)) => return Err(anyhow::anyhow!(other)),
    };
    save_checkpoint(&checkpoint_path, &run)?;
    let at = run.engine.generation();
    // A signal ends an evaluator command (see `run`), which then fails its generation.
    match (stopped, interrupted.load(Ordering::SeqCst)) {
        (Ok(Stopped::Reached), _) => {}
        (Ok(Stopped::Interrupted), _) | (Err(_), true) => {
            let said = format!("interrupted at generation {at}");
            return stop_early(&run, out, progress, &said, ExitCode::from(130));
        }
        (Err(failed), false) => {
            eprintln!("error: generation {}: {failed}", at + 1);
            let said = format!("stopped at generation {at}");
            return stop_early(&run, out, progress, &said, ExitCode::FAILURE);
        }
    }
    progress.bar.finish();
    let summary = results::write_outputs(out, &finished(&run))?;
    let text = if json {
        format!("{summary}\n")
    } else {
        results::summary_text(&summary, out, &run.engine.problem().variable_names())
    };
    super::write_stdout(&text)?;
    Ok(ExitCode::SUCCESS)
}

/// Ends a run before its last generation: the results so far are written beside the checkpoint,
/// and stderr says where the run stopped and how to continue.
fn stop_early(
    run: &Run,
    out: &Path,
    progress: Progress,
    said: &str,
    code: ExitCode,
) -> anyhow::Result<ExitCode> {
    progress.bar.abandon();
    results::write_outputs(out, &finished(run))?;
    let checkpoint = out.join("checkpoint.json");
    eprintln!(
        "{said}; checkpoint written to {}; continue with --resume",
        checkpoint.display()
    );
    Ok(code)
}

/// A number against its preset range ([`crate::model::PARAMS`]), as `--KEY` text.
fn check_spec(key: &str, value: f64) -> Result<(), String> {
    let spec = crate::model::spec(key).ok_or_else(|| format!("no spec for `{key}`"))?;
    Ok(spec.check(value)?)
}

/// Generations to run, against the preset range.
fn check_generations(generations: u64) -> Result<(), String> {
    check_spec("generations", generations as f64)
}

/// The preset's settings with the options in their place; population and mutation rate, when
/// not given, are the problem's (the microrobot's from the preset, a benchmark's its own).
fn settings_of(
    args: &Args,
    design: &crate::Design,
    problem: &dyn Problem,
) -> Result<Settings, InputError> {
    let preset = crate::study::nsga2_settings(&design.optimizer);
    let asked = args.population.unwrap_or(problem.default_population());
    let option = |name: &str, key: &str, v: f64| {
        check_spec(key, v).map_err(|e| InputError(format!("--{name} {v}: {e}")))
    };
    option("population", "population", asked as f64)?;
    // Presets allow any whole population and the explorer rounds it the same way, so an odd
    // one is rounded, not refused; but never silently.
    let population = asked.next_multiple_of(2);
    if population != asked {
        eprintln!("population {asked} rounded up to {population}: NSGA-II mates in pairs");
    }
    let mutation_rate = args
        .mutation_rate
        .unwrap_or(problem.default_mutation_rate());
    option("mutation-rate", "mutation_rate", mutation_rate)?;
    let seed = args.seed.unwrap_or(preset.seed);
    option("seed", "seed", seed as f64)?;
    Ok(Settings {
        population,
        mutation_rate,
        seed,
        ..preset
    })
}

/// The files' view of a run.
fn finished(run: &Run) -> Finished<'_> {
    Finished {
        engine: &run.engine,
        problem: &run.record.problem,
        formulation: run.record.formulation.as_deref(),
        base: run.record.base,
        generations: run.generations,
        history: &run.history,
        seconds: run.seconds,
    }
}

fn save_checkpoint(path: &Path, run: &Run) -> anyhow::Result<()> {
    let file = RunFile {
        format: checkpoint::FORMAT,
        run: run.record.clone(),
        engine: run.engine.checkpoint(),
        generations: run.generations,
        history: run.history.clone(),
        seconds: run.seconds,
    };
    Ok(write_atomic(
        path,
        serde_json::to_string(&file)?.as_bytes(),
    )?)
}
