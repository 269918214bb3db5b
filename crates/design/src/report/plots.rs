//! Line plots drawn for a paper: axes with units and round ticks (multiples of π on a phase
//! axis), text of at least 14 px at the default 900×560, one series per value of a second
//! parameter, separated designs marked apart (red crosses) from the others (dots), and a legend
//! only when there is something to tell apart, placed where it covers no data.

mod legend;
pub mod scene;
pub mod ticks;

use scene::{Anchor, Mark, Rgb, Scene, BLACK};
pub use ticks::Scale;
use ticks::{data_range, ticks, Ticks};

/// One curve: its label, (x, y, separated) points, and the band around it.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label (e.g. `100 V`).
    pub label: String,
    /// Points in plot units; a non-finite y (a failed design) breaks the line.
    pub points: Vec<(f64, f64, bool)>,
    /// (x, low, high) in plot units: a shaded band in the curve's colour (a sweep's p05–p95
    /// under uncertainty), empty for none; a non-finite end breaks it.
    pub band: Vec<(f64, f64, f64)>,
}

/// What an axis shows: a quantity and its unit, e.g. `mean velocity` in `mm/s`.
#[derive(Clone, Debug)]
pub struct AxisSpec {
    /// The quantity, e.g. `frequency f`.
    pub name: String,
    /// Its unit as printed, e.g. `kHz`; on a [`Scale::Pi`] axis the ticks carry π and this is
    /// `rad`.
    pub unit: String,
    /// Plain or multiples of π.
    pub scale: Scale,
}

/// A whole figure.
#[derive(Clone, Debug)]
pub struct Plot {
    /// Caption drawn above the plot.
    pub title: String,
    /// Horizontal axis.
    pub x: AxisSpec,
    /// Vertical axis.
    pub y: AxisSpec,
    /// The curves.
    pub series: Vec<Series>,
    /// Width and height in pixels.
    pub size: (u32, u32),
}

/// Width and height of a figure unless asked otherwise.
pub const DEFAULT_SIZE: (u32, u32) = (900, 560);
/// Font sizes in pixels: title, axis labels, tick labels and legend.
const TITLE: f64 = 18.0;
const LABEL: f64 = 16.0;
const TICK: f64 = 14.0;
/// Outer margin, length of a tick mark, gap between a mark and its label.
const PAD: f64 = 12.0;
const TICK_LEN: f64 = 6.0;
const GAP: f64 = 5.0;

/// Colours of the series; red is kept for separated designs.
const PALETTE: [Rgb; 8] = [
    Rgb(31, 119, 180),
    Rgb(255, 127, 14),
    Rgb(44, 160, 44),
    Rgb(148, 103, 189),
    Rgb(140, 86, 75),
    Rgb(227, 119, 194),
    Rgb(23, 190, 207),
    Rgb(127, 127, 127),
];
/// Colour of separated designs' crosses.
const SEPARATED: Rgb = Rgb(214, 39, 40);
/// Fill opacity of a band.
const BAND_OPACITY: f64 = 0.2;

/// Lower and upper bounds of the finite values, padded by 5 % (never empty, never zero-width),
/// for the explorer's plot axes.
pub fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi - lo > 1e-12 * lo.abs() {
        (hi - lo) * 0.05
    } else {
        lo.abs().max(1e-9) * 0.05
    };
    (lo - pad, hi + pad)
}

/// The figure as an SVG document.
pub fn line_plot(plot: &Plot) -> String {
    layout(plot).to_svg()
}

/// The plot area in pixels and the data range it shows.
#[derive(Clone, Copy, Debug)]
struct Frame {
    left: f64,
    top: f64,
    right: f64,
    bottom: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    fn px(&self, p: (f64, f64)) -> (f64, f64) {
        let fx = (p.0 - self.x.0) / (self.x.1 - self.x.0);
        let fy = (p.1 - self.y.0) / (self.y.1 - self.y.0);
        (
            self.left + fx * (self.right - self.left),
            self.bottom - fy * (self.bottom - self.top),
        )
    }
}

