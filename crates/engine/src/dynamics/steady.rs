//! Where a run starts ([`Start`]) and the periodic steady state in closed form: the vertical
//! motion and the normal force exactly, the horizontal motion as the steady guess (friction-free
//! relative motion plus the drift friction's momentum balance gives the centre of mass). Kept
//! apart from the integrator: it is physics worked out by hand, not stepping.

use super::system::{idx, State, System};
use crate::model::{Design, Wave};
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;

/// How the run starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// At rest: actuators off until t = 0, mv resting on its stack under gravity.
    Rest,
    /// On the periodic response estimated without settling: the vertical motion exactly, the
    /// horizontal relative motion friction-free, and the drift that friction's momentum
    /// balance gives the centre of mass (README, "How the simulation works"), so that settling
    /// is short.
    SteadyGuess,
    /// From a state in SI units at a drive period boundary (phase zero), such as the steady
    /// state of a neighbouring design ([`crate::metrics::evaluate_keeping_state`]): a warm start
    /// along a sweep. x is put at 0 and the drive and constant entries are set; the vertical
    /// part is taken from the steady guess, which is exact for the new design.
    From(State),
}

/// The steady guess of a design in SI units ([`Start::SteadyGuess`]): what a warm start's
/// deviation is measured from.
pub fn steady_guess(design: &Design) -> State {
    super::with_size!(super::drive::dimension(design), N => {
        let system = System::<N>::new(design);
        system.mechanical_si(&initial_state(&system, design, Start::SteadyGuess))
    })
}

/// The starting state of a run, scaled.
pub(super) fn initial_state<const D: usize>(
    system: &System<D>,
    design: &Design,
    start: Start,
) -> State<D> {
    let si = if design.drive.is_sine() {
        mechanical_start(system, design, start)
    } else {
        mechanical_start_of_any_drive(system, design, start)
    };
    let mut z = State::<D>::zeros();
    z.as_mut_slice()[..idx::DRIVE].copy_from_slice(&si.as_slice()[..idx::DRIVE]);
    let mut z = system.to_scaled(&z);
    system.drive_at_start(&mut z);
    z
}

/// [`mechanical_start`] for a drive other than the sine: the vertical motion exactly periodic
/// ([`vertical_periodic`]), the horizontal one the guess of the sine of the horizontal
/// waveform's fundamental harmonic, shifted by its offset's static deflection.
fn mechanical_start_of_any_drive<const D: usize>(
    system: &System<D>,
    design: &Design,
    start: Start,
) -> State {
    let d = &design.drive;
    let mut equivalent = *design;
    let (a1, b1) = fundamental(&d.horizontal_wave);
    equivalent.drive.horizontal_wave = Wave::default();
    equivalent.drive.vertical_wave = Wave::default();
    equivalent.drive.horizontal_amplitude = Some(d.horizontal() * a1.hypot(b1));
    equivalent.drive.phase = d.phase + a1.atan2(b1);
    // The vertical stack's fundamental, its phase left out (the guess's normal force swings
    // at its size; the vertical motion itself is set exactly below).
    let (a1, b1) = fundamental(&d.vertical_wave);
    equivalent.drive.vertical_amplitude = Some(d.vertical() * a1.hypot(b1));
    let mut si = mechanical_start(system, &equivalent, start);
    if start == Start::Rest {
        return si;
    }
    let (v, vd) = vertical_periodic(design);
    si[idx::V] = v;
    si[idx::VD] = vd;
    if matches!(start, Start::From(_)) {
        return si;
    }
    // The friction-free relative motion of the whole waveform, about the guess's centre.
    let r = &design.robot;
    let [main_share, aux_share] = shares(system, design);
    let centre = main_share * si[idx::XD] + aux_share * si[idx::UD];
    let reduced = system.main_inertia * aux_share;
    let kv = r.voltage_coefficient;
    let force = (
        kv * d.horizontal(),
        d.phase,
        kv * d.horizontal_wave.offset(),
    );
    let oscillator = [reduced, r.damping, r.stiffness];
    let (rel, rel_rate) = periodic_response(oscillator, &d.horizontal_wave, force, d.omega());
    si[idx::X] = -aux_share * rel;
    si[idx::U] = main_share * rel;
    si[idx::XD] = centre - aux_share * rel_rate;
    si[idx::UD] = centre + main_share * rel_rate;
    si
}

