//! `stickslip optimize`: NSGA-II on the microrobot or a benchmark problem, with a progress bar,
//! checkpoint and resume, and result files written atomically.

use super::{DesignArgs, InputError};
use crate::model::preset::{to_toml, write_atomic};
use crate::optimize::microrobot::{self, Formulation, Microrobot};
use crate::optimize::{hypervolume, problems, Checkpoint, Nsga2, Problem, Settings};
use anyhow::Context;
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Options of `optimize`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// microrobot, zdt1, zdt2, zdt3, dtlz2, bnh, srn, tnk or osy.
    #[arg(long, default_value = "microrobot")]
    problem: String,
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
    /// Microrobot: `constrained` (1/v̄ and P̄, no separation allowed) or `paper` (the paper's
    /// three objectives: 1/v̄, P̄ and the separation penalty).
    #[arg(long, default_value = "constrained")]
    formulation: String,
    /// Folder for front.csv, history.csv, summary.json, selected.toml and checkpoint.json.
    #[arg(long, default_value = "optimize-out")]
    out: PathBuf,
    /// Continue the run saved in the folder's checkpoint.
    #[arg(long)]
    resume: bool,
}

/// What the checkpoint file holds: the engine state and the run's history.
#[derive(Serialize, Deserialize)]
struct RunFile {
    engine: Checkpoint,
    generations: u64,
    history: Vec<HistoryRow>,
    seconds: f64,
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

pub(super) fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let design = args.design.design()?;
    let mut robot: Option<Arc<Microrobot>> = None;
    let problem: Arc<dyn Problem> = if args.problem == "microrobot" {
        let formulation = match args.formulation.as_str() {
            "constrained" => Formulation::Constrained,
            "paper" => Formulation::PaperThreeObjectives,
            other => {
                return Err(InputError(format!(
                    "--formulation {other}: allowed `constrained` or `paper`"
                ))
                .into())
            }
        };
        let r = Arc::new(Microrobot::new(design, formulation));
        robot = Some(r.clone());
        r
    } else {
        let p = problems::by_name(&args.problem).ok_or_else(|| {
            InputError(format!(
                "--problem {}: allowed microrobot, {}",
                args.problem,
                problems::NAMES.join(", ")
            ))
        })?;
        Arc::new(p)
    };
    let is_robot = robot.is_some();
    let checkpoint_path = args.out.join("checkpoint.json");
    let (mut engine, mut history, mut seconds, generations) = if args.resume {
        let text = std::fs::read_to_string(&checkpoint_path).map_err(|e| {
            InputError(format!(
                "--resume: cannot read {}: {e}",
                checkpoint_path.display()
            ))
        })?;
        let file: RunFile = serde_json::from_str(&text).map_err(|e| {
            InputError(format!(
                "--resume: {} is not a checkpoint: {e}",
                checkpoint_path.display()
            ))
        })?;
        let generations = args.generations.unwrap_or(file.generations);
        let engine = Nsga2::from_checkpoint(problem.clone(), file.engine)
            .map_err(|e| InputError(format!("--resume: {e}")))?;
        (engine, file.history, file.seconds, generations)
    } else {
        let settings = settings_of(args, &design, problem.as_ref(), is_robot)?;
        let generations = args
            .generations
            .unwrap_or(design.optimizer.generations as u64);
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("cannot create {}", args.out.display()))?;
        let started = Instant::now();
        let engine = Nsga2::new(problem.clone(), settings);
        let history = vec![history_row(&engine, is_robot)];
        (
            engine,
            history,
            started.elapsed().as_secs_f64(),
            generations,
        )
    };

    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // ctrlc takes one handler per process; failing to set one only means Ctrl-C kills the
        // run without a checkpoint, so the error is not fatal.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let bar = indicatif::ProgressBar::new(generations);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} gen {pos}/{len} {msg}")
            .expect("valid template"),
    );
    bar.set_position(engine.generation());
    let started = Instant::now();
    let mut since = (Instant::now(), engine.evaluations());
    while engine.generation() < generations {
        if interrupted.load(Ordering::SeqCst) {
            bar.abandon();
            seconds += started.elapsed().as_secs_f64();
            save_checkpoint(&checkpoint_path, &engine, generations, &history, seconds)?;
            write_outputs(&args.out, &engine, &history, seconds, robot.as_deref())?;
            eprintln!(
                "interrupted at generation {}; checkpoint written to {}; continue with --resume",
                engine.generation(),
                checkpoint_path.display()
            );
            return Ok(ExitCode::from(130));
        }
        engine.step();
        let row = history_row(&engine, is_robot);
        let rate =
            (engine.evaluations() - since.1) as f64 / since.0.elapsed().as_secs_f64().max(1e-9);
        since = (Instant::now(), engine.evaluations());
        bar.set_position(engine.generation());
        bar.set_message(format!(
            "{rate:.0} evals/s  front {}  hv {:.5}{}",
            row.front_size,
            row.hypervolume,
            row.best_ratio
                .map(|r| format!("  best v/P {:.4} mm/s per mW", r))
                .unwrap_or_default()
        ));
        history.push(row);
        if engine.generation() % 10 == 0 {
            save_checkpoint(
                &checkpoint_path,
                &engine,
                generations,
                &history,
                seconds + started.elapsed().as_secs_f64(),
            )?;
        }
    }
    bar.finish();
    seconds += started.elapsed().as_secs_f64();
    save_checkpoint(&checkpoint_path, &engine, generations, &history, seconds)?;
    let summary = write_outputs(&args.out, &engine, &history, seconds, robot.as_deref())?;
    super::write_stdout(&format!("{}\n", serde_json::to_string_pretty(&summary)?))?;
    Ok(ExitCode::SUCCESS)
}

