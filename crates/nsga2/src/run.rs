//! The executor, the way argmin separates the solver from its observers: [`Nsga2::run`] is the
//! one loop that steps an engine, until a stop rule ([`Until`]) says so, handing every observer
//! one [`Snapshot`] per generation. The command line's history, progress and checkpoints, the
//! explorer's view and Python's callback are all observers of the same snapshot, and stopping
//! is part of the rule: a flag looked at between generations ([`Until::or_flag`]), or one that
//! also abandons a generation half evaluated ([`Until::or_cancel`]), leaving the engine as it
//! was before it.
//!
//! A caller that steps between its own messages runs one generation at a time:
//!
//! ```
//! use std::sync::{atomic::AtomicBool, Arc};
//! use stickslip_nsga2::{problems, Nsga2, Settings, Snapshot, Stopped, Until};
//! let settings = Settings { population: 20, mutation_rate: 0.1, crossover_rate: 0.9,
//!     crossover_eta: 20.0, mutation_eta: 20.0, seed: 1 };
//! let mut engine = Nsga2::new(Arc::new(problems::by_name("zdt1").unwrap()), settings);
//! let cancel = AtomicBool::new(false);
//! let mut shown = Vec::new();
//! let mut show = |s: &Snapshot| -> Result<(), stickslip_nsga2::ObserverError> {
//!     shown.push(s.generation);
//!     Ok(())
//! };
//! let until = Until::one_more(&engine).or_cancel(&cancel);
//! assert_eq!(engine.run(until, &mut [&mut show]).unwrap(), Stopped::Reached);
//! assert_eq!(shown, [1]);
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

/// Why an observer ended a run: any error (a file that could not be written, a closed channel,
/// an interrupt in the caller's language).
pub type ObserverError = Box<dyn std::error::Error + Send + Sync>;

/// Sees each generation's [`Snapshot`]; an error ends the run and is returned by [`Nsga2::run`].
pub trait Observer {
    /// Called once after each generation.
    fn observe(&mut self, snapshot: &Snapshot) -> Result<(), ObserverError>;
}

impl<F: FnMut(&Snapshot) -> Result<(), ObserverError>> Observer for F {
    fn observe(&mut self, snapshot: &Snapshot) -> Result<(), ObserverError> {
        self(snapshot)
    }
}

/// When [`Nsga2::run`] stops: at a generation, or earlier when a flag (Ctrl-C, a replaced run)
/// is set.
#[derive(Clone, Copy, Debug)]
pub struct Until<'a> {
    generation: u64,
    flag: Option<&'a AtomicBool>,
    cancel: Option<&'a AtomicBool>,
}

impl<'a> Until<'a> {
    /// Until `generation` generations are complete.
    pub fn generation(generation: u64) -> Self {
        Until {
            generation,
            flag: None,
            cancel: None,
        }
    }

    /// One generation more than `engine` has: the explorer steps between its messages.
    pub fn one_more(engine: &Nsga2) -> Self {
        Until::generation(engine.generation().saturating_add(1))
    }

    /// Also stop, between generations, once `flag` is set: the generation under way ends first
    /// (the command line's first Ctrl-C, which saves a checkpoint of it).
    pub fn or_flag(self, flag: &'a AtomicBool) -> Self {
        Until {
            flag: Some(flag),
            ..self
        }
    }

    /// Also stop once `flag` is set, inside a generation too: its evaluation goes in chunks of
    /// a few per thread, the flag is looked at between them, and a generation cut short is
    /// abandoned, the engine left as it was before it (random state included). The chunks do
    /// not change results: every candidate is bred before any is evaluated.
    pub fn or_cancel(self, flag: &'a AtomicBool) -> Self {
        Until {
            cancel: Some(flag),
            ..self
        }
    }

    fn flagged(&self) -> bool {
        let set = |f: Option<&AtomicBool>| f.is_some_and(|f| f.load(Ordering::SeqCst));
        set(self.flag) || set(self.cancel)
    }

    /// The look at the cancel flag between chunks, if there is one.
    fn cancel(&self) -> Option<impl Fn() -> bool + 'a> {
        (self.cancel).map(|f| move || f.load(Ordering::SeqCst))
    }
}

/// The evaluation of a generation failed as a whole ([`crate::Problem::try_evaluate_batch`]):
/// the run stopped after the last generation it completed.
#[derive(Debug, thiserror::Error)]
#[error("evaluation failed: {0}")]
pub struct EvaluatorFailed(pub String);

/// Why [`Nsga2::run`] ended before its rule said stop.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The problem's evaluation failed as a whole.
    #[error(transparent)]
    Evaluation(#[from] EvaluatorFailed),
    /// An observer failed.
    #[error(transparent)]
    Observer(ObserverError),
}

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
    /// This is the one loop that steps an engine: every front end drives it.
    pub fn run(
        &mut self,
        until: Until,
        observers: &mut [&mut dyn Observer],
    ) -> Result<Stopped, RunError> {
        let cancel = until.cancel();
        loop {
            if self.generation() >= until.generation {
                return Ok(Stopped::Reached);
            }
            if until.flagged() {
                return Ok(Stopped::Interrupted);
            }
            let stepped = match &cancel {
                Some(cancel) => self.try_step_unless(cancel),
                None => self.try_step().map(|()| true),
            };
            if !stepped? {
                return Ok(Stopped::Interrupted);
            }
            if observers.is_empty() {
                continue; // a snapshot's hypervolume and ranking cost time nobody asked for
            }
            let snapshot = self.snapshot();
            for observer in observers.iter_mut() {
                observer.observe(&snapshot).map_err(RunError::Observer)?;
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
