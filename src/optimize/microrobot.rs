//! The paper's optimisation as a [`Problem`]: the four variables of Table 2 around a base design,
//! objectives 1/v̄ and P̄, and separation as a constraint (or, as in the paper, a third objective).
//!
//! A design that moves backward or not at all is infeasible (its violation grows with how far it
//! moves backward), so `1/v̄` never rewards it; its first objective is a large sentinel.

use super::{Individual, Outcome, Problem};
use crate::dynamics::CancelFlag;
use crate::metrics::{evaluate, evaluate_cancellable, Evaluation};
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
/// Violation of a failed evaluation: beyond any real design's (a backward design's violation is
/// its speed in units of 0.1 mm/s).
const FAILED_VIOLATION: f64 = 1e6;
/// Velocity of the hypervolume reference point: 0.01 mm/s.
const REFERENCE_VELOCITY: f64 = 1e-5;
/// Power of the hypervolume reference point: 1 mW.
const REFERENCE_POWER: f64 = 1e-3;
/// Separation penalty of the reference point (N).
const REFERENCE_PENALTY: f64 = 1.0;
/// Velocity scale of the backward-motion violation (m/s).
const VELOCITY_SCALE: f64 = 1e-4;

/// Whether a member stands for a failed evaluation ([`Microrobot::failed`]): its objectives
/// are sentinels and its figures NaN, so files show it without numbers.
pub fn is_failure(ind: &Individual) -> bool {
    ind.outcome.violation >= FAILED_VIOLATION
}

/// Indices into [`Outcome::extra`].
pub mod extra {
    /// v̄ (m/s).
    pub const MEAN_VELOCITY: usize = 0;
    /// P̄ (W).
    pub const MEAN_POWER: usize = 1;
    /// N_min (N).
    pub const MIN_NORMAL_FORCE: usize = 2;
    /// Mean power the stacks deliver (W).
    pub const INPUT_POWER: usize = 3;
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

    /// The full design of a variable vector; an error names a variable outside its preset range
    /// (the optimizer keeps to [`VARIABLES`], which lie inside, but a vector may come from a file).
    pub fn design(&self, x: &[f64]) -> Result<Design, String> {
        let mut d = self.base;
        for ((key, _, _), &v) in VARIABLES.iter().zip(x) {
            d.set(key, v)?;
        }
        Ok(d)
    }

    /// The outcome of a failed evaluation: infeasible beyond any real design, objectives a
    /// finite sentinel, extras NaN (so it is never acceptable and has no ratio).
    pub fn failed(&self) -> Outcome {
        Outcome {
            objectives: vec![NOT_MOVING; self.objective_names().len()],
            violation: FAILED_VIOLATION,
            extra: vec![f64::NAN; 4],
        }
    }

    /// Maps an evaluation to objectives and violation. Every error, an unsettled run and a
    /// non-finite figure are failures: a number from such a run is not a measurement.
    fn outcome<E>(&self, design: &Design, result: Result<Evaluation, E>) -> Outcome {
        let e = match result {
            Ok(e) if e.settled && figures_finite(&e) => e,
            _ => return self.failed(),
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
        // The cap keeps 1/v̄ finite for a v̄ so small it is standing still anyway.
        let inverse = if v > 0.0 {
            (1.0 / v).min(NOT_MOVING)
        } else {
            NOT_MOVING
        };
        let mut objectives = vec![inverse, e.mean_power];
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
            extra: vec![v, e.mean_power, e.min_normal_force, e.input_power],
        }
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
        [
            "mean_velocity",
            "mean_power",
            "min_normal_force",
            "input_power",
        ]
        .map(String::from)
        .to_vec()
    }

