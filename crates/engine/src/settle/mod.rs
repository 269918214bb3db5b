//! Settling: periods run until the motion is periodic, so that a window measures the steady
//! state and not the transient. It owns the method ([`Settle`]), the stopping rules and the
//! state they keep across periods (`Settler`), and the steps that shorten it: Newton's on the
//! once-per-period map ([`newton`]) and Anderson's extrapolation ([`anderson`]). Apart from the
//! figures of merit ([`crate::metrics`]) because it decides when to measure, not what: the
//! window only confirms a speculative stop.
//!
//! - `fingerprint`: the once-per-period state settling compares, in the drive's own scales;
//! - `transient`: the plain rule's estimate of the transient left after a period's change.

pub mod anderson;
mod fingerprint;
pub mod newton;
mod transient;

use crate::dynamics::{system::idx, Integrator, SimError, State};
use crate::model::Design;
use anderson::Anderson;
use fingerprint::{distance, step_scale, Fingerprint};
use nalgebra::{Matrix3, Vector3};
use newton::Newton;
use transient::Transient;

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

/// How settling reaches the steady state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Settle {
    /// Period after period from the start (the method before issue 13; kept as the baseline).
    Plain,
    /// Plain periods with Anderson extrapolation of the once-per-period state wherever the
    /// event sequence repeats ([`anderson`]).
    Anderson,
    /// Periods with Newton steps on the once-per-period map, its Jacobian carried exactly
    /// through the period ([`newton`]); plain periods where a step is not
    /// trusted.
    Newton,
}

/// Runs whole periods until the once-per-period state (velocities, stack deflections and the
/// step per period) repeats to within `settle_tolerance`, relative to the drive's own deflection
/// and velocity scales, after one period or (a period-doubled orbit) after two.
pub fn settle<const D: usize>(
    integ: &mut Integrator<D>,
    design: &Design,
) -> Result<Settling, SimError> {
    settle_by(integ, design, Settle::Newton)
}

/// [`settle`] by a chosen method. Every method stops on a period whose change, and the transient
/// estimated to be left after it, is below `settle_tolerance`; after an extrapolated jump the
/// next period is compared with the state jumped to, and the transient left is estimated with the
/// slowest contraction rate known. Newton's method also stops on a period whose linearised
/// distance to the steady state ([`newton::Step::left`]) is below it. (Its speculative stop,
/// which needs the window to confirm it, is [`crate::metrics::evaluate`]'s alone.)
pub fn settle_by<const D: usize>(
    integ: &mut Integrator<D>,
    design: &Design,
    method: Settle,
) -> Result<Settling, SimError> {
    let mut settler = Settler::new(integ, design, method);
    settler.speculate = false;
    settler.run(integ)
}

/// Settling's state across periods, so that a window measured on a speculation (see
/// [`Settler::run`]) that turns out unsteady can go on settling where it stopped.
pub(crate) struct Settler<const D: usize = 9> {
    scales: Fingerprint,
    tolerance: f64,
    min: u64,
    max: u64,
    /// `history[0]` is one period back, `history[1]` two.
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
    before_jump: Option<State<D>>,
}

impl<const D: usize> Settler<D> {
    pub(crate) fn new(integ: &mut Integrator<D>, design: &Design, method: Settle) -> Self {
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

    /// Lets a speculation end settling only where `allowed` (the window is one period long,
    /// so that it can confirm one): `false` turns speculation off, `true` leaves it as it is.
    pub(crate) fn speculate_only_if(&mut self, allowed: bool) {
        self.speculate &= allowed;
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
    pub(crate) fn run_speculating(
        &mut self,
        integ: &mut Integrator<D>,
    ) -> Result<(Settling, bool), SimError> {
        while self.periods < self.max {
            if let Some(done) = self.period(integ)? {
                return Ok(done);
            }
        }
        Ok((self.settling(false, 1), false))
    }

    /// One period, its tests, and the jump to start the next from: the settling and whether
    /// it is a speculation, once settled.
    fn period(&mut self, integ: &mut Integrator<D>) -> Result<Option<(Settling, bool)>, SimError> {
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
        integ: &mut Integrator<D>,
        start: &State<D>,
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

    fn run(&mut self, integ: &mut Integrator<D>) -> Result<Settling, SimError> {
        self.run_speculating(integ).map(|(s, _)| s)
    }

    /// After a period that started on a Newton step and failed to reduce the residual, the state
    /// the step was taken from: settling goes back there, forgets the failed period, and goes
    /// on without Newton (Anderson's extrapolation starts afresh).
    fn undo_rejected(&mut self, integ: &mut Integrator<D>) -> Option<State<D>> {
        let before = self.before_jump.take();
        if !self.newton.as_ref().is_some_and(|n| n.rejected) {
            return None;
        }
        let mut undo = before?;
        // Time and the drive go on; the state is the one the step replaced.
        let now = integ.state();
        for i in idx::DRIVE..D {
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
        start: &State<D>,
        integ: &mut Integrator<D>,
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
    pub(crate) fn confirms(&mut self, start: &State<D>, integ: &mut Integrator<D>) -> bool {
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
    fn forget(&mut self, integ: &mut Integrator<D>) {
        self.history = [None, None];
        self.transients = [Transient::default(); 2];
        self.jumped = false;
        if let Some(n) = self.newton.as_mut() {
            n.forget_step();
        }
        integ.take_event_signature();
    }
}
