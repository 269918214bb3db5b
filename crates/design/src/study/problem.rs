//! A [`Study`] as an optimisation [`Problem`] over the robot: variables set on a base design,
//! each evaluation's figures turned into objectives to minimise and a constraint violation.
//!
//! - `max mean_velocity` is minimised as 1/v̄, as in the paper (Eq. 10); any other `max F` as
//!   −F and `min F` as F.
//! - Moving forward is always required: a design that moves backward or not at all is
//!   infeasible, its violation growing with how far it moves backward, so 1/v̄ never rewards it.
//! - Each constrained figure adds its largest shortfall, in a natural scale of its quantity (N in
//!   the robot's weight (M + mv)·g, speeds in 0.1 mm/s, powers in mW); separation, unless the
//!   study allows it, is the constraint N_min ≥ 0.
//! - A failed evaluation (an engine error, an unsettled run, a non-finite figure) is infeasible
//!   beyond any real design, never a number on the front.

use super::evaluator::{Evaluated, Evaluator, InProcess};
use super::{Measure, Sense, Study, StudyError};
use crate::robust::{Stats, Uncertainty};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};
use stickslip_engine::dynamics::CancelFlag;
use stickslip_engine::figures::Fig;
use stickslip_engine::metrics::Evaluation;
use stickslip_engine::model::units::Quantity;
use stickslip_engine::model::{Design, KeyError};
use stickslip_nsga2::{Individual, Outcome, Problem, Report, Tracked};

/// The value minimised for `max mean_velocity` or any objective of a design that does not
/// move forward (s/m, a sentinel beyond any real 1/v̄).
pub const NOT_MOVING: f64 = 1e12;
/// Violation of a failed evaluation: beyond any real design's.
const FAILED_VIOLATION: f64 = 1e6;
/// Velocity scale of the backward-motion violation (m/s).
const VELOCITY_SCALE: f64 = 1e-4;

/// Indices into [`Outcome::extra`]: every study's first three figures.
pub mod extra {
    /// v̄ (m/s).
    pub const MEAN_VELOCITY: usize = 0;
    /// P̄ (W).
    pub const MEAN_POWER: usize = 1;
    /// N_min (N).
    pub const MIN_NORMAL_FORCE: usize = 2;
    /// Mean power the stacks deliver (W).
    pub const INPUT_POWER: usize = 3;
}

/// The figures every study reports, first, in [`extra`]'s order.
const ALWAYS: [Fig; 4] = [
    Fig::MeanVelocity,
    Fig::MeanPower,
    Fig::MinNormalForce,
    Fig::InputPower,
];

/// A study over a base design.
pub struct StudyProblem {
    base: Design,
    study: Study,
    /// The measures reported per member: [`ALWAYS`]'s figures, then those the study names.
    columns: Vec<Measure>,
    /// The samples a robust study's statistics are taken over.
    uncertainty: Option<Uncertainty>,
    evaluator: Arc<dyn Evaluator>,
    /// Why evaluations failed so far, so that a run none of whose designs evaluates can say why.
    failures: Mutex<Tally>,
}

/// How often each reason of a failed evaluation came up, in the order first seen; past
/// [`MAX_REASONS`] different ones (messages that carry numbers differ), the rest are counted
/// together under [`OTHER_REASONS`], so the counts always add up to the failures.
#[derive(Debug, Default)]
struct Tally(Vec<(String, u64)>);

/// Most different reasons a [`Tally`] keeps.
const MAX_REASONS: usize = 64;
/// The reason the failures past [`MAX_REASONS`] different ones are counted under.
const OTHER_REASONS: &str = "other reasons";

impl Tally {
    fn add(&mut self, reason: &str) {
        let reason = match self.0.iter().any(|(r, _)| r == reason) || self.0.len() < MAX_REASONS {
            true => reason,
            false => OTHER_REASONS,
        };
        match self.0.iter_mut().find(|(r, _)| r == reason) {
            Some((_, n)) => *n += 1,
            None => self.0.push((reason.to_string(), 1)),
        }
    }

    /// The reasons, most common first (the first seen first among equals).
    fn most_common_first(&self) -> Vec<(String, u64)> {
        let mut reasons = self.0.clone();
        reasons.sort_by_key(|(_, n)| std::cmp::Reverse(*n));
        reasons
    }
}

/// The two named formulations of the paper's study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Formulation {
    /// [`Study::constrained`], the default: max v̄, min P̄, no separation.
    Constrained,
    /// [`Study::paper`]: the separation penalty as a third objective.
    PaperThreeObjectives,
}

impl Formulation {
    /// The study it names, around `base`.
    pub fn study(self, base: &Design) -> Study {
        match self {
            Formulation::Constrained => Study::constrained(base),
            Formulation::PaperThreeObjectives => Study::paper(),
        }
    }
}

