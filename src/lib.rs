//! stickslip: design, simulate and optimise the piezo-actuated 2DOF stick-slip microrobot of
//! Saadabad, Moradi and Vossoughi (Mechanism and Machine Theory, 2019).
//!
//! This package is the command line ([`cli`]) on top of the workspace's crates, whose modules
//! it re-exports under one name:
//!
//! - the engine ([`stickslip_engine`]): [`model`], [`files`], [`dynamics`], [`settle`],
//!   [`metrics`], [`figures`], [`trace`];
//! - a generic NSGA-II ([`stickslip_nsga2`]), as [`optimize`];
//! - the design layer ([`stickslip_design`]): [`study`], [`robust`], [`sweep`], [`fit`],
//!   [`plan`], [`report`], [`results`], [`provenance`];
//! - the explorer ([`stickslip_explorer`]): [`app`], [`tui`].
//!
//! ```
//! // Simulate the paper's Table 4 design and read its figures of merit.
//! let design = stickslip::Design::table4();
//! let e = stickslip::evaluate(&design).unwrap();
//! assert!((e.mean_velocity * 1e3 - 0.0776).abs() < 0.001); // mm/s
//! assert!(!e.separated);
//! ```
#![warn(missing_docs)]

pub mod cli;

pub use stickslip_design::{fit, plan, provenance, report, results, robust, study, sweep};
pub use stickslip_engine::{dynamics, electrical, figures, files, metrics, model, settle, trace};
pub use stickslip_engine::{evaluate, Design, Evaluation};
pub use stickslip_explorer::{app, tui};
pub use stickslip_nsga2 as optimize;
