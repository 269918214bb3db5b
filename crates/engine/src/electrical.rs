//! The stacks' electrical load: each stack a pure capacitor C driven by its voltage V(t), so
//! that its current is `i = C·dV/dt` (no dielectric loss, no amplifier output impedance;
//! docs/model.md, "Electrical load"). The figures depend on the drive alone, not on the
//! motion, and are computed from the waveform in closed form: a piecewise-linear drive's
//! current is constant on each piece, a Fourier series' RMS is Parseval's sum (its peak and
//! its voltage's extremes are found by sampling and Newton's method).

use crate::model::{Design, Shape, Wave};
use std::f64::consts::PI;

/// One stack's voltage and current over a period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Channel {
    /// Largest |i| (A).
    pub peak_current: f64,
    /// RMS of i (A).
    pub rms_current: f64,
    /// RMS of V (V).
    pub rms_voltage: f64,
    /// Least V (V).
    pub min_voltage: f64,
    /// Largest V (V).
    pub max_voltage: f64,
}

/// Both stacks' figures and the apparent power `Σ V_rms·I_rms` (VA).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Load {
    /// The horizontal stack.
    pub horizontal: Channel,
    /// The vertical stack.
    pub vertical: Channel,
    /// Σ V_rms·I_rms of both stacks (VA).
    pub apparent_power: f64,
}

/// The electrical load of a design's drive.
pub fn load(design: &Design) -> Load {
    let (r, d) = (&design.robot, &design.drive);
    let horizontal = channel(
        &d.horizontal_wave,
        d.horizontal(),
        r.horizontal_capacitance(),
        d.omega(),
    );
    let vertical = channel(
        &d.vertical_wave,
        d.vertical(),
        r.vertical_capacitance(),
        d.omega(),
    );
    Load {
        horizontal,
        vertical,
        apparent_power: horizontal.rms_voltage * horizontal.rms_current
            + vertical.rms_voltage * vertical.rms_current,
    }
}

/// One stack's figures: `V = offset + amplitude·w(θ)`, `i = C·amplitude·ω·dw/dθ`.
fn channel(wave: &Wave, amplitude: f64, capacitance: f64, omega: f64) -> Channel {
    let offset = wave.offset();
    let per_slope = capacitance * amplitude * omega;
    let shape = match wave.corners() {
        Some(corners) => piecewise_linear(&corners),
        None if wave.shape() == Shape::Sine => Unit {
            peak_slope: 1.0,
            mean_square_slope: 0.5,
            mean: 0.0,
            mean_square: 0.5,
            low: -1.0,
            high: 1.0,
        },
        None => fourier(&wave.coefficients()),
    };
    let (low, high) = (
        offset + amplitude * shape.low,
        offset + amplitude * shape.high,
    );
    let mean_square = offset * offset
        + 2.0 * offset * amplitude * shape.mean
        + amplitude * amplitude * shape.mean_square;
    Channel {
        peak_current: per_slope.abs() * shape.peak_slope,
        rms_current: per_slope.abs() * shape.mean_square_slope.sqrt(),
        rms_voltage: mean_square.max(0.0).sqrt(),
        min_voltage: low.min(high),
        max_voltage: low.max(high),
    }
}

/// What a waveform `w(θ)` gives the figures: its slope's largest magnitude and mean square
/// (per radian), its mean and mean square, its least and largest value.
struct Unit {
    peak_slope: f64,
    mean_square_slope: f64,
    mean: f64,
    mean_square: f64,
    low: f64,
    high: f64,
}

/// A closed polyline through `corners` (θ rising from 0, back to the first value at 2π): each
/// piece's slope is constant, and its mean square is `(w₀² + w₀w₁ + w₁²)/3`.
fn piecewise_linear(corners: &[(f64, f64)]) -> Unit {
    let turn = 2.0 * PI;
    let mut u = Unit {
        peak_slope: 0.0,
        mean_square_slope: 0.0,
        mean: 0.0,
        mean_square: 0.0,
        low: f64::INFINITY,
        high: f64::NEG_INFINITY,
    };
    for (i, &(t0, w0)) in corners.iter().enumerate() {
        let (t1, w1) = corners.get(i + 1).copied().unwrap_or((turn, corners[0].1));
        let share = (t1 - t0) / turn;
        let slope = (w1 - w0) / (t1 - t0);
        u.peak_slope = u.peak_slope.max(slope.abs());
        u.mean_square_slope += share * slope * slope;
        u.mean += share * (w0 + w1) / 2.0;
        u.mean_square += share * (w0 * w0 + w0 * w1 + w1 * w1) / 3.0;
        u.low = u.low.min(w0);
        u.high = u.high.max(w0);
    }
    u
}

