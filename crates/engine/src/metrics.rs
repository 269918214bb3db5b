//! Figures of merit over a steady-state window: mean velocity v̄, mean friction power P̄, least
//! normal force N_min, the share of time each contact sticks, and the energy balance.
//!
//! [`evaluate`] settles the motion (until the once-per-period state stops changing), then
//! measures whole periods. Powers are integrated on every segment between friction events, where
//! they are smooth, by a rule of degree 5 (see [`WindowAccumulator`]).

use crate::dynamics::{
    anderson::{Anderson, Point},
    newton::{self, Newton},
    system::{depends_only_on, idx, VERTICAL_TERMS},
    CancelFlag, Contact, Integrator, Observer, Segment, SimError, Start, State, System, Tangent,
};
use crate::figures::Fig;
use crate::model::Design;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// Energy bookkeeping over the window, in J per window (divide by
/// [`Evaluation::window_seconds`] for mean powers in W), and the balance residual.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct EnergyBalance {
    /// Work of the horizontal stack's drive force.
    pub input_horizontal: f64,
    /// Work of the vertical stack's drive force.
    pub input_vertical: f64,
    /// Heat at contact 1 (M).
    pub friction_main: f64,
    /// Heat at contact 2 (mh).
    pub friction_aux: f64,
    /// Heat in both stacks' dampers.
    pub damper: f64,
    /// Change of kinetic, elastic and gravitational energy over the window.
    pub stored_change: f64,
    /// What the residuals are relative to (J): the input, or where that is smaller, the
    /// rounding of the stored energies (see `ENERGY_ROUNDING`).
    pub scale: f64,
    /// (input − friction − damper − stored change) / scale: the integration error.
    pub residual: f64,
    /// (input − friction − damper) / scale: how steady the window is as well.
    pub steady_residual: f64,
}

impl EnergyBalance {
    /// Work both stacks' drive forces did (J).
    pub fn input(&self) -> f64 {
        self.input_horizontal + self.input_vertical
    }

    /// Heat at both contacts (J).
    pub fn friction(&self) -> f64 {
        self.friction_main + self.friction_aux
    }

    /// The residuals of these energies: (input − friction − damper − stored change) / scale
    /// and (input − friction − damper) / scale, 0 for a scale of 0.
    pub fn residuals(&self) -> (f64, f64) {
        let input = self.input();
        let dissipated = self.friction() + self.damper;
        let relative = |x: f64| {
            if self.scale > 0.0 {
                x / self.scale
            } else {
                0.0
            }
        };
        (
            relative(input - dissipated - self.stored_change),
            relative(input - dissipated),
        )
    }
}

/// Everything measured in one run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Evaluation {
    /// v̄ (m/s).
    pub mean_velocity: f64,
    /// P̄, mean friction power at both contacts (W): the paper's Eq. 8, the heat at the
    /// contacts, not what the stacks deliver (that is [`Evaluation::input_power`]).
    pub mean_power: f64,
    /// Mean power both stacks deliver to the mechanism (W): each stack's drive force kV·V(t)
    /// times its extension rate. In steady state it is P̄ plus the dampers' heat.
    pub input_power: f64,
    /// N_min over the window (N).
    pub min_normal_force: f64,
    /// N_min ≤ 0: the body lifts off and the model's `y = 0` is broken.
    pub separated: bool,
    /// Share of window time M sticks.
    pub stick_share_main: f64,
    /// Share of window time mh sticks.
    pub stick_share_aux: f64,
    /// Whether settling met its tolerance before `max_settle_periods`: always true for what
    /// [`evaluate`] returns (an unsettled run is an [`EvalError::Unsettled`]).
    pub settled: bool,
    /// Drive periods simulated before the window.
    pub settle_periods: u64,
    /// Period of the steady motion in drive periods (2 after a period doubling).
    pub orbit_periods: u64,
    /// Drive periods in the window (a multiple of `orbit_periods`).
    pub window_periods: u64,
    /// Length of the window (s): the energies over it divided by this are mean powers (W).
    pub window_seconds: f64,
    /// Friction events per drive period in the window.
    pub events_per_period: f64,
    /// Integration steps per drive period in the window (the settling grid's, or
    /// [`WINDOW_MIN_STEPS`] where that has fewer).
    pub steps_per_period: u64,
    /// Energy over the window.
    pub energy: EnergyBalance,
}

impl Evaluation {
    /// v̄/P̄ (m/J), the paper's selection figure; `None` unless v̄ > 0 and P̄ > 0.
    pub fn ratio(&self) -> Option<f64> {
        (self.mean_velocity > 0.0 && self.mean_power > 0.0)
            .then(|| self.mean_velocity / self.mean_power)
    }
}

/// Accumulates the window's integrals segment by segment.
#[derive(Clone, Debug)]
pub struct WindowAccumulator {
    duration: f64,
    /// Integrals of the [`Powers`] entries (J; the last entry, N, in N·s).
    integrals: Powers,
    stuck: [f64; 2],
    min_normal: f64,
    probe: Probe,
    /// The end of the last segment, its powers and their rates, which the next segment
    /// starts from.
    last_end: Option<(State, crate::dynamics::Mode, [Powers; 2])>,
}

impl WindowAccumulator {
    /// An empty accumulator for a system.
    pub fn new(sys: &System) -> Self {
        let probe = Probe::new(sys);
        WindowAccumulator {
            duration: 0.0,
            integrals: [0.0; 6],
            stuck: [0.0; 2],
            min_normal: f64::INFINITY,
            probe,
            last_end: None,
        }
    }

