//! Figures of merit over a steady-state window: mean velocity v̄, mean friction power P̄, least
//! normal force N_min, the share of time each contact sticks, and the energy balance.
//!
//! [`evaluate`] settles the motion ([`crate::settle`], until the once-per-period state stops
//! changing), then measures whole periods. Powers are integrated on every segment between
//! friction events, where they are smooth, by a rule of degree 5 (see [`WindowAccumulator<D>`]).

use crate::dynamics::{
    system::{depends_only_on, idx, VERTICAL_TERMS},
    CancelFlag, Contact, Integrator, Observer, Segment, SimError, Start, State, System,
};
use crate::figures::Fig;
use crate::model::Design;
use crate::settle::{Settle, Settler, Settling};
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
    /// Largest current the horizontal stack draws, C·|dV/dt| (A).
    #[serde(default)]
    pub horizontal_peak_current: f64,
    /// RMS current of the horizontal stack (A).
    #[serde(default)]
    pub horizontal_rms_current: f64,
    /// Largest current the vertical stack draws (A).
    #[serde(default)]
    pub vertical_peak_current: f64,
    /// RMS current of the vertical stack (A).
    #[serde(default)]
    pub vertical_rms_current: f64,
    /// Σ V_rms·I_rms of both stacks (VA): what the amplifiers must supply, reactive power
    /// included (a pure capacitor takes no real power).
    #[serde(default)]
    pub apparent_power: f64,
    /// Least voltage on the horizontal stack (V).
    #[serde(default)]
    pub horizontal_min_voltage: f64,
    /// Largest voltage on the horizontal stack (V).
    #[serde(default)]
    pub horizontal_max_voltage: f64,
    /// Least voltage on the vertical stack (V).
    #[serde(default)]
    pub vertical_min_voltage: f64,
    /// Largest voltage on the vertical stack (V).
    #[serde(default)]
    pub vertical_max_voltage: f64,
}

impl Evaluation {
    /// Sets the stacks' electrical figures, which follow from the drive alone
    /// ([`crate::electrical`]): every evaluation of a design, however it was measured (an
    /// `--evaluator` command's answer too), has them from its design.
    pub fn set_load(&mut self, load: &crate::electrical::Load) {
        let (h, v) = (&load.horizontal, &load.vertical);
        self.horizontal_peak_current = h.peak_current;
        self.horizontal_rms_current = h.rms_current;
        self.vertical_peak_current = v.peak_current;
        self.vertical_rms_current = v.rms_current;
        self.apparent_power = load.apparent_power;
        self.horizontal_min_voltage = h.min_voltage;
        self.horizontal_max_voltage = h.max_voltage;
        self.vertical_min_voltage = v.min_voltage;
        self.vertical_max_voltage = v.max_voltage;
    }

    /// v̄/P̄ (m/J), the paper's selection figure; `None` unless v̄ > 0 and P̄ > 0.
    pub fn ratio(&self) -> Option<f64> {
        (self.mean_velocity > 0.0 && self.mean_power > 0.0)
            .then(|| self.mean_velocity / self.mean_power)
    }
}

/// Accumulates the window's integrals segment by segment.
#[derive(Clone, Debug)]
pub struct WindowAccumulator<const D: usize = 9> {
    duration: f64,
    /// Integrals of the [`Powers`] entries (J; the last entry, N, in N·s).
    integrals: Powers,
    stuck: [f64; 2],
    min_normal: f64,
    probe: Probe<D>,
    /// The end of the last segment, its powers and their rates, which the next segment
    /// starts from.
    last_end: Option<(State<D>, crate::dynamics::Mode, [Powers; 2])>,
}

