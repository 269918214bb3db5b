//! One render function per panel. They read a frozen [`App`] and draw into any ratatui backend,
//! so the terminal and the headless tests draw exactly the same frames.

use crate::app::fields::{self, Field, FIELDS};
use crate::app::keymap::{bar_entries, keys_text, KEYMAP, KEYS_WIDTH};
use crate::app::study::LIMITS;
use crate::app::sweep::{Sweep, SweepPoint};
use crate::app::{App, Focus, FrontPoint};
pub use crate::tui::axis::round_axis;
use crate::tui::axis::{blank_labels, draw_chart, round_ticks, spanning_for, Ticks};
use ratatui::layout::{Constraint, Direction, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{
    Axis, Block, Borders, Chart, Clear, Dataset, GraphType, Paragraph, Sparkline,
};
use ratatui::Frame;
use stickslip_design::report::plots::padded_range as bounds;
use stickslip_engine::figures::Fig;

/// Smallest terminal the explorer draws in.
pub const MIN_SIZE: (u16, u16) = (60, 18);

/// Colours and markers of the explorer.
#[derive(Clone, Copy, Debug)]
pub struct Theme {
    /// Plot marker.
    pub marker: Marker,
    /// Whether colour is used (off with NO_COLOR).
    pub color: bool,
}

/// The layers of the plots, each with its own glyph when there is no colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layer {
    /// x(t).
    X,
    /// u(t).
    U,
    /// Members that separate or break a constraint.
    Infeasible,
    /// Acceptable members behind the first front.
    Feasible,
    /// Acceptable first-front members.
    Front,
    /// The selected member.
    Selected,
    /// The best v̄/P̄ member.
    Best,
    /// The design on screen.
    Current,
    /// The preset's design.
    Preset,
    /// The horizontal stack's V(t).
    DriveH,
    /// The vertical stack's V(t).
    DriveV,
}

impl Theme {
    /// The glyph of a layer without colour; with colour, the marker (a dot of braille for the
    /// dense layers, a block for the single points).
    pub fn glyph(&self, layer: Layer) -> char {
        match self.layer_marker(layer) {
            Marker::Custom(c) => c,
            Marker::Block => '█',
            Marker::Dot => '•',
            _ => '⣿',
        }
    }

    /// The marker of a layer: distinct glyphs with NO_COLOR, where colour cannot tell them apart.
    pub fn layer_marker(&self, layer: Layer) -> Marker {
        if self.color {
            return match layer {
                Layer::Infeasible => Marker::Dot,
                Layer::Selected | Layer::Best | Layer::Current | Layer::Preset => Marker::Block,
                _ => self.marker,
            };
        }
        Marker::Custom(match layer {
            Layer::X => '*',
            Layer::U => '.',
            Layer::Infeasible => 'x',
            Layer::Feasible => '.',
            Layer::Front => 'o',
            Layer::Selected => '@',
            Layer::Best => '#',
            Layer::Current => '+',
            Layer::Preset => '%',
            // The curve drawn in its channel's letter is its own legend.
            Layer::DriveH => 'h',
            Layer::DriveV => 'v',
        })
    }

    fn fg(&self, c: Color) -> Style {
        if self.color {
            Style::default().fg(c)
        } else {
            Style::default()
        }
    }
    fn accent(&self) -> Style {
        self.fg(Color::Cyan)
    }
    fn dim(&self) -> Style {
        if self.color {
            Style::default().fg(Color::DarkGray)
        } else {
            Style::default().add_modifier(Modifier::DIM)
        }
    }
    fn bad(&self) -> Style {
        self.fg(Color::Red).add_modifier(Modifier::BOLD)
    }
    fn good(&self) -> Style {
        self.fg(Color::Green)
    }
    fn best(&self) -> Style {
        self.fg(Color::Yellow).add_modifier(Modifier::BOLD)
    }
    fn selected(&self) -> Style {
        self.fg(Color::Magenta).add_modifier(Modifier::BOLD)
    }
    fn focus_border(&self, focused: bool) -> Style {
        if focused {
            self.accent().add_modifier(Modifier::BOLD)
        } else {
            Style::default()
        }
    }
}

/// Draws the whole explorer.
pub fn draw(frame: &mut Frame, app: &App, theme: &Theme) {
    let area = frame.area();
    if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
        let text = format!(
            "terminal too small ({}x{}): need {}x{}",
            area.width, area.height, MIN_SIZE.0, MIN_SIZE.1
        );
        frame.render_widget(
            Paragraph::new(text).wrap(ratatui::widgets::Wrap { trim: true }),
            area,
        );
        return;
    }
    let rows = Layout::default()
        .direction(Direction::Vertical)
        .constraints([
            Constraint::Percentage(50),
            Constraint::Min(8),
            Constraint::Length(1),
        ])
        .split(area);
    let side = if area.width >= 100 { 32 } else { 27 };
    let top = Layout::default()
        .direction(Direction::Horizontal)
        .constraints([Constraint::Length(side), Constraint::Min(20)])
        .split(rows[0]);
    let traces = Layout::default()
        .direction(Direction::Vertical)
        .constraints([Constraint::Percentage(55), Constraint::Percentage(45)])
        .split(top[1]);
    let wide = area.width >= 110;
    let figures = figures_width(app, theme, side);
    let bottom = Layout::default()
        .direction(Direction::Horizontal)
        .constraints(if wide {
            vec![
                Constraint::Length(figures),
                Constraint::Min(30),
                Constraint::Length(34),
            ]
        } else {
            vec![Constraint::Length(figures), Constraint::Min(20)]
        })
        .split(rows[1]);
    design_panel(frame, top[0], app, theme);
    match &app.sweep {
        Some(sweep) => sweep_panel(frame, top[1], app, sweep, theme),
        None => {
            position_panel(frame, traces[0], app, theme);
            // The paper's sine needs no picture: its N(t) keeps the whole row.
            if app.design.drive.is_sine() {
                normal_force_panel(frame, traces[1], app, theme);
            } else {
                let preview = if wide { 34 } else { 24 };
                let row = Layout::default()
                    .direction(Direction::Horizontal)
                    .constraints([Constraint::Min(20), Constraint::Length(preview)])
                    .split(traces[1]);
                normal_force_panel(frame, row[0], app, theme);
                drive_panel(frame, row[1], app, theme);
            }
        }
    }
    figures_panel(frame, bottom[0], app, theme, !wide);
    front_panel(frame, bottom[1], app, theme, !wide);
    if wide {
        optimizer_panel(frame, bottom[2], app, theme);
    }
    status_line(frame, rows[2], app, theme);
    if app.show_help {
        help_overlay(frame, area, theme);
    }
}