    /// The instantaneous powers at a state `z` and their rates of change, from `rate` = ż (zero
    /// without one: the midpoint needs only the values).
    #[inline(always)]
    fn powers(
        &self,
        sys: &System,
        mode: crate::dynamics::Mode,
        z: &State,
        rate: Option<&State>,
    ) -> [Powers; 2] {
        let q = self.probe.read(z);
        let dq = rate.map_or([0.0; 6], |r| self.probe.read(r));
        let (xd, ud, vd, normal, drive_h, drive_v) = (q[0], q[1], q[2], q[3], q[4], q[5]);
        let (dxd, dud, dvd, dnormal, ddrive_h, ddrive_v) =
            (dq[0], dq[1], dq[2], dq[3], dq[4], dq[5]);
        let (rel, drel) = (ud - xd, dud - dxd);
        let (main, aux) = (
            mode.main.sign() * sys.mu,
            mode.aux.sign() * sys.aux_friction_limit,
        );
        [
            [
                drive_h * rel,
                drive_v * vd,
                // |Ff·ẋ| with Ff = μN·sgn(ẋ) while sliding, zero while stuck or lifted.
                main * normal * xd,
                aux * ud,
                sys.damping * (rel * rel + vd * vd),
                normal,
            ],
            [
                ddrive_h * rel + drive_h * drel,
                ddrive_v * vd + drive_v * dvd,
                main * (dnormal * xd + normal * dxd),
                aux * dud,
                2.0 * sys.damping * (rel * drel + vd * dvd),
                dnormal,
            ],
        ]
    }
}

/// Reads ẋ, u̇, v̇, N, kV·Vh and kV·Vv off a scaled state from the entries each depends on:
/// a velocity is one entry, N is linear in v, v̇, sin ωt and the constant ([`VERTICAL_TERMS`]),
/// the drive forces in
/// cos ωt and sin ωt ([`System`]). The products are summed in the order of the dense dot
/// product, whose other terms are exact zeros, so the values are the dense ones to the bit
/// (tested), at a tenth of the work: the window reads the state three times a step.
#[derive(Clone, Copy, Debug)]
struct Probe {
    velocities: [f64; 3],
    normal: [f64; 4],
    drive_h: [f64; 2],
    drive_v: f64,
}

impl Probe {
    const DRIVE: [usize; 2] = [idx::C, idx::S];

    fn new(sys: &System) -> Self {
        debug_assert!(depends_only_on(&sys.normal_force, &VERTICAL_TERMS));
        debug_assert!(depends_only_on(&sys.drive_force_h, &Self::DRIVE));
        debug_assert!(depends_only_on(&sys.drive_force_v, &[idx::S]));
        let velocity = |i: usize| sys.read(i)[i];
        Probe {
            velocities: [velocity(idx::XD), velocity(idx::UD), velocity(idx::VD)],
            normal: VERTICAL_TERMS.map(|i| sys.normal_force[i]),
            drive_h: Self::DRIVE.map(|i| sys.drive_force_h[i]),
            drive_v: sys.drive_force_v[idx::S],
        }
    }

    #[inline(always)]
    fn read(&self, z: &State) -> [f64; 6] {
        let (n, h, [i, j, k, l], [c, s]) =
            (&self.normal, &self.drive_h, VERTICAL_TERMS, Self::DRIVE);
        [
            self.velocities[0] * z[idx::XD],
            self.velocities[1] * z[idx::UD],
            self.velocities[2] * z[idx::VD],
            ((n[0] * z[i] + n[1] * z[j]) + n[2] * z[k]) + n[3] * z[l],
            h[0] * z[c] + h[1] * z[s],
            self.drive_v * z[idx::S],
        ]
    }
}

/// Instantaneous powers (W): horizontal input, vertical input, friction at M, friction at mh,
/// dampers; then the normal force (N).
type Powers = [f64; 6];
const INPUT_H: usize = 0;
const INPUT_V: usize = 1;
const FRICTION_MAIN: usize = 2;
const FRICTION_AUX: usize = 3;
const DAMPER: usize = 4;
const NORMAL: usize = 5;

/// Kinetic, elastic and gravitational energy of a state (J).
pub fn stored_energy(sys: &System, z: &State) -> f64 {
    let [kinetic, elastic, gravitational] = stored_energy_terms(sys, z);
    kinetic + elastic + gravitational
}

/// The kinetic, elastic and gravitational parts of [`stored_energy`].
fn stored_energy_terms(sys: &System, z: &State) -> [f64; 3] {
    let si = sys.to_si(z);
    let (xd, ud, vd) = (si[idx::XD], si[idx::UD], si[idx::VD]);
    let (rel, v) = (si[idx::U] - si[idx::X], si[idx::V]);
    [
        0.5 * (sys.main_inertia * xd * xd + sys.aux_mass * ud * ud + sys.vertical_mass * vd * vd),
        0.5 * sys.stiffness * (rel * rel + v * v),
        sys.vertical_mass * sys.gravity * v,
    ]
}

/// An energy dissipated over the window: the integral of a power that is never negative, which
/// the window's rule (its end-slope term) can make negative only below its own error (−8e-69 J
/// was seen where M barely slid): 0 there.
fn dissipated(integral: f64) -> f64 {
    integral.max(0.0)
}

/// The share of the stored energy's magnitude below which an energy is rounding: the energy
/// balance is taken relative to the input, or to this share of the stored energy where the
/// input is smaller (a drive of 1e-12 V puts 1e-36 J into Table 4 in a period, while its stored
/// energies, mostly the weight's, are known to about 1e-29 J: relative to the input alone the
/// balance failed by 6e6).
const ENERGY_ROUNDING: f64 = 1e-10;

/// The energy the balance of a window from `start` to `end` is taken relative to: the input,
/// or the rounding of the stored energies where that is larger (see [`ENERGY_ROUNDING`]).
fn energy_scale(sys: &System, start: &State, end: &State, input: f64) -> f64 {
    let magnitude =
        |z: &State| -> f64 { stored_energy_terms(sys, z).iter().map(|e| e.abs()).sum() };
    input
        .abs()
        .max(ENERGY_ROUNDING * magnitude(start).max(magnitude(end)))
}