/// The vertical motion's exactly periodic state `(v, v̇)` at phase zero under any waveform
/// (SI): `mv·v̈ + b·v̇ + k·v = kV·Vv(t) − mv·g` ([`periodic_response`]).
pub fn vertical_periodic(design: &Design) -> (f64, f64) {
    let (r, d) = (&design.robot, &design.drive);
    let kv = r.voltage_coefficient;
    let oscillator = [r.vertical_mass, r.damping, r.stiffness];
    let constant = kv * d.vertical_wave.offset() - r.vertical_mass * r.gravity;
    let force = (kv * d.vertical(), 0.0, constant);
    periodic_response(oscillator, &d.vertical_wave, force, d.omega())
}

/// The exactly periodic state `(q, q̇)` at t = 0 (SI) of `m·q̈ + b·q̇ + k·q = F·w(ωt + φ) + F₀`,
/// `oscillator` = `[m, b, k]`, `force` = `(F, φ, F₀)`: a sum of harmonic responses for a sine
/// or a Fourier series; for a piecewise-linear waveform the fixed point of the period's affine
/// map, each piece between corners exact (a linear forcing's particular solution plus the free
/// motion's exponential).
pub fn periodic_response(
    oscillator: [f64; 3],
    wave: &Wave,
    (amplitude, phase, constant): (f64, f64, f64),
    w: f64,
) -> (f64, f64) {
    let [m, b, k] = oscillator;
    let Some(corners) = wave.corners() else {
        let (mut q, mut qd) = (constant / k, 0.0);
        let coefficients = match wave.shape() {
            crate::model::Shape::Sine => [(0.0, 1.0)].to_vec(),
            _ => wave.coefficients().to_vec(),
        };
        for (n, (a, bn)) in coefficients.into_iter().enumerate() {
            let nw = (n + 1) as f64 * w;
            let (gain, lag) = harmonic_response(m, b, k, nw);
            let (s, c) = ((n + 1) as f64 * phase - lag).sin_cos();
            q += amplitude * gain * (a * c + bn * s);
            qd += amplitude * gain * nw * (bn * c - a * s);
        }
        return (q, qd);
    };
    let free = Matrix2::new(0.0, 1.0, -k / m, -b / m);
    let pieces = linear_pieces(wave, &corners, (amplitude, phase, constant), w);
    let y = periodic_start([m, b, k], &pieces, constant, |span| (free * span).exp());
    (y[0], y[1])
}

/// One piece of a piecewise-linear forcing between breakpoints: its length (s) and the force
/// `f0 + f1·s` over it, `s` the time from its start.
pub(super) struct Piece {
    pub span: f64,
    pub f0: f64,
    pub f1: f64,
}

impl Piece {
    /// The particular solution `(q, q̇)` of `m·q̈ + b·q̇ + k·q = f0 + f1·s` (a linear forcing's
    /// response is linear): what is left of the motion is free.
    pub fn particular(&self, [_, b, k]: [f64; 3], s: f64) -> Vector2<f64> {
        let (f0, f1) = (self.f0, self.f1);
        Vector2::new((f0 + f1 * s) / k - b * f1 / (k * k), f1 / k)
    }
}

