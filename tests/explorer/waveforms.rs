//! The waveform fields and the V(t) preview: the shape fields cycle the engine's shapes, the
//! fields a shape reads come and go with it, a sawtooth design's numbers are `simulate`'s, and
//! the sweep panel runs along `horizontal_rise`.
use super::{number_after, render, screen_text, support::stickslip, type_value};
use ratatui::backend::TestBackend;
use ratatui::symbols::Marker;
use ratatui::Terminal;
use stickslip::app::{fixtures, App, Effect, Key, Msg};
use stickslip::model::Shape;
use stickslip::tui::render::{draw, Theme};
use stickslip::Design;

/// Table 4 with a horizontal sawtooth of rise 0.9, as `--set horizontal_shape=sawtooth --set
/// horizontal_rise=0.9` makes it.
fn sawtooth() -> Design {
    let mut d = Design::table4();
    d.set("horizontal_shape", Shape::parse("sawtooth").unwrap())
        .unwrap();
    d.set("horizontal_rise", 0.9).unwrap();
    d
}

/// An explorer fed with `design`'s figures and orbit, the cursor on `key`.
fn fed_on(design: Design, key: &str) -> App {
    let mut app = fixtures::fed_app(design, "built-in Table 4", 24);
    app.field = position(&app, key);
    app
}

/// Where `key` is among the Design panel's fields now.
fn position(app: &App, key: &str) -> usize {
    let fields = app.fields();
    fields
        .iter()
        .position(|f| f.key == key)
        .unwrap_or_else(|| panic!("{key} not shown: {fields:?}"))
}

fn keys_shown(app: &App) -> Vec<&'static str> {
    app.fields().iter().map(|f| f.key).collect()
}

#[test]
fn snapshot_sawtooth_80x24() {
    let app = fed_on(sawtooth(), "horizontal_rise");
    let text = screen_text(&render(&app, 80, 24));
    assert!(
        text.contains("shape_h sawtooth") && text.contains("rise_h  0.900"),
        "{text}"
    );
    insta::assert_snapshot!(render(&app, 80, 24).backend());
}

#[test]
fn snapshot_sawtooth_120x40() {
    let app = fed_on(sawtooth(), "horizontal_shape");
    let text = screen_text(&render(&app, 120, 40));
    assert!(text.contains("V (V) over one period: h v"), "{text}");
    insta::assert_snapshot!(render(&app, 120, 40).backend());
}

/// Without colour each channel's curve is drawn in its letter, which the title names.
#[test]
fn snapshot_fourier_no_color_80x24() {
    let mut d = Design::table4();
    d.set("vertical_shape", Shape::parse("fourier").unwrap())
        .unwrap();
    d.set("vertical_a2", 0.3).unwrap();
    let app = fed_on(d, "vertical_b3");
    let theme = Theme {
        marker: Marker::Braille,
        color: false,
    };
    let mut term = Terminal::new(TestBackend::new(80, 24)).unwrap();
    term.draw(|f| draw(f, &app, &theme)).unwrap();
    let text = screen_text(&term);
    // Up to the highest harmonic set (2) and one more; none beyond.
    for shown in ["a1v", "b1v", "a2v     0.300", "b3v"] {
        assert!(text.contains(shown), "{shown} missing:\n{text}");
    }
    assert!(!keys_shown(&app).contains(&"vertical_a4"));
    assert!(text.contains("V(t): h v"), "{text}");
    insta::assert_snapshot!(term.backend());
}

