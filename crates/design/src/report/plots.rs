//! Line plots drawn for a paper: axes with units and round ticks (multiples of π on a phase
//! axis), text of at least 14 px at the default 900×560, a title and an optional smaller
//! subtitle, one series per value of a second parameter, and a legend only when there is
//! something to tell apart, placed where it covers no data. A series is a line through dots (a
//! sweep), a bare or dashed line (a model's curve) or dots with error bars (measurements); a
//! separated design is a cross in its series's colour, so it stays readable which curve it is on.
//! Sweeps and `fit.svg` share this one layout, palette and set of font sizes.

mod legend;
pub mod scene;
pub mod ticks;

use scene::{Anchor, Mark, Rgb, Scene, BLACK};
pub use ticks::Scale;
use ticks::{data_range, ticks, Ticks};

/// How a series is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Style {
    /// A line through a dot at every point (a sweep's curve).
    #[default]
    LineAndDots,
    /// A solid line alone (a model's curve).
    Line,
    /// A dashed line alone (a reference curve, such as the prior model).
    Dashed,
    /// Dots alone, not joined (measurements).
    Dots,
}

/// One curve: its label, (x, y, separated) points, their error bars, the band around it and
/// how it is drawn.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend label (e.g. `100 V`).
    pub label: String,
    /// Points in plot units; a non-finite y (a failed design) breaks the line. A separated
    /// point is drawn as a cross, in any style.
    pub points: Vec<(f64, f64, bool)>,
    /// (x, low, high) in plot units: a shaded band in the curve's colour (a sweep's p05–p95
    /// under uncertainty), empty for none; a non-finite end breaks it.
    pub band: Vec<(f64, f64, f64)>,
    /// Half-heights of the points' error bars in plot units, one per point; empty for none.
    pub errors: Vec<f64>,
    /// Line, dashed line or dots.
    pub style: Style,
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
    /// A second, smaller caption line under the title (what the figure was computed around),
    /// broken into lines where it is wider than the figure; empty for none.
    pub subtitle: String,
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
/// Font sizes in pixels: title, axis labels, tick labels (and legend and subtitle).
const TITLE: f64 = 18.0;
const LABEL: f64 = 16.0;
const TICK: f64 = 14.0;
const SUBTITLE: f64 = TICK;
/// Baseline to baseline of the subtitle's lines, in font sizes.
const LEADING: f64 = 1.4;
/// Outer margin, length of a tick mark, gap between a mark and its label.
const PAD: f64 = 12.0;
const TICK_LEN: f64 = 6.0;
const GAP: f64 = 5.0;
/// Marks in pixels: curve width, dot radius on a curve and alone, cross half-width, error bar
/// width and half-width of its caps.
const CURVE: f64 = 2.0;
const DOT: f64 = 3.0;
const LONE_DOT: f64 = 3.5;
const CROSS: f64 = 5.0;
const ERROR_BAR: f64 = 1.5;
const CAP: f64 = 4.0;

/// Colours of the series, in order.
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
/// Fill opacity of a band.
const BAND_OPACITY: f64 = 0.2;

/// The colour of the `i`-th series.
fn color(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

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
    let subtitle = wrap(&plot.subtitle, w - 2.0 * PAD, SUBTITLE);
    let top = PAD + TITLE * 1.4 + SUBTITLE * LEADING * subtitle.len() as f64;
    let (frame, yt) = full_width_frame(plot, (w, h), top);
    let entries = legend::entries(plot, &PALETTE);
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
    let mut captions = captions(plot, &frame, &xt, &yt, (w, h));
    captions.extend(subtitle_marks(&subtitle, w));
    let mut groups = vec![
        ("grid", grid(&frame, &xt, &yt)),
        ("frame", frame_marks(&frame, &xt, &yt)),
        ("x-ticks", x_tick_labels(&frame, &xt)),
        ("y-ticks", y_tick_labels(&frame, &yt)),
        ("captions", captions),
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

/// The plot area below `top` across the whole width, its ranges the data's, and the y ticks,
/// whose widest label fixes the left margin.
fn full_width_frame(plot: &Plot, (w, h): (f64, f64), top: f64) -> (Frame, Ticks) {
    let bottom = h - (PAD + LABEL * 1.3 + GAP + TICK * 1.2 + TICK_LEN + GAP);
    let yr = data_range(y_extent(plot), 0.05, 0.05);
    let yt = ticks(yr, plot.y.scale, bottom - top, 55.0, &|_| TICK);
    let widest = yt.labels.iter().map(|l| scene::text_width(l, TICK));
    let xs = plot
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0));
    let frame = Frame {
        left: PAD + LABEL * 1.3 + GAP + widest.fold(0.0, f64::max) + TICK_LEN + GAP,
        top,
        right: w - PAD,
        bottom,
        x: data_range(xs, 0.02, 0.0),
        y: yr,
    };
    (frame, yt)
}

