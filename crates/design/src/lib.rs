//! Designing with the engine: studies (objectives, constraints, the microrobot as an NSGA-II
//! problem), robust design over an uncertainty, the paper's sweeps, calibration (`fit`), the
//! drive planner, and every file and plot a run writes.
//!
//! - [`study`]: what to optimise, and the microrobot as a [`stickslip_nsga2::Problem`];
//! - [`robust`]: the uncertainty and the statistics over its samples;
//! - [`sweep`]: sweeps of a key around a design;
//! - [`fit`]: model parameters fitted to measured velocities;
//! - [`plan`]: the least-power drive for a wanted velocity;
//! - [`report`]: the text, CSV and SVG every command writes;
//! - [`results`]: an optimisation's files (front.csv, history.csv, summary.json,
//!   selected.toml) and [`provenance`], the record of what made an output folder.
//!
//! Each module refuses with its own error type ([`study::StudyError`], [`sweep::SweepError`],
//! [`fit::FitError`], [`robust::SampleError`] and [`robust::RobustError`], [`plan::PlanError`]);
//! a `String` error takes any of them with `?`, as it takes the engine's.
#![warn(missing_docs)]

/// `impl From<E> for String` for each error type: the command line and Python report the
/// message, and `?` into a `String` error keeps working.
macro_rules! into_string {
    ($($error:ty),*) => {$(
        impl From<$error> for String {
            fn from(e: $error) -> String {
                e.to_string()
            }
        }
    )*};
}

pub mod fit;
#[cfg(any(test, feature = "fixtures"))]
pub mod fixtures;
pub mod plan;
pub mod provenance;
pub mod report;
pub mod results;
pub mod robust;
pub mod study;
pub mod sweep;
