//! The explorer without a terminal: rendered screens (insta snapshots), tiny sizes, and the real
//! workers driven by key messages.

use ratatui::backend::TestBackend;
use ratatui::symbols::Marker;
use ratatui::Terminal;
use std::time::Duration;
use stickslip::app::fields::FIELDS;
use stickslip::app::workers::{Headless, OptimizerOptions};
use stickslip::app::{fixtures, App, Effect, Key, Msg};
use stickslip::tui::render::{draw, key_bar, Theme};
use stickslip::Design;

/// The binary the tests of its command line run.
mod support {
    stickslip_test_support::stickslip_binary!();
}
use support::stickslip;

mod tuning;
mod waveforms;

const THEME: Theme = Theme {
    marker: Marker::Braille,
    color: true,
};

/// An explorer fed with deterministic results: the Table 4 design's figures and steady orbit,
/// and a synthetic optimizer view of 24 members.
fn fed_app() -> App {
    fixtures::fed_app(Design::table4(), "built-in Table 4", 24)
}

fn render(app: &App, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
    term.draw(|f| draw(f, app, &THEME)).unwrap();
    term
}

fn screen_text(term: &Terminal<TestBackend>) -> String {
    stickslip_test_support::fixtures::buffer_text(term.backend().buffer())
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
    // Table 4 settles in 2 periods of 106 steps: ten measured need more than 1,000.
    design.set("max_steps", 1e3).unwrap();
    design.set("window_periods", 10.0).unwrap();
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
        "P fric mW",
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
    // Friction cannot be stepped below the least its range allows.
    for _ in 0..6 {
        app.update(Msg::Key(Key::Down));
    }
    for _ in 0..20 {
        app.update(Msg::Key(Key::Left { large: true }));
    }
    let least = stickslip::model::spec("friction_coefficient").unwrap().min;
    assert_eq!(app.design.robot.friction_coefficient, least);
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
    let best = h.app.selected().unwrap().clone();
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
    // Back to the Design panel, so that the Figures panel shows the applied design's figures
    // (with the Front focused it shows the member under the cursor, which the running
    // optimizer's next front may have moved).
    h.key(Key::Tab);
    let text = screen_text(&render(&h.app, 80, 24));
    assert!(
        text.contains(&format!("{:.5} mm/s", e.mean_velocity * 1e3)),
        "{text}"
    );
    h.stop();
}

