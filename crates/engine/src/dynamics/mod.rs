//! Exact integration of the stick-slip dynamics.
//!
//! Within a friction mode the motion is `ż = A·z` (see [`system`]), so a step is exactly
//! `z(t+h) = exp(A·h)·z(t)`; the transition matrices of each visited mode are computed once per
//! design. After each step the event functionals (a velocity reaching zero, a load reaching the
//! friction limit, the normal force crossing zero) are checked at the step's ends, at its midpoint
//! when it is there, and on the Hermite cubic through the ends, which catches a double crossing
//! inside the step. A step with an event is redone on the exact Taylor series of the solution,
//! whose root gives the event time to rounding; the step then continues in the new mode. Steps lie
//! on a fixed grid of whole fractions of the drive period, so measurement windows span whole
//! periods exactly.

pub mod anderson;
pub mod newton;
pub mod system;

use system::{idx, Event, Matrix};
pub use system::{Contact, Mode, State, System};

use crate::model::Design;

/// A piece of trajectory within one mode, handed to an observer: start, midpoint and end.
#[derive(Clone, Copy, Debug)]
pub struct Segment {
    /// The mode throughout.
    pub mode: Mode,
    /// Duration (s).
    pub duration: f64,
    /// State at the start (scaled).
    pub start: State,
    /// State at the midpoint (scaled).
    pub mid: State,
    /// State at the end (scaled).
    pub end: State,
    /// Rates `ż` at the start and at the end, in the segment's mode (scaled).
    pub rates: [State; 2],
}

/// Something that watches the trajectory segment by segment (metrics, traces).
pub trait Observer {
    /// Called for every segment in time order.
    fn segment(&mut self, system: &System, segment: &Segment);
}

/// Why a run stopped before its end. Each is a reported failure, never a number.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The friction events piled up inside one step: the design is degenerate.
    #[error("more than {limit} friction events within one step at t = {time:.6e} s: the design is degenerate")]
    Chatter {
        /// Events allowed per step.
        limit: usize,
        /// Simulated time (s).
        time: f64,
    },
    /// The work limit on integration steps (`simulation.max_steps`) was reached.
    #[error("needs more than {limit} integration steps (simulation.max_steps; raise it for a longer run)")]
    StepLimit {
        /// Steps allowed per run.
        limit: u64,
    },
    /// The work limit on friction events (`simulation.max_events`) was reached.
    #[error("needs more than {limit} friction events (simulation.max_events; raise it for a longer run)")]
    EventLimit {
        /// Events allowed per run.
        limit: u64,
    },
    /// The state stopped being a finite number (a design outside the verified region).
    #[error("the state became non-finite at t = {time:.6e} s")]
    NonFinite {
        /// Simulated time (s).
        time: f64,
    },
    /// The caller asked the run to stop.
    #[error("cancelled")]
    Cancelled,
}

/// The old name of [`SimError`], kept for callers that only pass it on.
pub type ChatterError = SimError;

/// A shared flag that stops a run at its next check (a worker being replaced, the user quitting).
pub type CancelFlag = std::sync::Arc<std::sync::atomic::AtomicBool>;

/// Steps between two looks at the cancel flag and the state's finiteness: rare enough to cost
/// nothing, often enough (well under a millisecond) that a cancelled run stops at once.
const CHECK_EVERY: u64 = 256;

/// Most event functionals of one mode (both contacts stuck: two each, and lift-off).
const MAX_EVENTS: usize = 5;
/// Rows of [`ModeData::watch`]: the functionals, then their time derivatives, each block
/// [`MAX_EVENTS`] rows long and padded with zeros (a zero row never fires, so the step's quiet
/// test runs over a fixed length, unrolled, and all rows are summed at once in wide registers).
#[derive(Clone, Copy, Debug)]
struct Watch {
    /// Column by column.
    columns: [WatchValues; system::DIM],
}
type WatchValues = [f64; 2 * MAX_EVENTS];

impl Watch {
    fn new(events: &[Event]) -> Self {
        let mut columns = [[0.0; 2 * MAX_EVENTS]; system::DIM];
        for (j, e) in events.iter().enumerate() {
            for (i, column) in columns.iter_mut().enumerate() {
                column[j] = e.w[i];
                column[MAX_EVENTS + j] = e.wa[i];
            }
        }
        Watch { columns }
    }

    /// The functionals' values and rates at `z`, summed column by column as nalgebra's
    /// matrix–vector product is (the same numbers, over plain arrays the compiler unrolls).
    #[allow(clippy::needless_range_loop)] // constant bounds unroll; see Transition::apply
    #[inline(always)]
    fn values(&self, z: &State) -> WatchValues {
        let z = &z.data.0[0];
        let mut out = self.columns[0].map(|c| c * z[0]);
        for j in 1..system::DIM {
            for (o, c) in out.iter_mut().zip(&self.columns[j]) {
                *o += c * z[j];
            }
        }
        out
    }
}

struct ModeData {
    a: SparseSystem,
    events: Vec<Event>,
    /// Event functionals stacked: row `j` is event `j`'s `w`, row `MAX_EVENTS + j` its `w·A`.
    watch: Watch,
}

/// A mode's exact steps on the grid: half a step and a whole one. Built only for a mode a grid
/// step (or its second half) starts in: a mode entered and left within a step (a brief stick,
/// the modes of a first period's transient) needs only its series.
struct Steps {
    half: Transition,
    full: Transition,
}

impl ModeData {
    /// Whether some event may fire in a step from `z0` to `z1` (values `v0`, `v1` of `watch`):
    /// at the end, at the midpoint (values `mid`, when there is one), or on the Hermite cubic
    /// through both ends, which catches a crossing and return within the step.
    #[inline(always)]
    fn may_fire(
        &self,
        v0: &WatchValues,
        mid: Option<&WatchValues>,
        v1: &WatchValues,
        h: f64,
    ) -> bool {
        let third = h / 3.0;
        // The Bézier hull of the cubic: if no control point is positive, nothing can fire.
        // The largest control point and midpoint value over fixed indices, lane by lane and
        // then across, which the compiler vectorises; one comparison ends it. (A NaN makes
        // no event fire on either path.)
        let middle = mid.unwrap_or(&[0.0; 2 * MAX_EVENTS]);
        let top: [f64; MAX_EVENTS] = std::array::from_fn(|j| {
            let (g0, d0, g1, d1) = (v0[j], v0[MAX_EVENTS + j], v1[j], v1[MAX_EVENTS + j]);
            larger(
                larger(larger(g0, g1), larger(g0 + d0 * third, g1 - d1 * third)),
                middle[j],
            )
        });
        if top.into_iter().fold(f64::NEG_INFINITY, larger) <= 0.0 {
            return false;
        }
        let (g0, d0) = v0.split_at(MAX_EVENTS);
        let (g1, d1) = v1.split_at(MAX_EVENTS);
        (0..self.events.len()).any(|j| {
            g1[j] > 0.0 || middle[j] > 0.0 || hermite_positive(g0[j], d0[j] * h, g1[j], d1[j] * h)
        })
    }
    /// The first event, if any, within `span` of the series from `z0` (its end `z1`): each
    /// functional that the end or the Hermite cubic through the ends shows above zero is
    /// searched for its first root before the earliest found so far.
    #[inline(always)]
    fn first_event(
        &self,
        series: &TaylorSeries,
        z0: &State,
        z1: &State,
        span: f64,
    ) -> Option<(f64, Event)> {
        let (v0, v1) = (self.watch.values(z0), self.watch.values(z1));
        let mut first: Option<(f64, Event)> = None;
        for (j, e) in self.events.iter().enumerate() {
            let (d0, d1) = (v0[MAX_EVENTS + j] * span, v1[MAX_EVENTS + j] * span);
            if v1[j] <= 0.0 && !hermite_positive(v0[j], d0, v1[j], d1) {
                continue;
            }
            let limit = first.map_or(span, |(t, _)| t);
            // One crossing, nothing to scan for, when the end is above zero and the cubic
            // through the ends rises monotonically (its Bézier control points increase).
            let single = limit == span
                && v1[j] > 0.0
                && v0[j] <= v0[j] + d0 / 3.0
                && v0[j] + d0 / 3.0 <= v1[j] - d1 / 3.0
                && v1[j] - d1 / 3.0 <= v1[j];
            if let Some(t) = series.first_root(&e.w, limit, single) {
                first = Some((t, *e));
            }
        }
        first
    }
}

/// How the run starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// At rest: actuators off until t = 0, mv resting on its stack under gravity.
    Rest,
    /// On the periodic response estimated without settling: the vertical motion exactly, the
    /// horizontal relative motion friction-free, and the drift that friction's momentum
    /// balance gives the centre of mass (README, "How the simulation works"), so that settling
    /// is short.
    SteadyGuess,
    /// From a state in SI units at a drive period boundary (phase zero), such as the steady
    /// state of a neighbouring design ([`crate::metrics::evaluate_keeping_state`]): a warm start
    /// along a sweep. x is put at 0 and the drive and constant entries are set; the vertical
    /// part is taken from the steady guess, which is exact for the new design.
    From(State),
}

/// Whether the processor has AVX2 (the wide registers the steps use where it has them).
fn wide_registers() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Most events allowed inside one step before the run is declared degenerate.
const EVENTS_PER_STEP_LIMIT: usize = 200;
/// Samples per segment when searching an event functional for its first root.
const ROOT_SAMPLES: usize = 8;
/// Largest product of a step and the fastest rate of the system, so that the Taylor series of a
/// step converges within [`MAX_TAYLOR_TERMS`] terms without cancellation.
const MAX_SERIES_SPAN: f64 = 3.0;

