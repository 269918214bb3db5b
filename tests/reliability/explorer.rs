//! Reliability reproducers: explorer. Quitting never waits on work (a slow design, a huge
//! population), signals restore the terminal, options and typed values are refused in the
//! user's words, and a failed evaluation shows why.

use super::support::{self, stickslip, Tmux};
use ratatui::backend::TestBackend;
use ratatui::symbols::Marker;
use ratatui::Terminal;
use std::path::Path;
use std::time::Duration;
use stickslip::app::workers::{Headless, OptimizerOptions, Workers};
use stickslip::app::{App, Effect, Key, Msg, OptimizerCommand};
use stickslip::tui::render::{draw, Theme};
use stickslip::Design;

/// Longer than any cancelled work takes; a worker still busy after it is hung.
const HANG: Duration = Duration::from_secs(10);

/// Keys that make an evaluation run for minutes: 10^6 periods at 1 kHz must be simulated
/// before measuring, and the work limits are lifted.
const SLOW: [(&str, f64); 5] = [
    ("frequency", 1000.0),
    ("max_settle_periods", 1e6),
    ("min_settle_periods", 1e6),
    ("max_steps", 1e10),
    ("max_events", 1e9),
];

fn slow_design() -> Design {
    let mut d = Design::table4();
    for (key, value) in SLOW {
        d.set(key, value).unwrap();
    }
    d
}

fn slow_args() -> Vec<String> {
    SLOW.iter()
        .flat_map(|(k, v)| ["--set".to_string(), format!("{k}={v}")])
        .collect()
}

fn no_optimizer() -> OptimizerOptions {
    OptimizerOptions {
        enabled: false,
        ..OptimizerOptions::default()
    }
}

#[test]
fn quitting_cancels_a_simulation_deep_in_a_slow_design() {
    let dir = tempfile::tempdir().unwrap();
    let h = Headless::new(slow_design(), no_optimizer(), dir.path());
    // Let the worker get well into the evaluation.
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        h.stop_within(HANG),
        "the simulation worker is still running"
    );
}

#[test]
fn quitting_cancels_an_optimizer_evaluation_of_a_slow_design() {
    let dir = tempfile::tempdir().unwrap();
    let options = OptimizerOptions {
        population: Some(8),
        ..OptimizerOptions::default()
    };
    let h = Headless::new(slow_design(), options, dir.path());
    // Let both workers get well into their evaluations.
    std::thread::sleep(Duration::from_millis(300));
    assert!(h.stop_within(HANG), "a worker is still running");
}

#[test]
fn quitting_cancels_an_initial_population_of_a_million() {
    let dir = tempfile::tempdir().unwrap();
    let options = OptimizerOptions {
        population: Some(1_000_000),
        ..OptimizerOptions::default()
    };
    let mut h = Headless::new(Design::table4(), options, dir.path());
    // The figures come while the optimizer is busy with its first population.
    assert!(h.wait_until(HANG, |a| a.figures.is_some()));
    assert_eq!(
        h.app.optimizer.evaluations, 0,
        "no view before the population is ready"
    );
    assert!(h.stop_within(HANG), "the optimizer worker is still running");
}

#[test]
fn a_new_design_is_not_stuck_behind_a_slow_old_one() {
    let dir = tempfile::tempdir().unwrap();
    let (workers, rx) = Workers::start(&slow_design(), no_optimizer(), dir.path());
    let simulate = |design: Design, version| Effect::Simulate {
        design: Box::new(design),
        span: 1e-3,
        version,
        from_rest: false,
    };
    workers.perform(simulate(slow_design(), 0));
    std::thread::sleep(Duration::from_millis(300));
    workers.perform(simulate(Design::table4(), 1));
    let figures = std::iter::from_fn(|| rx.recv_timeout(HANG).ok()).find_map(|m| match m {
        Msg::Figures { version, result } => Some((version, result)),
        _ => None,
    });
    let (version, result) = figures.expect("the new design's figures arrive");
    assert_eq!(version, 1, "the slow design's figures never come");
    assert!(result.is_ok(), "{result:?}");
    assert!(workers.stop_within(HANG));
}

