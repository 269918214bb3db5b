//! `stickslip optimize`: NSGA-II on the microrobot or a benchmark problem, with a progress bar,
//! checkpoint and resume, and result files written atomically.

use super::{provenance, DesignArgs, InputError};
use crate::metrics::Evaluation;
use crate::model::preset::write_atomic;
use crate::optimize::{hypervolume, Individual, Nsga2, Problem, Settings};
use crate::report::{described_preset, figures_text};
use crate::study::problem::{self as microrobot, StudyProblem};
use anyhow::Context;
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

mod checkpoint;

use checkpoint::{Built, RunFile, RunRecord};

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
    /// Microrobot: `constrained` (the default: 1/v̄ and P̄, no separation allowed) or `paper`
    /// (the paper's three objectives: 1/v̄, P̄ and the separation penalty).
    #[arg(long)]
    formulation: Option<String>,
    #[command(flatten)]
    study: StudyArgs,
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
    /// An objective: `max:mean_velocity`, `min:input_power` (1 to 3; default: max v̄, min P̄).
    #[arg(long, value_name = "max|min:FIGURE")]
    objective: Vec<String>,
    /// A constraint: `'min_normal_force>=0.1N'`, `'mean_power<=88uW'` (repeatable).
    #[arg(long, value_name = "FIGURE>=NUMBER", allow_hyphen_values = true)]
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

#[derive(Clone, Serialize, Deserialize)]
struct HistoryRow {
    generation: u64,
    evaluations: u64,
    front_size: usize,
    feasible: usize,
    hypervolume: f64,
    best_ratio: Option<f64>,
}

/// The result files of a run, all replaced together: a new run removes the previous run's.
const RESULT_FILES: [&str; 6] = [
    "front.csv",
    "history.csv",
    "summary.json",
    "selected.toml",
    provenance::FILE,
    "checkpoint.json",
];

/// A run in progress: the engine and what is written beside it.
struct Run {
    engine: Nsga2,
    record: RunRecord,
    robot: Option<Arc<StudyProblem>>,
    generations: u64,
    history: Vec<HistoryRow>,
    seconds: f64,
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
        let _ = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::SeqCst) {
                eprintln!("interrupted again: stopped at once; checkpoint.json, if there is one, is from an earlier generation");
                std::process::exit(130);
            }
        });
    }
    let checkpoint_path = args.out.join("checkpoint.json");
    let run = if args.resume {
        resume(args, &checkpoint_path)?
    } else {
        let Some(run) = fresh(args, &interrupted)? else {
            eprintln!("interrupted during the initial population: nothing written");
            return Ok(ExitCode::from(130));
        };
        run
    };
    advance(run, &args.out, &interrupted, args.json)
}

/// A new run: checks the options, evaluates the initial population (interruptibly), and only
/// then clears the folder of the previous run's results.
fn fresh(args: &Args, interrupted: &AtomicBool) -> anyhow::Result<Option<Run>> {
    let record = RunRecord::from_args(args)?;
    let Built { problem, robot } = record
        .build()
        .map_err(|e| InputError(format!("--{}", e.0)))?;
    let settings = settings_of(args, &record.base, problem.as_ref(), robot.is_some())?;
    let generations = args
        .generations
        .unwrap_or(record.base.optimizer.generations);
    check_generations(generations)
        .map_err(|e| InputError(format!("--generations {generations}: {e}")))?;
    eprintln!(
        "evaluating the initial population of {}",
        settings.population
    );
    let started = Instant::now();
    let stop = || interrupted.load(Ordering::SeqCst);
    let Some(engine) = Nsga2::new_unless(problem, settings, &stop) else {
        return Ok(None);
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    remove_results(&args.out)?;
    let history = vec![history_row(&engine, robot.is_some())];
    Ok(Some(Run {
        engine,
        record,
        robot,
        generations,
        history,
        seconds: started.elapsed().as_secs_f64(),
    }))
}

/// Removes the result files of a previous run, so that none is left beside the new run's.
fn remove_results(dir: &Path) -> anyhow::Result<()> {
    remove_results_named(dir, &RESULT_FILES)
}

/// Removes the named files of `dir` that exist; the error names the file.
fn remove_results_named(dir: &Path, names: &[&str]) -> anyhow::Result<()> {
    for name in names {
        let path = dir.join(name);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(e).with_context(|| format!("cannot remove {}", path.display()))
            }
            _ => {}
        }
    }
    Ok(())
}

