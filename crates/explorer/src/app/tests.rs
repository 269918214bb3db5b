//! The explorer's state driven through `update` alone: the Study group's bounds, the powers,
//! the keys. (The screens are tested in `tui::tests`.)

use super::fixtures::{buffer_text, fed_app as fed};
use super::study::LIMITS;
use super::{App, Effect, FrontPoint, Key, Msg, Order};
use stickslip_engine::figures::Fig;
use stickslip_engine::model::Design;

/// The Table 4 design's figures and steady orbit, and a synthetic view of 24 members.
fn fed_app() -> App {
    fed(Design::table4(), "built-in Table 4", 24)
}

fn press(app: &mut App, keys: &[Key]) -> Vec<Effect> {
    keys.iter().flat_map(|&k| app.update(Msg::Key(k))).collect()
}

/// Types `text` into the selected field or bound and applies it.
fn type_value(app: &mut App, text: &str) -> Vec<Effect> {
    let mut effects = press(app, &[Key::Enter]);
    for c in text.chars() {
        effects.extend(app.update(Msg::Key(Key::Char(c))));
    }
    effects.extend(press(app, &[Key::Enter]));
    effects
}

/// The Study group's field of `figure`.
fn select_limit(app: &mut App, figure: Fig) {
    let at = LIMITS.iter().position(|l| l.figure == figure).unwrap();
    app.focus = super::Focus::Design;
    app.field = app.fields().len() + at;
}

fn screen(app: &App, w: u16, h: u16) -> String {
    let theme = crate::tui::render::Theme {
        marker: ratatui::symbols::Marker::Braille,
        color: true,
    };
    let mut term = ratatui::Terminal::new(ratatui::backend::TestBackend::new(w, h)).unwrap();
    term.draw(|f| crate::tui::render::draw(f, app, &theme))
        .unwrap();
    buffer_text(term.backend().buffer())
}

fn listed(app: &App) -> Vec<&FrontPoint> {
    app.ordered
        .iter()
        .map(|&i| &app.optimizer.points[i])
        .collect()
}

/// `o` offers the input power, what the amplifier delivers, beside the friction power, by
/// name; the two are different orders.
#[test]
fn the_list_orders_by_input_power_beside_friction_power() {
    let mut app = fed_app();
    let mut names = Vec::new();
    for _ in 0..5 {
        press(&mut app, &[Key::Char('o')]);
        names.push(app.order.name());
    }
    assert_eq!(names, ["v", "P friction", "P input", "Nmin", "v/P"]);
    while app.order != Order::Power {
        press(&mut app, &[Key::Char('o')]);
    }
    let by_friction: Vec<usize> = app.ordered.clone();
    press(&mut app, &[Key::Char('o')]);
    assert_eq!(app.order, Order::InputPower);
    let p_in: Vec<f64> = listed(&app).iter().map(|p| p.input_power).collect();
    assert!(p_in.windows(2).all(|w| w[0] <= w[1]), "{p_in:?}");
    assert_ne!(app.ordered, by_friction, "the same order as P friction");
    assert!(screen(&app, 120, 40).contains("Front by P input:"));
    // A study that selects the least input power orders the list so at once.
    let mut study = app.study.clone();
    study.select = Some(stickslip_design::study::Objective::parse("min:input_power").unwrap());
    let (app, _) = App::new(Design::table4(), "test");
    assert_eq!(app.with_study(study).order, Order::InputPower);
}