/// The explorer's optimizer runs on its own pool of one thread fewer than the cores; its
/// population after N generations is that of `Nsga2` run directly (on the global pool, with
/// all cores) with the same settings and study.
#[test]
fn the_explorers_front_is_nsga2s_whatever_its_pool() {
    use stickslip::optimize::{Nsga2, Settings};
    use stickslip::study::{problem::StudyProblem, Study};
    let (population, generations) = (12, 3);
    let dir = std::env::temp_dir();
    let mut h = Headless::new(
        Design::table4(),
        OptimizerOptions {
            enabled: true,
            population: Some(population),
            generations: Some(generations),
            ..OptimizerOptions::default()
        },
        &dir,
    );
    assert!(
        h.wait_until(Duration::from_secs(120), |a| a.optimizer.generation
            == generations)
    );
    let design = Design::table4();
    let settings = Settings {
        population,
        ..stickslip::study::nsga2_settings(&design.optimizer)
    };
    let problem = StudyProblem::new(design, Study::constrained(&design));
    let mut engine = Nsga2::new(std::sync::Arc::new(problem), settings);
    engine
        .run(stickslip::optimize::Until::generation(generations), &mut [])
        .unwrap();
    let shown = h.app.optimizer.clone();
    let direct = stickslip::app::workers::view_of(
        &engine.snapshot(),
        generations,
        shown.evaluations_per_second,
        shown.running,
    );
    assert_eq!(shown.points.len(), population);
    assert_eq!(shown, direct);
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

/// The number after `label` in `text`, past the blanks that align it.
pub(crate) fn number_after(text: &str, label: &str) -> f64 {
    let at = text
        .find(label)
        .unwrap_or_else(|| panic!("{label:?} missing:\n{text}"))
        + label.len();
    let word: String = text[at..]
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-')
        .collect();
    word.parse()
        .unwrap_or_else(|_| panic!("no number after {label:?}: {text}"))
}

#[test]
fn step_right_then_left_returns_the_same_value_for_every_field() {
    for (i, f) in FIELDS.iter().enumerate() {
        for large in [false, true] {
            let mut app = fed_app();
            app.field = i;
            let before = app.design.get(f.key).unwrap();
            app.update(Msg::Key(Key::Right { large }));
            let stepped = app.design.get(f.key).unwrap();
            assert_ne!(stepped, before, "{} did not step", f.key);
            app.update(Msg::Key(Key::Left { large }));
            let back = app.design.get(f.key).unwrap();
            assert!(
                (back - before).abs() <= 4.0 * f64::EPSILON * before.abs(),
                "{} large={large}: {before} -> {stepped} -> {back}",
                f.key
            );
            assert_eq!(f.show(back), f.show(before), "{}", f.key);
        }
    }
}

#[test]
fn trace_titles_give_the_min_and_max_of_the_samples_shown() {
    for from_rest in [false, true] {
        let (mut app, _) = App::new(Design::table4(), "built-in Table 4");
        app.from_rest = from_rest;
        fixtures::feed_design(&mut app);
        let text = screen_text(&render(&app, 120, 40));
        let n: Vec<f64> = app.samples.iter().map(|s| s.normal_force).collect();
        let lo = n.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = n.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(
            format!("{:.4}", number_after(&text, "| min ")),
            format!("{lo:.4}")
        );
        assert_eq!(
            format!("{:.4}", number_after(&text, " max ")),
            format!("{hi:.4}")
        );
        let x0 = app.samples[0].x;
        let x: Vec<f64> = app.samples.iter().map(|s| (s.x - x0) * 1e9).collect();
        let xlo = x.iter().copied().fold(f64::INFINITY, f64::min);
        let xhi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(
            text.contains(&format!("| x {xlo:.1}..{xhi:.1} u")),
            "{text}"
        );
        let kind = if from_rest {
            "transient from rest"
        } else {
            "steady orbit"
        };
        assert!(text.contains(kind), "{kind} missing:\n{text}");
        // The steady orbit of Table 4 never separates; its N_min (0.2956 N) lies below every
        // sample's N and close to the smallest.
        if !from_rest {
            let e = app.figures.clone().unwrap().unwrap();
            assert!(
                e.min_normal_force <= lo + 1e-9 && lo - e.min_normal_force < 0.02,
                "{lo}"
            );
        }
    }
}

#[test]
fn lift_off_only_when_the_steady_state_separates() {
    let mut app = fed_app();
    let text = screen_text(&render(&app, 120, 40));
    assert!(
        !text.contains("LIFT-OFF") && !text.contains("transient dip"),
        "{text}"
    );
    // A transient that dips below zero while the steady state stays in contact.
    let version = app.version;
    let mut dipping: Vec<_> = app.samples.iter().copied().collect();
    dipping[5].normal_force = -0.01;
    app.samples.clear();
    app.update(Msg::Samples {
        version,
        samples: dipping,
    });
    let text = screen_text(&render(&app, 120, 40));
    assert!(
        text.contains("N(t) transient dip") && !text.contains("LIFT-OFF"),
        "{text}"
    );
    // A steady state that separates: LIFT-OFF, in bold red.
    let mut e = app.figures.clone().unwrap().unwrap();
    e.separated = true;
    app.update(Msg::Figures {
        version,
        result: Ok(e),
    });
    let term = render(&app, 120, 40);
    let text = screen_text(&term);
    let row = text
        .lines()
        .position(|l| l.contains("LIFT-OFF"))
        .expect("LIFT-OFF shown");
    let buffer = term.backend().buffer();
    let line = text.lines().nth(row).unwrap();
    let left = line[..line.find("N(t)").unwrap()].chars().count() as u16;
    let bar = (left..119)
        .map(|x| &buffer[(x, row as u16 + 1)])
        .find(|c| c.symbol() != " " && c.symbol() != "│")
        .expect("a bar under the title");
    assert_eq!(bar.fg, ratatui::style::Color::Red);
}

#[test]
fn the_design_panel_says_where_the_design_came_from_and_undo_and_reset_go_back() {
    let mut app = fed_app();
    let preset = app.design;
    let shown = |app: &App| screen_text(&render(app, 120, 40));
    assert!(
        shown(&app).contains(" built-in Table 4 "),
        "{}",
        shown(&app)
    );
    app.update(Msg::Key(Key::Right { large: true }));
    assert!(shown(&app).contains("built-in Table 4, edited"));
    // Apply the best v/P member from the Front panel.
    for k in [Key::Char('b'), Key::Char('a')] {
        app.update(Msg::Key(k));
    }
    assert!(
        shown(&app).contains("front #1 by v/P, gen 3"),
        "{}",
        shown(&app)
    );
    assert!(!shown(&app).contains("edited"));
    let best = app.optimizer.points[app.optimizer.ranked[0]].clone();
    assert_eq!(app.design.robot.horizontal_mass, best.x[0]);
    // u: back to the edited preset; again: the preset; R from an edit: the preset.
    app.update(Msg::Key(Key::Char('u')));
    assert!(shown(&app).contains("built-in Table 4, edited"));
    let effects = app.update(Msg::Key(Key::Char('u')));
    assert_eq!(app.design, preset);
    assert!(matches!(effects.as_slice(), [Effect::Simulate { .. }]));
    app.update(Msg::Key(Key::Char('u')));
    assert_eq!(
        app.message.clone().unwrap(),
        ("nothing to undo".into(), true)
    );
    app.update(Msg::Key(Key::Tab));
    app.update(Msg::Key(Key::Char('L')));
    app.update(Msg::Key(Key::Char('R')));
    assert_eq!(app.design, preset);
    assert!(!shown(&app).contains("edited"));
}

#[test]
fn without_the_optimizer_the_screen_says_optimizer_off() {
    let (app, _) = App::new(Design::table4(), "built-in Table 4");
    let mut app = app.without_optimizer();
    fixtures::feed_design(&mut app);
    for (w, h) in [(80, 24), (120, 40)] {
        let text = screen_text(&render(&app, w, h));
        assert!(text.contains("optimizer off"), "{w}x{h}:\n{text}");
        assert!(!text.contains("running"), "{w}x{h}:\n{text}");
    }
    for k in ['r', ' '] {
        let effects = app.update(Msg::Key(Key::Char(k)));
        assert!(effects.is_empty());
        assert!(app.message.clone().unwrap().0.contains("optimizer off"));
    }
}

#[test]
fn the_key_bar_keeps_the_essentials_at_80_and_all_of_it_at_120() {
    let all = stickslip::app::keymap::bar_entries();
    let bar120 = key_bar(120);
    assert!(all.iter().all(|e| bar120.contains(e.as_str())), "{bar120}");
    let text = screen_text(&render(&fed_app(), 80, 24));
    let last = text.lines().last().unwrap();
    for e in [
        "q quit",
        "? help",
        "Tab panel",
        "a apply",
        "b best",
        "s save",
    ] {
        assert!(last.contains(e), "{e:?} missing at 80x24: {last}");
    }
    // The help overlay lists every binding, at 80x24 too.
    let mut app = fed_app();
    app.update(Msg::Key(Key::Char('?')));
    let text = screen_text(&render(&app, 80, 24));
    for b in stickslip::app::keymap::KEYMAP {
        assert!(
            text.contains(b.help),
            "{:?} missing from the help:\n{text}",
            b.help
        );
    }
}

#[test]
fn the_front_list_orders_and_pages() {
    let mut app = fed_app();
    app.update(Msg::Key(Key::Tab));
    let n = app.ordered.len();
    assert!(n > 12, "{n}");
    let first = |app: &App| app.selected().unwrap().clone();
    let ratio = |p: &stickslip::app::FrontPoint| p.velocity / p.power;
    assert!(app
        .ordered
        .iter()
        .all(|&i| ratio(&app.optimizer.points[i]) <= ratio(&first(&app))));
    app.update(Msg::Key(Key::Char('o')));
    assert!(screen_text(&render(&app, 120, 40)).contains("Front by v:"));
    app.update(Msg::Key(Key::Home));
    let fastest = app
        .optimizer
        .points
        .iter()
        .filter(|p| p.acceptable && p.first_front);
    let top = fastest.map(|p| p.velocity).fold(0.0, f64::max);
    assert_eq!(first(&app).velocity, top);
    app.update(Msg::Key(Key::PageDown));
    assert_eq!(app.cursor, stickslip::app::PAGE);
    app.update(Msg::Key(Key::End));
    assert_eq!(app.cursor, n - 1);
    app.update(Msg::Key(Key::PageDown));
    assert_eq!(app.cursor, n - 1);
    for (name, title) in [
        ("P friction", "Front by P friction:"),
        ("P input", "Front by P input:"),
        ("Nmin", "Front by Nmin:"),
        ("v/P", "Front by v/P:"),
    ] {
        app.update(Msg::Key(Key::Char('o')));
        assert_eq!(app.order.name(), name);
        assert!(screen_text(&render(&app, 120, 40)).contains(title));
    }
    // The selected member shows all its figures at 120x40.
    let text = screen_text(&render(&app, 120, 40));
    let p = first(&app);
    for needle in [
        format!("v {:.5} mm/s", p.velocity * 1e3),
        format!("P fric {:.5} mW", p.power * 1e3),
        format!("Nmin {:.4} N", p.min_normal_force),
    ] {
        assert!(text.contains(&needle), "{needle} missing:\n{text}");
    }
}

#[test]
fn at_80x24_the_selected_member_shows_when_the_front_has_the_focus() {
    let mut app = fed_app();
    app.update(Msg::Key(Key::Char('b')));
    let p = app.selected().unwrap().clone();
    let text = screen_text(&render(&app, 80, 24));
    for needle in [
        "#1 of 14 by v/P".to_string(),
        format!("v {:.5} mm/s", p.velocity * 1e3),
        format!("P fric {:.5} mW", p.power * 1e3),
        format!("Nmin {:.4} N", p.min_normal_force),
    ] {
        assert!(text.contains(&needle), "{needle} missing:\n{text}");
    }
}

/// Without colour, every scatter layer and both traces have their own glyph, in the legends.
#[test]
fn snapshot_no_color_120x40() {
    let theme = Theme {
        marker: Marker::Braille,
        color: false,
    };
    let mut app = fed_app();
    app.update(Msg::Key(Key::Tab));
    let mut term = Terminal::new(TestBackend::new(120, 40)).unwrap();
    term.draw(|f| draw(f, &app, &theme)).unwrap();
    let text = screen_text(&term);
    for legend in [
        "x *",
        "u .",
        "infeasible x",
        "feasible .",
        "front o",
        "selected @",
        "best v/P #",
        "design +",
        "preset %",
    ] {
        assert!(text.contains(legend), "{legend:?} missing:\n{text}");
    }
    insta::assert_snapshot!(term.backend());
}

/// The focused panel's border is bold cyan, the selected field reversed.
#[test]
fn the_focus_shows_in_the_cell_styles() {
    use ratatui::style::{Color, Modifier};
    let mut app = fed_app();
    let term = render(&app, 80, 24);
    let b = term.backend().buffer();
    assert_eq!(b[(0, 0)].fg, Color::Cyan);
    assert!(b[(0, 0)].modifier.contains(Modifier::BOLD));
    assert!(
        b[(1, 1)].modifier.contains(Modifier::REVERSED),
        "the M field"
    );
    app.update(Msg::Key(Key::Tab));
    let term = render(&app, 80, 24);
    let b = term.backend().buffer();
    assert_eq!(b[(0, 0)].fg, Color::Reset);
    assert_eq!(b[(27, 12)].fg, Color::Cyan, "the Front panel's corner");
}

/// Types `text` into the selected field and applies it.
fn type_value(app: &mut App, text: &str) {
    app.update(Msg::Key(Key::Enter));
    for c in text.chars() {
        app.update(Msg::Key(Key::Char(c)));
    }
    app.update(Msg::Key(Key::Enter));
}

/// The README's task: faster than Table 4 for at most 20 % more power, N_min above 0.1 N,
/// saved. The three bounds are set in the Study group; then four keys on the Front panel.
#[test]
fn the_task_from_the_front_panel_in_four_keys_after_the_constraints() {
    let mut app = fed_app();
    let table4 = app.figures.clone().unwrap().unwrap();
    // From M, Up wraps to the Study group's last field, v>=; two more up, past P in<=, is the
    // cap on the friction power.
    app.update(Msg::Key(Key::Up));
    type_value(&mut app, &format!("{}mm/s", table4.mean_velocity * 1e3));
    app.update(Msg::Key(Key::Up));
    app.update(Msg::Key(Key::Up));
    type_value(&mut app, &format!("{}uW", 1.2 * table4.mean_power * 1e6));
    app.update(Msg::Key(Key::Up));
    type_value(&mut app, "0.1N");
    let text = screen_text(&render(&app, 120, 40));
    for needle in [
        "Nmin>=   0.1000 N",
        "P fric<= 0.0877 mW",
        "v>=      0.0776 mm/s",
    ] {
        assert!(text.contains(needle), "{needle} missing:\n{text}");
    }
    // The front is re-marked at once: every member listed meets the bounds, and some that the
    // optimizer had accepted are now drawn infeasible.
    assert!(app.ordered.len() < app.optimizer.ranked.len());
    let mut effects = Vec::new();
    for k in [Key::Tab, Key::Char('b'), Key::Char('a'), Key::Char('s')] {
        effects.extend(app.update(Msg::Key(k)));
    }
    let Some(Effect::Save(saved)) = effects.last() else {
        panic!("no save: {effects:?}")
    };
    let chosen = app.best().unwrap().clone();
    assert!(chosen.velocity > table4.mean_velocity);
    assert!(chosen.power <= 1.2 * table4.mean_power);
    assert!(chosen.min_normal_force >= 0.1);
    let keys = ["horizontal_mass", "vertical_mass", "frequency", "phase"];
    for (k, x) in keys.iter().zip(&chosen.x) {
        assert_eq!(saved.get(k).unwrap(), *x, "{k}");
    }
    // A bad bound is refused with the text typed; `off` removes it.
    app.update(Msg::Key(Key::Tab));
    type_value(&mut app, "abc");
    let (text, error) = app.message.clone().unwrap();
    assert!(
        error && text.contains("abc") && text.contains("Nmin>= unchanged"),
        "{text}"
    );
    type_value(&mut app, "off");
    assert!(stickslip::app::study::LIMITS[0].bound(&app.study).is_none());
}

#[test]
fn restart_sends_the_study_with_its_bounds() {
    let mut app = fed_app();
    app.field = app.fields().len() + 1;
    type_value(&mut app, "0.1mW");
    let effects = app.update(Msg::Key(Key::Char('r')));
    let [Effect::Optimizer(stickslip::app::OptimizerCommand::Restart(_, study))] =
        effects.as_slice()
    else {
        panic!("{effects:?}")
    };
    let texts: Vec<String> = study.constraints.iter().map(|c| c.text()).collect();
    assert!(
        texts.contains(&"mean_power <= 0.0001".to_string()),
        "{texts:?}"
    );
}

/// The explorer takes the study options of `optimize`; a bad one is refused before any
/// terminal work, exit 2, naming the option and its text.
#[test]
fn the_explorer_refuses_a_bad_study_option_with_exit_2() {
    let run = |args: &[&str]| stickslip().args(args).output();
    let out = run(&["tui", "--constraint", "min_normal_force > 0.1"]);
    let err = out.stderr_text();
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--constraint min_normal_force > 0.1"), "{err}");
    let out = run(&["tui", "--select", "max:mean_velocity"]);
    out.assert_exit(2);
    out.assert_stderr_contains("--select is optimize's");
    // A good study: without a terminal, the headless summary.
    let out = run(&[
        "tui",
        "--vary",
        "frequency=5kHz..20kHz",
        "--constraint",
        "mean_power<=88uW",
    ]);
    out.assert_exit(0);
    out.assert_stdout_contains("mm/s");
}

/// `w` on f: 41 points along f's whole range from their own thread, each equal to what
/// `evaluate` gives; `.` moves the selection, Enter sets f to it; stepping f only moves the
/// mark, stepping another field sweeps again.
#[test]
fn the_sweep_panel_streams_the_fields_range_and_enter_sets_the_field() {
    let mut h = Headless::new(
        Design::table4(),
        OptimizerOptions {
            enabled: false,
            ..OptimizerOptions::default()
        },
        &std::env::temp_dir(),
    );
    for _ in 0..3 {
        h.key(Key::Down);
    }
    h.key(Key::Char('w'));
    let done = |a: &App| {
        a.sweep
            .as_ref()
            .is_some_and(|s| s.results.iter().all(|r| r.is_some()))
    };
    assert!(h.wait_until(Duration::from_secs(120), done));
    let sweep = h.app.sweep.clone().unwrap();
    assert_eq!(sweep.values.len(), stickslip::app::sweep::SWEEP_POINTS);
    assert!(sweep.values.len() >= 41);
    let spec = FIELDS[3].spec();
    assert_eq!(
        (sweep.values[0], *sweep.values.last().unwrap()),
        (spec.min, spec.max)
    );
    let text = screen_text(&render(&h.app, 120, 40));
    assert!(text.contains("sweep f 41/41"), "{text}");
    for _ in 0..3 {
        h.key(Key::Char('.'));
    }
    let chosen = sweep.selected + 3;
    let value = sweep.values[chosen];
    let mut expected = Design::table4();
    expected.drive.frequency = value;
    let e = stickslip::evaluate(&expected).unwrap();
    let Some(Ok(p)) = &h.app.sweep.as_ref().unwrap().results[chosen] else {
        panic!("no point")
    };
    assert_eq!((p.velocity, p.power), (e.mean_velocity, e.mean_power));
    let text = screen_text(&render(&h.app, 120, 40));
    assert!(
        text.contains(&format!("{:.4}", e.mean_velocity * 1e3)),
        "{text}"
    );
    h.key(Key::Enter);
    assert_eq!(h.app.design.drive.frequency, value);
    let version = h.app.sweep.as_ref().unwrap().version;
    h.key(Key::Right { large: false });
    assert_eq!(
        h.app.sweep.as_ref().unwrap().version,
        version,
        "f moves the mark only"
    );
    h.key(Key::Up);
    h.key(Key::Right { large: false });
    assert!(
        h.app.sweep.as_ref().unwrap().version > version,
        "mv sweeps again"
    );
    h.key(Key::Char('w'));
    assert!(h.app.sweep.is_none());
    assert!(h.stop());
}

#[test]
fn each_field_shows_which_way_v_and_p_move_for_a_one_percent_step() {
    let mut app = fed_app();
    let design = app.design;
    let e = stickslip::evaluate(&design).unwrap();
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let changes = stickslip::app::workers::sensitivity(&design, &e, &flag).unwrap();
    // Each change is what `evaluate` gives for the stepped design.
    let amplitude = FIELDS.iter().position(|f| f.key == "amplitude").unwrap();
    let mut up = design;
    up.drive.amplitude = FIELDS[amplitude].step(design.drive.amplitude, 1.0, false);
    let s = stickslip::evaluate(&up).unwrap();
    let (dv, dp) = changes[amplitude].unwrap();
    assert_eq!(dv, (s.mean_velocity - e.mean_velocity) / e.mean_velocity);
    assert_eq!(dp, (s.mean_power - e.mean_power) / e.mean_power);
    // More voltage: faster and more friction power.
    assert!(dv > 0.0 && dp > 0.0, "{dv} {dp}");
    let version = app.version;
    app.update(Msg::Sensitivity { version, changes });
    let screen = screen_text(&render(&app, 120, 40));
    let line = screen.lines().find(|l| l.contains("V   100.0 V")).unwrap();
    assert!(line.contains("v+P+"), "{line}");
    // A change of design drops the signs until they are computed again.
    app.update(Msg::Key(Key::Right { large: false }));
    assert!(app.sensitivity.is_none());
}

/// μ uniform over 0.3–0.7 and mv 5 % about its value, 16 samples (the panel's robust figures).
fn uncertainty() -> stickslip::robust::Uncertainty {
    let text = "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\n\
                vertical_mass = { relative = 0.05 }\nsamples = 16\nseed = 3\n";
    stickslip::robust::from_preset(text, "test")
        .unwrap()
        .unwrap()
}

/// The line of `text` that holds `needle`.
fn line_with<'a>(text: &'a str, needle: &str) -> &'a str {
    let found = text.lines().find(|l| l.contains(needle));
    found.unwrap_or_else(|| panic!("{needle:?} missing:\n{text}"))
}