    fn evaluate(&self, x: &[f64]) -> Outcome {
        let Ok(design) = self.design(x) else {
            return self.failed();
        };
        let result = match &self.cancel {
            Some(flag) => evaluate_cancellable(&design, flag),
            None => evaluate(&design),
        };
        self.outcome(&design, result)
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

/// Whether the figures the objectives are made of are numbers.
fn figures_finite(e: &Evaluation) -> bool {
    [e.mean_velocity, e.mean_power, e.min_normal_force]
        .iter()
        .all(|v| v.is_finite())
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::{Nsga2, Settings};
    use std::sync::Arc;

    const TABLE4: [f64; 4] = [0.0147, 0.0036, 9306.0, 0.35 * PI];

    /// A base whose runs cannot settle: one period allowed, a tolerance no run meets.
    fn unsettled_base() -> Design {
        let mut base = Design::table4();
        base.simulation.min_settle_periods = 1.0;
        base.simulation.max_settle_periods = 1.0;
        base.simulation.settle_tolerance = 1e-12;
        base
    }

    /// Whether an outcome is the failure mark (NaN extras compare unequal, so field by field).
    fn is_failed(p: &Microrobot, o: &Outcome) -> bool {
        let f = p.failed();
        o.objectives == f.objectives
            && o.violation == f.violation
            && o.extra.len() == f.extra.len()
            && o.extra.iter().all(|v| v.is_nan())
    }

    fn assert_failed(p: &Microrobot, o: &Outcome) {
        assert!(is_failed(p, o), "{o:?}");
        let ind = Individual::unranked(TABLE4.to_vec(), o.clone());
        assert!(!ind.feasible() && !acceptable(&ind) && ratio(&ind).is_none());
        assert!(
            ranked_by_ratio(&[ind]).is_empty(),
            "a failed member is selected"
        );
    }

    #[test]
    fn every_error_is_an_infeasible_outcome() {
        for formulation in [Formulation::Constrained, Formulation::PaperThreeObjectives] {
            let p = Microrobot::new(Design::table4(), formulation);
            let design = p.design(&TABLE4).unwrap();
            let err: Result<Evaluation, &str> = Err("any failure of the engine");
            assert_failed(&p, &p.outcome(&design, err));
            assert!(
                p.failed().violation > p.evaluate(&[0.0147, 0.0036, 9306.0, 0.95 * PI]).violation
            );
        }
    }

    #[test]
    fn the_variables_bounds_lie_inside_the_preset_ranges() {
        for (key, lo, hi) in VARIABLES {
            let spec = crate::model::spec(key).unwrap();
            assert!(spec.check(lo).is_ok() && spec.check(hi).is_ok(), "{key}");
        }
    }

    #[test]
    fn an_unsettled_run_is_infeasible() {
        let p = Microrobot::new(unsettled_base(), Formulation::Constrained);
        let design = p.design(&TABLE4).unwrap();
        assert!(matches!(
            evaluate(&design),
            Err(crate::metrics::EvalError::Unsettled { .. })
        ));
        assert_failed(&p, &p.evaluate(&TABLE4));
    }

    #[test]
    fn a_gene_outside_the_preset_range_is_infeasible_not_a_panic() {
        let p = Microrobot::new(Design::table4(), Formulation::Constrained);
        for bad in [-1.0, f64::NAN] {
            let x = [bad, 0.0036, 9306.0, 1.0];
            assert!(p.design(&x).is_err());
            assert_failed(&p, &p.evaluate(&x));
        }
    }

    #[test]
    fn failed_evaluations_never_reach_the_front_or_the_selection() {
        let p = Arc::new(Microrobot::new(unsettled_base(), Formulation::Constrained));
        let settings = Settings {
            population: 8,
            mutation_rate: 0.25,
            crossover_rate: 0.9,
            crossover_eta: 20.0,
            mutation_eta: 20.0,
            seed: 1,
        };
        let mut engine = Nsga2::new(p.clone(), settings);
        engine.step();
        let snap = engine.snapshot();
        assert!(snap.population.iter().all(|i| is_failed(&p, &i.outcome)));
        assert_eq!((snap.feasible, snap.hypervolume), (0, 0.0));
        assert!(ranked_by_ratio(&snap.population).is_empty());
    }
}
