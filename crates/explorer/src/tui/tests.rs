//! The screens as drawn into ratatui's test backend: where the axes' labels sit.

use super::render::{draw, front_axes, Theme};
use crate::app::fields::FIELDS;
use crate::app::fixtures::{fed_app, open_sweep};
use crate::app::App;
use ratatui::backend::TestBackend;
use ratatui::symbols::Marker;
use ratatui::Terminal;
use stickslip_engine::model::Design;

const SIZES: [(u16, u16); 2] = [(80, 24), (120, 40)];

/// The screen as rows of cells (every glyph the explorer draws is one cell wide).
fn grid(app: &App, w: u16, h: u16) -> Vec<Vec<char>> {
    let theme = Theme {
        marker: Marker::Braille,
        color: true,
    };
    let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
    term.draw(|f| draw(f, app, &theme)).unwrap();
    let buf = term.backend().buffer();
    (0..h)
        .map(|y| {
            (0..w)
                .map(|x| buf[(x, y)].symbol().chars().next().unwrap_or(' '))
                .collect()
        })
        .collect()
}

fn text(grid: &[Vec<char>]) -> String {
    let rows = grid.iter().map(|r| r.iter().collect::<String>());
    rows.collect::<Vec<_>>().join("\n")
}

/// An x axis as the screen shows it: the graph's first column and width (from the axis line
/// under it), and each label's first column and text.
#[derive(Debug)]
struct SeenAxis {
    left: usize,
    width: usize,
    labels: Vec<(usize, String)>,
}

/// The x axis of the panel whose title holds `title`: the lowest line of `─` inside the panel
/// (a legend's box lies above it), from the y axis's corner `└` when there is a y axis, and the
/// row under it holds the labels.
fn axis_under(grid: &[Vec<char>], title: &str) -> SeenAxis {
    let wanted: Vec<char> = title.chars().collect();
    let (top, at) = (grid.iter().enumerate())
        .find_map(|(r, row)| Some((r, row.windows(wanted.len()).position(|w| w == wanted)?)))
        .unwrap_or_else(|| panic!("no panel {title:?}:\n{}", text(grid)));
    let row = &grid[top];
    let left = (0..at).rev().find(|&c| row[c] == '┌').unwrap();
    let right = (at..row.len()).find(|&c| row[c] == '┐').unwrap();
    let bottom = (top + 1..grid.len())
        .find(|&r| grid[r][left] == '└')
        .unwrap();
    for r in (top + 1..bottom - 1).rev() {
        let inside = &grid[r][left + 1..right];
        let line = |c: usize| inside[c..].iter().take_while(|&&ch| ch == '─').count();
        let Some(first) = (0..inside.len()).find(|&c| line(c) >= 3) else {
            continue;
        };
        let width = line(first);
        let cells = &grid[r + 1][left + 1..right];
        let mut labels = Vec::new();
        let mut c = 0;
        while c < cells.len() {
            if cells[c] == ' ' {
                c += 1;
                continue;
            }
            let len = cells[c..].iter().take_while(|&&ch| ch != ' ').count();
            labels.push((left + 1 + c, cells[c..c + len].iter().collect()));
            c += len;
        }
        return SeenAxis {
            left: left + 1 + first,
            width,
            labels,
        };
    }
    panic!("no x axis in {title:?}:\n{}", text(grid));
}

/// Each label's centre, mapped back through the axis's bounds, reads its own value within
/// half a cell; the labels lie inside the panel and there are at least `fewest`.
fn assert_centred(grid: &[Vec<char>], title: &str, bounds: [f64; 2], fewest: usize) {
    let axis = axis_under(grid, title);
    let [lo, hi] = bounds;
    let cell = (hi - lo) / (axis.width - 1) as f64;
    assert!(axis.labels.len() >= fewest, "{axis:?}:\n{}", text(grid));
    for (start, label) in &axis.labels {
        let value: f64 = label
            .parse()
            .unwrap_or_else(|_| panic!("{label:?} in {axis:?}"));
        let centre = *start as f64 + label.chars().count() as f64 / 2.0;
        let read = lo + (centre - axis.left as f64 - 0.5) * cell;
        assert!(
            (read - value).abs() <= 0.5 * cell + 1e-9 * (hi - lo),
            "{title}: {label} is centred where {read} is plotted ({:.3} cells off), {axis:?}:\n{}",
            (read - value) / cell,
            text(grid)
        );
    }
}

fn table4_app() -> App {
    fed_app(Design::table4(), "built-in Table 4", 24)
}

/// The Front scatter's P̄ axis: each label where its value is plotted.
#[test]
fn the_front_axis_labels_sit_at_their_values() {
    let app = table4_app();
    let bounds = front_axes(&app).0.bounds;
    for (w, h) in SIZES {
        assert_centred(&grid(&app, w, h), "Front by", bounds, 3);
    }
}

/// The traces' time axis, from 0 to the span.
#[test]
fn the_time_axis_labels_sit_at_their_values() {
    let app = table4_app();
    let bounds = [0.0, app.span() * 1e3];
    for (w, h) in SIZES {
        let g = grid(&app, w, h);
        let title = if w < 100 { "x,u" } else { "x, u" };
        assert_centred(&g, title, bounds, 2);
    }
}

/// The sweep's axis, the field's whole range: its ends and round values between, each where
/// its value is plotted, for fields swept geometrically (M, f) and evenly (φ, μ).
#[test]
fn the_sweep_axis_has_interior_ticks_at_their_values() {
    for field in [0, 3, 4, 6] {
        let mut app = table4_app();
        open_sweep(&mut app, field);
        let s = app.sweep.as_ref().unwrap();
        let unit = FIELDS[field].spec().display();
        let bounds = [s.values[0], s.values[s.values.len() - 1]].map(|v| unit.from_si(v));
        for (w, h) in SIZES {
            assert_centred(&grid(&app, w, h), " Nmin N at", bounds, 3);
        }
    }
}
