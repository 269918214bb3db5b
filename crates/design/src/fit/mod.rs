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

pub use data::Dataset;
pub use solve::{Free, Settings, Solution};
pub use stats::Statistics;
use stickslip_engine::model::text::cut;
use stickslip_engine::model::{spec, spec_or_error, Design};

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
    let problem = solve::Problem::new(*base, data, free.to_vec(), settings, progress);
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
            stickslip_engine::metrics::evaluate(&d)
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

/// The free keys with their bounds, checked: known, fittable, not a data column, bounds within
/// the key's range.
pub fn free_parameters(
    keys: &[String],
    bounds: &[String],
    data: &Dataset,
) -> Result<Vec<Free>, String> {
    let mut free: Vec<Free> = Vec::new();
    for key in keys {
        let bad = |m: String| format!("--free {}: {m}", cut(key));
        let p = spec_or_error(key.trim()).map_err(|e| bad(e.to_string()))?;
        data::fittable(p).map_err(bad)?;
        if data.inputs.contains(&p) {
            return Err(bad(format!(
                "`{}` is a column of the data, set per row",
                p.key
            )));
        }
        if free.iter().any(|f| f.spec == p) {
            return Err(bad(format!("`{}` is given twice", p.key)));
        }
        free.push(Free::over_range(p));
    }
    for b in bounds {
        apply_bounds(b, &mut free).map_err(|m| format!("--bounds {}: {m}", cut(b)))?;
    }
    Ok(free)
}

/// Applies `KEY=LO..HI` to its free parameter.
fn apply_bounds(text: &str, free: &mut [Free]) -> Result<(), String> {
    let (key, range) = text.split_once('=').ok_or("expected KEY=LO..HI")?;
    let (lo, hi) = range.split_once("..").ok_or("expected KEY=LO..HI")?;
    let f = free
        .iter_mut()
        .find(|f| spec(key.trim()) == Some(f.spec))
        .ok_or_else(|| format!("`{}` is not a free parameter (--free)", cut(key.trim())))?;
    let (lo, hi) = (f.spec.parse(lo)?, f.spec.parse(hi)?);
    f.spec
        .check(lo)
        .and(f.spec.check(hi))
        .map_err(|e| format!("`{}` {e}", f.spec.key))?;
    if lo >= hi {
        return Err("the lower bound must be below the upper".into());
    }
    (f.lo, f.hi) = (lo, hi);
    Ok(())
}

/// Refuses data too few for the free parameters.
pub fn check_counts(data: &Dataset, free: &[Free]) -> Result<(), String> {
    let (rows, p) = (data.rows.len(), free.len());
    if rows < p {
        return Err(format!(
            "{}: {rows} rows cannot determine {p} free parameters; give at least {p}",
            data.source_name
        ));
    }
    if rows * data.measured.len() <= p && !data.has_sd() {
        return Err(format!(
            "{}: without `{}` columns the scatter is estimated from the residuals, which needs \
             more measured values than free parameters ({p})",
            data.source_name,
            data::SD_SUFFIX
        ));
    }
    Ok(())
}
