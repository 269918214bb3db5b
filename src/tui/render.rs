//! One render function per panel. They read a frozen [`App`] and draw into any ratatui backend,
//! so the terminal and the headless tests draw exactly the same frames.

use crate::app::fields::FIELDS;
use crate::app::{App, Focus};
use crate::report::plots::padded_range as bounds;
use ratatui::layout::{Constraint, Direction, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{
    Axis, Block, Borders, Chart, Clear, Dataset, GraphType, Paragraph, Sparkline,
};
use ratatui::Frame;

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

impl Theme {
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
    let bottom = Layout::default()
        .direction(Direction::Horizontal)
        .constraints(if wide {
            vec![
                Constraint::Length(side),
                Constraint::Min(30),
                Constraint::Length(34),
            ]
        } else {
            vec![Constraint::Length(side), Constraint::Min(20)]
        })
        .split(rows[1]);
    design_panel(frame, top[0], app, theme);
    position_panel(frame, traces[0], app, theme);
    normal_force_panel(frame, traces[1], app, theme);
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

fn design_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let focused = app.focus == Focus::Design;
    let mut lines: Vec<Line> = Vec::new();
    for (i, f) in FIELDS.iter().enumerate() {
        let value = app.design.get(f.key).unwrap_or(f64::NAN);
        let chosen = i == app.field;
        let text = match (&app.editing, chosen) {
            (Some(typed), true) => format!("{:<4}[{}] {typed}_", f.label(), f.unit()),
            _ => format!("{:<4}{}", f.label(), f.show(value)),
        };
        let style = if chosen && focused {
            Style::default().add_modifier(Modifier::REVERSED)
        } else if chosen {
            Style::default().add_modifier(Modifier::BOLD)
        } else {
            Style::default()
        };
        lines.push(Line::from(Span::styled(
            format!("{}{text}", if chosen { ">" } else { " " }),
            style,
        )));
    }
    lines.push(Line::from(Span::styled(
        format!(" {}", app.source),
        theme.dim(),
    )));
    let block = Block::default()
        .borders(Borders::ALL)
        .border_style(theme.focus_border(focused))
        .title(" Design ");
    frame.render_widget(Paragraph::new(lines).block(block), area);
}

fn span_text(app: &App) -> String {
    format!("{:.1} ms", app.span() * 1e3)
}

fn position_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let Some(first) = app.samples.front() else {
        let block = Block::default()
            .borders(Borders::ALL)
            .title(" Position x(t), u(t) ");
        frame.render_widget(Paragraph::new("simulating...").block(block), area);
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
    let (lo, hi) = bounds(x.iter().chain(&u).map(|p| p.1));
    let (xlo, xhi) = bounds(x.iter().map(|p| p.1));
    let title = format!(
        " x, u (nm) over {} from {:.2} ms | x {:.0}..{:.0} nm ",
        span_text(app),
        t0 * 1e3,
        xlo,
        xhi
    );
    let datasets = vec![
        Dataset::default()
            .name("x")
            .marker(theme.marker)
            .graph_type(GraphType::Line)
            .style(theme.accent())
            .data(&x),
        Dataset::default()
            .name("u")
            .marker(theme.marker)
            .graph_type(GraphType::Line)
            .style(theme.dim())
            .data(&u),
    ];
    let t_end = x.last().map_or(1.0, |p| p.0.max(1e-9));
    let chart = Chart::new(datasets)
        .block(Block::default().borders(Borders::ALL).title(title))
        .x_axis(
            Axis::default()
                .bounds([0.0, t_end])
                .labels(vec![Span::raw("0"), Span::raw(format!("{t_end:.2} ms"))]),
        )
        .y_axis(Axis::default().bounds([lo, hi]).labels(vec![
            Span::raw(format!("{lo:.0}")),
            Span::raw(format!("{hi:.0}")),
        ]))
        .legend_position(Some(ratatui::widgets::LegendPosition::TopLeft));
    frame.render_widget(chart, area);
}

fn normal_force_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let values: Vec<f64> = app.samples.iter().map(|s| s.normal_force).collect();
    let (lo, hi) = bounds(values.iter().copied());
    let below_zero = values.iter().any(|&n| n <= 0.0);
    let title = format!(
        " N(t){} over {} | min {:.4} max {:.4} N ",
        if below_zero { " LIFT-OFF" } else { "" },
        span_text(app),
        lo,
        hi,
    );
    // One bar per column: the newest samples fill the panel's width.
    let width = area.width.saturating_sub(2) as usize;
    let start = values.len().saturating_sub(width);
    let data: Vec<u64> = values[start..]
        .iter()
        .map(|&n| (((n - lo) / (hi - lo).max(1e-300)) * 100.0).round() as u64 + 1)
        .collect();
    let style = if below_zero {
        theme.bad()
    } else {
        theme.good()
    };
    let spark = Sparkline::default()
        .block(Block::default().borders(Borders::ALL).title(title))
        .data(&data)
        .max(101)
        .style(style);
    frame.render_widget(spark, area);
}

