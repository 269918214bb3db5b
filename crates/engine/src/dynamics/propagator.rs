//! Exact steps within one friction mode: a mode's system matrix and its transition matrices
//! `exp(A·τ)`, both stored by their structure (the kinematic rows are fixed, the vertical motion
//! and the drive do not see friction), so that a grid step costs well under half a dense 9×9
//! product and gives the dense product's numbers to the bit. The grid steps are most of a run.

use super::series::{MAX_TAYLOR_TERMS, RECIPROCALS};
use super::system::{self, idx, Matrix, State};

/// The drive's units in a state of `D` entries (two entries each, from [`idx::DRIVE`]).
const fn units(d: usize) -> usize {
    (d - idx::DRIVE - 1) / 2
}

/// A mode's system matrix stored by its structure: the kinematic rows (`ẋ`, `u̇`, `v̇` as
/// derivatives of the positions, the drive's units) are fixed, so only the three acceleration
/// rows are dense. Applying it costs about a third of a dense product, and the Taylor series of
/// an event step is a chain of such products.
pub(super) struct SparseSystem<const D: usize = { system::DIM }> {
    /// Rows of ẍ, ü and v̈.
    pub(super) accelerations: [[f64; D]; 3],
    /// Each drive unit's two rates (scaled): `ż_a = g₀·z_b`, `ż_b = g₁·z_a` (an oscillator
    /// `ċ = −nω·s`, `ṡ = nω·c`; a ramp `ẇ = p`, `ṗ = 0`).
    turns: [[f64; 2]; D],
}

impl<const D: usize> SparseSystem<D> {
    pub(super) fn new(a: &Matrix<D>) -> Self {
        debug_assert_eq!(a[(idx::X, idx::XD)], 1.0);
        let row = |i: usize| -> [f64; D] { std::array::from_fn(|j| a[(i, j)]) };
        debug_assert!(
            D != system::DIM
                || (0..D).all(|j| system::VERTICAL_TERMS.contains(&j) || a[(idx::VD, j)] == 0.0)
        );
        let mut turns = [[0.0; 2]; D];
        for (u, t) in turns.iter_mut().enumerate().take(units(D)) {
            let (c, s) = (idx::DRIVE + 2 * u, idx::DRIVE + 2 * u + 1);
            *t = [a[(c, s)], a[(s, c)]];
        }
        SparseSystem {
            accelerations: [row(idx::XD), row(idx::UD), row(idx::VD)],
            turns,
        }
    }

    /// `exp(A·span)` by its Taylor series, `terms` terms, as a [`Transition`]. Each term is
    /// the last one times `A·span/k` on the right, row by row: a row of the product needs only
    /// the same row of the last term, so only the stored rows are computed (the horizontal
    /// rows densely, the vertical rows over the vertical and drive columns, the drive's
    /// units), about half the work of the whole matrix. `span` is half a step, where the
    /// series converges fast (see [`Integrator::taylor_terms`](super::Integrator::taylor_terms)).
    /// With `shared`, a transition over the same span of another mode, its vertical and drive
    /// blocks are taken from it (they are the same in every mode, to the bit).
    pub(super) fn propagator(
        &self,
        span: f64,
        terms: usize,
        shared: Option<&Transition<D>>,
    ) -> Transition<D> {
        let unit = |i: usize| -> [f64; D] { std::array::from_fn(|j| f64::from(i == j)) };
        let drive_rows = D - idx::DRIVE - 1;
        let mut horizontal: [[f64; D]; 4] = std::array::from_fn(unit);
        let mut vertical: [[f64; D]; 2] = [unit(idx::V), unit(idx::VD)];
        let mut drive: [[f64; D]; D] = std::array::from_fn(|k| unit(idx::DRIVE + k));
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
            for (row, sum) in drive.iter_mut().zip(d_sum.iter_mut()).take(drive_rows) {
                *row = self.turn(row, scale);
                add(sum, row);
            }
        }
        let horizontal = std::array::from_fn(|j| std::array::from_fn(|i| h_sum[i][j]));
        Transition::with_blocks(horizontal, shared, || {
            (
                std::array::from_fn(|j| {
                    std::array::from_fn(|i| v_sum[i].get(idx::V + j).copied().unwrap_or(0.0))
                }),
                std::array::from_fn(|j| {
                    let first = j - j % 2;
                    std::array::from_fn(|i| match d_sum.get(first + i) {
                        Some(row) if j < drive_rows => row[idx::DRIVE + j],
                        _ => 0.0,
                    })
                }),
            )
        })
    }

    /// `r·A·scale` for a row `r` (the kinematic rows of A are unit entries, the three
    /// acceleration rows dense; a row that is zero there skips them exactly).
    #[inline(always)]
    fn right_apply(&self, r: &[f64; D], scale: f64) -> [f64; D] {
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

    /// `r·A·scale` over the drive units' entries alone.
    #[inline(always)]
    fn turn(&self, r: &[f64; D], scale: f64) -> [f64; D] {
        let mut out = [0.0; D];
        for (u, [to_a, to_b]) in self.turns.iter().enumerate().take(units(D)) {
            let (c, s) = (idx::DRIVE + 2 * u, idx::DRIVE + 2 * u + 1);
            out[s] = to_a * r[c] * scale;
            out[c] = to_b * r[s] * scale;
        }
        out
    }

    /// `A·z·scale`.
    #[inline(always)]
    pub(super) fn apply_scaled(&self, z: &State<D>, scale: f64) -> State<D> {
        let z = &z.data.0[0];
        let mut out = [0.0; D];
        out[idx::X] = z[idx::XD];
        out[idx::U] = z[idx::UD];
        out[idx::V] = z[idx::VD];
        for (u, [to_a, to_b]) in self.turns.iter().enumerate().take(units(D)) {
            let (c, s) = (idx::DRIVE + 2 * u, idx::DRIVE + 2 * u + 1);
            out[c] = to_a * z[s];
            out[s] = to_b * z[c];
        }
        out[idx::XD] = dot(&self.accelerations[0], z);
        out[idx::UD] = dot(&self.accelerations[1], z);
        out[idx::VD] = if D == system::DIM {
            let [a, b, c, d] = system::VERTICAL_TERMS.map(|i| self.accelerations[2][i] * z[i]);
            ((a + b) + c) + d
        } else {
            dot(&self.accelerations[2], z)
        };
        State::from(out.map(|o| o * scale))
    }

    /// `A·z`.
    #[inline(always)]
    pub(super) fn apply(&self, z: &State<D>) -> State<D> {
        self.apply_scaled(z, 1.0)
    }
}

