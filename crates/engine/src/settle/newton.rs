//! Newton's method on the once-per-period map: the settling that needs fewest periods.
//!
//! The period map `y ← P(y)` is smooth while the sequence of friction events within a period
//! stays the same, and its Jacobian comes exactly from the period itself: the integrator carries
//! the derivative of the horizontal state through every step and across every event
//! ([`crate::dynamics::Tangent`]). The vertical motion starts exactly periodic and the dynamics do not
//! depend on x, so the unknowns are three: ẋ, u − x and u̇. A Newton step `y − (J − I)⁻¹(P(y) − y)`
//! from a state near the steady one lands within rounding of it, where plain iteration
//! contracts only by the map's slowest rate per period.
//!
//! A step is not taken when the map has no attracting fixed point (an eigenvalue of J outside
//! the unit circle, as before a period doubling: plain iteration decides where the motion goes),
//! when the vertical motion is not yet steady, or when it would jump far beyond the last change.
//! A step that failed to reduce the residual (far from the steady state the event sequence
//! changes from period to period, and the map is not smooth there) is undone, and steps pause
//! until plain periods have brought the residual to a tenth of the one it was taken from;
//! after `MAX_FAILURES` failures none is taken for the run.

use super::anderson::{spectral_radius, Point};
use nalgebra::{Matrix3, Vector3};

/// Steps that failed to reduce the residual before Newton is given up for the run.
const MAX_FAILURES: u32 = 3;
/// After a failed step, steps resume once plain periods have brought the residual below this
/// share of the residual the failed step was taken from: far from the steady state the event
/// sequence changes from period to period and the map is not smooth, nearer it is.
const RESUME: f64 = 0.1;
/// The largest step believed, relative to what the map's slowest rate ρ explains: a slow mode
/// moves the fixed point `1/(1 − ρ)` times the change of a period away, so the step is refused
/// beyond `MAX_JUMP · |r| / (1 − ρ)` (and never below `MAX_JUMP · |r|`).
const MAX_JUMP: f64 = 100.0;
/// How far above 1 a spectral radius may be by rounding alone (a mode that neither grows nor
/// contracts, or contracts by less than rounding can tell, as the drift under almost no
/// friction): above it the map has no attracting fixed point.
const NEUTRAL: f64 = 1e-6;
/// The largest change of the vertical part (v, v̇) over a period, in the point's units, for the
/// vertical motion to count as periodic (it starts exactly so, and then changes by rounding),
/// or [`VERTICAL_PER_TRUNCATION`] times the event steps' truncation where settling truncates
/// them.
const VERTICAL_STEADY: f64 = 1e-12;
/// Truncated event steps move the vertical motion by less than their truncation (3e-10 a
/// period at most at 1e-9, over 200 box designs, where exact ones moved it by 5e-14): a change
/// below this many times the truncation is that, not a motion still settling from rest.
const VERTICAL_PER_TRUNCATION: f64 = 1e3;

/// Within this of 1 the spectral radius is taken from the Schur decomposition rather than
/// the characteristic cubic's roots.
const CUBIC_MARGIN: f64 = 1e-3;
/// The least discriminant of the characteristic cubic of the matrix scaled to a largest entry
/// of 1 for its roots to count as well separated.
const SEPARATION: f64 = 1e-6;

/// The spectral radius of the 3×3 Jacobian: from the roots of its characteristic cubic
/// (a few operations, a tenth of the Schur decomposition's time), or from the Schur
/// decomposition ([`spectral_radius`]) where the cubic's roots lose digits, when two
/// eigenvalues nearly coincide, and where it decides, near 1 (whether the map attracts, and
/// [`NEUTRAL`]).
fn rate_of(j: &Matrix3<f64>) -> Option<f64> {
    cubic_rate(j)
        .filter(|r| (r - 1.0).abs() > CUBIC_MARGIN)
        .or_else(|| spectral_radius(*j))
}