/// The pieces of `amplitude·w(ωt + phase) + constant` over one period from t = 0, between its
/// start, the waveform's corners and its end (empty pieces left out).
pub(super) fn linear_pieces(
    wave: &Wave,
    corners: &[(f64, f64)],
    (amplitude, phase, constant): (f64, f64, f64),
    w: f64,
) -> Vec<Piece> {
    let period = 2.0 * PI / w;
    let mut points: Vec<(f64, f64)> = corners
        .iter()
        .map(|&(theta, value)| ((theta - phase).rem_euclid(2.0 * PI) / w, value))
        .collect();
    let start = wave.value_and_slope(phase).0;
    points.push((0.0, start));
    points.push((period, start));
    points.sort_by(|x, y| x.0.total_cmp(&y.0));
    points
        .windows(2)
        .filter_map(|pair| {
            let [(t0, w0), (t1, w1)] = [pair[0], pair[1]];
            let span = t1 - t0;
            (span > 0.0).then(|| Piece {
                span,
                f0: amplitude * w0 + constant,
                f1: amplitude * (w1 - w0) / span,
            })
        })
        .collect()
}

/// The exactly periodic state `(q, q̇)` at t = 0 under `pieces`: the fixed point of the
/// period's affine map, `step(span)` being the free motion's transition over a piece (the
/// static deflection under `constant` where the map has no fixed point).
pub(super) fn periodic_start(
    oscillator: [f64; 3],
    pieces: &[Piece],
    constant: f64,
    step: impl Fn(f64) -> Matrix2<f64>,
) -> Vector2<f64> {
    // y(T) = map·y(0) + shift, piece by piece.
    let (mut map, mut shift) = (Matrix2::identity(), Vector2::zeros());
    for piece in pieces {
        let step = step(piece.span);
        map = step * map;
        shift = step * (shift - piece.particular(oscillator, 0.0))
            + piece.particular(oscillator, piece.span);
    }
    (Matrix2::identity() - map)
        .try_inverse()
        .map_or(Vector2::new(constant / oscillator[2], 0.0), |inverse| {
            inverse * shift
        })
}

/// The fundamental harmonic `(a₁, b₁)` of a waveform, `w ≈ a₁ cos θ + b₁ sin θ`: for a
/// piecewise-linear one in closed form, each linear piece integrated by parts.
pub fn fundamental(w: &Wave) -> (f64, f64) {
    let Some(corners) = w.corners() else {
        return match w.shape() {
            crate::model::Shape::Sine => (0.0, 1.0),
            _ => w.coefficients()[0],
        };
    };
    let (mut a, mut b) = (0.0, 0.0);
    for (i, &(t0, w0)) in corners.iter().enumerate() {
        let (t1, w1) = corners
            .get(i + 1)
            .copied()
            .unwrap_or((2.0 * PI, corners[0].1));
        let slope = (w1 - w0) / (t1 - t0);
        // ∫ w cos θ = w sin θ + w′ cos θ, ∫ w sin θ = −w cos θ + w′ sin θ.
        let cos_part = |t: f64, v: f64| v * t.sin() + slope * t.cos();
        let sin_part = |t: f64, v: f64| -v * t.cos() + slope * t.sin();
        a += cos_part(t1, w1) - cos_part(t0, w0);
        b += sin_part(t1, w1) - sin_part(t0, w0);
    }
    (a / PI, b / PI)
}

/// The mechanical part of the start of a run with the paper's sine drive (SI, in the 9-entry
/// state, its drive at phase zero). Of `system` it reads the drive frequency and the masses
/// only, which an equivalent sine's system shares.
fn mechanical_start<const D: usize>(system: &System<D>, design: &Design, start: Start) -> State {
    let r = &design.robot;
    let d = &design.drive;
    let mut si = State::zeros();
    si[idx::ONE] = 1.0;
    si[idx::C] = 1.0;
    si[idx::V] = -r.vertical_mass * r.gravity / r.stiffness;
    if start == Start::Rest {
        return si;
    }
    let w = system.omega;
    // Vertical: mv v̈ + b v̇ + k v = kV·Vv·sin ωt − mv g, exactly periodic.
    let (amp, lag) = harmonic_response(r.vertical_mass, r.damping, r.stiffness, w);
    let vv = r.voltage_coefficient * d.vertical();
    si[idx::V] += vv * amp * (-lag).sin();
    si[idx::VD] = vv * amp * w * (-lag).cos();
    if let Start::From(from) = start {
        si[idx::XD] = from[idx::XD];
        si[idx::U] = from[idx::U] - from[idx::X];
        si[idx::UD] = from[idx::UD];
        return si;
    }
    // Horizontal: the friction-free relative motion, and the centre of mass's velocity from
    // friction's momentum balance.
    let [main_share, aux_share] = shares(system, design);
    let h = horizontal_guess(system, design);
    si[idx::X] = -aux_share * h.rel;
    si[idx::U] = main_share * h.rel;
    si[idx::XD] = h.centre - aux_share * h.rel_rate;
    si[idx::UD] = h.centre + main_share * h.rel_rate;
    si
}

