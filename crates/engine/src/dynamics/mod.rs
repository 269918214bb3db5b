//! Exact integration of the stick-slip dynamics.
//!
//! Within a friction mode the motion is `ż = A·z` (see [`system`]), so a step is exactly
//! `z(t+h) = exp(A·h)·z(t)`; the transition matrices of each visited mode are computed once per
//! design. After each step the event functionals (a velocity reaching zero, a load reaching the
//! friction limit, the normal force crossing zero) are checked at the step's ends, at its midpoint
//! when it is there, and on the Hermite cubic through the ends, which catches a double crossing
//! inside the step. A step with an event is redone on the exact Taylor series of the solution,
//! whose root gives the event time to rounding; the step then continues in the new mode. Steps lie
//! on a fixed grid of whole fractions of the drive period, so measurement windows span whole
//! periods exactly.
//!
//! The parts, each in its own module; everything public is re-exported here, so callers name
//! `dynamics::X` whatever file `X` lives in:
//!
//! - [`system`]: the equations of motion, one linear system per friction mode, and the events;
//! - `integrator`: the run on its grid, its stepping loops and mode switches ([`Integrator`]);
//! - `propagator`: a mode's exact steps, its matrices stored by their structure;
//! - `series`: the Taylor series an event step is resolved on, and its event root;
//! - `events`: whether an event may fire in a step, and the first one on a series;
//! - `tangent`: the period map's derivative carried for settling's Newton step ([`Tangent`]);
//! - `steady`: where a run starts ([`Start`]) and the steady state in closed form;
//! - `lift`: the steady state's least normal force for any waveform ([`steady_min_normal_force`]).

pub mod drive;
mod events;
mod integrator;
mod lift;
mod propagator;
mod series;
mod steady;
pub mod system;
mod tangent;

/// Runs `$body` with `$n` a constant: the state length `$dim` (one of [`drive::SIZES`], from
/// [`drive::dimension`]), so that the engine's generic code is compiled once per size and the
/// sine's 9-entry run stays what it was.
#[macro_export]
#[doc(hidden)]
macro_rules! with_size {
    ($dim:expr, $n:ident => $body:expr) => {
        match $dim {
            9 => {
                const $n: usize = 9;
                $body
            }
            11 => {
                const $n: usize = 11;
                $body
            }
            13 => {
                const $n: usize = 13;
                $body
            }
            17 => {
                const $n: usize = 17;
                $body
            }
            _ => {
                const $n: usize = 25;
                $body
            }
        }
    };
}
pub(crate) use with_size;

pub use integrator::{CancelFlag, ChatterError, Integrator, Observer, Segment, SimError};
pub use lift::steady_min_normal_force;
pub use steady::{harmonic_response, steady_guess, Start};
pub use system::{Contact, Mode, State, System};
pub use tangent::Tangent;
