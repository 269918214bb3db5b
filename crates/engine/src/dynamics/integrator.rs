//! The run: its state on a fixed grid of whole fractions of the drive period, its friction mode,
//! and its work and event counts. It owns the stepping loops (each grid step exact on the mode's
//! transition, redone on the Taylor series where an event may fire), the switch of mode at an
//! event, and what a run hands out (segments to an [`Observer`]) or stops with ([`SimError`]).
//! The arithmetic lives in the sibling modules, so that this file reads as the order of
//! operations of a run.

use super::events::{ModeData, Watch, WatchValues, MAX_EVENTS};
use super::propagator::{SparseSystem, Transition};
use super::series::{TaylorSeries, EXACT, MAX_TAYLOR_TERMS, RECIPROCALS};
use super::steady::{initial_state, Start};
use super::system::{Event, Mode, State, System, DIM};
use super::tangent::Tangent;
use crate::model::Design;

/// A piece of trajectory within one mode, handed to an observer: start, midpoint and end.
#[derive(Clone, Copy, Debug)]
pub struct Segment<const D: usize = DIM> {
    /// The mode throughout.
    pub mode: Mode,
    /// Duration (s).
    pub duration: f64,
    /// State at the start (scaled).
    pub start: State<D>,
    /// State at the midpoint (scaled).
    pub mid: State<D>,
    /// State at the end (scaled).
    pub end: State<D>,
    /// Rates `ż` at the start and at the end, in the segment's mode (scaled).
    pub rates: [State<D>; 2],
}

/// Something that watches the trajectory segment by segment (metrics, traces).
pub trait Observer<const D: usize = DIM> {
    /// Called for every segment in time order.
    fn segment(&mut self, system: &System<D>, segment: &Segment<D>);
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

/// A mode's exact steps on the grid: half a step and a whole one. Built only for a mode a grid
/// step (or its second half) starts in: a mode entered and left within a step (a brief stick,
/// the modes of a first period's transient) needs only its series.
pub(super) struct Steps<const D: usize = DIM> {
    pub(super) half: Transition<D>,
    pub(super) full: Transition<D>,
}

impl<const D: usize> Steps<D> {
    /// A grid step from `z0`: its midpoint and end, in two halves, when observed (the observer
    /// needs the midpoint); else its end, in one whole step.
    #[inline(always)]
    fn ends(&self, z0: &State<D>, observing: bool) -> (Option<State<D>>, State<D>) {
        if observing {
            let mid = self.half.apply(z0);
            (Some(mid), self.half.apply(&mid))
        } else {
            (None, self.full.apply(z0))
        }
    }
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

/// Largest product of a step and the fastest rate of the system, so that the Taylor series of a
/// step converges within [`MAX_TAYLOR_TERMS`] terms without cancellation.
const MAX_SERIES_SPAN: f64 = 3.0;

/// An upper bound of the system's eigenvalues' magnitudes in scaled time: for each oscillator
/// (the reduced horizontal mass and mv on a stack k, b), `c + √(c² + k/m)` with `c = b/2m` bounds
/// both an underdamped pair (√(k/m)) and an overdamped one's fast root.
fn fastest_rate<const D: usize>(system: &System<D>, design: &Design) -> f64 {
    let r = &design.robot;
    let rate = |m: f64| {
        let c = r.damping / (2.0 * m);
        c + (c * c + r.stiffness / m).sqrt()
    };
    let inertia = system.main_inertia;
    let reduced = inertia * r.horizontal_mass / (inertia + r.horizontal_mass);
    let natural = (rate(reduced).max(rate(r.vertical_mass)) / system.omega_horizontal).max(1.0);
    // A Fourier drive's highest harmonic turns at n·ω (the sine's ω is left out, as it was).
    match system.drive.fastest_harmonic() {
        n if n > 1 => natural.max(n as f64 * system.omega * system.time_unit),
        _ => natural,
    }
}

/// Where the next corner of a piecewise-linear drive falls: its index among the drive's
/// corners, the drive period it falls in, and its grid step and offset within that step
/// (`step` is `u64::MAX` for a drive without corners, which never reaches it).
#[derive(Clone, Copy, Debug)]
struct NextCorner {
    index: usize,
    period: u64,
    step: u64,
    offset: f64,
}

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

/// The integrator: state, mode and the per-mode transition matrices.
pub struct Integrator<const D: usize = DIM> {
    system: System<D>,
    modes: Vec<Option<ModeData<D>>>,
    /// The grid steps of each mode, built on the first step taken in it.
    steps: Vec<Option<Steps<D>>>,
    /// The half and whole step of the first mode built: their vertical and drive
    /// blocks are every mode's (the vertical motion and the drive do not see friction).
    shared: Option<[Transition<D>; 2]>,
    /// Scaled step.
    pub(super) h: f64,
    steps_per_period: u64,
    /// The fastest natural rate in scaled time, which bounds the Taylor terms.
    fastest_rate: f64,
    /// Storage of the Taylor series of the step being resolved.
    series_buffer: Vec<State<D>>,
    z: State<D>,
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
    /// The drive's next corner (scheduled events at known times).
    corner: NextCorner,
}

impl Integrator<DIM> {
    /// [`Integrator::sized`] in the sine's 9-entry state: a run of a design whose drive is
    /// the paper's sine (the tests' and benchmarks' designs; [`crate::metrics`] picks the
    /// size of any other drive).
    pub fn new(design: &Design, start: Start) -> Self {
        debug_assert_eq!(super::drive::dimension(design), DIM);
        Self::sized(design, start)
    }
}

impl<const D: usize> Integrator<D> {
    /// Prepares a run of `design` with `steps_per_cycle` steps per cycle of the fastest
    /// horizontal mode, in a state of `D` entries, at least [`super::drive::dimension`]'s.
    pub fn sized(design: &Design, start: Start) -> Self {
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
            corner: NextCorner {
                index: 0,
                period: 0,
                step: u64::MAX,
                offset: 0.0,
            },
        }
        .with_corners()
    }