/// Continues the run saved in `path`, refusing a damaged file or contradicting options.
fn resume(args: &Args, path: &Path) -> anyhow::Result<Run> {
    let file: RunFile = checkpoint::load(path, args)?;
    let Built { problem, robot } = file.run.build()?;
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
    Ok(Run {
        engine,
        record: file.run,
        robot,
        generations,
        history: file.history,
        seconds: file.seconds,
    })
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
    let bar = progress_bar(run.generations, run.engine.generation());
    let started = Instant::now();
    let base_seconds = run.seconds;
    let mut since = (Instant::now(), run.engine.evaluations());
    while run.engine.generation() < run.generations {
        if interrupted.load(Ordering::SeqCst) {
            bar.abandon();
            run.seconds = base_seconds + started.elapsed().as_secs_f64();
            save_checkpoint(&checkpoint_path, &run)?;
            write_outputs(out, &run)?;
            eprintln!(
                "interrupted at generation {}; checkpoint written to {}; continue with --resume",
                run.engine.generation(),
                checkpoint_path.display()
            );
            return Ok(ExitCode::from(130));
        }
        run.engine.step();
        let row = history_row(&run.engine, run.robot.is_some());
        let rate =
            (run.engine.evaluations() - since.1) as f64 / since.0.elapsed().as_secs_f64().max(1e-9);
        since = (Instant::now(), run.engine.evaluations());
        bar.set_position(run.engine.generation());
        bar.set_message(progress_message(rate, &row));
        run.history.push(row);
        if run.engine.generation().is_multiple_of(10) {
            run.seconds = base_seconds + started.elapsed().as_secs_f64();
            save_checkpoint(&checkpoint_path, &run)?;
        }
    }
    bar.finish();
    run.seconds = base_seconds + started.elapsed().as_secs_f64();
    save_checkpoint(&checkpoint_path, &run)?;
    let summary = write_outputs(out, &run)?;
    let text = if json {
        format!("{summary}\n")
    } else {
        summary_text(&summary, out)
    };
    super::write_stdout(&text)?;
    Ok(ExitCode::SUCCESS)
}

fn progress_bar(generations: u64, at: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(generations);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} gen {pos}/{len} {msg}")
            .expect("valid template"),
    );
    bar.set_position(at);
    bar
}

fn progress_message(rate: f64, row: &HistoryRow) -> String {
    format!(
        "{rate:.0} evals/s  front {}  hv {:.5}{}",
        row.front_size,
        row.hypervolume,
        row.best_ratio
            .map(|r| format!("  best v/P {:.4} mm/s per mW", r))
            .unwrap_or_default()
    )
}

/// A number against its preset range ([`crate::model::PARAMS`]), as `--KEY` text.
fn check_spec(key: &str, value: f64) -> Result<(), String> {
    let spec = crate::model::spec(key).ok_or_else(|| format!("no spec for `{key}`"))?;
    spec.check(value)
}

/// Generations to run, against the preset range.
fn check_generations(generations: u64) -> Result<(), String> {
    check_spec("generations", generations as f64)
}

fn settings_of(
    args: &Args,
    design: &crate::Design,
    problem: &dyn Problem,
    is_robot: bool,
) -> Result<Settings, InputError> {
    let o = &design.optimizer;
    let asked = args
        .population
        .unwrap_or(if is_robot { o.population } else { 100 });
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
    let seed = args.seed.unwrap_or(o.seed);
    option("seed", "seed", seed as f64)?;
    Ok(Settings {
        population,
        mutation_rate,
        crossover_rate: o.crossover_rate,
        crossover_eta: o.crossover_eta,
        mutation_eta: o.mutation_eta,
        seed,
    })
}