/// A Design panel line: the cursor mark, and reversed when selected in the focused panel.
fn field_line(text: String, chosen: bool, focused: bool) -> Line<'static> {
    let style = if chosen && focused {
        Style::default().add_modifier(Modifier::REVERSED)
    } else if chosen {
        Style::default().add_modifier(Modifier::BOLD)
    } else {
        Style::default()
    };
    Line::from(Span::styled(
        format!("{}{text}", if chosen { ">" } else { " " }),
        style,
    ))
}

/// Which way v̄ and P̄ move for a +1 % step of field `i`: `v+P-` (up, down), `=` for a change
/// under 0.01 %; nothing until computed.
fn sensitivity_signs(app: &App, i: usize) -> String {
    let sign = |x: f64| match x {
        x if x > 1e-4 => '+',
        x if x < -1e-4 => '-',
        _ => '=',
    };
    match app
        .sensitivity
        .as_ref()
        .and_then(|s| s.get(i).copied().flatten())
    {
        Some((dv, dp)) => format!("v{}P{}", sign(dv), sign(dp)),
        None => String::new(),
    }
}

/// A design field's line: label, value and, for the paper's fields, which way v̄ and P̄ move.
fn design_field_text(app: &App, i: usize, f: &Field) -> String {
    // The waveform's labels (`shape_h`, `Voff_v`) are longer than the paper's symbols.
    let width = if i < FIELDS.len() { 4 } else { 8 };
    match app.editing.as_ref().filter(|_| i == app.field) {
        Some(typed) => format!("{:<width$}[{}] {typed}_", f.label(), f.unit()),
        None => {
            let value = fields::value_of(&app.design, f.key).unwrap_or(f64::NAN);
            let signs = sensitivity_signs(app, i);
            format!("{:<width$}{:<13}{signs}", f.label(), f.show(value))
        }
    }
}

/// The Design panel: the paper's fields, where the design came from, the waveform fields its
/// shapes read, and the Study group's bounds.
fn design_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let focused = app.focus == Focus::Design;
    let shown = app.fields();
    let field = |i: usize| {
        field_line(
            design_field_text(app, i, &shown[i]),
            i == app.field,
            focused,
        )
    };
    let mut lines: Vec<Line> = (0..FIELDS.len()).map(field).collect();
    let edited = if app.edited { ", edited" } else { "" };
    lines.push(Line::from(Span::styled(
        format!(" {}{edited}", app.source),
        theme.dim(),
    )));
    // On a short panel (80x24) the waveform fields and the Study group's bounds fall below the
    // fold until the cursor goes there: a line under the source says how to reach the bounds.
    let inner = area.height.saturating_sub(2) as usize;
    let header_row = lines.len() + 1 + shown.len() - FIELDS.len();
    if header_row >= inner && app.field < FIELDS.len() {
        lines.push(Line::from(Span::styled(
            " Study below: ↑ from M",
            theme.accent(),
        )));
    }
    lines.extend((FIELDS.len()..shown.len()).map(field));
    lines.push(Line::from(Span::styled(
        " Study (live; r restarts)",
        theme.accent(),
    )));
    for (j, l) in LIMITS.iter().enumerate() {
        let i = shown.len() + j;
        let text = match app.editing.as_ref().filter(|_| i == app.field) {
            Some(typed) => format!("{:<9}[{}] {typed}_", l.label(), l.unit()),
            None => format!("{:<9}{}", l.label(), l.show(l.bound(&app.study))),
        };
        lines.push(field_line(text, i == app.field, focused));
    }
    // The selected line stays in view when the panel is short (80x24): past the source line
    // for a waveform field, and the Study header too for a bound.
    let selected_line = match app.field {
        i if i < FIELDS.len() => i,
        i if i < shown.len() => i + 1,
        i => i + 2,
    };
    let scroll = (selected_line + 1).saturating_sub(inner) as u16;
    let block = Block::default()
        .borders(Borders::ALL)
        .border_style(theme.focus_border(focused))
        .title(" Design ");
    frame.render_widget(Paragraph::new(lines).block(block).scroll((scroll, 0)), area);
}

fn span_text(app: &App) -> String {
    format!("{:.1} ms", app.span() * 1e3)
}

/// What the traces show: the steady orbit or the transient from rest.
fn trace_kind(app: &App) -> &'static str {
    if app.from_rest {
        "transient from rest"
    } else {
        "steady orbit"
    }
}