/// The largest root magnitude of `λ³ − t·λ² + m·λ − d` (t the trace, m the sum of the
/// principal minors, d the determinant) of `j` scaled to a largest entry of 1: by Cardano's
/// formula on the depressed cubic for one real root, by the trigonometric form for three, or
/// `None` when the discriminant is too near zero for the roots to be well separated.
fn cubic_rate(j: &Matrix3<f64>) -> Option<f64> {
    let scale = j.amax();
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let j = j / scale;
    let t = j.trace();
    let minor = |a: usize, b: usize| j[(a, a)] * j[(b, b)] - j[(a, b)] * j[(b, a)];
    let m = minor(0, 1) + minor(0, 2) + minor(1, 2);
    let d = j.determinant();
    // λ = μ + t/3: μ³ + p·μ + q = 0.
    let shift = t / 3.0;
    let p = m - t * shift;
    let q = -2.0 * shift * shift * shift + m * shift - d;
    let discriminant = 0.25 * q * q + p * p * p / 27.0;
    if !discriminant.is_finite() || discriminant.abs() <= SEPARATION {
        return None;
    }
    if discriminant > 0.0 {
        // One real root and a complex pair.
        // u from the sum without cancellation (|u³| ≥ √Δ > 0), v = −p/(3u) (u·v = −p/3).
        let u = (-0.5 * q - discriminant.sqrt().copysign(q)).cbrt();
        let v = -p / (3.0 * u);
        let real = u + v + shift;
        let pair_re = -0.5 * (u + v) + shift;
        let pair_im = 0.75f64.sqrt() * (u - v);
        return Some(scale * real.abs().max(pair_re.hypot(pair_im)));
    }
    // Three real roots.
    let radius = 2.0 * (-p / 3.0).sqrt();
    let angle = ((3.0 * q / (p * radius)).clamp(-1.0, 1.0)).acos() / 3.0;
    let roots = (0..3)
        .map(|k| radius * (angle - 2.0 * std::f64::consts::PI * k as f64 / 3.0).cos() + shift);
    Some(scale * roots.map(f64::abs).fold(0.0, f64::max))
}

/// The change of the horizontal entries (ẋ, u − x, u̇) over a period from `y` to `gy`.
pub fn residual(y: &Point, gy: &Point) -> Vector3<f64> {
    Vector3::new(gy[0] - y[0], gy[1] - y[1], gy[2] - y[2])
}

/// A Newton step and what it says of the period just run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The state to start the next period from.
    pub next: Point,
    /// The distance left to the steady state, linearised: the largest of the period's change,
    /// the error of its end state `J·(J − I)⁻¹·r` and that error's effect on the step per
    /// period, in the points' units.
    pub left: f64,
    /// The error of `next` predicted from quadratic convergence, `K·|δ|²` with `K` from this
    /// step `δ` and the last (`|δ| / |δ₋₁|²`), and its effect on the step per period; `None`
    /// unless this period started on a Newton step.
    pub after: Option<f64>,
}

/// The distance left to the steady state after a period of change `residual`, linearised with
/// the map's Jacobian and the gradient of the step per period (see [`Step::left`]); infinite
/// when `J − I` is singular.
pub fn left(residual: &Vector3<f64>, jacobian: &Matrix3<f64>, advance: &Vector3<f64>) -> f64 {
    match (jacobian - Matrix3::identity()).lu().solve(residual) {
        Some(error) => left_given(residual, &error, jacobian, advance),
        None => f64::INFINITY,
    }
}

/// [`left`] when the start's error `(J − I)⁻¹·r` is already known (Newton's own step).
fn left_given(
    residual: &Vector3<f64>,
    error: &Vector3<f64>,
    jacobian: &Matrix3<f64>,
    advance: &Vector3<f64>,
) -> f64 {
    let end_error = jacobian * error;
    residual
        .amax()
        .max(end_error.amax())
        .max(advance.dot(&end_error).abs())
}

/// The state of Newton's method over one settling run.
#[derive(Clone, Debug, Default)]
pub struct Newton {
    last_residual: f64,
    /// The size of the last step taken, while the period after it runs (`None` when the
    /// period did not start on a step).
    last_step: Option<f64>,
    /// A residual below this is settled enough that a step cannot fail (settling gives a tenth
    /// of its tolerance; 0 by default).
    quiet: f64,
    /// The relative truncation of the run's event steps (0 when exact), which moves the
    /// vertical motion a little ([`Newton::vertical_steady`]).
    truncation: f64,
    /// Whether the period just recorded, which started on a step, failed to reduce the
    /// residual: the step should be undone (settling goes back to where it was taken).
    pub rejected: bool,
    failures: u32,
    /// After a failed step, the residual below which steps resume (`None`: not paused).
    resume_below: Option<f64>,
    /// Spectral radius of the last period's Jacobian: the contraction per period of the map's
    /// slowest mode (0 until known, and while the vertical motion is not yet periodic).
    pub rate: f64,
    /// What the last step refused as more than `MAX_JUMP` times the change says is left (its
    /// size, and the linearised distance of [`Step::left`] with the step per period), until a
    /// step is taken: a small change does not bound it (a mode that contracts very slowly, as
    /// the drift under very little friction).
    pub refused: Option<f64>,
}