/// The Study group caps the input power apart from the friction power: each bound acts on its
/// own figure, and the panel names both.
#[test]
fn the_study_group_caps_input_power_apart_from_friction_power() {
    let mut app = fed_app();
    select_limit(&mut app, Fig::InputPower);
    type_value(&mut app, "0.3mW");
    let texts: Vec<String> = app.study.constraints.iter().map(|c| c.text()).collect();
    assert_eq!(texts, ["input_power <= 0.0003"]);
    let listed = listed(&app);
    assert!(!listed.is_empty());
    assert!(listed.iter().all(|p| p.input_power <= 3e-4));
    // Members under the cap on friction power but over the one on input power are re-marked.
    let over = |p: &FrontPoint| p.acceptable && p.input_power > 3e-4;
    assert!(app.optimizer.points.iter().any(over));
    assert!(app
        .optimizer
        .points
        .iter()
        .filter(|p| over(p))
        .all(|p| !app.acceptable(p)));
    let text = screen(&app, 120, 40);
    for needle in ["P fric<= off", "P in<=   0.3000 mW"] {
        assert!(text.contains(needle), "{needle} missing:\n{text}");
    }
    // The selected member shows both powers, by name.
    press(&mut app, &[Key::Char('b')]);
    let p = app.selected().unwrap().clone();
    let text = screen(&app, 120, 40);
    for needle in [
        format!("P fric {:.5} mW", p.power * 1e3),
        format!("P in {:.5} mW", p.input_power * 1e3),
    ] {
        assert!(text.contains(&needle), "{needle} missing:\n{text}");
    }
}

/// The optimizer's view carries each member's input power as the study reported it.
#[test]
fn a_front_point_carries_the_members_input_power() {
    use stickslip_design::study::{nsga2_settings, problem::extra, Study, StudyProblem};
    let design = Design::table4();
    let settings = stickslip_nsga2::Settings {
        population: 4,
        ..nsga2_settings(&design.optimizer)
    };
    let problem = StudyProblem::new(design, Study::constrained(&design));
    let engine = stickslip_nsga2::Nsga2::new(std::sync::Arc::new(problem), settings);
    let snapshot = engine.snapshot();
    let view = super::workers::view_of(&snapshot, 1, 0.0, true);
    for (p, i) in view.points.iter().zip(snapshot.population) {
        let p_in = i.outcome.extra[extra::INPUT_POWER];
        assert!(p_in.is_nan() || p_in > p.power, "{p_in} vs {}", p.power);
        assert_eq!(p.input_power.to_bits(), p_in.to_bits());
    }
}

/// The members meeting `v >= floor` that the optimizer found acceptable, counted from the
/// points themselves.
fn meeting_floor(app: &App, floor: f64) -> Vec<FrontPoint> {
    let points = app.optimizer.points.iter();
    points
        .filter(|p| p.acceptable && p.velocity >= floor)
        .cloned()
        .collect()
}

/// A bound acts at once: the count beside the list, the list, `b` and the messages all go by
/// the study as it is now, never by the one the optimizer last ranked under.
#[test]
fn a_bound_re_marks_the_front_at_once() {
    let mut app = fed_app();
    let all = app.optimizer.points.iter().filter(|p| p.acceptable).count();
    select_limit(&mut app, Fig::MeanVelocity);
    type_value(&mut app, "0.09mm/s");
    let meeting = meeting_floor(&app, 0.09e-3);
    assert!(
        !meeting.is_empty() && meeting.len() < all,
        "{} of {all}",
        meeting.len()
    );
    assert_eq!(app.acceptable_count(), meeting.len());
    let wide = screen(&app, 120, 40);
    let count = format!("acceptable {}", meeting.len());
    assert!(wide.contains(&count), "{count} missing:\n{wide}");
    let narrow = screen(&app, 80, 24);
    let ok = format!("ok {}", meeting.len());
    assert!(narrow.contains(&ok), "{ok} missing:\n{narrow}");
    assert!(listed(&app).iter().all(|p| p.velocity >= 0.09e-3));
    // `b`: the largest v/P among the first-front members that meet the floor.
    press(&mut app, &[Key::Char('b')]);
    let ratio = |p: &FrontPoint| p.velocity / p.power;
    let best = meeting
        .iter()
        .filter(|p| p.first_front)
        .map(ratio)
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(ratio(app.selected().unwrap()), best);
    // A floor no member meets: nothing acceptable, said the same way everywhere.
    select_limit(&mut app, Fig::MeanVelocity);
    type_value(&mut app, "1mm/s");
    press(&mut app, &[Key::Char('b')]);
    assert_eq!(app.acceptable_count(), 0);
    let (text, error) = app.message.clone().unwrap();
    assert!(error && text.contains("no acceptable member yet"), "{text}");
    let wide = screen(&app, 120, 40);
    for needle in ["acceptable 0", "no acceptable member yet"] {
        assert!(wide.contains(needle), "{needle} missing:\n{wide}");
    }
}