/// The first title that fits a panel `width` wide (the last, shortest, otherwise).
fn fitting(width: u16, titles: impl IntoIterator<Item = String>) -> String {
    let room = width.saturating_sub(2) as usize;
    let mut last = String::new();
    for title in titles {
        if title.chars().count() <= room {
            return title;
        }
        last = title;
    }
    last
}

/// The trace kind in a word, for narrow titles.
fn short_kind(app: &App) -> &'static str {
    if app.from_rest {
        "from rest"
    } else {
        "steady"
    }
}

/// The y labels a graph `rows` high shows: the end labels alone when there are too few rows
/// for all of them to stay apart; none on a single row, where ratatui would write them over
/// each other.
fn fewer_labels(labels: Vec<String>, rows: u16) -> Vec<String> {
    if rows < 2 {
        return Vec::new();
    }
    if labels.len() <= 2 || rows as usize + 2 >= 2 * labels.len() {
        return labels;
    }
    let last = labels.last().cloned().unwrap_or_default();
    vec![labels[0].clone(), last]
}

/// The smallest and largest of the values (the data's own, for titles).
fn extremes(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        })
}

fn labels(texts: Vec<String>) -> Vec<Span<'static>> {
    texts.into_iter().map(Span::raw).collect()
}

fn position_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let Some(first) = app.samples.front() else {
        let block = Block::default()
            .borders(Borders::ALL)
            .title(" Position x(t), u(t) ");
        let text = match &app.figures {
            Some(Err(_)) if !app.from_rest => "no steady orbit: x for the transient from rest",
            _ => "simulating...",
        };
        frame.render_widget(Paragraph::new(text).block(block), area);
        return;
    };
    let (x0, t0) = (first.x, first.t);
    let x: Vec<(f64, f64)> = app
        .samples
        .iter()
        .map(|s| ((s.t - t0) * 1e3, (s.x - x0) * 1e9))
        .collect();
    let u: Vec<(f64, f64)> = app
        .samples
        .iter()
        .map(|s| ((s.t - t0) * 1e3, (s.u - x0) * 1e9))
        .collect();
    let (ylo, yhi) = extremes(x.iter().chain(&u).map(|p| p.1));
    let (xlo, xhi) = extremes(x.iter().map(|p| p.1));
    let (ulo, uhi) = extremes(u.iter().map(|p| p.1));
    let ranges = format!("x {xlo:.1}..{xhi:.1} u {ulo:.1}..{uhi:.1} nm");
    let title = fitting(
        area.width,
        [
            format!(
                " x, u (nm), {} from {:.2} ms | {ranges} ",
                trace_kind(app),
                t0 * 1e3
            ),
            format!(" x,u {} | {ranges} ", short_kind(app)),
        ],
    );
    let datasets = vec![
        Dataset::default()
            .name(format!("x {}", theme.glyph(Layer::X)))
            .marker(theme.layer_marker(Layer::X))
            .graph_type(GraphType::Line)
            .style(theme.accent())
            .data(&x),
        Dataset::default()
            .name(format!("u {}", theme.glyph(Layer::U)))
            .marker(theme.layer_marker(Layer::U))
            .graph_type(GraphType::Line)
            .style(theme.fg(Color::Yellow))
            .data(&u),
    ];
    let (y_bounds, y_labels) = round_axis((ylo, yhi));
    let y_labels = fewer_labels(y_labels, area.height.saturating_sub(4));
    let block = Block::default().borders(Borders::ALL).title(title);
    // The span's whole time, so that its end tick is the span itself.
    let t = spanning_for(block.inner(area), &y_labels, 0.0, app.span() * 1e3);
    let chart = Chart::new(datasets)
        .x_axis(x_axis(&t).title("ms"))
        .y_axis(
            Axis::default()
                .bounds(y_bounds)
                .labels(labels(y_labels.clone())),
        )
        .legend_position(Some(ratatui::widgets::LegendPosition::TopLeft))
        .hidden_legend_constraints((Constraint::Ratio(1, 2), Constraint::Ratio(1, 1)));
    draw_chart(frame, area, block, chart, &y_labels, &t);
}

/// An x axis over `t`'s bounds whose labels [`draw_chart`] writes.
fn x_axis(t: &Ticks) -> Axis<'static> {
    Axis::default().bounds(t.bounds).labels(blank_labels())
}