/// A Fourier series `Σ aₙ cos nθ + bₙ sin nθ`: Parseval's sums for the mean squares; the
/// extremes of the value and of the slope from the best of [`SAMPLES_PER_HARMONIC`] samples per
/// harmonic, polished by Newton's method on the next derivative (exact to rounding).
fn fourier(coefficients: &[(f64, f64)]) -> Unit {
    let (mut mean_square, mut mean_square_slope) = (0.0, 0.0);
    for (k, (a, b)) in coefficients.iter().enumerate() {
        let n = (k + 1) as f64;
        mean_square += (a * a + b * b) / 2.0;
        mean_square_slope += n * n * (a * a + b * b) / 2.0;
    }
    let highest = coefficients
        .iter()
        .rposition(|(a, b)| *a != 0.0 || *b != 0.0)
        .map_or(1, |n| n + 1);
    let series = Series {
        coefficients: &coefficients[..highest],
    };
    let samples = SAMPLES_PER_HARMONIC * highest;
    // The samples' derivatives, shared by the four extremes (one `sin_cos` a sample).
    let sampled: Vec<(f64, [f64; ORDERS])> = (0..samples)
        .map(|k| 2.0 * PI * k as f64 / samples as f64)
        .map(|theta| (theta, series.derivatives(theta)))
        .collect();
    let extreme = |order: usize, sign: f64| -> f64 {
        let (mut best, mut top) = (sampled[0], f64::NEG_INFINITY);
        for &(theta, d) in &sampled {
            if sign * d[order] > top {
                (best, top) = ((theta, d), sign * d[order]);
            }
        }
        let (mut theta, mut d) = best;
        for _ in 0..8 {
            let (d1, d2) = (d[order + 1], d[order + 2]);
            if d2 == 0.0 {
                break;
            }
            let next = theta - d1 / d2;
            if (next - best.0).abs() > 2.0 * PI / samples as f64 {
                break;
            }
            (theta, d) = (next, series.derivatives(next));
        }
        sign * (sign * best.1[order]).max(sign * d[order])
    };
    Unit {
        peak_slope: extreme(1, 1.0).max(-extreme(1, -1.0)),
        mean_square_slope,
        mean: 0.0,
        mean_square,
        low: extreme(0, -1.0),
        high: extreme(0, 1.0),
    }
}

/// Samples per harmonic where a Fourier series' extremes are first looked for.
const SAMPLES_PER_HARMONIC: usize = 16;

/// A Fourier series' coefficients `(aₙ, bₙ)`, n from 1.
struct Series<'a> {
    coefficients: &'a [(f64, f64)],
}

impl Series<'_> {
    /// The derivatives of orders 0 to 3 of the series at θ, its harmonics turned from
    /// `(cos θ, sin θ)` by products (one `sin_cos` a call, shared by the orders).
    fn derivatives(&self, theta: f64) -> [f64; ORDERS] {
        let (s1, c1) = theta.sin_cos();
        let (mut c, mut s) = (c1, s1);
        let mut total = [0.0; ORDERS];
        for (k, (a, b)) in self.coefficients.iter().enumerate() {
            let n = (k + 1) as f64;
            // d^order/dθ^order of a·cos nθ + b·sin nθ: the pair turned by order quarter turns.
            let (even, odd) = (a * c + b * s, b * c - a * s);
            let turned = [even, odd, -even, -odd];
            for (order, (t, v)) in total.iter_mut().zip(turned).enumerate() {
                *t += v * n.powi(order as i32);
            }
            (c, s) = (c * c1 - s * s1, s * c1 + c * s1);
        }
        total
    }
}