/// An upper bound of the system's eigenvalues' magnitudes in scaled time: for each oscillator
/// (the reduced horizontal mass and mv on a stack k, b), `c + √(c² + k/m)` with `c = b/2m` bounds
/// both an underdamped pair (√(k/m)) and an overdamped one's fast root.
fn fastest_rate(system: &System, design: &Design) -> f64 {
    let r = &design.robot;
    let rate = |m: f64| {
        let c = r.damping / (2.0 * m);
        c + (c * c + r.stiffness / m).sqrt()
    };
    let inertia = system.main_inertia;
    let reduced = inertia * r.horizontal_mass / (inertia + r.horizontal_mass);
    (rate(reduced).max(rate(r.vertical_mass)) / system.omega_horizontal).max(1.0)
}

/// The relative truncation of a series exact to rounding.
const EXACT: f64 = 1e-16;
/// Most terms of the Taylor series of a step.
const MAX_TAYLOR_TERMS: usize = 40;
/// The tangent's series over a partial step stops at this relative truncation, not at
/// rounding: Newton needs the Jacobian far less exactly than the state (an error ε in J makes
/// each step's error ε of the last, and moves the distance-left estimate by ε of itself). At
/// 1e-11 the shorter series saved 2 % of an evaluation, at 1e-7 another 2.4 % (box designs,
/// paired runs), with the same settling periods. The bound is loose: Table 4's spectral radius
/// under μ = 1e-4 and 1e-6 (1 − 2.8e-4 and 1 − 2.8e-6) moved by 3e-14 at most from 1e-11 to
/// 1e-7, far inside the 1e-6 by which Newton tells a rate above 1 from rounding.
const TANGENT_ACCURACY: f64 = 1e-7;
/// The loosest truncation an event step's series may be given ([`Integrator::set_event_accuracy`]):
/// event times stay within about this (relative) of the exact ones whatever the tolerance.
const LOOSEST_EVENT_ACCURACY: f64 = 1e-6;
/// `1/k` for the series' terms (entry 0 unused): a product where a division would cost more.
const RECIPROCALS: [f64; MAX_TAYLOR_TERMS + 1] = {
    let mut table = [0.0; MAX_TAYLOR_TERMS + 1];
    let mut k = 1;
    while k <= MAX_TAYLOR_TERMS {
        table[k] = 1.0 / k as f64;
        k += 1;
    }
    table
};

/// The integrator: state, mode and the per-mode transition matrices.
pub struct Integrator {
    system: System,
    modes: Vec<Option<ModeData>>,
    /// The grid steps of each mode, built on the first step taken in it.
    steps: Vec<Option<Steps>>,
    /// The half and whole step of the first mode built: their vertical and drive
    /// blocks are every mode's (the vertical motion and the drive do not see friction).
    shared: Option<[Transition; 2]>,
    /// Scaled step.
    h: f64,
    steps_per_period: u64,
    /// The fastest natural rate in scaled time, which bounds the Taylor terms.
    fastest_rate: f64,
    /// Storage of the Taylor series of the step being resolved.
    series_buffer: Vec<State>,
    z: State,
    mode: Mode,
    step: u64,
    /// Steps taken so far, whatever the grid (the work limit counts these).
    work: u64,
    offset: f64,
    events: u64,
    /// A hash of the modes entered since the last [`Integrator::take_event_signature`].
    signature: u64,
    /// Work limits of the run: grid steps and friction events.
    max_steps: u64,
    max_events: u64,
    cancel: Option<CancelFlag>,
    /// The derivative of the horizontal state with respect to the period's start, while
    /// settling asks for it ([`Integrator::start_tangent`]).
    tangent: Option<Tangent>,
    /// Whether the processor has AVX2: the steps then run on its wider registers, the same
    /// operations in the same order (tests compare both to the bit).
    wide: bool,
    /// The relative truncation of an event step's series (rounding unless settling asks for
    /// less, [`Integrator::set_event_accuracy`]).
    event_accuracy: f64,
}

impl Integrator {
    /// Prepares a run of `design` with `steps_per_cycle` steps per cycle of the fastest
    /// horizontal mode.
    pub fn new(design: &Design, start: Start) -> Self {
        let system = System::new(design);
        let period_scaled = 2.0 * std::f64::consts::PI / (system.omega * system.time_unit);
        let cycle_scaled = 2.0 * std::f64::consts::PI; // ω_h = 1 in scaled time
        let per_cycle = design.simulation.steps_per_cycle;
        let fastest_rate = fastest_rate(&system, design);
        // Enough steps to resolve the horizontal mode, and short enough that the Taylor series of
        // an event step stays well conditioned (a heavily damped light mv decays at b/mv, far
        // faster than any oscillation: on a coarse step its series overflowed).
        let steps_per_period = ((period_scaled / cycle_scaled * per_cycle).ceil() as u64)
            .max((period_scaled * fastest_rate / MAX_SERIES_SPAN).ceil() as u64)
            .max(16);
        let h = period_scaled / steps_per_period as f64;
        let z = initial_state(&system, design, start);
        let mode = system.mode_of(&z);
        Integrator {
            system,
            modes: (0..12).map(|_| None).collect(),
            steps: (0..12).map(|_| None).collect(),
            shared: None,
            h,
            steps_per_period,
            fastest_rate,
            series_buffer: Vec::with_capacity(MAX_TAYLOR_TERMS + 1),
            z,
            mode,
            step: 0,
            work: 0,
            offset: 0.0,
            events: 0,
            signature: 0,
            max_steps: design.simulation.max_steps as u64,
            max_events: design.simulation.max_events as u64,
            cancel: None,
            tangent: None,
            wide: wide_registers(),
            event_accuracy: EXACT,
        }
    }

    /// Refines the grid to at least `min_steps` per period, at a period boundary: a drive near
    /// the fastest natural frequency settles on few steps per period, which are enough to find
    /// the events but too few to sample N_min and the powers of a measurement window.
    pub fn refine(&mut self, min_steps: u64) {
        debug_assert!(self.offset == 0.0 && self.step.is_multiple_of(self.steps_per_period));
        if self.steps_per_period >= min_steps {
            return;
        }
        let periods = self.step / self.steps_per_period;
        let period_scaled = self.h * self.steps_per_period as f64;
        self.steps_per_period = min_steps;
        self.h = period_scaled / self.steps_per_period as f64;
        self.step = periods * self.steps_per_period;
        self.steps.iter_mut().for_each(|slot| *slot = None);
        self.shared = None;
    }

    /// Makes the run stop with [`SimError::Cancelled`] soon after `flag` is set.
    pub fn set_cancel(&mut self, flag: CancelFlag) {
        self.cancel = Some(flag);
    }

