//! The drive in the state: each stack's voltage `V = offset + amplitude·w(θ)` as linear
//! functionals of a few entries that evolve on their own, so that a mode stays `ż = A·z` and its
//! steps stay exact whatever the waveform.
//!
//! - A sine or a Fourier series is carried by oscillators, one pair `(cos nωt, sin nωt)` per
//!   harmonic n, shared by both stacks (the horizontal one reads them turned by its phase).
//! - A sawtooth or a trapezoid is a linear forcing between its corners: its unit is the ramp's
//!   value `w` and slope `p` (`ẇ = p`, `ṗ = 0`). At a corner, a scheduled event at a known
//!   time within the period ([`Corner`]), the integrator sets `w` to the corner's value and `p`
//!   to the next segment's slope.
//!
//! Every unit is two entries from [`idx::DRIVE`] on; the state's length is padded to one of a
//! few sizes ([`SIZES`]) that the engine is compiled for. The paper's sine keeps the 9-entry
//! state `[x, ẋ, u, u̇, v, v̇, c, s, 1]` and its numbers to the bit.

use super::system::{idx, Matrix, State};
use crate::model::{Design, Wave, MAX_HARMONICS};
use std::f64::consts::PI;

/// The state lengths the engine is compiled for: 9 (the sine), then room for 2, 3, 5 and 9
/// units (the last holds 8 harmonics and a ramp).
pub const SIZES: [usize; 5] = [9, 11, 13, 17, 25];

/// A corner of a piecewise-linear drive: at `time` (scaled, within the period from a period
/// boundary) the ramp in entries `slot`, `slot + 1` takes `value` and then `slope` (scaled).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Corner {
    /// Scaled time within the period, in [0, period).
    pub time: f64,
    /// The ramp's value entry (its slope is the next).
    pub slot: usize,
    /// w at the corner.
    pub value: f64,
    /// dw/dτ after it (scaled time).
    pub slope: f64,
}

/// How a channel is carried.
#[derive(Clone, Debug, PartialEq)]
enum Form {
    /// No drive (zero amplitude and offset), or a constant (an offset alone).
    Still,
    /// The paper's sine on the first oscillator, with the original formulas (bit-identical).
    Sine,
    /// `Σ aₙ cos nθ + bₙ sin nθ` on the oscillators.
    Harmonics([(f64, f64); MAX_HARMONICS]),
    /// A ramp unit from this entry, with these corners `(θ, w)`.
    Ramp(usize, Vec<(f64, f64)>),
}

/// The drive's units in a state of `dim` entries: what the system matrix, the start, the
/// corners and the forces are built from.
#[derive(Clone, Debug, PartialEq)]
pub struct DrivePlan {
    dim: usize,
    /// Harmonics carried (oscillator pairs from [`idx::DRIVE`]).
    oscillators: usize,
    /// Entries of the ramps' value (the slope follows).
    ramps: Vec<usize>,
    forms: [Form; 2],
    /// Corners of both channels, by time within the period.
    pub corners: Vec<Corner>,
    /// The drive's entries at a period boundary (scaled), from [`idx::DRIVE`] to the constant.
    start: Vec<f64>,
}

/// The highest harmonic with a nonzero coefficient.
fn highest_harmonic(w: &Wave) -> usize {
    w.coefficients()
        .iter()
        .rposition(|(a, b)| *a != 0.0 || *b != 0.0)
        .map_or(0, |n| n + 1)
}

/// The entries a design's drive needs, padded to one of [`SIZES`].
pub fn dimension(design: &Design) -> usize {
    let (oscillators, ramps, nine) = count_units(design);
    let needed = idx::DRIVE + 2 * (oscillators + ramps).max(1) + 1;
    let needed = if needed == 9 && !nine { 11 } else { needed };
    SIZES.into_iter().find(|s| *s >= needed).unwrap_or(25)
}

