//! Checkpoints: the complete state of a run, written by [`Nsga2::checkpoint`] and continued
//! bit for bit by [`Nsga2::from_checkpoint`] after checking that a file holds a state the engine
//! can continue.

use super::{Individual, Nsga2, Problem, Settings};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The complete state of a run, to resume it bit for bit.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The problem's name, checked on resume.
    pub problem: String,
    /// Settings of the run.
    pub settings: Settings,
    /// Generations completed.
    pub generation: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Seed of the random stream.
    pub rng_seed: [u8; 32],
    /// Position in the random stream (a u128, as text).
    pub rng_word_pos: String,
    /// The population.
    pub population: Vec<Individual>,
}

/// A resume that cannot continue.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    /// The checkpoint is of another problem.
    #[error("the checkpoint is of problem `{found}`, not `{expected}`")]
    WrongProblem {
        /// In the checkpoint.
        found: String,
        /// Asked for.
        expected: String,
    },
    /// The checkpoint does not hold a usable state.
    #[error("the checkpoint is damaged: {0}")]
    Damaged(String),
}

impl Nsga2 {
    /// Resumes a run from a checkpoint of the same problem, after checking that it holds a
    /// state this engine can continue: a file may have been edited, and a bad gene or a short
    /// objective vector would otherwise surface as a panic deep in a worker or in sorting.
    pub fn from_checkpoint(problem: Arc<dyn Problem>, cp: Checkpoint) -> Result<Self, ResumeError> {
        if cp.problem != problem.name() {
            return Err(ResumeError::WrongProblem {
                found: cp.problem,
                expected: problem.name().to_string(),
            });
        }
        let word_pos: u128 = cp
            .rng_word_pos
            .parse()
            .map_err(|_| ResumeError::Damaged("bad random-stream position".into()))?;
        (cp.settings.check()).map_err(|e| ResumeError::Damaged(e.to_string()))?;
        let expected = (cp.generation.checked_add(1))
            .and_then(|g| g.checked_mul(cp.settings.population as u64));
        if expected != Some(cp.evaluations) {
            return Err(ResumeError::Damaged(format!(
                "{} evaluations do not fit generation {} of population {}",
                cp.evaluations, cp.generation, cp.settings.population
            )));
        }
        check_population(problem.as_ref(), &cp).map_err(ResumeError::Damaged)?;
        let mut rng = ChaCha8Rng::from_seed(cp.rng_seed);
        rng.set_word_pos(word_pos);
        Ok(Nsga2 {
            bounds: problem.bounds(),
            problem,
            settings: cp.settings,
            rng,
            population: cp.population,
            generation: cp.generation,
            evaluations: cp.evaluations,
        })
    }

    /// The state to resume from.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            problem: self.problem.name().to_string(),
            settings: self.settings,
            generation: self.generation,
            evaluations: self.evaluations,
            rng_seed: self.rng.get_seed(),
            rng_word_pos: self.rng.get_word_pos().to_string(),
            population: self.population.clone(),
        }
    }
}

/// Whether a checkpoint's population fits the problem: its recorded size (at least 4), genes
/// finite and within bounds, as many finite objectives and extras as the problem gives (an extra
/// may be NaN, the mark of a failed evaluation), a finite violation and a crowding distance.
fn check_population(problem: &dyn Problem, cp: &Checkpoint) -> Result<(), String> {
    let n = cp.population.len();
    if n != cp.settings.population {
        return Err(format!(
            "the population has {n} members, the settings say {}",
            cp.settings.population
        ));
    }
    let bounds = problem.bounds();
    let (objectives, extras) = (problem.objective_names().len(), problem.extra_names().len());
    for (i, ind) in cp.population.iter().enumerate() {
        check_member(ind, &bounds, objectives, extras)
            .map_err(|e| format!("population[{i}]: {e}"))?;
    }
    Ok(())
}

fn check_member(
    ind: &Individual,
    bounds: &[(f64, f64)],
    objectives: usize,
    extras: usize,
) -> Result<(), String> {
    if ind.x.len() != bounds.len() {
        return Err(format!(
            "{} genes, the problem has {}",
            ind.x.len(),
            bounds.len()
        ));
    }
    for (j, (&v, &(lo, hi))) in ind.x.iter().zip(bounds).enumerate() {
        if !(lo..=hi).contains(&v) {
            return Err(format!("x[{j}] = {v} is outside [{lo}, {hi}]"));
        }
    }
    let o = &ind.outcome;
    if o.objectives.len() != objectives || o.objectives.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "needs {objectives} finite objectives, has {:?}",
            o.objectives
        ));
    }
    if o.extra.len() != extras || o.extra.iter().any(|v| v.is_infinite()) {
        return Err(format!(
            "needs {extras} extra outputs, finite or nan, has {:?}",
            o.extra
        ));
    }
    if !(o.violation.is_finite() && o.violation >= 0.0) {
        return Err(format!("violation {} is not finite and ≥ 0", o.violation));
    }
    if ind.crowding.is_nan() || ind.crowding < 0.0 {
        return Err(format!("crowding distance {} is not ≥ 0", ind.crowding));
    }
    Ok(())
}