/// Whether a member stands for a failed evaluation: its objectives are sentinels and its
/// figures NaN, so files show it without numbers.
pub fn is_failure(ind: &Individual) -> bool {
    ind.outcome.violation >= FAILED_VIOLATION
}

impl StudyProblem {
    /// The study around `base` (the keys it does not vary, and the measurement settings),
    /// evaluated in process, without an uncertainty (see [`StudyProblem::with_uncertainty`]).
    pub fn new(base: Design, study: Study) -> Self {
        let mut columns: Vec<Measure> = ALWAYS
            .iter()
            .map(|k| Measure::nominal(k.figure()))
            .collect();
        for m in study.measures() {
            if !columns.contains(&m) {
                columns.push(m);
            }
        }
        StudyProblem {
            base,
            study,
            columns,
            uncertainty: None,
            evaluator: Arc::new(InProcess::default()),
            failures: Mutex::default(),
        }
    }

    /// A named formulation around `base`.
    pub fn formulated(base: Design, formulation: Formulation) -> Self {
        StudyProblem::new(base, formulation.study(&base))
    }

    /// Takes a robust study's statistics over `uncertainty`'s samples (shared by every design).
    /// A study that names a statistic needs one; a study that names none ignores it, so its
    /// run costs one evaluation a design.
    pub fn with_uncertainty(
        mut self,
        uncertainty: Option<Uncertainty>,
    ) -> Result<Self, StudyError> {
        self.study
            .check_uncertainty(&self.base, uncertainty.as_ref())?;
        self.uncertainty = uncertainty.filter(|_| self.study.is_robust());
        Ok(self)
    }

    /// Stops each evaluation soon after `flag` is set; it then counts as a failed run. The
    /// explorer cancels the run it replaces or quits, even inside a slow evaluation.
    pub fn with_cancel(mut self, flag: CancelFlag) -> Self {
        self.evaluator = Arc::new(InProcess { cancel: Some(flag) });
        self
    }

    /// Hands the designs to `evaluator` instead of evaluating them in process.
    pub fn with_evaluator(mut self, evaluator: Arc<dyn Evaluator>) -> Self {
        self.evaluator = evaluator;
        self
    }

    /// The study.
    pub fn study(&self) -> &Study {
        &self.study
    }

    /// The base design.
    pub fn base(&self) -> &Design {
        &self.base
    }

    /// The uncertainty of a robust study.
    pub fn uncertainty(&self) -> Option<&Uncertainty> {
        self.uncertainty.as_ref()
    }

    /// The measures reported per member, in [`Outcome::extra`]'s order.
    pub fn columns(&self) -> &[Measure] {
        &self.columns
    }

    /// The full design of a variable vector; an error names a variable outside its preset range
    /// (the optimizer keeps to the bounds, which lie inside, but a vector may come from a file).
    pub fn design(&self, x: &[f64]) -> Result<Design, KeyError> {
        let mut d = self.base;
        for (v, &value) in self.study.variables.iter().zip(x) {
            v.spec.set(&mut d, value)?;
        }
        Ok(d)
    }

    /// What is evaluated for a variable vector: its design, then each sample of it under a
    /// robust study.
    fn runs(&self, x: &[f64]) -> Result<Vec<Design>, String> {
        let design = self.design(x)?;
        let mut runs = vec![design];
        if let Some(u) = &self.uncertainty {
            runs.extend(u.designs(&design)?);
        }
        Ok(runs)
    }

    /// Evaluations per design: 1, plus the samples of a robust study.
    fn runs_per_design(&self) -> usize {
        1 + self.uncertainty.as_ref().map_or(0, |u| u.samples)
    }

    /// The outcomes of a batch, its designs (and samples) evaluated by the evaluator in one
    /// call; `Err` when the evaluator failed as a whole.
    pub fn outcomes(&self, xs: &[Vec<f64>]) -> Result<Vec<Outcome>, StudyError> {
        let per = self.runs_per_design();
        let planned: Vec<Result<Vec<Design>, String>> = xs.iter().map(|x| self.runs(x)).collect();
        let designs: Vec<Design> = planned.iter().flatten().flatten().copied().collect();
        let results = (self.evaluator.evaluate(&designs)).map_err(StudyError::Evaluator)?;
        if results.len() != designs.len() {
            return Err(StudyError::EvaluatorCount {
                results: results.len(),
                designs: designs.len(),
            });
        }
        let mut results = results.chunks(per);
        type Separations = Result<Option<Vec<f64>>, String>;
        let separations: Vec<Separations> = planned
            .par_iter()
            .map(|runs| self.separations(runs))
            .collect();
        let mut failures = self.failures.lock().unwrap_or_else(|e| e.into_inner());
        let mut outcome = |(runs, separations): (&Result<Vec<Design>, String>, &Separations)| {
            let outcome = match (runs, separations) {
                (Ok(runs), Ok(separations)) => {
                    let separations = separations.as_deref();
                    let results = results.next().expect("counted above");
                    self.outcome(&runs[0], results, separations)
                }
                (Err(why), _) | (_, Err(why)) => Err(why.clone()),
            };
            outcome.unwrap_or_else(|why| {
                failures.add(&why);
                self.failed()
            })
        };
        Ok(planned.iter().zip(&separations).map(&mut outcome).collect())
    }