fn settings_of(
    args: &Args,
    design: &crate::Design,
    problem: &dyn Problem,
    is_robot: bool,
) -> Result<Settings, InputError> {
    let o = &design.optimizer;
    let population = args
        .population
        .unwrap_or(if is_robot { o.population as usize } else { 100 });
    if !(4..=1_000_000).contains(&population) {
        return Err(InputError(format!(
            "--population {population}: allowed [4, 1000000]"
        )));
    }
    let mutation_rate = args
        .mutation_rate
        .unwrap_or(problem.default_mutation_rate());
    if !(0.0..=1.0).contains(&mutation_rate) {
        return Err(InputError(format!(
            "--mutation-rate {mutation_rate}: allowed [0, 1]"
        )));
    }
    Ok(Settings {
        population,
        mutation_rate,
        crossover_rate: o.crossover_rate,
        crossover_eta: o.crossover_eta,
        mutation_eta: o.mutation_eta,
        seed: args.seed.unwrap_or(o.seed as u64),
    })
}

fn history_row(engine: &Nsga2, is_robot: bool) -> HistoryRow {
    let pop = engine.population();
    HistoryRow {
        generation: engine.generation(),
        evaluations: engine.evaluations(),
        front_size: pop.iter().filter(|i| i.rank == 0).count(),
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

fn save_checkpoint(
    path: &Path,
    engine: &Nsga2,
    generations: u64,
    history: &[HistoryRow],
    seconds: f64,
) -> anyhow::Result<()> {
    let file = RunFile {
        engine: engine.checkpoint(),
        generations,
        history: history.to_vec(),
        seconds,
    };
    write_atomic(path, serde_json::to_string(&file)?.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

fn write_outputs(
    dir: &Path,
    engine: &Nsga2,
    history: &[HistoryRow],
    seconds: f64,
    robot: Option<&Microrobot>,
) -> anyhow::Result<serde_json::Value> {
    let is_robot = robot.is_some();
    let problem = engine.problem();
    let pop = engine.population();
    let ranked = if is_robot {
        microrobot::ranked_by_ratio(pop)
    } else {
        Vec::new()
    };
    // front.csv: every member, best rank first (and for the robot, best ratio first within it).
    let mut order: Vec<usize> = (0..pop.len()).collect();
    order.sort_by_key(|&i| {
        (
            pop[i].rank,
            ranked.iter().position(|&r| r == i).unwrap_or(usize::MAX),
            i,
        )
    });
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = problem.variable_names();
    header.extend(problem.objective_names());
    header.extend(problem.extra_names());
    header.extend(["violation", "feasible", "rank"].map(String::from));
    if is_robot {
        header.push("ratio".into());
    }
    w.write_record(&header)?;
    for &i in &order {
        let ind = &pop[i];
        let mut row: Vec<String> = ind.x.iter().map(|v| format!("{v:e}")).collect();
        row.extend(ind.outcome.objectives.iter().map(|v| format!("{v:e}")));
        row.extend(ind.outcome.extra.iter().map(|v| format!("{v:e}")));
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
        }
        w.write_record(&row)?;
    }
    write_atomic(&dir.join("front.csv"), &w.into_inner()?)?;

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
    for r in history {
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
    write_atomic(&dir.join("history.csv"), &h.into_inner()?)?;

    let last = history.last().expect("history has the initial row");
    let mut summary = json!({
        "problem": problem.name(),
        "population": engine.settings().population,
        "generations": engine.generation(),
        "seed": engine.settings().seed,
        "evaluations": engine.evaluations(),
        "seconds": seconds,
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
    if let Some(robot) = robot {
        summary["acceptable"] = json!(pop.iter().filter(|i| microrobot::acceptable(i)).count());
        if let Some(&best) = ranked.first() {
            let ind = &pop[best];
            let design = robot.design(&ind.x);
            summary["selected"] = json!({
                "horizontal_mass": ind.x[0], "vertical_mass": ind.x[1],
                "frequency": ind.x[2], "phase": ind.x[3],
                "mean_velocity": ind.outcome.extra[microrobot::extra::MEAN_VELOCITY],
                "mean_power": ind.outcome.extra[microrobot::extra::MEAN_POWER],
                "min_normal_force": ind.outcome.extra[microrobot::extra::MIN_NORMAL_FORCE],
                "ratio": microrobot::ratio(ind),
            });
            let text = to_toml(
                &design,
                "NSGA-II selection: the acceptable front member with the largest v/P",
            );
            write_atomic(&dir.join("selected.toml"), text.as_bytes())?;
        }
    }
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}