    /// The checks made every [`CHECK_EVERY`] steps: work limits, finiteness, cancellation.
    fn check(&self) -> Result<(), SimError> {
        if self.work >= self.max_steps {
            return Err(SimError::StepLimit {
                limit: self.max_steps,
            });
        }
        if self.events > self.max_events {
            return Err(SimError::EventLimit {
                limit: self.max_events,
            });
        }
        if !self.z.iter().all(|v| v.is_finite()) {
            return Err(SimError::NonFinite { time: self.time() });
        }
        let cancelled = self
            .cancel
            .as_ref()
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed));
        if cancelled {
            return Err(SimError::Cancelled);
        }
        Ok(())
    }

    /// The derived system.
    pub fn system(&self) -> &System {
        &self.system
    }
    /// Steps per drive period.
    pub fn steps_per_period(&self) -> u64 {
        self.steps_per_period
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        (self.step as f64 * self.h + self.offset) * self.system.time_unit
    }
    /// The state (scaled units; see [`System::to_si`]).
    pub fn state(&self) -> &State {
        &self.z
    }
    /// The current friction mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }
    /// Friction events so far.
    pub fn event_count(&self) -> u64 {
        self.events
    }

    /// A hash of the sequence of modes entered since the last call, and a fresh start. Two
    /// periods with the same signature went through the same events in the same order, so the
    /// once-per-period map is smooth between them (what settling's extrapolation relies on).
    pub fn take_event_signature(&mut self) -> u64 {
        std::mem::take(&mut self.signature)
    }

    /// Restarts the motion from state `z` (scaled) at the present grid point, in the mode that
    /// `z` implies (a contact at zero velocity sticks when its load is within the limit). Time,
    /// the grid and the work counts go on; settling uses it to jump to an extrapolated state.
    pub fn restart_from(&mut self, z: State) {
        debug_assert!(self.offset == 0.0);
        self.mode = self.system.mode_of(&z);
        self.z = z;
    }

    /// Starts carrying the derivative of the horizontal state with respect to the present
    /// state's ẋ, u and u̇ (x held), through every step and event until
    /// [`Integrator::take_tangent`]. A contact stuck now is held at rest: its velocity has no
    /// derivative to carry.
    pub fn start_tangent(&mut self) {
        self.tangent = Some(Tangent::start(self.mode));
    }

    /// The derivative carried since [`Integrator::start_tangent`], and an end to carrying it.
    pub fn take_tangent(&mut self) -> Option<Tangent> {
        self.tangent.take()
    }

    /// Carries the tangent, if any, through a step without events, of transition `t`.
    #[inline(always)]
    fn carry(tangent: &mut Option<Tangent>, t: &Transition) {
        if let Some(d) = tangent.as_mut() {
            d.step(t);
        }
    }

    /// Taylor terms that make the series exact to rounding over `span` (scaled).
    fn taylor_terms(&self, span: f64) -> usize {
        self.taylor_terms_within(span, EXACT)
    }

    /// Sets the relative truncation of the event steps' series (`None`: rounding, the
    /// default), between rounding and [`LOOSEST_EVENT_ACCURACY`]. Settling's periods ask for a
    /// share of its tolerance ([`crate::metrics::settle`]); the grid's steps stay exact.
    pub fn set_event_accuracy(&mut self, accuracy: Option<f64>) {
        let accuracy = accuracy.filter(|a| !a.is_nan()).unwrap_or(EXACT);
        self.event_accuracy = accuracy.clamp(EXACT, LOOSEST_EVENT_ACCURACY);
    }

    /// Taylor terms that make the series' truncation below `within` (relative) over `span`.
    fn taylor_terms_within(&self, span: f64, within: f64) -> usize {
        let rho = span * self.fastest_rate;
        let mut term = 1.0;
        for (k, inverse) in RECIPROCALS.iter().enumerate().skip(1) {
            term *= rho * inverse;
            if term < within {
                return k.max(4);
            }
        }
        MAX_TAYLOR_TERMS
    }

    /// A mode's system and events, built on the first visit.
    fn mode_data(&mut self, mode: Mode) -> &ModeData {
        let i = mode.index();
        if self.modes[i].is_none() {
            let a = self.system.matrix(mode);
            let events = self.system.events(mode, &a);
            debug_assert!(events.len() <= MAX_EVENTS);
            let watch = Watch::new(&events);
            self.modes[i] = Some(ModeData {
                a: SparseSystem::new(&a),
                events,
                watch,
            });
        }
        self.modes[i].as_ref().expect("just filled")
    }

    /// A mode's system and events with its grid steps, built on the first step in it.
    #[inline(always)]
    fn stepping(&mut self, mode: Mode) -> (&ModeData, &Steps) {
        let i = mode.index();
        if self.steps[i].is_none() {
            self.build_steps(mode);
        }
        let steps = self.steps[i].as_ref().expect("just built");
        (self.modes[i].as_ref().expect("built with its steps"), steps)
    }

    /// Builds a mode's grid steps.
    #[cold]
    fn build_steps(&mut self, mode: Mode) {
        let span = 0.5 * self.h;
        let terms = self.taylor_terms(span);
        self.mode_data(mode);
        let a = &self.modes[mode.index()].as_ref().expect("just filled").a;
        let shared = self.shared.as_ref();
        let half = a.propagator(span, terms, shared.map(|s| &s[0]));
        let full = half.then(&half, shared.map(|s| &s[1]));
        self.shared.get_or_insert([half, full]);
        self.steps[mode.index()] = Some(Steps { half, full });
    }

    /// Advances whole steps of the grid; the observer, if any, sees every segment.
    pub fn advance_steps(
        &mut self,
        count: u64,
        mut observer: Option<&mut dyn Observer>,
    ) -> Result<(), SimError> {
        self.advance_grid(count, &mut observer)
    }

    /// Whole steps of the grid, on AVX2 where the processor has it: the same operations in
    /// the same order on wider registers (no fused multiply–add), so the same numbers to the
    /// bit (tested), in fewer instructions.
    fn advance_grid(
        &mut self,
        count: u64,
        observer: &mut Option<&mut dyn Observer>,
    ) -> Result<(), SimError> {
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // SAFETY: `wide` is set only where the processor has AVX2.
            return unsafe { self.advance_grid_avx2(count, observer) };
        }
        self.advance_grid_portable(count, observer)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn advance_grid_avx2(
        &mut self,
        count: u64,
        observer: &mut Option<&mut dyn Observer>,
    ) -> Result<(), SimError> {
        self.advance_grid_portable(count, observer)
    }

    /// The loop itself; inlined into both callers, so that it is compiled once for the
    /// baseline processor and once for AVX2.
    #[inline(always)]
    fn advance_grid_portable(
        &mut self,
        count: u64,
        observer: &mut Option<&mut dyn Observer>,
    ) -> Result<(), SimError> {
        if self.offset > 0.0 {
            let rest = self.h - self.offset;
            self.advance_within_step(rest, observer)?;
        }
        self.check()?;
        let mut start_values: Option<WatchValues> = None;
        // The rate at the last step's end, in its mode: the next step's start rate.
        let mut start_rate: Option<State> = None;
        // The state, as the last step left it: read from here, not from `self.z`, whose
        // stores the processor could not forward to the loads of the next step (a stall of a
        // tenth of a step's time, measured by sampling).
        let mut z = self.z;
        for i in 0..count {
            if i % CHECK_EVERY == CHECK_EVERY - 1 {
                self.check()?;
            }
            let (h, z0, mode) = (self.h, z, self.mode);
            let observing = observer.is_some();
            let (md, steps) = self.stepping(mode);
            let (mid, end) = if observing {
                let mid = steps.half.apply(&z0);
                (Some(mid), steps.half.apply(&mid))
            } else {
                (None, steps.full.apply(&z0))
            };
            // Matches, not closures: a closure is compiled apart, without the AVX2 of the loop.
            let v0 = match start_values {
                Some(v) => v,
                None => md.watch.values(&z0),
            };
            let v1 = md.watch.values(&end);
            #[allow(clippy::manual_map)] // a closure would be compiled without AVX2
            let middle = match mid {
                Some(m) => Some(md.watch.values(&m)),
                None => None,
            };
            if md.may_fire(&v0, middle.as_ref(), &v1, h) {
                if observing {
                    self.advance_within_step(h, observer)?;
                } else {
                    self.advance_in_halves(v0)?;
                }
                z = self.z;
                start_values = None; // the mode may have changed
                start_rate = None;
            } else {
                if let Some(obs) = observer.as_deref_mut() {
                    let mid = mid.expect("computed when observing");
                    start_rate = Some(self.observe_step(obs, mode, [z0, mid, end], start_rate));
                }
                self.carry_step(mode, observing);
                self.z = end;
                z = end;
                self.step += 1;
                self.work += 1;
                start_values = Some(v1);
            }
        }
        self.check()
    }

    /// Hands the observer a grid step without events in `mode` (start, midpoint, end) and
    /// returns the rate at its end, the next step's start rate (`start_rate`, when known).
    #[inline(always)]
    fn observe_step(
        &self,
        obs: &mut dyn Observer,
        mode: Mode,
        [start, mid, end]: [State; 3],
        start_rate: Option<State>,
    ) -> State {
        let a = &self.modes[mode.index()].as_ref().expect("built").a;
        let end_rate = a.apply(&end);
        let start_rate = match start_rate {
            Some(rate) => rate,
            None => a.apply(&start),
        };
        let seg = Segment {
            mode,
            duration: self.h * self.system.time_unit,
            start,
            mid,
            end,
            rates: [start_rate, end_rate],
        };
        obs.segment(&self.system, &seg);
        end_rate
    }

    /// Carries the tangent, if any, through a grid step without events in `mode`, in the two
    /// halves an observed step was taken in, or whole.
    #[inline(always)]
    fn carry_step(&mut self, mode: Mode, in_halves: bool) {
        let steps = self.steps[mode.index()].as_ref().expect("built");
        if in_halves {
            Self::carry(&mut self.tangent, &steps.half);
            Self::carry(&mut self.tangent, &steps.half);
        } else {
            Self::carry(&mut self.tangent, &steps.full);
        }
    }

    /// A step with a possible event, unobserved: each half is taken exactly with the half-step
    /// matrix when it is free of events, and resolved on the Taylor series otherwise. Series over
    /// half a step need fewer terms, and an event-free half costs one product.
    #[inline(always)]
    fn advance_in_halves(&mut self, start_values: WatchValues) -> Result<(), SimError> {
        let half = 0.5 * self.h;
        let mut v0 = Some(start_values);
        for _ in 0..2 {
            let (z0, mode) = (self.z, self.mode);
            let (md, steps) = self.stepping(mode);
            let end = steps.half.apply(&z0);
            let start = match v0.take() {
                Some(v) => v,
                None => md.watch.values(&z0),
            };
            let v1 = md.watch.values(&end);
            if md.may_fire(&start, None, &v1, half) {
                self.advance_within_step(half, &mut None)?;
            } else {
                let steps = self.steps[mode.index()].as_ref().expect("filled above");
                Self::carry(&mut self.tangent, &steps.half);
                self.z = end;
                self.offset += half;
                if self.offset >= self.h * (1.0 - 1e-12) {
                    self.step += 1;
                    self.work += 1;
                    self.offset = 0.0;
                }
            }
        }
        Ok(())
    }

    /// Advances whole drive periods.
    pub fn advance_periods(
        &mut self,
        periods: u64,
        observer: Option<&mut dyn Observer>,
    ) -> Result<(), SimError> {
        self.advance_steps(periods.saturating_mul(self.steps_per_period), observer)
    }

    /// Advances to simulated time `t` (s), which may fall between grid points.
    pub fn advance_to(
        &mut self,
        t: f64,
        mut observer: Option<&mut dyn Observer>,
    ) -> Result<(), SimError> {
        let target = t / self.system.time_unit;
        loop {
            let now = self.step as f64 * self.h + self.offset;
            let remaining = target - now;
            if remaining <= 1e-12 * self.h {
                return Ok(());
            }
            let to_grid = self.h - self.offset;
            if self.offset == 0.0 && remaining >= self.h {
                let whole = (remaining / self.h).floor() as u64;
                self.advance_grid(whole, &mut observer)?;
            } else {
                self.advance_within_step(remaining.min(to_grid), &mut observer)?;
            }
        }
    }

    /// Advances by `duration` (scaled) within the current step on the Taylor series (exact to
    /// rounding unless settling truncates it, [`Integrator::set_event_accuracy`]), handling
    /// every event on the way. (Not on AVX2: its chains of dependent products gain
    /// nothing from wider registers; measured.)
    fn advance_within_step(
        &mut self,
        duration: f64,
        observer: &mut Option<&mut dyn Observer>,
    ) -> Result<(), SimError> {
        let mut remaining = duration;
        let mut fired = 0;
        while remaining > 0.0 {
            let mode = self.mode;
            let z0 = self.z;
            let terms = self.taylor_terms_within(remaining, self.event_accuracy);
            self.mode_data(mode);
            let buffer = std::mem::take(&mut self.series_buffer);
            let md = &self.modes[mode.index()].as_ref().expect("filled above");
            let series = TaylorSeries::new(&md.a, &z0, terms, buffer);
            let full_end = series.at(remaining);
            let first = md.first_event(&series, &z0, &full_end, remaining);
            let span = first.map_or(remaining, |(t, _)| t);
            let end = if first.is_some() {
                series.at(span)
            } else {
                full_end
            };
            if let Some(obs) = observer.as_deref_mut() {
                let seg = Segment {
                    mode,
                    duration: span * self.system.time_unit,
                    start: z0,
                    mid: series.at(0.5 * span),
                    end,
                    rates: [md.a.apply(&z0), md.a.apply(&end)],
                };
                obs.segment(&self.system, &seg);
            }
            self.series_buffer = series.buffer;
            // The tangent over the span to the event (which may be shorter than the series was
            // built for), and its rate there when the event is crossed next.
            let before = match self.tangent.is_some() {
                true => {
                    let flow_terms = self.taylor_terms_within(span, TANGENT_ACCURACY);
                    let d = self.tangent.as_mut().expect("checked");
                    d.flow(&md.a, span, flow_terms);
                    first.map(|_| md.a.apply(&end))
                }
                false => None,
            };
            self.z = end;
            remaining -= span;
            self.offset += span;
            if let Some((_, event)) = first {
                self.enter(mode, &event, &end, before);
                fired += 1;
                if fired > EVENTS_PER_STEP_LIMIT {
                    return Err(SimError::Chatter {
                        limit: EVENTS_PER_STEP_LIMIT,
                        time: self.time(),
                    });
                }
            }
        }
        if self.offset >= self.h * (1.0 - 1e-12) {
            self.step += 1;
            self.work += 1;
            self.offset = 0.0;
        }
        Ok(())
    }
    /// Switches from mode `from` at `event`, the state `end` (before the switch) and, when the
    /// tangent is carried, its rate there: the new mode, the tangent across the event, the
    /// count and the signature of events.
    fn enter(&mut self, from: Mode, event: &Event, end: &State, rate_before: Option<State>) {
        self.mode = self.system.switch(from, event.kind, &mut self.z);
        if let Some(rate_before) = rate_before {
            let z = self.z;
            let rate_after = self.mode_data(self.mode).a.apply(&z);
            let d = self.tangent.as_mut().expect("carried");
            d.cross(event, end, &rate_before, &rate_after);
        }
        self.events += 1;
        self.signature = (self.signature.rotate_left(7) ^ 0x9e37_79b9_7f4a_7c15)
            .wrapping_add(self.mode.index() as u64 + 1);
    }
}