/// The p05…p95 range of each figure, as the panel rounds it (the nominal figure's decimals in
/// its display unit), and the separation probability in %, one decimal.
fn robust_texts(r: &stickslip::robust::RobustFigures) -> Vec<(&'static str, String)> {
    let range = |key: &str, scale: f64, decimals: usize| {
        let s = r
            .stats(stickslip::figures::figure(key).unwrap().id)
            .unwrap();
        let (lo, hi) = (s.p05 * scale, s.p95 * scale);
        format!("{lo:.decimals$}…{hi:.decimals$}")
    };
    vec![
        ("v    ", range("mean_velocity", 1e3, 5)),
        ("P friction ", range("mean_power", 1e3, 5)),
        ("P input ", range("input_power", 1e3, 5)),
        ("Nmin ", range("min_normal_force", 1.0, 4)),
        (
            "separation",
            format!("P(sep) {:.1}%", r.separation_probability * 100.0),
        ),
    ]
}

/// The robust worker's figures are `robust::evaluate`'s for the design, and the panel shows
/// each p05…p95 range on its figure's line, at 120×40 and 80×24, with and without colour.
#[test]
fn the_figures_panel_shows_robust_evaluate_beside_each_figure() {
    let design = Design::table4();
    let u = uncertainty();
    let options = OptimizerOptions {
        enabled: false,
        ..OptimizerOptions::default()
    };
    let mut h = Headless::start(design, options, Some(u.clone()), &std::env::temp_dir());
    assert!(h.wait_until(Duration::from_secs(60), |a| a
        .robust
        .as_ref()
        .is_some_and(|r| r.result.is_some())));
    let expected = stickslip::robust::evaluate(&design, &u).unwrap();
    let shown = h.app.robust.clone().unwrap().result.unwrap().unwrap();
    assert_eq!(shown, expected);
    assert_eq!(expected.samples, 16);
    for (w, h_) in [(120, 40), (80, 24)] {
        for color in [true, false] {
            let theme = Theme { color, ..THEME };
            let mut term = Terminal::new(TestBackend::new(w, h_)).unwrap();
            term.draw(|f| draw(f, &h.app, &theme)).unwrap();
            let text = screen_text(&term);
            assert!(text.contains("Figures | p05…p95, 16 samples"), "{text}");
            for (label, range) in robust_texts(&expected) {
                let line = line_with(&text, label);
                assert!(
                    line.contains(&range),
                    "{w}x{h_}: {range} not beside {label}:\n{text}"
                );
            }
        }
    }
    h.stop();
}

