//! The derivative of the period map, carried through every step and across every event while
//! settling asks for it: what Newton's step on the once-per-period map is built on
//! ([`crate::settle::newton`]). Kept beside the steps it follows, since it must use their
//! transitions and series term for term.

use super::propagator::{SparseSystem, Transition};
use super::series::{MAX_TAYLOR_TERMS, RECIPROCALS};
use super::system::{idx, Contact, Event, Mode, State};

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
    pub(super) fn start(mode: Mode) -> Self {
        let free = |c: Contact| f64::from(c != Contact::Stuck);
        let mut columns = [[0.0; 4]; 3];
        columns[0][idx::XD] = free(mode.main);
        columns[1][idx::U] = 1.0;
        columns[2][idx::UD] = free(mode.aux);
        Tangent { columns }
    }

    /// Through a step of transition `t`, in the order of the state's own product.
    #[inline(always)]
    pub(super) fn step<const D: usize>(&mut self, t: &Transition<D>) {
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
    pub(super) fn flow<const D: usize>(&mut self, a: &SparseSystem<D>, span: f64, terms: usize) {
        let [r0, r1] = [&a.accelerations[0], &a.accelerations[1]];
        let rate =
            |r: &[f64; D], t: &[f64; 4]| ((r[0] * t[0] + r[1] * t[1]) + r[2] * t[2]) + r[3] * t[3];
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
    pub(super) fn cross<const D: usize>(
        &mut self,
        event: &Event<D>,
        z: &State<D>,
        before: &State<D>,
        after: &State<D>,
    ) {
        let rate = event.wa.dot(z);
        for d in self.columns.iter_mut() {
            let moved = (0..4).map(|i| event.w[i] * d[i]).sum::<f64>() / rate;
            for (i, v) in d.iter_mut().enumerate() {
                *v -= (before[i] - after[i]) * moved;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{Integrator, Start};
    use crate::model::Design;

    /// The end of one period from `z0`, with the tangent carried.
    fn period_with_tangent(design: &Design, z0: State) -> (State, Tangent) {
        let mut integ = Integrator::new(design, Start::SteadyGuess);
        integ.restart_from(z0);
        integ.start_tangent();
        integ.advance_periods(1, None).unwrap();
        (*integ.state(), integ.take_tangent().unwrap())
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
}