/// The derivative of the horizontal state `(x, ẋ, u, u̇)` with respect to the start's `ẋ`,
/// `u` and `u̇` (x and the vertical held: the vertical motion starts exactly periodic, and
/// nothing depends on x). Within a mode it moves with the horizontal block of the transition;
/// at an event it crosses with the saltation matrix `I − (f⁻ − f⁺)·wᵀ/(w·f⁻)`, `f∓` the state's
/// rates before and after and `w` the event's functional, which accounts for the event time
/// moving with the start (Leine & Nijmeijer 2004, ch. 7). Settling's Newton step is built on it.
#[derive(Clone, Copy, Debug)]
pub struct Tangent {
    /// Columns: ∂(x, ẋ, u, u̇)/∂ẋ₀, /∂u₀, /∂u̇₀.
    pub columns: [[f64; 4]; 3],
}

impl Tangent {
    fn start(mode: Mode) -> Self {
        let free = |c: Contact| f64::from(c != Contact::Stuck);
        let mut columns = [[0.0; 4]; 3];
        columns[0][idx::XD] = free(mode.main);
        columns[1][idx::U] = 1.0;
        columns[2][idx::UD] = free(mode.aux);
        Tangent { columns }
    }

    /// Through a step of transition `t`, in the order of the state's own product.
    #[inline(always)]
    fn step(&mut self, t: &Transition) {
        for d in self.columns.iter_mut() {
            let mut out = t.horizontal[0].map(|c| c * d[0]);
            for (j, dj) in d.iter().enumerate().skip(1) {
                for (o, c) in out.iter_mut().zip(&t.horizontal[j]) {
                    *o += c * dj;
                }
            }
            *d = out;
        }
    }

    /// Through `span` (scaled) of mode `a`, on its Taylor series of `terms` terms.
    #[inline(always)]
    fn flow(&mut self, a: &SparseSystem, span: f64, terms: usize) {
        let [r0, r1] = [&a.accelerations[0], &a.accelerations[1]];
        let rate = |r: &[f64; system::DIM], t: &[f64; 4]| {
            ((r[0] * t[0] + r[1] * t[1]) + r[2] * t[2]) + r[3] * t[3]
        };
        // The three columns side by side, each on its own series (the same operations, in the
        // same order, as one column at a time: the compiler interleaves them).
        let mut terms_now = self.columns;
        for inverse in &RECIPROCALS[1..=terms.min(MAX_TAYLOR_TERMS)] {
            let scale = span * inverse;
            for (term, d) in terms_now.iter_mut().zip(self.columns.iter_mut()) {
                let (a0, a1) = (rate(r0, term), rate(r1, term));
                *term = [term[1], a0, term[3], a1].map(|t| t * scale);
                for (s, t) in d.iter_mut().zip(term.iter()) {
                    *s += t;
                }
            }
        }
    }

    /// Across `event` at state `z` (before the switch), with the rates before and after.
    fn cross(&mut self, event: &Event, z: &State, before: &State, after: &State) {
        let rate = event.wa.dot(z);
        for d in self.columns.iter_mut() {
            let moved = (0..4).map(|i| event.w[i] * d[i]).sum::<f64>() / rate;
            for (i, v) in d.iter_mut().enumerate() {
                *v -= (before[i] - after[i]) * moved;
            }
        }
    }
}

/// The larger of two numbers, as the processor's maximum computes it (the second when either
/// is NaN), without `f64::max`'s extra handling of NaN.
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// Whether the cubic Hermite interpolant (see [`hermite_max`]) rises above zero inside (0, 1).
/// Its Bézier control points `p0, p0 + m0/3, p1 − m1/3, p1` bound it, so most calls end there.
fn hermite_positive(p0: f64, m0: f64, p1: f64, m1: f64) -> bool {
    let hull = p0.max(p1).max(p0 + m0 / 3.0).max(p1 - m1 / 3.0);
    hull > 0.0 && hermite_max(p0, m0, p1, m1) > 0.0
}

/// The largest value inside (0, 1) of the cubic Hermite interpolant with ends `p0`, `p1`
/// and end slopes `m0`, `m1` (per unit of the parameter).
fn hermite_max(p0: f64, m0: f64, p1: f64, m1: f64) -> f64 {
    // p(s) = a s³ + b s² + c s + d
    let a = 2.0 * p0 + m0 - 2.0 * p1 + m1;
    let b = -3.0 * p0 - 2.0 * m0 + 3.0 * p1 - m1;
    let c = m0;
    let eval = |s: f64| ((a * s + b) * s + c) * s + p0;
    // p'(s) = 3a s² + 2b s + c
    let (qa, qb, qc) = (3.0 * a, 2.0 * b, c);
    let mut best = f64::NEG_INFINITY;
    let mut consider = |s: f64| {
        if s > 0.0 && s < 1.0 {
            best = best.max(eval(s));
        }
    };
    if qa.abs() < 1e-300 {
        if qb != 0.0 {
            consider(-qc / qb);
        }
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let r = disc.sqrt();
            consider((-qb + r) / (2.0 * qa));
            consider((-qb - r) / (2.0 * qa));
        }
    }
    best
}

/// A mode's system matrix stored by its structure: the kinematic rows (`ẋ`, `u̇`, `v̇` as
/// derivatives of the positions, the drive oscillator) are fixed, so only the three acceleration
/// rows are dense. Applying it costs about a third of a dense 9×9 product, and the Taylor series of
/// an event step is a chain of such products.
struct SparseSystem {
    /// Rows of ẍ, ü and v̈.
    accelerations: [[f64; system::DIM]; 3],
    /// Scaled drive frequency: `ċ = −ω·s`, `ṡ = ω·c`.
    omega: f64,
}

impl SparseSystem {
    fn new(a: &Matrix) -> Self {
        debug_assert_eq!(a[(idx::X, idx::XD)], 1.0);
        let row = |i: usize| -> [f64; system::DIM] { std::array::from_fn(|j| a[(i, j)]) };
        debug_assert!(
            (0..system::DIM).all(|j| system::VERTICAL_TERMS.contains(&j) || a[(idx::VD, j)] == 0.0)
        );
        SparseSystem {
            accelerations: [row(idx::XD), row(idx::UD), row(idx::VD)],
            omega: a[(idx::S, idx::C)],
        }
    }

