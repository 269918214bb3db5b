//! The least normal force of the periodic steady state, for any waveform, without simulating.
//!
//! The normal force on M, `N = M·g − k·v − b·v̇ + kV·Vv = (M + mv)·g + mv·v̈`, reads the
//! vertical motion only, and that is one linear oscillator `mv·v̈ + b·v̇ + k·v = kV·Vv(t) − mv·g`
//! driven by the vertical stack alone: friction and the horizontal motion never enter it. Its
//! periodic response is known exactly (the steady guess's [`super::steady::vertical_periodic`]),
//! so its least N is too: in closed form for the sine, by a search refined to rounding for a
//! Fourier series, and piece by piece for a waveform with corners, where what is left of v
//! beyond a linear forcing's response is free ringing whose least value in a piece is at an end
//! or at its first trough. A robust study counts lift-off on thousands of robots this way
//! (microseconds each), where a simulation costs a tenth of a millisecond.

use super::steady::{harmonic_response, linear_pieces, normal_force_swing, periodic_start, Piece};
use crate::model::{Design, Shape};
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;

/// The least normal force on M over a period of the steady state (N): separation where it is
/// ≤ 0. Equals the simulated window's N_min within the engine's tolerance (tested on samples of
/// every waveform).
pub fn steady_min_normal_force(design: &Design) -> f64 {
    let wave = &design.drive.vertical_wave;
    match wave.corners() {
        None if wave.shape() == Shape::Sine => {
            let (weight, lift, _) = normal_force_swing(design);
            weight - lift
        }
        None => weight(design) + trig_min(&fourier_swing(design)),
        Some(corners) => piecewise_min(design, &corners),
    }
}

/// The weight of M and mv, the normal force's mean.
fn weight(design: &Design) -> f64 {
    (design.robot.main_mass + design.robot.vertical_mass) * design.robot.gravity
}

/// `N − weight = mv·v̈` of a Fourier-series drive as `(cₙ, sₙ)`, `Σ cₙ cos nθ + sₙ sin nθ`
/// with θ = ωt: each harmonic's response, `v̈ = −(nω)²·v`.
fn fourier_swing(design: &Design) -> Vec<(f64, f64)> {
    let (r, d) = (&design.robot, &design.drive);
    let force = r.voltage_coefficient * d.vertical();
    let coefficients = d.vertical_wave.coefficients();
    coefficients
        .iter()
        .enumerate()
        .map(|(n, &(a, b))| {
            let nw = (n + 1) as f64 * d.omega();
            let (gain, lag) = harmonic_response(r.vertical_mass, r.damping, r.stiffness, nw);
            let size = -r.vertical_mass * nw * nw * force * gain;
            let (s, c) = lag.sin_cos();
            (size * (a * c - b * s), size * (a * s + b * c))
        })
        .collect()
}

/// Samples per cycle of the highest harmonic in [`trig_min`]'s search: a trough spans half a
/// cycle at least, so each is bracketed by several samples before Newton's steps refine it.
const TRIG_SAMPLES: usize = 32;

/// The least value over θ of `Σ cₙ cos nθ + sₙ sin nθ` (n from 1): the least of samples, each
/// sampled trough refined by Newton's steps on the derivative within its bracket.
fn trig_min(terms: &[(f64, f64)]) -> f64 {
    let top = terms.iter().rposition(|&(c, s)| c != 0.0 || s != 0.0);
    let Some(top) = top else { return 0.0 };
    let terms = &terms[..=top];
    let count = TRIG_SAMPLES * (top + 1);
    let h = 2.0 * PI / count as f64;
    let values: Vec<f64> = (0..count)
        .map(|i| trig_at(terms, i as f64 * h)[0])
        .collect();
    let mut least = values.iter().fold(f64::INFINITY, |m, v| m.min(*v));
    for i in 0..count {
        let (before, after) = (values[(i + count - 1) % count], values[(i + 1) % count]);
        if values[i] <= before && values[i] <= after {
            least = least.min(refine(terms, i as f64 * h, h));
        }
    }
    least
}

/// The value at a trough near `theta` (within `h` of it) by Newton's steps on the derivative.
fn refine(terms: &[(f64, f64)], theta: f64, h: f64) -> f64 {
    let mut t = theta;
    for _ in 0..20 {
        let [_, slope, curvature] = trig_at(terms, t);
        if curvature <= 0.0 {
            break;
        }
        let next = (t - slope / curvature).clamp(theta - h, theta + h);
        if next == t {
            break;
        }
        t = next;
    }
    trig_at(terms, t)[0]
}

