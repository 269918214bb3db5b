//! Axes whose tick labels sit at their values. ratatui spreads x labels evenly over the axis,
//! a slot each, whatever their values: with four labels the second sat near 0.13 of a 0–0.15
//! axis while reading 0.05. So the explorer's charts get empty x labels (which keep the rows for
//! the axis line and the labels) and [`draw_chart`] writes each label centred on the column its
//! value is plotted in. The y labels stay ratatui's: their bounds are their end ticks, and rows
//! are spread as the values are.

use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::Span;
use ratatui::widgets::{Block, Chart};
use ratatui::Frame;
use stickslip_design::report::plots::padded_range;

/// An x axis: its bounds and its ticks (value, label), in ascending order.
#[derive(Clone, Debug, PartialEq)]
pub struct Ticks {
    /// The axis's bounds, as the chart plots them.
    pub bounds: [f64; 2],
    /// Each tick's value and label.
    pub ticks: Vec<(f64, String)>,
}

/// The multiples of ten a tick step may be, times 1, 2, 2.5 or 5.
const MANTISSAS: [f64; 4] = [1.0, 2.0, 2.5, 5.0];

/// Digits after the point that tell ticks `step` apart (2.5 needs one more than 2).
fn decimals(step: f64) -> usize {
    let magnitude = step.log10().floor();
    let two_and_a_half = (step / 10f64.powf(magnitude) - 2.5).abs() < 1e-9;
    (-(magnitude as i64) + i64::from(two_and_a_half)).clamp(0, 12) as usize
}

/// A tick's label: `decimals` after the point, never `-0`.
fn tick_text(value: f64, decimals: usize) -> String {
    let text = format!("{value:.decimals$}");
    if text.starts_with('-') && text.trim_start_matches(['-', '0', '.']).is_empty() {
        text[1..].to_string()
    } else {
        text
    }
}

/// An end of an axis that need not be round: three significant digits, no trailing zeros.
fn end_text(value: f64) -> String {
    let magnitude = value.abs().log10().floor();
    let digits = if magnitude.is_finite() {
        (2.0 - magnitude).clamp(0.0, 12.0) as usize
    } else {
        0
    };
    let text = tick_text(value, digits);
    match text.contains('.') {
        true => text.trim_end_matches('0').trim_end_matches('.').to_string(),
        false => text,
    }
}

/// An axis over `range` padded out to round ticks, 3 to 5 of them when the span allows: its
/// bounds are its end ticks.
pub fn round_ticks(range: (f64, f64)) -> Ticks {
    // Round ticks pad the data already; a flat or empty range gets the plots' padding (and so
    // does one flat but for rounding, whose ticks would need a dozen decimals).
    let flat = range.1 - range.0 <= 1e-9 * range.0.abs().max(range.1.abs());
    let (lo, hi) = if !flat {
        range
    } else {
        padded_range([range.0].into_iter())
    };
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        let ticks = vec![(lo, format!("{lo}")), (hi, format!("{hi}"))];
        return Ticks {
            bounds: [lo, hi],
            ticks,
        };
    }
    let base = 10f64.powf((span / 4.0).log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0, 20.0]
        .into_iter()
        .map(|m| m * base)
        .find(|&st| (hi / st).ceil() - (lo / st).floor() <= 4.0)
        .unwrap_or(20.0 * base);
    let (first, last) = ((lo / step).floor() as i64, (hi / step).ceil() as i64);
    let d = decimals(step);
    let ticks = (first..=last)
        .map(|k| (k as f64 * step, tick_text(k as f64 * step, d)))
        .collect();
    Ticks {
        bounds: [first as f64 * step, last as f64 * step],
        ticks,
    }
}

/// [`round_ticks`] as bounds and labels, for a y axis (ratatui spreads its labels evenly,
/// which is where they belong when the bounds are the end ticks).
pub fn round_axis(range: (f64, f64)) -> ([f64; 2], Vec<String>) {
    let t = round_ticks(range);
    (t.bounds, t.ticks.into_iter().map(|(_, l)| l).collect())
}

/// The column (from 0, as a fraction of a cell) at whose centre `value` is plotted on an axis
/// `width` cells wide: the canvas maps the bounds to the first and the last cell.
fn column(value: f64, bounds: [f64; 2], width: u16) -> f64 {
    let share = (value - bounds[0]) / (bounds[1] - bounds[0]);
    0.5 + share * f64::from(width.saturating_sub(1))
}

/// An axis across exactly `[lo, hi]` (a sweep's range, a trace's span) for a graph `width`
/// cells wide: as many round values as stay a label apart, and the ends where a label of a few
/// digits is their exact value (a label that only rounds its value would not sit where it says).
pub fn spanning(lo: f64, hi: f64, width: u16) -> Ticks {
    if !(hi > lo && (hi - lo).is_finite()) {
        return Ticks {
            bounds: [lo, lo + 1.0],
            ticks: vec![(lo, end_text(lo))],
        };
    }
    let bounds = [lo, hi];
    let magnitude = ((hi - lo).log10().floor()) as i32;
    let steps = (magnitude - 2..=magnitude + 1)
        .flat_map(|e| MANTISSAS.map(|m| m * 10f64.powi(e)))
        .filter(|s| (hi - lo) / s <= 8.0);
    let fitting = steps
        .map(|step| with_ends(lo, hi, step, width))
        .find(|ticks| ticks.len() >= 2 && apart(ticks, bounds, width));
    let ends = [lo, hi].into_iter().filter_map(|v| exact_end(v, hi - lo));
    Ticks {
        bounds,
        ticks: fitting.unwrap_or_else(|| ends.collect()),
    }
}

