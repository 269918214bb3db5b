//! The statistics of a fit at its optimum: standard errors and correlations from the Jacobian,
//! χ², reduced χ², RMS, R², and the warnings a designer must see (a bound reached, parameters
//! the data cannot tell apart).

use super::data::Dataset;
use super::solve::{cost, Free, Solution};
use nalgebra::DMatrix;
use stickslip_engine::model::text::short_number;

/// Correlation above which two parameters are reported as not identifiable.
pub const CORRELATION_LIMIT: f64 = 0.95;

/// The advice of every identifiability warning.
pub const NOT_IDENTIFIABLE: &str =
    "not identifiable from these data: measure at more amplitudes/phases";

/// One fitted parameter.
#[derive(Clone, Debug)]
pub struct Estimate {
    /// The key.
    pub key: &'static str,
    /// Fitted value (SI).
    pub value: f64,
    /// Standard error (SI); `None` when the data do not determine it.
    pub standard_error: Option<f64>,
    /// Whether it ended on a bound.
    pub at_bound: bool,
}

/// What a fit found and how well.
#[derive(Clone, Debug)]
pub struct Statistics {
    /// The parameters, in `--free` order.
    pub parameters: Vec<Estimate>,
    /// Correlation matrix, `None` entries where a standard error is undefined.
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Σ ((model − measured)/σ)², σ = sd, or 1 (SI) without sds.
    pub chi2: f64,
    /// χ² / (n − p); `None` with no degrees of freedom.
    pub reduced_chi2: Option<f64>,
    /// sqrt(χ²/n): in SI units of the measurement without sds, in σ with them.
    pub rms: f64,
    /// 1 − χ² / Σ w (y − ȳ)², each figure about its own weighted mean; `None` for flat data.
    pub r2: Option<f64>,
    /// Measured values compared (rows × measured figures).
    pub residual_count: usize,
    /// Whether the scale of the errors came from the data's sds (else from the residuals).
    pub sd_given: bool,
    /// Warnings, in words.
    pub warnings: Vec<String>,
}

/// The statistics of `solution` for `data` with these free parameters.
pub fn statistics(data: &Dataset, free: &[Free], solution: &Solution) -> Statistics {
    let n = solution.residuals.len();
    let p = free.len();
    let chi2 = cost(&solution.residuals);
    let reduced_chi2 = (n > p).then(|| chi2 / (n - p) as f64);
    let sd_given = data.has_sd();
    // Without sds the residuals set the scale of the errors.
    let scale = if sd_given { Some(1.0) } else { reduced_chi2 };
    let covariance = scale.and_then(|s| covariance(&solution.jacobian).map(|c| c * s));
    let se = |j: usize| covariance.as_ref().map(|c| c[(j, j)].sqrt());
    let parameters: Vec<Estimate> = free
        .iter()
        .enumerate()
        .map(|(j, f)| Estimate {
            key: f.spec.key,
            value: solution.values[j],
            standard_error: se(j),
            at_bound: solution.at_bound[j] != 0,
        })
        .collect();
    let correlation = (0..p)
        .map(|i| {
            (0..p)
                .map(|j| {
                    let c = covariance.as_ref()?;
                    Some(c[(i, j)] / (c[(i, i)] * c[(j, j)]).sqrt())
                })
                .collect()
        })
        .collect();
    let mut s = Statistics {
        parameters,
        correlation,
        chi2,
        reduced_chi2,
        rms: (chi2 / n.max(1) as f64).sqrt(),
        r2: r_squared(data, chi2),
        residual_count: n,
        sd_given,
        warnings: Vec::new(),
    };
    s.warnings = warnings(&s, free, solution, covariance.is_some());
    s
}

/// The warning of a search cut short by its budget.
pub fn not_converged(budget: u64) -> String {
    format!(
        "not converged: the search stopped at its budget of {budget} evaluations \
         (--max-evaluations); these are the best values found so far"
    )
}

/// (JᵀJ)⁻¹, or `None` when JᵀJ is singular or its inverse is not a covariance.
fn covariance(j: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let inverse = (j.transpose() * j).cholesky()?.inverse();
    let ok = inverse.iter().all(|x| x.is_finite()) && inverse.diagonal().iter().all(|&d| d > 0.0);
    ok.then_some(inverse)
}

fn r_squared(data: &Dataset, chi2: f64) -> Option<f64> {
    let mut total = 0.0;
    for s in &data.measured {
        let w: Vec<f64> = match &s.sd {
            Some(sd) => sd.iter().map(|x| 1.0 / (x * x)).collect(),
            None => vec![1.0; s.values.len()],
        };
        let mean = s.values.iter().zip(&w).map(|(y, w)| y * w).sum::<f64>() / w.iter().sum::<f64>();
        total += s
            .values
            .iter()
            .zip(&w)
            .map(|(y, w)| w * (y - mean).powi(2))
            .sum::<f64>();
    }
    (total > 0.0).then(|| 1.0 - chi2 / total)
}

fn warnings(s: &Statistics, free: &[Free], solution: &Solution, determined: bool) -> Vec<String> {
    let mut out = Vec::new();
    if !solution.converged {
        out.push(not_converged(solution.budget));
    }
    for (j, f) in free.iter().enumerate() {
        let (side, at) = match solution.at_bound[j] {
            -1 => ("lower", f.lo),
            1 => ("upper", f.hi),
            _ => continue,
        };
        out.push(format!(
            "`{}` ends on its {side} bound {} {}: the best fit may lie beyond it (widen --bounds if the key's range allows, or check the data)",
            f.spec.key,
            short_number(at),
            f.spec.unit
        ).replace("  ", " ").replace(" :", ":"));
    }
    if !determined {
        out.push(format!(
            "the data do not determine the free parameters together (singular Jacobian, or no \
             degrees of freedom to estimate the scatter): {NOT_IDENTIFIABLE}"
        ));
    }
    for i in 0..free.len() {
        for j in i + 1..free.len() {
            if let Some(c) = s.correlation[i][j].filter(|c| c.abs() > CORRELATION_LIMIT) {
                out.push(format!(
                    "`{}` and `{}` correlate at {c:.3}: {NOT_IDENTIFIABLE}",
                    free[i].spec.key, free[j].spec.key
                ));
            }
        }
    }
    out
}
