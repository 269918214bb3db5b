//! The sweep panel (`w` on a Design field): v̄, P̄ and N_min along the field's whole range around
//! the design on screen (the paper's Figs. 13–18 for any design), computed on its own thread and
//! streamed point by point. Enter sets the field to the selected point.

use super::fields::{value_of, Field, Stepping};
use stickslip_engine::model::Design;

/// Points per sweep.
pub const SWEEP_POINTS: usize = 41;

/// One evaluated point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepPoint {
    /// v̄ (m/s).
    pub velocity: f64,
    /// P̄ (W).
    pub power: f64,
    /// N_min (N).
    pub min_normal_force: f64,
    /// The steady state separates.
    pub separated: bool,
}

/// A sweep as the panel shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The field swept.
    pub field: Field,
    /// The design it sweeps around (its own value of the field aside), the field set to its
    /// value in force (an unset rise to 0.5) so that a step of it stays on the sweep.
    pub base: Design,
    /// Tag of this sweep: results of an older one are dropped.
    pub version: u64,
    /// The field's values (SI), ascending.
    pub values: Vec<f64>,
    /// Results as they come; `Err` for a design whose evaluation failed.
    pub results: Vec<Option<Result<SweepPoint, String>>>,
    /// The selected point (Enter sets the field to it).
    pub selected: usize,
}

/// The values a sweep visits: the key's whole range, geometric for fields that step by a
/// factor (masses, frequency), even for those that step by an amount (phase, μ). An open lower
/// bound is approached, not reached.
pub fn sweep_values(field: &Field) -> Vec<f64> {
    let s = field.spec();
    let n = SWEEP_POINTS;
    let t = |i: usize| i as f64 / (n - 1) as f64;
    let lo = if s.min_inclusive {
        s.min
    } else {
        s.min + (s.max - s.min) * 1e-3
    };
    (0..n)
        .map(|i| match field.stepping {
            Stepping::Relative { .. } if lo > 0.0 => lo * (s.max / lo).powf(t(i)),
            _ => lo + (s.max - lo) * t(i),
        })
        .map(|v| v.clamp(lo, s.max))
        .collect()
}

impl Sweep {
    /// A new sweep of `field` around `base`.
    pub fn new(field: Field, base: Design, version: u64) -> Self {
        let values = sweep_values(&field);
        let current = value_of(&base, field.key).unwrap_or(values[0]);
        let selected = nearest(&values, current);
        let mut base = base;
        if base.get(field.key).is_none() {
            // In range: the value in force of a key of the table.
            base.set(field.key, current).ok();
        }
        Sweep {
            field,
            base,
            version,
            results: vec![None; values.len()],
            values,
            selected,
        }
    }

    /// Whether `design` lies on this sweep: equal to its base in every key but the field's.
    pub fn covers(&self, design: &Design) -> bool {
        let key = self.field.key;
        let mut d = *design;
        match self.base.get(key) {
            Some(v) => d.set(key, v).is_ok() && d == self.base,
            None => false,
        }
    }
}

/// The index of the value nearest `x`.
pub fn nearest(values: &[f64], x: f64) -> usize {
    (0..values.len())
        .min_by(|&a, &b| (values[a] - x).abs().total_cmp(&(values[b] - x).abs()))
        .unwrap_or(0)
}