/// The dot product of two states, its products summed as a tree (a short dependency chain the
/// processor overlaps), then the ninth; a longer state in one chain.
#[inline(always)]
fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    let p = |i: usize| a[i] * b[i];
    if D == system::DIM {
        return (((p(0) + p(4)) + (p(1) + p(5))) + ((p(2) + p(6)) + (p(3) + p(7)))) + p(8);
    }
    let mut lanes = [0.0; 4];
    for (i, lane) in (0..D).zip((0..4).cycle()) {
        lanes[lane] += p(i);
    }
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
}

/// `sum += row`, entry by entry.
fn add<const D: usize>(sum: &mut [f64; D], row: &[f64; D]) {
    for (s, r) in sum.iter_mut().zip(row) {
        *s += r;
    }
}

/// A transition matrix `exp(A·τ)` stored by its structure. The vertical part (v, v̇) does not
/// see the horizontal one, each drive unit only turns (or ramps) by itself, and the constant
/// stays 1, so of the sine's 81 entries only the horizontal rows' 36, the vertical rows' 10 and
/// the drive's 4 are not exactly zero (the series and the squarings that build the matrix keep
/// those zeros exact). Applying it skips the zeros and sums the rest in the order of the dense
/// product, so it gives the dense product's numbers at well under half its work: the grid steps
/// are most of a run.
#[derive(Clone, Copy, Debug)]
pub(super) struct Transition<const D: usize = { system::DIM }> {
    /// Rows x, ẋ, u, u̇ over all columns, column by column.
    pub(super) horizontal: [[f64; 4]; D],
    /// Rows v, v̇ over the columns from v on (v, v̇, the drive, 1), column by column.
    vertical: [[f64; 2]; D],
    /// Each drive column's two rows, those of its unit (column `idx::DRIVE + j` at `j`).
    drive: [[f64; 2]; D],
}

impl<const D: usize> Transition<D> {
    /// The dense matrix (tests check the structured forms against nalgebra's).
    #[cfg(test)]
    fn dense(&self) -> Matrix<D> {
        let m = self.square();
        Matrix::<D>::from_fn(|i, j| m[i][j])
    }

