//! Finding friction events within a step: the event functionals of a mode stacked in one
//! [`Watch`], the cheap test of whether any may fire in a grid step (its ends, its midpoint and
//! the Hermite cubic through the ends), and the first event on a step's Taylor series. Kept apart
//! from the integrator because the test runs on every grid step and is tuned for it (fixed
//! lengths that the compiler unrolls and vectorises).

use super::propagator::SparseSystem;
use super::series::TaylorSeries;
use super::system::{Event, State, DIM};

/// Most event functionals of one mode (both contacts stuck: two each, and lift-off).
pub(super) const MAX_EVENTS: usize = 5;

/// Rows of [`ModeData::watch`]: the functionals, then their time derivatives, each block
/// [`MAX_EVENTS`] rows long and padded with zeros (a zero row never fires, so the step's quiet
/// test runs over a fixed length, unrolled, and all rows are summed at once in wide registers).
#[derive(Clone, Copy, Debug)]
pub(super) struct Watch<const D: usize = DIM> {
    /// Column by column.
    columns: [WatchValues; D],
}

pub(super) type WatchValues = [f64; 2 * MAX_EVENTS];

impl<const D: usize> Watch<D> {
    pub(super) fn new(events: &[Event<D>]) -> Self {
        let mut columns = [[0.0; 2 * MAX_EVENTS]; D];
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
    pub(super) fn values(&self, z: &State<D>) -> WatchValues {
        let z = &z.data.0[0];
        let mut out = self.columns[0].map(|c| c * z[0]);
        for j in 1..D {
            for (o, c) in out.iter_mut().zip(&self.columns[j]) {
                *o += c * z[j];
            }
        }
        out
    }
}

/// A mode's system and its event functionals, built on the mode's first visit.
pub(super) struct ModeData<const D: usize = DIM> {
    pub(super) a: SparseSystem<D>,
    pub(super) events: Vec<Event<D>>,
    /// Event functionals stacked: row `j` is event `j`'s `w`, row `MAX_EVENTS + j` its `w·A`.
    pub(super) watch: Watch<D>,
}

impl<const D: usize> ModeData<D> {
    /// The watch's values at a grid step's start (`known` when the last step left them), at its
    /// midpoint (when there is one) and at its end. Matches, not closures: a closure is compiled
    /// apart, without the AVX2 of the loop this is inlined into.
    #[inline(always)]
    pub(super) fn step_values(
        &self,
        known: Option<WatchValues>,
        z0: &State<D>,
        mid: Option<&State<D>>,
        end: &State<D>,
    ) -> (WatchValues, Option<WatchValues>, WatchValues) {
        let v0 = match known {
            Some(v) => v,
            None => self.watch.values(z0),
        };
        let v1 = self.watch.values(end);
        #[allow(clippy::manual_map)] // a closure would be compiled without AVX2
        let middle = match mid {
            Some(m) => Some(self.watch.values(m)),
            None => None,
        };
        (v0, middle, v1)
    }

    /// Whether some event may fire in a step from `z0` to `z1` (values `v0`, `v1` of `watch`):
    /// at the end, at the midpoint (values `mid`, when there is one), or on the Hermite cubic
    /// through both ends, which catches a crossing and return within the step.
    #[inline(always)]
    pub(super) fn may_fire(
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
    pub(super) fn first_event(
        &self,
        series: &TaylorSeries<D>,
        z0: &State<D>,
        z1: &State<D>,
        span: f64,
    ) -> Option<(f64, Event<D>)> {
        let (v0, v1) = (self.watch.values(z0), self.watch.values(z1));
        let mut first: Option<(f64, Event<D>)> = None;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_max_finds_inner_bump() {
        // p(s) = -0.1 + s(1-s): ends negative, inner maximum 0.15 at s = 0.5.
        let m = hermite_max(-0.1, 1.0, -0.1, -1.0);
        assert!((m - 0.15).abs() < 1e-12, "{m}");
        assert!(hermite_max(-1.0, -1.0, -1.0, 1.0) < 0.0);
    }
}