    /// Whether each robot of the uncertainty's separation set lifts off around the design of
    /// `runs` ([`Uncertainty::separations`]), when the study reads a statistic of `separated`
    /// (`separation_probability`); `None` when it reads none, which then costs nothing.
    fn separations(&self, runs: &Result<Vec<Design>, String>) -> Result<Option<Vec<f64>>, String> {
        let (Some(u), Ok(runs)) = (&self.uncertainty, runs) else {
            return Ok(None);
        };
        let separation = |m: &Measure| m.is_robust() && m.figure.id == Fig::Separated;
        if !self.columns.iter().any(separation) {
            return Ok(None);
        }
        let flags = u.separations(&runs[0]).map_err(|e| e.to_string())?;
        Ok(Some(flags))
    }

    /// Why evaluations failed so far, most common first, with how many did.
    pub fn failure_reasons(&self) -> Vec<(String, u64)> {
        let tally = self.failures.lock().unwrap_or_else(|e| e.into_inner());
        tally.most_common_first()
    }

    /// The outcome of a failed evaluation: infeasible beyond any real design, objectives a
    /// finite sentinel, figures NaN (so it is never acceptable and has no ratio).
    pub fn failed(&self) -> Outcome {
        Outcome {
            objectives: vec![NOT_MOVING; self.study.objectives.len()],
            violation: FAILED_VIOLATION,
            extra: vec![f64::NAN; self.columns.len()],
        }
    }

    /// Maps a design's evaluation, and its samples', to objectives and violation. Every error,
    /// an unsettled run and a non-finite figure are failures, in the design or any sample: a
    /// statistic over the samples that ran would hide the ones that did not.
    /// `Err` says why the design failed.
    fn outcome(
        &self,
        design: &Design,
        results: &[Evaluated],
        separations: Option<&[f64]>,
    ) -> Result<Outcome, String> {
        let runs: Vec<&Evaluation> = results
            .iter()
            .enumerate()
            .map(|(i, r)| match i {
                0 => usable(r),
                _ => usable(r).map_err(|why| format!("a robust sample: {why}")),
            })
            .collect::<Result<_, _>>()?;
        let (nominal, samples) = runs.split_first().ok_or("no evaluation")?;
        let value = |m: &Measure| measured(m, nominal, samples, separations);
        let objectives = (self.study.objectives.iter())
            .map(|o| minimised(o.sense, &o.measure, value(&o.measure)))
            .collect();
        Ok(Outcome {
            objectives,
            violation: self.violation(design, nominal, &value),
            extra: self.columns.iter().map(value).collect(),
        })
    }

    /// Backward motion plus, per constrained measure, its largest shortfall in its scale.
    fn violation(&self, design: &Design, e: &Evaluation, value: &dyn Fn(&Measure) -> f64) -> f64 {
        let v = e.mean_velocity;
        let backward = if v > 0.0 {
            0.0
        } else {
            (1e-9 - v) / VELOCITY_SCALE
        };
        let weight = (design.robot.main_mass + design.robot.vertical_mass) * design.robot.gravity;
        let separation = Measure::nominal(Fig::MinNormalForce.figure());
        let mut groups: Vec<(Measure, f64)> = Vec::new();
        let mut add = |m: Measure, shortfall: f64| match groups.iter_mut().find(|(g, _)| *g == m) {
            Some((_, worst)) => *worst = worst.max(shortfall),
            None => groups.push((m, shortfall)),
        };
        for c in &self.study.constraints {
            add(c.measure, c.shortfall(value(&c.measure)));
        }
        if !self.study.allow_separation {
            add(separation, (-e.min_normal_force).max(0.0));
        }
        groups.iter().fold(backward, |total, (m, worst)| {
            total + worst / violation_scale(m.figure.quantity, weight)
        })
    }
}

/// A measure's value: the figure of the design itself, or its statistic over the samples (NaN
/// without samples); a statistic of `separated` is over the separation robots' steady states
/// (`separation_probability` their mean, the share that lifts off).
fn measured(
    m: &Measure,
    nominal: &Evaluation,
    samples: &[&Evaluation],
    separations: Option<&[f64]>,
) -> f64 {
    match (m.statistic, separations) {
        (Some("mean"), Some(flags)) if m.figure.id == Fig::Separated => {
            flags.iter().sum::<f64>() / flags.len() as f64
        }
        (Some(s), Some(flags)) if m.figure.id == Fig::Separated => {
            Stats::of(flags).get(s).unwrap_or(f64::NAN)
        }
        (None, _) => m.figure.of(nominal),
        (Some(_), _) if samples.len() < 2 => f64::NAN,
        (Some(s), _) => {
            let values: Vec<f64> = samples.iter().map(|e| m.figure.of(e)).collect();
            Stats::of(&values).get(s).unwrap_or(f64::NAN)
        }
    }
}