#[test]
fn a_restart_is_not_stuck_behind_a_slow_old_run() {
    let dir = tempfile::tempdir().unwrap();
    let options = OptimizerOptions {
        population: Some(8),
        ..OptimizerOptions::default()
    };
    let (workers, rx) = Workers::start(&slow_design(), options, dir.path());
    std::thread::sleep(Duration::from_millis(300));
    let study = stickslip::study::Study::constrained(&Design::table4());
    let restart = OptimizerCommand::Restart(Box::new(Design::table4()), Box::new(study));
    workers.perform(Effect::Optimizer(restart));
    let view = std::iter::from_fn(|| rx.recv_timeout(HANG).ok()).find_map(|m| match m {
        Msg::Optimizer(v) => Some(v),
        _ => None,
    });
    let view = view.expect("the new run reports");
    // The new run's initial population: the old run, minutes per evaluation, never reports.
    assert_eq!((view.generation, view.evaluations), (0, 8), "{view:?}");
    assert!(workers.stop_within(HANG));
}

/// The binary in tmux, in a folder of its own (given to `act`): `act` (keys, a signal) must end
/// it with the terminal restored.
fn exits_restored(name: &str, args: &[String], act: impl FnOnce(&Tmux, &Path)) {
    if !Tmux::available() {
        eprintln!("note: tmux is not installed; skipping the terminal test `{name}`");
        return;
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let dir = tempfile::tempdir().unwrap();
    let t = Tmux::start_in(dir.path(), name, &args);
    let up = support::wait_for(HANG, || t.display("#{alternate_on}") == "1");
    assert!(up, "the explorer starts: {}", t.capture());
    act(&t, dir.path());
    let exited = support::wait_for(HANG, || t.capture().contains("EXITED"));
    assert!(exited, "the explorer still runs: {}", t.capture());
    assert!(t.capture().contains("EXITED 0"), "{}", t.capture());
    assert_eq!(t.display("#{alternate_on}"), "0", "alternate screen left");
    assert_eq!(t.display("#{cursor_flag}"), "1", "cursor shown");
    let stty = t.stty();
    let cooked = |flag: &str| stty.split_whitespace().any(|w| w == flag);
    assert!(cooked("icanon") && cooked("echo"), "raw mode left: {stty}");
    // Bracketed paste is off: the shell's terminal echoes a paste without the brackets.
    t.paste("pasted-after-exit");
    let echoed = support::wait_for(HANG, || t.capture().contains("pasted-after-exit"));
    assert!(echoed, "{}", t.capture());
    let left_on = t.capture().contains("200~");
    assert!(!left_on, "bracketed paste left on: {}", t.capture());
}

fn signal(t: &Tmux, name: &str) {
    let pid = t.program_pid().expect("the explorer runs").to_string();
    let ok = std::process::Command::new("kill")
        .args([&format!("-{name}"), &pid])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -{name} {pid}");
}

#[test]
fn q_quits_a_slow_design_with_a_million_population() {
    let mut args = slow_args();
    args.extend(["--population".to_string(), "1000000".to_string()]);
    exits_restored("q", &args, |t, _| {
        std::thread::sleep(Duration::from_millis(300));
        t.send_keys("q");
    });
}

#[test]
fn sigterm_restores_the_terminal() {
    exits_restored("term", &slow_args(), |t, _| signal(t, "TERM"));
}

#[test]
fn sighup_restores_the_terminal() {
    exits_restored("hup", &slow_args(), |t, _| signal(t, "HUP"));
}

#[test]
fn population_and_generations_are_bounded_as_in_presets() {
    for (option, value, range) in [
        ("--population", "2000000", "[4, 1e6]"),
        ("--population", "2", "[4, 1e6]"),
        ("--generations", "20000000", "[0, 1e7]"),
    ] {
        let out = stickslip().args([option, value]).output();
        let err = out.stderr_text();
        assert_eq!(out.code(), Some(2), "{option} {value}: {err}");
        assert!(err.contains(option) && err.contains(range), "{err}");
    }
}

/// Types `text` into field `field` (index in display order) and returns the message shown.
fn typed(field: usize, text: &str) -> (App, String) {
    let (mut app, _) = App::new(Design::table4(), "test");
    app.field = field;
    app.update(Msg::Key(Key::Enter));
    for c in text.chars() {
        app.update(Msg::Key(Key::Char(c)));
    }
    app.update(Msg::Key(Key::Enter));
    let message = app.message.clone().expect("a message").0;
    (app, message)
}

#[test]
fn typed_values_are_refused_in_the_fields_unit() {
    let (app, m) = typed(0, "-5");
    assert!(m.contains("-5 g is outside [10, 200] g"), "{m}");
    assert_eq!(app.design.robot.main_mass, Design::table4().robot.main_mass);
    let (_, m) = typed(3, "0.000001");
    assert!(m.contains("0.000001 kHz is outside [1, 50] kHz"), "{m}");
    let (_, m) = typed(4, "40");
    assert!(m.contains("40 pi rad is outside [-31.8"), "{m}");
    assert!(m.ends_with("] pi rad; phi unchanged"), "{m}");
    let (_, m) = typed(0, "abc");
    assert!(m.contains("`abc` is not a number"), "{m}");
    // The field is in pi rad already: a `pi` suffix is the unit, not a second factor of pi.
    let (app, m) = typed(4, "0.4pi");
    assert_eq!(app.design.drive.phase, 0.4 * std::f64::consts::PI, "{m}");
    let (_, m) = typed(3, "9 kg");
    assert!(
        m.contains("`9 kg`: `kg` is not a unit of frequency; it takes Hz"),
        "{m}"
    );
}

#[test]
fn typed_bounds_are_accepted() {
    let (app, m) = typed(0, "200");
    assert_eq!(app.design.robot.main_mass, 0.2, "{m}");
    let (app, m) = typed(4, "1");
    assert_eq!(app.design.drive.phase, std::f64::consts::PI, "{m}");
    let (app, m) = typed(3, "50");
    assert_eq!(app.design.drive.frequency, 50e3, "{m}");
}

fn screen(app: &App) -> String {
    let theme = Theme {
        marker: Marker::Braille,
        color: false,
    };
    let mut term = Terminal::new(TestBackend::new(80, 24)).unwrap();
    term.draw(|f| draw(f, app, &theme)).unwrap();
    stickslip_test_support::fixtures::buffer_text(term.backend().buffer())
}

#[test]
fn a_failed_evaluation_shows_why_not_numbers() {
    let mut design = Design::table4();
    // Table 4 settles in 2 periods of 106 steps: ten measured need more than 1,000.
    design.set("max_steps", 1e3).unwrap();
    design.set("window_periods", 10.0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut h = Headless::new(design, no_optimizer(), dir.path());
    assert!(h.wait_until(HANG, |a| a.figures.is_some()));
    let reason = match &h.app.figures {
        Some(Err(e)) => e.clone(),
        other => panic!("the evaluation must fail: {other:?}"),
    };
    assert!(reason.contains("max_steps"), "{reason}");
    let text = screen(&h.app);
    assert!(
        text.contains("failed:") && text.contains("max_steps"),
        "{text}"
    );
    // No figure lines: not v/P, not Nmin (the Study group's `Nmin>=` is a bound), and no NaN.
    assert!(
        !text.contains("NaN") && !text.contains("Nmin ") && !text.contains("v/P  "),
        "{text}"
    );
    assert!(h.stop_within(HANG));
}

/// A paste into the explorer is one event, not keys: pasted text with a `q` and `s`es (quit,
/// save) neither quits nor writes a preset, and `q` then quits with the terminal restored.
#[test]
fn pasted_text_is_not_keys() {
    let args = ["--no-optimizer".to_string()];
    exits_restored("paste", &args, |t, dir| {
        t.paste("see results: stickslip sweep phase\nsaves; q");
        let said = support::wait_for(HANG, || t.capture().contains("paste ignored"));
        assert!(said, "no word of the paste: {}", t.capture());
        assert_eq!(t.display("#{alternate_on}"), "1", "{}", t.capture());
        assert!(support::names_in(dir).is_empty(), "a paste wrote files");
        t.send_keys("q");
    });
}