    /// `exp(A·span)` by its Taylor series, `terms` terms, as a [`Transition`]. Each term is
    /// the last one times `A·span/k` on the right, row by row: a row of the product needs only
    /// the same row of the last term, so only the stored rows are computed (the horizontal
    /// rows densely, the vertical rows over the vertical and drive columns, the drive's
    /// rotation), about half the work of the whole matrix. `span` is half a step, where the
    /// series converges fast (see [`Integrator::taylor_terms`]).
    /// With `shared`, a transition over the same span of another mode, its vertical and drive
    /// blocks are taken from it (they are the same in every mode, to the bit).
    fn propagator(&self, span: f64, terms: usize, shared: Option<&Transition>) -> Transition {
        type Row = [f64; system::DIM];
        let unit = |i: usize| -> Row { std::array::from_fn(|j| f64::from(i == j)) };
        let mut horizontal: [Row; 4] = std::array::from_fn(unit);
        let mut vertical: [Row; 2] = [unit(idx::V), unit(idx::VD)];
        let mut drive: [Row; 2] = [unit(idx::C), unit(idx::S)];
        let (mut h_sum, mut v_sum, mut d_sum) = (horizontal, vertical, drive);
        for inverse in &RECIPROCALS[1..=terms.min(MAX_TAYLOR_TERMS)] {
            let scale = span * inverse;
            for (row, sum) in horizontal.iter_mut().zip(h_sum.iter_mut()) {
                *row = self.right_apply(row, scale);
                add(sum, row);
            }
            if shared.is_some() {
                continue;
            }
            for (row, sum) in vertical.iter_mut().zip(v_sum.iter_mut()) {
                *row = self.right_apply(row, scale);
                add(sum, row);
            }
            for (row, sum) in drive.iter_mut().zip(d_sum.iter_mut()) {
                *row = self.turn(row, scale);
                add(sum, row);
            }
        }
        let horizontal = std::array::from_fn(|j| std::array::from_fn(|i| h_sum[i][j]));
        Transition::with_blocks(horizontal, shared, || {
            (
                std::array::from_fn(|j| std::array::from_fn(|i| v_sum[i][idx::V + j])),
                std::array::from_fn(|j| std::array::from_fn(|i| d_sum[i][idx::C + j])),
            )
        })
    }

    /// `r·A·scale` for a row `r` (the kinematic rows of A are unit entries, the three
    /// acceleration rows dense; a row that is zero there skips them exactly).
    #[inline(always)]
    fn right_apply(&self, r: &[f64; system::DIM], scale: f64) -> [f64; system::DIM] {
        let mut out = self.turn(r, 1.0);
        out[idx::XD] += r[idx::X];
        out[idx::UD] += r[idx::U];
        out[idx::VD] += r[idx::V];
        for (weight, acc) in [r[idx::XD], r[idx::UD], r[idx::VD]]
            .into_iter()
            .zip(&self.accelerations)
        {
            if weight != 0.0 {
                for (o, a) in out.iter_mut().zip(acc.iter()) {
                    *o += weight * a;
                }
            }
        }
        out.map(|o| o * scale)
    }

    /// `r·A·scale` over the drive oscillator's entries alone (`ċ = −ω·s`, `ṡ = ω·c`).
    #[inline(always)]
    fn turn(&self, r: &[f64; system::DIM], scale: f64) -> [f64; system::DIM] {
        let mut out = [0.0; system::DIM];
        out[idx::S] = -self.omega * r[idx::C] * scale;
        out[idx::C] = self.omega * r[idx::S] * scale;
        out
    }

    /// `A·z·scale`.
    #[inline(always)]
    fn apply_scaled(&self, z: &State, scale: f64) -> State {
        let z = &z.data.0[0];
        let mut out = [0.0; system::DIM];
        out[idx::X] = z[idx::XD];
        out[idx::U] = z[idx::UD];
        out[idx::V] = z[idx::VD];
        out[idx::C] = -self.omega * z[idx::S];
        out[idx::S] = self.omega * z[idx::C];
        out[idx::XD] = dot(&self.accelerations[0], z);
        out[idx::UD] = dot(&self.accelerations[1], z);
        let [a, b, c, d] = system::VERTICAL_TERMS.map(|i| self.accelerations[2][i] * z[i]);
        out[idx::VD] = ((a + b) + c) + d;
        State::from(out.map(|o| o * scale))
    }

    /// `A·z`.
    #[inline(always)]
    fn apply(&self, z: &State) -> State {
        self.apply_scaled(z, 1.0)
    }
}

/// The dot product of two states, its products summed as a tree (a short dependency chain the
/// processor overlaps), then the ninth.
#[inline(always)]
fn dot(a: &[f64; system::DIM], b: &[f64; system::DIM]) -> f64 {
    let p = |i: usize| a[i] * b[i];
    (((p(0) + p(4)) + (p(1) + p(5))) + ((p(2) + p(6)) + (p(3) + p(7)))) + p(8)
}

/// `sum += row`, entry by entry.
fn add(sum: &mut [f64; system::DIM], row: &[f64; system::DIM]) {
    for (s, r) in sum.iter_mut().zip(row) {
        *s += r;
    }
}

/// A transition matrix `exp(A·τ)` stored by its structure. The vertical part (v, v̇) does not
/// see the horizontal one, the drive oscillator (c, s) only turns, and the constant stays 1, so
/// of the 81 entries only the horizontal rows' 36, the vertical rows' 10 and the drive's 4 are
/// not exactly zero (the series and the squarings that build the matrix keep those zeros exact).
/// Applying it skips the zeros and sums the rest in the order of the dense product, so it gives
/// the dense product's numbers at well under half its work: the grid steps are most of a run.
#[derive(Clone, Copy, Debug)]
struct Transition {
    /// Rows x, ẋ, u, u̇ over all columns, column by column.
    horizontal: [[f64; 4]; system::DIM],
    /// Rows v, v̇ over the columns v, v̇, c, s, 1.
    vertical: [[f64; 2]; 5],
    /// Rows c, s over the columns c, s.
    drive: [[f64; 2]; 2],
}

impl Transition {
    /// The dense matrix (tests check the structured forms against nalgebra's).
    #[cfg(test)]
    fn dense(&self) -> Matrix {
        let m = self.square();
        Matrix::from_fn(|i, j| m[i][j])
    }

    /// `self·other`, computing only the stored entries, each a sum over the inner index in
    /// order (the dense product's numbers: the structural zeros add nothing): the squarings
    /// that build a mode's steps. With `shared`, the product over the same span of another
    /// mode, the vertical and drive blocks are taken from it.
    fn then(&self, other: &Transition, shared: Option<&Transition>) -> Transition {
        let (rows, columns) = (self.square(), other.square());
        let sum = |i: usize, j: usize| {
            let mut total = rows[i][0] * columns[0][j];
            for k in 1..system::DIM {
                total += rows[i][k] * columns[k][j];
            }
            total
        };
        let horizontal = std::array::from_fn(|j| std::array::from_fn(|i| sum(i, j)));
        Transition::with_blocks(horizontal, shared, || {
            (
                std::array::from_fn(|j| std::array::from_fn(|i| sum(idx::V + i, idx::V + j))),
                std::array::from_fn(|j| std::array::from_fn(|i| sum(idx::C + i, idx::C + j))),
            )
        })
    }

    /// A transition of these horizontal rows, with the vertical and drive blocks of `shared`
    /// (another mode's over the same span) or, without one, those `own` computes.
    fn with_blocks(
        horizontal: [[f64; 4]; system::DIM],
        shared: Option<&Transition>,
        own: impl FnOnce() -> ([[f64; 2]; 5], [[f64; 2]; 2]),
    ) -> Transition {
        let (vertical, drive) = shared.map_or_else(own, |s| (s.vertical, s.drive));
        Transition {
            horizontal,
            vertical,
            drive,
        }
    }

    /// The dense matrix, row by row, filled block by block.
    fn square(&self) -> [[f64; system::DIM]; system::DIM] {
        let mut m = [[0.0; system::DIM]; system::DIM];
        for (j, column) in self.horizontal.iter().enumerate() {
            for (i, v) in column.iter().enumerate() {
                m[i][j] = *v;
            }
        }
        for (j, column) in self.vertical.iter().enumerate() {
            for (i, v) in column.iter().enumerate() {
                m[idx::V + i][idx::V + j] = *v;
            }
        }
        for (j, column) in self.drive.iter().enumerate() {
            for (i, v) in column.iter().enumerate() {
                m[idx::C + i][idx::C + j] = *v;
            }
        }
        m[idx::ONE][idx::ONE] = 1.0;
        m
    }

    #[cfg(test)]
    fn new(dense: Matrix) -> Self {
        debug_assert!(Self::structured(&dense), "{dense}");
        Transition {
            horizontal: std::array::from_fn(|j| std::array::from_fn(|i| dense[(i, j)])),
            vertical: std::array::from_fn(|j| {
                std::array::from_fn(|i| dense[(idx::V + i, idx::V + j)])
            }),
            drive: std::array::from_fn(|j| {
                std::array::from_fn(|i| dense[(idx::C + i, idx::C + j)])
            }),
        }
    }

    /// Whether every entry outside the stored blocks is exactly zero, and the constant's is 1.
    #[cfg(test)]
    fn structured(m: &Matrix) -> bool {
        let stored = |i: usize, j: usize| {
            i < idx::V
                || (i < idx::C && j >= idx::V)
                || (i < idx::ONE && (idx::C..idx::ONE).contains(&j))
        };
        (0..system::DIM).all(|i| {
            (0..system::DIM).all(|j| stored(i, j) || m[(i, j)] == if i == j { 1.0 } else { 0.0 })
        })
    }

