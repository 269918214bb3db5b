//! The explorer without a terminal: rendered screens (insta snapshots), tiny sizes, and the real
//! workers driven by key messages.

use ratatui::backend::TestBackend;
use ratatui::symbols::Marker;
use ratatui::Terminal;
use std::sync::Arc;
use std::time::Duration;
use stickslip::app::workers::{view_of, Headless, OptimizerOptions};
use stickslip::app::{App, Key, Msg, OptimizerView, SAMPLES_PER_SPAN};
use stickslip::dynamics::Start;
use stickslip::optimize::{Nsga2, Settings};
use stickslip::study::problem::{Formulation, StudyProblem};
use stickslip::tui::render::{draw, Theme};
use stickslip::Design;

const THEME: Theme = Theme {
    marker: Marker::Braille,
    color: true,
};

/// An explorer fed with deterministic results: figures, a span of samples and a small
/// optimizer run, as the workers would send them.
fn fed_app() -> App {
    let design = Design::table4();
    let (mut app, _) = App::new(design, "built-in Table 4");
    let eval = stickslip::evaluate(&design).unwrap();
    app.update(Msg::Figures {
        version: 0,
        result: Ok(eval),
    });
    let samples = stickslip::trace::time_response(
        &design,
        Start::Rest,
        app.span(),
        SAMPLES_PER_SPAN as f64 / app.span(),
    )
    .unwrap();
    app.update(Msg::Samples {
        version: 0,
        samples,
    });
    app.update(Msg::Optimizer(small_run_view(&design)));
    app
}

fn small_run_view(design: &Design) -> OptimizerView {
    let problem = Arc::new(StudyProblem::formulated(*design, Formulation::Constrained));
    let settings = Settings {
        population: 24,
        mutation_rate: 0.02,
        crossover_rate: 0.9,
        crossover_eta: 20.0,
        mutation_eta: 20.0,
        seed: 1,
    };
    let mut e = Nsga2::new(problem, settings);
    for _ in 0..3 {
        e.step();
    }
    let mut view = view_of(&e, 200, 5000.0, true);
    view.hypervolume = 0.5;
    view
}

fn render(app: &App, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
    term.draw(|f| draw(f, app, &THEME)).unwrap();
    term
}

fn screen_text(term: &Terminal<TestBackend>) -> String {
    stickslip::fixtures::buffer_text(term.backend().buffer())
}

#[test]
fn snapshot_80x24() {
    insta::assert_snapshot!(render(&fed_app(), 80, 24).backend());
}

#[test]
fn snapshot_120x40() {
    insta::assert_snapshot!(render(&fed_app(), 120, 40).backend());
}

#[test]
fn snapshot_help_overlay_80x24() {
    let mut app = fed_app();
    app.update(Msg::Key(Key::Char('?')));
    insta::assert_snapshot!(render(&app, 80, 24).backend());
}

/// A design whose evaluation fails: the figures panel gives the reason, wrapped, and no number.
#[test]
fn snapshot_failed_figures_80x24() {
    let mut app = fed_app();
    let mut design = Design::table4();
    design.set("max_steps", 1e3).unwrap();
    let reason = stickslip::evaluate(&design).unwrap_err().to_string();
    app.update(Msg::Figures {
        version: 0,
        result: Err(reason),
    });
    insta::assert_snapshot!(render(&app, 80, 24).backend());
}

#[test]
fn tiny_terminals_do_not_panic_and_say_so() {
    let app = fed_app();
    for (w, h) in [(1, 1), (20, 5), (59, 30), (2, 40), (200, 3)] {
        let text = screen_text(&render(&app, w, h));
        if w >= 20 && h >= 2 {
            assert!(text.contains("terminal too small"), "{w}x{h}: {text}");
        }
    }
    // The smallest size that draws shows every panel.
    let text = screen_text(&render(&app, 60, 18));
    for panel in ["Design", "Figures", "N(t)", "Front"] {
        assert!(text.contains(panel), "{panel} missing at 60x18:\n{text}");
    }
}

#[test]
fn every_panel_is_useful_at_80x24() {
    let text = screen_text(&render(&fed_app(), 80, 24));
    for needle in [
        "mh  14.70 g",
        "0.07762 mm/s",
        "0.07310 mW",
        "Nmin 0.2956 N",
        "no separation",
        "v mm/s",
        "P mW",
        "gen 3/200",
        "? help",
    ] {
        assert!(text.contains(needle), "{needle:?} missing:\n{text}");
    }
}