impl Observer for WindowAccumulator {
    /// Integrates each power over the segment with the ends' values and rates and the
    /// midpoint's value, `h·(7f₀ + 16f½ + 7f₁)/30 + h²·(f′₀ − f′₁)/60`: exact for polynomials
    /// of degree 5, so its error per step falls as h⁷ (Simpson's rule on the same points falls
    /// as h⁵ and needed a grid twice as fine to close the energy balance as well).
    fn segment(&mut self, sys: &System, seg: &Segment) {
        let [start, start_rate] = match self.last_end {
            Some((z, mode, p)) if z == seg.start && mode == seg.mode => p,
            _ => self.powers(sys, seg.mode, &seg.start, Some(&seg.rates[0])),
        };
        let mid = self.powers(sys, seg.mode, &seg.mid, None)[0];
        let [end, end_rate] = self.powers(sys, seg.mode, &seg.end, Some(&seg.rates[1]));
        let h = seg.duration;
        // The rates are per scaled time unit.
        let slope = h * h / sys.time_unit / 60.0;
        for i in 0..6 {
            self.integrals[i] += h * (7.0 * (start[i] + end[i]) + 16.0 * mid[i]) / 30.0
                + slope * (start_rate[i] - end_rate[i]);
        }
        if seg.mode.main == Contact::Stuck {
            self.stuck[0] += seg.duration;
        }
        if seg.mode.aux == Contact::Stuck {
            self.stuck[1] += seg.duration;
        }
        let n_min = parabola_min(start[NORMAL], mid[NORMAL], end[NORMAL]);
        self.min_normal = self.min_normal.min(n_min);
        self.duration += seg.duration;
        self.last_end = Some((seg.end, seg.mode, [end, end_rate]));
    }
}

/// The least value over [0, 1] of the parabola through (0, a), (½, b), (1, c).
#[inline(always)]
fn parabola_min(a: f64, b: f64, c: f64) -> f64 {
    let ends = a.min(b).min(c);
    let curvature = 2.0 * a - 4.0 * b + 2.0 * c;
    let slope = -3.0 * a + 4.0 * b - c;
    if curvature > 0.0 {
        let s = -slope / (2.0 * curvature);
        if s > 0.0 && s < 1.0 {
            return ends.min(a + s * (slope + s * curvature));
        }
    }
    ends
}

/// Why an evaluation gave no figures. Each is a reported failure, never a number.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// The run itself stopped (work limit, degenerate design, cancelled).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The motion did not become periodic within `max_settle_periods`.
    #[error("not steady after {periods} periods (simulation.max_settle_periods): the figures would depend on when they were measured")]
    Unsettled {
        /// Periods simulated.
        periods: u64,
    },
    /// A figure came out as NaN or infinite.
    #[error("{figure} is not a finite number")]
    NonFinite {
        /// The figure's key.
        figure: &'static str,
    },
    /// Input and dissipated energy disagree by more than `energy_tolerance`.
    #[error("energy balance fails: residual {residual:.2e} of the input exceeds {tolerance:.0e} (simulation.energy_tolerance); the integration is not accurate for this design")]
    Energy {
        /// The relative residual.
        residual: f64,
        /// The tolerance.
        tolerance: f64,
    },
}

/// Least steps per drive period in the measurement window; otherwise it runs on the settling
/// grid. With the window's rule of degree 5 the energy balance closes across the verified region
/// to well under `energy_tolerance` (README, "Verified region").
pub const WINDOW_MIN_STEPS: u64 = 64;

/// Settles the run, then measures `window_periods` whole periods.
pub fn evaluate(design: &Design) -> Result<Evaluation, EvalError> {
    run(design, Start::SteadyGuess, Settle::Newton, None)
}

/// [`evaluate`] from a chosen start and by a chosen settling method (the plain one is the
/// baseline Newton's and Anderson's are checked and benchmarked against).
pub fn evaluate_with(
    design: &Design,
    start: Start,
    method: Settle,
) -> Result<Evaluation, EvalError> {
    run(design, start, method, None)
}

/// [`evaluate`] from a chosen start; the steady state, and so the result, must not depend on it.
pub fn evaluate_from(design: &Design, start: Start) -> Result<Evaluation, EvalError> {
    run(design, start, Settle::Newton, None)
}

/// [`evaluate`] from `start`, also returning the steady state (SI units) at the start of the
/// window, a drive period boundary: the warm start ([`Start::From`]) of a neighbouring design.
pub fn evaluate_keeping_state(
    design: &Design,
    start: Start,
) -> Result<(Evaluation, State), EvalError> {
    run_keeping_state(design, start, None)
}

/// [`evaluate_keeping_state`] from the steady guess that stops with [`SimError::Cancelled`]
/// soon after `cancel` is set: the explorer's figures and the start of its steady-orbit trace.
pub fn evaluate_cancellable_keeping_state(
    design: &Design,
    cancel: &CancelFlag,
) -> Result<(Evaluation, State), EvalError> {
    run_keeping_state(design, Start::SteadyGuess, Some(cancel.clone()))
}

fn run_keeping_state(
    design: &Design,
    start: Start,
    cancel: Option<CancelFlag>,
) -> Result<(Evaluation, State), EvalError> {
    let mut steady = State::zeros();
    let e = run_from(design, start, Settle::Newton, cancel, Some(&mut steady))?;
    Ok((e, steady))
}

/// [`evaluate`] that stops with [`SimError::Cancelled`] soon after `cancel` is set.
pub fn evaluate_cancellable(design: &Design, cancel: &CancelFlag) -> Result<Evaluation, EvalError> {
    evaluate_cancellable_keeping_state(design, cancel).map(|(e, _)| e)
}

fn run(
    design: &Design,
    start: Start,
    method: Settle,
    cancel: Option<CancelFlag>,
) -> Result<Evaluation, EvalError> {
    run_from(design, start, method, cancel, None)
}