/// Every y the plot must show: the points, the ends of their error bars and of the bands.
fn y_extent(plot: &Plot) -> impl Iterator<Item = f64> + '_ {
    plot.series.iter().flat_map(|s| {
        let points = s.points.iter().map(|p| p.1);
        let bars = s.points.iter().zip(&s.errors);
        let bar_ends = bars.flat_map(|(p, e)| [p.1 - e.abs(), p.1 + e.abs()]);
        let band_ends = s.band.iter().flat_map(|b| [b.1, b.2]);
        points.chain(bar_ends).chain(band_ends)
    })
}

/// `text` broken at spaces into lines of at most `width` pixels at `size` px (a single word
/// wider than that keeps a line of its own); none for an empty text.
fn wrap(text: &str, width: f64, size: f64) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split_whitespace() {
        match lines.last_mut() {
            Some(line) if scene::text_width(&format!("{line} {word}"), size) <= width => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

/// The subtitle's lines, centred under the title.
fn subtitle_marks(lines: &[String], w: f64) -> Vec<Mark> {
    let baseline = |k: usize| PAD + TITLE + SUBTITLE * LEADING * (k + 1) as f64;
    let at = |k: usize| (0.5 * w, baseline(k));
    lines
        .iter()
        .enumerate()
        .map(|(k, l)| text(at(k), l, SUBTITLE, Anchor::Middle, false))
        .collect()
}

/// A parameter table's ASCII spelling (`mu`, `0.35 pi rad`, `N*s/m`) typeset for a figure:
/// `μ`, `0.35π rad`, `N·s/m`.
pub fn typeset(text: &str) -> String {
    let words: Vec<String> = text
        .split(' ')
        .map(|w| match w {
            "mu" => "μ".to_string(),
            "phi" => "φ".to_string(),
            "pi" => "π".to_string(),
            w => w.replace('*', "·").replace("^2", "²"),
        })
        .collect();
    words.join(" ").replace(" π rad", "π rad")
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
            dashed: false,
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

/// The data in drawing order: bands, then every series's line (broken at failed designs),
/// then every series's dots, crosses and error bars, so that no curve hides a point.
fn data_marks(plot: &Plot, f: &Frame) -> Vec<Mark> {
    let mut marks = band_marks(plot, f);
    for (i, s) in plot.series.iter().enumerate() {
        marks.extend(curve_marks(s, color(i), f));
    }
    for (i, s) in plot.series.iter().enumerate() {
        marks.extend(point_marks(s, color(i), f));
    }
    marks
}

/// A series's line, one polyline per run of finite points; none for dots alone.
fn curve_marks(s: &Series, color: Rgb, f: &Frame) -> Vec<Mark> {
    if s.style == Style::Dots {
        return Vec::new();
    }
    let runs = s.points.split(|p| !(p.0.is_finite() && p.1.is_finite()));
    runs.filter(|run| run.len() > 1)
        .map(|run| Mark::Line {
            points: run.iter().map(|p| f.px((p.0, p.1))).collect(),
            color,
            width: CURVE,
            dashed: s.style == Style::Dashed,
        })
        .collect()
}

/// A series's error bars (with caps), then its points in its colour: a cross where separated,
/// else a dot (in the styles that have dots).
fn point_marks(s: &Series, color: Rgb, f: &Frame) -> Vec<Mark> {
    let mut marks = Vec::new();
    let finite = |p: &&(f64, f64, bool)| p.0.is_finite() && p.1.is_finite();
    for (p, e) in s.points.iter().zip(&s.errors).filter(|(p, _)| finite(p)) {
        let (x, low) = f.px((p.0, p.1 - e.abs()));
        let high = f.px((p.0, p.1 + e.abs())).1;
        marks.extend(error_bar(x, (low, high), color));
    }
    let r = if s.style == Style::Dots {
        LONE_DOT
    } else {
        DOT
    };
    let dots = matches!(s.style, Style::LineAndDots | Style::Dots);
    for p in s.points.iter().filter(finite) {
        let at = f.px((p.0, p.1));
        if p.2 {
            marks.push(Mark::Cross {
                at,
                r: CROSS,
                color,
            });
        } else if dots {
            marks.push(Mark::Dot { at, r, color });
        }
    }
    marks
}

/// A vertical error bar at pixel column `x` between the pixel rows `ends`, with caps; nothing
/// when an end is not finite (an unknown error).
pub(super) fn error_bar(x: f64, ends: (f64, f64), color: Rgb) -> Vec<Mark> {
    if !(ends.0.is_finite() && ends.1.is_finite()) {
        return Vec::new();
    }
    let (top, bottom) = (ends.0.min(ends.1), ends.0.max(ends.1));
    let bar = |points| Mark::Line {
        points,
        color,
        width: ERROR_BAR,
        dashed: false,
    };
    vec![
        bar(vec![(x, top), (x, bottom)]),
        bar(vec![(x - CAP, top), (x + CAP, top)]),
        bar(vec![(x - CAP, bottom), (x + CAP, bottom)]),
    ]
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
                color: color(i),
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
        dashed: false,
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
    fn a_wide_subtitle_breaks_at_spaces_into_lines_that_fit() {
        let text = "base: presets/prototype.toml (M 30 g, mh 35 g, mv 5 g, μ 0.5)";
        let width = scene::text_width("base: presets/prototype.toml (M", SUBTITLE);
        let lines = wrap(text, width, SUBTITLE);
        assert_eq!(lines.join(" "), text);
        assert!(lines.len() > 1, "{lines:?}");
        for l in &lines {
            assert!(scene::text_width(l, SUBTITLE) <= width, "{l}");
        }
        assert!(wrap("", 100.0, SUBTITLE).is_empty());
    }

    #[test]
    fn table_spellings_are_typeset() {
        assert_eq!(typeset("mu 0.5, b 150 N*s/m"), "μ 0.5, b 150 N·s/m");
        assert_eq!(typeset("phi 0.35 pi rad"), "φ 0.35π rad");
        assert_eq!(typeset("g 9.81 m/s^2, mh 14.7 g"), "g 9.81 m/s², mh 14.7 g");
    }

    #[test]
    fn separated_points_of_one_series_share_its_colour_in_the_legend_too() {
        let series = |label: &str| Series {
            label: label.into(),
            points: vec![(0.0, 0.0, false), (1.0, 1.0, true)],
            ..Series::default()
        };
        let plot = |series| Plot {
            title: "t".into(),
            subtitle: String::new(),
            x: AxisSpec {
                name: "x".into(),
                unit: String::new(),
                scale: Scale::Linear,
            },
            y: AxisSpec {
                name: "y".into(),
                unit: String::new(),
                scale: Scale::Linear,
            },
            series,
            size: DEFAULT_SIZE,
        };
        let legend_cross = |svg: &str| {
            let legend = svg
                .split("<g class=\"legend\">")
                .nth(1)
                .unwrap()
                .to_string();
            let cross = legend.split("<path").nth(1).unwrap().to_string();
            cross.split("stroke=\"").nth(1).unwrap()[..7].to_string()
        };
        let one = line_plot(&plot(vec![series("a")]));
        assert_eq!(legend_cross(&one), "#1f77b4");
        let two = line_plot(&plot(vec![series("a"), series("b")]));
        assert_eq!(legend_cross(&two), "#5a5a5a");
    }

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