fn history_row(engine: &Nsga2, is_robot: bool) -> HistoryRow {
    let pop = engine.population();
    HistoryRow {
        generation: engine.generation(),
        evaluations: engine.evaluations(),
        front_size: pop
            .iter()
            .filter(|i| i.rank == 0 && !(is_robot && microrobot::is_failure(i)))
            .count(),
        feasible: pop.iter().filter(|i| i.feasible()).count(),
        hypervolume: crate::optimize::front_hypervolume(engine.problem().as_ref(), pop),
        best_ratio: is_robot
            .then(|| {
                microrobot::ranked_by_ratio(pop)
                    .first()
                    .and_then(|&i| microrobot::ratio(&pop[i]))
            })
            .flatten(), // m/J, numerically (mm/s)/mW
    }
}

/// Writes one result file atomically; the error names the file (`write_atomic` does).
fn write(path: &Path, contents: &[u8]) -> anyhow::Result<()> {
    Ok(write_atomic(path, contents)?)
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
    write(path, serde_json::to_string(&file)?.as_bytes())
}

/// Writes front.csv, history.csv, selected.toml (or removes a stale one when no member is
/// acceptable), provenance.json and summary.json; returns the summary.
fn write_outputs(dir: &Path, run: &Run) -> anyhow::Result<serde_json::Value> {
    let pop = run.engine.population();
    let ranked = match &run.robot {
        Some(robot) => robot.ranked(pop),
        None => Vec::new(),
    };
    write(&dir.join("front.csv"), &front_csv(run, &ranked)?)?;
    write(&dir.join("history.csv"), &history_csv(run)?)?;
    let mut summary = summary_of(run);
    match (&run.robot, ranked.first()) {
        (Some(robot), Some(&best)) => {
            summary["selected"] = write_selected(dir, run, robot, best, ranked.len())?;
        }
        _ => remove_results_named(dir, &["selected.toml"])?,
    }
    let record = provenance_of(run);
    provenance::write(dir, &record)?;
    summary["provenance"] = record;
    write(
        &dir.join("summary.json"),
        (serde_json::to_string_pretty(&summary)? + "\n").as_bytes(),
    )?;
    Ok(summary)
}

/// Writes member `best` of the population (the largest v̄/P̄ of `acceptable` members) as
/// selected.toml with its figures and origin; returns summary.json's `selected`.
fn write_selected(
    dir: &Path,
    run: &Run,
    robot: &StudyProblem,
    best: usize,
    acceptable: usize,
) -> anyhow::Result<serde_json::Value> {
    let mut design = robot
        .design(&run.engine.population()[best].x)
        .map_err(|e| anyhow::anyhow!("the selected design: {e}"))?;
    // The run's own settings, which options may have changed from the preset's.
    design.optimizer = used_design(run).optimizer;
    let settings = run.engine.settings();
    let chosen = selection_text(robot);
    let origin = format!(
        "optimize seed {}, generation {} of population {}: {chosen} of {acceptable} acceptable front members (row 1 of front.csv)",
        settings.seed,
        run.engine.generation(),
        settings.population,
    );
    let written = described_preset(
        &design,
        &format!("NSGA-II selection: the acceptable front member with {chosen}"),
        &origin,
    );
    let figures = written
        .figures
        .map_err(|e| anyhow::anyhow!("the selected design: {e}"))?;
    write(&dir.join("selected.toml"), written.text.as_bytes())?;
    Ok(selected_json(robot, &written.design, &figures))
}

/// The provenance of a run: the base design with the settings the run used.
fn provenance_of(run: &Run) -> serde_json::Value {
    let s = run.engine.settings();
    let design = used_design(run);
    let extra = [
        ("problem", json!(run.record.problem)),
        ("formulation", json!(run.record.formulation)),
        (
            "study",
            json!(run.robot.as_ref().map(|r| r.study().describe())),
        ),
    ];
    provenance::record(Some(s.seed), &design, &extra)
}

/// The base design with the optimizer settings the run used.
fn used_design(run: &Run) -> crate::Design {
    let s = run.engine.settings();
    let mut design = run.record.base;
    // Each was checked against its key's range before the run started.
    let used = [
        ("population", s.population as f64),
        ("generations", run.generations as f64),
        ("mutation_rate", s.mutation_rate),
        ("seed", s.seed as f64),
    ];
    for (key, value) in used {
        let _ = design.set(key, value);
    }
    design
}