/// Orders of a Fourier series' derivatives the extremes need: the value's and the slope's, and
/// the two after each for Newton's method.
const ORDERS: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;

    /// A sine's current is C·A·ω at its peak and C·A·ω/√2 in RMS, its voltage ±A (RMS A/√2);
    /// a Fourier series of the sine alone gives the same figures, to the search's accuracy.
    #[test]
    fn a_sine_draws_c_a_omega() {
        let mut d = Design::table4();
        d.robot.horizontal_capacitance = Some(1.8e-6);
        d.drive.vertical_amplitude = Some(60.0);
        let (c, a, w) = (1.8e-6, 100.0, d.drive.omega());
        let l = load(&d);
        assert_eq!(l.horizontal.peak_current, c * a * w);
        assert!((l.horizontal.rms_current - c * a * w / 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(
            (l.horizontal.min_voltage, l.horizontal.max_voltage),
            (-a, a)
        );
        let cv = d.robot.capacitance_of_stacks();
        assert_eq!(l.vertical.peak_current, cv * 60.0 * w);
        let expected = a / 2f64.sqrt() * (c * a * w / 2f64.sqrt())
            + 60.0 / 2f64.sqrt() * (cv * 60.0 * w / 2f64.sqrt());
        assert!((l.apparent_power - expected).abs() < 1e-12 * expected);
        let mut f = d;
        f.drive.horizontal_wave.shape = Some(Shape::Fourier);
        let g = load(&f);
        assert!((g.horizontal.peak_current / l.horizontal.peak_current - 1.0).abs() < 1e-9);
        assert!((g.horizontal.rms_current / l.horizontal.rms_current - 1.0).abs() < 1e-12);
        assert!((g.horizontal.max_voltage - a).abs() < 1e-9);
    }

    /// A Fourier series' peak current and voltage extremes are those a fine scan of the period
    /// finds (to its resolution), and never below them.
    #[test]
    fn a_fourier_series_extremes_are_a_fine_scans() {
        let mut d = Design::table4();
        let w = &mut d.drive.horizontal_wave;
        w.shape = Some(Shape::Fourier);
        w.harmonics[1] = [Some(0.3), Some(-0.2)];
        w.harmonics[2] = [Some(-0.15), Some(0.25)];
        w.harmonics[6] = [Some(0.05), None];
        let l = load(&d).horizontal;
        let (mut high, mut low, mut slope) = (f64::MIN, f64::MAX, 0.0f64);
        for k in 0..200_000 {
            let (v, dv) = d
                .drive
                .horizontal_wave
                .value_and_slope(2.0 * PI * k as f64 / 2e5);
            (high, low, slope) = (high.max(v), low.min(v), slope.max(dv.abs()));
        }
        let (c, a, om) = (d.robot.capacitance_of_stacks(), 100.0, d.drive.omega());
        let peak = l.peak_current / (c * a * om);
        assert!(
            peak >= slope - 1e-12 && peak - slope < 1e-6,
            "{peak} against {slope}"
        );
        assert!(l.max_voltage / a >= high - 1e-12 && l.max_voltage / a - high < 1e-6);
        assert!(l.min_voltage / a <= low + 1e-12 && low - l.min_voltage / a < 1e-6);
    }

    /// A sawtooth of rise r draws C·A·ω·(2/2πr) while it rises and C·A·ω·(2/2π(1−r)) while it
    /// falls; an offset moves the voltages, not the current.
    #[test]
    fn a_sawtooth_draws_its_slopes() {
        let mut d = Design::table4();
        d.drive.horizontal_wave.shape = Some(Shape::Sawtooth);
        d.drive.horizontal_wave.rise = Some(0.9);
        d.drive.horizontal_wave.offset = Some(40.0);
        let (c, a, w) = (d.robot.capacitance_of_stacks(), 100.0, d.drive.omega());
        let l = load(&d);
        let fall = 2.0 / (2.0 * PI * 0.1);
        assert!((l.horizontal.peak_current / (c * a * w * fall) - 1.0).abs() < 1e-12);
        let rise = 2.0 / (2.0 * PI * 0.9);
        let rms = (0.9 * rise * rise + 0.1 * fall * fall).sqrt();
        assert!((l.horizontal.rms_current / (c * a * w * rms) - 1.0).abs() < 1e-12);
        assert_eq!(
            (l.horizontal.min_voltage, l.horizontal.max_voltage),
            (-60.0, 140.0)
        );
        // A triangle's mean square is 1/3.
        let v_rms = (40.0f64 * 40.0 + a * a / 3.0).sqrt();
        assert!((l.horizontal.rms_voltage / v_rms - 1.0).abs() < 1e-12);
    }
}