/// → on a shape field goes sine → sawtooth → trapezoid → fourier → sine, ← back; each shape
/// lists the fields it reads, and its figures are `evaluate`'s, different from the sine's.
#[test]
fn left_and_right_on_a_shape_field_cycle_the_shapes_and_change_the_figures() {
    let mut app = fed_on(Design::table4(), "horizontal_shape");
    let sine = stickslip::evaluate(&app.design).unwrap();
    let reads = |shape: Shape| -> Vec<&str> {
        match shape {
            Shape::Sine => vec![],
            Shape::Sawtooth => vec!["horizontal_rise"],
            Shape::Trapezoid => vec!["horizontal_rise", "horizontal_hold"],
            Shape::Fourier => vec!["horizontal_a1", "horizontal_b1", "horizontal_a2"],
        }
    };
    let mut expected = Vec::new();
    for k in 1..=Shape::ALL.len() {
        let shape = Shape::ALL[k % Shape::ALL.len()];
        let effects = app.update(Msg::Key(Key::Right { large: false }));
        assert!(matches!(effects.as_slice(), [Effect::Simulate { .. }]));
        assert_eq!(app.design.drive.horizontal_wave.shape(), shape);
        let shown = keys_shown(&app);
        for key in reads(shape) {
            assert!(
                shown.contains(&key),
                "{shape:?}: {key} missing from {shown:?}"
            );
        }
        assert!(shown.contains(&"horizontal_offset"));
        assert_eq!(app.fields()[app.field].key, "horizontal_shape");
        fixtures::feed_design(&mut app);
        let e = app.figures.clone().unwrap().unwrap();
        assert_eq!(e, stickslip::evaluate(&app.design).unwrap());
        let text = screen_text(&render(&app, 120, 40));
        assert!(
            text.contains(&format!("shape_h {}", shape.name())),
            "{text}"
        );
        assert_eq!(text.contains("V (V) over one period"), shape != Shape::Sine);
        // A triangle and a sine of the same amplitude move the robot differently; the Fourier
        // series with only b1 = 1 is the sine.
        let same = shape == Shape::Sine || shape == Shape::Fourier;
        assert_eq!(e.mean_velocity == sine.mean_velocity, same, "{shape:?}");
        expected.push(shape);
    }
    assert_eq!(expected.last(), Some(&Shape::Sine));
    app.update(Msg::Key(Key::Left { large: true }));
    assert_eq!(app.design.drive.horizontal_wave.shape(), Shape::Fourier);
    app.update(Msg::Key(Key::Left { large: false }));
    assert_eq!(app.design.drive.horizontal_wave.shape(), Shape::Trapezoid);
}

/// A shape is typed by its name; a name the engine does not have is refused with the names.
#[test]
fn a_shape_is_typed_by_name_and_a_wrong_one_refused() {
    let mut app = fed_on(Design::table4(), "vertical_shape");
    type_value(&mut app, "trapezoid");
    assert_eq!(app.design.drive.vertical_wave.shape(), Shape::Trapezoid);
    let before = app.design;
    type_value(&mut app, "square");
    assert_eq!(app.design, before);
    let (text, error) = app.message.clone().unwrap();
    assert!(error && text.contains(&Shape::NAMES.join(", ")), "{text}");
    type_value(&mut app, "7");
    assert_eq!(app.design, before);
    assert!(app.message.clone().unwrap().0.contains("none of"));
}

/// A trapezoid whose rise twice and hold exceed the period is refused, as a preset with it
/// would be: the explorer never holds a design that `s` would write and a preset refuse.
#[test]
fn a_trapezoid_longer_than_its_period_is_refused() {
    let mut d = Design::table4();
    d.set("horizontal_shape", Shape::parse("trapezoid").unwrap())
        .unwrap();
    d.set("horizontal_rise", 0.45).unwrap();
    d.set("horizontal_hold", 0.1).unwrap();
    let mut app = fed_on(d, "horizontal_hold");
    let effects = app.update(Msg::Key(Key::Right { large: false }));
    assert!(effects.is_empty() && app.design == d);
    let (text, error) = app.message.clone().unwrap();
    assert!(error && text.contains("2·rise + hold <= 1"), "{text}");
    // Down it goes.
    app.update(Msg::Key(Key::Left { large: false }));
    assert!((app.design.drive.horizontal_wave.hold() - 0.09).abs() < 1e-12);
}