/// One figure of the sweep: its label, unit factor from SI, and reading.
type SweepFigure = (&'static str, f64, fn(&SweepPoint) -> f64);

const SWEEP_FIGURES: [SweepFigure; 3] = [
    ("v mm/s", 1e3, |p| p.velocity),
    ("P fric mW", 1e3, |p| p.power),
    ("Nmin N", 1.0, |p| p.min_normal_force),
];

/// The sweep panel: v̄, P̄ and N_min along the field, stacked; the selected point (`,` `.`)
/// as a block, separating designs as `x`, the current value as a vertical line.
fn sweep_panel(frame: &mut Frame, area: Rect, app: &App, sweep: &Sweep, theme: &Theme) {
    let f: &Field = &sweep.field;
    let unit = f.spec().display();
    let xs: Vec<f64> = sweep.values.iter().map(|&v| unit.from_si(v)).collect();
    let done = sweep.results.iter().filter(|r| r.is_some()).count();
    let current = unit.from_si(app.design.get(f.key).unwrap_or(f64::NAN));
    // The bottom chart carries the field's axis: a row more, and the two above it no bottom
    // border (the next chart's top closes them), so that even at 80x24 each has two rows.
    let rows = Layout::default()
        .direction(Direction::Vertical)
        .constraints([
            Constraint::Fill(1),
            Constraint::Fill(1),
            Constraint::Length(area.height / 3 + 1),
        ])
        .split(area);
    for (k, (name, scale, read)) in SWEEP_FIGURES.iter().enumerate() {
        let at = |keep: &dyn Fn(&SweepPoint) -> bool| -> Vec<(f64, f64)> {
            sweep
                .results
                .iter()
                .zip(&xs)
                .filter_map(|(r, &x)| match r {
                    Some(Ok(p)) if keep(p) => Some((x, read(p) * scale)),
                    _ => None,
                })
                .collect()
        };
        let curve = at(&|_| true);
        let separating = at(&|p| p.separated);
        let (lo, hi) = extremes(curve.iter().map(|p| p.1));
        let (ys, y_labels) = round_axis((lo, hi));
        let mark = vec![(current, ys[0]), (current, ys[1])];
        let selected: Vec<(f64, f64)> = match &sweep.results[sweep.selected] {
            Some(Ok(p)) => vec![(xs[sweep.selected], read(p) * scale)],
            _ => Vec::new(),
        };
        let value = selected
            .first()
            .map_or("-".to_string(), |p| format!("{:.4}", p.1));
        let title = if k == 0 {
            format!(
                " sweep {} {}/{} | {name} at {}: {value} ",
                f.label(),
                done,
                xs.len(),
                f.show(sweep.values[sweep.selected])
            )
        } else {
            format!(
                " {name} at {}: {value} ",
                f.show(sweep.values[sweep.selected])
            )
        };
        let datasets = vec![
            Dataset::default()
                .data(&mark)
                .graph_type(GraphType::Line)
                .marker(Marker::Dot)
                .style(theme.good()),
            Dataset::default()
                .data(&curve)
                .graph_type(GraphType::Line)
                .marker(theme.marker)
                .style(theme.accent()),
            Dataset::default()
                .data(&separating)
                .graph_type(GraphType::Scatter)
                .marker(Marker::Custom('x'))
                .style(theme.bad()),
            Dataset::default()
                .data(&selected)
                .graph_type(GraphType::Scatter)
                .marker(Marker::Block)
                .style(theme.selected()),
        ];
        let (lo, hi) = (xs[0], xs[xs.len() - 1]);
        if k < 2 {
            let y_labels = fewer_labels(y_labels, rows[k].height.saturating_sub(1));
            let y_axis = Axis::default().bounds(ys).labels(labels(y_labels));
            let block = Block::default()
                .borders(Borders::TOP | Borders::LEFT | Borders::RIGHT)
                .title(title);
            let chart = Chart::new(datasets)
                .block(block)
                .x_axis(Axis::default().bounds([lo, hi]))
                .y_axis(y_axis);
            frame.render_widget(chart, rows[k]);
            continue;
        }
        // The bottom chart's axis: the field's range, its ends and round values between.
        let y_labels = fewer_labels(y_labels, rows[k].height.saturating_sub(4));
        let y_axis = Axis::default().bounds(ys).labels(labels(y_labels.clone()));
        let block = Block::default().borders(Borders::ALL).title(title);
        let t = spanning_for(block.inner(rows[k]), &y_labels, lo, hi);
        let unit = format!("{} {}", f.label(), f.unit()).trim_end().to_string();
        let chart = Chart::new(datasets)
            .x_axis(x_axis(&t).title(unit))
            .y_axis(y_axis);
        draw_chart(frame, rows[k], block, chart, &y_labels, &t);
    }
}

/// The V(t) preview: both stacks' voltage over one period from a period boundary, the
/// engine's waveforms ([`crate::app::drive::voltages`]), each curve in its channel's colour
/// (its letter with NO_COLOR) as the title names them. With room for it, an axis of t/T
/// (0 to 1: the title says it is one period).
fn drive_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let [h, v] = crate::app::drive::voltages(&app.design);
    let (lo, hi) = extremes(h.iter().chain(&v).map(|p| p.1));
    let (ys, y_labels) = round_axis((lo, hi));
    let rows = area.height.saturating_sub(2);
    let with_axis = rows >= 6;
    let y_labels = fewer_labels(y_labels, rows.saturating_sub(if with_axis { 2 } else { 0 }));
    let (h_style, v_style) = (theme.accent(), theme.fg(Color::Yellow));
    // The legend is the title's channel letters, in their curves' styles.
    let head = fitting(
        area.width.saturating_sub(4),
        [
            " V (V) over one period: ".to_string(),
            " V(t): ".to_string(),
        ],
    );
    let title = Line::from(vec![
        Span::raw(head),
        Span::styled("h", h_style),
        Span::raw(" "),
        Span::styled("v", v_style),
        Span::raw(" "),
    ]);
    let curve = |data, layer, style| {
        Dataset::default()
            .marker(theme.layer_marker(layer))
            .graph_type(GraphType::Line)
            .style(style)
            .data(data)
    };
    // The horizontal curve on top: it is the one a stick-slip drive shapes.
    let datasets = vec![
        curve(&v, Layer::DriveV, v_style),
        curve(&h, Layer::DriveH, h_style),
    ];
    let y_axis = Axis::default().bounds(ys).labels(labels(y_labels.clone()));
    let block = Block::default().borders(Borders::ALL).title(title);
    if !with_axis {
        let chart = Chart::new(datasets)
            .block(block)
            .x_axis(Axis::default().bounds([0.0, 1.0]))
            .y_axis(y_axis);
        frame.render_widget(chart, area);
        return;
    }
    let t = spanning_for(block.inner(area), &y_labels, 0.0, 1.0);
    let chart = Chart::new(datasets).x_axis(x_axis(&t)).y_axis(y_axis);
    draw_chart(frame, area, block, chart, &y_labels, &t);
}

