//! `fit.svg`: measured points with error bars, the fitted model's curve and the prior model's
//! curve dashed. Drawn with the report's scene and ticks (report/plots), whose line plot has no
//! error bars or dashes: here error bars are short lines and a dash is a segment of the curve.

use crate::report::plots::scene::{Anchor, Mark, Rgb, Scene, BLACK};
use crate::report::plots::ticks::{data_range, ticks, Scale};
use crate::report::plots::DEFAULT_SIZE;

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
    /// The prior model along x.
    pub prior: Vec<(f64, f64)>,
}

const MEASURED: Rgb = Rgb(31, 119, 180);
const FITTED: Rgb = Rgb(255, 127, 14);
const PRIOR: Rgb = Rgb(127, 127, 127);
const TICK: f64 = 14.0;
const LABEL: f64 = 16.0;
const TITLE: f64 = 18.0;
/// Plot area: left, top, right and bottom margins in pixels.
const MARGIN: (f64, f64, f64, f64) = (96.0, 78.0, 24.0, 64.0);

/// Width of a text in pixels, as the report's layout assumes (DejaVu Sans, about 0.6 em).
fn extent(text: &str, size: f64) -> f64 {
    0.6 * size * text.chars().count() as f64
}

/// The figure as an SVG document.
pub fn fit_svg(plot: &FitPlot) -> String {
    let (w, h) = (DEFAULT_SIZE.0 as f64, DEFAULT_SIZE.1 as f64);
    let (l, t, r, b) = (MARGIN.0, MARGIN.1, w - MARGIN.2, h - MARGIN.3);
    let all = || plot.fitted.iter().chain(&plot.prior).map(|p| (p.0, p.1));
    let xr = data_range(
        plot.points.iter().map(|p| p.0).chain(all().map(|p| p.0)),
        0.03,
        1e-6,
    );
    let yr = data_range(
        plot.points
            .iter()
            .flat_map(|p| [p.1 - p.2, p.1 + p.2])
            .chain(all().map(|p| p.1)),
        0.05,
        1e-6,
    );
    let px = |x: f64| l + (x - xr.0) / (xr.1 - xr.0) * (r - l);
    let py = |y: f64| b - (y - yr.0) / (yr.1 - yr.0) * (b - t);
    let mut frame = vec![Mark::Rect {
        xywh: [l, t, r - l, b - t],
        fill: None,
        stroke: Some((BLACK, 1.0)),
    }];
    let text = |at, text: String, size, anchor, vertical| Mark::Text {
        at,
        text,
        size,
        anchor,
        vertical,
    };
    let xt = ticks(xr, plot.x.scale, r - l, 70.0, &|s| extent(s, TICK));
    for (v, label) in xt.values.iter().zip(&xt.labels) {
        frame.push(line(vec![(px(*v), b), (px(*v), b + 6.0)], BLACK, 1.0));
        frame.push(text(
            (px(*v), b + 22.0),
            label.clone(),
            TICK,
            Anchor::Middle,
            false,
        ));
    }
    let yt = ticks(yr, Scale::Linear, b - t, 40.0, &|_| TICK);
    for (v, label) in yt.values.iter().zip(&yt.labels) {
        frame.push(line(vec![(l - 6.0, py(*v)), (l, py(*v))], BLACK, 1.0));
        frame.push(text(
            (l - 9.0, py(*v) + 5.0),
            label.clone(),
            TICK,
            Anchor::End,
            false,
        ));
    }
    frame.push(text(
        (0.5 * (l + r), h - 18.0),
        axis_label(&plot.x.label, xt.exponent),
        LABEL,
        Anchor::Middle,
        false,
    ));
    frame.push(text(
        (22.0, 0.5 * (t + b)),
        axis_label(&plot.y.label, yt.exponent),
        LABEL,
        Anchor::Middle,
        true,
    ));
    frame.push(text(
        (0.5 * w, 26.0),
        plot.title.clone(),
        TITLE,
        Anchor::Middle,
        false,
    ));
    let mut data = Vec::new();
    let to_px = |c: &[(f64, f64)]| {
        c.iter()
            .map(|&(x, y)| (px(x), if y.is_finite() { py(y) } else { f64::NAN }))
            .collect::<Vec<_>>()
    };
    data.extend(dashed(&to_px(&plot.prior), PRIOR));
    data.extend(
        pieces(&to_px(&plot.fitted))
            .into_iter()
            .map(|p| line(p, FITTED, 2.0)),
    );
    for &(x, y, e) in &plot.points {
        data.push(line(
            vec![(px(x), py(y - e)), (px(x), py(y + e))],
            MEASURED,
            1.5,
        ));
        for yy in [y - e, y + e] {
            data.push(line(
                vec![(px(x) - 4.0, py(yy)), (px(x) + 4.0, py(yy))],
                MEASURED,
                1.5,
            ));
        }
        data.push(Mark::Dot {
            at: (px(x), py(y)),
            r: 3.5,
            color: MEASURED,
        });
    }
    let legend = legend_marks(l, 54.0, &text);
    Scene {
        size: DEFAULT_SIZE,
        groups: vec![("frame", frame), ("data", data), ("legend", legend)],
    }
    .to_svg()
}