/// [`run`], writing the state at the start of the window (SI) to `steady` when given.
fn run_from(
    design: &Design,
    start: Start,
    method: Settle,
    cancel: Option<CancelFlag>,
    steady: Option<&mut State>,
) -> Result<Evaluation, EvalError> {
    let settings = &design.simulation;
    let mut integ = Integrator::new(design, start);
    if let Some(flag) = cancel {
        integ.set_cancel(flag);
    }
    let mut settler = Settler::new(&mut integ, design, method);
    // A speculation is confirmed by a window of one period (the default).
    settler.speculate &= settings.window_periods == 1.0;
    let mut steady = steady;
    loop {
        let (settling, speculative) = settler.run_speculating(&mut integ)?;
        if !settling.settled {
            return Err(EvalError::Unsettled {
                periods: settling.periods,
            });
        }
        let window_periods =
            (settings.window_periods as u64).saturating_mul(settling.orbit_periods);
        if let Some(out) = steady.as_deref_mut() {
            *out = integ.system().to_si(integ.state());
        }
        integ.refine(WINDOW_MIN_STEPS);
        let start = *integ.state();
        let e = measure(&mut integ, window_periods, settling)?;
        if !speculative || settler.confirms(&start, &mut integ) {
            return accept(&e, settings.energy_tolerance);
        }
    }
}

/// Passes an evaluation whose figures are finite and whose energy balance closes.
pub fn accept(e: &Evaluation, energy_tolerance: f64) -> Result<Evaluation, EvalError> {
    let figures = [
        (Fig::MeanVelocity.key(), e.mean_velocity),
        (Fig::MeanPower.key(), e.mean_power),
        (Fig::InputPower.key(), e.input_power),
        (Fig::MinNormalForce.key(), e.min_normal_force),
        (Fig::StickShareMain.key(), e.stick_share_main),
        (Fig::StickShareAux.key(), e.stick_share_aux),
        ("energy.residual", e.energy.residual),
        ("energy.input", e.energy.input()),
        ("energy.damper", e.energy.damper),
    ];
    if let Some((figure, _)) = figures.iter().find(|(_, v)| !v.is_finite()) {
        return Err(EvalError::NonFinite { figure });
    }
    if e.energy.residual.abs() > energy_tolerance {
        return Err(EvalError::Energy {
            residual: e.energy.residual,
            tolerance: energy_tolerance,
        });
    }
    Ok(*e)
}

/// Whether `e`, an evaluation of `design` that came from elsewhere (an `--evaluator` command's
/// answer), is one [`evaluate`] could have returned: it passes [`accept`], it is settled, the
/// figures that follow from others are what they give (to the bit: the same operations on the
/// same numbers), and what has a sign or a range in the physics is inside it. A separation or a
/// power that does not add up would otherwise be counted as acceptable. The error names the
/// figure.
pub fn check_answer(e: &Evaluation, design: &Design) -> Result<(), String> {
    accept(e, design.simulation.energy_tolerance).map_err(|err| match err {
        EvalError::Energy { .. } => format!("`energy.residual`: {err}"),
        other => other.to_string(),
    })?;
    check_ranges(e)?;
    let periods = (design.simulation.window_periods as u64).saturating_mul(e.orbit_periods);
    if e.window_periods != periods {
        return Err(format!(
            "`window_periods` is {}, but the design's window of {} orbits of {} periods is {periods}",
            e.window_periods, design.simulation.window_periods, e.orbit_periods
        ));
    }
    if e.separated != (e.min_normal_force <= 0.0) {
        return Err(format!(
            "`separated` is {}, but `min_normal_force` is {} N (the body lifts off where it is \
             at most 0)",
            e.separated, e.min_normal_force
        ));
    }
    let (residual, steady_residual) = e.energy.residuals();
    let follows = [
        (
            Fig::MeanPower.key(),
            e.mean_power,
            e.energy.friction() / e.window_seconds,
        ),
        (
            Fig::InputPower.key(),
            e.input_power,
            e.energy.input() / e.window_seconds,
        ),
        ("energy.residual", e.energy.residual, residual),
        (
            "energy.steady_residual",
            e.energy.steady_residual,
            steady_residual,
        ),
    ];
    match follows
        .iter()
        .find(|(_, given, computed)| given.to_bits() != computed.to_bits())
    {
        Some((figure, given, computed)) => Err(format!(
            "`{figure}` is {given}, but the answer's `energy` gives {computed}"
        )),
        None => Ok(()),
    }
}

/// The signs and ranges of [`check_answer`]: heat and mean powers are never negative, shares
/// of time lie in [0, 1], a window has a length, and only a settled run is measured.
fn check_ranges(e: &Evaluation) -> Result<(), String> {
    let at_least_zero = [
        (Fig::MeanPower.key(), e.mean_power),
        (Fig::InputPower.key(), e.input_power),
        ("energy.friction_main", e.energy.friction_main),
        ("energy.friction_aux", e.energy.friction_aux),
        ("energy.damper", e.energy.damper),
    ];
    if let Some((figure, v)) = at_least_zero.iter().find(|(_, v)| *v < 0.0) {
        return Err(format!("`{figure}` is {v}: it cannot be negative"));
    }
    let shares = [
        (Fig::StickShareMain.key(), e.stick_share_main),
        (Fig::StickShareAux.key(), e.stick_share_aux),
    ];
    if let Some((figure, v)) = shares.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
        return Err(format!("`{figure}` is {v}: a share of time lies in [0, 1]"));
    }
    if !(e.energy.scale >= e.energy.input().abs() && e.energy.scale.is_finite()) {
        return Err(format!(
            "`energy.scale` is {}: the residuals are relative to at least the input, {} J",
            e.energy.scale,
            e.energy.input()
        ));
    }
    if !(e.window_seconds > 0.0 && e.window_seconds.is_finite()) {
        return Err(format!(
            "`window_seconds` is {}: a window has a length",
            e.window_seconds
        ));
    }
    if !e.settled {
        return Err("`settled` is false: only a settled run is measured".into());
    }
    Ok(())
}