    /// `self·other`, computing only the stored entries, each a sum over the inner index in
    /// order (the dense product's numbers: the structural zeros add nothing): the squarings
    /// that build a mode's steps. With `shared`, the product over the same span of another
    /// mode, the vertical and drive blocks are taken from it.
    pub(super) fn then(&self, other: &Transition<D>, shared: Option<&Transition<D>>) -> Self {
        let (rows, columns) = (self.square(), other.square());
        let sum = |i: usize, j: usize| {
            let mut total = rows[i][0] * columns[0][j];
            for k in 1..D {
                total += rows[i][k] * columns[k][j];
            }
            total
        };
        let horizontal = std::array::from_fn(|j| std::array::from_fn(|i| sum(i, j)));
        let one = idx::one(D);
        Transition::with_blocks(horizontal, shared, || {
            (
                std::array::from_fn(|j| {
                    std::array::from_fn(|i| {
                        if idx::V + j < D {
                            sum(idx::V + i, idx::V + j)
                        } else {
                            0.0
                        }
                    })
                }),
                std::array::from_fn(|j| {
                    std::array::from_fn(|i| {
                        if idx::DRIVE + j < one {
                            sum(idx::DRIVE + j - j % 2 + i, idx::DRIVE + j)
                        } else {
                            0.0
                        }
                    })
                }),
            )
        })
    }

    /// A transition of these horizontal rows, with the vertical and drive blocks of `shared`
    /// (another mode's over the same span) or, without one, those `own` computes.
    fn with_blocks(
        horizontal: [[f64; 4]; D],
        shared: Option<&Transition<D>>,
        own: impl FnOnce() -> ([[f64; 2]; D], [[f64; 2]; D]),
    ) -> Self {
        let (vertical, drive) = shared.map_or_else(own, |s| (s.vertical, s.drive));
        Transition {
            horizontal,
            vertical,
            drive,
        }
    }

    /// The dense matrix, row by row, filled block by block.
    fn square(&self) -> [[f64; D]; D] {
        let one = idx::one(D);
        let mut m = [[0.0; D]; D];
        for (j, column) in self.horizontal.iter().enumerate() {
            for (i, v) in column.iter().enumerate() {
                m[i][j] = *v;
            }
        }
        for (j, column) in self.vertical.iter().enumerate().take(D - idx::V) {
            for (i, v) in column.iter().enumerate() {
                m[idx::V + i][idx::V + j] = *v;
            }
        }
        for (j, column) in self.drive.iter().enumerate().take(one - idx::DRIVE) {
            for (i, v) in column.iter().enumerate() {
                m[idx::DRIVE + j - j % 2 + i][idx::DRIVE + j] = *v;
            }
        }
        m[one][one] = 1.0;
        m
    }

    #[cfg(test)]
    fn new(dense: Matrix<D>) -> Self {
        debug_assert!(Self::structured(&dense), "{dense}");
        let one = idx::one(D);
        Transition {
            horizontal: std::array::from_fn(|j| std::array::from_fn(|i| dense[(i, j)])),
            vertical: std::array::from_fn(|j| {
                std::array::from_fn(|i| {
                    if idx::V + j < D {
                        dense[(idx::V + i, idx::V + j)]
                    } else {
                        0.0
                    }
                })
            }),
            drive: std::array::from_fn(|j| {
                std::array::from_fn(|i| {
                    if idx::DRIVE + j < one {
                        dense[(idx::DRIVE + j - j % 2 + i, idx::DRIVE + j)]
                    } else {
                        0.0
                    }
                })
            }),
        }
    }

    /// Whether every entry outside the stored blocks is exactly zero, and the constant's is 1.
    #[cfg(test)]
    fn structured(m: &Matrix<D>) -> bool {
        let one = idx::one(D);
        let stored = |i: usize, j: usize| {
            i < idx::V
                || (i < idx::DRIVE && j >= idx::V)
                || (i < one
                    && j < one
                    && j >= idx::DRIVE
                    && (i - idx::DRIVE) / 2 == (j - idx::DRIVE) / 2)
        };
        (0..D).all(|i| (0..D).all(|j| stored(i, j) || m[(i, j)] == if i == j { 1.0 } else { 0.0 }))
    }