/// Places every part of the figure: the y ticks fix the left margin; the legend goes in the
/// inside corner farthest from the data, or, when every corner covers data, to the right.
fn layout(plot: &Plot) -> Scene {
    let (w, h) = (f64::from(plot.size.0), f64::from(plot.size.1));
    let points = || plot.series.iter().flat_map(|s| s.points.iter());
    let top = PAD + TITLE * 1.4;
    let bottom = h - (PAD + LABEL * 1.3 + GAP + TICK * 1.2 + TICK_LEN + GAP);
    let bands = || plot.series.iter().flat_map(|s| s.band.iter());
    let band_ends = bands().flat_map(|b| [b.1, b.2]);
    let yr = data_range(points().map(|p| p.1).chain(band_ends), 0.05, 0.05);
    let yt = ticks(yr, plot.y.scale, bottom - top, 55.0, &|_| TICK);
    let widest = yt.labels.iter().map(|l| scene::text_width(l, TICK));
    let frame = Frame {
        left: PAD + LABEL * 1.3 + GAP + widest.fold(0.0, f64::max) + TICK_LEN + GAP,
        top,
        right: w - PAD,
        bottom,
        x: data_range(points().map(|p| p.0), 0.02, 0.0),
        y: yr,
    };
    let entries = legend::entries(plot, &PALETTE, SEPARATED);
    let (lw, lh) = legend::size(&entries);
    let mut data = data_marks(plot, &frame);
    let corner = if entries.is_empty() {
        Some((frame.right, frame.top))
    } else {
        legend::emptiest_corner(&data, &frame_box(&frame), (lw, lh))
    };
    let (frame, at) = match corner {
        Some(at) => (frame, at),
        None => {
            let narrow = Frame {
                right: frame.right - lw - 2.0 * PAD,
                ..frame
            };
            data = data_marks(plot, &narrow);
            (narrow, (narrow.right + 2.0 * PAD, top))
        }
    };
    let xt = ticks(
        frame.x,
        plot.x.scale,
        frame.right - frame.left,
        90.0,
        &|l| scene::text_width(l, TICK),
    );
    let mut groups = vec![
        ("grid", grid(&frame, &xt, &yt)),
        ("frame", frame_marks(&frame, &xt, &yt)),
        ("x-ticks", x_tick_labels(&frame, &xt)),
        ("y-ticks", y_tick_labels(&frame, &yt)),
        ("captions", captions(plot, &frame, &xt, &yt, (w, h))),
        ("data", data),
    ];
    if !entries.is_empty() {
        groups.push(("legend", legend::marks(&entries, at, (lw, lh))));
    }
    Scene {
        size: plot.size,
        groups,
    }
}

/// Left, top, right, bottom of the plot area.
fn frame_box(f: &Frame) -> [f64; 4] {
    [f.left, f.top, f.right, f.bottom]
}

/// Light lines at every tick, under the data.
fn grid(f: &Frame, xt: &Ticks, yt: &Ticks) -> Vec<Mark> {
    let light = Rgb(221, 221, 221);
    let vertical = xt.values.iter().map(|&x| {
        let px = f.px((x, f.y.0)).0;
        vec![(px, f.top), (px, f.bottom)]
    });
    let horizontal = yt.values.iter().map(|&y| {
        let py = f.px((f.x.0, y)).1;
        vec![(f.left, py), (f.right, py)]
    });
    vertical
        .chain(horizontal)
        .map(|points| Mark::Line {
            points,
            color: light,
            width: 1.0,
        })
        .collect()
}

/// The frame and the tick marks.
fn frame_marks(f: &Frame, xt: &Ticks, yt: &Ticks) -> Vec<Mark> {
    let mut marks = vec![Mark::Rect {
        xywh: [f.left, f.top, f.right - f.left, f.bottom - f.top],
        fill: None,
        stroke: Some((BLACK, 1.0)),
    }];
    for x in &xt.values {
        let px = f.px((*x, f.y.0)).0;
        marks.push(line(vec![(px, f.bottom), (px, f.bottom + TICK_LEN)]));
    }
    for y in &yt.values {
        let py = f.px((f.x.0, *y)).1;
        marks.push(line(vec![(f.left - TICK_LEN, py), (f.left, py)]));
    }
    marks
}

/// The tick labels below the x axis.
fn x_tick_labels(f: &Frame, xt: &Ticks) -> Vec<Mark> {
    let y = f.bottom + TICK_LEN + GAP + TICK * 0.8;
    let at = |x: f64| (f.px((x, f.y.0)).0, y);
    let labels = xt.values.iter().zip(&xt.labels);
    labels
        .map(|(x, l)| text(at(*x), l, TICK, Anchor::Middle, false))
        .collect()
}

/// The tick labels left of the y axis.
fn y_tick_labels(f: &Frame, yt: &Ticks) -> Vec<Mark> {
    let x = f.left - TICK_LEN - GAP;
    let at = |y: f64| (x, f.px((f.x.0, y)).1 + 0.36 * TICK);
    let labels = yt.values.iter().zip(&yt.labels);
    labels
        .map(|(y, l)| text(at(*y), l, TICK, Anchor::End, false))
        .collect()
}