    // Index loops with constant bounds: the iterator form (`zip(..).skip(1)`) was not inlined
    // and cost three times the instructions. The constant entry of a state is 1, so its column
    // is added as it is (the same numbers as its product with 1); not reading it also keeps the
    // processor from loading it with its neighbour, which straddled two stores of the state and
    // stalled every step (a seventh of a step's time, measured by sampling).
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn apply(&self, z: &State) -> State {
        let z = z.as_slice();
        debug_assert_eq!(z[idx::ONE], 1.0);
        let mut h = self.horizontal[0].map(|c| c * z[0]);
        for j in 1..idx::ONE {
            for i in 0..4 {
                h[i] += self.horizontal[j][i] * z[j];
            }
        }
        for i in 0..4 {
            h[i] += self.horizontal[idx::ONE][i];
        }
        let mut v = self.vertical[0].map(|c| c * z[idx::V]);
        for j in 1..4 {
            for i in 0..2 {
                v[i] += self.vertical[j][i] * z[idx::V + j];
            }
        }
        for i in 0..2 {
            v[i] += self.vertical[4][i];
        }
        let (c, s) = (z[idx::C], z[idx::S]);
        let d = &self.drive;
        State::from([
            h[0],
            h[1],
            h[2],
            h[3],
            v[0],
            v[1],
            d[0][0] * c + d[1][0] * s,
            d[0][1] * c + d[1][1] * s,
            1.0,
        ])
    }
}

/// The Taylor series `z(τ) = Σ Aᵏ z₀ τᵏ / k!` of the exact solution within one mode.
struct TaylorSeries {
    /// `Aᵏ z₀ / k!` in `buffer[..len]`; the buffer (`MAX_TAYLOR_TERMS + 1` long) is kept across
    /// calls so that nothing is allocated or cleared per event.
    buffer: Vec<State>,
    len: usize,
}

impl TaylorSeries {
    #[inline(always)]
    fn new(a: &SparseSystem, z0: &State, count: usize, mut buffer: Vec<State>) -> Self {
        buffer.resize(MAX_TAYLOR_TERMS + 1, State::zeros());
        buffer[0] = *z0;
        for k in 1..=count {
            buffer[k] = a.apply_scaled(&buffer[k - 1], RECIPROCALS[k]);
        }
        TaylorSeries {
            buffer,
            len: count + 1,
        }
    }

    fn terms(&self) -> &[State] {
        &self.buffer[..self.len]
    }

    /// The state at `tau`: the even and the odd powers summed by Horner's rule in `tau²` on
    /// two chains that run side by side, half the dependent steps of one chain in `tau`.
    #[inline(always)]
    fn at(&self, tau: f64) -> State {
        let terms = self.terms();
        let square = tau * tau;
        let (mut even, mut odd) = (State::zeros(), State::zeros());
        for pair in terms.chunks(2).rev() {
            even = even * square + pair[0];
            if let Some(t) = pair.get(1) {
                odd = odd * square + t;
            }
        }
        even + odd * tau
    }

    /// The first time in (0, limit] at which `w·z` rises above zero, to rounding; `None` when
    /// samples at `ROOT_SAMPLES` points find it nowhere positive. With `single`, the caller knows
    /// there is one crossing in (0, limit] and the scan is skipped.
    fn first_root(&self, w: &State, limit: f64, single: bool) -> Option<f64> {
        let mut coeffs = [0.0; MAX_TAYLOR_TERMS + 1];
        for (c, t) in coeffs.iter_mut().zip(self.terms()) {
            *c = w.dot(t);
        }
        let coeffs = &coeffs[..self.len];
        let g = |tau: f64| value_and_slope(coeffs, tau);
        // The bracket [lo, hi] and the values at its ends.
        let (mut lo, mut g_lo) = (0.0, coeffs[0]);
        let mut high = single.then(|| (limit, g(limit).0));
        for i in 1..=ROOT_SAMPLES * usize::from(!single) {
            let t = limit * i as f64 / ROOT_SAMPLES as f64;
            let value = g(t).0;
            if value > 0.0 {
                high = Some((t, value));
                break;
            }
            (lo, g_lo) = (t, value);
        }
        let (mut hi, g_hi) = high?;
        // Newton's method kept inside the bracket [lo, hi], bisecting when it steps out; it
        // stops once a step no longer moves the estimate. It starts where the chord crosses.
        let chord = lo + (hi - lo) * (-g_lo / (g_hi - g_lo));
        let mut t = if chord > lo && chord < hi {
            chord
        } else {
            0.5 * (lo + hi)
        };
        for _ in 0..60 {
            let (v, d) = g(t);
            if v > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            let newton = t - v / d;
            // Converged: checked before the bracket, since a value of exactly zero puts the
            // Newton point on the bracket's end, and bisecting from there took 50 more steps.
            if d != 0.0 && (newton - t).abs() <= 4.0 * f64::EPSILON * t {
                return Some(newton);
            }
            let next = if d != 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - t).abs() <= 4.0 * f64::EPSILON * t || hi - lo <= 4.0 * f64::EPSILON * hi {
                return Some(next);
            }
            t = next;
        }
        Some(hi)
    }
}

/// The value and the slope at `t` of the polynomial `Σ c[k]·tᵏ`: Horner's rule in `t²` on
/// the even and the odd coefficients, each with its derivative, four chains side by side (a
/// root search is a sequence of these, each waiting on the last).
#[inline(always)]
fn value_and_slope(c: &[f64], t: f64) -> (f64, f64) {
    let s = t * t;
    let (mut even, mut even_slope, mut odd, mut odd_slope) = (0.0, 0.0, 0.0, 0.0);
    for pair in c.chunks(2).rev() {
        even_slope = even_slope * s + even;
        even = even * s + pair[0];
        if let Some(c) = pair.get(1) {
            odd_slope = odd_slope * s + odd;
            odd = odd * s + c;
        }
    }
    (
        even + t * odd,
        2.0 * t * even_slope + odd + 2.0 * s * odd_slope,
    )
}

/// The steady guess of a design in SI units ([`Start::SteadyGuess`]): what a warm start's
/// deviation is measured from.
pub fn steady_guess(design: &Design) -> State {
    let system = System::new(design);
    system.to_si(&initial_state(&system, design, Start::SteadyGuess))
}

/// The starting state of a run, scaled.
fn initial_state(system: &System, design: &Design, start: Start) -> State {
    let r = &design.robot;
    let d = &design.drive;
    let mut si = State::zeros();
    si[idx::ONE] = 1.0;
    si[idx::C] = 1.0;
    si[idx::V] = -r.vertical_mass * r.gravity / r.stiffness;
    if start == Start::Rest {
        return system.to_scaled(&si);
    }
    let w = system.omega;
    // Vertical: mv v̈ + b v̇ + k v = kV·Vv·sin ωt − mv g, exactly periodic.
    let (amp, lag) = harmonic_response(r.vertical_mass, r.damping, r.stiffness, w);
    let vv = r.voltage_coefficient * d.vertical();
    si[idx::V] += vv * amp * (-lag).sin();
    si[idx::VD] = vv * amp * w * (-lag).cos();
    if let Start::From(from) = start {
        si[idx::XD] = from[idx::XD];
        si[idx::U] = from[idx::U] - from[idx::X];
        si[idx::UD] = from[idx::UD];
        return system.to_scaled(&si);
    }
    // Horizontal: the friction-free relative motion, and the centre of mass's velocity from
    // friction's momentum balance.
    let [main_share, aux_share] = shares(system, design);
    let h = horizontal_guess(system, design);
    si[idx::X] = -aux_share * h.rel;
    si[idx::U] = main_share * h.rel;
    si[idx::XD] = h.centre - aux_share * h.rel_rate;
    si[idx::UD] = h.centre + main_share * h.rel_rate;
    system.to_scaled(&si)
}

/// The shares of the total mass `M + mv + mh` that are M's (with mv) and mh's: with the centre
/// of mass at rest, x moves by −(mh's share) of the relative motion u − x and u by M's.
fn shares(system: &System, design: &Design) -> [f64; 2] {
    let total = system.main_inertia + design.robot.horizontal_mass;
    [
        system.main_inertia / total,
        design.robot.horizontal_mass / total,
    ]
}

/// Samples per period of the steady guess's momentum balance ([`centre_velocity`]).
const GUESS_SAMPLES: usize = 32;
/// Rounds of that balance after the first: each gives the centre of mass's velocity within the
/// period from the friction forces of the last, then the drift that zeroes their impulse.
const GUESS_ROUNDS: usize = 2;
/// Bisections of each round's drift: to 2⁻¹⁰ of the velocities' range, finer than the
/// estimate's own error (a few hundredths of it).
const GUESS_BISECTIONS: usize = 10;

/// The steady guess's horizontal state at phase zero (SI): the friction-free relative motion
/// `r = u − x` and its rate, and the centre of mass's velocity from [`centre_velocity`].
struct HorizontalGuess {
    rel: f64,
    rel_rate: f64,
    centre: f64,
}