/// Quick changes of the design: the first robust figures that show are the last design's; the
/// cancelled worker sends nothing; and a result tagged with an older design is dropped.
#[test]
fn a_stale_or_cancelled_robust_result_is_never_shown() {
    let u = uncertainty();
    let options = OptimizerOptions {
        enabled: false,
        ..OptimizerOptions::default()
    };
    let mut h = Headless::start(
        Design::table4(),
        options,
        Some(u.clone()),
        &std::env::temp_dir(),
    );
    for _ in 0..3 {
        h.key(Key::Right { large: true });
    }
    assert!(h.wait_until(Duration::from_secs(60), |a| a
        .robust
        .as_ref()
        .is_some_and(|r| r.result.is_some())));
    let last = stickslip::robust::evaluate(&h.app.design, &u).unwrap();
    assert_eq!(h.app.robust.clone().unwrap().result.unwrap().unwrap(), last);
    h.stop();
    // A set flag: no figures at all.
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let cancelled = stickslip::app::workers::robust_figures(&Design::table4(), &u, &flag);
    assert!(cancelled.is_none());
    // An older design's result arriving late.
    let (app, _) = App::new(Design::table4(), "test");
    let mut app = app.with_robust(u.samples);
    let old = stickslip::robust::evaluate(&app.design, &u).unwrap();
    let e = stickslip::evaluate(&app.design).unwrap();
    let effects = app.update(Msg::Figures {
        version: 0,
        result: Ok(e),
    });
    let asked = Effect::Robust {
        design: Box::new(app.design),
        version: 0,
    };
    assert_eq!(
        effects,
        vec![asked],
        "nominal figures first, then the robust ones"
    );
    app.update(Msg::Key(Key::Right { large: true }));
    app.update(Msg::Robust {
        version: 0,
        result: Ok(old.clone()),
    });
    assert_eq!(app.robust.as_ref().unwrap().result, None);
    let e = stickslip::evaluate(&app.design).unwrap();
    app.update(Msg::Figures {
        version: 1,
        result: Ok(e),
    });
    let text = screen_text(&render(&app, 120, 40));
    assert!(text.contains("robust: computing…"), "{text}");
    for (_, range) in robust_texts(&old) {
        assert!(!text.contains(&range), "stale {range}:\n{text}");
    }
}

