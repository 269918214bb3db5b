//! The explorer's state driven through `update` alone: the Study group's bounds, the powers,
//! the keys. (The screens are tested in `tui::tests`.)

use super::fixtures::{buffer_text, fed_app as fed};
use super::study::LIMITS;
use super::{App, Effect, FrontPoint, Key, Msg, Order};
use crate::app::fields::FIELDS;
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
    app.field = FIELDS.len() + at;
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
