//! What `fit --out` writes: `fitted.toml`, `residuals.csv` and the curves of `fit.svg`.

use super::data::Dataset;
use super::svg::{Axis, FitPlot};
use super::{fitted_design, Fit, Free};
use crate::report::plots::ticks::Scale;
use rayon::prelude::*;
use std::fmt::Write as _;
use stickslip_engine::metrics::evaluate;
use stickslip_engine::model::preset;
use stickslip_engine::model::units::Quantity;
use stickslip_engine::model::Design;

/// Points along the figure's curves.
pub const CURVE_POINTS: usize = 41;

/// The statistics as comment lines (for `fitted.toml`).
pub fn summary_lines(data: &Dataset, free: &[Free], fit: &Fit) -> Vec<String> {
    let s = &fit.statistics;
    let mut out = vec![format!(
        "fitted by stickslip fit to {} ({} rows, {}); stickslip {}",
        data.source_name,
        data.rows.len(),
        data.measured
            .iter()
            .map(|m| m.figure.key)
            .collect::<Vec<_>>()
            .join(", "),
        env!("CARGO_PKG_VERSION")
    )];
    for (p, f) in s.parameters.iter().zip(free) {
        let se = p
            .standard_error
            .map_or("undetermined".into(), |e| format!("{e:e}"));
        let unit = if f.spec.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", f.spec.unit)
        };
        out.push(format!(
            "{} = {:e} ± {se}{unit}{}",
            p.key,
            p.value,
            if p.at_bound { " (on a bound)" } else { "" }
        ));
    }
    let opt = |v: Option<f64>| v.map_or("undefined".into(), |v| format!("{v:.6e}"));
    out.push(format!(
        "chi2 {:.6e}, reduced chi2 {}, rms {:.6e}, R2 {}, {} evaluations",
        s.chi2,
        opt(s.reduced_chi2),
        s.rms,
        opt(s.r2),
        fit.solution.evaluations
    ));
    out.extend(s.warnings.iter().map(|w| format!("warning: {w}")));
    out
}

/// `fitted.toml`: the base preset with the fitted values, the statistics as its first comments.
pub fn fitted_toml(base: &Design, data: &Dataset, free: &[Free], fit: &Fit) -> String {
    let design = fitted_design(base, free, &fit.solution.values);
    preset::to_toml_with(
        &design,
        "fitted to measured data by stickslip fit",
        &summary_lines(data, free, fit),
    )
}

/// `residuals.csv`: per row its inputs, then per measured figure the measured value, the model,
/// the residual (model − measured) and the normalised residual (over sd, or over the RMS
/// residual without sds). SI, `{:e}`.
pub fn residuals_csv(data: &Dataset, fit: &Fit) -> String {
    let mut out = String::from("row");
    for p in &data.inputs {
        let _ = write!(out, ",{}", p.key);
    }
    for m in &data.measured {
        let k = m.figure.key;
        let _ = write!(out, ",{k}_measured,{k}_model,{k}_residual,{k}_normalised");
    }
    out.push('\n');
    let n = data.measured.len();
    let rms = fit.statistics.rms;
    for (i, inputs) in data.rows.iter().enumerate() {
        let _ = write!(out, "{}", i + 1);
        for v in inputs {
            let _ = write!(out, ",{v:e}");
        }
        for (s, m) in data.measured.iter().enumerate() {
            let (y, model) = (m.values[i], fit.solution.model[i * n + s]);
            let sigma = m.sd.as_ref().map_or(rms, |sd| sd[i]);
            let _ = write!(
                out,
                ",{y:e},{model:e},{:e},{:e}",
                model - y,
                (model - y) / sigma
            );
        }
        out.push('\n');
    }
    out
}

/// The input column the figure runs along: the one with the most distinct values.
fn varying_column(data: &Dataset) -> Option<usize> {
    let distinct = |c: usize| {
        let mut v: Vec<f64> = data.rows.iter().map(|r| r[c]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    (0..data.inputs.len())
        .map(|c| (distinct(c), c))
        .filter(|&(n, _)| n > 1)
        .max_by(|a, b| a.0.cmp(&b.0).then(b.1.cmp(&a.1)))
        .map(|(_, c)| c)
}

/// The rows of the largest group that share every input but column `c` (first group on a tie).
fn group_along(data: &Dataset, c: usize) -> Vec<usize> {
    let others = |i: usize| -> Vec<u64> {
        data.rows[i]
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != c)
            .map(|(_, v)| v.to_bits())
            .collect()
    };
    let mut best: Vec<usize> = Vec::new();
    for i in 0..data.rows.len() {
        let key = others(i);
        let group: Vec<usize> = (0..data.rows.len()).filter(|&j| others(j) == key).collect();
        if group.len() > best.len() {
            best = group;
        }
    }
    best
}

/// The model's first measured figure along column `c` from `row`, at the given free values.
fn curve(
    data: &Dataset,
    base: &Design,
    free: &[Free],
    values: &[f64],
    row: usize,
    c: usize,
    xs: &[f64],
) -> Vec<f64> {
    let figure = data.measured[0].figure;
    xs.par_iter()
        .map(|&x| {
            let mut d = fitted_design(&data.design(base, row), free, values);
            if data.inputs[c].set(&mut d, x).is_err() {
                return f64::NAN;
            }
            evaluate(&d).map_or(f64::NAN, |e| figure.of(&e))
        })
        .collect()
}

/// The first measured figure's values in its display unit, with their error bars.
struct Measured<'a> {
    data: &'a Dataset,
    fit: &'a Fit,
    unit: stickslip_engine::model::units::Unit,
}