/// The trigonometric sum's value, slope and curvature at θ.
fn trig_at(terms: &[(f64, f64)], theta: f64) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (k, &(c, s)) in terms.iter().enumerate() {
        let n = (k + 1) as f64;
        let (sin, cos) = (n * theta).sin_cos();
        out[0] += c * cos + s * sin;
        out[1] += n * (s * cos - c * sin);
        out[2] -= n * n * (c * cos + s * sin);
    }
    out
}

/// The least N of a waveform with corners: the periodic state at t = 0, then piece by piece
/// the free ringing `v − v_p` (v_p the linear forcing's response), whose `−k·v − b·v̇` is N less
/// the weight.
fn piecewise_min(design: &Design, corners: &[(f64, f64)]) -> f64 {
    let (r, d) = (&design.robot, &design.drive);
    let oscillator = [r.vertical_mass, r.damping, r.stiffness];
    let kv = r.voltage_coefficient;
    let constant = kv * d.vertical_wave.offset() - r.vertical_mass * r.gravity;
    let force = (kv * d.vertical(), 0.0, constant);
    let pieces: Vec<Piece> = linear_pieces(&d.vertical_wave, corners, force, d.omega());
    let free = Ringing::new(oscillator);
    let mut y = periodic_start(oscillator, &pieces, constant, |s| free.transition(s));
    let [_, b, k] = oscillator;
    let mut least = f64::INFINITY;
    for piece in &pieces {
        let ring = y - piece.particular(oscillator, 0.0);
        // N − weight of the ringing and its rate (v̈ = (N − weight)/mv).
        let n0 = -k * ring[0] - b * ring[1];
        let rate = -k * ring[1] - b * n0 / r.vertical_mass;
        least = least.min(free.least(n0, rate, piece.span));
        y = piece.particular(oscillator, piece.span) + free.transition(piece.span) * ring;
    }
    weight(design) + least
}

/// The free motion of `m·q̈ + b·q̇ + k·q = 0` in closed form, for any damping.
#[derive(Clone, Copy, Debug)]
enum Ringing {
    /// `e^{−σs}` times a rotation at ωd.
    Under {
        sigma: f64,
        omega: f64,
        natural: f64,
    },
    /// Two real decays λ₁ > λ₂.
    Over { fast: f64, slow: f64 },
    /// Critically damped: `e^{−σs}` times a line.
    Critical { sigma: f64 },
}

impl Ringing {
    fn new([m, b, k]: [f64; 3]) -> Self {
        let (sigma, natural) = (b / (2.0 * m), k / m);
        let split = sigma * sigma - natural;
        if split < 0.0 {
            Ringing::Under {
                sigma,
                omega: (-split).sqrt(),
                natural,
            }
        } else if split > 0.0 {
            // λ₁ = −σ + √split without cancellation: λ₁·λ₂ = k/m.
            let slow = -sigma - split.sqrt();
            Ringing::Over {
                fast: natural / slow,
                slow,
            }
        } else {
            Ringing::Critical { sigma }
        }
    }

    /// `(q, q̇)` at time `s` from `(q0, q̇0)`.
    fn at(&self, q0: f64, rate0: f64, s: f64) -> [f64; 2] {
        match *self {
            Ringing::Under {
                sigma,
                omega,
                natural,
            } => {
                let (sin, cos) = (omega * s).sin_cos();
                let decay = (-sigma * s).exp();
                [
                    decay * (q0 * cos + (rate0 + sigma * q0) / omega * sin),
                    decay * (rate0 * cos - (natural * q0 + sigma * rate0) / omega * sin),
                ]
            }
            Ringing::Over { fast, slow } => {
                let a = (rate0 - slow * q0) / (fast - slow);
                let (ea, eb) = ((fast * s).exp(), (slow * s).exp());
                [a * ea + (q0 - a) * eb, fast * a * ea + slow * (q0 - a) * eb]
            }
            Ringing::Critical { sigma } => {
                let decay = (-sigma * s).exp();
                let line = rate0 + sigma * q0;
                [decay * (q0 + line * s), decay * (rate0 - sigma * line * s)]
            }
        }
    }

    /// The transition matrix over `s`: its columns the motions from (1, 0) and (0, 1).
    fn transition(&self, s: f64) -> Matrix2<f64> {
        let ([a, c], [b, d]) = (self.at(1.0, 0.0, s), self.at(0.0, 1.0, s));
        Matrix2::from_columns(&[Vector2::new(a, c), Vector2::new(b, d)])
    }