/// Undo to a design with fewer rows before the cursor keeps the cursor on its field.
#[test]
fn the_cursor_stays_on_its_field_when_rows_come_and_go() {
    let mut app = fed_on(Design::table4(), "horizontal_shape");
    app.update(Msg::Key(Key::Right { large: false }));
    app.field = position(&app, "vertical_shape");
    app.update(Msg::Key(Key::Char('u')));
    assert_eq!(app.design, Design::table4());
    assert_eq!(app.fields()[app.field].key, "vertical_shape");
}

/// Every number the explorer shows for the sawtooth design is what `stickslip simulate --set
/// horizontal_shape=sawtooth --set horizontal_rise=0.9` prints, and its headless summary is
/// simulate's text.
#[test]
fn a_sawtooth_designs_numbers_are_simulates() {
    let set = [
        "--set",
        "horizontal_shape=sawtooth",
        "--set",
        "horizontal_rise=0.9",
    ];
    let simulate = stickslip().arg("simulate").args(set).output();
    simulate.assert_exit(0);
    let printed = simulate.stdout_text();
    let tui = stickslip().arg("tui").args(set).output();
    tui.assert_exit(0);
    assert_eq!(tui.stdout_text(), printed);
    let app = fed_on(sawtooth(), "horizontal_rise");
    let screen = screen_text(&render(&app, 120, 40));
    // (explorer label, simulate label, half the explorer's last decimal)
    for (shown, said, half) in [
        ("v    ", "mean velocity", 0.5e-5),
        ("P friction ", "P̄ friction", 0.5e-5),
        ("P input    ", "P_in input power", 0.5e-5),
        ("Nmin ", "least normal force", 0.5e-4),
        ("stick M ", "sticking            M ", 0.5),
        ("% mh ", "% of the time, mh ", 0.5),
        ("steady after ", "steady after ", 0.0),
    ] {
        let a = number_after(&screen, shown);
        let b = number_after(&printed, said);
        // simulate prints one more decimal than the explorer: both round the same value.
        assert!(
            (a - b).abs() <= half + half / 10.0,
            "{shown}: {a} against {b}"
        );
    }
    // v̄ < 0: neither gives a ratio.
    assert!(screen.contains("v/P  - (needs v > 0)") && printed.contains("v/P                 -"));
    assert!(screen.contains("rise_h  0.900") && screen.contains("shape_h sawtooth"));
}

/// `w` on rise_h sweeps horizontal_rise over the table's range; each point is `evaluate`'s.
#[test]
fn the_sweep_panel_runs_along_horizontal_rise() {
    let mut app = fed_on(sawtooth(), "horizontal_rise");
    let effects = app.update(Msg::Key(Key::Char('w')));
    let [Effect::Sweep { key, values, .. }] = effects.as_slice() else {
        panic!("{effects:?}")
    };
    let spec = stickslip::model::spec("horizontal_rise").unwrap();
    assert_eq!(*key, "horizontal_rise");
    assert_eq!((values[0], values[values.len() - 1]), (spec.min, spec.max));
    let at = position(&app, "horizontal_rise");
    fixtures::open_sweep(&mut app, at);
    let sweep = app.sweep.clone().unwrap();
    assert!((sweep.values[sweep.selected] - 0.9).abs() < 0.02);
    let mut d = sawtooth();
    d.set("horizontal_rise", sweep.values[3]).unwrap();
    let Some(Ok(p)) = &sweep.results[3] else {
        panic!("no point")
    };
    let e = stickslip::evaluate(&d).unwrap();
    assert_eq!((p.velocity, p.power), (e.mean_velocity, e.mean_power));
    let text = screen_text(&render(&app, 120, 40));
    assert!(text.contains("sweep rise_h 41/41"), "{text}");
    // A shape is not a number to sweep.
    app.sweep = None;
    app.field = position(&app, "horizontal_shape");
    assert!(app.update(Msg::Key(Key::Char('w'))).is_empty());
    assert!(app.message.clone().unwrap().0.contains("←/→ cycle shape_h"));
}
