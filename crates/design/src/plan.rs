//! The drive planner: for a fixed robot, the excitation (V up to a maximum, f, φ) that reaches a
//! wanted mean velocity with the least friction power and no separation.
//!
//! The search is a grid over f ∈ [5, 20] kHz and φ ∈ [0, 2π) (the whole circle, so that both
//! directions are reachable). At each (f, φ) the amplitude that gives the wanted velocity is found
//! by bisection on V, since v̄ grows with V at fixed f and φ (Figs. 13 and 20); the point counts
//! only if that V does not separate. The best grid point is then refined on a finer local grid.

use rayon::prelude::*;
use std::f64::consts::PI;
use stickslip_engine::dynamics::{Start, State};
use stickslip_engine::metrics::{evaluate, evaluate_keeping_state, Evaluation};
use stickslip_engine::model::Design;

/// Bounds of the planner's search.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Largest amplitude (V).
    pub max_amplitude: f64,
    /// Frequency range (Hz).
    pub frequency: (f64, f64),
    /// Each bisection step on V starts from the previous step's steady state (scaled by the
    /// amplitude ratio) instead of the steady guess; `false` is the `--cold` baseline.
    pub warm: bool,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_amplitude: 160.0,
            frequency: (5e3, 20e3),
            warm: true,
        }
    }
}

/// A drive and what it gives.
#[derive(Clone, Copy, Debug)]
pub struct Drive {
    /// Amplitude (V).
    pub amplitude: f64,
    /// Frequency (Hz).
    pub frequency: f64,
    /// Phase φh − φv (rad).
    pub phase: f64,
    /// Its evaluation.
    pub evaluation: Evaluation,
}

/// The planner's answer.
#[derive(Clone, Debug)]
pub enum Plan {
    /// The least-power drive that reaches the velocity.
    Reached(Drive),
    /// Out of reach: the fastest drive without separation in the wanted direction, if any moves
    /// that way at all.
    OutOfReach(Option<Drive>),
}

/// Grid points in f and φ of the coarse search, and of the local refinement.
const COARSE: (usize, usize) = (16, 36);
const FINE: usize = 7;
/// Bisection steps on V (relative precision 2⁻³⁰).
const BISECTIONS: usize = 30;

/// The base design driven at (V, f, φ) on both stacks; `None` outside the allowed ranges, which
/// the planner then treats as out of reach (never a design outside the verified region).
fn with_drive(base: &Design, amplitude: f64, frequency: f64, phase: f64) -> Option<Design> {
    let mut d = *base;
    d.drive.horizontal_amplitude = None;
    d.drive.vertical_amplitude = None;
    d.set("amplitude", amplitude).ok()?;
    d.set("frequency", frequency).ok()?;
    d.set("phase", phase).ok()?;
    Some(d)
}

fn run(base: &Design, v: f64, f: f64, phi: f64) -> Option<Drive> {
    let e = evaluate(&with_drive(base, v, f, phi)?).ok()?;
    Some(Drive {
        amplitude: v,
        frequency: f,
        phase: phi,
        evaluation: e,
    })
}

/// A steady state at amplitude `amplitude`, to start a neighbouring amplitude from.
type Warm = Option<(f64, State)>;

/// [`run`] from the steady state of a neighbouring amplitude, scaled by the amplitude ratio
/// (the horizontal motion grows about in proportion to V), and returning its own steady state.
fn run_warm(base: &Design, v: f64, f: f64, phi: f64, warm: Warm) -> Option<(Drive, Warm)> {
    let start = match warm {
        Some((from, z)) if from > 0.0 => Start::From(z * (v / from)),
        _ => Start::SteadyGuess,
    };
    let (e, z) = evaluate_keeping_state(&with_drive(base, v, f, phi)?, start).ok()?;
    let drive = Drive {
        amplitude: v,
        frequency: f,
        phase: phi,
        evaluation: e,
    };
    Some((drive, Some((v, z))))
}

/// At (f, φ): the amplitude reaching `target` (signed, m/s) without separation, if any.
fn solve_amplitude(base: &Design, target: f64, f: f64, phi: f64, limits: &Limits) -> Option<Drive> {
    let step = |v: f64, warm: Warm| -> Option<(Drive, Warm)> {
        if limits.warm {
            run_warm(base, v, f, phi, warm)
        } else {
            run(base, v, f, phi).map(|d| (d, None))
        }
    };
    let (top, mut warm) = step(limits.max_amplitude, None)?;
    let reach = |d: &Drive| d.evaluation.mean_velocity * target.signum();
    if reach(&top) < target.abs() {
        return None;
    }
    let (mut lo, mut hi) = (0.0, limits.max_amplitude);
    let mut best = top;
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        let (d, next) = step(mid, warm)?;
        warm = next;
        if reach(&d) >= target.abs() {
            hi = mid;
            best = d;
        } else {
            lo = mid;
        }
    }
    (!best.evaluation.separated).then_some(best)
}

