//! `fit.svg`: measured points with error bars, the fitted model's curve and the prior model's
//! curve dashed, laid out by the report's line plot (report/plots) as a sweep's figures are.

use crate::report::plots::{
    line_plot, typeset, AxisSpec, Plot, Scale, Series, Style, DEFAULT_SIZE,
};

/// An axis: its name with its unit, and whether it counts in π.
#[derive(Clone, Debug)]
pub struct Axis {
    /// E.g. `amplitude V (V)`.
    pub label: String,
    /// Plain or multiples of π.
    pub scale: Scale,
}

/// What the figure shows, in plot units.
#[derive(Clone, Debug)]
pub struct FitPlot {
    /// Caption.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Measured (x, y, half-height of the error bar).
    pub points: Vec<(f64, f64, f64)>,
    /// The fitted model along x (a non-finite y breaks the line).
    pub fitted: Vec<(f64, f64)>,
    /// The prior model along x; empty for none.
    pub prior: Vec<(f64, f64)>,
}

/// The figure as an SVG document: three series of the line plot, the measurements as dots with
/// error bars, the fitted model as a line and the prior as a dashed line (left out when empty).
pub fn fit_svg(plot: &FitPlot) -> String {
    let curve = |label: &str, points: &[(f64, f64)], style| Series {
        label: label.into(),
        points: points.iter().map(|&(x, y)| (x, y, false)).collect(),
        style,
        ..Series::default()
    };
    let measured = Series {
        label: "measured ± sd".into(),
        points: plot.points.iter().map(|&(x, y, _)| (x, y, false)).collect(),
        errors: plot.points.iter().map(|p| p.2).collect(),
        style: Style::Dots,
        ..Series::default()
    };
    let mut series = vec![measured, curve("fitted model", &plot.fitted, Style::Line)];
    if !plot.prior.is_empty() {
        series.push(curve("prior model (preset)", &plot.prior, Style::Dashed));
    }
    line_plot(&Plot {
        title: plot.title.clone(),
        subtitle: String::new(),
        x: axis(&plot.x),
        y: axis(&plot.y),
        series,
        size: DEFAULT_SIZE,
    })
}

/// The axis of the line plot: `name (unit)` split into the two, so that a power of ten factored
/// out of the ticks joins the unit as on a sweep's axes.
fn axis(a: &Axis) -> AxisSpec {
    let label = typeset(&a.label);
    let split = label
        .strip_suffix(')')
        .and_then(|l| l.rsplit_once(" ("))
        .map(|(name, unit)| (name.to_string(), unit.to_string()));
    let (name, unit) = split.unwrap_or((label, String::new()));
    AxisSpec {
        name,
        unit,
        scale: a.scale,
    }
}
