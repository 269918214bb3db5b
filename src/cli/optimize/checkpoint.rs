//! `checkpoint.json`: the engine state, and everything else the run depends on (problem,
//! formulation, the full base design), so that `--resume` continues exactly the run that was
//! saved, and refuses options that contradict it instead of mixing two runs.

use super::{Args, HistoryRow};
use crate::cli::InputError;
use crate::model::{Design, PARAMS};
use crate::optimize::{problems, Checkpoint, Problem, Settings};
use crate::study::evaluator::Evaluator;
use crate::study::{Overrides, Study, StudyProblem, StudyText};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// The format this version writes and reads; older files lack `format` altogether. Format 3:
/// a microrobot member's figures include its input power; format 5 records the uncertainty of
/// a robust study.
pub const FORMAT: u32 = 5;

/// What the checkpoint file holds.
#[derive(Serialize, Deserialize)]
pub struct RunFile {
    /// [`FORMAT`].
    pub format: u32,
    /// What the run optimises.
    pub run: RunRecord,
    /// The engine state.
    pub engine: Checkpoint,
    /// Generations to run in total.
    pub generations: u64,
    /// One row per generation completed, and the initial population's.
    pub history: Vec<HistoryRow>,
    /// Run time so far.
    pub seconds: f64,
}

/// The problem of a run: name, formulation and study (microrobot only) and the base design,
/// every preset key of it (the benchmarks read its optimizer section).
#[derive(Clone, Serialize, Deserialize)]
pub struct RunRecord {
    /// `microrobot` or a benchmark's name.
    pub problem: String,
    /// `constrained`, `paper` or `custom` (a study of the user's); `None` for a benchmark.
    pub formulation: Option<String>,
    /// The study (microrobot only).
    pub study: Option<StudyText>,
    /// The design from the preset and `--set`, before the command-line options.
    pub base: Design,
    /// A robust study's `[uncertainty]` section as preset text ([`crate::robust::to_toml`]).
    pub uncertainty: Option<String>,
}

/// Whether any of `--vary`, `--objective`, `--constraint`, `--select` is given.
fn study_options_given(o: &Overrides) -> bool {
    !(o.vary.is_empty() && o.objectives.is_empty() && o.constraints.is_empty())
        || o.select.is_some()
}

/// The study the options ask for around `base`: the named formulation if given, else the
/// preset's `[study]`, else the default; then the command line's lists in place of its own.
fn asked_study(args: &Args, base: &Design, preset: Option<Study>) -> Result<Study, InputError> {
    let study = match formulation_asked(args) {
        Some(name) => {
            Study::named(name, base).map_err(|e| InputError(format!("--formulation: {e}")))?
        }
        None => preset.unwrap_or_else(|| Study::constrained(base)),
    };
    (args.study.overrides().apply(study)).map_err(|e| InputError(e.to_string()))
}

/// `--formulation NAME`, or `robust` for `--robust`.
fn formulation_asked(args: &Args) -> Option<&str> {
    args.formulation
        .as_deref()
        .or(args.robust.then_some("robust"))
}

/// The uncertainty a robust study takes its statistics over, as preset text: `--uncertainty
/// FILE`, else the preset's section. A study without statistics records none, whatever the
/// preset says, since it does not use it; a robust study without one is refused.
fn asked_uncertainty(
    args: &Args,
    preset_text: &str,
    base: &Design,
    study: &Study,
) -> Result<Option<String>, InputError> {
    let found =
        crate::cli::simulate::uncertainty(&args.design, preset_text, args.uncertainty.as_deref())?;
    study
        .check_uncertainty(base, found.as_ref())
        .map_err(|e| InputError(e.to_string()))?;
    let uncertainty = found.filter(|_| study.is_robust());
    Ok(uncertainty.as_ref().map(crate::robust::to_toml))
}