/// Measures `periods` whole periods from the integrator's present state.
pub fn measure(
    integ: &mut Integrator,
    periods: u64,
    settling: Settling,
) -> Result<Evaluation, SimError> {
    let sys = integ.system().clone();
    let start = *integ.state();
    let events_before = integ.event_count();
    let mut acc = WindowAccumulator::new(&sys);
    integ.advance_periods(periods, Some(&mut acc))?;
    let end = *integ.state();
    let x_scale = sys.scale[idx::X];
    let mean_velocity = (end[idx::X] - start[idx::X]) / x_scale / acc.duration;
    let mut energy = EnergyBalance {
        input_horizontal: acc.integrals[INPUT_H],
        input_vertical: acc.integrals[INPUT_V],
        friction_main: dissipated(acc.integrals[FRICTION_MAIN]),
        friction_aux: dissipated(acc.integrals[FRICTION_AUX]),
        damper: dissipated(acc.integrals[DAMPER]),
        ..EnergyBalance::default()
    };
    energy.stored_change = stored_energy(&sys, &end) - stored_energy(&sys, &start);
    energy.scale = energy_scale(&sys, &start, &end, energy.input());
    (energy.residual, energy.steady_residual) = energy.residuals();
    let events_seen = integ.event_count() - events_before;
    Ok(Evaluation {
        mean_velocity,
        mean_power: energy.friction() / acc.duration,
        input_power: energy.input() / acc.duration,
        min_normal_force: acc.min_normal,
        separated: acc.min_normal <= 0.0,
        stick_share_main: acc.stuck[0] / acc.duration,
        stick_share_aux: acc.stuck[1] / acc.duration,
        settled: settling.settled,
        settle_periods: settling.periods,
        orbit_periods: settling.orbit_periods,
        window_periods: periods,
        window_seconds: acc.duration,
        events_per_period: events_seen as f64 / periods as f64,
        steps_per_period: integ.steps_per_period(),
        energy,
    })
}

/// The outcome of settling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Settling {
    /// Whether the tolerance was met before `max_settle_periods`.
    pub settled: bool,
    /// Drive periods it took.
    pub periods: u64,
    /// The period of the steady motion in drive periods: 1, or 2 after a period doubling.
    pub orbit_periods: u64,
}

/// The event steps' series in a settling period are truncated at this share of the settling
/// tolerance (times `1 − ρ` where the map's rate ρ is known, [`Settler::truncation`]) instead
/// of at rounding: a period that only leads to the next one needs its end to a small share of
/// what is left, not to rounding (inexact Newton). The state settling leaves is then off the
/// exact map's fixed point by about this share of the tolerance per event step of a period, far
/// below what the tolerance itself allows; the window is exact. 3.6 % less time on the box
/// designs (paired runs), the same settling periods and the same accuracy against the refined
/// reference.
const SETTLING_ACCURACY: f64 = 1e-4;
/// Contraction ratios remembered per lag in [`settle`].
const RATIO_MEMORY: usize = 3;
/// The largest contraction ratio per period [`settle`] believes of the ratios it measures
/// between periods' changes (a rate known from the Jacobian is believed whatever it is). The
/// remaining transient is estimated as `change·ρ/(1 − ρ)`.
const MAX_RATIO: f64 = 0.99;

/// How settling reaches the steady state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Settle {
    /// Period after period from the start (the method before issue 13; kept as the baseline).
    Plain,
    /// Plain periods with Anderson extrapolation of the once-per-period state wherever the
    /// event sequence repeats ([`crate::dynamics::anderson`]).
    Anderson,
    /// Periods with Newton steps on the once-per-period map, its Jacobian carried exactly
    /// through the period ([`crate::dynamics::newton`]); plain periods where a step is not
    /// trusted.
    Newton,
}

/// Runs whole periods until the once-per-period state (velocities, stack deflections and the
/// step per period) repeats to within `settle_tolerance`, relative to the drive's own deflection
/// and velocity scales, after one period or (a period-doubled orbit) after two.
pub fn settle(integ: &mut Integrator, design: &Design) -> Result<Settling, SimError> {
    settle_by(integ, design, Settle::Newton)
}

/// [`settle`] by a chosen method. Every method stops on a period whose change, and the transient
/// estimated to be left after it, is below `settle_tolerance`; after an extrapolated jump the
/// next period is compared with the state jumped to, and the transient left is estimated with the
/// slowest contraction rate known. Newton's method also stops on a period whose linearised
/// distance to the steady state ([`newton::Step::left`]) is below it. (Its speculative stop,
/// which needs the window to confirm it, is [`evaluate`]'s alone.)
pub fn settle_by(
    integ: &mut Integrator,
    design: &Design,
    method: Settle,
) -> Result<Settling, SimError> {
    let mut settler = Settler::new(integ, design, method);
    settler.speculate = false;
    settler.run(integ)
}

/// Settling's state across periods, so that a window measured on a speculation (see
/// [`Settler::run`]) that turns out unsteady can go on settling where it stopped.
struct Settler {
    scales: Fingerprint,
    tolerance: f64,
    min: u64,
    max: u64,
    /// history[0] is one period back, history[1] two.
    history: [Option<[f64; 6]>; 2],
    transients: [Transient; 2],
    anderson: Option<Anderson>,
    newton: Option<Newton>,
    periods: u64,
    /// Whether the period now starting starts on a jump.
    jumped: bool,
    /// Whether a Newton step predicted to land within the tolerance may end settling before
    /// the period that would confirm it: the window itself confirms it ([`Settler::confirms`]).
    speculate: bool,
    /// The Jacobian and step gradient of the last period, for [`Settler::confirms`].
    last_jacobian: Option<(Matrix3<f64>, Vector3<f64>)>,
    /// Where the last Newton step was taken from (the period's end it replaced).
    before_jump: Option<State>,
}

