//! The drive's voltages over one period, as the V(t) preview draws them: the engine's own
//! waveform of each channel ([`Wave::value_and_slope`]), nothing redefined here.

use super::fields::wave;
use std::f64::consts::PI;
use stickslip_engine::model::{Design, Wave};

/// Evenly spaced points of a preview; a piecewise-linear shape's corners come on top of them,
/// so that its polyline is the waveform itself.
pub const PREVIEW_POINTS: usize = 121;

/// `(t/T, V)` of both channels (horizontal, vertical) over one period from a period boundary:
/// `V = offset + amplitude·w(θ)` at `θ = 2π·t/T + φ`, with `φ_h` the design's phase and
/// `φ_v = 0`, as the engine drives the stacks.
pub fn voltages(design: &Design) -> [Vec<(f64, f64)>; 2] {
    let d = &design.drive;
    let channels = [(d.horizontal(), d.phase), (d.vertical(), 0.0)];
    std::array::from_fn(|c| {
        let (amplitude, phase) = channels[c];
        let w = wave(design, c);
        times(w, phase)
            .into_iter()
            .map(|t| {
                (
                    t,
                    w.offset() + amplitude * w.value_and_slope(2.0 * PI * t + phase).0,
                )
            })
            .collect()
    })
}

/// The preview's times (t/T in [0, 1], ascending): the even ones and the corners of a
/// piecewise-linear shape read with phase `phase`.
fn times(w: &Wave, phase: f64) -> Vec<f64> {
    let n = PREVIEW_POINTS - 1;
    let mut t: Vec<f64> = (0..=n).map(|i| i as f64 / n as f64).collect();
    let corners = w.corners().unwrap_or_default();
    t.extend(
        corners
            .iter()
            .map(|&(theta, _)| (theta - phase).rem_euclid(2.0 * PI) / (2.0 * PI)),
    );
    t.sort_by(f64::total_cmp);
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sine_preview_is_the_papers_drive() {
        let d = Design::table4();
        let [h, v] = voltages(&d);
        for ((t, vh), (_, vv)) in h.iter().zip(&v) {
            let theta = 2.0 * PI * t;
            assert!((vh - 100.0 * (theta + d.drive.phase).sin()).abs() < 1e-9);
            assert!((vv - 100.0 * theta.sin()).abs() < 1e-9);
        }
    }

    #[test]
    fn a_sawtooths_corners_are_points_of_the_preview() {
        let mut d = Design::table4();
        d.set("horizontal_shape", 1.0).unwrap();
        d.set("horizontal_rise", 0.9).unwrap();
        d.set("horizontal_offset", 20.0).unwrap();
        let [h, _] = voltages(&d);
        let lowest = h.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        let highest = h.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        // −1 and +1 at the corners, shifted by the offset.
        assert!((lowest.1 + 80.0).abs() < 1e-9 && (highest.1 - 120.0).abs() < 1e-9);
        // The rise lasts 0.9 of the period: from the −1 corner to the +1 corner.
        assert!(((highest.0 - lowest.0).rem_euclid(1.0) - 0.9).abs() < 1e-12);
    }
}
