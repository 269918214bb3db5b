//! The legend: which entries it has (none for a lone series without separated designs), its
//! size, and the inside corner farthest from the data, if one is clear of it.

use super::scene::{text_width, Anchor, Mark, Rgb, CROSS_STROKE};
use super::{error_bar, Plot, Style, CROSS, CURVE, DOT, LONE_DOT, TICK};

/// One legend line: a sample of the mark and its label.
#[derive(Clone, Debug)]
pub(super) struct Entry {
    sample: Sample,
    label: String,
}

#[derive(Clone, Copy, Debug)]
enum Sample {
    /// A series, drawn in its style, with an error bar when its points have them.
    Series {
        color: Rgb,
        style: Style,
        errors: bool,
    },
    /// Separated designs: a cross, in the colour of their series when they are all on one, else
    /// in grey (each takes its curve's colour).
    Separated(Rgb),
    /// Bands: a shaded box (in grey: each band takes its curve's colour).
    Band,
}

/// The colour of a sample that stands for marks of every series' colour.
const MIXED: Rgb = Rgb(90, 90, 90);

/// Legend text size, row height, inner padding and sample width, in pixels.
const SIZE: f64 = TICK;
const ROW: f64 = 1.5 * SIZE;
const INNER: f64 = 8.0;
const SAMPLE: f64 = 26.0;
/// Least distance between the legend and any data mark, and the distance counted as "far".
const CLEAR: f64 = 4.0;
const FAR: f64 = 30.0;

/// One entry per series when there are several, and one for separated designs when any.
pub(super) fn entries(plot: &Plot, palette: &[Rgb]) -> Vec<Entry> {
    let color = |i: usize| palette[i % palette.len()];
    let mut out = Vec::new();
    if plot.series.len() > 1 {
        for (i, s) in plot.series.iter().enumerate() {
            out.push(Entry {
                sample: Sample::Series {
                    color: color(i),
                    style: s.style,
                    errors: !s.errors.is_empty(),
                },
                label: s.label.clone(),
            });
        }
    }
    if plot.series.iter().any(|s| !s.band.is_empty()) {
        out.push(Entry {
            sample: Sample::Band,
            label: "p05–p95 band".into(),
        });
    }
    let separated: Vec<usize> = (0..plot.series.len())
        .filter(|&i| plot.series[i].points.iter().any(|p| p.2 && p.1.is_finite()))
        .collect();
    let sample = match separated[..] {
        [] => return out,
        [i] => Sample::Separated(color(i)),
        _ => Sample::Separated(MIXED),
    };
    out.push(Entry {
        sample,
        label: "separated (Nₘᵢₙ ≤ 0)".into(),
    });
    out
}

/// Width and height of the legend box.
pub(super) fn size(entries: &[Entry]) -> (f64, f64) {
    let widest = entries
        .iter()
        .map(|e| text_width(&e.label, SIZE))
        .fold(0.0, f64::max);
    (
        2.0 * INNER + SAMPLE + INNER + widest,
        2.0 * INNER + ROW * entries.len() as f64 - (ROW - SIZE),
    )
}

/// The top left corner of the legend in the inside corner of `frame` (left, top, right,
/// bottom) farthest from every data mark, counting any distance beyond [`FAR`] as equal (then
/// upper right, upper left, lower right, lower left in that order); `None` when every corner
/// comes closer than [`CLEAR`] to some mark.
pub(super) fn emptiest_corner(
    data: &[Mark],
    frame: &[f64; 4],
    (w, h): (f64, f64),
) -> Option<(f64, f64)> {
    let [l, t, r, b] = *frame;
    let inset = 10.0;
    let corners = [
        (r - inset - w, t + inset),
        (l + inset, t + inset),
        (r - inset - w, b - inset - h),
        (l + inset, b - inset - h),
    ];
    let mut best: Option<((f64, f64), f64)> = None;
    for at in corners {
        if at.0 < l || at.1 < t {
            continue;
        }
        let rect = [at.0, at.1, at.0 + w, at.1 + h];
        let clearance = data.iter().map(|m| distance(m, &rect)).fold(FAR, f64::min);
        if clearance >= CLEAR && best.is_none_or(|(_, c)| clearance > c) {
            best = Some((at, clearance));
        }
    }
    best.map(|(at, _)| at)
}