    /// The least value over [0, span] of the free motion from `(q0, q̇0)`: at an end or where
    /// q̇ = 0. q̇ is free motion too; under-damped, it vanishes every half turn of ωd and the
    /// extremes shrink by the same factor each full turn, so the first two stationary points
    /// hold the least interior value; over-damped it vanishes once at most.
    fn least(&self, q0: f64, rate0: f64, span: f64) -> f64 {
        let ends = q0.min(self.at(q0, rate0, span)[0]);
        let stationary: [Option<f64>; 2] = match *self {
            Ringing::Under { sigma, omega, .. } => {
                // q̇ = e^{−σs}(P cos ωd s + Q sin ωd s) = 0 where ωd s = α + π/2 (mod π).
                let (p, q) = (rate0, (self.curvature(q0, rate0) + sigma * rate0) / omega);
                let first = (q.atan2(p) + PI / 2.0).rem_euclid(PI) / omega;
                [Some(first), Some(first + PI / omega)]
            }
            Ringing::Over { fast, slow } => {
                let a = (self.curvature(q0, rate0) - slow * rate0) / (fast - slow);
                let ratio = -(rate0 - a) / a;
                [(ratio > 0.0).then(|| ratio.ln() / (fast - slow)), None]
            }
            Ringing::Critical { sigma } => {
                let line = self.curvature(q0, rate0) + sigma * rate0;
                [(line != 0.0).then(|| -rate0 / line), None]
            }
        };
        stationary
            .into_iter()
            .flatten()
            .filter(|s| *s > 0.0 && *s < span)
            .fold(ends, |m, s| m.min(self.at(q0, rate0, s)[0]))
    }

    /// q̈ of the free motion at `(q, q̇)`: `−(b·q̇ + k·q)/m`.
    fn curvature(&self, q: f64, rate: f64) -> f64 {
        match *self {
            Ringing::Under { sigma, natural, .. } => -2.0 * sigma * rate - natural * q,
            Ringing::Over { fast, slow } => (fast + slow) * rate - fast * slow * q,
            Ringing::Critical { sigma } => -2.0 * sigma * rate - sigma * sigma * q,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form free motion agrees with the matrix exponential the steady guess uses,
    /// under-, over- and critically damped, and so does the periodic state built on it.
    #[test]
    fn the_free_motion_matches_the_matrix_exponential() {
        for (m, b, k) in [
            (0.0036, 150.0, 1.22e10),
            (0.0005, 1000.0, 1e8),
            (1.0, 2.0, 1.0),
        ] {
            let free = Matrix2::new(0.0, 1.0, -k / m, -b / m);
            let ring = Ringing::new([m, b, k]);
            for s in [1e-7, 3e-6, 4e-5] {
                let (a, e) = (ring.transition(s), (free * s).exp());
                let scale = e.abs().max();
                assert!(
                    (a - e).abs().max() < 1e-10 * scale,
                    "{ring:?} at {s}: {a} vs {e}"
                );
            }
        }
    }

    /// The least value of a free motion is the least of a fine sampling of it.
    #[test]
    fn the_least_free_value_is_the_sampled_one() {
        for (m, b, k) in [(0.0036, 150.0, 1.22e10), (0.0005, 1000.0, 1e8)] {
            let ring = Ringing::new([m, b, k]);
            for (q0, rate0) in [(1.0, 0.0), (-0.3, 2e5), (0.2, -5e5), (0.0, 1e4)] {
                let span = 5e-5;
                let sampled = (0..=200_000)
                    .map(|i| ring.at(q0, rate0, span * i as f64 / 200_000.0)[0])
                    .fold(f64::INFINITY, f64::min);
                let least = ring.least(q0, rate0, span);
                assert!(least <= sampled + 1e-12, "{ring:?}: {least} vs {sampled}");
                assert!(sampled - least < 1e-6, "{ring:?}: {least} vs {sampled}");
            }
        }
    }

    /// A Fourier series of the sine alone gives the sine's closed form.
    #[test]
    fn a_fourier_sine_is_the_closed_form() {
        let mut d = Design::table4();
        let sine = steady_min_normal_force(&d);
        d.drive.vertical_wave.shape = Some(Shape::Fourier);
        let fourier = steady_min_normal_force(&d);
        assert!(
            (fourier - sine).abs() < 1e-12 * weight(&d),
            "{fourier} vs {sine}"
        );
    }
}
