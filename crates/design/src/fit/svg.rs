//! `fit.svg`: measured points with error bars, the fitted model's curve and the prior model's
//! curve dashed. Drawn with the report's scene and ticks (report/plots), whose line plot has no
//! error bars or dashes: here error bars are short lines and a dash is a segment of the curve.

use crate::report::plots::scene::{text_width, Anchor, Mark, Rgb, Scene, BLACK};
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

/// The plot area in pixels and the data ranges it shows.
struct Frame {
    left: f64,
    top: f64,
    right: f64,
    bottom: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    /// The frame that shows every point, error bar and curve of `plot`.
    fn of(plot: &FitPlot) -> Frame {
        let (w, h) = (DEFAULT_SIZE.0 as f64, DEFAULT_SIZE.1 as f64);
        let curves = || plot.fitted.iter().chain(&plot.prior);
        let xs = plot.points.iter().map(|p| p.0).chain(curves().map(|p| p.0));
        let ys = plot.points.iter().flat_map(|p| [p.1 - p.2, p.1 + p.2]);
        Frame {
            left: MARGIN.0,
            top: MARGIN.1,
            right: w - MARGIN.2,
            bottom: h - MARGIN.3,
            x: data_range(xs, 0.03, 1e-6),
            y: data_range(ys.chain(curves().map(|p| p.1)), 0.05, 1e-6),
        }
    }
    fn px(&self, x: f64) -> f64 {
        self.left + (x - self.x.0) / (self.x.1 - self.x.0) * (self.right - self.left)
    }
    fn py(&self, y: f64) -> f64 {
        self.bottom - (y - self.y.0) / (self.y.1 - self.y.0) * (self.bottom - self.top)
    }
    /// A curve in pixels; a non-finite value stays non-finite, to break the line.
    fn curve(&self, c: &[(f64, f64)]) -> Vec<(f64, f64)> {
        c.iter()
            .map(|&(x, y)| {
                (
                    self.px(x),
                    if y.is_finite() { self.py(y) } else { f64::NAN },
                )
            })
            .collect()
    }
}

fn text(at: (f64, f64), text: &str, size: f64, anchor: Anchor, vertical: bool) -> Mark {
    Mark::Text {
        at,
        text: text.into(),
        size,
        anchor,
        vertical,
    }
}

/// The figure as an SVG document.
pub fn fit_svg(plot: &FitPlot) -> String {
    let f = Frame::of(plot);
    Scene {
        size: DEFAULT_SIZE,
        groups: vec![
            ("frame", axes(plot, &f)),
            ("data", data(plot, &f)),
            ("legend", legend(f.left, 54.0)),
        ],
    }
    .to_svg()
}

/// Frame, ticks, axis labels and title.
fn axes(plot: &FitPlot, f: &Frame) -> Vec<Mark> {
    let (w, h) = (DEFAULT_SIZE.0 as f64, DEFAULT_SIZE.1 as f64);
    let (l, b) = (f.left, f.bottom);
    let mut out = vec![Mark::Rect {
        xywh: [l, f.top, f.right - l, b - f.top],
        fill: None,
        stroke: Some((BLACK, 1.0)),
    }];
    let xt = ticks(f.x, plot.x.scale, f.right - l, 70.0, &|s| {
        text_width(s, TICK)
    });
    for (v, label) in xt.values.iter().zip(&xt.labels) {
        let x = f.px(*v);
        out.push(line(vec![(x, b), (x, b + 6.0)], BLACK, 1.0));
        out.push(text((x, b + 22.0), label, TICK, Anchor::Middle, false));
    }
    let yt = ticks(f.y, Scale::Linear, b - f.top, 40.0, &|_| TICK);
    for (v, label) in yt.values.iter().zip(&yt.labels) {
        let y = f.py(*v);
        out.push(line(vec![(l - 6.0, y), (l, y)], BLACK, 1.0));
        out.push(text((l - 9.0, y + 5.0), label, TICK, Anchor::End, false));
    }
    let x_label = axis_label(&plot.x.label, xt.exponent);
    let y_label = axis_label(&plot.y.label, yt.exponent);
    out.push(text(
        (0.5 * (l + f.right), h - 18.0),
        &x_label,
        LABEL,
        Anchor::Middle,
        false,
    ));
    out.push(text(
        (22.0, 0.5 * (f.top + b)),
        &y_label,
        LABEL,
        Anchor::Middle,
        true,
    ));
    out.push(text(
        (0.5 * w, 26.0),
        &plot.title,
        TITLE,
        Anchor::Middle,
        false,
    ));
    out
}

/// The prior's dashed curve, the fitted curve, then the points with their error bars on top.
fn data(plot: &FitPlot, f: &Frame) -> Vec<Mark> {
    let mut out = dashed(&f.curve(&plot.prior), PRIOR);
    out.extend(
        pieces(&f.curve(&plot.fitted))
            .into_iter()
            .map(|p| line(p, FITTED, 2.0)),
    );
    for &(x, y, e) in &plot.points {
        let x = f.px(x);
        out.push(line(
            vec![(x, f.py(y - e)), (x, f.py(y + e))],
            MEASURED,
            1.5,
        ));
        for end in [f.py(y - e), f.py(y + e)] {
            out.push(line(vec![(x - 4.0, end), (x + 4.0, end)], MEASURED, 1.5));
        }
        out.push(Mark::Dot {
            at: (x, f.py(y)),
            r: 3.5,
            color: MEASURED,
        });
    }
    out
}

/// The legend as one row above the plot, so it never covers data.
fn legend(left: f64, y: f64) -> Vec<Mark> {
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
        "measured ± sd",
        TICK,
        Anchor::Start,
        false,
    ));
    x += 24.0 + text_width("measured ± sd", TICK) + 24.0;
    out.push(line(vec![(x, y - 5.0), (x + 28.0, y - 5.0)], FITTED, 2.0));
    out.push(text(
        (x + 36.0, y),
        "fitted model",
        TICK,
        Anchor::Start,
        false,
    ));
    x += 36.0 + text_width("fitted model", TICK) + 24.0;
    out.extend(dashed(&[(x, y - 5.0), (x + 28.0, y - 5.0)], PRIOR));
    out.push(text(
        (x + 36.0, y),
        "prior model (preset)",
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