/// Oscillators and ramps a design's drive needs, and whether 9 entries may hold them: the
/// 9-entry state's fast paths read the vertical drive from `s` alone and the horizontal one
/// from `c`, `s`, with no offset ([`super::system::VERTICAL_TERMS`], the window's probe).
fn count_units(design: &Design) -> (usize, usize, bool) {
    let d = &design.drive;
    if d.is_sine() {
        return (1, 0, true);
    }
    let mut oscillators = 0;
    let mut ramps = 0;
    let mut vertical_reads_s_only = true;
    for (i, (w, amplitude)) in [
        (&d.horizontal_wave, d.horizontal()),
        (&d.vertical_wave, d.vertical()),
    ]
    .into_iter()
    .enumerate()
    {
        if amplitude == 0.0 {
            continue;
        }
        if w.corners().is_some() {
            ramps += 1;
            vertical_reads_s_only &= i == 0;
        } else {
            let n = if w.shape() == crate::model::Shape::Sine {
                1
            } else {
                highest_harmonic(w)
            };
            oscillators = oscillators.max(n);
            if i == 1 {
                let c = w.coefficients();
                vertical_reads_s_only &=
                    w.shape() == crate::model::Shape::Sine || (n <= 1 && c[0].0 == 0.0);
            }
        }
    }
    let no_offsets = d.horizontal_wave.offset() == 0.0 && d.vertical_wave.offset() == 0.0;
    let nine = vertical_reads_s_only && no_offsets && ramps == 0;
    (oscillators, ramps, nine)
}

impl DrivePlan {
    /// The plan of a design's drive in `dim` entries (at least [`dimension`]), with the scaled
    /// time unit `time_unit` (s).
    pub fn new(design: &Design, dim: usize, time_unit: f64) -> Self {
        debug_assert!(dim >= dimension(design), "{dim} < {}", dimension(design));
        let d = &design.drive;
        let (oscillators, ramp_count, _) = count_units(design);
        let mut next = idx::DRIVE + 2 * oscillators;
        let mut ramps = Vec::with_capacity(ramp_count);
        let channels = [
            (&d.horizontal_wave, d.horizontal()),
            (&d.vertical_wave, d.vertical()),
        ];
        let forms = channels.map(|(w, amplitude)| {
            if d.is_sine() {
                return Form::Sine;
            }
            if amplitude == 0.0 {
                return Form::Still;
            }
            match w.corners() {
                Some(corners) => {
                    ramps.push(next);
                    next += 2;
                    Form::Ramp(next - 2, corners)
                }
                None if w.shape() == crate::model::Shape::Sine => {
                    let mut c = [(0.0, 0.0); MAX_HARMONICS];
                    c[0] = (0.0, 1.0);
                    Form::Harmonics(c)
                }
                None => Form::Harmonics(w.coefficients()),
            }
        });
        let mut plan = DrivePlan {
            dim,
            oscillators,
            ramps,
            forms,
            corners: Vec::new(),
            start: Vec::new(),
        };
        plan.schedule(design, time_unit);
        plan
    }

    /// The corners of the ramps in time order, and the drive's entries at a period boundary.
    fn schedule(&mut self, design: &Design, time_unit: f64) {
        let omega = design.drive.omega();
        let period = 2.0 * PI / (omega * time_unit);
        let mut start = vec![0.0; self.dim - idx::DRIVE - 1];
        for n in 0..self.oscillators {
            start[2 * n] = 1.0;
        }
        let phases = [design.drive.phase, 0.0];
        let waves = [&design.drive.horizontal_wave, &design.drive.vertical_wave];
        for ((form, phase), wave) in self.forms.iter().zip(phases).zip(waves) {
            let Form::Ramp(slot, corners) = form else {
                continue;
            };
            for (k, &(theta, value)) in corners.iter().enumerate() {
                let (next_theta, next_value) = corners
                    .get(k + 1)
                    .copied()
                    .unwrap_or((2.0 * PI, corners[0].1));
                let slope = (next_value - value) / (next_theta - theta) * omega * time_unit;
                let at = (theta - phase).rem_euclid(2.0 * PI) / (2.0 * PI) * period;
                self.corners.push(Corner {
                    time: if at >= period { 0.0 } else { at },
                    slot: *slot,
                    value,
                    slope,
                });
            }
            let (w, dw) = wave.value_and_slope(phase);
            start[slot - idx::DRIVE] = w;
            start[slot - idx::DRIVE + 1] = dw * omega * time_unit;
        }
        self.corners.sort_by(|a, b| a.time.total_cmp(&b.time));
        self.start = start;
    }

