//! The once-per-period state that settling compares ([`Fingerprint`]): velocities, stack
//! deflections and the step per period, relative to the drive's own deflection and velocity
//! scales, so that one tolerance serves every design; and the distance between two of them.
//! Apart from the stopping rules because Newton's and Anderson's steps work in the same units.

use super::anderson::Point;
use crate::dynamics::{system::idx, State, System, Tangent};
use crate::model::Design;
use nalgebra::{Matrix3, Vector3};

/// The once-per-period state that settling compares: velocities, stack deflections and the step
/// per period, relative to the drive's own deflection and velocity scales.
pub(super) struct Fingerprint {
    deflection: f64,
    speed: f64,
}

impl Fingerprint {
    pub(super) fn new<const D: usize>(sys: &System<D>, design: &Design) -> Self {
        let r = &design.robot;
        let drive = r.voltage_coefficient * design.drive.horizontal().max(design.drive.vertical());
        let deflection = (drive / r.stiffness).max(1e-15) * sys.scale[idx::X];
        Fingerprint {
            deflection,
            speed: deflection * sys.omega * sys.time_unit,
        }
    }

    /// The fingerprint of state `z`, a period after the main body stood at `x0`.
    pub(super) fn of<const D: usize>(&self, z: &State<D>, x0: f64) -> [f64; 6] {
        let p = self.point(z);
        [
            p[0],
            p[1],
            p[2],
            p[3],
            p[4],
            (z[idx::X] - x0) / self.deflection,
        ]
    }

    /// The once-per-period state of `z` that the dynamics depends on (x does not).
    pub(super) fn point<const D: usize>(&self, z: &State<D>) -> Point {
        let (d, v) = (self.deflection, self.speed);
        [
            z[idx::XD] / v,
            (z[idx::U] - z[idx::X]) / d,
            z[idx::UD] / v,
            z[idx::V] / d,
            z[idx::VD] / v,
        ]
    }

    /// `z` with its once-per-period state replaced by `p` (x and the drive kept).
    pub(super) fn place<const D: usize>(&self, z: &State<D>, p: &Point) -> State<D> {
        let (d, v) = (self.deflection, self.speed);
        let mut out = *z;
        out[idx::XD] = p[0] * v;
        out[idx::U] = z[idx::X] + p[1] * d;
        out[idx::UD] = p[2] * v;
        out[idx::V] = p[3] * d;
        out[idx::VD] = p[4] * v;
        out
    }

    /// The period map's Jacobian over the points' horizontal entries (ẋ, u − x, u̇), from the
    /// tangent carried through the period.
    /// Also the gradient of the step per period (the fingerprint's last entry).
    pub(super) fn jacobian(&self, t: &Tangent) -> (Matrix3<f64>, Vector3<f64>) {
        let (d, v) = (self.deflection, self.speed);
        let unit = [v, d, v];
        let jacobian = Matrix3::from_fn(|r, c| {
            let col = &t.columns[c];
            let state = [col[idx::XD], col[idx::U] - col[idx::X], col[idx::UD]][r];
            state * unit[c] / unit[r]
        });
        let advance = Vector3::from_fn(|c, _| t.columns[c][idx::X] * unit[c] / d);
        (jacobian, advance)
    }

    /// A fingerprint with its state part replaced by `p`, its step per period kept.
    pub(super) fn with_point(f: &[f64; 6], p: &Point) -> [f64; 6] {
        [p[0], p[1], p[2], p[3], p[4], f[5]]
    }
}

/// The smallest step per period, relative to the stack's stroke, to which [`step_scale`]
/// measures changes of the step relatively: below it, the tolerance on the step per period is
/// this share of the stroke (1e-5 × 1e-4 of the largest stroke per period the region allows,
/// 20 µm at 50 kHz, is 1e-9 m/s of v̄).
const STEP_FLOOR: f64 = 1e-4;

/// What a change of the step per period `step` (relative to the stroke) is measured against:
/// the stroke, or the step itself where it is smaller (down to [`STEP_FLOOR`]). v̄ is the step
/// per period over the period, so its error is the tolerance relative to v̄ itself, not to the
/// stroke: a robot that moves 5e-4 of its stroke a period was called steady 2 % off in v̄ with
/// the state entries well settled.
pub(super) fn step_scale(step: f64) -> f64 {
    step.abs().clamp(STEP_FLOOR, 1.0)
}

/// The largest difference between two fingerprints, the step per period's relative to
/// [`step_scale`] of `a`'s.
pub(super) fn distance(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    let scale = [1.0, 1.0, 1.0, 1.0, 1.0, step_scale(a[5])];
    a.iter()
        .zip(b)
        .zip(scale)
        .map(|((x, y), s)| (x - y).abs() / s)
        .fold(0.0, f64::max)
}