/// A robust failure shows as one, with its reason in the status line, and no range or
/// probability.
#[test]
fn a_robust_failure_is_shown_as_such_never_as_numbers() {
    let (app, _) = App::new(Design::table4(), "test");
    let mut app = app.with_robust(16);
    stickslip::app::fixtures::feed_design(&mut app);
    let reason = "only 1 of 16 samples evaluated (first failure: too many steps)";
    app.update(Msg::Robust {
        version: 0,
        result: Err(reason.to_string()),
    });
    for (w, h) in [(120, 40), (80, 24)] {
        let text = screen_text(&render(&app, w, h));
        assert!(text.contains("Figures | robust: failed"), "{text}");
        assert!(
            line_with(&text, "v    ").contains("failed (below)"),
            "{text}"
        );
        assert!(
            text.contains("robust figures failed: only 1 of 16"),
            "{text}"
        );
        assert!(!text.contains('…') && !text.contains("P(sep)"), "{text}");
    }
}

/// The robust figures at 80×24: the Figures panel widens to hold the ranges.
#[test]
fn snapshot_robust_80x24() {
    let mut app = fed_app().with_robust(16);
    let r = stickslip::robust::evaluate(&app.design, &uncertainty()).unwrap();
    app.update(Msg::Robust {
        version: 0,
        result: Ok(r),
    });
    insta::assert_snapshot!(render(&app, 80, 24).backend());
}