impl Settler {
    fn new(integ: &mut Integrator, design: &Design, method: Settle) -> Self {
        let s = &design.simulation;
        integ.take_event_signature();
        Settler {
            scales: Fingerprint::new(integ.system(), design),
            tolerance: s.settle_tolerance,
            min: s.min_settle_periods as u64,
            max: s.max_settle_periods as u64,
            history: [None, None],
            transients: [Transient::default(); 2],
            anderson: (method != Settle::Plain).then(Anderson::default),
            newton: (method == Settle::Newton).then(|| {
                Newton::new(
                    0.1 * s.settle_tolerance,
                    SETTLING_ACCURACY * s.settle_tolerance,
                )
            }),
            periods: 0,
            jumped: false,
            speculate: method == Settle::Newton,
            last_jacobian: None,
            before_jump: None,
        }
    }

    fn settling(&self, settled: bool, orbit_periods: u64) -> Settling {
        Settling {
            settled,
            periods: self.periods,
            orbit_periods,
        }
    }

    /// Runs periods until settled, or until `max_settle_periods`; with `true` when it stopped
    /// on a speculation: a Newton step predicted to land within the tolerance, taken, and left
    /// for the window to confirm.
    fn run_speculating(&mut self, integ: &mut Integrator) -> Result<(Settling, bool), SimError> {
        while self.periods < self.max {
            if let Some(done) = self.period(integ)? {
                return Ok(done);
            }
        }
        Ok((self.settling(false, 1), false))
    }

    /// One period, its tests, and the jump to start the next from: the settling and whether
    /// it is a speculation, once settled.
    fn period(&mut self, integ: &mut Integrator) -> Result<Option<(Settling, bool)>, SimError> {
        let start = *integ.state();
        if self.newton.as_ref().is_some_and(Newton::active) {
            integ.start_tangent();
        }
        integ.set_event_accuracy(Some(self.truncation()));
        let period = integ.advance_periods(1, None);
        integ.set_event_accuracy(None);
        period?;
        self.periods += 1;
        let now = self.scales.of(integ.state(), start[idx::X]);
        if !now.iter().all(|v| v.is_finite()) {
            return Err(SimError::NonFinite { time: integ.time() });
        }
        let newton_step = self.newton_step(&start, integ, now[5]);
        if let Some(undo) = self.undo_rejected(integ) {
            integ.restart_from(undo);
            return Ok(None);
        }
        if let Some(step) = newton_step.filter(|_| self.periods >= self.min) {
            if step.left < self.tolerance {
                return Ok(Some((self.settling(true, 1), false)));
            }
            if self.speculate && step.after.is_some_and(|a| a < self.tolerance) {
                self.speculate = false;
                integ.restart_from(self.scales.place(integ.state(), &step.next));
                return Ok(Some((self.settling(true, 1), true)));
            }
        }
        // Where Newton has a step its test above decides: the plain rule's estimate of what is
        // left, change·ρ/(1 − ρ), is no bound when J is far from normal, and it leaves out the
        // step per period. It decides where Newton has none (period-2 orbits, after a failure).
        if newton_step.is_none() {
            if let Some(lag) = self.plain_test(&now) {
                return Ok(Some((self.settling(true, lag + 1), false)));
            }
        }
        self.history[1] = self.history[0];
        self.history[0] = Some(now);
        self.jump(integ, &start, &now, newton_step);
        Ok(None)
    }

    /// Starts the next period from Newton's step, or where it has none (as after a failed
    /// one) from Anderson's extrapolation, or from where this period ended.
    fn jump(
        &mut self,
        integ: &mut Integrator,
        start: &State,
        now: &[f64; 6],
        newton_step: Option<newton::Step>,
    ) {
        let signature = integ.take_event_signature();
        let (y, gy) = (self.scales.point(start), self.scales.point(integ.state()));
        let proposal = match newton_step {
            Some(step) => Some(step.next),
            None => self
                .anderson
                .as_mut()
                .and_then(|acc| acc.propose(y, gy, signature)),
        };
        self.jumped = proposal.is_some();
        let Some(next) = proposal else { return };
        self.before_jump = newton_step.map(|_| *integ.state());
        integ.restart_from(self.scales.place(integ.state(), &next));
        // The next period is compared with the state jumped to; a lag of two periods spans
        // the jump and means nothing until two more periods have passed.
        self.history[0] = Some(Fingerprint::with_point(now, &next));
        self.history[1] = None;
        self.transients[1] = Transient::default();
    }

    fn run(&mut self, integ: &mut Integrator) -> Result<Settling, SimError> {
        self.run_speculating(integ).map(|(s, _)| s)
    }

    /// After a period that started on a Newton step and failed to reduce the residual, the state
    /// the step was taken from: settling goes back there, forgets the failed period, and goes
    /// on without Newton (Anderson's extrapolation starts afresh).
    fn undo_rejected(&mut self, integ: &mut Integrator) -> Option<State> {
        let before = self.before_jump.take();
        if !self.newton.as_ref().is_some_and(|n| n.rejected) {
            return None;
        }
        let mut undo = before?;
        // Time and the drive go on; the state is the one the step replaced.
        let now = integ.state();
        for i in [idx::C, idx::S, idx::ONE] {
            undo[i] = now[i];
        }
        self.forget(integ);
        self.anderson = self.anderson.take().map(|_| Anderson::default());
        Some(undo)
    }

    /// Newton's step after the period from `start` to the integrator's state, which advanced M
    /// by `step` (the fingerprint's last entry), if it has one.
    fn newton_step(
        &mut self,
        start: &State,
        integ: &mut Integrator,
        step: f64,
    ) -> Option<newton::Step> {
        let n = self.newton.as_mut()?;
        let (y, gy) = (self.scales.point(start), self.scales.point(integ.state()));
        let Some(t) = integ.take_tangent() else {
            n.plain_period(&y, &gy);
            return None;
        };
        let (jacobian, advance) = self.scales.jacobian(&t);
        // The step per period is measured relative to itself (see `step_scale`).
        let advance = advance / step_scale(step);
        self.last_jacobian = Some((jacobian, advance));
        n.propose(&y, &gy, &jacobian, &advance)
    }