/// The shares of the total mass `M + mv + mh` that are M's (with mv) and mh's: with the centre
/// of mass at rest, x moves by −(mh's share) of the relative motion u − x and u by M's.
fn shares<const D: usize>(system: &System<D>, design: &Design) -> [f64; 2] {
    let total = system.main_inertia + design.robot.horizontal_mass;
    [
        system.main_inertia / total,
        design.robot.horizontal_mass / total,
    ]
}

/// Samples per period of the steady guess's momentum balance ([`centre_velocity`]).
const GUESS_SAMPLES: usize = 32;

/// Rounds of that balance after the first: each gives the centre of mass's velocity within the
/// period from the friction forces of the last, then the drift that zeroes their impulse.
const GUESS_ROUNDS: usize = 2;

/// Bisections of each round's drift: to 2⁻¹⁰ of the velocities' range, finer than the
/// estimate's own error (a few hundredths of it).
const GUESS_BISECTIONS: usize = 10;

/// The steady guess's horizontal state at phase zero (SI): the friction-free relative motion
/// `r = u − x` and its rate, and the centre of mass's velocity from [`centre_velocity`].
struct HorizontalGuess {
    rel: f64,
    rel_rate: f64,
    centre: f64,
}

/// The friction-free periodic relative motion of `m_red·r̈ + b·ṙ + k·r = kV·Vh·sin(ωt + φ)`
/// and the drift that friction gives the centre of mass.
fn horizontal_guess<const D: usize>(system: &System<D>, design: &Design) -> HorizontalGuess {
    let (r, d) = (&design.robot, &design.drive);
    let w = d.omega();
    let inertia = system.main_inertia;
    let reduced = inertia * r.horizontal_mass / (inertia + r.horizontal_mass);
    let (amp, lag) = harmonic_response(reduced, r.damping, r.stiffness, w);
    let vh = r.voltage_coefficient * d.horizontal();
    // ṙ(t) = speed·cos(ωt + phase).
    let (speed, phase) = (vh * amp * w, d.phase - lag);
    HorizontalGuess {
        rel: vh * amp * phase.sin(),
        rel_rate: speed * phase.cos(),
        centre: centre_velocity(system, design, speed, phase),
    }
}

/// The centre of mass's velocity at phase zero in the steady state, estimated by the balance of
/// momentum: over a period friction's impulse vanishes. The contacts are taken to slide
/// (friction μN·sgn and μ·mh·g·sgn of their velocities) with the relative motion friction-free
/// (`ṙ = speed·cos(ωt + phase)`) and the exact normal force `N = (M + mv)·g − mv·ω²·a_v` of the
/// periodic vertical motion. The velocities are then the drift c plus each contact's share of
/// ṙ plus the centre of mass's own swing within the period, which friction causes; each round
/// finds the c that zeroes the impulse, then the swing from the friction forces at that c.
/// Without friction there is no drift. The estimate starts settling about four times nearer
/// the steady state than the friction-free guess (test), which saves a period or two.
fn centre_velocity<const D: usize>(
    system: &System<D>,
    design: &Design,
    speed: f64,
    phase: f64,
) -> f64 {
    let mut balance = MomentumBalance::new(system, design, speed, phase);
    let Some(mut c) = balance.zero_impulse_drift() else {
        return 0.0;
    };
    for _ in 0..GUESS_ROUNDS {
        balance.swing_at(c);
        let Some(next) = balance.zero_impulse_drift() else {
            break;
        };
        c = next;
    }
    c + balance.swing
}