impl Newton {
    /// Newton's method for a run whose residuals below `quiet` are rounding (see
    /// `Newton::quiet`) and whose event steps are truncated at `truncation` (relative; 0 when
    /// exact).
    pub fn new(quiet: f64, truncation: f64) -> Self {
        Newton {
            quiet,
            truncation,
            ..Newton::default()
        }
    }

    /// Forgets the last step, as after a period that did not follow it (an undone step, or a
    /// speculation the window did not confirm): the next period is judged on its own.
    pub fn forget_step(&mut self) {
        self.last_step = None;
        self.rejected = false;
    }

    /// The largest vertical change per period of a periodic vertical motion: rounding, or
    /// what the event steps' truncation moves it by.
    fn vertical_steady(&self) -> f64 {
        VERTICAL_STEADY.max(VERTICAL_PER_TRUNCATION * self.truncation)
    }

    /// Whether steps are taken now: fewer than `MAX_FAILURES` have failed to reduce the
    /// residual, and steps are not paused after a failure.
    pub fn active(&self) -> bool {
        self.failures < MAX_FAILURES && self.resume_below.is_none()
    }

    /// Records a plain period (no step proposed, no tangent carried) from `y` to `gy`
    /// while steps are paused after a failure: they resume once its residual is low enough.
    pub fn plain_period(&mut self, y: &Point, gy: &Point) {
        let Some(below) = self.resume_below else {
            return;
        };
        let size = residual(y, gy).norm();
        if size < below {
            self.resume_below = None;
            self.last_residual = size;
            // The rate of the failed step's period is not this one's: unknown until the next
            // period carries the tangent (the plain rule then stays cautious).
            self.rate = 0.0;
        }
    }

    /// Records the residual `size` of the period just run: whether the step it started on, if
    /// any, failed (and steps pause), and the step's size, returned and forgotten.
    fn record_residual(&mut self, size: f64) -> Option<f64> {
        // A NaN residual counts as not reduced; one at rounding level (below `quiet`) as
        // reduced enough, whatever the last (from the steady state itself both are rounding).
        let reduced = size < self.last_residual || size < self.quiet;
        self.rejected = self.last_step.is_some() && !reduced;
        if self.rejected {
            self.failures += 1;
            self.resume_below = Some(RESUME * self.last_residual);
        }
        self.last_residual = size;
        self.last_step.take()
    }

    /// Records the map's rate from `jacobian` for the period from `y` to `gy`, and whether a
    /// step may be taken on it: steps are active, the map attracts, and the vertical motion is
    /// periodic.
    fn record_rate(&mut self, y: &Point, gy: &Point, jacobian: &Matrix3<f64>) -> bool {
        // A grazing event (w·f⁻ = 0) makes the tangent infinite: no rate, no step. While the
        // vertical motion is not steady (a start from rest) the horizontal Jacobian says
        // nothing of how fast it settles: the rate is unknown (0).
        let vertical = (gy[3] - y[3]).abs().max((gy[4] - y[4]).abs());
        let steady_vertical = vertical <= self.vertical_steady();
        self.rate = match steady_vertical {
            true => rate_of(jacobian).unwrap_or(f64::INFINITY),
            false => 0.0,
        };
        // With no attracting fixed point a refused step says nothing of what is left (a
        // period-2 orbit is the plain rule's to find); a vertical motion unsteady by rounding
        // leaves the last one standing, and so does a rate above 1 by rounding alone: under
        // almost no friction the drift's rate, 1 − 3e-9, came out 1 + 1.3e-9 after 155,391
        // periods, and the plain rule then called the start's drift steady.
        let attracting = self.rate < 1.0;
        if steady_vertical && self.rate > 1.0 + NEUTRAL {
            self.refused = None;
        }
        self.active() && attracting && steady_vertical
    }