/// A bound carries the optimizer on under the new study, from the variables of the members
/// it last reported, without `r`; stepping a bound does too. Before any report it starts
/// afresh; without an optimizer nothing is sent.
#[test]
fn a_bound_carries_the_optimizer_on_from_its_population() {
    use super::OptimizerCommand::{Continue, Restart};
    let mut app = fed_app();
    select_limit(&mut app, Fig::MinNormalForce);
    let effects = type_value(&mut app, "0.1N");
    let seeds: Vec<Vec<f64>> = app.optimizer.points.iter().map(|p| p.x.clone()).collect();
    let [Effect::Optimizer(Continue(design, study, from))] = effects.as_slice() else {
        panic!("{effects:?}")
    };
    assert_eq!((**design, &**study, from), (app.design, &app.study, &seeds));
    assert_eq!(LIMITS[0].bound(study), Some(0.1));
    let effects = press(&mut app, &[Key::Right { large: false }]);
    let [Effect::Optimizer(Continue(_, study, _))] = effects.as_slice() else {
        panic!("{effects:?}")
    };
    assert_eq!(LIMITS[0].bound(study), Some(0.1 * 1.01));
    let (mut fresh, _) = App::new(Design::table4(), "test");
    select_limit(&mut fresh, Fig::MinNormalForce);
    let effects = type_value(&mut fresh, "0.1N");
    assert!(
        matches!(effects.as_slice(), [Effect::Optimizer(Restart(..))]),
        "{effects:?}"
    );
    let mut off = fed_app().without_optimizer();
    select_limit(&mut off, Fig::MinNormalForce);
    assert!(type_value(&mut off, "0.1N").is_empty());
}

/// Longer than any of these runs takes on a loaded machine.
const PATIENCE: std::time::Duration = std::time::Duration::from_secs(120);

fn sorted_genes(points: &[FrontPoint]) -> Vec<Vec<u64>> {
    let mut genes: Vec<Vec<u64>> = points
        .iter()
        .map(|p| p.x.iter().map(|v| v.to_bits()).collect())
        .collect();
    genes.sort();
    genes
}

/// The optimizer worker carries out a bound's change: a run from the members it had, evaluated
/// under the new study, paused when it was paused.
#[test]
fn the_optimizer_goes_on_from_its_population_under_the_new_study() {
    use super::workers::{Headless, OptimizerOptions};
    let dir = tempfile::tempdir().unwrap();
    let options = OptimizerOptions {
        population: Some(20),
        generations: Some(10_000),
        ..OptimizerOptions::default()
    };
    let mut h = Headless::new(Design::table4(), options, dir.path());
    assert!(h.wait_until(PATIENCE, |a| a.optimizer.generation >= 2));
    h.key(Key::Char('p'));
    assert!(h.wait_until(PATIENCE, |a| !a.optimizer.running));
    let seeds = sorted_genes(&h.app.optimizer.points);
    select_limit(&mut h.app, Fig::MinNormalForce);
    for k in [Key::Enter, Key::Char('0'), Key::Char('.'), Key::Char('2')] {
        h.key(k);
    }
    h.key(Key::Enter);
    let seeded = |a: &App| a.optimizer.generation == 0 && a.optimizer.evaluations == 20;
    assert!(h.wait_until(PATIENCE, seeded));
    let view = h.app.optimizer.clone();
    assert_eq!(sorted_genes(&view.points), seeds);
    assert!(!view.running, "a paused optimizer stays paused");
    let acceptable = view.points.iter().filter(|p| p.acceptable);
    assert!(acceptable.clone().all(|p| p.min_normal_force >= 0.2));
    h.key(Key::Char('p'));
    assert!(h.wait_until(PATIENCE, |a| a.optimizer.generation >= 1));
    assert!(h.stop());
}