// The impulse is summed in four lanes.
const _: () = assert!(GUESS_SAMPLES.is_multiple_of(4));

/// [`centre_velocity`]'s balance, sampled at [`GUESS_SAMPLES`] instants of a period from phase
/// zero.
struct MomentumBalance {
    /// Each contact's share of ṙ at the samples (M's, mh's).
    shares: [[f64; GUESS_SAMPLES]; 2],
    /// The contacts' velocities less the drift: their shares plus the centre of mass's swing
    /// within the period (zero on average).
    offsets: [[f64; GUESS_SAMPLES]; 2],
    /// The swing at phase zero.
    swing: f64,
    /// The friction limit μN at M at the samples (zero while lifted), and mh's.
    limit: [f64; GUESS_SAMPLES],
    aux_limit: f64,
    /// The time between samples over the total mass: a force's change of the swing.
    dt_per_mass: f64,
    friction: bool,
}

impl MomentumBalance {
    fn new<const D: usize>(system: &System<D>, design: &Design, speed: f64, phase: f64) -> Self {
        const N: usize = GUESS_SAMPLES;
        let r = &design.robot;
        let [main_share, aux_share] = shares(system, design);
        let total = system.main_inertia + r.horizontal_mass;
        let (weight, lift, lambda) = normal_force_swing(design);
        let mut balance = MomentumBalance {
            shares: [[0.0; N]; 2],
            offsets: [[0.0; N]; 2],
            swing: 0.0,
            limit: [0.0; N],
            aux_limit: r.friction_coefficient * r.horizontal_mass * r.gravity,
            dt_per_mass: 2.0 * std::f64::consts::PI / (system.omega * N as f64) / total,
            friction: r.friction_coefficient > 0.0,
        };
        // cos(ωt + phase) and sin(ωt − λ) at the samples, turned sample by sample.
        let turn = (2.0 * std::f64::consts::PI / N as f64).sin_cos();
        let rotate = |(s, c): (f64, f64)| (s * turn.1 + c * turn.0, c * turn.1 - s * turn.0);
        let (mut relative, mut vertical) = (phase.sin_cos(), (-lambda).sin_cos());
        for k in 0..N {
            let rate = speed * relative.1;
            balance.shares[0][k] = -aux_share * rate;
            balance.shares[1][k] = main_share * rate;
            balance.limit[k] = r.friction_coefficient * (weight - lift * vertical.0).max(0.0);
            (relative, vertical) = (rotate(relative), rotate(vertical));
        }
        balance.offsets = balance.shares;
        balance
    }

    /// The drift that zeroes friction's impulse (a weighted median of the offsets, by bisection:
    /// the impulse falls as the drift grows), or `None` without friction or a finite range.
    fn zero_impulse_drift(&self) -> Option<f64> {
        let [p, q] = &self.offsets;
        let bound = p.iter().chain(q).fold(0.0f64, |m, v| m.max(v.abs()));
        if !(self.friction && bound > 0.0 && bound.is_finite()) {
            return None;
        }
        // Summed in four lanes, each term a sign copy: the compiler vectorises it.
        let impulse = |c: f64| {
            let mut lanes = [0.0; 4];
            for k in (0..GUESS_SAMPLES).step_by(4) {
                for (l, lane) in lanes.iter_mut().enumerate() {
                    *lane += friction(c + p[k + l], self.limit[k + l])
                        + friction(c + q[k + l], self.aux_limit);
                }
            }
            (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
        };
        let (mut lo, mut hi) = (-bound, bound);
        for _ in 0..GUESS_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            (lo, hi) = if impulse(mid) > 0.0 {
                (mid, hi)
            } else {
                (lo, mid)
            };
        }
        Some(0.5 * (lo + hi))
    }