    /// The run with its first corner scheduled, if the drive has corners.
    fn with_corners(mut self) -> Self {
        self.place_corner();
        self
    }

    /// Puts the next corner on the present grid: its step and its offset within the step (a
    /// corner within rounding of a step's end counts as the next step's start, so that no
    /// step closes past it).
    fn place_corner(&mut self) {
        let Some(c) = self.system.drive.corners.get(self.corner.index) else {
            return;
        };
        let within = (c.time / self.h).floor();
        let mut offset = c.time - within * self.h;
        let mut step = within as u64;
        if offset >= self.h * (1.0 - 1e-9) {
            (step, offset) = (step + 1, 0.0);
        }
        self.corner.step = self.corner.period * self.steps_per_period + step;
        self.corner.offset = offset.max(0.0);
    }

    /// The scaled time from now to the next corner, if it falls in the present step within
    /// `span` (zero for one due now or overdue).
    #[inline(always)]
    fn corner_within(&self, span: f64) -> Option<f64> {
        if self.step < self.corner.step {
            return None;
        }
        let to = if self.step > self.corner.step {
            0.0
        } else {
            self.corner.offset - self.offset
        };
        (to < span).then_some(to.max(0.0))
    }

    /// Passes the next corner: the ramp takes the corner's value and the next segment's slope.
    fn take_corner(&mut self) {
        let corners = &self.system.drive.corners;
        let c = corners[self.corner.index];
        self.z[c.slot] = c.value;
        self.z[c.slot + 1] = c.slope;
        self.corner.index += 1;
        if self.corner.index == corners.len() {
            self.corner.index = 0;
            self.corner.period += 1;
        }
        self.place_corner();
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
        self.place_corner();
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
    pub fn system(&self) -> &System<D> {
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
    pub fn state(&self) -> &State<D> {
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
    pub fn restart_from(&mut self, z: State<D>) {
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
    fn carry(tangent: &mut Option<Tangent>, t: &Transition<D>) {
        if let Some(d) = tangent.as_mut() {
            d.step(t);
        }
    }

    /// Taylor terms that make the series exact to rounding over `span` (scaled).
    pub(super) fn taylor_terms(&self, span: f64) -> usize {
        self.taylor_terms_within(span, EXACT)
    }

    /// Sets the relative truncation of the event steps' series (`None`: rounding, the
    /// default), between rounding and `LOOSEST_EVENT_ACCURACY`. Settling's periods ask for a
    /// share of its tolerance ([`crate::settle`]); the grid's steps stay exact.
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
    fn mode_data(&mut self, mode: Mode) -> &ModeData<D> {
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
    pub(super) fn stepping(&mut self, mode: Mode) -> (&ModeData<D>, &Steps<D>) {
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
        mut observer: Option<&mut dyn Observer<D>>,
    ) -> Result<(), SimError> {
        self.advance_grid_and_corners(count, &mut observer)
    }

    /// Whole steps of the grid, a step with a corner of the drive taken in pieces on the
    /// series and the steps between corners on the grid. (Kept out of the grid's loop: a
    /// look for corners there cost the sine's steps an eighth more instructions.)
    fn advance_grid_and_corners(
        &mut self,
        count: u64,
        observer: &mut Option<&mut dyn Observer<D>>,
    ) -> Result<(), SimError> {
        if !self.system.drive.has_corners() {
            return self.advance_grid(count, observer);
        }
        if self.offset > 0.0 {
            let rest = self.h - self.offset;
            self.advance_within_step(rest, observer)?;
        }
        let mut left = count;
        while left > 0 {
            let before_corner = self.corner.step.saturating_sub(self.step);
            let steps = left.min(before_corner);
            if steps == 0 {
                self.advance_within_step(self.h, observer)?;
                left -= 1;
            } else {
                self.advance_grid(steps, observer)?;
                left -= steps;
            }
        }
        self.check()
    }

    /// Whole steps of the grid, on AVX2 where the processor has it: the same operations in
    /// the same order on wider registers (no fused multiply–add), so the same numbers to the
    /// bit (tested), in fewer instructions.
    fn advance_grid(
        &mut self,
        count: u64,
        observer: &mut Option<&mut dyn Observer<D>>,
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
        observer: &mut Option<&mut dyn Observer<D>>,
    ) -> Result<(), SimError> {
        self.advance_grid_portable(count, observer)
    }

    /// The loop itself; inlined into both callers, so that it is compiled once for the
    /// baseline processor and once for AVX2.
    #[inline(always)]
    fn advance_grid_portable(
        &mut self,
        count: u64,
        observer: &mut Option<&mut dyn Observer<D>>,
    ) -> Result<(), SimError> {
        if self.offset > 0.0 {
            let rest = self.h - self.offset;
            self.advance_within_step(rest, observer)?;
        }
        self.check()?;
        let mut start_values: Option<WatchValues> = None;
        // The rate at the last step's end, in its mode: the next step's start rate.
        let mut start_rate: Option<State<D>> = None;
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
            let (mid, end) = steps.ends(&z0, observing);
            let (v0, middle, v1) = md.step_values(start_values, &z0, mid.as_ref(), &end);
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
                start_rate = self.finish_quiet_step(observer, mode, [z0, end], mid, start_rate);
                z = end;
                start_values = Some(v1);
            }
        }
        self.check()
    }

    /// Ends a grid step without events in `mode` from `z0` to `end` (its midpoint `mid` when
    /// observed): hands it to the observer, carries the tangent, and counts the step. Returns
    /// the next step's start rate: the rate at this one's end when observed, else `start_rate`.
    #[inline(always)]
    fn finish_quiet_step(
        &mut self,
        observer: &mut Option<&mut dyn Observer<D>>,
        mode: Mode,
        [z0, end]: [State<D>; 2],
        mid: Option<State<D>>,
        start_rate: Option<State<D>>,
    ) -> Option<State<D>> {
        let observing = observer.is_some();
        let next_rate = match observer.as_deref_mut() {
            Some(obs) => {
                let mid = mid.expect("computed when observing");
                Some(self.observe_step(obs, mode, [z0, mid, end], start_rate))
            }
            None => start_rate,
        };
        self.carry_step(mode, observing);
        self.z = end;
        self.step += 1;
        self.work += 1;
        next_rate
    }

    /// Hands the observer a grid step without events in `mode` (start, midpoint, end) and
    /// returns the rate at its end, the next step's start rate (`start_rate`, when known).
    #[inline(always)]
    fn observe_step(
        &self,
        obs: &mut dyn Observer<D>,
        mode: Mode,
        [start, mid, end]: [State<D>; 3],
        start_rate: Option<State<D>>,
    ) -> State<D> {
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
                self.close_step_on_grid();
            }
        }
        Ok(())
    }

    /// Advances whole drive periods.
    pub fn advance_periods(
        &mut self,
        periods: u64,
        observer: Option<&mut dyn Observer<D>>,
    ) -> Result<(), SimError> {
        self.advance_steps(periods.saturating_mul(self.steps_per_period), observer)
    }

    /// Advances to simulated time `t` (s), which may fall between grid points.
    pub fn advance_to(
        &mut self,
        t: f64,
        mut observer: Option<&mut dyn Observer<D>>,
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
                self.advance_grid_and_corners(whole, &mut observer)?;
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
        observer: &mut Option<&mut dyn Observer<D>>,
    ) -> Result<(), SimError> {
        let mut remaining = duration;
        let mut fired = 0;
        while remaining > 0.0 {
            let piece = match self.corner_within(remaining) {
                Some(to) if to <= 1e-12 * self.h => {
                    self.take_corner();
                    continue;
                }
                Some(to) => to,
                None => remaining,
            };
            let (mode, z0) = (self.mode, self.z);
            let terms = self.taylor_terms_within(piece, self.event_accuracy);
            self.mode_data(mode);
            let buffer = std::mem::take(&mut self.series_buffer);
            let md = &self.modes[mode.index()].as_ref().expect("filled above");
            let series = TaylorSeries::new(&md.a, &z0, terms, buffer);
            let full_end = series.at(piece);
            let first = md.first_event(&series, &z0, &full_end, piece);
            let span = first.map_or(piece, |(t, _)| t);
            let end = if first.is_some() {
                series.at(span)
            } else {
                full_end
            };
            if let Some(obs) = observer.as_deref_mut() {
                self.observe_series(obs, mode, &series, [z0, end], span);
            }
            self.series_buffer = series.buffer;
            let before = self.flow_tangent(mode, span, &end, first.is_some());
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
        self.close_step_on_grid();
        Ok(())
    }

    /// Hands the observer the piece of `series` (in `mode`) over `span`, from `start` to `end`.
    fn observe_series(
        &self,
        obs: &mut dyn Observer<D>,
        mode: Mode,
        series: &TaylorSeries<D>,
        [start, end]: [State<D>; 2],
        span: f64,
    ) {
        let a = &self.modes[mode.index()].as_ref().expect("built").a;
        let seg = Segment {
            mode,
            duration: span * self.system.time_unit,
            start,
            mid: series.at(0.5 * span),
            end,
            rates: [a.apply(&start), a.apply(&end)],
        };
        obs.segment(&self.system, &seg);
    }

    /// Carries the tangent, if any, over `span` of `mode` (the span to the event, which may be
    /// shorter than the series was built for), and returns its rate at `end` when an event is
    /// crossed there (`at_event`), for [`Tangent::cross`].
    fn flow_tangent(
        &mut self,
        mode: Mode,
        span: f64,
        end: &State<D>,
        at_event: bool,
    ) -> Option<State<D>> {
        self.tangent.as_ref()?;
        let flow_terms = self.taylor_terms_within(span, TANGENT_ACCURACY);
        let a = &self.modes[mode.index()].as_ref().expect("built").a;
        let d = self.tangent.as_mut().expect("checked");
        d.flow(a, span, flow_terms);
        at_event.then(|| a.apply(end))
    }

    /// Counts the step once the time within it reaches the next grid point (to rounding).
    #[inline(always)]
    fn close_step_on_grid(&mut self) {
        if self.offset >= self.h * (1.0 - 1e-12) {
            self.step += 1;
            self.work += 1;
            self.offset = 0.0;
        }
    }
    /// Switches from mode `from` at `event`, the state `end` (before the switch) and, when the
    /// tangent is carried, its rate there: the new mode, the tangent across the event, the
    /// count and the signature of events.
    fn enter(
        &mut self,
        from: Mode,
        event: &Event<D>,
        end: &State<D>,
        rate_before: Option<State<D>>,
    ) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
