//! The files of an optimisation, written together: front.csv (every member, best first),
//! history.csv (one row per generation), selected.toml (the chosen design, when the problem
//! chooses one), provenance.json and summary.json; and the text summary printed at the end.
//! Every front end that saves a run writes through here, so the files never differ by who ran it.

use crate::provenance;
use crate::report::{described_preset, figures_text};
use crate::study::StudyProblem;
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::path::{Path, PathBuf};
use stickslip_engine::figures::Fig;
use stickslip_engine::files::write_atomic;
use stickslip_engine::metrics::Evaluation;
use stickslip_engine::Design;
use stickslip_nsga2::{hypervolume, Individual, Nsga2, Report, Snapshot};

/// Why the files could not be written; each names the file or the part that failed.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// A file could not be written (the message names it).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A CSV row could not be formed.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// A JSON file could not be formed.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A previous run's file could not be removed.
    #[error("cannot remove {}", path.display())]
    Remove {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The chosen member is no design, or gives no figures.
    #[error("the selected design: {0}")]
    Selected(String),
    /// The chosen design's statistics over the uncertainty failed.
    #[error("the selected design's robust figures: {0}")]
    Robust(String),
}

/// A run as its files show it: the engine, what it was run on, and its history so far.
pub struct Finished<'a> {
    /// The engine, at the generation written.
    pub engine: &'a Nsga2,
    /// `microrobot` or a benchmark's name.
    pub problem: &'a str,
    /// The microrobot's formulation (`constrained`, `paper`, `robust`, `custom`).
    pub formulation: Option<&'a str>,
    /// The design from the preset and `--set`, before the run's options.
    pub base: Design,
    /// Generations asked for in total.
    pub generations: u64,
    /// One row per generation so far.
    pub history: &'a [HistoryRow],
    /// Run time so far.
    pub seconds: f64,
}

impl Finished<'_> {
    /// How the problem reports its members.
    fn report(&self) -> &dyn Report {
        self.engine.problem().report()
    }

    /// The microrobot's study problem, when the run is of the microrobot.
    fn study(&self) -> Option<&StudyProblem> {
        self.report().as_any()?.downcast_ref()
    }
}

/// One row of history.csv: a generation's [`Snapshot`] in numbers.
#[derive(Clone, Serialize, Deserialize)]
pub struct HistoryRow {
    /// Generations completed.
    pub generation: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Members of the first front that are not failures.
    pub front_size: usize,
    /// Feasible members.
    pub feasible: usize,
    /// Hypervolume of the feasible first front.
    pub hypervolume: f64,
    /// The problem's tracked figure (the microrobot's best v̄/P̄).
    pub best_ratio: Option<f64>,
}

impl HistoryRow {
    /// The row of a generation's snapshot.
    pub fn of(s: &Snapshot) -> Self {
        HistoryRow {
            generation: s.generation,
            evaluations: s.evaluations,
            front_size: s.front_size,
            feasible: s.feasible,
            hypervolume: s.hypervolume,
            best_ratio: s.tracked,
        }
    }
}

/// The result files of a run, all replaced together: a new run removes the previous run's.
pub const RESULT_FILES: [&str; 6] = [
    "front.csv",
    "history.csv",
    "summary.json",
    "selected.toml",
    provenance::FILE,
    "checkpoint.json",
];

/// Writes one result file atomically; the error names the file (`write_atomic` does).
fn write(path: &Path, contents: &[u8]) -> Result<(), WriteError> {
    Ok(write_atomic(path, contents)?)
}

/// Removes the result files of a previous run, so that none is left beside the new run's.
pub fn remove_results(dir: &Path) -> Result<(), WriteError> {
    remove_results_named(dir, &RESULT_FILES)
}

/// Removes the named files of `dir` that exist; the error names the file.
fn remove_results_named(dir: &Path, names: &[&str]) -> Result<(), WriteError> {
    for name in names {
        let path = dir.join(name);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(WriteError::Remove { path, source: e })
            }
            _ => {}
        }
    }
    Ok(())
}