/// How two recorded uncertainties differ, line by line of their preset text: `uncertainty
/// `vertical_mass = { relative = 0.05 }`, not `vertical_mass = { relative = 0.06 }``.
fn uncertainty_difference(made: &Option<String>, asked: &Option<String>) -> String {
    let lines = |u: &Option<String>| -> Vec<String> {
        let text = u.as_deref().unwrap_or("");
        text.lines().skip(1).map(String::from).collect()
    };
    let (made, asked) = (lines(made), lines(asked));
    let only = |a: &[String], b: &[String]| {
        let own: Vec<&str> = a
            .iter()
            .filter(|l| !b.contains(l))
            .map(|l| l.as_str())
            .collect();
        match own.is_empty() {
            true => "none".to_string(),
            false => crate::model::text::cut(&own.join("; ")),
        }
    };
    format!(
        "uncertainty {}, not {}",
        only(&made, &asked),
        only(&asked, &made)
    )
}

/// The name of a study: one of the named formulations, or `custom`.
fn formulation_of(study: &Study, base: &Design) -> &'static str {
    if *study == Study::constrained(base) {
        "constrained"
    } else if *study == Study::paper() {
        "paper"
    } else if *study == Study::robust(base) {
        "robust"
    } else {
        "custom"
    }
}

impl RunRecord {
    /// The record of a new run from its options.
    pub fn from_args(args: &Args) -> Result<Self, InputError> {
        let problem = args.problem.as_deref().unwrap_or("microrobot").to_string();
        let (base, preset_study, text) = args.design.load_with_text()?;
        if problem != "microrobot" {
            if formulation_asked(args).is_some()
                || study_options_given(&args.study.overrides())
                || args.uncertainty.is_some()
                || args.evaluator.is_some()
            {
                return Err(InputError(format!(
                    "--formulation, --robust, --vary, --objective, --constraint, --select, --uncertainty and --evaluator apply to the microrobot only, not to --problem {}",
                    crate::model::text::cut(&problem)
                )));
            }
            return Ok(RunRecord {
                problem,
                formulation: None,
                study: None,
                base,
                uncertainty: None,
            });
        }
        let study = asked_study(args, &base, preset_study)?;
        let uncertainty = asked_uncertainty(args, &text, &base, &study)?;
        Ok(RunRecord {
            problem,
            formulation: Some(formulation_of(&study, &base).to_string()),
            study: Some(StudyText::from(&study)),
            base,
            uncertainty,
        })
    }

    /// Builds the problem (the one place that knows them by name); an unknown problem or a
    /// study that does not check is an input error.
    pub fn build(
        &self,
        evaluator: Option<Arc<dyn Evaluator>>,
    ) -> Result<Arc<dyn Problem>, InputError> {
        if self.problem == "microrobot" {
            let study = self
                .study
                .as_ref()
                .ok_or_else(|| InputError("a microrobot run without a study".into()))?
                .study()
                .map_err(|e| InputError(format!("study: {e}")))?;
            let named = formulation_of(&study, &self.base);
            if self.formulation.as_deref() != Some(named) {
                return Err(InputError(format!(
                    "formulation {} does not match its study, which is {named}",
                    self.formulation.as_deref().unwrap_or("(none)")
                )));
            }
            let uncertainty = (self.uncertainty.as_deref())
                .map(|t| crate::robust::from_preset(t, "the recorded uncertainty"))
                .transpose()
                .map_err(|e| InputError(e.to_string()))?
                .flatten();
            let mut problem = StudyProblem::new(self.base, study)
                .with_uncertainty(uncertainty)
                .map_err(|e| InputError(e.to_string()))?;
            if let Some(e) = evaluator {
                problem = problem.with_evaluator(e);
            }
            return Ok(Arc::new(problem));
        }
        let p = problems::by_name(&self.problem).ok_or_else(|| {
            InputError(format!(
                "problem {}: allowed microrobot, {}",
                self.problem,
                problems::NAMES.join(", ")
            ))
        })?;
        Ok(Arc::new(p))
    }

    /// Checks every key of the base design against its range, as a preset would be.
    fn check_base(&self) -> Result<(), String> {
        for p in PARAMS {
            if let Some(v) = self.base.get(p.key) {
                p.check(v)
                    .map_err(|e| format!("base design `{}`: {e}", p.key))?;
            }
        }
        self.base.check_consistency()
    }