/// The value NSGA-II minimises for an objective (any statistic of v̄ is maximised as 1/v̄).
fn minimised(sense: Sense, m: &Measure, value: f64) -> f64 {
    match sense {
        // The cap keeps 1/v̄ finite for a v̄ so small it is standing still anyway.
        Sense::Max if m.figure.id == Fig::MeanVelocity => {
            if value > 0.0 {
                (1.0 / value).min(NOT_MOVING)
            } else {
                NOT_MOVING
            }
        }
        _ if value.is_nan() => NOT_MOVING,
        Sense::Max => -value,
        Sense::Min => value,
    }
}

/// The size of one unit of violation for a figure of this quantity.
fn violation_scale(q: Quantity, weight: f64) -> f64 {
    match q {
        Quantity::Force => weight,
        Quantity::Velocity => VELOCITY_SCALE,
        Quantity::Power => 1e-3,
        Quantity::Current => 1e-3,
        _ => 1.0,
    }
}

/// The smallest [`violation_scale`] of a quantity over every design the key ranges allow: the
/// force scale, the weight (M + mv)·g, is least at the least masses and gravity.
pub(super) fn least_violation_scale(q: Quantity) -> f64 {
    let least = |key: &str| stickslip_engine::model::spec(key).map_or(f64::NAN, |s| s.min);
    let weight = (least("main_mass") + least("vertical_mass")) * least("gravity");
    violation_scale(q, weight)
}

/// The hypervolume's unit for a figure: 0.01 mm/s, 1 mW, 1 mA, 1 N, or 1.
fn reference_scale(q: Quantity) -> f64 {
    match q {
        Quantity::Velocity => 1e-5,
        Quantity::Power | Quantity::Current => 1e-3,
        _ => 1.0,
    }
}

impl Problem for StudyProblem {
    fn name(&self) -> &str {
        "microrobot"
    }

    fn bounds(&self) -> Vec<(f64, f64)> {
        self.study.variables.iter().map(|v| (v.lo, v.hi)).collect()
    }

    fn variable_names(&self) -> Vec<String> {
        let keys = self.study.variables.iter();
        keys.map(|v| v.spec.key.to_string()).collect()
    }

    fn objective_names(&self) -> Vec<String> {
        let name = |o: &super::Objective| {
            let m = &o.measure;
            match (o.sense, m.statistic) {
                (Sense::Max, None) if m.figure.id == Fig::MeanVelocity => "inverse_velocity".into(),
                (Sense::Max, Some(s)) if m.figure.id == Fig::MeanVelocity => {
                    format!("inverse_velocity.{s}")
                }
                (Sense::Max, _) => format!("negative_{}", m.key()),
                (Sense::Min, _) => format!("min_{}", m.key()),
            }
        };
        self.study.objectives.iter().map(name).collect()
    }

    fn extra_names(&self) -> Vec<String> {
        self.columns.iter().map(Measure::key).collect()
    }

    fn evaluate(&self, x: &[f64]) -> Outcome {
        self.evaluate_batch(&[x.to_vec()]).remove(0)
    }

    /// [`StudyProblem::outcomes`]; an evaluator that fails as a whole (only an external one
    /// can) makes every member failed here: a run stops on it through `try_evaluate_batch`.
    fn evaluate_batch(&self, xs: &[Vec<f64>]) -> Vec<Outcome> {
        self.outcomes(xs)
            .unwrap_or_else(|_| xs.iter().map(|_| self.failed()).collect())
    }

    fn try_evaluate_batch(&self, xs: &[Vec<f64>]) -> Result<Vec<Outcome>, String> {
        Ok(self.outcomes(xs)?)
    }

    /// 1/v̄ in 1/(0.01 mm/s); a minimised figure in its [`reference_scale`]; a maximised one
    /// negated in it.
    fn normalize(&self, f: &[f64]) -> Vec<f64> {
        let objectives = self.study.objectives.iter().zip(f);
        objectives
            .map(|(o, &value)| match o.sense {
                Sense::Max if o.measure.figure.id == Fig::MeanVelocity => value * 1e-5,
                _ => value / reference_scale(o.measure.figure.quantity),
            })
            .collect()
    }

    /// 1 for 1/v̄ (0.01 mm/s) and a minimised figure (1 mW, 1 N); 0 for a maximised one.
    fn reference_point(&self) -> Vec<f64> {
        let reference = |o: &super::Objective| match o.sense {
            Sense::Max if o.measure.figure.id != Fig::MeanVelocity => 0.0,
            _ => 1.0,
        };
        self.study.objectives.iter().map(reference).collect()
    }