/// The N(t) panel's warning: LIFT-OFF when the steady state separates (the figures say so),
/// "transient dip" when only the samples shown dip to zero or below.
fn lift_off(app: &App, values: &[f64]) -> Option<&'static str> {
    if matches!(&app.figures, Some(Ok(e)) if e.separated) {
        Some("LIFT-OFF")
    } else if values.iter().any(|&n| n <= 0.0) {
        Some("transient dip")
    } else {
        None
    }
}

fn normal_force_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let values: Vec<f64> = app.samples.iter().map(|s| s.normal_force).collect();
    let (lo, hi) = extremes(values.iter().copied());
    let warning = lift_off(app, &values);
    let warn = warning.map(|w| format!(" {w}")).unwrap_or_default();
    let title = if values.is_empty() {
        format!(" N(t), {} ", trace_kind(app))
    } else {
        let extremes = format!("min {lo:.4} max {hi:.4} N");
        fitting(
            area.width,
            [
                format!(
                    " N(t){warn}, {} over {} | {extremes} ",
                    trace_kind(app),
                    span_text(app)
                ),
                format!(" N(t){warn} {} | {extremes} ", short_kind(app)),
                // Beside the V(t) preview at 80 columns.
                format!(" N(t){warn} {lo:.4}..{hi:.4} N "),
            ],
        )
    };
    // One bar per column: the newest samples fill the panel's width.
    let width = area.width.saturating_sub(2) as usize;
    let start = values.len().saturating_sub(width);
    let (blo, bhi) = bounds([lo, hi].into_iter());
    let data: Vec<u64> = values[start..]
        .iter()
        .map(|&n| (((n - blo) / (bhi - blo).max(1e-300)) * 100.0).round() as u64 + 1)
        .collect();
    let style = match warning {
        Some("LIFT-OFF") => theme.bad(),
        Some(_) => theme.best(),
        None => theme.good(),
    };
    let spark = Sparkline::default()
        .block(Block::default().borders(Borders::ALL).title(title))
        .data(&data)
        .max(101)
        .style(style);
    frame.render_widget(spark, area);
}

/// On a narrow terminal, with the Front focused, the selected member in place of the figures
/// (there is no Optimizer panel to show it).
fn selected_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let title = format!(
        " #{} of {} by {} ",
        app.cursor + 1,
        app.ordered.len(),
        app.order.name()
    );
    let block = Block::default()
        .borders(Borders::ALL)
        .title(Span::styled(title, theme.selected()));
    let lines: Vec<Line> = match app.selected() {
        Some(p) => member_lines(app, p, 1)
            .into_iter()
            .map(Line::from)
            .collect(),
        None => vec![Line::from(Span::styled(app.no_member_text(), theme.dim()))],
    };
    frame.render_widget(Paragraph::new(lines).block(block), area);
}

/// The Figures panel's figure lines: the figure (whose row of the table gives its unit), its
/// label on screen, and the decimals of its value and of its p05…p95 range.
pub const FIGURE_LINES: [(Fig, &str, usize); 4] = [
    (Fig::MeanVelocity, "v   ", 5),
    (Fig::MeanPower, "P friction", 5),
    (Fig::InputPower, "P input   ", 5),
    (Fig::MinNormalForce, "Nmin", 4),
];

/// Width of the Figures panel with robust figures, enough for `P friction 0.07310 mW` and a
/// range such as `0.07010…0.08012` beside it; wider when the figures need it.
const ROBUST_PANEL: u16 = 39;

/// A figure's SI value in its display unit, `decimals` after the point.
fn shown(id: Fig, si: f64, decimals: usize) -> String {
    let value = id.figure().quantity.display().from_si(si);
    format!("{value:.decimals$}")
}

/// The stacks' RMS currents, horizontal then vertical, in the figure's display unit: what an
/// amplifier must deliver.
fn current_text(e: &stickslip_engine::metrics::Evaluation) -> String {
    let (h, v) = (Fig::HorizontalRmsCurrent, Fig::VerticalRmsCurrent);
    let unit = h.figure().quantity.display().symbol;
    format!(
        "Irms h {} v {} {unit}",
        shown(h, h.figure().of(e), 3),
        shown(v, v.figure().of(e), 3)
    )
}

/// A figure line of the panel: label, value and unit.
fn figure_text(
    e: &stickslip_engine::metrics::Evaluation,
    (id, label, decimals): (Fig, &str, usize),
) -> String {
    let f = id.figure();
    let unit = f.quantity.display().symbol;
    format!("{label} {} {unit}", shown(id, f.of(e), decimals))
}

/// What the robust column says beside figure line `i` (the separation line is `i == 4`).
fn robust_cell(app: &App, i: usize, theme: &Theme) -> Option<Span<'static>> {
    let panel = app.robust.as_ref()?;
    let r = match &panel.result {
        None => return (i == 0).then(|| Span::styled("computing…", theme.dim())),
        Some(Err(_)) => return (i == 0).then(|| Span::styled("failed (below)", theme.bad())),
        Some(Ok(r)) => r,
    };
    let Some(&(key, _, decimals)) = FIGURE_LINES.get(i) else {
        let p = r.separation_probability;
        let style = if p > 0.0 { theme.bad() } else { theme.good() };
        return Some(Span::styled(format!("P(sep) {:.1}%", p * 100.0), style));
    };
    let text = match r.stats(key) {
        Some(s) => format!(
            "{}…{}",
            shown(key, s.p05, decimals),
            shown(key, s.p95, decimals)
        ),
        None => "-".to_string(),
    };
    Some(Span::raw(text))
}

