//! The paper's sweeps (Sections 5 and 6): vary one or two keys around a fixed design and
//! evaluate every point in parallel, in order. Results are deterministic whatever the thread
//! count, since each point is an independent simulation.

use crate::metrics::{evaluate, Evaluation};
use crate::model::{spec, Design};
use rayon::prelude::*;

/// One swept axis: a preset key and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Preset key.
    pub key: String,
    /// Values in SI units.
    pub values: Vec<f64>,
}

impl Axis {
    /// `steps` evenly spaced values from `from` to `to` inclusive, checked against the key.
    pub fn linear(key: &str, from: f64, to: f64, steps: usize) -> Result<Self, String> {
        let s = spec(key).ok_or_else(|| crate::model::unknown_key_message(key))?;
        if !(from.is_finite() && to.is_finite()) {
            return Err(format!("the range of `{key}` must be finite"));
        }
        if from >= to {
            return Err(format!(
                "the range of `{key}` is empty: --from {from} must be below --to {to}"
            ));
        }
        if steps < 2 {
            return Err(format!("--steps {steps}: a sweep needs at least 2 steps"));
        }
        if steps > 100_000 {
            return Err(format!("--steps {steps}: at most 100000"));
        }
        let values: Vec<f64> = (0..steps)
            .map(|i| from + (to - from) * i as f64 / (steps - 1) as f64)
            .collect();
        for v in [from, to] {
            s.check(v).map_err(|e| format!("`{key}` {e}"))?;
        }
        Ok(Axis {
            key: s.key.to_string(),
            values,
        })
    }

    /// Given values, checked against the key.
    pub fn list(key: &str, values: Vec<f64>) -> Result<Self, String> {
        let s = spec(key).ok_or_else(|| crate::model::unknown_key_message(key))?;
        if values.is_empty() {
            return Err(format!("no values given for `{key}`"));
        }
        for &v in &values {
            s.check(v).map_err(|e| format!("`{key}` {e}"))?;
        }
        Ok(Axis {
            key: s.key.to_string(),
            values,
        })
    }
}

/// One evaluated point: the swept values (in axis order) and the figures.
#[derive(Clone, Debug)]
pub struct Point {
    /// The values of the axes at this point.
    pub values: Vec<f64>,
    /// What the simulation gave, or why it failed.
    pub result: Result<Evaluation, String>,
}

/// Evaluates the grid of `axes` (the last axis varies fastest) around `base`; `progress` is
/// called once per finished point, from any thread.
pub fn run(base: &Design, axes: &[Axis], progress: &(dyn Fn() + Sync)) -> Vec<Point> {
    let mut grid: Vec<Vec<f64>> = vec![Vec::new()];
    for axis in axes {
        grid = grid
            .into_iter()
            .flat_map(|prefix| {
                axis.values.iter().map(move |&v| {
                    let mut p = prefix.clone();
                    p.push(v);
                    p
                })
            })
            .collect();
    }
    grid.into_par_iter()
        .map(|values| {
            let mut d = *base;
            let set: Result<(), String> = axes
                .iter()
                .zip(&values)
                .try_for_each(|(axis, &v)| d.set(&axis.key, v));
            let result = set.and_then(|()| evaluate(&d).map_err(|e| e.to_string()));
            progress();
            Point { values, result }
        })
        .collect()
}

/// The sweep as CSV: the swept keys, then `mean_velocity`, `mean_power`, `min_normal_force`,
/// `separated` (SI units), and `error`: empty for an evaluated point; for a failed one, why it
/// failed, with the figures left empty (never NaN).
pub fn to_csv(axes: &[Axis], points: &[Point]) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
    header.extend(
        [
            "mean_velocity",
            "mean_power",
            "min_normal_force",
            "separated",
            "error",
        ]
        .map(String::from),
    );
    w.write_record(&header)?;
    for p in points {
        let mut row: Vec<String> = p.values.iter().map(|v| format!("{v:e}")).collect();
        match &p.result {
            Ok(e) => row.extend([
                format!("{:e}", e.mean_velocity),
                format!("{:e}", e.mean_power),
                format!("{:e}", e.min_normal_force),
                e.separated.to_string(),
                String::new(),
            ]),
            Err(why) => {
                row.extend(["", "", "", ""].map(String::from));
                row.push(why.clone());
            }
        }
        w.write_record(&row)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}