/// `--uncertainty FILE` as `simulate` takes it: a bad file is exit 2 naming it, its line and
/// key; without a terminal the headless summary is `simulate --uncertainty`'s text.
#[test]
fn the_explorer_takes_uncertainty_as_simulate_does() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| stickslip().args(args).output();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[uncertainty]\ndamping = { normal = [150.0, -1.0] }\n",
    )
    .unwrap();
    let out = run(&["tui", "--uncertainty", bad.to_str().unwrap()]);
    let err = out.stderr_text();
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad.toml:2") && err.contains("damping"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
    let good = dir.path().join("u.toml");
    std::fs::write(
        &good,
        "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 0.7] }\nsamples = 8\n",
    )
    .unwrap();
    let tui = run(&["tui", "--uncertainty", good.to_str().unwrap()]);
    let simulate = run(&["simulate", "--uncertainty", good.to_str().unwrap()]);
    tui.assert_exit(0);
    let text = tui.stdout_text();
    assert!(text.contains("robust              8 samples"), "{text}");
    assert_eq!(text, simulate.stdout_text());
}

/// The preset's `[study] select` orders the front list when the list can order by it, and is
/// named as not followed when it cannot.
#[test]
fn the_front_list_follows_the_studys_select() {
    use stickslip::study::{Objective, Study};
    let design = Design::table4();
    let with_select = |text: &str| {
        let mut study = Study::constrained(&design);
        study.select = Some(Objective::parse(text).unwrap());
        let (app, _) = App::new(design, "test");
        let mut app = app.with_study(study);
        app.update(Msg::Optimizer(fixtures::synthetic_view(24)));
        app
    };
    let app = with_select("max:mean_velocity");
    let v: Vec<f64> = app
        .ordered
        .iter()
        .map(|&i| app.optimizer.points[i].velocity)
        .collect();
    assert!(v.len() > 3 && v.windows(2).all(|w| w[0] >= w[1]), "{v:?}");
    assert!(screen_text(&render(&app, 120, 40)).contains("Front by v:"));
    let app = with_select("min:mean_power");
    let p: Vec<f64> = app
        .ordered
        .iter()
        .map(|&i| app.optimizer.points[i].power)
        .collect();
    assert!(p.windows(2).all(|w| w[0] <= w[1]), "{p:?}");
    let app = with_select("min:input_power");
    assert_eq!(app.order, stickslip::app::Order::InputPower);
    let app = with_select("min:min_normal_force");
    assert_eq!(app.order, stickslip::app::Order::Ratio);
    let (text, _) = app.message.clone().unwrap();
    assert!(text.contains("selects min min_normal_force"), "{text}");
}

