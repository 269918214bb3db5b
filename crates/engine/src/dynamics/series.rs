//! The Taylor series of the exact solution within one mode, `z(τ) = Σ Aᵏ z₀ τᵏ / k!`: the step
//! with an event is resolved on it, and its root gives the event time to rounding. Also the
//! constants that bound its terms, shared with the propagators and the tangent, which are built
//! on the same series.

use super::propagator::SparseSystem;
use super::system::{State, DIM};

/// Samples per segment when searching an event functional for its first root.
const ROOT_SAMPLES: usize = 8;

/// The relative truncation of a series exact to rounding.
pub(super) const EXACT: f64 = 1e-16;

/// Most terms of the Taylor series of a step.
pub(super) const MAX_TAYLOR_TERMS: usize = 40;

/// `1/k` for the series' terms (entry 0 unused): a product where a division would cost more.
pub(super) const RECIPROCALS: [f64; MAX_TAYLOR_TERMS + 1] = {
    let mut table = [0.0; MAX_TAYLOR_TERMS + 1];
    let mut k = 1;
    while k <= MAX_TAYLOR_TERMS {
        table[k] = 1.0 / k as f64;
        k += 1;
    }
    table
};

/// The Taylor series `z(τ) = Σ Aᵏ z₀ τᵏ / k!` of the exact solution within one mode.
pub(super) struct TaylorSeries<const D: usize = DIM> {
    /// `Aᵏ z₀ / k!` in `buffer[..len]`; the buffer (`MAX_TAYLOR_TERMS + 1` long) is kept across
    /// calls so that nothing is allocated or cleared per event.
    pub(super) buffer: Vec<State<D>>,
    len: usize,
}

impl<const D: usize> TaylorSeries<D> {
    #[inline(always)]
    pub(super) fn new(
        a: &SparseSystem<D>,
        z0: &State<D>,
        count: usize,
        mut buffer: Vec<State<D>>,
    ) -> Self {
        buffer.resize(MAX_TAYLOR_TERMS + 1, State::<D>::zeros());
        buffer[0] = *z0;
        for k in 1..=count {
            buffer[k] = a.apply_scaled(&buffer[k - 1], RECIPROCALS[k]);
        }
        TaylorSeries {
            buffer,
            len: count + 1,
        }
    }

    fn terms(&self) -> &[State<D>] {
        &self.buffer[..self.len]
    }

    /// The state at `tau`: the even and the odd powers summed by Horner's rule in `tau²` on
    /// two chains that run side by side, half the dependent steps of one chain in `tau`.
    #[inline(always)]
    pub(super) fn at(&self, tau: f64) -> State<D> {
        let terms = self.terms();
        let square = tau * tau;
        let (mut even, mut odd) = (State::<D>::zeros(), State::<D>::zeros());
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
    pub(super) fn first_root(&self, w: &State<D>, limit: f64, single: bool) -> Option<f64> {
        let mut coeffs = [0.0; MAX_TAYLOR_TERMS + 1];
        for (c, t) in coeffs.iter_mut().zip(self.terms()) {
            *c = w.dot(t);
        }
        let coeffs = &coeffs[..self.len];
        let (low, high) = first_bracket(coeffs, limit, single)?;
        Some(root_in(coeffs, low, high))
    }
}

/// The first bracket of a rise above zero of the polynomial `Σ c[k]·tᵏ` in (0, limit]: the
/// sample `(lo, g(lo))` before it and `(hi, g(hi))` after it, `g(hi) > 0`, from samples at
/// `ROOT_SAMPLES` points (with `single`, the whole of (0, limit], known to hold one crossing);
/// `None` when no sample is positive.
fn first_bracket(coeffs: &[f64], limit: f64, single: bool) -> Option<((f64, f64), (f64, f64))> {
    let g = |tau: f64| value_and_slope(coeffs, tau);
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
    Some(((lo, g_lo), high?))
}

/// The root of the polynomial `Σ c[k]·tᵏ` in the bracket `[lo, hi]` of [`first_bracket`], to
/// rounding: Newton's method kept inside the bracket, bisecting when it steps out; it stops
/// once a step no longer moves the estimate. It starts where the chord crosses.
fn root_in(coeffs: &[f64], (mut lo, g_lo): (f64, f64), (mut hi, g_hi): (f64, f64)) -> f64 {
    let g = |tau: f64| value_and_slope(coeffs, tau);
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
            return newton;
        }
        let next = if d != 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - t).abs() <= 4.0 * f64::EPSILON * t || hi - lo <= 4.0 * f64::EPSILON * hi {
            return next;
        }
        t = next;
    }
    hi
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{Integrator, Start};
    use crate::model::Design;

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
}
