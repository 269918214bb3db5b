//! The problem side of the engine: what a candidate's evaluation gives ([`Outcome`]), the
//! [`Problem`] NSGA-II solves, and the [`Report`] a problem offers so that files and screens
//! show its members without knowing which problem it is.

use super::json_floats;
use super::Individual;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// What evaluating one candidate gives.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Objectives, all minimised.
    #[serde(with = "json_floats::many")]
    pub objectives: Vec<f64>,
    /// Total constraint violation, 0 when feasible.
    #[serde(with = "json_floats::one")]
    pub violation: f64,
    /// Further outputs the problem reports (see [`Problem::extra_names`]).
    #[serde(with = "json_floats::many")]
    pub extra: Vec<f64>,
}

/// An optimisation problem: box-bounded variables, minimised objectives, one total violation.
pub trait Problem: Send + Sync {
    /// Short name (`zdt1`, `microrobot`, …).
    fn name(&self) -> &str;
    /// Lower and upper bound of each variable.
    fn bounds(&self) -> Vec<(f64, f64)>;
    /// Names of the variables, for output files.
    fn variable_names(&self) -> Vec<String> {
        (1..=self.bounds().len()).map(|i| format!("x{i}")).collect()
    }
    /// Names of the objectives, for output files.
    fn objective_names(&self) -> Vec<String>;
    /// Names of the entries of [`Outcome::extra`].
    fn extra_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Evaluates one candidate.
    fn evaluate(&self, x: &[f64]) -> Outcome;
    /// Evaluates a batch in parallel, in order.
    fn evaluate_batch(&self, xs: &[Vec<f64>]) -> Vec<Outcome> {
        xs.par_iter().map(|x| self.evaluate(x)).collect()
    }
    /// [`Problem::evaluate_batch`], or why the evaluation failed as a whole (an external
    /// evaluator that exited or answered wrong): the run then stops instead of going on with
    /// outcomes nobody computed. In-process problems never fail so.
    fn try_evaluate_batch(&self, xs: &[Vec<f64>]) -> Result<Vec<Outcome>, String> {
        Ok(self.evaluate_batch(xs))
    }
    /// Maps objectives into the space where the hypervolume is measured.
    fn normalize(&self, objectives: &[f64]) -> Vec<f64> {
        objectives.to_vec()
    }
    /// Reference point of the hypervolume, in the normalised space.
    fn reference_point(&self) -> Vec<f64>;
    /// Points on the true front (objective space), where it is known.
    fn true_front(&self) -> Option<Vec<Vec<f64>>> {
        None
    }
    /// The mutation rate per variable this problem suggests when the user gives none.
    fn default_mutation_rate(&self) -> f64 {
        1.0 / self.bounds().len() as f64
    }
    /// The population this problem suggests when the user gives none.
    fn default_population(&self) -> usize {
        100
    }
    /// How the problem's members are reported: which failed, which may be chosen, the choice,
    /// further columns. The default ([`Plain`]) suits a problem whose feasible members are all
    /// acceptable and which chooses none, as the benchmarks. A problem that wraps another
    /// (to time or cancel it) forwards this and the defaults above, or it reports as a benchmark.
    fn report(&self) -> &dyn Report {
        &Plain
    }
}

/// What a problem says about its members beyond objectives and violation, for the files and
/// screens that show them. Every method has the default of a problem without failures or a
/// choice (the benchmarks); the microrobot's study overrides them.
pub trait Report {
    /// Whether a member stands for a failed evaluation: it has no figures, so its cells stay
    /// empty and it is not counted on the front.
    fn is_failure(&self, _member: &Individual) -> bool {
        false
    }
    /// Whether a member may be chosen (front.csv's `feasible`).
    fn acceptable(&self, member: &Individual) -> bool {
        member.feasible()
    }
    /// The members the problem would choose, best first; empty when it chooses none.
    fn ranked(&self, _population: &[Individual]) -> Vec<usize> {
        Vec::new()
    }
    /// How [`Report::ranked`] orders, in words (`the largest v̄/P̄`).
    fn selection_text(&self) -> String {
        "the first rank".into()
    }
    /// Names of the further columns of front.csv.
    fn columns(&self) -> Vec<String> {
        Vec::new()
    }
    /// A member's cells of [`Report::columns`].
    fn cells(&self, _member: &Individual) -> Vec<String> {
        Vec::new()
    }
    /// The figure followed generation by generation (history.csv, progress), if any.
    fn tracked(&self) -> Option<Tracked> {
        None
    }
    /// The value of [`Report::tracked`] for a population, when it has one.
    fn tracked_value(&self, _population: &[Individual]) -> Option<f64> {
        None
    }
    /// What defines the problem beyond its name (the study), for summary.json and provenance.
    fn describe(&self) -> Option<serde_json::Value> {
        None
    }
    /// Further entries of summary.json.
    fn summary(&self, _population: &[Individual]) -> Vec<(&'static str, serde_json::Value)> {
        Vec::new()
    }
    /// The report as [`std::any::Any`], for a caller that knows which problem it runs and needs
    /// more of it than this trait says (the microrobot's writers: a member as a full design).
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }

    /// Why evaluations failed so far, most common first, with how many did (the counts add up
    /// to the failed evaluations): empty for a problem whose evaluations never fail.
    fn failure_reasons(&self) -> Vec<(String, u64)> {
        Vec::new()
    }
}

/// A figure followed over the generations: its history.csv column and how progress shows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tracked {
    /// history.csv column.
    pub column: &'static str,
    /// Label on the progress line.
    pub label: &'static str,
    /// Unit the value is shown in (the value as given).
    pub unit: &'static str,
}

/// The default [`Report`]: every default.
pub struct Plain;

impl Report for Plain {}