/// The friction-free periodic relative motion of `m_red·r̈ + b·ṙ + k·r = kV·Vh·sin(ωt + φ)`
/// and the drift that friction gives the centre of mass.
fn horizontal_guess(system: &System, design: &Design) -> HorizontalGuess {
    let (r, d) = (&design.robot, &design.drive);
    let w = d.omega();
    let inertia = system.main_inertia;
    let reduced = inertia * r.horizontal_mass / (inertia + r.horizontal_mass);
    let (amp, lag) = harmonic_response(reduced, r.damping, r.stiffness, w);
    let vh = r.voltage_coefficient * d.horizontal();
    // ṙ(t) = speed·cos(ωt + phase).
    let (speed, phase) = (vh * amp * w, d.phase - lag);
    HorizontalGuess {
        rel: vh * amp * phase.sin(),
        rel_rate: speed * phase.cos(),
        centre: centre_velocity(system, design, speed, phase),
    }
}

/// The centre of mass's velocity at phase zero in the steady state, estimated by the balance of
/// momentum: over a period friction's impulse vanishes. The contacts are taken to slide
/// (friction μN·sgn and μ·mh·g·sgn of their velocities) with the relative motion friction-free
/// (`ṙ = speed·cos(ωt + phase)`) and the exact normal force `N = (M + mv)·g − mv·ω²·a_v` of the
/// periodic vertical motion. The velocities are then the drift c plus each contact's share of
/// ṙ plus the centre of mass's own swing within the period, which friction causes; each round
/// finds the c that zeroes the impulse, then the swing from the friction forces at that c.
/// Without friction there is no drift. The estimate starts settling about four times nearer
/// the steady state than the friction-free guess (test), which saves a period or two.
fn centre_velocity(system: &System, design: &Design, speed: f64, phase: f64) -> f64 {
    let mut balance = MomentumBalance::new(system, design, speed, phase);
    let Some(mut c) = balance.zero_impulse_drift() else {
        return 0.0;
    };
    for _ in 0..GUESS_ROUNDS {
        balance.swing_at(c);
        let Some(next) = balance.zero_impulse_drift() else {
            break;
        };
        c = next;
    }
    c + balance.swing
}

// The impulse is summed in four lanes.
const _: () = assert!(GUESS_SAMPLES.is_multiple_of(4));

/// [`centre_velocity`]'s balance, sampled at [`GUESS_SAMPLES`] instants of a period from phase
/// zero.
struct MomentumBalance {
    /// Each contact's share of ṙ at the samples (M's, mh's).
    shares: [[f64; GUESS_SAMPLES]; 2],
    /// The contacts' velocities less the drift: their shares plus the centre of mass's swing
    /// within the period (zero on average).
    offsets: [[f64; GUESS_SAMPLES]; 2],
    /// The swing at phase zero.
    swing: f64,
    /// The friction limit μN at M at the samples (zero while lifted), and mh's.
    limit: [f64; GUESS_SAMPLES],
    aux_limit: f64,
    /// The time between samples over the total mass: a force's change of the swing.
    dt_per_mass: f64,
    friction: bool,
}

impl MomentumBalance {
    fn new(system: &System, design: &Design, speed: f64, phase: f64) -> Self {
        const N: usize = GUESS_SAMPLES;
        let r = &design.robot;
        let [main_share, aux_share] = shares(system, design);
        let total = system.main_inertia + r.horizontal_mass;
        let (weight, lift, lambda) = normal_force_swing(design);
        let mut balance = MomentumBalance {
            shares: [[0.0; N]; 2],
            offsets: [[0.0; N]; 2],
            swing: 0.0,
            limit: [0.0; N],
            aux_limit: r.friction_coefficient * r.horizontal_mass * r.gravity,
            dt_per_mass: 2.0 * std::f64::consts::PI / (system.omega * N as f64) / total,
            friction: r.friction_coefficient > 0.0,
        };
        // cos(ωt + phase) and sin(ωt − λ) at the samples, turned sample by sample.
        let turn = (2.0 * std::f64::consts::PI / N as f64).sin_cos();
        let rotate = |(s, c): (f64, f64)| (s * turn.1 + c * turn.0, c * turn.1 - s * turn.0);
        let (mut relative, mut vertical) = (phase.sin_cos(), (-lambda).sin_cos());
        for k in 0..N {
            let rate = speed * relative.1;
            balance.shares[0][k] = -aux_share * rate;
            balance.shares[1][k] = main_share * rate;
            balance.limit[k] = r.friction_coefficient * (weight - lift * vertical.0).max(0.0);
            (relative, vertical) = (rotate(relative), rotate(vertical));
        }
        balance.offsets = balance.shares;
        balance
    }

    /// The drift that zeroes friction's impulse (a weighted median of the offsets, by bisection:
    /// the impulse falls as the drift grows), or `None` without friction or a finite range.
    fn zero_impulse_drift(&self) -> Option<f64> {
        let [p, q] = &self.offsets;
        let bound = p.iter().chain(q).fold(0.0f64, |m, v| m.max(v.abs()));
        if !(self.friction && bound > 0.0 && bound.is_finite()) {
            return None;
        }
        // Summed in four lanes, each term a sign copy: the compiler vectorises it.
        let impulse = |c: f64| {
            let mut lanes = [0.0; 4];
            for k in (0..GUESS_SAMPLES).step_by(4) {
                for (l, lane) in lanes.iter_mut().enumerate() {
                    *lane += friction(c + p[k + l], self.limit[k + l])
                        + friction(c + q[k + l], self.aux_limit);
                }
            }
            (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
        };
        let (mut lo, mut hi) = (-bound, bound);
        for _ in 0..GUESS_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            (lo, hi) = if impulse(mid) > 0.0 {
                (mid, hi)
            } else {
                (lo, mid)
            };
        }
        Some(0.5 * (lo + hi))
    }

    /// The swing that the friction forces at drift `c` give the centre of mass: their integral
    /// over the period, less its mean.
    fn swing_at(&mut self, c: f64) {
        let [p, q] = &self.offsets;
        let mut next = [0.0; GUESS_SAMPLES];
        for k in 1..GUESS_SAMPLES {
            let force =
                friction(c + p[k - 1], self.limit[k - 1]) + friction(c + q[k - 1], self.aux_limit);
            next[k] = next[k - 1] + force * self.dt_per_mass;
        }
        let mean = next.iter().sum::<f64>() / GUESS_SAMPLES as f64;
        for k in 0..GUESS_SAMPLES {
            for (offset, share) in self.offsets.iter_mut().zip(&self.shares) {
                offset[k] = share[k] + (next[k] - mean);
            }
        }
        self.swing = next[0] - mean;
    }
}

/// Kinetic friction of limit `limit` on a contact sliding at `velocity`.
fn friction(velocity: f64, limit: f64) -> f64 {
    limit.copysign(-velocity)
}

/// Gain and phase lag of `m q̈ + b q̇ + k q = sin ωt`: `q = gain·sin(ωt − lag)`.
pub fn harmonic_response(mass: f64, damping: f64, stiffness: f64, omega: f64) -> (f64, f64) {
    let re = stiffness - mass * omega * omega;
    let im = damping * omega;
    (1.0 / re.hypot(im), im.atan2(re))
}

/// The least normal force of the periodic steady state, in closed form (model.md).
pub fn steady_min_normal_force(design: &Design) -> f64 {
    let (weight, lift, _) = normal_force_swing(design);
    weight - lift
}