    // Index loops with constant bounds: the iterator form (`zip(..).skip(1)`) was not inlined
    // and cost three times the instructions. The constant entry of a state is 1, so its column
    // is added as it is (the same numbers as its product with 1); not reading it also keeps the
    // processor from loading it with its neighbour, which straddled two stores of the state and
    // stalled every step (a seventh of a step's time, measured by sampling).
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    pub(super) fn apply(&self, z: &State<D>) -> State<D> {
        let one = idx::one(D);
        let z = z.as_slice();
        debug_assert_eq!(z[one], 1.0);
        let mut h = self.horizontal[0].map(|c| c * z[0]);
        for j in 1..one {
            for i in 0..4 {
                h[i] += self.horizontal[j][i] * z[j];
            }
        }
        for i in 0..4 {
            h[i] += self.horizontal[one][i];
        }
        let mut v = self.vertical[0].map(|c| c * z[idx::V]);
        for j in 1..one - idx::V {
            for i in 0..2 {
                v[i] += self.vertical[j][i] * z[idx::V + j];
            }
        }
        for i in 0..2 {
            v[i] += self.vertical[one - idx::V][i];
        }
        let mut out = [0.0; D];
        out[..4].copy_from_slice(&h);
        out[idx::V] = v[0];
        out[idx::VD] = v[1];
        let d = &self.drive;
        if D == system::DIM {
            // The sine's oscillator alone, written out: the loop below cost the grid step a
            // tenth more instructions.
            let (c, s) = (z[idx::C], z[idx::S]);
            out[idx::C] = d[0][0] * c + d[1][0] * s;
            out[idx::S] = d[0][1] * c + d[1][1] * s;
            out[one] = 1.0;
            return State::from(out);
        }
        for u in 0..units(D) {
            let (a, b) = (2 * u, 2 * u + 1);
            let (c, s) = (z[idx::DRIVE + a], z[idx::DRIVE + b]);
            out[idx::DRIVE + a] = d[a][0] * c + d[b][0] * s;
            out[idx::DRIVE + b] = d[a][1] * c + d[b][1] * s;
        }
        out[one] = 1.0;
        State::from(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::events::{Watch, MAX_EVENTS};
    use crate::dynamics::{Contact, Integrator, Mode, Start};
    use crate::model::Design;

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
                    let a = integ.system().matrix(Mode { main: *main, aux });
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
            for main in contacts.iter().chain([&Contact::Lifted]) {
                for aux in contacts {
                    let mode = Mode { main: *main, aux };
                    let a = integ.system().matrix(mode);
                    rates_are_the_dense_ones(&a, &z, mode);
                    watch_is_the_dense_one(&integ, &a, &z, mode);
                    transitions_are_the_dense_ones(&integ, &a, &z, mode);
                }
            }
        }
    }

    /// The rates: the dense product's to rounding (summed in another order; the kinematic rows
    /// read their velocity, their scaled unit entries being 1 to rounding). The bound is a few
    /// roundings of the products' magnitudes.
    fn rates_are_the_dense_ones(a: &Matrix, z: &State, mode: Mode) {
        let sparse = SparseSystem::new(a);
        let rates = a * z;
        let size = a.abs() * z.abs();
        for scale in [1.0, 0.3] {
            let error = sparse.apply_scaled(z, scale) - rates * scale;
            for (e, s) in error.iter().zip(size.iter()) {
                assert!(e.abs() <= 8.0 * f64::EPSILON * s * scale, "{mode:?}");
            }
        }
    }

    /// The watch: the dense stack of the mode's functionals and their rates, to the bit.
    fn watch_is_the_dense_one(integ: &Integrator, a: &Matrix, z: &State, mode: Mode) {
        let events = integ.system().events(mode, a);
        let mut dense = nalgebra::SMatrix::<f64, { 2 * MAX_EVENTS }, 9>::zeros();
        for (j, e) in events.iter().enumerate() {
            dense.set_row(j, &e.w.transpose());
            dense.set_row(MAX_EVENTS + j, &e.wa.transpose());
        }
        let values = Watch::new(&events).values(z);
        assert_eq!(values.as_slice(), (dense * z).as_slice(), "{mode:?}");
    }

    /// The half and whole steps and their squarings, to the bit, with and without another
    /// mode's shared blocks.
    fn transitions_are_the_dense_ones(integ: &Integrator, a: &Matrix, z: &State, mode: Mode) {
        let span = 0.5 * integ.h;
        let sparse = SparseSystem::new(a);
        let terms = integ.taylor_terms(span);
        let half = sparse.propagator(span, terms, None);
        let full = half.then(&half, None);
        assert_eq!(full.dense(), half.dense() * half.dense(), "{mode:?}");
        shared_blocks_are_this_modes(integ, &sparse, [half, full], mode);
        for t in [half, full, full.then(&full, None)] {
            let m = t.dense();
            assert!(Transition::structured(&m), "{mode:?}: {m}");
            assert_eq!(Transition::new(m).apply(z), m * z, "{mode:?}");
            assert_eq!(t.apply(z), m * z, "{mode:?}");
        }
    }

    /// Another mode's vertical and drive blocks are this one's (`sparse`, its half and whole
    /// steps), to the bit.
    fn shared_blocks_are_this_modes(
        integ: &Integrator,
        sparse: &SparseSystem,
        [half, full]: [Transition; 2],
        mode: Mode,
    ) {
        let span = 0.5 * integ.h;
        let terms = integ.taylor_terms(span);
        let other_mode = Mode {
            main: if mode.main == Contact::Stuck {
                Contact::Forward
            } else {
                Contact::Stuck
            },
            aux: Contact::Backward,
        };
        let other = SparseSystem::new(&integ.system().matrix(other_mode));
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
    }
}