    /// Records a period that started at `y` and ended at `gy`, the map's Jacobian there being
    /// `jacobian` (over the horizontal entries ẋ, u − x, u̇ of the points) and the gradient of
    /// the step per period `advance`, and proposes the state to start the next period from, or
    /// `None` to go on from `gy`.
    pub fn propose(
        &mut self,
        y: &Point,
        gy: &Point,
        jacobian: &Matrix3<f64>,
        advance: &Vector3<f64>,
    ) -> Option<Step> {
        let residual = residual(y, gy);
        let size = residual.norm();
        let last_step = self.record_residual(size);
        if !self.record_rate(y, gy, jacobian) {
            return None;
        }
        let step = (jacobian - Matrix3::identity()).lu().solve(&residual)?;
        // y − (J − I)⁻¹·r, measured from the period's end gy = y + r.
        let next: Point = [y[0] - step[0], y[1] - step[1], y[2] - step[2], gy[3], gy[4]];
        let jump = (0..3)
            .map(|i| (next[i] - gy[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let slow = 1.0 / (1.0 - self.rate).max(f64::EPSILON);
        if !jump.is_finite() || jump > MAX_JUMP * size * slow.max(1.0) {
            // What is left is the distance Newton's own test measures, the step per period
            // among it: under little friction the drift's slow mode moves the step per period
            // by 2π times its velocity error, and the jump over the state alone missed it
            // (a design at the region's corner was called steady 8.8 % off in v̄).
            self.refused = Some(jump.max(left_given(&residual, &step, jacobian, advance)));
            return None;
        }
        let size = step.norm();
        self.last_step = Some(size);
        self.refused = None;
        let after = last_step.map(|d| size * size * size / (d * d) * advance.norm().max(1.0));
        Some(Step {
            next,
            left: left_given(&residual, &step, jacobian, advance),
            after,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth nonlinear contraction with fixed point (1, 2, −1) and slow modes.
    fn map(y: &Point) -> (Point, Matrix3<f64>) {
        let e = Vector3::new(y[0] - 1.0, y[1] - 2.0, y[2] + 1.0);
        let linear = Matrix3::new(0.9, -0.3, 0.0, 0.3, 0.9, 0.0, 0.0, 0.1, 0.97);
        let next = linear * e + Vector3::new(0.5 * e[0] * e[0], 0.0, 0.2 * e[0] * e[1]);
        let mut jacobian = linear;
        jacobian[(0, 0)] += e[0];
        jacobian[(2, 0)] += 0.2 * e[1];
        jacobian[(2, 1)] += 0.2 * e[0];
        let point = [next[0] + 1.0, next[1] + 2.0, next[2] - 1.0, 0.25, 0.5];
        (point, jacobian)
    }

    #[test]
    fn truncated_event_steps_leave_the_vertical_motion_periodic_to_newton() {
        let stable = Matrix3::from_diagonal(&Vector3::new(0.5, 0.5, 0.1));
        let none = Vector3::zeros();
        let y = [1e-3, 0.0, 0.0, 0.0, 0.0];
        // The vertical moved by 3e-10 in a period, as truncation at 1e-9 moved it on box
        // designs: periodic for a run that truncates there, not yet for an exact one; a start
        // from rest (1e-3) for neither.
        let moved = |v: f64| [0.5e-3, 0.0, 0.0, v, 0.0];
        let propose = |truncation: f64, v: f64| {
            Newton::new(0.0, truncation).propose(&y, &moved(v), &stable, &none)
        };
        assert!(propose(1e-9, 3e-10).is_some());
        assert_eq!(propose(0.0, 3e-10), None);
        assert_eq!(propose(1e-9, 1e-3), None);
    }

    #[test]
    fn a_failed_step_pauses_steps_until_the_residual_falls_to_a_tenth() {
        let mut newton = Newton::default();
        let stable = Matrix3::from_diagonal(&Vector3::new(0.5, 0.5, 0.1));
        let none = Vector3::zeros();
        let point = |x: f64| [x, 0.0, 0.0, 0.0, 0.0];
        let fail = |newton: &mut Newton, residual: f64| {
            // A step, then a period after it with a larger residual.
            assert!(newton
                .propose(&point(0.0), &point(residual), &stable, &none)
                .is_some());
            assert_eq!(
                newton.propose(&point(0.0), &point(2.0 * residual), &stable, &none),
                None
            );
            assert!(newton.rejected && !newton.active());
        };
        fail(&mut newton, 1e-2);
        // Plain periods: a residual of 1.5e-3 is not a tenth of the 1e-2 the step was taken
        // from (it is of the failed period's 2e-2), one of 9e-4 is.
        newton.plain_period(&point(0.0), &point(1.5e-3));
        assert!(!newton.active());
        newton.plain_period(&point(0.0), &point(9e-4));
        assert!(newton.active());
        fail(&mut newton, 9e-4);
        newton.plain_period(&point(0.0), &point(1e-5));
        fail(&mut newton, 1e-5);
        // The third failure ends steps for the run.
        newton.plain_period(&point(0.0), &point(1e-9));
        assert!(!newton.active());
        assert_eq!(
            newton.propose(&point(0.0), &point(1e-9), &stable, &none),
            None
        );
    }

    #[test]
    fn the_cubic_rate_agrees_with_the_schur_decomposition() {
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut cubic, mut schur) = (0, 0);
        for _ in 0..2000 {
            let j = Matrix3::from_fn(|_, _| next());
            let exact = spectral_radius(j).unwrap();
            let fast = rate_of(&j).unwrap();
            assert!(
                (fast - exact).abs() <= 1e-12 * exact.max(1.0),
                "{j}: {fast} {exact}"
            );
            match cubic_rate(&j) {
                Some(_) => cubic += 1,
                None => schur += 1,
            }
        }
        assert!(
            cubic > 1950,
            "the cubic decides most ({cubic}; Schur {schur})"
        );
        // A double eigenvalue and a rotation by 0.9: the decomposition's.
        let double = Matrix3::new(0.5, 1.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.1);
        assert_eq!(cubic_rate(&double), None);
        assert!((rate_of(&double).unwrap() - 0.5).abs() < 1e-12);
        let (c, s) = (0.9 * 0.3f64.cos(), 0.9 * 0.3f64.sin());
        let rotation = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 0.2);
        assert!((cubic_rate(&rotation).unwrap() - 0.9).abs() < 1e-14);
        // No quadratic term in the depressed cubic (λ³ = 1/8: p = 0), any scale, zero.
        let companion = Matrix3::new(0.0, 0.0, 0.125, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        assert!((cubic_rate(&companion).unwrap() - 0.5).abs() < 1e-15);
        for scale in [1e-60, 1e60] {
            let r = rate_of(&(rotation * scale)).unwrap();
            assert!((r / scale - 0.9).abs() < 1e-14, "{scale}: {r}");
        }
        assert_eq!(rate_of(&Matrix3::zeros()), Some(0.0));
    }

    #[test]
    fn a_smooth_map_settles_in_a_few_steps() {
        let mut newton = Newton::default();
        let mut y = [1.1, 1.9, -0.9, 0.25, 0.5];
        let mut periods = 0;
        loop {
            let (gy, jacobian) = map(&y);
            let change = (0..3).map(|i| (gy[i] - y[i]).abs()).fold(0.0, f64::max);
            if change < 1e-13 {
                break;
            }
            let step = newton.propose(&y, &gy, &jacobian, &Vector3::zeros());
            if let Some(s) = step {
                assert!(s.left >= change, "{s:?}");
            }
            y = step.map_or(gy, |s| s.next);
            periods += 1;
            assert!(periods <= 6, "plain iteration would take hundreds: {y:?}");
        }
        assert!((y[0] - 1.0).abs() + (y[1] - 2.0).abs() + (y[2] + 1.0).abs() < 1e-12);
        assert!(
            (newton.rate - 0.97).abs() < 0.02,
            "slowest rate {}",
            newton.rate
        );
    }

    #[test]
    fn an_unstable_map_or_an_unsteady_vertical_is_never_stepped() {
        let mut newton = Newton::default();
        let y = [1e-3, 0.0, 0.0, 0.0, 0.0];
        let unstable = Matrix3::from_diagonal(&Vector3::new(-1.2, 0.5, 0.1));
        let gy = [-1.2e-3, 0.0, 0.0, 0.0, 0.0];
        let none = Vector3::zeros();
        assert_eq!(newton.propose(&y, &gy, &unstable, &none), None);
        assert!(newton.rate > 1.19);
        let stable = Matrix3::from_diagonal(&Vector3::new(0.5, 0.5, 0.1));
        let infinite = Matrix3::from_diagonal(&Vector3::new(f64::INFINITY, 0.5, 0.1));
        assert_eq!(newton.propose(&y, &gy, &infinite, &none), None);
        let vertical_moving = [0.5e-3, 0.0, 0.0, 1e-6, 0.0];
        assert_eq!(newton.propose(&y, &vertical_moving, &stable, &none), None);
        let steady = [0.5e-3, 0.0, 0.0, 0.0, 0.0];
        let advance = Vector3::new(2.0, 0.0, 0.0);
        let step = newton
            .propose(&y, &steady, &stable, &advance)
            .expect("a contraction");
        assert!(
            step.next[0].abs() < 1e-18,
            "the fixed point of a linear map: {step:?}"
        );
        // y is 1e-3 from the fixed point, its end 0.5e-3, and the step per period moves by
        // twice that.
        assert!((step.left - 1e-3).abs() < 1e-15, "{step:?}");
    }
}
