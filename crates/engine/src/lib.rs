//! The stickslip engine: the 2DOF piezo-actuated stick-slip microrobot of Saadabad, Moradi and
//! Vossoughi (Mechanism and Machine Theory, 2019), simulated exactly, and its figures of merit.
//!
//! - [`model`]: parameters (the one table of keys, units and ranges), presets and validation;
//! - [`files`]: atomic writes and bounded reads;
//! - [`dynamics`]: the exact piecewise-linear integrator with friction events;
//! - [`settle`]: settling to the periodic steady state (Newton's and Anderson's steps);
//! - [`metrics`]: v̄, P̄, N_min and the energy balance over a steady window;
//! - [`figures`]: the table of figures every file and screen names;
//! - [`trace`]: time series of a run, for plots and files.
//!
//! It knows nothing of optimisation, studies or terminals: the crates above it do.
//!
//! ```
//! // Simulate the paper's Table 4 design and read its figures of merit.
//! let design = stickslip_engine::Design::table4();
//! let e = stickslip_engine::evaluate(&design).unwrap();
//! assert!((e.mean_velocity * 1e3 - 0.0776).abs() < 0.001); // mm/s
//! assert!(!e.separated);
//! ```
#![warn(missing_docs)]

pub mod dynamics;
pub mod electrical;
pub mod figures;
pub mod files;
#[cfg(any(test, feature = "fixtures"))]
pub mod fixtures;
pub mod metrics;
pub mod model;
pub mod settle;
pub mod trace;

pub use metrics::{evaluate, Evaluation};
pub use model::Design;
