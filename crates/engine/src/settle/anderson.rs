//! Anderson acceleration of settling: the once-per-period map `y ← P(y)` of the steady motion is
//! a contraction, smooth while the sequence of friction events within a period stays the same,
//! and its slow modes (the stacks' lightly damped ringing) take tens of periods to die out
//! under plain iteration. Anderson's method (Walker & Ni 2011, "type II") combines the last few
//! periods' states so that a transient of a few modes is cancelled within a few periods.
//!
//! The iteration falls back to the plain one whenever the map may not be smooth (the event
//! sequence changed), a jump did not reduce the residual, or the secant estimate of the map's
//! Jacobian has an eigenvalue outside the unit circle (no attracting fixed point to jump to,
//! as before a period doubling): then plain iteration decides where the motion goes.

use nalgebra::allocator::Allocator;
use nalgebra::{DMatrix, DVector, DefaultAllocator, DimDiff, DimSub, OMatrix, U1};

/// The dimension of the once-per-period state: ẋ, u − x, u̇, v, v̇ (x itself does not enter the
/// dynamics, and the drive's phase is the same at every period boundary).
pub const DIM: usize = 5;
/// A once-per-period state, in units where every entry is of order one.
pub type Point = [f64; DIM];

/// Periods remembered: at most one difference per dimension is useful.
const MEMORY: usize = DIM - 1;
/// Singular values below this share of the largest are treated as zero (differences along a
/// contact held at rest, or the exactly steady vertical part, vanish).
const CUTOFF: f64 = 1e-9;
/// Jumps that failed to reduce the residual before acceleration is given up for the run.
const MAX_FAILURES: u32 = 5;
/// The largest jump, relative to the last plain change, believed.
const MAX_JUMP: f64 = 100.0;

/// The state of the acceleration over one settling run.
#[derive(Clone, Debug, Default)]
pub struct Anderson {
    /// Pairs (y, P(y)), oldest first, all from periods with the same event signature.
    pairs: Vec<(Point, Point)>,
    signature: Option<u64>,
    /// Residual |P(y) − y| of the last period, and whether that period started on a jump.
    last_residual: f64,
    jumped: bool,
    failures: u32,
    /// Spectral radius of the secant estimate of the map's Jacobian from the last proposal:
    /// the contraction per period of the slowest remembered mode (0 until known).
    pub rate: f64,
}

impl Anderson {
    /// Records a period that started at `y` and ended at `gy` with event `signature`, and
    /// proposes the state to start the next period from, or `None` to go on from `gy`.
    pub fn propose(&mut self, y: Point, gy: Point, signature: u64) -> Option<Point> {
        let residual = norm(&sub(&gy, &y));
        if self.signature != Some(signature) {
            self.pairs.clear();
            self.signature = Some(signature);
        } else if self.jumped && residual >= self.last_residual {
            // The pair is still a true sample of the map: keep it, it improves the next jump.
            self.failures += 1;
        }
        self.last_residual = residual;
        self.jumped = false;
        if self.failures >= MAX_FAILURES {
            return None;
        }
        if self.pairs.len() > MEMORY {
            self.pairs.remove(0);
        }
        self.pairs.push((y, gy));
        let next = self.extrapolate(&sub(&gy, &y), &gy)?;
        let jump = norm(&sub(&next, &gy));
        if jump.is_nan() || jump > MAX_JUMP * residual {
            return None;
        }
        self.jumped = true;
        Some(next)
    }

    /// The Anderson point `P(y) − ΔG·γ`, γ minimising |f − ΔF·γ|, when the secant Jacobian
    /// `ΔY⁺·ΔG` has all eigenvalues inside the unit circle.
    fn extrapolate(&mut self, f: &Point, gy: &Point) -> Option<Point> {
        let m = self.pairs.len().checked_sub(1).filter(|&m| m > 0)?;
        let column = |k: usize, pick: fn(&(Point, Point)) -> &Point| {
            sub(pick(&self.pairs[k + 1]), pick(&self.pairs[k]))
        };
        let dy = DMatrix::from_fn(DIM, m, |i, k| column(k, |p| &p.0)[i]);
        let dg = DMatrix::from_fn(DIM, m, |i, k| column(k, |p| &p.1)[i]);
        let df = &dg - &dy;
        let secant = pseudo_inverse(&dy)? * &dg;
        self.rate = spectral_radius(secant).unwrap_or(f64::INFINITY);
        if self.rate >= 1.0 {
            return None;
        }
        let svd = df.svd(true, true);
        let eps = CUTOFF * svd.singular_values.max();
        let gamma = svd.solve(&DVector::from_column_slice(f), eps).ok()?;
        let step = &dg * gamma;
        let next: Point = std::array::from_fn(|i| gy[i] - step[i]);
        next.iter().all(|v| v.is_finite()).then_some(next)
    }
}