/// An end's label when a few digits give its value exactly.
fn exact_end(value: f64, span: f64) -> Option<(f64, String)> {
    let text = end_text(value);
    let read: f64 = text.parse().ok()?;
    ((read - value).abs() <= 1e-9 * span).then_some((value, text))
}

/// The multiples of `step` inside `[lo, hi]` and the ends that [`exact_end`] labels, leaving
/// out the multiples that crowd an end.
fn with_ends(lo: f64, hi: f64, step: f64, width: u16) -> Vec<(f64, String)> {
    let d = decimals(step);
    // An end on a multiple of the step is labelled as the ticks are (1.0 beside 0.8, not 1).
    let end = |v: f64| match ((v / step).round() * step - v).abs() <= 1e-9 * (hi - lo) {
        true => Some((v, tick_text(v, d))),
        false => exact_end(v, hi - lo),
    };
    let (lo_end, hi_end) = (end(lo), end(hi));
    let at = |v: f64| column(v, [lo, hi], width);
    let room = |end: &Option<(f64, String)>, t: &(f64, String)| {
        end.as_ref()
            .is_none_or(|e| (at(e.0) - at(t.0)).abs() >= (e.1.len() + t.1.len()) as f64 / 2.0 + 1.0)
    };
    let first = (lo / step).floor() as i64;
    let last = (hi / step).ceil() as i64;
    let interior = (first..=last)
        .map(|k| (k as f64 * step, tick_text(k as f64 * step, d)))
        .filter(|t| t.0 > lo && t.0 < hi && room(&lo_end, t) && room(&hi_end, t));
    let mut ticks: Vec<(f64, String)> = lo_end.clone().into_iter().collect();
    ticks.extend(interior);
    ticks.extend(hi_end);
    ticks
}

/// Whether each label keeps a blank cell to its neighbours.
fn apart(ticks: &[(f64, String)], bounds: [f64; 2], width: u16) -> bool {
    ticks.windows(2).all(|w| {
        let gap = column(w[1].0, bounds, width) - column(w[0].0, bounds, width);
        gap >= (w[0].1.len() + w[1].1.len()) as f64 / 2.0 + 1.0
    })
}

/// Where each label starts: centred on its value's column of a graph from `left`, `width`
/// cells wide, moved inside `inside` when it would stick out, and left out when it would
/// touch the label before it.
pub fn label_cells(ticks: &Ticks, left: u16, width: u16, inside: Rect) -> Vec<(u16, &str)> {
    let mut cells: Vec<(u16, &str)> = Vec::new();
    let mut free_from = inside.left();
    for (value, text) in &ticks.ticks {
        let len = text.chars().count() as u16;
        let centre = f64::from(left) + column(*value, ticks.bounds, width);
        let start = (centre - f64::from(len) / 2.0).round().max(0.0) as u16;
        let start = start.clamp(inside.left(), inside.right().saturating_sub(len));
        if start < free_from || !value.is_finite() {
            continue;
        }
        cells.push((start, text.as_str()));
        free_from = start + len + 1;
    }
    cells
}

/// [`spanning`] for a chart drawn in `inner` (a block's inner area) with these y labels: as
/// wide as its graph, less the margin a label of a few characters needs.
pub fn spanning_for(inner: Rect, y_labels: &[String], lo: f64, hi: f64) -> Ticks {
    let (_, width) = graph_columns(inner, y_labels);
    spanning(lo, hi, width.saturating_sub(3))
}

/// Two empty x labels: ratatui then keeps a row for the x axis and one for its labels, which
/// [`draw_chart`] writes.
pub fn blank_labels() -> Vec<Span<'static>> {
    vec![Span::raw(""), Span::raw("")]
}

/// Draws `chart` (whose x axis has [`blank_labels`] and `x.bounds`, and whose y labels are
/// `y_labels`) in `block`, with `x`'s labels each centred on its value's column. The chart
/// keeps margins so that the end labels fit inside the panel: half the last label on the
/// right, and on the left what the y labels leave short of half the first.
pub fn draw_chart(
    frame: &mut Frame,
    area: Rect,
    block: Block,
    chart: Chart,
    y_labels: &[String],
    x: &Ticks,
) {
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let plot = plot_area(inner, y_labels, x);
    frame.render_widget(chart, plot);
    // ratatui keeps the label row from two rows on (and the axis line from three).
    if plot.height < 2 {
        return;
    }
    let (left, width) = graph_columns(plot, y_labels);
    let row = plot.bottom() - 1;
    for (start, text) in label_cells(x, left, width, inner) {
        frame
            .buffer_mut()
            .set_string(start, row, text, Style::default());
    }
}

/// Where the chart goes inside `inner`: [`draw_chart`]'s margins taken off.
fn plot_area(inner: Rect, y_labels: &[String], x: &Ticks) -> Rect {
    let half = |t: Option<&(f64, String)>| t.map_or(0, |t| t.1.chars().count() as u16 / 2);
    let right = half(x.ticks.last()).min(inner.width / 4);
    let (graph_left, _) = graph_columns(inner, y_labels);
    let left = half(x.ticks.first())
        .saturating_sub(graph_left - inner.left())
        .min(inner.width / 4);
    Rect {
        x: inner.x + left,
        width: inner.width - left - right,
        ..inner
    }
}

/// The first column and the width of the graph ratatui draws in `plot` with these y labels and
/// empty x labels: the widest y label (at most a third of the width), then the y axis line.
pub fn graph_columns(plot: Rect, y_labels: &[String]) -> (u16, u16) {
    let widest = y_labels.iter().map(|l| l.chars().count()).max();
    let mut left = plot.left() + (widest.unwrap_or(0) as u16).min(plot.width / 3);
    if !y_labels.is_empty() && left + 1 < plot.right() {
        left += 1;
    }
    (left, plot.right().saturating_sub(left))
}
