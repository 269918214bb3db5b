//! The paper's optimisation as a [`Problem`]: the four variables of Table 2 around a base design,
//! objectives 1/v̄ and P̄, and separation as a constraint (or, as in the paper, a third objective).
//!
//! A design that moves backward or not at all is infeasible (its violation grows with how far it
//! moves backward), so `1/v̄` never rewards it; its first objective is a large sentinel.

use super::{Individual, Outcome, Problem};
use crate::dynamics::CancelFlag;
use crate::metrics::{evaluate, evaluate_cancellable};
use crate::model::Design;
use std::f64::consts::PI;

/// How separation enters the optimisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Formulation {
    /// Objectives 1/v̄ and P̄; N_min > 0 is a constraint (the default).
    Constrained,
    /// The paper's setup: objectives 1/v̄, P̄ and the separation penalty max(0, −N_min).
    PaperThreeObjectives,
}

/// The microrobot design problem.
pub struct Microrobot {
    base: Design,
    formulation: Formulation,
    cancel: Option<CancelFlag>,
}

/// The variables and their bounds (paper's Table 2), by preset key.
pub const VARIABLES: [(&str, f64, f64); 4] = [
    ("horizontal_mass", 0.010, 0.100),
    ("vertical_mass", 0.002, 0.020),
    ("frequency", 5000.0, 20000.0),
    ("phase", 0.0, PI),
];

/// 1/v̄ given to designs that do not move forward (s/m).
pub const NOT_MOVING: f64 = 1e12;
/// Velocity of the hypervolume reference point: 0.01 mm/s.
const REFERENCE_VELOCITY: f64 = 1e-5;
/// Power of the hypervolume reference point: 1 mW.
const REFERENCE_POWER: f64 = 1e-3;
/// Separation penalty of the reference point (N).
const REFERENCE_PENALTY: f64 = 1.0;
/// Velocity scale of the backward-motion violation (m/s).
const VELOCITY_SCALE: f64 = 1e-4;

/// Indices into [`Outcome::extra`].
pub mod extra {
    /// v̄ (m/s).
    pub const MEAN_VELOCITY: usize = 0;
    /// P̄ (W).
    pub const MEAN_POWER: usize = 1;
    /// N_min (N).
    pub const MIN_NORMAL_FORCE: usize = 2;
}

impl Microrobot {
    /// The problem around `base` (masses, actuators, friction and the measurement settings).
    pub fn new(base: Design, formulation: Formulation) -> Self {
        Microrobot {
            base,
            formulation,
            cancel: None,
        }
    }

    /// Stops each evaluation soon after `flag` is set; it then counts as a degenerate run. The
    /// explorer cancels the run it replaces or quits, even inside a slow evaluation.
    pub fn with_cancel(mut self, flag: CancelFlag) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// The full design of a variable vector.
    pub fn design(&self, x: &[f64]) -> Design {
        let mut d = self.base;
        for ((key, _, _), &v) in VARIABLES.iter().zip(x) {
            d.set(key, v).expect("bounds lie inside the allowed ranges");
        }
        d
    }

    /// The base design.
    pub fn base(&self) -> &Design {
        &self.base
    }
}

impl Problem for Microrobot {
    fn name(&self) -> &str {
        "microrobot"
    }

    fn bounds(&self) -> Vec<(f64, f64)> {
        VARIABLES.iter().map(|&(_, lo, hi)| (lo, hi)).collect()
    }

    fn variable_names(&self) -> Vec<String> {
        VARIABLES.iter().map(|(k, _, _)| k.to_string()).collect()
    }

    fn objective_names(&self) -> Vec<String> {
        let mut names = vec!["inverse_velocity".to_string(), "friction_power".to_string()];
        if self.formulation == Formulation::PaperThreeObjectives {
            names.push("separation_penalty".into());
        }
        names
    }

    fn extra_names(&self) -> Vec<String> {
        ["mean_velocity", "mean_power", "min_normal_force"]
            .map(String::from)
            .to_vec()
    }

    fn evaluate(&self, x: &[f64]) -> Outcome {
        let design = self.design(x);
        let result = match &self.cancel {
            Some(flag) => evaluate_cancellable(&design, flag),
            None => evaluate(&design),
        };
        let Ok(e) = result else {
            // A degenerate run: infeasible beyond any real design.
            return Outcome {
                objectives: vec![NOT_MOVING; self.objective_names().len()],
                violation: 1e6,
                extra: vec![f64::NAN; 3],
            };
        };
        let v = e.mean_velocity;
        let weight = (design.robot.main_mass + design.robot.vertical_mass) * design.robot.gravity;
        let backward = if v > 0.0 {
            0.0
        } else {
            (1e-9 - v) / VELOCITY_SCALE
        };
        let separation = (-e.min_normal_force).max(0.0);
        let below_margin = (self.base.optimizer.normal_force_margin - e.min_normal_force).max(0.0);
        let mut objectives = vec![if v > 0.0 { 1.0 / v } else { NOT_MOVING }, e.mean_power];
        let violation = match self.formulation {
            Formulation::Constrained => backward + below_margin.max(separation) / weight,
            Formulation::PaperThreeObjectives => {
                objectives.push(separation);
                backward
            }
        };
        Outcome {
            objectives,
            violation,
            extra: vec![v, e.mean_power, e.min_normal_force],
        }
    }

    fn normalize(&self, f: &[f64]) -> Vec<f64> {
        let mut out = vec![f[0] * REFERENCE_VELOCITY, f[1] / REFERENCE_POWER];
        if f.len() > 2 {
            out.push(f[2] / REFERENCE_PENALTY);
        }
        out
    }

    /// (1, 1[, 1]) in units of 1/(0.01 mm/s), 1 mW and 1 N.
    fn reference_point(&self) -> Vec<f64> {
        vec![1.0; self.objective_names().len()]
    }

    fn default_mutation_rate(&self) -> f64 {
        self.base.optimizer.mutation_rate
    }
}

/// Whether a member is acceptable: constraints met (so its N_min keeps the margin, when one is
/// set) and no separation.
pub fn acceptable(ind: &Individual) -> bool {
    ind.feasible() && ind.outcome.extra[extra::MIN_NORMAL_FORCE] > 0.0
}

/// v̄/P̄ (m/J) of a member that moves forward.
pub fn ratio(ind: &Individual) -> Option<f64> {
    let (v, p) = (
        ind.outcome.extra[extra::MEAN_VELOCITY],
        ind.outcome.extra[extra::MEAN_POWER],
    );
    (v > 0.0 && p > 0.0).then(|| v / p)
}

/// Acceptable first-front members, largest v̄/P̄ first (the paper's Section 4.1 choice first).
pub fn ranked_by_ratio(population: &[Individual]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..population.len())
        .filter(|&i| {
            population[i].rank == 0 && acceptable(&population[i]) && ratio(&population[i]).is_some()
        })
        .collect();
    idx.sort_by(|&a, &b| {
        ratio(&population[b])
            .unwrap()
            .total_cmp(&ratio(&population[a]).unwrap())
            .then(a.cmp(&b))
    });
    idx
}