fn figures_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme, with_optimizer: bool) {
    let block = Block::default().borders(Borders::ALL).title(" Figures ");
    let lines: Vec<Line> = match &app.figures {
        None => vec![Line::from("computing...")],
        Some(Err(e)) => vec![Line::from(Span::styled(
            format!("failed: {e}"),
            theme.bad(),
        ))],
        Some(Ok(e)) => {
            let sep = if e.separated {
                Span::styled("SEPARATION", theme.bad())
            } else {
                Span::styled("no separation", theme.good())
            };
            vec![
                Line::from(format!("v    {:.5} mm/s", e.mean_velocity * 1e3)),
                // P̄ is the friction power of Eq. 8; the stacks deliver the input power.
                Line::from(format!("P friction {:.5} mW", e.mean_power * 1e3)),
                Line::from(format!("P input    {:.5} mW", e.input_power * 1e3)),
                Line::from(format!("Nmin {:.4} N", e.min_normal_force)),
                Line::from(vec![Span::raw("     "), sep]),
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
            ]
        }
    };
    let mut lines = lines;
    if with_optimizer {
        let o = &app.optimizer;
        lines.push(Line::from(Span::styled(
            format!(
                "{:.0} ev/s | front {}",
                o.evaluations_per_second, o.front_size
            ),
            theme.accent(),
        )));
    }
    let paragraph = Paragraph::new(lines).block(block);
    // A failure's reason is long: wrapped, so that all of it shows.
    let paragraph = if matches!(app.figures, Some(Err(_))) {
        paragraph.wrap(ratatui::widgets::Wrap { trim: true })
    } else {
        paragraph
    };
    frame.render_widget(paragraph, area);
}

/// `finished`, `running` or `paused`.
fn optimizer_state(o: &crate::app::OptimizerView) -> &'static str {
    if o.generation >= o.generations && o.generations > 0 {
        "finished"
    } else if o.running {
        "running"
    } else {
        "paused"
    }
}

/// The optimizer's status for narrow terminals, in the front panel's title.
fn optimizer_status(app: &App) -> String {
    let o = &app.optimizer;
    format!(
        "gen {}/{} {} | hv {:.4} | ok {}",
        o.generation,
        o.generations,
        optimizer_state(o),
        o.hypervolume,
        o.acceptable
    )
}

/// One layer of the front's scatter plot.
fn scatter<'a>(name: &'a str, marker: Marker, style: Style, data: &'a [(f64, f64)]) -> Dataset<'a> {
    Dataset::default()
        .name(name)
        .marker(marker)
        .graph_type(GraphType::Scatter)
        .style(style)
        .data(data)
}