/// The panel's title: with robust figures, what their column is and how many samples it has.
fn figures_title(app: &App) -> String {
    match app.robust.as_ref().map(|p| &p.result) {
        None => " Figures ".to_string(),
        Some(None) => " Figures | robust: computing… ".to_string(),
        Some(Some(Err(_))) => " Figures | robust: failed ".to_string(),
        Some(Some(Ok(r))) if r.failed > 0 => format!(
            " Figures | p05…p95, {} of {} samples ",
            r.samples - r.failed,
            r.samples
        ),
        Some(Some(Ok(r))) => format!(" Figures | p05…p95, {} samples ", r.samples),
    }
}

/// The figures of an evaluation, with the robust column beside the first five lines when the
/// explorer has an uncertainty.
fn evaluation_lines(
    app: &App,
    e: &stickslip_engine::metrics::Evaluation,
    theme: &Theme,
) -> Vec<Line<'static>> {
    let sep = if e.separated {
        Span::styled("SEPARATION", theme.bad())
    } else {
        Span::styled("no separation", theme.good())
    };
    let mut heads: Vec<Vec<Span<'static>>> = FIGURE_LINES
        .iter()
        .map(|&l| vec![Span::raw(figure_text(e, l))])
        .collect();
    heads.push(vec![Span::raw("     "), sep]);
    if app.robust.is_some() {
        let column = heads.iter().map(|h| spans_width(h)).max().unwrap_or(0) + 1;
        for (i, head) in heads.iter_mut().enumerate() {
            if let Some(cell) = robust_cell(app, i, theme) {
                head.push(Span::raw(" ".repeat(column - spans_width(head))));
                head.push(cell);
            }
        }
    }
    let mut lines: Vec<Line<'static>> = heads.into_iter().map(Line::from).collect();
    lines.extend([
        Line::from(match e.ratio() {
            Some(r) => format!("v/P  {r:.4} (mm/s)/mW"),
            None => "v/P  - (needs v > 0)".to_string(),
        }),
        Line::from(format!(
            "stick M {:.0}% mh {:.0}%",
            e.stick_share_main * 100.0,
            e.stick_share_aux * 100.0
        )),
        Line::from(Span::styled(
            format!("steady after {} periods", e.settle_periods),
            theme.dim(),
        )),
    ]);
    lines
}

fn spans_width(spans: &[Span]) -> usize {
    spans.iter().map(Span::width).sum()
}

/// The Figures panel's lines (the optimizer's rate and front size last on narrow terminals).
fn figures_lines(app: &App, theme: &Theme, with_optimizer: bool) -> Vec<Line<'static>> {
    let mut lines: Vec<Line> = match &app.figures {
        None => vec![Line::from("computing...")],
        Some(Err(e)) => vec![Line::from(Span::styled(
            format!("failed: {e}"),
            theme.bad(),
        ))],
        Some(Ok(e)) => evaluation_lines(app, e, theme),
    };
    if with_optimizer {
        let o = &app.optimizer;
        let text = if app.optimizer_enabled {
            format!(
                "{:.0} ev/s | front {}",
                o.evaluations_per_second, o.front_size
            )
        } else {
            "optimizer off".to_string()
        };
        lines.push(Line::from(Span::styled(text, theme.accent())));
    }
    // Last, so that a short panel (80×24) drops it before anything above.
    if let Some(Ok(e)) = &app.figures {
        lines.push(Line::from(current_text(e)));
    }
    lines
}

/// The Figures panel's width: the side column's, or with robust figures wide enough for the
/// figure lines and a range beside each (at least [`ROBUST_PANEL`], so that it keeps its
/// width from design to design).
fn figures_width(app: &App, theme: &Theme, side: u16) -> u16 {
    match (&app.robust, &app.figures) {
        (None, _) => side,
        (Some(_), Some(Ok(_))) => {
            let lines = figures_lines(app, theme, false);
            let widest = lines.iter().map(Line::width).max().unwrap_or(0) + 2;
            (widest as u16).max(ROBUST_PANEL).max(side)
        }
        (Some(_), _) => ROBUST_PANEL.max(side),
    }
}

fn figures_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme, with_optimizer: bool) {
    if with_optimizer && app.focus == Focus::Front {
        return selected_panel(frame, area, app, theme);
    }
    let block = Block::default()
        .borders(Borders::ALL)
        .title(figures_title(app));
    let paragraph = Paragraph::new(figures_lines(app, theme, with_optimizer)).block(block);
    // A failure's reason is long: wrapped, so that all of it shows.
    let paragraph = if matches!(app.figures, Some(Err(_))) {
        paragraph.wrap(ratatui::widgets::Wrap { trim: true })
    } else {
        paragraph
    };
    frame.render_widget(paragraph, area);
}

/// `finished`, `running` or `paused`.
fn optimizer_state(app: &App) -> &'static str {
    let o = &app.optimizer;
    if !app.optimizer_enabled {
        "off"
    } else if o.generation >= o.generations && o.generations > 0 {
        "finished"
    } else if o.running {
        "running"
    } else {
        "paused"
    }
}

