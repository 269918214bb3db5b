//! stickslip: design, simulate and optimise the piezo-actuated 2DOF stick-slip microrobot of
//! Saadabad, Moradi and Vossoughi (Mechanism and Machine Theory, 2019).
//!
//! - [`model`]: parameters, presets and validation;
//! - [`files`]: atomic writes and bounded reads;
//! - [`dynamics`]: the exact piecewise-linear integrator with friction events;
//! - [`metrics`]: v̄, P̄, N_min and the energy balance over a steady window.
//!
//! ```
//! // Simulate the paper's Table 4 design and read its figures of merit.
//! let design = stickslip::Design::table4();
//! let e = stickslip::evaluate(&design).unwrap();
//! assert!((e.mean_velocity * 1e3 - 0.0776).abs() < 0.001); // mm/s
//! assert!(!e.separated);
//! ```
#![warn(missing_docs)]

#[cfg(feature = "cli")]
pub mod app;
#[cfg(feature = "cli")]
pub mod cli;
pub mod dynamics;
pub mod figures;
pub mod files;
pub mod fit;
pub mod fixtures;
pub mod metrics;
pub mod model;
pub mod optimize;
pub mod plan;
pub mod report;
pub mod robust;
pub mod study;
pub mod sweep;
pub mod trace;
#[cfg(feature = "cli")]
pub mod tui;

pub use metrics::{evaluate, Evaluation};
pub use model::Design;