    /// The ways the options contradict this record: `formulation constrained, not paper`.
    /// Absent options agree; a preset or `--set` is compared key by key, except `generations`,
    /// which a resume may change.
    fn contradictions(&self, args: &Args) -> Result<Vec<String>, InputError> {
        let mut found = Vec::new();
        if let Some(p) = args.problem.as_deref().filter(|&p| p != self.problem) {
            found.push(format!("problem {}, not {p}", self.problem));
        }
        match (formulation_asked(args), &self.formulation) {
            (Some(asked), Some(made)) if asked != made => {
                found.push(format!("formulation {made}, not {asked}"));
            }
            (Some(asked), None) => {
                found.push(format!("no formulation (a benchmark), not {asked}"));
            }
            _ => {}
        }
        let asks_study = formulation_asked(args).is_some()
            || study_options_given(&args.study.overrides())
            || args.design.preset.is_some();
        let design_given = args.design.preset.is_some() || !args.design.set.is_empty();
        // Read once: a preset on stdin (`--preset -`) cannot be read twice.
        let loaded = match asks_study || design_given || args.uncertainty.is_some() {
            true => Some(args.design.load_with_text()?),
            false => None,
        };
        let asked = match (asks_study, &loaded) {
            (true, Some((base, preset, _))) => Some(asked_study(args, base, preset.clone())?),
            _ => None,
        };
        if let (Some(made), Some(asked)) = (&self.study, &asked) {
            found.extend(study_differences(made, &StudyText::from(asked)));
        }
        let text = loaded.as_ref().map(|(_, _, text)| text.as_str());
        found.extend(self.uncertainty_contradiction(args, text, asked.as_ref())?);
        if let (true, Some((asked, _, _))) = (design_given, &loaded) {
            let text = |v: Option<f64>| v.map_or("unset".to_string(), |v| v.to_string());
            for p in PARAMS.iter().filter(|p| p.key != "generations") {
                let (made, now) = (self.base.get(p.key), asked.get(p.key));
                if made != now {
                    found.push(format!("{} {}, not {}", p.key, text(made), text(now)));
                }
            }
        }
        Ok(found)
    }
}

impl RunRecord {
    /// How the uncertainty asked for differs from the recorded one. Without `--uncertainty` or
    /// `--preset` the recorded one is the one asked for; `asked` is the study the options ask
    /// for, if they ask for one.
    fn uncertainty_contradiction(
        &self,
        args: &Args,
        preset_text: Option<&str>,
        asked: Option<&Study>,
    ) -> Result<Option<String>, InputError> {
        let (Some(made), Some(text)) = (&self.study, preset_text) else {
            return Ok(None);
        };
        if args.uncertainty.is_none() && args.design.preset.is_none() {
            return Ok(None);
        }
        let study = match asked {
            Some(s) => s.clone(),
            None => made.study().map_err(|e| InputError(e.to_string()))?,
        };
        let now = asked_uncertainty(args, text, &self.base, &study)?;
        Ok((now != self.uncertainty).then(|| uncertainty_difference(&self.uncertainty, &now)))
    }
}

/// How two studies differ, part by part: `objectives [max mean_velocity, min mean_power], not
/// [max mean_velocity]`.
fn study_differences(made: &StudyText, asked: &StudyText) -> Vec<String> {
    let list = |v: &[String]| format!("[{}]", v.join(", "));
    let vars = |v: &[(String, f64, f64)]| {
        let parts: Vec<String> = v
            .iter()
            .map(|(k, lo, hi)| format!("{k}={lo}..{hi}"))
            .collect();
        list(&parts)
    };
    let mut found = Vec::new();
    if made.variables != asked.variables {
        found.push(format!(
            "variables {}, not {}",
            vars(&made.variables),
            vars(&asked.variables)
        ));
    }
    for (what, a, b) in [
        ("objectives", &made.objectives, &asked.objectives),
        ("constraints", &made.constraints, &asked.constraints),
    ] {
        if a != b {
            found.push(format!("{what} {}, not {}", list(a), list(b)));
        }
    }
    if made.allow_separation != asked.allow_separation {
        found.push(format!(
            "allow_separation {}, not {}",
            made.allow_separation, asked.allow_separation
        ));
    }
    if made.select != asked.select {
        let text = |s: &Option<String>| s.clone().unwrap_or_else(|| "max ratio".into());
        found.push(format!(
            "select {}, not {}",
            text(&made.select),
            text(&asked.select)
        ));
    }
    found
}