/// The optimizer's status for narrow terminals, in the front panel's title: its parts, most
/// important first, so that a narrow title drops the last ones whole rather than cut a number.
fn optimizer_status(app: &App) -> Vec<String> {
    let o = &app.optimizer;
    if !app.optimizer_enabled {
        return vec!["optimizer off".to_string()];
    }
    vec![
        format!(
            "gen {}/{} {}",
            o.generation,
            o.generations,
            optimizer_state(app)
        ),
        format!("ok {}", app.acceptable_count()),
        format!("hv {:.4}", o.hypervolume),
    ]
}

/// One layer of the front's scatter plot.
fn scatter(name: String, marker: Marker, style: Style, data: &[(f64, f64)]) -> Dataset<'_> {
    Dataset::default()
        .name(name)
        .marker(marker)
        .graph_type(GraphType::Scatter)
        .style(style)
        .data(data)
}

/// The scatter's point of a member: (P̄ friction in mW, v̄ in mm/s).
fn point(p: &FrontPoint) -> (f64, f64) {
    (p.power * 1e3, p.velocity * 1e3)
}

/// The front's title in a panel `width` wide: with the status, as many of its parts as fit.
fn front_title(app: &App, with_status: bool, width: u16) -> String {
    let order = app.order.name();
    if !with_status {
        return format!(" Front by {order}: v (mm/s) against P fric (mW) ");
    }
    let parts = optimizer_status(app);
    let room = width.saturating_sub(2) as usize;
    (1..=parts.len())
        .rev()
        .map(|n| format!(" Front by {order} | {} ", parts[..n].join(" | ")))
        .find(|t| t.chars().count() <= room)
        .unwrap_or_else(|| format!(" Front by {order} "))
}

/// The scatter's layers of members: those that separate or break a bound, acceptable ones
/// behind the first front, and acceptable first-front ones.
fn member_layers(app: &App) -> [Vec<(f64, f64)>; 3] {
    let finite = |p: &&FrontPoint| p.velocity.is_finite() && p.power.is_finite();
    let layer = |keep: &dyn Fn(&FrontPoint) -> bool| -> Vec<(f64, f64)> {
        let points = app.optimizer.points.iter().filter(finite);
        points.filter(|p| keep(p)).map(point).collect()
    };
    [
        layer(&|p| !app.acceptable(p)),
        layer(&|p| app.acceptable(p) && !p.first_front),
        layer(&|p| app.acceptable(p) && p.first_front),
    ]
}

/// The scatter's P̄ axis and v̄ axis (bounds, labels): round ticks around the acceptable
/// members, or around all of them while none is acceptable.
pub fn front_axes(app: &App) -> (Ticks, ([f64; 2], Vec<String>)) {
    let [infeasible, feasible, front] = member_layers(app);
    let shown: Vec<&(f64, f64)> = if front.is_empty() && feasible.is_empty() {
        infeasible.iter().collect()
    } else {
        front.iter().chain(&feasible).collect()
    };
    (
        round_ticks(extremes(shown.iter().map(|p| p.0))),
        round_axis(extremes(shown.iter().map(|p| p.1))),
    )
}

fn front_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme, with_status: bool) {
    let focused = app.focus == Focus::Front;
    let [infeasible, feasible, front] = member_layers(app);
    let best_point = app.best().map(point);
    let best: Vec<(f64, f64)> = best_point.into_iter().collect();
    let selected: Vec<(f64, f64)> = app.selected().map(point).into_iter().collect();
    let current: Vec<(f64, f64)> = match &app.figures {
        Some(Ok(e)) => vec![(e.mean_power * 1e3, e.mean_velocity * 1e3)],
        _ => Vec::new(),
    };
    let preset: Vec<(f64, f64)> = app.preset_point.into_iter().collect();
    let (x, (ys, y_labels)) = front_axes(app);
    let xs = x.bounds;
    // The paper's Fig. 10 selection line: constant v̄/P̄ through the best member.
    let line: Vec<(f64, f64)> = best_point
        .filter(|b| b.0 > 0.0)
        .map(|(bp, bv)| vec![(xs[0], bv / bp * xs[0]), (xs[1], bv / bp * xs[1])])
        .unwrap_or_default();
    let named = |name: &str, l: Layer| format!("{name} {}", theme.glyph(l));
    let mut datasets = vec![
        Dataset::default()
            .name("v/P line •")
            .data(&line)
            .graph_type(GraphType::Line)
            .marker(Marker::Dot)
            .style(theme.fg(Color::Yellow)),
        scatter(
            named("infeasible", Layer::Infeasible),
            theme.layer_marker(Layer::Infeasible),
            theme.dim(),
            &infeasible,
        ),
        scatter(
            named("feasible", Layer::Feasible),
            theme.layer_marker(Layer::Feasible),
            Style::default(),
            &feasible,
        ),
        scatter(
            named("front", Layer::Front),
            theme.layer_marker(Layer::Front),
            theme.accent(),
            &front,
        ),
        scatter(
            named("preset", Layer::Preset),
            theme.layer_marker(Layer::Preset),
            theme.dim(),
            &preset,
        ),
        scatter(
            named("design", Layer::Current),
            theme.layer_marker(Layer::Current),
            theme.good(),
            &current,
        ),
        scatter(
            named("selected", Layer::Selected),
            theme.layer_marker(Layer::Selected),
            theme.selected(),
            &selected,
        ),
        scatter(
            named("best v/P", Layer::Best),
            theme.layer_marker(Layer::Best),
            theme.best(),
            &best,
        ),
    ];
    if line.is_empty() {
        datasets.remove(0);
    }
    let block = Block::default()
        .borders(Borders::ALL)
        .border_style(theme.focus_border(focused))
        .title(front_title(app, with_status, area.width));
    let y_labels = fewer_labels(y_labels, area.height.saturating_sub(4));
    let chart = Chart::new(datasets)
        .x_axis(x_axis(&x).title("P fric mW"))
        .y_axis(
            Axis::default()
                .title("v mm/s")
                .bounds(ys)
                .labels(labels(y_labels.clone())),
        )
        .legend_position(Some(ratatui::widgets::LegendPosition::BottomRight))
        .hidden_legend_constraints((Constraint::Ratio(1, 2), Constraint::Ratio(3, 4)));
    draw_chart(frame, area, block, chart, &y_labels, &x);
}