impl Measured<'_> {
    fn y(&self, v: f64) -> f64 {
        self.unit.from_si(v)
    }
    /// Row `i`'s value and error bar: its sd, or the rms residual (SI) without sds.
    fn point(&self, i: usize) -> (f64, f64) {
        let m = &self.data.measured[0];
        let err = m.sd.as_ref().map_or(self.fit.statistics.rms, |sd| sd[i]);
        (self.y(m.values[i]), self.y(err))
    }
    fn axis(&self) -> Axis {
        let label = self.data.measured[0].figure.label;
        Axis {
            label: format!("{label} ({})", self.unit.symbol),
            scale: Scale::Linear,
        }
    }
    fn title(&self, along: &str) -> String {
        format!(
            "{}: measured and model{along}",
            self.data.measured[0].figure.label
        )
    }
}

/// The figure: the first measured figure of the rows along the most varying column, with the
/// fitted and the prior (preset) model's curves. Without a varying column it runs along the
/// row number, the fitted model's values joined by a line.
pub fn plot(data: &Dataset, base: &Design, free: &[Free], fit: &Fit) -> FitPlot {
    let m = Measured {
        data,
        fit,
        unit: data.measured[0].figure.quantity.display(),
    };
    let Some(c) = varying_column(data) else {
        let n = data.measured.len();
        let row = |i: usize| (i + 1) as f64;
        return FitPlot {
            title: m.title(" per row"),
            x: Axis {
                label: "row".into(),
                scale: Scale::Linear,
            },
            y: m.axis(),
            points: (0..data.rows.len())
                .map(|i| (row(i), m.point(i).0, m.point(i).1))
                .collect(),
            fitted: (0..data.rows.len())
                .map(|i| (row(i), m.y(fit.solution.model[i * n])))
                .collect(),
            prior: Vec::new(),
        };
    };
    let p = data.inputs[c];
    let (x_unit, scale) = match p.quantity {
        Quantity::Angle => (p.quantity.units()[0], Scale::Pi),
        q => (q.display(), Scale::Linear),
    };
    let group = group_along(data, c);
    let xs = grid(group.iter().map(|&i| data.rows[i][c]));
    let prior: Vec<f64> = free
        .iter()
        .map(|f| f.spec.get(base).unwrap_or(f.lo))
        .collect();
    let along = |values: &[f64]| -> Vec<(f64, f64)> {
        let ys = curve(data, base, free, values, group[0], c, &xs);
        xs.iter()
            .zip(ys)
            .map(|(&x, v)| (x_unit.from_si(x), m.y(v)))
            .collect()
    };
    let unit = if x_unit.symbol.is_empty() {
        String::new()
    } else {
        format!(" ({})", x_unit.symbol)
    };
    let shown = format!(
        "{} of {} rows{}",
        group.len(),
        data.rows.len(),
        held_fixed(data, c, group[0])
    );
    FitPlot {
        title: format!("{} ({shown})", m.title(&format!(" along {}", p.key))),
        x: Axis {
            label: format!("{} {}{unit}", p.key, p.label),
            scale,
        },
        y: m.axis(),
        fitted: along(&fit.solution.values),
        prior: along(&prior),
        points: group
            .iter()
            .map(|&i| (x_unit.from_si(data.rows[i][c]), m.point(i).0, m.point(i).1))
            .collect(),
    }
}

/// [`CURVE_POINTS`] evenly spaced values from the least to the largest of `values`.
fn grid(values: impl Iterator<Item = f64> + Clone) -> Vec<f64> {
    let lo = values.clone().fold(f64::INFINITY, f64::min);
    let hi = values.fold(f64::NEG_INFINITY, f64::max);
    (0..CURVE_POINTS)
        .map(|k| lo + (hi - lo) * k as f64 / (CURVE_POINTS - 1) as f64)
        .collect()
}

/// The inputs other than column `c` as row `row` has them, for the title (`, amplitude 100 V`).
fn held_fixed(data: &Dataset, c: usize, row: usize) -> String {
    let mut out = String::new();
    for (k, q) in data.inputs.iter().enumerate().filter(|&(k, _)| k != c) {
        let u = q.display();
        let v = preset::round_significant(u.from_si(data.rows[row][k]), 4);
        let sep = if u.symbol.is_empty() { "" } else { " " };
        let _ = write!(out, ", {} {v}{sep}{}", q.key, u.symbol);
    }
    out
}

/// The report as the JSON object (SI values).
pub fn report_json(data: &Dataset, fit: &Fit) -> serde_json::Map<String, serde_json::Value> {
    use serde_json::{json, Map, Value};
    let s = &fit.statistics;
    let parameters: Map<String, Value> = s
        .parameters
        .iter()
        .map(|p| (p.key.to_string(), json!({"value": p.value, "standard_error": p.standard_error, "at_bound": p.at_bound})))
        .collect();
    let correlation: Map<String, Value> = s
        .parameters
        .iter()
        .zip(&s.correlation)
        .map(|(p, row)| {
            let inner: Map<String, Value> = s
                .parameters
                .iter()
                .zip(row)
                .map(|(q, c)| (q.key.to_string(), json!(c)))
                .collect();
            (p.key.to_string(), Value::Object(inner))
        })
        .collect();
    let mut o = Map::new();
    o.insert("parameters".into(), Value::Object(parameters));
    o.insert("correlation".into(), Value::Object(correlation));
    o.insert("chi2".into(), json!(s.chi2));
    o.insert("reduced_chi2".into(), json!(s.reduced_chi2));
    o.insert("rms".into(), json!(s.rms));
    o.insert("r2".into(), json!(s.r2));
    o.insert("rows".into(), json!(data.rows.len()));
    o.insert("evaluations".into(), json!(fit.solution.evaluations));
    o.insert("converged".into(), json!(fit.solution.converged));
    o.insert("warnings".into(), json!(s.warnings));
    o
}