/// Distance in pixels from the rectangle (left, top, right, bottom) to the ink of a mark:
/// a line is sampled every pixel along its segments.
pub(super) fn distance(m: &Mark, rect: &[f64; 4]) -> f64 {
    match m {
        Mark::Dot { at, r, .. } => point_distance(*at, rect) - r,
        // Its strokes run to the corners, r·√2 from the centre.
        Mark::Cross { at, r, .. } => {
            let (x, y) = *at;
            let stroke = |a, b| Mark::Line {
                points: vec![a, b],
                color: Rgb(0, 0, 0),
                width: CROSS_STROKE,
                dashed: false,
            };
            let down = stroke((x - r, y - r), (x + r, y + r));
            let up = stroke((x - r, y + r), (x + r, y - r));
            distance(&down, rect).min(distance(&up, rect))
        }
        Mark::Line { points, width, .. } => {
            let d = points
                .windows(2)
                .flat_map(|s| sample_segment(s[0], s[1]))
                .chain(points.first().copied())
                .map(|p| point_distance(p, rect))
                .fold(f64::INFINITY, f64::min);
            d - 0.5 * width
        }
        Mark::Area { points, .. } => {
            let centre = (0.5 * (rect[0] + rect[2]), 0.5 * (rect[1] + rect[3]));
            if inside(centre, points) {
                return 0.0;
            }
            let mut outline = points.clone();
            outline.extend(points.first().copied());
            let edge = Mark::Line {
                points: outline,
                color: Rgb(0, 0, 0),
                width: 0.0,
                dashed: false,
            };
            distance(&edge, rect)
        }
        _ => f64::INFINITY,
    }
}

/// Whether a point lies inside a polygon (even–odd rule).
fn inside(p: (f64, f64), polygon: &[(f64, f64)]) -> bool {
    let mut result = false;
    let n = polygon.len();
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + n - 1) % n]);
        if (a.1 > p.1) != (b.1 > p.1) && p.0 < a.0 + (p.1 - a.1) * (b.0 - a.0) / (b.1 - a.1) {
            result = !result;
        }
    }
    result
}

/// Points every pixel along a segment, its start included.
fn sample_segment(a: (f64, f64), b: (f64, f64)) -> impl Iterator<Item = (f64, f64)> {
    let n = ((b.0 - a.0).hypot(b.1 - a.1).ceil() as usize).clamp(1, 100_000);
    (0..=n).map(move |i| {
        let t = i as f64 / n as f64;
        (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
    })
}

/// Distance from a point to a rectangle (zero inside).
fn point_distance(p: (f64, f64), rect: &[f64; 4]) -> f64 {
    let dx = (rect[0] - p.0).max(p.0 - rect[2]).max(0.0);
    let dy = (rect[1] - p.1).max(p.1 - rect[3]).max(0.0);
    dx.hypot(dy)
}

/// The legend's box, samples and labels with its top left corner at `at`.
pub(super) fn marks(entries: &[Entry], at: (f64, f64), (w, h): (f64, f64)) -> Vec<Mark> {
    let mut out = vec![Mark::Rect {
        xywh: [at.0, at.1, w, h],
        fill: Some(Rgb(255, 255, 255)),
        stroke: Some((Rgb(120, 120, 120), 1.0)),
    }];
    for (i, e) in entries.iter().enumerate() {
        let mid = at.1 + INNER + ROW * i as f64 + 0.5 * SIZE;
        let x = at.0 + INNER;
        let centre = (x + 0.5 * SAMPLE, mid);
        match e.sample {
            Sample::Series {
                color,
                style,
                errors,
            } => out.extend(series_sample(x, centre, color, style, errors)),
            Sample::Separated(color) => out.push(Mark::Cross {
                at: centre,
                r: CROSS,
                color,
            }),
            Sample::Band => out.push(Mark::Area {
                points: vec![
                    (x, mid - 0.4 * SIZE),
                    (x + SAMPLE, mid - 0.4 * SIZE),
                    (x + SAMPLE, mid + 0.4 * SIZE),
                    (x, mid + 0.4 * SIZE),
                ],
                color: MIXED,
                opacity: 0.35,
            }),
        }
        out.push(Mark::Text {
            at: (x + SAMPLE + INNER, mid + 0.36 * SIZE),
            text: e.label.clone(),
            size: SIZE,
            anchor: Anchor::Start,
            vertical: false,
        });
    }
    out
}

/// A series' sample from `x` with its centre at `centre`: the line it is drawn with (solid or
/// dashed), its dot, and an error bar when its points have them.
fn series_sample(x: f64, centre: (f64, f64), color: Rgb, style: Style, errors: bool) -> Vec<Mark> {
    let mid = centre.1;
    let mut out = Vec::new();
    if style != Style::Dots {
        out.push(Mark::Line {
            points: vec![(x, mid), (x + SAMPLE, mid)],
            color,
            width: CURVE,
            dashed: style == Style::Dashed,
        });
    }
    if errors {
        let ends = (mid - 0.45 * SIZE, mid + 0.45 * SIZE);
        out.extend(error_bar(centre.0, ends, color));
    }
    let r = match style {
        Style::LineAndDots => DOT,
        Style::Dots => LONE_DOT,
        Style::Line | Style::Dashed => return out,
    };
    out.push(Mark::Dot {
        at: centre,
        r,
        color,
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cross_reaches_to_its_corners() {
        let cross = Mark::Cross {
            at: (10.0, 10.0),
            r: 5.0,
            color: Rgb(0, 0, 0),
        };
        // The upper left stroke ends at (5, 5), √2 from the box's corner (4, 4), less half the
        // stroke: far closer than the 5 px of a disc of radius 5.
        let d = distance(&cross, &[0.0, 0.0, 4.0, 4.0]);
        assert!((d - (2f64.sqrt() - 0.5 * CROSS_STROKE)).abs() < 1e-9, "{d}");
    }
}