fn front_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme, with_status: bool) {
    let focused = app.focus == Focus::Front;
    let o = &app.optimizer;
    let pt = |p: &crate::app::FrontPoint| (p.power * 1e3, p.velocity * 1e3);
    let finite = |p: &&crate::app::FrontPoint| p.velocity.is_finite() && p.power.is_finite();
    let infeasible: Vec<(f64, f64)> = o
        .points
        .iter()
        .filter(finite)
        .filter(|p| !p.acceptable)
        .map(pt)
        .collect();
    let feasible: Vec<(f64, f64)> = o
        .points
        .iter()
        .filter(finite)
        .filter(|p| p.acceptable && !p.first_front)
        .map(pt)
        .collect();
    let front: Vec<(f64, f64)> = o
        .points
        .iter()
        .filter(finite)
        .filter(|p| p.acceptable && p.first_front)
        .map(pt)
        .collect();
    let best: Vec<(f64, f64)> = o
        .ranked
        .first()
        .map(|&i| pt(&o.points[i]))
        .into_iter()
        .collect();
    let selected: Vec<(f64, f64)> = app.selected().map(pt).into_iter().collect();
    let shown: Vec<&(f64, f64)> = if front.is_empty() && feasible.is_empty() {
        infeasible.iter().collect()
    } else {
        front.iter().chain(&feasible).collect()
    };
    let (xlo, xhi) = bounds(shown.iter().map(|p| p.0));
    let (ylo, yhi) = bounds(shown.iter().map(|p| p.1));
    let mut title = " Pareto front: v (mm/s) against P (mW) ".to_string();
    if with_status {
        title = format!(" Front | {} ", optimizer_status(app));
    }
    let datasets = vec![
        scatter("separating", Marker::Dot, theme.dim(), &infeasible),
        scatter("feasible", theme.marker, Style::default(), &feasible),
        scatter("front", theme.marker, theme.accent(), &front),
        scatter("selected", Marker::Block, theme.selected(), &selected),
        scatter("best v/P", Marker::Block, theme.best(), &best),
    ];
    let axis_labels =
        |lo: f64, hi: f64| vec![Span::raw(format!("{lo:.3}")), Span::raw(format!("{hi:.3}"))];
    let chart = Chart::new(datasets)
        .block(
            Block::default()
                .borders(Borders::ALL)
                .border_style(theme.focus_border(focused))
                .title(title),
        )
        .x_axis(
            Axis::default()
                .title("P mW")
                .bounds([xlo, xhi])
                .labels(axis_labels(xlo, xhi)),
        )
        .y_axis(
            Axis::default()
                .title("v mm/s")
                .bounds([ylo, yhi])
                .labels(axis_labels(ylo, yhi)),
        )
        .legend_position(Some(ratatui::widgets::LegendPosition::BottomRight))
        .hidden_legend_constraints((Constraint::Ratio(1, 3), Constraint::Ratio(1, 2)));
    frame.render_widget(chart, area);
}

fn optimizer_panel(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let o = &app.optimizer;
    let state = match optimizer_state(o) {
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
            o.front_size, o.acceptable
        )),
        Line::from(format!("hypervolume {:.4}", o.hypervolume)),
    ];
    match app.selected() {
        Some(p) => {
            lines.push(Line::from(Span::styled(
                format!("v/P #{} of {}", app.cursor + 1, o.ranked.len()),
                theme.selected(),
            )));
            lines.push(Line::from(format!(" v {:.4} mm/s", p.velocity * 1e3)));
            lines.push(Line::from(format!(" P {:.4} mW", p.power * 1e3)));
            lines.push(Line::from(format!(" v/P {:.3}", p.velocity / p.power)));
            lines.push(Line::from(format!(
                " mh {:.2} g mv {:.2} g",
                p.x[0] * 1e3,
                p.x[1] * 1e3
            )));
            lines.push(Line::from(format!(
                " f {:.3} kHz phi {:.3}pi",
                p.x[2] * 1e-3,
                p.x[3] / std::f64::consts::PI
            )));
        }
        None => lines.push(Line::from(Span::styled(
            "no acceptable member yet",
            theme.dim(),
        ))),
    }
    let block = Block::default().borders(Borders::ALL).title(" Optimizer ");
    frame.render_widget(Paragraph::new(lines).block(block), area);
}

const KEYS: &str = "? help  q quit  Tab panel  arrows move/step  Enter type  space pause  r restart  b best  a apply  s save  t span  f freeze";

fn status_line(frame: &mut Frame, area: Rect, app: &App, theme: &Theme) {
    let line = match &app.message {
        Some((text, error)) => Line::from(Span::styled(
            text.clone(),
            if *error { theme.bad() } else { theme.accent() },
        )),
        None => Line::from(Span::styled(KEYS, theme.dim())),
    };
    frame.render_widget(Paragraph::new(line), area);
}

fn help_overlay(frame: &mut Frame, area: Rect, theme: &Theme) {
    let text = vec![
        Line::from(Span::styled("stickslip explorer keys", theme.accent())),
        Line::from(""),
        Line::from("Tab / Shift-Tab   switch between Design and Front"),
        Line::from("Up / Down, k / j  move through fields, or the front in v/P order"),
        Line::from("Left / Right, h/l change the field by a small step"),
        Line::from("Shift+arrows, H/L change it by a large step"),
        Line::from("Enter             type a value (Design) or apply the member (Front)"),
        Line::from("a                 apply the selected front member to the simulation"),
        Line::from("b                 jump to the best v/P member"),
        Line::from("space / p         pause or resume the optimizer"),
        Line::from("r                 restart the optimizer around the current design"),
        Line::from("s                 save the design as a preset TOML"),
        Line::from("t / T             longer / shorter sparkline span"),
        Line::from("f                 freeze / unfreeze the sparklines"),
        Line::from("q, Ctrl-C         quit"),
        Line::from(""),
        Line::from(Span::styled("any key closes this help", theme.dim())),
    ];
    let w = 72.min(area.width);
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