/// The settings the options ask for on a resume: each given option, else the recorded value.
fn asked_settings(args: &Args, recorded: &Settings) -> Settings {
    Settings {
        population: args.population.map_or(recorded.population, |n| {
            n.checked_next_multiple_of(2).unwrap_or(n)
        }),
        seed: args.seed.unwrap_or(recorded.seed),
        mutation_rate: args.mutation_rate.unwrap_or(recorded.mutation_rate),
        ..*recorded
    }
}

/// Reads and checks the checkpoint of a resume: its format, its record, that the options agree
/// with it, and its history. The engine state is checked by `Nsga2::from_checkpoint`.
pub fn load(path: &Path, args: &Args) -> Result<RunFile, InputError> {
    let damaged = |what: String| InputError(format!("--resume: {}: {what}", path.display()));
    let text = crate::files::read_file(path)
        .map_err(|e| InputError(format!("--resume: cannot read {}: {e}", path.display())))?;
    let value: serde_json::Value =
        serde_json::from_slice(&text).map_err(|e| damaged(format!("not a checkpoint: {e}")))?;
    check_format(&value).map_err(damaged)?;
    let file: RunFile = serde_json::from_value(value).map_err(|e| damaged(e.to_string()))?;
    file.run.check_base().map_err(damaged)?;
    file.run.build(None).map_err(|e| damaged(e.0))?;
    // The preset's ranges of the settings, before NSGA-II's own look at its state.
    (crate::study::check_settings(&file.engine.settings))
        .map_err(|e| damaged(format!("the checkpoint is damaged: {e}")))?;
    let mut found = file.run.contradictions(args)?;
    found.extend(
        file.engine
            .settings
            .differences(&asked_settings(args, &file.engine.settings)),
    );
    if !found.is_empty() {
        return Err(InputError(format!(
            "--resume: the checkpoint was made with {}",
            found.join("; ")
        )));
    }
    file.check_progress().map_err(damaged)?;
    Ok(file)
}

/// Whether the file is of this version's format; a file without the field is older than it.
fn check_format(value: &serde_json::Value) -> Result<(), String> {
    if !value.is_object() {
        return Err("not a checkpoint: not a JSON object".into());
    }
    match value.get("format").map(|f| f.as_u64()) {
        None => Err(
            "predates the field `format` (an older stickslip wrote it) and does not \
                     record the run's problem and design; rerun without --resume"
                .into(),
        ),
        Some(Some(f)) if f == FORMAT as u64 => Ok(()),
        Some(f) => Err(format!(
            "checkpoint format {}, this stickslip reads format {FORMAT}",
            f.map_or("?".to_string(), |f| f.to_string())
        )),
    }
}

impl RunFile {
    /// The target within range and not behind the run, a row of history per generation, a time.
    fn check_progress(&self) -> Result<(), String> {
        super::check_generations(self.generations)?;
        let done = self.engine.generation;
        if done > self.generations {
            return Err(format!(
                "generation {done} is beyond the run's target of {}",
                self.generations
            ));
        }
        if self.history.len() as u64 != done.saturating_add(1) {
            return Err(format!(
                "{} rows of history for generation {done}",
                self.history.len()
            ));
        }
        if !(self.seconds.is_finite() && self.seconds >= 0.0) {
            return Err(format!("run time {} is not a duration", self.seconds));
        }
        Ok(())
    }
}
