//! stickslip: design, simulate and optimise the piezo-actuated 2DOF stick-slip microrobot of
//! Saadabad, Moradi and Vossoughi (Mechanism and Machine Theory, 2019).
//!
//! - [`model`]: parameters, presets and validation;
//! - [`dynamics`]: the exact piecewise-linear integrator with friction events;
//! - [`metrics`]: v̄, P̄, N_min and the energy balance over a steady window.
#![warn(missing_docs)]

pub mod app;
pub mod cli;
pub mod dynamics;
pub mod metrics;
pub mod model;
pub mod optimize;
pub mod plan;
pub mod report;
pub mod sweep;
pub mod trace;
pub mod tui;

pub use metrics::{evaluate, Evaluation};
pub use model::Design;