/// The normal force on M in the periodic vertical motion, `N = weight − lift·sin(ωt − lag)`
/// (the weight of M and mv, less mv's inertia force): `(weight, lift, lag)`.
fn normal_force_swing(design: &Design) -> (f64, f64, f64) {
    let r = &design.robot;
    let w = design.drive.omega();
    let (gain, lag) = harmonic_response(r.vertical_mass, r.damping, r.stiffness, w);
    let weight = (r.main_mass + r.vertical_mass) * r.gravity;
    let lift = r.vertical_mass * w * w * r.voltage_coefficient * design.drive.vertical() * gain;
    (weight, lift, lag)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The drift puts the steady guess about four times nearer the steady state than the
    /// friction-free motion (the centre of mass at rest) on 100 box designs, in the drive's own
    /// velocity scale, and nearer for most of them.
    #[test]
    fn the_drift_starts_settling_nearer_the_steady_state() {
        let (mut nearer, mut with_drift, mut without) = (0, 0.0, 0.0);
        let designs = crate::fixtures::paper_box(100, 9);
        for design in &designs {
            let r = &design.robot;
            let integ = Integrator::new(design, Start::SteadyGuess);
            let guess = integ.system().to_si(integ.state());
            let (_, steady) = crate::metrics::evaluate_keeping_state(design, Start::SteadyGuess)
                .expect("box designs settle");
            let scale = r.voltage_coefficient * design.drive.horizontal() / r.stiffness
                * design.drive.omega();
            let inertia = integ.system().main_inertia;
            let centre = (inertia * guess[idx::XD] + r.horizontal_mass * guess[idx::UD])
                / (inertia + r.horizontal_mass);
            let off = |shift: f64| {
                (guess[idx::XD] - shift - steady[idx::XD])
                    .hypot(guess[idx::UD] - shift - steady[idx::UD])
                    / scale
            };
            let (a, b) = (off(0.0), off(centre));
            nearer += usize::from(a < b);
            (with_drift, without) = (with_drift + a, without + b);
        }
        assert!(with_drift < without / 3.0, "{with_drift} against {without}");
        assert!(nearer >= 80, "nearer for {nearer} of 100");
    }

    #[test]
    fn hermite_max_finds_inner_bump() {
        // p(s) = -0.1 + s(1-s): ends negative, inner maximum 0.15 at s = 0.5.
        let m = hermite_max(-0.1, 1.0, -0.1, -1.0);
        assert!((m - 0.15).abs() < 1e-12, "{m}");
        assert!(hermite_max(-1.0, -1.0, -1.0, 1.0) < 0.0);
    }

    /// The end of one period from `z0`, with the tangent carried.
    fn period_with_tangent(design: &Design, z0: State) -> (State, Tangent) {
        let mut integ = Integrator::new(design, Start::SteadyGuess);
        integ.restart_from(z0);
        integ.start_tangent();
        integ.advance_periods(1, None).unwrap();
        (*integ.state(), integ.take_tangent().unwrap())
    }

    /// Collects every segment an observed run hands out.
    #[derive(Default)]
    struct Segments(Vec<Segment>);
    impl Observer for Segments {
        fn segment(&mut self, _: &System, segment: &Segment) {
            self.0.push(*segment);
        }
    }

    /// The grid's steps on AVX2 (where the processor has it; otherwise both runs are portable)
    /// give the portable steps' numbers to the bit: states, tangents, event counts and every
    /// observed segment, over periods with sticking, lift-off and many events.
    #[test]
    fn wide_registers_change_no_bit() {
        use crate::fixtures::{heavy, long_stick, near_lift_off, paper_box};
        let mut designs = vec![Design::table4(), heavy()];
        designs.extend(paper_box(12, 3));
        designs.extend(long_stick(4, 5));
        designs.extend(near_lift_off(4, 7));
        for design in &designs {
            let run = |wide: bool| {
                let mut integ = Integrator::new(design, Start::SteadyGuess);
                integ.wide &= wide;
                let steps = 3 * integ.steps_per_period();
                let mut seen = Segments::default();
                integ.start_tangent();
                for observed in [false, true] {
                    let mut observer: Option<&mut dyn Observer> = observed.then_some(&mut seen);
                    integ.advance_grid(steps, &mut observer).unwrap();
                }
                let columns = integ.take_tangent().unwrap().columns;
                let bits = |z: &State| z.map(f64::to_bits);
                let segments: Vec<_> = seen
                    .0
                    .iter()
                    .map(|s| (bits(&s.mid), bits(&s.end)))
                    .collect();
                (
                    bits(integ.state()),
                    columns.map(|c| c.map(f64::to_bits)),
                    integ.events,
                    segments,
                )
            };
            assert_eq!(run(false), run(true), "{design:?}");
        }
    }

    #[test]
    fn tangent_matches_finite_differences_across_events() {
        use crate::fixtures::{long_stick, paper_box};
        let mut designs = vec![Design::table4(), crate::fixtures::heavy()];
        designs.extend(paper_box(12, 5));
        designs.extend(long_stick(6, 5));
        let mut compared = 0;
        for design in &designs {
            // From a state a few periods in, with the events of the steady motion.
            let mut integ = Integrator::new(design, Start::SteadyGuess);
            integ.advance_periods(6, None).unwrap();
            let z0 = *integ.state();
            let (_, tangent) = period_with_tangent(design, z0);
            let mode = integ.mode();
            for (c, &i) in [idx::XD, idx::U, idx::UD].iter().enumerate() {
                let stuck = (i == idx::XD && mode.main == Contact::Stuck)
                    || (i == idx::UD && mode.aux == Contact::Stuck);
                if stuck {
                    assert!(tangent.columns[c].iter().all(|v| *v == 0.0));
                    continue;
                }
                let eps = 1e-6 * (z0[idx::XD].abs() + z0[idx::UD].abs() + z0[idx::U].abs());
                let shifted = |sign: f64| {
                    let mut z = z0;
                    z[i] += sign * eps;
                    period_with_tangent(design, z).0
                };
                let (plus, minus) = (shifted(1.0), shifted(-1.0));
                let scale = (0..4)
                    .map(|r| tangent.columns[c][r].abs())
                    .fold(1.0, f64::max);
                for r in 0..4 {
                    let fd = (plus[r] - minus[r]) / (2.0 * eps);
                    let err = (fd - tangent.columns[c][r]).abs() / scale;
                    assert!(
                        err < 1e-4,
                        "{design:?}: d z[{r}]/d z[{i}]: {fd} vs {}",
                        tangent.columns[c][r]
                    );
                }
                compared += 1;
            }
        }
        assert!(compared > 40, "{compared}");
    }

    #[test]
    fn taylor_series_matches_matrix_exponential() {
        let design = Design::table4();
        let mut integ = Integrator::new(&design, Start::SteadyGuess);
        let z0 = *integ.state();
        let h = integ.h;
        let terms = integ.taylor_terms(h);
        let mode = integ.mode();
        let (md, steps) = integ.stepping(mode);
        let exact = steps.full.apply(&z0);
        let series = TaylorSeries::new(&md.a, &z0, terms, Vec::new()).at(h);
        let err = (exact - series).norm() / exact.norm();
        assert!(err < 1e-13, "relative difference {err}");
    }

    #[test]
    fn series_propagator_matches_pade_exponential_in_every_mode() {
        use crate::fixtures::{heavy, paper_box};
        let mut designs = vec![Design::table4(), heavy()];
        designs.extend(paper_box(30, 3));
        let contacts = [Contact::Stuck, Contact::Forward, Contact::Backward];
        for design in &designs {
            let integ = Integrator::new(design, Start::SteadyGuess);
            let span = 0.5 * integ.h;
            for main in contacts.iter().chain([&Contact::Lifted]) {
                for aux in contacts {
                    let a = integ.system.matrix(Mode { main: *main, aux });
                    let pade = (a * span).exp();
                    let sparse = SparseSystem::new(&a);
                    let series = sparse
                        .propagator(span, integ.taylor_terms(span), None)
                        .dense();
                    for j in 0..system::DIM {
                        let (p, s) = (pade.column(j), series.column(j));
                        let err = (p - s).norm() / p.norm();
                        assert!(err < 1e-13, "{main:?}/{aux:?} column {j}: {err:e}");
                    }
                }
            }
        }
    }

    /// The structured forms give nalgebra's dense products, in every mode of the box designs,
    /// on states with every entry nonzero: the transitions, their squarings (with and without
    /// another mode's shared blocks) and the watch to the bit, the rates (summed in another
    /// order) to rounding.
    #[test]
    fn structured_products_are_the_dense_ones() {
        use crate::fixtures::{heavy, paper_box};
        let mut designs = vec![Design::table4(), heavy()];
        designs.extend(paper_box(20, 5));
        let contacts = [Contact::Stuck, Contact::Forward, Contact::Backward];
        for design in &designs {
            let integ = Integrator::new(design, Start::SteadyGuess);
            // Any state, its constant entry 1 as in every state ([`Transition::apply`]).
            let mut z = State::from_fn(|i, _| (i as f64 + 0.5).sin() * 10f64.powi(i as i32 - 4));
            z[idx::ONE] = 1.0;
            let span = 0.5 * integ.h;
            for main in contacts.iter().chain([&Contact::Lifted]) {
                for aux in contacts {
                    let mode = Mode { main: *main, aux };
                    let a = integ.system.matrix(mode);
                    let sparse = SparseSystem::new(&a);
                    // The rates: the dense product's to rounding (summed in another order; the
                    // kinematic rows read their velocity, their scaled unit entries being 1 to
                    // rounding). The bound is a few roundings of the products' magnitudes.
                    let rates = a * z;
                    let size = a.abs() * z.abs();
                    for scale in [1.0, 0.3] {
                        let error = sparse.apply_scaled(&z, scale) - rates * scale;
                        for (e, s) in error.iter().zip(size.iter()) {
                            assert!(e.abs() <= 8.0 * f64::EPSILON * s * scale, "{mode:?}");
                        }
                    }
                    let events = integ.system.events(mode, &a);
                    let mut dense = nalgebra::SMatrix::<f64, { 2 * MAX_EVENTS }, 9>::zeros();
                    for (j, e) in events.iter().enumerate() {
                        dense.set_row(j, &e.w.transpose());
                        dense.set_row(MAX_EVENTS + j, &e.wa.transpose());
                    }
                    let values = Watch::new(&events).values(&z);
                    assert_eq!(values.as_slice(), (dense * z).as_slice(), "{mode:?}");
                    let terms = integ.taylor_terms(span);
                    let half = sparse.propagator(span, terms, None);
                    let full = half.then(&half, None);
                    assert_eq!(full.dense(), half.dense() * half.dense(), "{mode:?}");
                    // Another mode's vertical and drive blocks are this one's, to the bit.
                    let other_mode = Mode {
                        main: if mode.main == Contact::Stuck {
                            Contact::Forward
                        } else {
                            Contact::Stuck
                        },
                        aux: Contact::Backward,
                    };
                    let other = SparseSystem::new(&integ.system.matrix(other_mode));
                    let other_half = other.propagator(span, terms, None);
                    let with_shared = sparse.propagator(span, terms, Some(&other_half));
                    assert_eq!(with_shared.dense(), half.dense(), "{mode:?}");
                    let other_full = other_half.then(&other_half, None);
                    let full_shared = half.then(&half, Some(&other_full));
                    assert_eq!(full_shared.dense(), full.dense(), "{mode:?}");
                    let other_double = other_full.then(&other_full, None);
                    let double_shared = full.then(&full, Some(&other_double));
                    assert_eq!(
                        double_shared.dense(),
                        full.then(&full, None).dense(),
                        "{mode:?}"
                    );
                    for t in [half, full, full.then(&full, None)] {
                        let m = t.dense();
                        assert!(Transition::structured(&m), "{mode:?}: {m}");
                        assert_eq!(Transition::new(m).apply(&z), m * z, "{mode:?}");
                        assert_eq!(t.apply(&z), m * z, "{mode:?}");
                    }
                }
            }
        }
    }
}