/// Pasted text is never keys: outside a field being typed it is ignored and said so (its `q`
/// does not quit, its `s` does not save, on either panel), and into one it brings only what a
/// value of the field can hold, at most `PASTE_LIMIT` characters.
#[test]
fn pasted_text_is_never_read_as_keys() {
    let mut app = fed_app();
    let (design, source) = (app.design, app.source.clone());
    for panel in [None, Some(Key::Tab)] {
        if let Some(k) = panel {
            app.update(Msg::Key(k));
        }
        let effects = app.update(Msg::Paste("see results: stickslip sweep phase q".into()));
        assert!(effects.is_empty(), "{effects:?}");
        assert!(!app.quitting && app.sweep.is_none() && !app.show_help);
        assert_eq!((app.design, &app.source), (design, &source));
        let (text, error) = app.message.clone().unwrap();
        assert!(error && text.starts_with("paste ignored: "), "{text}");
    }
    app.update(Msg::Key(Key::Tab));
    // Frequency, the fourth field: the value and its unit out of a line of text.
    for k in [Key::Down, Key::Down, Key::Down, Key::Enter] {
        app.update(Msg::Key(k));
    }
    app.update(Msg::Paste("f = 12.5 kHz\n".into()));
    let (text, _) = app.message.clone().unwrap();
    assert!(text.contains("3 characters left out"), "{text}");
    app.update(Msg::Key(Key::Enter));
    assert_eq!(app.design.drive.frequency, 12.5e3, "{:?}", app.message);
    app.update(Msg::Key(Key::Enter));
    app.update(Msg::Paste("9".repeat(10_000)));
    let typed = app.editing.clone().unwrap();
    assert_eq!(
        typed.chars().count(),
        stickslip::app::PASTE_LIMIT,
        "{typed}"
    );
    app.update(Msg::Key(Key::Esc));
    app.update(Msg::Key(Key::Enter));
    app.update(Msg::Paste("\u{1b}[A\r".into()));
    let (text, error) = app.message.clone().unwrap();
    assert!(
        error && text.contains("paste ignored: nothing in it"),
        "{text}"
    );
    assert_eq!(app.editing.as_deref(), Some(""));
}
