//! Explorers fed with deterministic results, shared by the explorer's tests and its benchmark:
//! the real figures and steady-orbit samples of a design (as the simulation worker computes
//! them) and a synthetic optimizer view (not a live NSGA-II run), so snapshots do not move when
//! the optimizer changes.

use super::workers::{tracer, Orbit};
use super::{App, FrontPoint, Msg, OptimizerView, SAMPLES_PER_SPAN};
use std::f64::consts::PI;
use stickslip_engine::model::Design;

/// A synthetic population of `n` members around Table 4: a front v̄ = a·√P̄ of acceptable
/// members, every third one behind it, and every fifth one separating; the input power a few
/// times P̄, most so in the middle of the front, so that least P̄ and least P_in are different
/// orders. Ranked by v̄/P̄ as the worker ranks them.
pub fn synthetic_view(n: usize) -> OptimizerView {
    let points: Vec<FrontPoint> = (0..n)
        .map(|i| {
            let s = (i as f64 + 0.5) / n.max(1) as f64;
            let power = (0.03 + 0.12 * s) * 1e-3;
            let behind = i % 3 == 1;
            let separating = i % 5 == 4;
            let velocity = 0.29e-3 * (power * 1e3).sqrt() * if behind { 0.8 } else { 1.0 };
            FrontPoint {
                velocity,
                power,
                input_power: power * (2.0 + 6.0 * (1.0 - s) * (0.4 + s)),
                acceptable: !separating,
                first_front: !behind,
                min_normal_force: if separating {
                    -0.05
                } else {
                    0.05 + 0.3 * (1.0 - s)
                },
                x: vec![
                    0.0147 * (0.8 + 0.4 * s),
                    0.0036,
                    9306.0 * (0.9 + 0.2 * s),
                    0.35 * PI,
                ],
            }
        })
        .collect();
    let mut ranked: Vec<usize> = (0..n)
        .filter(|&i| points[i].acceptable && points[i].first_front)
        .collect();
    let ratio = |i: usize| points[i].velocity / points[i].power;
    ranked.sort_by(|&a, &b| ratio(b).total_cmp(&ratio(a)).then(a.cmp(&b)));
    OptimizerView {
        generation: 3,
        generations: 200,
        evaluations: 4 * n as u64,
        evaluations_per_second: 5000.0,
        front_size: points.iter().filter(|p| p.first_front).count(),
        acceptable: points.iter().filter(|p| p.acceptable).count(),
        hypervolume: 0.5,
        running: true,
        points,
        ranked,
    }
}

/// Feeds `app` the figures and a span of steady-orbit samples of its design, as the simulation
/// worker would send them.
pub fn feed_design(app: &mut App) {
    let design = app.design;
    let version = app.version;
    let start = stickslip_engine::dynamics::Start::SteadyGuess;
    let eval = stickslip_engine::metrics::evaluate_keeping_state(&design, start);
    let settled = eval.as_ref().ok().map(|(e, z)| Orbit::of(&design, e, *z));
    let eval = eval.map(|(e, _)| e);
    let samples = match (app.from_rest, settled) {
        (true, _) => samples(&design, app.span(), None),
        (false, Some(t)) => samples(&design, app.span(), Some(t)),
        // No steady orbit: the worker streams nothing.
        (false, None) => Vec::new(),
    };
    app.update(Msg::Figures {
        version,
        result: eval.map_err(|e| e.to_string()),
    });
    app.update(Msg::Samples { version, samples });
}

/// A span of samples, from rest or on the steady orbit.
fn samples(
    design: &Design,
    span: f64,
    orbit: Option<Orbit>,
) -> Vec<stickslip_engine::trace::Sample> {
    let mut t = tracer(design, span, orbit, None);
    (0..SAMPLES_PER_SPAN)
        .map_while(|_| t.next_sample().ok())
        .collect()
}

/// An explorer on `design` with its figures, steady-orbit samples and the synthetic view of
/// `members` members.
pub fn fed_app(design: Design, source: &str, members: usize) -> App {
    let (mut app, _) = App::new(design, source);
    feed_design(&mut app);
    app.update(Msg::Optimizer(synthetic_view(members)));
    app
}

/// Opens the sweep panel of `field` (an index into [`App::fields`]) on `app` with every point
/// evaluated, as the sweep thread would send them.
pub fn open_sweep(app: &mut App, field: usize) {
    let field = app.fields()[field];
    let mut s = super::sweep::Sweep::new(field, app.design, 1);
    let key = field.key;
    for (r, &v) in s.results.iter_mut().zip(&s.values) {
        let mut d = app.design;
        *r = Some(
            d.set(key, v)
                .map_err(|e| e.to_string())
                .and_then(|()| d.check_consistency())
                .and_then(|()| stickslip_engine::metrics::evaluate(&d).map_err(|e| e.to_string()))
                .map(|e| super::sweep::SweepPoint {
                    velocity: e.mean_velocity,
                    power: e.mean_power,
                    min_normal_force: e.min_normal_force,
                    separated: e.separated,
                }),
        );
    }
    app.sweep = Some(s);
}

/// The text of a rendered terminal buffer, row by row (for tests of what the explorer shows).
pub fn buffer_text(buf: &ratatui::buffer::Buffer) -> String {
    let mut s = String::new();
    for y in 0..buf.area.height {
        for x in 0..buf.area.width {
            s.push_str(buf[(x, y)].symbol());
        }
        s.push('\n');
    }
    s
}