    /// The swing that the friction forces at drift `c` give the centre of mass: their integral
    /// over the period, less its mean.
    fn swing_at(&mut self, c: f64) {
        let [p, q] = &self.offsets;
        let mut next = [0.0; GUESS_SAMPLES];
        for k in 1..GUESS_SAMPLES {
            let force =
                friction(c + p[k - 1], self.limit[k - 1]) + friction(c + q[k - 1], self.aux_limit);
            next[k] = next[k - 1] + force * self.dt_per_mass;
        }
        let mean = next.iter().sum::<f64>() / GUESS_SAMPLES as f64;
        for k in 0..GUESS_SAMPLES {
            for (offset, share) in self.offsets.iter_mut().zip(&self.shares) {
                offset[k] = share[k] + (next[k] - mean);
            }
        }
        self.swing = next[0] - mean;
    }
}

/// Kinetic friction of limit `limit` on a contact sliding at `velocity`.
fn friction(velocity: f64, limit: f64) -> f64 {
    limit.copysign(-velocity)
}

/// Gain and phase lag of `m q̈ + b q̇ + k q = sin ωt`: `q = gain·sin(ωt − lag)`.
pub fn harmonic_response(mass: f64, damping: f64, stiffness: f64, omega: f64) -> (f64, f64) {
    let re = stiffness - mass * omega * omega;
    let im = damping * omega;
    (1.0 / re.hypot(im), im.atan2(re))
}

/// The normal force on M in the periodic vertical motion, `N = weight − lift·sin(ωt − lag)`
/// (the weight of M and mv, less mv's inertia force): `(weight, lift, lag)`. For the sine
/// (an offset changes only the static deflection, not N).
pub(super) fn normal_force_swing(design: &Design) -> (f64, f64, f64) {
    let r = &design.robot;
    let w = design.drive.omega();
    let (gain, lag) = harmonic_response(r.vertical_mass, r.damping, r.stiffness, w);
    let weight = (r.main_mass + r.vertical_mass) * r.gravity;
    let lift = r.vertical_mass * w * w * r.voltage_coefficient * design.drive.vertical() * gain;
    (weight, lift, lag)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Integrator;

    /// The drift puts the steady guess about four times nearer the steady state than the
    /// friction-free motion (the centre of mass at rest) on 100 box designs, in the drive's own
    /// velocity scale, and nearer for most of them.
    #[test]
    fn the_drift_starts_settling_nearer_the_steady_state() {
        let (mut nearer, mut with_drift, mut without) = (0, 0.0, 0.0);
        let designs = crate::fixtures::paper_box(100, 9);
        for design in &designs {
            let r = &design.robot;
            let integ = Integrator::new(design, Start::SteadyGuess);
            let guess = integ.system().to_si(integ.state());
            let (_, steady) = crate::metrics::evaluate_keeping_state(design, Start::SteadyGuess)
                .expect("box designs settle");
            let scale = r.voltage_coefficient * design.drive.horizontal() / r.stiffness
                * design.drive.omega();
            let inertia = integ.system().main_inertia;
            let centre = (inertia * guess[idx::XD] + r.horizontal_mass * guess[idx::UD])
                / (inertia + r.horizontal_mass);
            let off = |shift: f64| {
                (guess[idx::XD] - shift - steady[idx::XD])
                    .hypot(guess[idx::UD] - shift - steady[idx::UD])
                    / scale
            };
            let (a, b) = (off(0.0), off(centre));
            nearer += usize::from(a < b);
            (with_drift, without) = (with_drift + a, without + b);
        }
        assert!(with_drift < without / 3.0, "{with_drift} against {without}");
        assert!(nearer >= 80, "nearer for {nearer} of 100");
    }
}
