//! Watching and stopping a run, the way argmin separates the solver from its observers:
//! [`Nsga2::run`] steps until a stop rule ([`Until`]) says so and hands every observer one
//! [`Snapshot`] per generation. The command line's history, progress bar and checkpoints, and the
//! explorer's view, are all observers of the same snapshot.
//!
//! A caller that steps between its own messages runs one generation at a time:
//!
//! ```ignore
//! let mut send = |s: &Snapshot| -> anyhow::Result<()> { Ok(tx.send(view(s))?) };
//! let until = Until::one_more(&engine).or_flag(&cancel);
//! engine.run(until, &mut [&mut send])?;
//! ```

use super::{front_hypervolume, Individual, Nsga2};
use std::sync::atomic::{AtomicBool, Ordering};

/// What a watcher needs to know after a generation, with the problem's [`super::Report`]
/// already applied, so that no watcher asks which problem it is.
pub struct Snapshot<'a> {
    /// Generations completed (0 after initialisation).
    pub generation: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// The population, ranked.
    pub population: &'a [Individual],
    /// Members of the first front that are not failures.
    pub front_size: usize,
    /// Feasible members of the population.
    pub feasible: usize,
    /// Acceptable members of the population.
    pub acceptable: usize,
    /// Hypervolume of the feasible first front (normalised space).
    pub hypervolume: f64,
    /// The problem's choice, best first (indices into `population`).
    pub ranked: Vec<usize>,
    /// The problem's tracked figure ([`super::Report::tracked`]), when it has a value.
    pub tracked: Option<f64>,
    engine: &'a Nsga2,
}

impl Snapshot<'_> {
    /// The engine, for an observer that saves its state.
    pub fn engine(&self) -> &Nsga2 {
        self.engine
    }
}

/// Sees each generation's [`Snapshot`]; an error ends the run and is returned by [`Nsga2::run`].
pub trait Observer {
    /// Called once after each generation.
    fn observe(&mut self, snapshot: &Snapshot) -> anyhow::Result<()>;
}

impl<F: FnMut(&Snapshot) -> anyhow::Result<()>> Observer for F {
    fn observe(&mut self, snapshot: &Snapshot) -> anyhow::Result<()> {
        self(snapshot)
    }
}

/// When [`Nsga2::run`] stops: at a generation, or earlier when a flag (Ctrl-C, a cancelled
/// run) is set; the flag is looked at between generations only.
#[derive(Clone, Copy, Debug)]
pub struct Until<'a> {
    generation: u64,
    flag: Option<&'a AtomicBool>,
}

impl<'a> Until<'a> {
    /// Until `generation` generations are complete.
    pub fn generation(generation: u64) -> Self {
        Until {
            generation,
            flag: None,
        }
    }

    /// One generation more than `engine` has: the explorer steps between its messages.
    pub fn one_more(engine: &Nsga2) -> Self {
        Until::generation(engine.generation().saturating_add(1))
    }

    /// Also stop, between generations, once `flag` is set.
    pub fn or_flag(self, flag: &'a AtomicBool) -> Self {
        Until {
            flag: Some(flag),
            ..self
        }
    }

    fn flagged(&self) -> bool {
        self.flag.is_some_and(|f| f.load(Ordering::SeqCst))
    }
}

/// The evaluation of a generation failed as a whole ([`crate::optimize::Problem::try_evaluate_batch`]):
/// the run stopped after the last generation it completed.
#[derive(Debug, thiserror::Error)]
#[error("evaluation failed: {0}")]
pub struct EvaluatorFailed(pub String);

/// Why [`Nsga2::run`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stopped {
    /// The generation asked for is complete.
    Reached,
    /// The flag was set first.
    Interrupted,
}

impl Nsga2 {
    /// Steps until `until` says stop, showing each generation to every observer in order. The
    /// generation is checked before the flag, so a finished run is never reported interrupted.
    pub fn run(
        &mut self,
        until: Until,
        observers: &mut [&mut dyn Observer],
    ) -> anyhow::Result<Stopped> {
        loop {
            if self.generation() >= until.generation {
                return Ok(Stopped::Reached);
            }
            if until.flagged() {
                return Ok(Stopped::Interrupted);
            }
            self.try_step()
                .map_err(|e| anyhow::anyhow!(EvaluatorFailed(e)))?;
            if observers.is_empty() {
                continue; // a snapshot's hypervolume and ranking cost time nobody asked for
            }
            let snapshot = self.snapshot();
            for observer in observers.iter_mut() {
                observer.observe(&snapshot)?;
            }
        }
    }

    /// The state a watcher shows, now.
    pub fn snapshot(&self) -> Snapshot<'_> {
        let (pop, report) = (self.population(), self.problem().report());
        Snapshot {
            generation: self.generation(),
            evaluations: self.evaluations(),
            population: pop,
            front_size: (pop.iter())
                .filter(|i| i.rank == 0 && !report.is_failure(i))
                .count(),
            feasible: pop.iter().filter(|i| i.feasible()).count(),
            acceptable: pop.iter().filter(|i| report.acceptable(i)).count(),
            hypervolume: front_hypervolume(self.problem().as_ref(), pop),
            ranked: report.ranked(pop),
            tracked: report.tracked_value(pop),
            engine: self,
        }
    }
}