/// The README's tuning task, key for key as it gives them: v̄ ≥ 0.1 mm/s and N_min ≥ 0.1 N in
/// the Study group (the optimizer goes on under them at once), then the acceptable member of
/// least input power applied and saved; the saved preset gives, as `simulate --preset` prints
/// them, the member's figures, within the bounds.
#[test]
fn the_readme_tuning_task_saves_a_design_within_its_bounds() {
    use super::workers::{Headless, OptimizerOptions};
    let dir = tempfile::tempdir().unwrap();
    let mut h = Headless::new(Design::table4(), OptimizerOptions::default(), dir.path());
    assert!(h.wait_until(PATIENCE, |a| a.optimizer.generation >= 1));
    let keys = |text: &str| text.chars().map(Key::Char).collect::<Vec<_>>();
    let mut typed = vec![Key::Up, Key::Enter];
    typed.extend(keys("0.1mm/s"));
    typed.extend([Key::Enter, Key::Up, Key::Up, Key::Up, Key::Enter]);
    typed.extend(keys("0.1N"));
    typed.push(Key::Enter);
    for k in typed {
        h.key(k);
    }
    let texts: Vec<String> = h.app.study.constraints.iter().map(|c| c.text()).collect();
    assert_eq!(
        texts,
        ["mean_velocity >= 0.0001", "min_normal_force >= 0.1"]
    );
    // The continued run's first report, then some generations of it.
    assert!(h.wait_until(PATIENCE, |a| a.optimizer.generation == 0));
    assert!(h.wait_until(PATIENCE, |a| a.optimizer.generation >= 10
        && !a.ordered.is_empty()));
    for k in [
        Key::Tab,
        Key::Char('o'),
        Key::Char('o'),
        Key::Char('o'),
        Key::Home,
    ] {
        h.key(k);
    }
    assert_eq!(h.app.order, Order::InputPower);
    let chosen = h.app.selected().unwrap().clone();
    let least = listed(&h.app)
        .iter()
        .map(|p| p.input_power)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(chosen.input_power, least);
    h.key(Key::Char('a'));
    h.key(Key::Char('s'));
    let saved = |a: &App| a.message.as_ref().is_some_and(|m| m.0.starts_with("saved"));
    assert!(h.wait_until(PATIENCE, saved), "{:?}", h.app.message);
    let message = h.app.message.clone().unwrap().0;
    let path = message.trim_start_matches("saved the design to ");
    let design = stickslip_engine::model::preset::load(std::path::Path::new(path)).unwrap();
    let e = stickslip_engine::metrics::evaluate(&design).unwrap();
    use stickslip_design::report::{figures_line, figures_text};
    let member = figures_text(
        chosen.velocity,
        chosen.power,
        chosen.input_power,
        chosen.min_normal_force,
    );
    assert_eq!(figures_line(&e), member);
    let printed = |x: f64| format!("{x:.6}").parse::<f64>().unwrap();
    assert!(printed(e.mean_velocity * 1e3) >= 0.1, "{member}");
    assert!(printed(e.min_normal_force) >= 0.1, "{member}");
    assert!(h.stop());
}

/// The key that closes the help does nothing else: `?` then `q` does not quit (and lose an
/// edited design), `?` then ↓ does not move the field; `?` and Esc close it too.
#[test]
fn the_key_that_closes_the_help_does_nothing_else() {
    let mut app = fed_app();
    press(&mut app, &[Key::Right { large: false }]);
    let design = app.design;
    for closer in [
        Key::Char('q'),
        Key::Down,
        Key::Char('?'),
        Key::Esc,
        Key::Char('s'),
    ] {
        press(&mut app, &[Key::Char('?')]);
        assert!(app.show_help);
        let effects = press(&mut app, &[closer]);
        assert!(effects.is_empty(), "{closer:?}: {effects:?}");
        assert!(!app.show_help && !app.quitting, "{closer:?}");
        assert_eq!((app.field, app.design), (0, design), "{closer:?}");
    }
}

/// Esc closes the sweep panel (as `w` does), from either panel.
#[test]
fn esc_closes_the_sweep_panel() {
    for focus in [None, Some(Key::Tab)] {
        let mut app = fed_app();
        let effects = press(&mut app, &[Key::Char('w')]);
        assert!(
            matches!(effects.as_slice(), [Effect::Sweep { .. }]),
            "{effects:?}"
        );
        press(&mut app, focus.as_slice());
        assert!(press(&mut app, &[Key::Esc]).is_empty());
        assert!(app.sweep.is_none(), "{focus:?}");
        assert_eq!(app.message.clone().unwrap().0, "sweep closed");
    }
}