/// Every member, best rank first (and for the robot, best ratio first within it).
fn front_csv(run: &Run, ranked: &[usize]) -> anyhow::Result<Vec<u8>> {
    let (problem, pop, is_robot) = (
        run.engine.problem(),
        run.engine.population(),
        run.robot.is_some(),
    );
    // Place in the ratio order by member, looked up once (a search per comparison made this
    // quadratic in the population).
    let mut place = vec![usize::MAX; pop.len()];
    for (k, &i) in ranked.iter().enumerate() {
        place[i] = k;
    }
    let mut order: Vec<usize> = (0..pop.len()).collect();
    order.sort_by_key(|&i| (pop[i].rank, place[i], i));
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = problem.variable_names();
    header.extend(problem.objective_names());
    header.extend(problem.extra_names());
    header.extend(["violation", "feasible", "rank"].map(String::from));
    if is_robot {
        header.extend(["ratio", "failed"].map(String::from));
    }
    w.write_record(&header)?;
    for &i in &order {
        w.write_record(front_row(&pop[i], is_robot))?;
    }
    Ok(w.into_inner()?)
}

fn front_row(ind: &Individual, is_robot: bool) -> Vec<String> {
    // A failed evaluation has no figures: its cells stay empty rather than show sentinels.
    let failed = is_robot && microrobot::is_failure(ind);
    let number = |v: &f64| {
        if failed {
            String::new()
        } else {
            format!("{v:e}")
        }
    };
    let mut row: Vec<String> = ind.x.iter().map(|v| format!("{v:e}")).collect();
    row.extend(ind.outcome.objectives.iter().map(number));
    row.extend(ind.outcome.extra.iter().map(number));
    let feasible = if is_robot {
        microrobot::acceptable(ind)
    } else {
        ind.feasible()
    };
    row.push(format!("{:e}", ind.outcome.violation));
    row.push(feasible.to_string());
    row.push(ind.rank.to_string());
    if is_robot {
        row.push(
            microrobot::ratio(ind)
                .map(|r| format!("{r:e}"))
                .unwrap_or_default(),
        );
        row.push(failed.to_string());
    }
    row
}

fn history_csv(run: &Run) -> anyhow::Result<Vec<u8>> {
    let is_robot = run.robot.is_some();
    let mut h = csv::Writer::from_writer(Vec::new());
    let mut cols = vec![
        "generation",
        "evaluations",
        "front_size",
        "feasible",
        "hypervolume",
    ];
    if is_robot {
        cols.push("best_ratio");
    }
    h.write_record(&cols)?;
    for r in &run.history {
        let mut row = vec![
            r.generation.to_string(),
            r.evaluations.to_string(),
            r.front_size.to_string(),
            r.feasible.to_string(),
            format!("{:e}", r.hypervolume),
        ];
        if is_robot {
            row.push(r.best_ratio.map(|v| format!("{v:e}")).unwrap_or_default());
        }
        h.write_record(&row)?;
    }
    Ok(h.into_inner()?)
}

/// summary.json without the selected design.
fn summary_of(run: &Run) -> serde_json::Value {
    let (engine, problem, pop) = (&run.engine, run.engine.problem(), run.engine.population());
    // The state itself, not the history's last row, which an edited checkpoint could contradict.
    let last = history_row(engine, run.robot.is_some());
    let mut summary = json!({
        "problem": problem.name(),
        "population": engine.settings().population,
        "generations": engine.generation(),
        "seed": engine.settings().seed,
        "evaluations": engine.evaluations(),
        "seconds": run.seconds,
        "hypervolume": last.hypervolume,
        "front_size": last.front_size,
        "feasible": last.feasible,
    });
    if let Some(front) = problem.true_front() {
        let obtained: Vec<Vec<f64>> = pop
            .iter()
            .filter(|i| i.rank == 0 && i.feasible())
            .map(|i| i.outcome.objectives.clone())
            .collect();
        let truth_hv = {
            let pts: Vec<Vec<f64>> = front.iter().map(|p| problem.normalize(p)).collect();
            hypervolume::hypervolume(&pts, &problem.reference_point())
        };
        summary["igd"] = json!(hypervolume::igd(&obtained, &front));
        summary["true_front_hypervolume"] = json!(truth_hv);
    }
    if let Some(robot) = &run.robot {
        summary["acceptable"] = json!(pop.iter().filter(|i| microrobot::acceptable(i)).count());
        summary["study"] = robot.study().describe();
    }
    summary
}

