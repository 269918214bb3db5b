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
use stickslip_engine::dynamics::CancelFlag;
use stickslip_engine::model::text::cut;
use stickslip_engine::model::{spec, spec_or_error, Design, KeyError, Section};

/// Why data, free parameters or a fit are refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FitError {
    /// A header that names nothing a fit reads.
    #[error(
        "unknown column `{}`: a column is a preset key (amplitude, phase, ...), one of {} or \
         its `{}`, optionally followed by `_UNIT` with `/` written `{}` \
         (amplitude_V, mean_velocity_mm_per_s)",
        cut(header),
        data::MEASURABLE.join(", "),
        data::SD_SUFFIX,
        data::PER
    )]
    UnknownColumn {
        /// The header as written.
        header: String,
    },
    /// The data refused; the message names where (line, row, column).
    #[error("{source_name}: {message}")]
    Data {
        /// The file the data came from.
        source_name: String,
        /// What is wrong, and where in it.
        message: String,
    },
    /// A key outside the robot and its drive.
    #[error("`{key}` is a [{section}] setting, not a property of the robot or its drive")]
    NotFittable {
        /// The key.
        key: &'static str,
        /// Its section.
        section: Section,
    },
    /// A key that counts whole things.
    #[error("`{key}` is a whole number, not a real value")]
    Whole {
        /// The key.
        key: &'static str,
    },
    /// An unknown key, a bound the key cannot parse or its range refuses.
    #[error(transparent)]
    Key(#[from] KeyError),
    /// A free key the data set per row.
    #[error("`{key}` is a column of the data, set per row")]
    DataColumn {
        /// The key.
        key: &'static str,
    },
    /// A free key given twice.
    #[error("`{key}` is given twice")]
    Twice {
        /// The key.
        key: &'static str,
    },
    /// A `--free` or `--bounds` refused, with the option's text.
    #[error("--{option} {}: {error}", cut(text))]
    Option {
        /// `free` or `bounds`.
        option: &'static str,
        /// What the option was given.
        text: String,
        /// Why it is refused.
        error: Box<FitError>,
    },
    /// Bounds not of the form `KEY=LO..HI`.
    #[error("expected KEY=LO..HI")]
    NotBounds,
    /// Bounds of a key that is not free.
    #[error("`{}` is not a free parameter (--free)", cut(key))]
    NotFree {
        /// The key as given.
        key: String,
    },
    /// Bounds whose lower is not below the upper.
    #[error("the lower bound must be below the upper")]
    BoundsOrder,
    /// Fewer rows than free parameters.
    #[error(
        "{source_name}: {rows} rows cannot determine {free} free parameters; give at least {free}"
    )]
    TooFewRows {
        /// The data's file.
        source_name: String,
        /// Its rows.
        rows: usize,
        /// Free parameters.
        free: usize,
    },
    /// No sds and too few values to estimate the scatter from the residuals.
    #[error(
        "{source_name}: without `{}` columns the scatter is estimated from the residuals, which needs \
         more measured values than free parameters ({free})",
        data::SD_SUFFIX
    )]
    TooFewValues {
        /// The data's file.
        source_name: String,
        /// Free parameters.
        free: usize,
    },
    /// An evaluation budget below one point and its Jacobian.
    #[error(
        "a budget of {budget} evaluations cannot pay for one point and its Jacobian ({least})"
    )]
    Budget {
        /// The budget.
        budget: u64,
        /// The least it must be.
        least: u64,
    },
    /// No start evaluated.
    #[error("every start failed to evaluate, e.g. {first}")]
    EveryStartFailed {
        /// Why the first failed.
        first: String,
    },
    /// The Jacobian cannot be taken: the model fails on both sides of a value.
    #[error("the model fails on both sides of {key} = {value}: {why}")]
    BothSides {
        /// The free key.
        key: &'static str,
        /// Its value (SI).
        value: f64,
        /// Why the model failed.
        why: String,
    },
}

into_string!(FitError);

impl FitError {
    /// This error as the refusal of `--option text`.
    fn of_option(self, option: &'static str, text: &str) -> FitError {
        FitError::Option {
            option,
            text: text.into(),
            error: Box::new(self),
        }
    }
}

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
) -> Result<Fit, FitError> {
    let problem = solve::Problem::new(*base, data, free.to_vec(), settings, progress);
    fit_problem(base, data, free, settings, problem)
}

/// [`fit`] that ends soon after `cancel` is set (Python's Ctrl-C), with an error or a result
/// the caller discards: every evaluation after it fails at once.
pub fn fit_cancellable(
    base: &Design,
    data: &Dataset,
    free: &[Free],
    settings: &Settings,
    cancel: &CancelFlag,
) -> Result<Fit, FitError> {
    let problem = solve::Problem::new(*base, data, free.to_vec(), settings, &|_| {});
    fit_problem(
        base,
        data,
        free,
        settings,
        problem.with_cancel(cancel.clone()),
    )
}

fn fit_problem(
    base: &Design,
    data: &Dataset,
    free: &[Free],
    settings: &Settings,
    problem: solve::Problem,
) -> Result<Fit, FitError> {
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
) -> Result<Vec<Free>, FitError> {
    let mut free: Vec<Free> = Vec::new();
    for key in keys {
        let p = free_parameter(key, data, &free).map_err(|e| e.of_option("free", key))?;
        free.push(p);
    }
    for b in bounds {
        apply_bounds(b, &mut free).map_err(|e| e.of_option("bounds", b))?;
    }
    Ok(free)
}

/// One `--free` key over its range, checked against the data and the keys before it.
fn free_parameter(key: &str, data: &Dataset, before: &[Free]) -> Result<Free, FitError> {
    let p = spec_or_error(key.trim())?;
    data::fittable(p)?;
    if data.inputs.contains(&p) {
        return Err(FitError::DataColumn { key: p.key });
    }
    if before.iter().any(|f| f.spec == p) {
        return Err(FitError::Twice { key: p.key });
    }
    Ok(Free::over_range(p))
}

/// Applies `KEY=LO..HI` to its free parameter.
fn apply_bounds(text: &str, free: &mut [Free]) -> Result<(), FitError> {
    let (key, range) = text.split_once('=').ok_or(FitError::NotBounds)?;
    let (lo, hi) = range.split_once("..").ok_or(FitError::NotBounds)?;
    let f = free
        .iter_mut()
        .find(|f| spec(key.trim()) == Some(f.spec))
        .ok_or_else(|| FitError::NotFree {
            key: key.trim().into(),
        })?;
    let (lo, hi) = (f.spec.parse(lo)?, f.spec.parse(hi)?);
    let key = f.spec.key;
    (f.spec.check(lo).and(f.spec.check(hi))).map_err(|error| KeyError::Value { key, error })?;
    if lo >= hi {
        return Err(FitError::BoundsOrder);
    }
    (f.lo, f.hi) = (lo, hi);
    Ok(())
}

/// Refuses data too few for the free parameters.
pub fn check_counts(data: &Dataset, free: &[Free]) -> Result<(), FitError> {
    let (rows, p) = (data.rows.len(), free.len());
    let source_name = data.source_name.clone();
    if rows < p {
        return Err(FitError::TooFewRows {
            source_name,
            rows,
            free: p,
        });
    }
    if rows * data.measured.len() <= p && !data.has_sd() {
        return Err(FitError::TooFewValues {
            source_name,
            free: p,
        });
    }
    Ok(())
}
