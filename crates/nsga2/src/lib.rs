//! A generic, incremental, deterministic NSGA-II (Deb et al. 2002), in the parts argmin
//! separates:
//!
//! - [`problem`]: the [`Problem`] (bounds, objectives, a constraint violation; the engine knows
//!   nothing of the physics) and the [`Report`] it offers for showing its members;
//! - [`nsga2`]: the solver, [`Nsga2`], whose [`Nsga2::step`] advances one generation;
//! - [`run`]: [`Nsga2::run`] with a stop rule ([`Until`]) and [`Observer`]s of one [`Snapshot`]
//!   per generation;
//! - [`checkpoint`]: the state to resume from bit for bit ([`Checkpoint`]);
//! - `json_floats`: infinities and NaN in JSON.
//!
//! All randomness comes from one seeded ChaCha8 stream used on the calling thread; evaluations
//! run in parallel on rayon and are collected in order, so results are bit-identical whatever
//! the thread count.

pub mod checkpoint;
pub mod hypervolume;
mod json_floats;
pub mod nsga2;
pub mod operators;
pub mod problem;
pub mod problems;
pub mod run;
pub mod sorting;

pub use checkpoint::{Checkpoint, ResumeError};
pub use nsga2::{front_hypervolume, Individual, Nsga2, Settings, SettingsError};
pub use problem::{Outcome, Plain, Problem, Report, Tracked};
pub use run::{EvaluatorFailed, Observer, ObserverError, RunError, Snapshot, Stopped, Until};