    /// The map's slowest contraction rate per period as far as it is known: Newton's (the
    /// spectral radius of the last Jacobian) while it takes steps, else the larger of its last
    /// and Anderson's secant estimate; 0 when neither knows it.
    fn known_rate(&self) -> f64 {
        let newton = self.newton.as_ref().map_or(0.0, |n| n.rate);
        let anderson = self.anderson.as_ref().map_or(0.0, |a| a.rate);
        match self.newton.as_ref().is_some_and(Newton::active) {
            true => newton,
            // Steps given up or paused: the last Jacobian's rate still bounds the plain rule.
            false => newton.max(anderson),
        }
    }

    /// The event steps' truncation for the next settling period: [`SETTLING_ACCURACY`] of the
    /// tolerance, times `1 − ρ` for a known rate ρ (an error ε in every period moves the fixed
    /// point by about ε/(1 − ρ)); exact for a rate of 1 or more.
    fn truncation(&self) -> f64 {
        let slack = 1.0 - self.known_rate().clamp(0.0, 1.0);
        self.tolerance * SETTLING_ACCURACY * slack
    }

    /// The plain stopping rule on the period that ended at fingerprint `now`: the lag (0 or 1)
    /// at which it is steady, if any.
    fn plain_test(&mut self, now: &[f64; 6]) -> Option<u64> {
        let floor = self.known_rate();
        // A step Newton refused as too far is what its Jacobian says is left: no small change
        // makes the motion steady while it is above the tolerance.
        let far = self.newton.as_ref().and_then(|n| n.refused).unwrap_or(0.0);
        let enough = self.periods >= self.min;
        (0..2).find_map(|lag| {
            let past = self.history[lag]?;
            let left = self.transients[lag].left(distance(now, &past), floor, self.jumped);
            let left = left.max(far);
            (enough && left < self.tolerance).then_some(lag as u64)
        })
    }

    /// Whether a one-period window from `start` to `end`, measured on a speculation, shows the
    /// motion steady: its change, linearised with the last period's Jacobian (as Newton's own
    /// test), below the tolerance. Otherwise settling goes on from `end`, the window counted
    /// as a settling period.
    fn confirms(&mut self, start: &State, integ: &mut Integrator) -> bool {
        let (y, gy) = (self.scales.point(start), self.scales.point(integ.state()));
        let residual = newton::residual(&y, &gy);
        let steady = self
            .last_jacobian
            .is_some_and(|(j, a)| newton::left(&residual, &j, &a) < self.tolerance);
        if !steady {
            // The window was one more plain period: settling goes on from its end, on the
            // window's grid, with nothing remembered across it.
            self.periods += 1;
            self.forget(integ);
        }
        steady
    }

    /// Forgets the periods before this one, as after a period that did not follow them (an
    /// undone step, a window that did not confirm a speculation): the plain rule's history and
    /// transients, Newton's last step, the event signature.
    fn forget(&mut self, integ: &mut Integrator) {
        self.history = [None, None];
        self.transients = [Transient::default(); 2];
        self.jumped = false;
        if let Some(n) = self.newton.as_mut() {
            n.forget_step();
        }
        integ.take_event_signature();
    }
}

/// The once-per-period state that settling compares: velocities, stack deflections and the step
/// per period, relative to the drive's own deflection and velocity scales.
struct Fingerprint {
    deflection: f64,
    speed: f64,
}

impl Fingerprint {
    fn new(sys: &System, design: &Design) -> Self {
        let r = &design.robot;
        let drive = r.voltage_coefficient * design.drive.horizontal().max(design.drive.vertical());
        let deflection = (drive / r.stiffness).max(1e-15) * sys.scale[idx::X];
        Fingerprint {
            deflection,
            speed: deflection * sys.omega * sys.time_unit,
        }
    }

    /// The fingerprint of state `z`, a period after the main body stood at `x0`.
    fn of(&self, z: &State, x0: f64) -> [f64; 6] {
        let p = self.point(z);
        [
            p[0],
            p[1],
            p[2],
            p[3],
            p[4],
            (z[idx::X] - x0) / self.deflection,
        ]
    }

    /// The once-per-period state of `z` that the dynamics depends on (x does not).
    fn point(&self, z: &State) -> Point {
        let (d, v) = (self.deflection, self.speed);
        [
            z[idx::XD] / v,
            (z[idx::U] - z[idx::X]) / d,
            z[idx::UD] / v,
            z[idx::V] / d,
            z[idx::VD] / v,
        ]
    }

    /// `z` with its once-per-period state replaced by `p` (x and the drive kept).
    fn place(&self, z: &State, p: &Point) -> State {
        let (d, v) = (self.deflection, self.speed);
        let mut out = *z;
        out[idx::XD] = p[0] * v;
        out[idx::U] = z[idx::X] + p[1] * d;
        out[idx::UD] = p[2] * v;
        out[idx::V] = p[3] * d;
        out[idx::VD] = p[4] * v;
        out
    }

    /// The period map's Jacobian over the points' horizontal entries (ẋ, u − x, u̇), from the
    /// tangent carried through the period.
    /// Also the gradient of the step per period (the fingerprint's last entry).
    fn jacobian(&self, t: &Tangent) -> (Matrix3<f64>, Vector3<f64>) {
        let (d, v) = (self.deflection, self.speed);
        let unit = [v, d, v];
        let jacobian = Matrix3::from_fn(|r, c| {
            let col = &t.columns[c];
            let state = [col[idx::XD], col[idx::U] - col[idx::X], col[idx::UD]][r];
            state * unit[c] / unit[r]
        });
        let advance = Vector3::from_fn(|c, _| t.columns[c][idx::X] * unit[c] / d);
        (jacobian, advance)
    }

    /// A fingerprint with its state part replaced by `p`, its step per period kept.
    fn with_point(f: &[f64; 6], p: &Point) -> [f64; 6] {
        [p[0], p[1], p[2], p[3], p[4], f[5]]
    }
}

