//! The plain stopping rule's estimate of what is left of a transient ([`Transient`]): from the
//! change of the once-per-period state at one lag, period by period, and the contraction ratios
//! between them. Apart from the settler because it is the rule every method falls back on
//! (period-doubled orbits, after a failed Newton step), and it keeps its own memory.

/// Contraction ratios remembered per lag in [`settle`](super::settle).
const RATIO_MEMORY: usize = 3;

/// The largest contraction ratio per period [`settle`](super::settle) believes of the ratios it measures
/// between periods' changes (a rate known from the Jacobian is believed whatever it is). The
/// remaining transient is estimated as `change·ρ/(1 − ρ)`.
const MAX_RATIO: f64 = 0.99;

/// What is left of a transient, from the change of the fingerprint at one lag, period by period.
#[derive(Clone, Copy)]
pub(super) struct Transient {
    previous_change: f64,
    /// The last few contraction ratios: an oscillating transient (a complex pair of the
    /// once-per-period map) makes single ratios dip, so the largest recent one is the estimate.
    /// Until [`RATIO_MEMORY`] have been measured the rest are 1, the cautious guess.
    ratios: [f64; RATIO_MEMORY],
    measured: usize,
}

impl Default for Transient {
    fn default() -> Self {
        Transient {
            previous_change: f64::INFINITY,
            ratios: [1.0; RATIO_MEMORY],
            measured: 0,
        }
    }
}

impl Transient {
    /// The larger of this period's change and the transient still left after it: shrinking by
    /// a factor ρ per orbit, that is about change·ρ/(1 − ρ), more than `change` when slow.
    /// `floor` is the slowest contraction rate of the map known from elsewhere (the
    /// extrapolation's secant estimate; 0 when none): once known it replaces the cautious
    /// guess of ratios not yet measured. A period that started on a jump says nothing about
    /// the contraction: its ratio is left out.
    pub(super) fn left(&mut self, change: f64, floor: f64, after_jump: bool) -> f64 {
        // The first change has nothing to be a ratio of.
        if !after_jump && self.previous_change.is_finite() {
            self.ratios.rotate_right(1);
            self.ratios[0] = change / self.previous_change;
            self.measured += 1;
        }
        self.previous_change = change;
        let known = if floor > 0.0 {
            self.measured.min(RATIO_MEMORY)
        } else {
            RATIO_MEMORY
        };
        let measured = self.ratios[..known]
            .iter()
            .copied()
            .fold(floor, f64::max)
            .min(MAX_RATIO);
        // A slower rate known from the Jacobian is no guess: it is believed as it is (a drift
        // contracting by 3e-9 a period was called steady 60 % off with the cap), up to 1, where
        // the map does not attract and the plain rule decides on its own.
        let rho = match floor < 1.0 {
            true => measured.max(floor),
            false => measured,
        };
        change.max(change * rho / (1.0 - rho))
    }
}