fn grid(
    f_range: (f64, f64),
    phi_range: (f64, f64),
    n_f: usize,
    n_phi: usize,
    wrap_phi: bool,
) -> Vec<(f64, f64)> {
    let mut pts = Vec::with_capacity(n_f * n_phi);
    for i in 0..n_f {
        let f = f_range.0 + (f_range.1 - f_range.0) * i as f64 / (n_f - 1).max(1) as f64;
        for j in 0..n_phi {
            let denom = if wrap_phi { n_phi } else { (n_phi - 1).max(1) } as f64;
            let phi = phi_range.0 + (phi_range.1 - phi_range.0) * j as f64 / denom;
            pts.push((f, phi.rem_euclid(2.0 * PI)));
        }
    }
    pts
}

/// Plans the drive for a signed target velocity (m/s).
pub fn plan(base: &Design, target: f64, limits: &Limits) -> Plan {
    let coarse = grid(limits.frequency, (0.0, 2.0 * PI), COARSE.0, COARSE.1, true);
    let least_power = |candidates: Vec<Option<Drive>>| {
        candidates
            .into_iter()
            .flatten()
            .min_by(|a, b| a.evaluation.mean_power.total_cmp(&b.evaluation.mean_power))
    };
    let solved: Vec<Option<Drive>> = coarse
        .par_iter()
        .map(|&(f, phi)| solve_amplitude(base, target, f, phi, limits))
        .collect();
    let Some(best) = least_power(solved) else {
        return Plan::OutOfReach(fastest(base, target, limits, &coarse));
    };
    // Refine on a local grid one coarse cell wide around the best point.
    let df = (limits.frequency.1 - limits.frequency.0) / (COARSE.0 - 1) as f64;
    let dphi = 2.0 * PI / COARSE.1 as f64;
    let f_range = (
        (best.frequency - df).max(limits.frequency.0),
        (best.frequency + df).min(limits.frequency.1),
    );
    let fine = grid(
        f_range,
        (best.phase - dphi, best.phase + dphi),
        FINE,
        FINE,
        false,
    );
    let refined: Vec<Option<Drive>> = fine
        .par_iter()
        .map(|&(f, phi)| solve_amplitude(base, target, f, phi, limits))
        .chain([Some(best)].into_par_iter())
        .collect();
    Plan::Reached(least_power(refined).expect("the coarse best is among the candidates"))
}

/// The fastest drive without separation in the target's direction, over the grid at any
/// amplitude up to the maximum (N_min falls as V grows, so the largest V that does not separate).
fn fastest(base: &Design, target: f64, limits: &Limits, grid: &[(f64, f64)]) -> Option<Drive> {
    grid.par_iter()
        .filter_map(|&(f, phi)| {
            let mut d = run(base, limits.max_amplitude, f, phi)?;
            if d.evaluation.separated {
                // Largest non-separating amplitude by bisection.
                let (mut lo, mut hi) = (0.0, limits.max_amplitude);
                let mut found = None;
                for _ in 0..20 {
                    let mid = 0.5 * (lo + hi);
                    let m = run(base, mid, f, phi)?;
                    if m.evaluation.separated {
                        hi = mid;
                    } else {
                        lo = mid;
                        found = Some(m);
                    }
                }
                d = found?;
            }
            (d.evaluation.mean_velocity * target.signum() > 0.0).then_some(d)
        })
        .max_by(|a, b| {
            (a.evaluation.mean_velocity * target.signum())
                .total_cmp(&(b.evaluation.mean_velocity * target.signum()))
        })
}

/// A wanted velocity refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Zero, or not finite: no drive moves at it.
    #[error("`{value}`: the velocity must be finite and not zero")]
    NoVelocity {
        /// What was given, as short as it reads exactly.
        value: String,
    },
}

into_string!(PlanError);

/// A wanted velocity (m/s) the planner can aim at: finite and not zero.
pub fn check_velocity(v: f64) -> Result<f64, PlanError> {
    // Finite in the unit it is shown in too (mm/s), so no message prints an infinity.
    let shown = stickslip_engine::model::units::Quantity::Velocity
        .display()
        .from_si(v);
    if !shown.is_finite() || v == 0.0 {
        return Err(PlanError::NoVelocity {
            value: stickslip_engine::model::text::short_number(v),
        });
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warm_bisection_finds_the_cold_amplitude() {
        let d = Design::table4();
        let warm = Limits::default();
        let cold = Limits {
            warm: false,
            ..warm
        };
        let phase = 0.35 * PI;
        let a = solve_amplitude(&d, 5e-5, 9306.0, phase, &warm).unwrap();
        let b = solve_amplitude(&d, 5e-5, 9306.0, phase, &cold).unwrap();
        assert!(
            (a.amplitude - b.amplitude).abs() < 1e-5 * b.amplitude,
            "{} vs {}",
            a.amplitude,
            b.amplitude
        );
        let (va, vb) = (a.evaluation.mean_velocity, b.evaluation.mean_velocity);
        assert!((va - vb).abs() < 1e-5 * vb && va >= 5e-5 && vb >= 5e-5);
    }

    #[test]
    fn a_velocity_to_aim_at_is_finite_and_not_zero() {
        assert_eq!(check_velocity(-5e-5), Ok(-5e-5));
        assert!(check_velocity(0.0)
            .unwrap_err()
            .to_string()
            .contains("not zero"));
        assert!(check_velocity(f64::NAN).is_err());
        assert!(
            check_velocity(1e308).is_err(),
            "1e308 m/s is infinite in mm/s"
        );
    }
}
