//! Calibration to measured data (`stickslip fit`): the model parameters (μ, b, kV, k, ...)
//! that explain measured v̄ (and P̄, N_min) by weighted least squares within bounds, with
//! standard errors, correlations and identifiability warnings. docs/fit.md explains the method.
//!
//! - [`data`]: the CSV, its columns and units, checked row by row;
//! - [`solve`]: starts over the bounds and bounded Levenberg–Marquardt;
//! - [`stats`]: χ², standard errors, correlations, warnings;
//! - [`output`]: `fitted.toml`, `residuals.csv` and the figure's curves; [`svg`] draws it.

pub mod data;
pub mod output;
pub mod solve;
pub mod stats;
pub mod svg;

use crate::model::Design;
pub use data::Dataset;
pub use solve::{Free, Settings, Solution};
pub use stats::Statistics;

/// A finished fit.
#[derive(Clone, Debug)]
pub struct Fit {
    /// Where the search ended.
    pub solution: Solution,
    /// How well it is determined.
    pub statistics: Statistics,
}

/// Fits the free parameters of `base` to `data`; `progress` is told of evaluations as they
/// finish. An error means no start could be evaluated or refined (a runtime failure).
pub fn fit(
    base: &Design,
    data: &Dataset,
    free: &[Free],
    settings: &Settings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Fit, String> {
    let problem = solve::Problem::new(*base, data, free.to_vec(), progress);
    let solution = problem.solve(settings)?;
    let mut statistics = stats::statistics(data, free, &solution);
    statistics
        .warnings
        .extend(separation_warning(base, data, free, &solution.values));
    Ok(Fit {
        solution,
        statistics,
    })
}

/// `base` with the fitted values.
pub fn fitted_design(base: &Design, free: &[Free], values: &[f64]) -> Design {
    let mut d = *base;
    for (f, &v) in free.iter().zip(values) {
        let _ = f.spec.set(&mut d, v);
    }
    d
}

/// A warning naming the rows where the fitted model lifts the body off (N_min ≤ 0): there the
/// model's `y = 0` no longer holds, so its figures, and a fit to them, are not to be trusted.
fn separation_warning(
    base: &Design,
    data: &Dataset,
    free: &[Free],
    values: &[f64],
) -> Option<String> {
    use rayon::prelude::*;
    let rows: Vec<String> = (0..data.rows.len())
        .into_par_iter()
        .map(|i| {
            let d = fitted_design(&data.design(base, i), free, values);
            crate::metrics::evaluate(&d)
                .is_ok_and(|e| e.separated)
                .then(|| (i + 1).to_string())
        })
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect();
    (!rows.is_empty()).then(|| {
        format!(
            "the fitted model lifts the body off (N_min <= 0) at row {}: its figures there lie outside the model's validity",
            rows.join(", ")
        )
    })
}