/// The legend as one row above the plot, so it never covers data.
fn legend_marks(
    left: f64,
    y: f64,
    text: &dyn Fn((f64, f64), String, f64, Anchor, bool) -> Mark,
) -> Vec<Mark> {
    let mut out = Vec::new();
    let mut x = left;
    out.push(line(
        vec![(x + 10.0, y - 12.0), (x + 10.0, y + 2.0)],
        MEASURED,
        1.5,
    ));
    out.push(Mark::Dot {
        at: (x + 10.0, y - 5.0),
        r: 3.5,
        color: MEASURED,
    });
    out.push(text(
        (x + 24.0, y),
        "measured ± sd".into(),
        TICK,
        Anchor::Start,
        false,
    ));
    x += 24.0 + extent("measured ± sd", TICK) + 24.0;
    out.push(line(vec![(x, y - 5.0), (x + 28.0, y - 5.0)], FITTED, 2.0));
    out.push(text(
        (x + 36.0, y),
        "fitted model".into(),
        TICK,
        Anchor::Start,
        false,
    ));
    x += 36.0 + extent("fitted model", TICK) + 24.0;
    out.extend(dashed(&[(x, y - 5.0), (x + 28.0, y - 5.0)], PRIOR));
    out.push(text(
        (x + 36.0, y),
        "prior model (preset)".into(),
        TICK,
        Anchor::Start,
        false,
    ));
    out
}

fn axis_label(label: &str, exponent: i32) -> String {
    if exponent == 0 {
        label.to_string()
    } else {
        format!("{label} ×1e{exponent}")
    }
}

fn line(points: Vec<(f64, f64)>, color: Rgb, width: f64) -> Mark {
    Mark::Line {
        points,
        color,
        width,
    }
}

/// The runs of finite points of a polyline (a failed point breaks it).
fn pieces(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    points
        .split(|p| !(p.0.is_finite() && p.1.is_finite()))
        .filter(|p| p.len() > 1)
        .map(<[_]>::to_vec)
        .collect()
}

/// A polyline drawn dashed: 8 px on, 5 px off, along its length.
fn dashed(points: &[(f64, f64)], color: Rgb) -> Vec<Mark> {
    const ON: f64 = 8.0;
    const PERIOD: f64 = 13.0;
    let mut out = Vec::new();
    for piece in pieces(points) {
        let mut s = 0.0;
        let mut current: Vec<(f64, f64)> = Vec::new();
        for seg in piece.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            let steps = (len / 1.0).ceil().max(1.0) as usize;
            for k in 0..=steps {
                let f = k as f64 / steps as f64;
                let p = (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1));
                let on = (s + f * len) % PERIOD < ON;
                if on {
                    current.push(p);
                } else if current.len() > 1 {
                    out.push(line(std::mem::take(&mut current), color, 2.0));
                } else {
                    current.clear();
                }
            }
            s += len;
        }
        if current.len() > 1 {
            out.push(line(current, color, 2.0));
        }
    }
    out
}