    fn default_mutation_rate(&self) -> f64 {
        self.base.optimizer.mutation_rate
    }

    fn default_population(&self) -> usize {
        self.base.optimizer.population
    }

    fn report(&self) -> &dyn Report {
        self
    }
}

/// Failures have no figures, acceptable means no separation, the choice is the study's
/// selection, and front.csv and history.csv add v̄/P̄.
impl Report for StudyProblem {
    fn is_failure(&self, member: &Individual) -> bool {
        is_failure(member)
    }
    fn acceptable(&self, member: &Individual) -> bool {
        acceptable(member)
    }
    fn ranked(&self, population: &[Individual]) -> Vec<usize> {
        StudyProblem::ranked(self, population)
    }
    fn selection_text(&self) -> String {
        let Some(o) = &self.study.select else {
            return "the largest v̄/P̄".into();
        };
        let which = match o.sense {
            Sense::Max => "largest",
            Sense::Min => "smallest",
        };
        format!("the {which} {}", o.measure.key())
    }
    fn columns(&self) -> Vec<String> {
        [Fig::Ratio.key(), "failed"].map(String::from).to_vec()
    }
    fn cells(&self, member: &Individual) -> Vec<String> {
        let ratio = ratio(member).map(|r| format!("{r:e}"));
        vec![ratio.unwrap_or_default(), is_failure(member).to_string()]
    }
    fn tracked(&self) -> Option<Tracked> {
        Some(Tracked {
            column: "best_ratio",
            label: "best v/P",
            unit: "mm/s per mW", // m/J, numerically (mm/s)/mW
        })
    }
    fn tracked_value(&self, population: &[Individual]) -> Option<f64> {
        let best = *ranked_by_ratio(population).first()?;
        ratio(&population[best])
    }
    fn describe(&self) -> Option<serde_json::Value> {
        Some(self.study.describe())
    }
    fn summary(&self, population: &[Individual]) -> Vec<(&'static str, serde_json::Value)> {
        let acceptable = population.iter().filter(|i| acceptable(i)).count();
        let mut summary = vec![
            ("acceptable", acceptable.into()),
            ("study", self.study.describe()),
        ];
        if let Some(u) = &self.uncertainty {
            summary.push(("uncertainty", crate::robust::describe(u)));
            summary.push(("runs_per_evaluation", self.runs_per_design().into()));
        }
        summary
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn failure_reasons(&self) -> Vec<(String, u64)> {
        StudyProblem::failure_reasons(self)
    }
}

impl StudyProblem {
    /// Acceptable first-front members, best first by the study's selection (the largest v̄/P̄
    /// unless it says otherwise), ties by index.
    pub fn ranked(&self, population: &[Individual]) -> Vec<usize> {
        let Some(select) = &self.study.select else {
            return ranked_by_ratio(population);
        };
        let at = (self.columns.iter())
            .position(|m| *m == select.measure)
            .expect("the selection's measure is reported");
        let value = |ind: &Individual| Some(ind.outcome.extra[at]).filter(|v| !v.is_nan());
        ranked_by(population, value, select.sense)
    }
}

/// An evaluation a study can use: one that ran, settled and gave numbers for the figures every
/// study reports (an external evaluator's answer may lack either); else why not.
fn usable(r: &Evaluated) -> Result<&Evaluation, String> {
    let e = r.as_ref().map_err(String::clone)?;
    if !e.settled {
        return Err("the run did not settle".into());
    }
    let figures = [e.mean_velocity, e.mean_power, e.min_normal_force];
    if !figures.iter().all(|v| v.is_finite()) {
        return Err("a figure is not a finite number".into());
    }
    Ok(e)
}

/// Whether a member is acceptable: constraints met and no separation (the model assumes
/// contact, so a lifted-off design is never chosen, even when a study allowed it).
pub fn acceptable(ind: &Individual) -> bool {
    ind.feasible() && ind.outcome.extra[extra::MIN_NORMAL_FORCE] > 0.0
}

/// v̄/P̄ (m/J) of a member that moves forward.
pub fn ratio(ind: &Individual) -> Option<f64> {
    let (v, p) = (
        ind.outcome.extra[extra::MEAN_VELOCITY],
        ind.outcome.extra[extra::MEAN_POWER],
    );
    (v > 0.0 && p > 0.0).then(|| v / p)
}

/// Acceptable first-front members, largest v̄/P̄ first (the paper's Section 4.1 choice first).
pub fn ranked_by_ratio(population: &[Individual]) -> Vec<usize> {
    ranked_by(population, ratio, Sense::Max)
}

/// Acceptable first-front members that have a `value`, best first by `sense`, ties by index.
fn ranked_by(
    population: &[Individual],
    value: impl Fn(&Individual) -> Option<f64>,
    sense: Sense,
) -> Vec<usize> {
    let mut idx: Vec<(usize, f64)> = (population.iter().enumerate())
        .filter(|(_, ind)| ind.rank == 0 && acceptable(ind))
        .filter_map(|(i, ind)| Some((i, value(ind)?)))
        .collect();
    idx.sort_by(|(a, va), (b, vb)| {
        let order = va.total_cmp(vb);
        match sense {
            Sense::Max => order.reverse(),
            Sense::Min => order,
        }
        .then(a.cmp(b))
    });
    idx.into_iter().map(|(i, _)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;
    use stickslip_engine::metrics::evaluate;
    use stickslip_nsga2::Nsga2;

    const TABLE4: [f64; 4] = [0.0147, 0.0036, 9306.0, 0.35 * PI];

    /// A base whose runs cannot settle: one period allowed, a tolerance no run meets.
    fn unsettled_base() -> Design {
        let mut base = Design::table4();
        base.simulation.min_settle_periods = 1.0;
        base.simulation.max_settle_periods = 1.0;
        base.simulation.settle_tolerance = 1e-12;
        base
    }

    /// Whether an outcome is the failure mark (NaN extras compare unequal, so field by field).
    fn is_failed(p: &StudyProblem, o: &Outcome) -> bool {
        let f = p.failed();
        o.objectives == f.objectives
            && o.violation == f.violation
            && o.extra.len() == f.extra.len()
            && o.extra.iter().all(|v| v.is_nan())
    }

    fn assert_failed(p: &StudyProblem, o: &Outcome) {
        assert!(is_failed(p, o), "{o:?}");
        let ind = Individual::unranked(TABLE4.to_vec(), o.clone());
        assert!(!ind.feasible() && !acceptable(&ind) && ratio(&ind).is_none());
        assert!(
            ranked_by_ratio(&[ind]).is_empty(),
            "a failed member is selected"
        );
    }

    #[test]
    fn every_error_is_an_infeasible_outcome() {
        for formulation in [Formulation::Constrained, Formulation::PaperThreeObjectives] {
            let p = StudyProblem::formulated(Design::table4(), formulation);
            let design = p.design(&TABLE4).unwrap();
            let err: Evaluated = Err("any failure of the engine".into());
            let why = p.outcome(&design, &[err], None).unwrap_err();
            assert_eq!(why, "any failure of the engine");
            assert_failed(&p, &p.failed());
            assert!(
                p.failed().violation > p.evaluate(&[0.0147, 0.0036, 9306.0, 0.95 * PI]).violation
            );
        }
    }

    #[test]
    fn failures_are_counted_by_reason_most_common_first() {
        let p = StudyProblem::new(unsettled_base(), Study::constrained(&unsettled_base()));
        let outcomes = p.evaluate_batch(&[TABLE4.to_vec(), TABLE4.to_vec()]);
        assert!(outcomes.iter().all(|o| is_failed(&p, o)));
        let reasons = p.failure_reasons();
        assert_eq!(reasons.len(), 1, "{reasons:?}");
        assert!(
            reasons[0].0.starts_with("not steady after 1 periods"),
            "{reasons:?}"
        );
        assert_eq!(reasons[0].1, 2);
        let mut tally = Tally::default();
        for i in 0..MAX_REASONS + 3 {
            tally.add(&format!("reason {i}"));
        }
        tally.add("reason 5");
        let counted = tally.most_common_first();
        assert_eq!(
            counted[..2],
            [("other reasons".into(), 3), ("reason 5".into(), 2)]
        );
        assert_eq!(counted.len(), MAX_REASONS + 1);
        let total: u64 = counted.iter().map(|(_, n)| n).sum();
        assert_eq!(total, MAX_REASONS as u64 + 4);
    }

    #[test]
    fn the_largest_bounds_keep_the_violation_finite_and_larger_ones_are_refused() {
        use super::super::{Constraint, LARGEST_SCALED_BOUND};
        // The lightest robot in the key ranges: the force scale, its weight, is least.
        let mut base = Design::table4();
        base.robot.main_mass = 0.010;
        base.robot.gravity = 1.0;
        let figures = stickslip_engine::figures::FIGURES.iter();
        for (relation, sign) in [(">=", 1.0), ("<=", -1.0)] {
            let mut study = Study::constrained(&base);
            for f in figures.clone() {
                let bound = sign * LARGEST_SCALED_BOUND * least_violation_scale(f.quantity);
                let text = format!("{} {relation} {bound:e}", f.key);
                study.constraints.push(Constraint::parse(&text).unwrap());
                let beyond = format!("{} {relation} {:e}", f.key, 2.0 * bound);
                let e = Constraint::parse(&beyond).unwrap_err().to_string();
                assert!(e.contains("would not be finite"), "{e}");
            }
            let p = StudyProblem::new(base, study);
            // The lightest vertical mass the study's variables allow.
            let o = p.evaluate(&[0.0147, 0.002, 9306.0, 0.35 * PI]);
            assert!(!is_failed(&p, &o), "{:?}", p.failure_reasons());
            assert!(o.violation.is_finite() && o.violation > 1e300, "{o:?}");
        }
    }

    #[test]
    fn constraints_mark_members_infeasible_by_their_shortfall() {
        let base = Design::table4();
        let e = evaluate(&base).unwrap();
        let mut study = Study::constrained(&base);
        let p = StudyProblem::new(base, study.clone());
        assert_eq!(p.evaluate(&TABLE4).violation, 0.0);
        // Table 4's P̄ is 73.1 µW: a 70 µW cap is missed by 3.1 µW, in mW.
        study.constraints = vec![super::super::Constraint::parse("mean_power <= 70uW").unwrap()];
        let p = StudyProblem::new(base, study);
        let o = p.evaluate(&TABLE4);
        assert!(
            (o.violation - (e.mean_power - 70e-6) / 1e-3).abs() < 1e-15,
            "{o:?}"
        );
        assert_eq!(
            p.extra_names()[..3],
            ["mean_velocity", "mean_power", "min_normal_force"]
        );
    }

    #[test]
    fn objectives_follow_their_sense() {
        let base = Design::table4();
        let e = evaluate(&base).unwrap();
        let mut study = Study::constrained(&base);
        study.objectives = [
            "max:mean_velocity",
            "min:input_power",
            "max:min_normal_force",
        ]
        .map(|t| super::super::Objective::parse(t).unwrap())
        .to_vec();
        let p = StudyProblem::new(base, study);
        let o = p.evaluate(&TABLE4);
        let p_in = e.input_power;
        assert_eq!(
            o.objectives,
            vec![1.0 / e.mean_velocity, p_in, -e.min_normal_force]
        );
        assert_eq!(
            p.objective_names(),
            [
                "inverse_velocity",
                "min_input_power",
                "negative_min_normal_force"
            ]
        );
        assert_eq!(p.reference_point(), vec![1.0, 1.0, 0.0]);
    }

    #[test]
    fn an_unsettled_run_is_infeasible() {
        let p = StudyProblem::formulated(unsettled_base(), Formulation::Constrained);
        let design = p.design(&TABLE4).unwrap();
        assert!(matches!(
            evaluate(&design),
            Err(stickslip_engine::metrics::EvalError::Unsettled { .. })
        ));
        assert_failed(&p, &p.evaluate(&TABLE4));
    }

    #[test]
    fn a_gene_outside_the_preset_range_is_infeasible_not_a_panic() {
        let p = StudyProblem::formulated(Design::table4(), Formulation::Constrained);
        for bad in [-1.0, f64::NAN] {
            let x = [bad, 0.0036, 9306.0, 1.0];
            assert!(p.design(&x).is_err());
            assert_failed(&p, &p.evaluate(&x));
        }
    }

    #[test]
    fn failed_evaluations_never_reach_the_front_or_the_selection() {
        let p = Arc::new(StudyProblem::formulated(
            unsettled_base(),
            Formulation::Constrained,
        ));
        let settings = crate::fixtures::settings(8, 0.25, 1);
        let mut engine = Nsga2::new(p.clone(), settings);
        engine.step();
        let snap = engine.snapshot();
        assert!(snap.population.iter().all(|i| is_failed(&p, &i.outcome)));
        assert_eq!((snap.feasible, snap.hypervolume), (0, 0.0));
        assert!(ranked_by_ratio(snap.population).is_empty());
    }

    /// μ uniform over [0.3, 0.7] and mv 5 % around the design's own value, 8 samples.
    fn uncertainty() -> Uncertainty {
        let text = "[uncertainty]\nsamples = 8\nseed = 3\n\
            friction_coefficient = { uniform = [0.3, 0.7] }\nvertical_mass = { relative = 0.05 }\n";
        crate::robust::from_preset(text, "test").unwrap().unwrap()
    }

    /// The edge-of-lift-off optimum of the default study (mh 11 g, mv 2 g, 18.5 kHz, 0.458π).
    const ON_THE_EDGE: [f64; 4] = [0.011, 0.002, 18500.0, 0.458 * PI];

    #[test]
    fn robust_measures_are_the_statistics_of_the_shared_samples() {
        let base = Design::table4();
        let u = uncertainty();
        let p = StudyProblem::new(base, Study::robust(&base))
            .with_uncertainty(Some(u.clone()))
            .unwrap();
        assert_eq!(
            p.objective_names(),
            ["inverse_velocity.p05", "min_mean_power.mean"]
        );
        for x in [TABLE4, ON_THE_EDGE] {
            let design = p.design(&x).unwrap();
            let r = crate::robust::evaluate(&design, &u).unwrap();
            let o = p.evaluate(&x);
            let column = |key: &str| {
                let at = p.extra_names().iter().position(|k| k == key).unwrap();
                o.extra[at]
            };
            for key in [
                "mean_velocity.p05",
                "mean_power.mean",
                "separation_probability",
            ] {
                assert_eq!(column(key), r.statistic(key).unwrap(), "{key}");
            }
            let p05 = r.statistic("mean_velocity.p05").unwrap();
            assert_eq!(
                o.objectives,
                [1.0 / p05, r.statistic("mean_power.mean").unwrap()]
            );
            // Separation in more than 1 % of the samples is the violation, in probability.
            let e = evaluate(&design).unwrap();
            let separated = r.separation_probability;
            assert!(
                e.min_normal_force > 0.0,
                "the design itself stays on the ground"
            );
            let expected = (separated - 0.01).max(0.0);
            assert!(
                (o.violation - expected).abs() < 1e-15,
                "{o:?} vs {expected}"
            );
        }
        assert!(
            p.evaluate(&ON_THE_EDGE).violation > 0.1,
            "the edge separates under μ spread"
        );
    }

    #[test]
    fn a_robust_study_needs_an_uncertainty_and_a_nominal_one_ignores_it() {
        let base = Design::table4();
        let e = StudyProblem::new(base, Study::robust(&base))
            .with_uncertainty(None)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("mean_velocity.p05") && e.contains("--uncertainty"),
            "{e}"
        );
        let nominal = StudyProblem::new(base, Study::constrained(&base))
            .with_uncertainty(Some(uncertainty()))
            .unwrap();
        assert!(nominal.uncertainty().is_none());
        assert_eq!(nominal.runs_per_design(), 1);
    }

    /// Fails the whole batch on the calls listed, else fails the designs whose index is listed,
    /// else evaluates in process.
    struct Scripted {
        calls: std::sync::atomic::AtomicUsize,
        fail_calls: Vec<usize>,
        fail_designs: Vec<usize>,
    }

    impl Evaluator for Scripted {
        fn evaluate(&self, designs: &[Design]) -> Result<Vec<Evaluated>, String> {
            let call = (self.calls).fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            if self.fail_calls.contains(&call) {
                return Err(format!("call {call} fails"));
            }
            let mut out = InProcess::default().evaluate(designs)?;
            for &i in &self.fail_designs {
                out[i] = Err("scripted failure".into());
            }
            Ok(out)
        }
    }

    fn scripted(fail_calls: Vec<usize>, fail_designs: Vec<usize>) -> Arc<Scripted> {
        Arc::new(Scripted {
            calls: 0.into(),
            fail_calls,
            fail_designs,
        })
    }

    #[test]
    fn one_failed_sample_fails_the_design_and_a_failed_batch_is_an_error() {
        let base = Design::table4();
        let robust = || {
            StudyProblem::new(base, Study::robust(&base))
                .with_uncertainty(Some(uncertainty()))
                .unwrap()
        };
        // Two designs of 1 + 8 runs: the third sample of the second design fails.
        let p = robust().with_evaluator(scripted(vec![], vec![9 + 3]));
        let o = p.outcomes(&[TABLE4.to_vec(), TABLE4.to_vec()]).unwrap();
        assert!(!is_failed(&p, &o[0]));
        assert_failed(&p, &o[1]);
        let p = robust().with_evaluator(scripted(vec![0, 1], vec![]));
        assert_eq!(
            p.try_evaluate_batch(&[TABLE4.to_vec()]).unwrap_err(),
            "call 0 fails"
        );
        assert_failed(&p, &p.evaluate(&TABLE4));
    }

    #[test]
    fn a_generation_whose_evaluation_fails_can_be_run_again_to_the_same_result() {
        let base = Design::table4();
        let settings = crate::fixtures::settings(8, 0.25, 4);
        let study = || StudyProblem::new(base, Study::constrained(&base));
        let mut steady = Nsga2::new(Arc::new(study()), settings);
        // Calls: 0 the initial population, 1 generation 1, 2 generation 2 fails, 3 its retry.
        let flaky = Arc::new(study().with_evaluator(scripted(vec![2], vec![])));
        let mut engine = Nsga2::try_new_unless(flaky, settings, &|| false)
            .unwrap()
            .unwrap();
        engine.try_step().unwrap();
        assert!(engine.try_step().is_err());
        assert_eq!(engine.generation(), 1);
        engine.try_step().unwrap();
        steady.step();
        steady.step();
        let genes = |e: &Nsga2| {
            e.population()
                .iter()
                .map(|i| i.x.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(genes(&engine), genes(&steady));
        assert_eq!(engine.evaluations(), steady.evaluations());
    }
}