/// The smallest step per period, relative to the stack's stroke, to which [`step_scale`]
/// measures changes of the step relatively: below it, the tolerance on the step per period is
/// this share of the stroke (1e-5 × 1e-4 of the largest stroke per period the region allows,
/// 20 µm at 50 kHz, is 1e-9 m/s of v̄).
const STEP_FLOOR: f64 = 1e-4;

/// What a change of the step per period `step` (relative to the stroke) is measured against:
/// the stroke, or the step itself where it is smaller (down to [`STEP_FLOOR`]). v̄ is the step
/// per period over the period, so its error is the tolerance relative to v̄ itself, not to the
/// stroke: a robot that moves 5e-4 of its stroke a period was called steady 2 % off in v̄ with
/// the state entries well settled.
fn step_scale(step: f64) -> f64 {
    step.abs().clamp(STEP_FLOOR, 1.0)
}

/// The largest difference between two fingerprints, the step per period's relative to
/// [`step_scale`] of `a`'s.
fn distance(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    let scale = [1.0, 1.0, 1.0, 1.0, 1.0, step_scale(a[5])];
    a.iter()
        .zip(b)
        .zip(scale)
        .map(|((x, y), s)| (x - y).abs() / s)
        .fold(0.0, f64::max)
}

/// What is left of a transient, from the change of the fingerprint at one lag, period by period.
#[derive(Clone, Copy)]
struct Transient {
    previous_change: f64,
    /// The last few contraction ratios: an oscillating transient (a complex pair of the
    /// once-per-period map) makes single ratios dip, so the largest recent one is the estimate.
    /// Until [`RATIO_MEMORY`] have been measured the rest are 1, the cautious guess.
    ratios: [f64; RATIO_MEMORY],
    measured: usize,
}

impl Default for Transient {
    fn default() -> Self {
        Transient {
            previous_change: f64::INFINITY,
            ratios: [1.0; RATIO_MEMORY],
            measured: 0,
        }
    }
}

impl Transient {
    /// The larger of this period's change and the transient still left after it: shrinking by
    /// a factor ρ per orbit, that is about change·ρ/(1 − ρ), more than `change` when slow.
    /// `floor` is the slowest contraction rate of the map known from elsewhere (the
    /// extrapolation's secant estimate; 0 when none): once known it replaces the cautious
    /// guess of ratios not yet measured. A period that started on a jump says nothing about
    /// the contraction: its ratio is left out.
    fn left(&mut self, change: f64, floor: f64, after_jump: bool) -> f64 {
        // The first change has nothing to be a ratio of.
        if !after_jump && self.previous_change.is_finite() {
            self.ratios.rotate_right(1);
            self.ratios[0] = change / self.previous_change;
            self.measured += 1;
        }
        self.previous_change = change;
        let known = if floor > 0.0 {
            self.measured.min(RATIO_MEMORY)
        } else {
            RATIO_MEMORY
        };
        let measured = self.ratios[..known]
            .iter()
            .copied()
            .fold(floor, f64::max)
            .min(MAX_RATIO);
        // A slower rate known from the Jacobian is no guess: it is believed as it is (a drift
        // contracting by 3e-9 a period was called steady 60 % off with the cap), up to 1, where
        // the map does not attract and the plain rule decides on its own.
        let rho = match floor < 1.0 {
            true => measured.max(floor),
            false => measured,
        };
        change.max(change * rho / (1.0 - rho))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// What `evaluate` returns passes the check an `--evaluator` answer gets (on the box, near
    /// lift-off, with long sticking), and a figure that does not add up is named.
    #[test]
    fn evaluations_pass_the_answer_check_and_a_wrong_figure_is_named() {
        let mut designs = crate::fixtures::paper_box(200, 1);
        designs.extend(crate::fixtures::near_lift_off(50, 4));
        designs.extend(crate::fixtures::long_stick(50, 3));
        for d in &designs {
            if let Ok(e) = evaluate(d) {
                assert_eq!(check_answer(&e, d), Ok(()), "{d:?}");
            }
        }
        let design = Design::table4();
        let e = evaluate(&design).unwrap();
        type Change = fn(&mut Evaluation);
        let wrong: [(&str, Change); 9] = [
            ("mean_power", |e| e.mean_power = -1e-3),
            ("mean_power", |e| e.energy.friction_main *= 1.01),
            ("input_power", |e| e.input_power *= 1.01),
            ("separated", |e| e.min_normal_force = -0.35),
            ("energy.residual", |e| e.energy.stored_change *= 1e3),
            ("energy.residual", |e| e.energy.residual = 0.5),
            ("stick_share_aux", |e| e.stick_share_aux = 1.5),
            ("settled", |e| e.settled = false),
            ("window_periods", |e| e.window_periods = 2),
        ];
        for (figure, change) in wrong {
            let mut answer = e;
            change(&mut answer);
            let message = check_answer(&answer, &design).unwrap_err();
            assert!(message.starts_with(&format!("`{figure}`")), "{message}");
        }
    }

    /// The probe reads what the dense functionals read, to the bit, on box designs and states
    /// of either sign over twelve orders of magnitude.
    #[test]
    fn probe_reads_the_dense_functionals_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for design in crate::fixtures::paper_box(20, 5) {
            let sys = System::new(&design);
            let probe = Probe::new(&sys);
            let dense = [
                sys.read(idx::XD),
                sys.read(idx::UD),
                sys.read(idx::VD),
                sys.normal_force,
                sys.drive_force_h,
                sys.drive_force_v,
            ];
            for _ in 0..50 {
                let z = State::from_fn(|_, _| {
                    rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-6..6))
                });
                let read = probe.read(&z);
                for (value, w) in read.iter().zip(&dense) {
                    assert_eq!(value.to_bits(), w.dot(&z).to_bits(), "{w:?}");
                }
            }
        }
    }
}