/// `q` on a design that is neither the preset's nor saved asks once and quits on a second `q`;
/// another key in between asks again; a saved or preset design quits at once; Ctrl-C always.
#[test]
fn q_on_an_unsaved_design_asks_once() {
    let quits = |effects: Vec<Effect>| effects.contains(&Effect::Quit);
    let mut app = fed_app();
    assert!(
        quits(press(&mut app, &[Key::Char('q')])),
        "the preset quits at once"
    );
    let mut app = fed_app();
    press(&mut app, &[Key::Right { large: false }]);
    assert!(!quits(press(&mut app, &[Key::Char('q')])));
    let (text, _) = app.message.clone().unwrap();
    assert!(text.contains("q again to quit"), "{text}");
    assert!(!app.quitting);
    assert!(
        !quits(press(&mut app, &[Key::Down, Key::Char('q')])),
        "asks again"
    );
    assert!(quits(press(&mut app, &[Key::Char('q')])));
    // Saved: quits at once; changed again: asks.
    let mut app = fed_app();
    press(&mut app, &[Key::Right { large: false }]);
    let effects = press(&mut app, &[Key::Char('s')]);
    assert!(matches!(effects.as_slice(), [Effect::Save(_)]));
    app.update(Msg::Saved(Ok("stickslip-design.toml".into())));
    assert!(quits(press(&mut app, &[Key::Char('q')])));
    let mut app = fed_app();
    press(&mut app, &[Key::Right { large: false }, Key::Char('s')]);
    app.update(Msg::Saved(Err("disk full".into())));
    assert!(
        !quits(press(&mut app, &[Key::Char('q')])),
        "a failed save saved nothing"
    );
    assert!(quits(press(&mut app, &[Key::Interrupt])));
}

/// A status message gives way to the key bar [`MESSAGE_TIME`] after the first tick that saw it,
/// by the clock the ticks bring (no sleeping); a "q again" pending goes with it.
#[test]
fn the_key_bar_comes_back_after_a_message() {
    use super::MESSAGE_TIME;
    let mut app = fed_app();
    press(&mut app, &[Key::Char('w'), Key::Char('w')]);
    assert_eq!(app.message.clone().unwrap().0, "sweep closed");
    let bar = |app: &App| screen(app, 80, 24).lines().last().unwrap().to_string();
    assert!(bar(&app).contains("sweep closed"));
    let t0 = std::time::Instant::now();
    app.update(Msg::Tick(t0));
    app.update(Msg::Tick(
        t0 + MESSAGE_TIME - std::time::Duration::from_millis(1),
    ));
    assert!(bar(&app).contains("sweep closed"));
    let revision = app.revision;
    app.update(Msg::Tick(t0 + MESSAGE_TIME));
    assert!(app.message.is_none());
    assert!(app.revision > revision, "the frame is redrawn");
    assert!(bar(&app).starts_with("q quit  ? help"), "{}", bar(&app));
    // A new message starts its own time; a tick without one changes nothing.
    let revision = app.revision;
    app.update(Msg::Tick(t0 + 10 * MESSAGE_TIME));
    assert_eq!(app.revision, revision);
    press(&mut app, &[Key::Right { large: false }, Key::Char('q')]);
    let t1 = t0 + 20 * MESSAGE_TIME;
    app.update(Msg::Tick(t1));
    app.update(Msg::Tick(t1 + MESSAGE_TIME));
    assert!(app.message.is_none() && !app.quit_asked);
    assert!(
        !press(&mut app, &[Key::Char('q')]).contains(&Effect::Quit),
        "asks again"
    );
    // The prompt of a value being typed stays while it is typed.
    press(&mut app, &[Key::Esc, Key::Enter]);
    app.update(Msg::Tick(t1));
    app.update(Msg::Tick(t1 + 2 * MESSAGE_TIME));
    assert!(app.message.is_some() && app.editing.is_some());
}