/// The axis labels and the title.
fn captions(plot: &Plot, f: &Frame, xt: &Ticks, yt: &Ticks, (w, h): (f64, f64)) -> Vec<Mark> {
    let mid_x = 0.5 * (f.left + f.right);
    let x_label = axis_label(&plot.x, xt.exponent);
    let y_label = axis_label(&plot.y, yt.exponent);
    let y_at = (PAD + LABEL, 0.5 * (f.top + f.bottom));
    vec![
        text(
            (mid_x, h - PAD - 0.3 * LABEL),
            &x_label,
            LABEL,
            Anchor::Middle,
            false,
        ),
        text(y_at, &y_label, LABEL, Anchor::Middle, true),
        text(
            (0.5 * w, PAD + TITLE),
            &plot.title,
            TITLE,
            Anchor::Middle,
            false,
        ),
    ]
}

/// `name (unit)`, with the power of ten factored out of the tick labels: `k (×10¹¹ N/m)`.
fn axis_label(axis: &AxisSpec, exponent: i32) -> String {
    let factor = if exponent == 0 {
        String::new()
    } else {
        format!("×10{} ", superscript(exponent))
    };
    match (factor.is_empty(), axis.unit.is_empty()) {
        (true, true) => axis.name.clone(),
        _ => format!("{} ({factor}{})", axis.name, axis.unit).replace(" )", ")"),
    }
}

/// An integer in Unicode superscript digits.
fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let digits = n.unsigned_abs().to_string();
    let sign = if n < 0 { "⁻" } else { "" };
    let body: String = digits
        .bytes()
        .map(|b| DIGITS[usize::from(b - b'0')])
        .collect();
    format!("{sign}{body}")
}

/// Every series's lines (broken at failed designs), dots and crosses, in pixels.
fn data_marks(plot: &Plot, f: &Frame) -> Vec<Mark> {
    let mut marks = band_marks(plot, f);
    for (i, s) in plot.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let finite = |p: &&(f64, f64, bool)| p.0.is_finite() && p.1.is_finite();
        for run in s.points.split(|p| !(p.0.is_finite() && p.1.is_finite())) {
            if run.len() > 1 {
                let points = run.iter().map(|p| f.px((p.0, p.1))).collect();
                marks.push(Mark::Line {
                    points,
                    color,
                    width: 2.0,
                });
            }
        }
        for p in s.points.iter().filter(finite) {
            let at = f.px((p.0, p.1));
            marks.push(if p.2 {
                Mark::Cross {
                    at,
                    r: 5.0,
                    color: SEPARATED,
                }
            } else {
                Mark::Dot { at, r: 3.0, color }
            });
        }
    }
    marks
}

/// The bands, under every curve: one polygon per unbroken run, the low ends forward and the
/// high ends back, in the curve's colour, light enough that curves show through.
fn band_marks(plot: &Plot, f: &Frame) -> Vec<Mark> {
    let mut marks = Vec::new();
    for (i, s) in plot.series.iter().enumerate() {
        let whole = |b: &(f64, f64, f64)| b.0.is_finite() && b.1.is_finite() && b.2.is_finite();
        for run in s.band.split(|b| !whole(b)).filter(|r| r.len() > 1) {
            let low = run.iter().map(|b| f.px((b.0, b.1)));
            let high = run.iter().rev().map(|b| f.px((b.0, b.2)));
            marks.push(Mark::Area {
                points: low.chain(high).collect(),
                color: PALETTE[i % PALETTE.len()],
                opacity: BAND_OPACITY,
            });
        }
    }
    marks
}

/// A thin black line.
fn line(points: Vec<(f64, f64)>) -> Mark {
    Mark::Line {
        points,
        color: BLACK,
        width: 1.0,
    }
}

/// A black text.
fn text(at: (f64, f64), text: &str, size: f64, anchor: Anchor, vertical: bool) -> Mark {
    Mark::Text {
        at,
        text: text.to_string(),
        size,
        anchor,
        vertical,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_labels_carry_the_factored_power_of_ten() {
        let axis = AxisSpec {
            name: "stiffness k".into(),
            unit: "N/m".into(),
            scale: Scale::Linear,
        };
        assert_eq!(axis_label(&axis, 11), "stiffness k (×10¹¹ N/m)");
        assert_eq!(axis_label(&axis, -3), "stiffness k (×10⁻³ N/m)");
        assert_eq!(axis_label(&axis, 0), "stiffness k (N/m)");
    }
}