impl<const D: usize> WindowAccumulator<D> {
    /// An empty accumulator for a system.
    pub fn new(sys: &System<D>) -> Self {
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
        sys: &System<D>,
        mode: crate::dynamics::Mode,
        z: &State<D>,
        rate: Option<&State<D>>,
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
/// cos ωt and sin ωt ([`System<D>`]). The products are summed in the order of the dense dot
/// product, whose other terms are exact zeros, so the values are the dense ones to the bit
/// (tested), at a tenth of the work: the window reads the state three times a step.
#[derive(Clone, Copy, Debug)]
struct Probe<const D: usize = 9> {
    velocities: [f64; 3],
    normal: [f64; 4],
    drive_h: [f64; 2],
    drive_v: f64,
    /// N, kV·Vh and kV·Vv as dense functionals: a drive other than the sine reads them so.
    dense: [State<D>; 3],
}

impl<const D: usize> Probe<D> {
    const DRIVE: [usize; 2] = [idx::C, idx::S];

    fn new(sys: &System<D>) -> Self {
        let nine = D == crate::dynamics::system::DIM;
        debug_assert!(!nine || depends_only_on(&sys.normal_force, &VERTICAL_TERMS));
        debug_assert!(!nine || depends_only_on(&sys.drive_force_h, &Self::DRIVE));
        debug_assert!(!nine || depends_only_on(&sys.drive_force_v, &[idx::S]));
        let velocity = |i: usize| sys.read(i)[i];
        Probe {
            velocities: [velocity(idx::XD), velocity(idx::UD), velocity(idx::VD)],
            normal: VERTICAL_TERMS.map(|i| sys.normal_force[i]),
            drive_h: Self::DRIVE.map(|i| sys.drive_force_h[i]),
            drive_v: sys.drive_force_v[idx::S],
            dense: [sys.normal_force, sys.drive_force_h, sys.drive_force_v],
        }
    }

    #[inline(always)]
    fn read(&self, z: &State<D>) -> [f64; 6] {
        let velocities = [
            self.velocities[0] * z[idx::XD],
            self.velocities[1] * z[idx::UD],
            self.velocities[2] * z[idx::VD],
        ];
        if D != crate::dynamics::system::DIM {
            let [n, h, v] = &self.dense;
            let [a, b, c] = velocities;
            return [a, b, c, n.dot(z), h.dot(z), v.dot(z)];
        }
        let (n, h, [i, j, k, l], [c, s]) =
            (&self.normal, &self.drive_h, VERTICAL_TERMS, Self::DRIVE);
        [
            velocities[0],
            velocities[1],
            velocities[2],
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
pub fn stored_energy<const D: usize>(sys: &System<D>, z: &State<D>) -> f64 {
    let [kinetic, elastic, gravitational] = stored_energy_terms(sys, z);
    kinetic + elastic + gravitational
}

/// The kinetic, elastic and gravitational parts of [`stored_energy`].
fn stored_energy_terms<const D: usize>(sys: &System<D>, z: &State<D>) -> [f64; 3] {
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
fn energy_scale<const D: usize>(
    sys: &System<D>,
    start: &State<D>,
    end: &State<D>,
    input: f64,
) -> f64 {
    let magnitude =
        |z: &State<D>| -> f64 { stored_energy_terms(sys, z).iter().map(|e| e.abs()).sum() };
    input
        .abs()
        .max(ENERGY_ROUNDING * magnitude(start).max(magnitude(end)))
}

impl<const D: usize> Observer<D> for WindowAccumulator<D> {
    /// Integrates each power over the segment with the ends' values and rates and the
    /// midpoint's value, `h·(7f₀ + 16f½ + 7f₁)/30 + h²·(f′₀ − f′₁)/60`: exact for polynomials
    /// of degree 5, so its error per step falls as h⁷ (Simpson's rule on the same points falls
    /// as h⁵ and needed a grid twice as fine to close the energy balance as well).
    fn segment(&mut self, sys: &System<D>, seg: &Segment<D>) {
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
        let n_min = if D == crate::dynamics::system::DIM {
            parabola_min(start[NORMAL], mid[NORMAL], end[NORMAL])
        } else {
            // A drive with corners or harmonics rings the vertical stack at its own frequency,
            // a few grid steps a cycle: the ends' slopes too (a quartic) keep N_min within the
            // bars where the parabola missed a dip by 2 % of the weight.
            let per_segment = h / sys.time_unit;
            quartic_min(
                [start[NORMAL], start_rate[NORMAL] * per_segment],
                mid[NORMAL],
                [end[NORMAL], end_rate[NORMAL] * per_segment],
                self.min_normal,
            )
        };
        self.min_normal = self.min_normal.min(n_min);
        self.duration += seg.duration;
        self.last_end = Some((seg.end, seg.mode, [end, end_rate]));
    }
}

/// Samples of [`quartic_min`]'s search, besides the ends.
const QUARTIC_SAMPLES: usize = 32;

/// The least value over [0, 1] of the quartic with value and slope `start` at 0, value `mid`
/// at ½ and value and slope `end` at 1, from its ends and [`QUARTIC_SAMPLES`] samples refined
/// by a parabola through the least one and its neighbours; `below` where its Bernstein
/// coefficients (which bound it from below) show it never goes under `below`, as on most
/// segments of a window.
fn quartic_min([a, m0]: [f64; 2], b: f64, [c, m1]: [f64; 2], below: f64) -> f64 {
    // p(s) = a + m0·s + q2·s² + q3·s³ + q4·s⁴; the three conditions at ½ and 1, solved.
    let (r1, r2, r3) = (c - a - m0, m1 - m0, b - a - m0 / 2.0);
    let q4 = 2.0 * r2 - 8.0 * r1 + 16.0 * r3;
    let q3 = r2 - 2.0 * r1 - 2.0 * q4;
    let q2 = r1 - q3 - q4;
    let bernstein = [
        a,
        a + m0 / 4.0,
        a + m0 / 2.0 + q2 / 6.0,
        a + 0.75 * m0 + q2 / 2.0 + q3 / 4.0,
        c,
    ];
    let floor = bernstein.iter().fold(f64::INFINITY, |m, v| m.min(*v));
    if floor >= below {
        return a.min(c).min(below);
    }
    let p = |s: f64| a + s * (m0 + s * (q2 + s * (q3 + s * q4)));
    let step = 1.0 / QUARTIC_SAMPLES as f64;
    let mut best = a.min(c);
    for k in 1..QUARTIC_SAMPLES {
        let s = k as f64 * step;
        let (l, v, r) = (p(s - step), p(s), p(s + step));
        best = best.min(v);
        if v <= l && v <= r {
            best = best.min(s_min(l, v, r));
        }
    }
    best
}

/// The least value of the parabola through three equally spaced values with the middle one
/// the least.
fn s_min(l: f64, v: f64, r: f64) -> f64 {
    let curvature = l - 2.0 * v + r;
    if curvature > 0.0 {
        v - (r - l) * (r - l) / (8.0 * curvature)
    } else {
        v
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

/// Steps per period of the measurement window: [`WINDOW_MIN_STEPS`], and for a drive with
/// corners at least [`WINDOW_STEPS_PER_RING`] per cycle of the modes its corners ring, a few
/// grid steps a cycle on the settling grid, where N_min and the powers need more samples than
/// a smooth forced motion. A horizontal corner rings the horizontal modes alone (the vertical
/// motion does not see them: N stays smooth); a vertical corner rings the vertical stack, and
/// through N the friction at M, so the horizontal modes too. (Both stacks' rule gave a
/// horizontal sawtooth on Table 4 252 window steps where its ring needs 141: 3.6 % of the
/// sawtooth's instructions, 11 % of a trapezoid's.)
fn window_steps<const D: usize>(sys: &System<D>) -> u64 {
    let ringing = match sys.drive.corner_channels() {
        [_, true] => sys.omega_vertical.max(sys.omega_horizontal),
        [true, false] => sys.omega_horizontal,
        [false, false] => return WINDOW_MIN_STEPS,
    };
    let ring = (WINDOW_STEPS_PER_RING * ringing / sys.omega).ceil();
    WINDOW_MIN_STEPS.max(ring.min(1e6) as u64)
}

/// Window steps per cycle of the faster stack mode for a drive with corners
/// ([`window_steps`]).
const WINDOW_STEPS_PER_RING: f64 = 8.0;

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
    crate::dynamics::with_size!(crate::dynamics::drive::dimension(design), N => {
        run_sized::<N>(design, start, method, cancel, steady)
    })
}

/// [`run_from`] in a state of `D` entries, the design's drive's.
fn run_sized<const D: usize>(
    design: &Design,
    start: Start,
    method: Settle,
    cancel: Option<CancelFlag>,
    steady: Option<&mut State>,
) -> Result<Evaluation, EvalError> {
    let settings = &design.simulation;
    let mut integ = Integrator::<D>::sized(design, start);
    if let Some(flag) = cancel {
        integ.set_cancel(flag);
    }
    let mut settler = Settler::new(&mut integ, design, method);
    // A speculation is confirmed by a window of one period (the default).
    settler.speculate_only_if(settings.window_periods == 1.0);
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
            *out = integ.system().mechanical_si(integ.state());
        }
        integ.refine(window_steps(integ.system()));
        let start = *integ.state();
        let mut e = measure(&mut integ, window_periods, settling)?;
        e.set_load(&crate::electrical::load(design));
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

/// Measures `periods` whole periods from the integrator's present state (the electrical
/// figures, which need the design, are left at 0: [`Evaluation::set_load`]).
pub fn measure<const D: usize>(
    integ: &mut Integrator<D>,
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
        horizontal_peak_current: 0.0,
        horizontal_rms_current: 0.0,
        vertical_peak_current: 0.0,
        vertical_rms_current: 0.0,
        apparent_power: 0.0,
        horizontal_min_voltage: 0.0,
        horizontal_max_voltage: 0.0,
        vertical_min_voltage: 0.0,
        vertical_max_voltage: 0.0,
    })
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

    /// A corner on the horizontal stack alone rings the horizontal modes, not the vertical
    /// stack: the window gets 8 steps per cycle of the fastest horizontal mode (141 on Table
    /// 4, not the vertical stack's 252); a corner on the vertical stack gets its rule.
    #[test]
    fn the_window_steps_follow_the_stacks_the_corners_ring() {
        use crate::model::Shape;
        let mut d = Design::table4();
        d.drive.horizontal_wave.shape = Some(Shape::Sawtooth);
        d.drive.horizontal_wave.rise = Some(0.9);
        let sys = System::<11>::new(&d);
        let per_cycle = |omega: f64| (8.0 * omega / sys.omega).ceil() as u64;
        assert_eq!(window_steps(&sys), per_cycle(sys.omega_horizontal));
        assert_eq!(evaluate(&d).unwrap().steps_per_period, 141);
        d.drive.vertical_wave = d.drive.horizontal_wave;
        let both = System::<11>::new(&d);
        assert_eq!(window_steps(&both), per_cycle(both.omega_vertical));
        assert_eq!(evaluate(&d).unwrap().steps_per_period, 252);
    }

    /// The probe reads what the dense functionals read, to the bit, on box designs and states
    /// of either sign over twelve orders of magnitude.
    #[test]
    fn probe_reads_the_dense_functionals_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for design in crate::fixtures::paper_box(20, 5) {
            let sys = System::<9>::new(&design);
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