/// How the study picks its one design, in words: `the largest v̄/P̄`.
fn selection_text(robot: &StudyProblem) -> String {
    match &robot.study().select {
        None => "the largest v̄/P̄".into(),
        Some(o) => {
            let which = match o.sense {
                crate::study::Sense::Max => "largest",
                crate::study::Sense::Min => "smallest",
            };
            format!("the {which} {}", o.figure.key)
        }
    }
}

/// The selected design (as written to selected.toml) and its figures, SI units.
fn selected_json(
    robot: &StudyProblem,
    design: &crate::Design,
    e: &Evaluation,
) -> serde_json::Value {
    let mut out: serde_json::Map<String, serde_json::Value> = robot
        .variable_names()
        .into_iter()
        .map(|key| {
            let value = json!(design.get(&key));
            (key, value)
        })
        .collect();
    for (key, value) in [
        ("mean_velocity", e.mean_velocity),
        ("mean_power", e.mean_power),
        ("input_power", e.input_power),
        ("min_normal_force", e.min_normal_force),
    ] {
        out.insert(key.into(), json!(value));
    }
    out.insert("ratio".into(), json!(e.ratio()));
    out.into()
}

/// The text summary of a finished run, from its summary.json object: what ran, the front, the
/// selected design in g, kHz and π, its figures, and where the files went.
fn summary_text(summary: &serde_json::Value, out: &Path) -> String {
    let number = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let mut lines = vec![format!(
        "problem             {}{}, population {}, {} generations, seed {}",
        summary["problem"].as_str().unwrap_or("?"),
        summary["provenance"]["formulation"]
            .as_str()
            .map(|f| format!(" ({f})"))
            .unwrap_or_default(),
        summary["population"],
        summary["generations"],
        summary["seed"]
    )];
    lines.push(format!(
        "evaluations         {} in {:.1} s",
        summary["evaluations"],
        number(&summary["seconds"])
    ));
    let acceptable = summary["acceptable"]
        .as_u64()
        .map(|a| format!(", {a} acceptable in the population"))
        .unwrap_or_default();
    lines.push(format!(
        "front               {} members{acceptable}; hypervolume {:.6}",
        summary["front_size"],
        number(&summary["hypervolume"])
    ));
    if let Some(igd) = summary["igd"].as_f64() {
        lines.push(format!(
            "igd                 {igd:.6} (distance to the true front)"
        ));
    }
    let sel = &summary["selected"];
    if summary["problem"] == "microrobot" {
        lines.push(match sel.is_object() {
            true => selected_text(sel),
            false => "selected            none: no acceptable front member".to_string(),
        });
    }
    lines.push(format!(
        "wrote               {}/ ({})",
        out.display(),
        written_files(sel.is_object())
    ));
    lines.join("\n") + "\n"
}

/// The selected design and its figures, two lines.
fn selected_text(sel: &serde_json::Value) -> String {
    let get = |k: &str| sel[k].as_f64().unwrap_or(f64::NAN);
    let figures = figures_text(
        get("mean_velocity"),
        get("mean_power"),
        get("input_power"),
        get("min_normal_force"),
    );
    let ratio = sel["ratio"]
        .as_f64()
        .map(|r| format!(", v̄/P̄ {r:.4} mm/s per mW"))
        .unwrap_or_default();
    format!(
        "selected            mh {:.4} g, mv {:.4} g, f {:.4} kHz, phi {:.4}pi (selected.toml)\nits figures         {figures}{ratio}",
        get("horizontal_mass") * 1e3,
        get("vertical_mass") * 1e3,
        get("frequency") * 1e-3,
        get("phase") / std::f64::consts::PI,
    )
}

/// The result files in the folder, as the summary lists them.
fn written_files(selected: bool) -> String {
    RESULT_FILES
        .iter()
        .filter(|&&f| selected || f != "selected.toml")
        .copied()
        .collect::<Vec<_>>()
        .join(", ")
}