/// Iterations of the Schur decomposition allowed: a 5×5 matrix takes a few dozen.
const SCHUR_ITERATIONS: usize = 500;

/// The largest magnitude of `m`'s eigenvalues; `None` when `m` is not finite or the Schur
/// iteration does not converge (nalgebra's `complex_eigenvalues` would loop for ever on a NaN).
/// Generic over the size, so that Newton's 3×3 Jacobian needs no allocation.
pub fn spectral_radius<D>(m: OMatrix<f64, D, D>) -> Option<f64>
where
    D: DimSub<U1>,
    DefaultAllocator:
        Allocator<D, DimDiff<D, U1>> + Allocator<DimDiff<D, U1>> + Allocator<D, D> + Allocator<D>,
{
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let schur = nalgebra::Schur::try_new(m, f64::EPSILON, SCHUR_ITERATIONS)?;
    let rate = schur
        .complex_eigenvalues()
        .iter()
        .map(|l| l.norm())
        .fold(0.0, f64::max);
    rate.is_finite().then_some(rate)
}

/// The pseudo-inverse, singular values below [`CUTOFF`] of the largest dropped.
fn pseudo_inverse(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let svd = a.clone().svd(true, true);
    let eps = CUTOFF * svd.singular_values.max();
    if eps.is_nan() || eps <= 0.0 {
        return None;
    }
    svd.pseudo_inverse(eps).ok()
}

fn sub(a: &Point, b: &Point) -> Point {
    std::array::from_fn(|i| a[i] - b[i])
}

fn norm(a: &Point) -> f64 {
    a.iter().map(|v| v * v).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear contraction with a slow, oscillating pair and a slow real mode.
    fn map(y: &Point) -> Point {
        let (c, s) = (0.95 * 0.6_f64.cos(), 0.95 * 0.6_f64.sin());
        [
            1.0 + c * (y[0] - 1.0) - s * (y[1] - 2.0),
            2.0 + s * (y[0] - 1.0) + c * (y[1] - 2.0),
            -1.0 + 0.9 * (y[2] + 1.0),
            0.1 * y[3],
            0.5,
        ]
    }

    #[test]
    fn a_linear_contraction_settles_in_a_few_periods() {
        let mut acc = Anderson::default();
        let mut y = [0.0; DIM];
        let mut periods = 0;
        while norm(&sub(&map(&y), &y)) > 1e-12 {
            let gy = map(&y);
            y = acc.propose(y, gy, 7).unwrap_or(gy);
            periods += 1;
            assert!(periods < 12, "plain iteration would take hundreds");
        }
        let fixed = [1.0, 2.0, -1.0, 0.0, 0.5];
        assert!(norm(&sub(&y, &fixed)) < 1e-10, "{y:?}");
        assert!((acc.rate - 0.95).abs() < 1e-6, "slowest rate {}", acc.rate);
    }

    #[test]
    fn an_unstable_map_is_never_extrapolated() {
        // An eigenvalue −1.2: a period doubling; the fixed point at 0 repels.
        let mut acc = Anderson::default();
        let mut y = [1e-3, 0.0, 0.0, 0.0, 0.0];
        for _ in 0..10 {
            let gy = [-1.2 * y[0], 0.5 * y[1], 0.0, 0.0, 0.0];
            assert_eq!(acc.propose(y, gy, 1), None);
            y = gy;
        }
    }

    #[test]
    fn a_spectral_radius_is_none_for_a_nan_and_right_otherwise() {
        let rotation = DMatrix::from_row_slice(2, 2, &[0.0, -0.9, 0.9, 0.0]);
        assert!((spectral_radius(rotation).unwrap() - 0.9).abs() < 1e-12);
        let nan = DMatrix::from_row_slice(2, 2, &[f64::NAN, 1.0, 0.0, 0.5]);
        assert_eq!(spectral_radius(nan), None);
    }

    #[test]
    fn a_changed_event_sequence_forgets_the_past() {
        let mut acc = Anderson::default();
        let y = [0.0; DIM];
        assert_eq!(acc.propose(y, map(&y), 1), None);
        let gy = map(&y);
        assert_eq!(
            acc.propose(gy, map(&gy), 2),
            None,
            "one period per signature"
        );
    }
}