#[test]
fn a_bad_typed_value_is_refused_with_a_message() {
    let mut app = fed_app();
    let before = app.design;
    // Select mv and type a negative mass.
    for k in [
        Key::Down,
        Key::Down,
        Key::Enter,
        Key::Char('-'),
        Key::Char('3'),
        Key::Enter,
    ] {
        app.update(Msg::Key(k));
    }
    assert_eq!(app.design, before);
    let (text, error) = app.message.clone().unwrap();
    assert!(
        error && text.contains("refused: -3 g is outside [0.5, 50] g; mv unchanged"),
        "{text}"
    );
    assert!(screen_text(&render(&app, 80, 24)).contains("refused"));
    // A malformed number is refused too; a good one is applied in display units (g).
    for k in [Key::Enter, Key::Char('1'), Key::Char('e'), Key::Enter] {
        app.update(Msg::Key(k));
    }
    assert!(app.message.clone().unwrap().0.contains("not a number"));
    let effects: Vec<_> = [
        Key::Enter,
        Key::Char('4'),
        Key::Char('.'),
        Key::Char('5'),
        Key::Enter,
    ]
    .into_iter()
    .flat_map(|k| app.update(Msg::Key(k)))
    .collect();
    assert!((app.design.robot.vertical_mass - 0.0045).abs() < 1e-15);
    assert!(
        matches!(
            effects.as_slice(),
            [stickslip::app::Effect::Simulate { .. }]
        ),
        "the change restarts the simulation"
    );
}

#[test]
fn stepping_a_field_restarts_the_simulation_and_stays_in_range() {
    let mut app = fed_app();
    let effects = app.update(Msg::Key(Key::Right { large: true }));
    assert!((app.design.robot.main_mass - 0.055).abs() < 1e-12);
    assert!(matches!(
        effects.as_slice(),
        [stickslip::app::Effect::Simulate { version: 1, .. }]
    ));
    assert!(app.figures.is_none(), "old figures are dropped");
    // Stale results of the old design are ignored.
    app.update(Msg::Figures {
        version: 0,
        result: Err("stale".into()),
    });
    assert!(app.figures.is_none());
    // Friction cannot be stepped below zero.
    for _ in 0..6 {
        app.update(Msg::Key(Key::Down));
    }
    for _ in 0..20 {
        app.update(Msg::Key(Key::Left { large: true }));
    }
    assert_eq!(app.design.robot.friction_coefficient, 0.0);
}

fn headless(population: usize) -> Headless {
    let dir = std::env::temp_dir();
    Headless::new(
        Design::table4(),
        OptimizerOptions {
            enabled: true,
            population: Some(population),
            ..OptimizerOptions::default()
        },
        &dir,
    )
}

#[test]
fn applying_the_best_ratio_design_shows_its_figures() {
    let mut h = headless(16);
    assert!(h.wait_until(Duration::from_secs(60), |a| !a.optimizer.ranked.is_empty()));
    h.key(Key::Char('b'));
    let best = *h.app.selected().unwrap();
    h.key(Key::Char('a'));
    let version = h.app.version;
    assert!(
        h.wait_until(Duration::from_secs(30), |a| a.figures.is_some()
            && a.version == version)
    );
    let mut expected = Design::table4();
    expected.robot.horizontal_mass = best.x[0];
    expected.robot.vertical_mass = best.x[1];
    expected.drive.frequency = best.x[2];
    expected.drive.phase = best.x[3];
    assert_eq!(h.app.design, expected);
    let e = stickslip::evaluate(&expected).unwrap();
    let shown = h.app.figures.clone().unwrap().unwrap();
    assert_eq!(shown.mean_velocity, e.mean_velocity);
    assert!((e.mean_velocity - best.velocity).abs() <= 1e-12 * best.velocity.abs());
    let text = screen_text(&render(&h.app, 80, 24));
    assert!(
        text.contains(&format!("{:.5} mm/s", e.mean_velocity * 1e3)),
        "{text}"
    );
    h.stop();
}

#[test]
fn pausing_stops_the_generation_count_and_resuming_continues_it() {
    let mut h = headless(8);
    assert!(h.wait_until(Duration::from_secs(60), |a| a.optimizer.generation >= 2));
    h.key(Key::Char(' '));
    // The worker confirms the pause in its next report.
    assert!(h.wait_until(Duration::from_secs(30), |a| !a.optimizer.running));
    let paused_at = h.app.optimizer.generation;
    h.wait_until(Duration::from_millis(800), |_| false);
    assert_eq!(
        h.app.optimizer.generation, paused_at,
        "no generation while paused"
    );
    h.key(Key::Char(' '));
    assert!(
        h.wait_until(Duration::from_secs(60), |a| a.optimizer.generation
            > paused_at + 1)
    );
    h.stop();
}

#[test]
fn saving_writes_a_preset_that_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = Headless::new(
        Design::table4(),
        OptimizerOptions {
            enabled: false,
            ..OptimizerOptions::default()
        },
        dir.path(),
    );
    h.key(Key::Right { large: false });
    h.key(Key::Char('s'));
    assert!(h.wait_until(Duration::from_secs(10), |a| a
        .message
        .as_ref()
        .is_some_and(|m| m.0.contains("saved"))));
    let path = dir.path().join("stickslip-design.toml");
    let saved = stickslip::model::preset::load(&path).unwrap();
    // Written at the fewest digits that keep its figures (docs/files.md, selected.toml).
    let written = stickslip::report::described_preset(&h.app.design, "", "").design;
    assert_eq!(saved, written);
    assert!(h
        .app
        .message
        .clone()
        .unwrap()
        .0
        .contains(path.to_str().unwrap()));
    h.stop();
}