/// Writes front.csv, history.csv, selected.toml (or removes a stale one when the problem
/// chooses no member), provenance.json and summary.json; returns the summary.
pub fn write_outputs(dir: &Path, run: &Finished) -> Result<serde_json::Value, WriteError> {
    let snapshot = run.engine.snapshot();
    write(&dir.join("front.csv"), &front_csv(run, &snapshot.ranked)?)?;
    write(&dir.join("history.csv"), &history_csv(run)?)?;
    let mut summary = summary_of(run, &snapshot);
    let best = snapshot.ranked.first().map(|&i| &snapshot.population[i]);
    let design = best.and_then(|member| Some(run.study()?.design(&member.x)));
    match design {
        Some(design) => {
            let design = design.map_err(|e| WriteError::Selected(e.to_string()))?;
            summary["selected"] = write_selected(dir, run, design, snapshot.ranked.len())?;
        }
        None => remove_results_named(dir, &["selected.toml"])?,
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

/// Writes the chosen member's `design` (the first of `ranked` acceptable members) as
/// selected.toml with its figures and origin; returns summary.json's `selected`.
fn write_selected(
    dir: &Path,
    run: &Finished,
    mut design: Design,
    ranked: usize,
) -> Result<serde_json::Value, WriteError> {
    // The run's own settings, which options may have changed from the preset's.
    design.optimizer = used_design(run).optimizer;
    let settings = run.engine.settings();
    let chosen = run.report().selection_text();
    let origin = format!(
        "optimize seed {}, generation {} of population {}: {chosen} of {ranked} acceptable front members (row 1 of front.csv)",
        settings.seed,
        run.engine.generation(),
        settings.population,
    );
    let written = described_preset(
        &design,
        &format!("NSGA-II selection: the acceptable front member with {chosen}"),
        &origin,
    );
    let figures = (written.figures).map_err(|e| WriteError::Selected(e.to_string()))?;
    write(&dir.join("selected.toml"), written.text.as_bytes())?;
    let mut selected = selected_json(
        &run.engine.problem().variable_names(),
        &written.design,
        &figures,
    );
    if let Some(u) = run.study().and_then(StudyProblem::uncertainty) {
        let robust = crate::robust::evaluate(&written.design, u)
            .map_err(|e| WriteError::Robust(e.to_string()))?;
        selected["robust"] = crate::robust::to_json(&robust).into();
    }
    Ok(selected)
}

/// The provenance of a run: the base design with the settings the run used.
fn provenance_of(run: &Finished) -> serde_json::Value {
    let s = run.engine.settings();
    let design = used_design(run);
    let extra = [
        ("problem", json!(run.problem)),
        ("formulation", json!(run.formulation)),
        ("study", json!(run.report().describe())),
    ];
    provenance::record(Some(s.seed), &design, &extra)
}

/// The base design with the optimizer settings the run used.
fn used_design(run: &Finished) -> Design {
    let s = run.engine.settings();
    let mut design = run.base;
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

/// Every member, best rank first, and within a rank in the problem's choice order.
fn front_csv(run: &Finished, ranked: &[usize]) -> Result<Vec<u8>, WriteError> {
    let (problem, pop, report) = (run.engine.problem(), run.engine.population(), run.report());
    // Place in the choice order by member, looked up once (a search per comparison made this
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
    header.extend(report.columns());
    w.write_record(&header)?;
    for &i in &order {
        w.write_record(front_row(&pop[i], report))?;
    }
    Ok(w.into_inner().map_err(|e| e.into_error())?)
}

fn front_row(ind: &Individual, report: &dyn Report) -> Vec<String> {
    // A failed evaluation has no figures: its cells stay empty rather than show sentinels.
    let failed = report.is_failure(ind);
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
    row.push(format!("{:e}", ind.outcome.violation));
    row.push(report.acceptable(ind).to_string());
    row.push(ind.rank.to_string());
    row.extend(report.cells(ind));
    row
}

fn history_csv(run: &Finished) -> Result<Vec<u8>, WriteError> {
    let tracked = run.report().tracked();
    let mut h = csv::Writer::from_writer(Vec::new());
    let mut cols = vec![
        "generation",
        "evaluations",
        "front_size",
        "feasible",
        "hypervolume",
    ];
    cols.extend(tracked.map(|t| t.column));
    h.write_record(&cols)?;
    for r in run.history {
        let mut row = vec![
            r.generation.to_string(),
            r.evaluations.to_string(),
            r.front_size.to_string(),
            r.feasible.to_string(),
            format!("{:e}", r.hypervolume),
        ];
        if tracked.is_some() {
            row.push(r.best_ratio.map(|v| format!("{v:e}")).unwrap_or_default());
        }
        h.write_record(&row)?;
    }
    Ok(h.into_inner().map_err(|e| e.into_error())?)
}

/// summary.json without the selected design; the numbers are the state's own, not the
/// history's last row, which an edited checkpoint could contradict.
fn summary_of(run: &Finished, now: &Snapshot) -> serde_json::Value {
    let (engine, problem) = (&run.engine, run.engine.problem());
    let mut summary = json!({
        "problem": problem.name(),
        "population": engine.settings().population,
        "generations": engine.generation(),
        "seed": engine.settings().seed,
        "evaluations": engine.evaluations(),
        "seconds": run.seconds,
        "hypervolume": now.hypervolume,
        "front_size": now.front_size,
        "feasible": now.feasible,
    });
    if let Some(front) = problem.true_front() {
        let obtained: Vec<Vec<f64>> = (now.population.iter())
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
    for (key, value) in run.report().summary(now.population) {
        summary[key] = value;
    }
    summary
}

/// The selected design (as written to selected.toml) under its `variables`, and its figures,
/// SI units.
fn selected_json(variables: &[String], design: &Design, e: &Evaluation) -> serde_json::Value {
    let mut out: serde_json::Map<String, serde_json::Value> = variables
        .iter()
        .map(|key| (key.clone(), json!(design.get(key))))
        .collect();
    for id in [
        Fig::MeanVelocity,
        Fig::MeanPower,
        Fig::InputPower,
        Fig::MinNormalForce,
    ] {
        out.insert(id.key().into(), json!(id.figure().of(e)));
    }
    out.insert(Fig::Ratio.key().into(), json!(e.ratio()));
    out.into()
}
/// The text summary of a finished run, from its summary.json object: what ran, the front, the
/// selected design's variables in the units shown to people, its figures, and where the files went.
pub fn summary_text(summary: &serde_json::Value, out: &Path, variables: &[String]) -> String {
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
    let runs = match summary["runs_per_evaluation"].as_u64() {
        Some(n) => format!(
            " ({} simulations: each design and its {} samples)",
            n * summary["evaluations"].as_u64().unwrap_or(0),
            n - 1
        ),
        None => String::new(),
    };
    lines.push(format!(
        "evaluations         {}{runs} in {:.1} s",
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
    // A problem that chooses a member counts its acceptable ones.
    if summary.get("acceptable").is_some() {
        lines.push(match sel.is_object() {
            true => selected_text(sel, variables),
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

/// The selected design's variables in their display units (g, kHz, π rad) and its figures, two
/// lines.
fn selected_text(sel: &serde_json::Value, variables: &[String]) -> String {
    let get = |k: &str| sel[k].as_f64().unwrap_or(f64::NAN);
    let figures = figures_text(
        get(Fig::MeanVelocity.key()),
        get(Fig::MeanPower.key()),
        get(Fig::InputPower.key()),
        get(Fig::MinNormalForce.key()),
    );
    let ratio = sel[Fig::Ratio.key()]
        .as_f64()
        .map(|r| format!(", v̄/P̄ {r:.4} mm/s per mW"))
        .unwrap_or_default();
    let shown: Vec<String> = (variables.iter())
        .filter_map(|key| {
            let spec = stickslip_engine::model::spec(key)?;
            let unit = spec.display();
            let value = unit.from_si(get(key));
            Some(
                format!("{} {value:.4} {}", spec.label, unit.symbol)
                    .trim_end()
                    .to_string(),
            )
        })
        .collect();
    let robust = robust_text(&sel["robust"]);
    format!(
        "selected            {} (selected.toml)\nits figures         {figures}{ratio}{robust}",
        shown.join(", ")
    )
}

/// The selected design's robust figures (summary.json's `selected.robust`) as a line: each
/// figure's p05–p95 and mean in its display unit, and the separation probability.
fn robust_text(r: &serde_json::Value) -> String {
    let Some(samples) = r["samples"].as_u64() else {
        return String::new();
    };
    let shown: Vec<String> = crate::robust::ROBUST_FIGURES
        .iter()
        .map(|id| {
            let f = id.figure();
            let unit = f.quantity.display();
            let v = |stat: &str| unit.from_si(r[f.key][stat].as_f64().unwrap_or(f64::NAN));
            format!(
                "{} {:.4}–{:.4} {} (mean {:.4})",
                f.label,
                v("p05"),
                v("p95"),
                unit.symbol,
                v("mean")
            )
        })
        .collect();
    format!(
        "\nrobust, p05–p95     {samples} samples: {}, separation probability {:.4}",
        shown.join(", "),
        r["separation_probability"].as_f64().unwrap_or(f64::NAN)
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