    /// Whether the drive has corners (a piecewise-linear channel).
    pub fn has_corners(&self) -> bool {
        !self.corners.is_empty()
    }

    /// Whether the horizontal and the vertical channel have corners.
    pub fn corner_channels(&self) -> [bool; 2] {
        self.forms
            .each_ref()
            .map(|form| matches!(form, Form::Ramp(_, corners) if !corners.is_empty()))
    }

    /// Gives the ramps' slope entries their scale: a slope is per unit of time.
    pub fn scale_slopes<const D: usize>(&self, scale: &mut State<D>, time_unit: f64) {
        for &slot in &self.ramps {
            scale[slot + 1] = time_unit;
        }
    }

    /// The drive's rows of the system matrix (SI): each oscillator turns at nω, each ramp's
    /// value moves at its slope.
    pub fn rates<const D: usize>(&self, a: &mut Matrix<D>, omega: f64) {
        for n in 0..self.oscillators {
            let (c, s) = (idx::DRIVE + 2 * n, idx::DRIVE + 2 * n + 1);
            let rate = if n == 0 {
                omega
            } else {
                (n + 1) as f64 * omega
            };
            a[(c, s)] = -rate;
            a[(s, c)] = rate;
        }
        for &slot in &self.ramps {
            a[(slot, slot + 1)] = 1.0;
        }
    }

    /// The drive's entries at a period boundary (scaled) into `z`.
    pub fn at_start(&self, z: &mut [f64]) {
        z[idx::DRIVE..idx::DRIVE + self.start.len()].copy_from_slice(&self.start);
    }

    /// The fastest rate of the drive (rad/s): its highest harmonic.
    pub fn fastest_harmonic(&self) -> usize {
        self.oscillators
    }

    /// The forces kV·Vh and kV·Vv as functionals of the SI state.
    pub fn forces<const D: usize>(&self, design: &Design) -> (State<D>, State<D>) {
        let (r, d) = (&design.robot, &design.drive);
        let kv = r.voltage_coefficient;
        let mut out = [State::<D>::zeros(), State::<D>::zeros()];
        let channels = [
            (d.horizontal(), d.phase, d.horizontal_wave.offset()),
            (d.vertical(), 0.0, d.vertical_wave.offset()),
        ];
        for (i, (f, (amplitude, phase, offset))) in out.iter_mut().zip(channels).enumerate() {
            match &self.forms[i] {
                Form::Still => {}
                // The original formulas of the sine, for its numbers to the bit.
                Form::Sine if i == 0 => {
                    f[idx::S] = kv * amplitude * phase.cos();
                    f[idx::C] = kv * amplitude * phase.sin();
                }
                Form::Sine => f[idx::S] = kv * amplitude,
                Form::Harmonics(coefficients) => {
                    for (n, (a, b)) in coefficients.iter().enumerate().take(self.oscillators) {
                        let (s, c) = ((n + 1) as f64 * phase).sin_cos();
                        f[idx::DRIVE + 2 * n] = kv * amplitude * (a * c + b * s);
                        f[idx::DRIVE + 2 * n + 1] = kv * amplitude * (b * c - a * s);
                    }
                }
                Form::Ramp(slot, _) => f[*slot] = kv * amplitude,
            }
            if offset != 0.0 {
                f[idx::one(D)] = kv * offset;
            }
        }
        (out[0], out[1])
    }
}
