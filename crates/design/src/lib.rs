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
#![warn(missing_docs)]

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