fn optimizer_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let block = Block::default().borders(Borders::ALL).title(" Optimizer ");
    if !app.optimizer_enabled {
        let text = Span::styled("optimizer off (--no-optimizer)", theme.dim());
        frame.render_widget(Paragraph::new(Line::from(text)).block(block), area);
        return;
    }
    let o = &app.optimizer;
    let state = match optimizer_state(app) {
        "finished" => Span::styled("finished", theme.good()),
        "running" => Span::styled("running", theme.accent()),
        other => Span::styled(other, theme.best()),
    };
    let mut lines = vec![
        Line::from(vec![
            Span::raw(format!("gen {}/{} ", o.generation, o.generations)),
            state,
        ]),
        Line::from(format!("{:.0} evaluations/s", o.evaluations_per_second)),
        Line::from(format!(
            "front {} | acceptable {}",
            o.front_size,
            app.acceptable_count()
        )),
        Line::from(format!("hypervolume {:.4}", o.hypervolume)),
    ];
    match app.selected() {
        Some(p) => {
            lines.push(Line::from(Span::styled(
                format!(
                    "#{} of {} by {}",
                    app.cursor + 1,
                    app.ordered.len(),
                    app.order.name()
                ),
                theme.selected(),
            )));
            lines.extend(member_lines(app, p, 2).into_iter().map(Line::from));
        }
        None => lines.push(Line::from(Span::styled(app.no_member_text(), theme.dim()))),
    }
    frame.render_widget(Paragraph::new(lines).block(block), area);
}

/// The selected member's figures and its variables, `per_line` to a line.
fn member_lines(app: &App, p: &FrontPoint, per_line: usize) -> Vec<String> {
    let mut lines = vec![
        format!(" v {:.5} mm/s", p.velocity * 1e3),
        format!(" P fric {:.5} mW", p.power * 1e3),
        format!(" P in {:.5} mW", p.input_power * 1e3),
        format!(" Nmin {:.4} N", p.min_normal_force),
        format!(" v/P {:.4} (mm/s)/mW", p.velocity / p.power),
    ];
    let shown: Vec<String> = app
        .study
        .variables
        .iter()
        .zip(&p.x)
        .map(|(v, &x)| {
            let unit = v.spec.display();
            format!("{} {:.4} {}", v.spec.label, unit.from_si(x), unit.symbol)
        })
        .collect();
    lines.extend(
        shown
            .chunks(per_line)
            .map(|pair| format!(" {}", pair.join(" "))),
    );
    lines
}

/// As many key bar entries as fit in `width`, in the keymap's order.
pub fn key_bar(width: usize) -> String {
    let mut bar = String::new();
    for entry in bar_entries() {
        let sep = if bar.is_empty() { "" } else { "  " };
        if bar.chars().count() + sep.len() + entry.chars().count() > width {
            break;
        }
        bar.push_str(sep);
        bar.push_str(&entry);
    }
    bar
}

fn status_line(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let line = match &app.message {
        Some((text, error)) => Line::from(Span::styled(
            text.clone(),
            if *error { theme.bad() } else { theme.accent() },
        )),
        None => Line::from(Span::styled(key_bar(area.width as usize), theme.dim())),
    };
    frame.render_widget(Paragraph::new(line), area);
}

/// The help: one line per binding of the keymap, in two columns when one does not fit.
fn help_overlay(frame: &mut Frame, area: Rect, theme: &Theme) {
    let entries: Vec<String> = KEYMAP
        .iter()
        .map(|b| format!("{:<KEYS_WIDTH$} {}", keys_text(b), b.help))
        .collect();
    let rows_free = area.height.saturating_sub(4) as usize;
    let columns = if entries.len() > rows_free { 2 } else { 1 };
    let per_column = entries.len().div_ceil(columns);
    let col_width = entries.iter().map(|e| e.chars().count()).max().unwrap_or(0) + 2;
    let mut text = vec![Line::from(Span::styled(
        "stickslip explorer keys (any key closes)",
        theme.accent(),
    ))];
    for row in 0..per_column {
        let line: String = (0..columns)
            .filter_map(|c| entries.get(c * per_column + row))
            .map(|e| format!("{e:<col_width$}"))
            .collect();
        text.push(Line::from(line.trim_end().to_string()));
    }
    let w = ((col_width * columns) as u16 + 2).min(area.width);
    let h = (text.len() as u16 + 2).min(area.height);
    let rect = Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    );
    frame.render_widget(Clear, rect);
    frame.render_widget(
        Paragraph::new(text).block(Block::default().borders(Borders::ALL).title(" Help ")),
        rect,
    );
}
