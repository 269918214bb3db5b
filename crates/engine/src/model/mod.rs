//! The design of a 2DOF stick-slip microrobot: its parameters with units and allowed ranges,
//! the named designs of the paper, and the settings of the simulation and the optimizer.
//!
//! Every numeric setting has one line in the parameter table [`PARAMS`] (see [`params`]): its
//! section, key, quantity and units, allowed range, kind and accessor. Presets, `--set KEY=VALUE`, `evaluate`'s JSON lines, sweeps and the
//! explorer all read and write values through [`Design::get`] / [`Design::set`], so a key means
//! the same thing everywhere and is validated in one place.

pub mod error;
pub mod params;
pub mod preset;
pub mod text;
pub mod units;

pub use error::{KeyError, UnitError, ValueError};
pub use params::{keys_of, spec, spec_or_error, GivenKeys, ParamSpec, Section, ValueKind, PARAMS};

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The robot's bodies, actuators and contacts (preset section `[robot]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Robot {
    /// M, the main body that rests on the substrate (kg).
    pub main_mass: f64,
    /// mh, the horizontal auxiliary mass on the substrate (kg).
    pub horizontal_mass: f64,
    /// mv, the vertical auxiliary mass on top of M (kg).
    pub vertical_mass: f64,
    /// k, stiffness of each piezo stack (N/m).
    pub stiffness: f64,
    /// b, damping of each piezo stack (N·s/m).
    pub damping: f64,
    /// kV, force per volt of each stack (N/V).
    pub voltage_coefficient: f64,
    /// μ, Coulomb friction coefficient at both contacts.
    pub friction_coefficient: f64,
    /// g (m/s²).
    pub gravity: f64,
    /// C of the horizontal stack (F) when set; unset, [`Robot::capacitance_of_stacks`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizontal_capacitance: Option<f64>,
    /// C of the vertical stack (F) when set; unset, [`Robot::capacitance_of_stacks`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertical_capacitance: Option<f64>,
}

/// The electromechanical coupling factor k33 of soft PZT (PI's PIC151 lists 0.69, Morgan's
/// PZT-5A 0.705): what the default capacitance is derived with (docs/model.md).
pub const COUPLING_FACTOR: f64 = 0.7;

impl Robot {
    /// The capacitance of a stack of stiffness k and force per volt kV, `C = kV²/(k·k33²)`:
    /// a stack's coupling factor is `k33² = F_b·ΔL₀/(C·V²)` with blocking force `F_b = kV·V`
    /// and free stroke `ΔL₀ = kV·V/k` (docs/model.md, "Electrical load").
    pub fn capacitance_of_stacks(&self) -> f64 {
        self.voltage_coefficient * self.voltage_coefficient
            / (self.stiffness * COUPLING_FACTOR * COUPLING_FACTOR)
    }
    /// C of the horizontal stack (F).
    pub fn horizontal_capacitance(&self) -> f64 {
        self.horizontal_capacitance
            .unwrap_or_else(|| self.capacitance_of_stacks())
    }
    /// C of the vertical stack (F).
    pub fn vertical_capacitance(&self) -> f64 {
        self.vertical_capacitance
            .unwrap_or_else(|| self.capacitance_of_stacks())
    }
}

/// The periodic shape `w(θ)` of one stack's drive, `V = offset + amplitude·w(θ)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// `sin θ` (the paper's drive, the default).
    #[default]
    Sine,
    /// A linear rise from −1 to +1 over the rise fraction of the period from θ = 0, then a
    /// linear fall over the rest.
    Sawtooth,
    /// A rise over the rise fraction, +1 for the hold fraction, a fall over the rise
    /// fraction, −1 for the rest.
    Trapezoid,
    /// `Σₙ aₙ cos nθ + bₙ sin nθ`, n ≤ [`MAX_HARMONICS`].
    Fourier,
}

/// Most harmonics of a Fourier drive.
pub const MAX_HARMONICS: usize = 8;

impl Shape {
    /// Every shape, by its code (the number the parameter table holds).
    pub const ALL: [Shape; 4] = [
        Shape::Sine,
        Shape::Sawtooth,
        Shape::Trapezoid,
        Shape::Fourier,
    ];
    /// The names, by code.
    pub const NAMES: [&'static str; 4] = ["sine", "sawtooth", "trapezoid", "fourier"];

    /// The name (`sawtooth`).
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
    /// The shape of a code; a code is checked whole and in range before it is written.
    fn from_code(code: f64) -> Shape {
        Self::ALL[(code.max(0.0) as usize).min(Self::ALL.len() - 1)]
    }
    /// The code of a name, or of the code itself written as a number.
    pub fn parse(text: &str) -> Result<f64, UnitError> {
        if let Some(i) = Self::NAMES
            .iter()
            .position(|n| n.eq_ignore_ascii_case(text))
        {
            return Ok(i as f64);
        }
        text.parse::<f64>().map_err(|_| UnitError::NotAShape {
            text: text.into(),
            allowed: Self::NAMES.join(", "),
        })
    }
    /// The name of a code, for a value shown or written.
    pub fn name_of(code: f64) -> &'static str {
        Self::from_code(code).name()
    }
}

/// One stack's waveform (preset keys `horizontal_shape`, `horizontal_rise`, …): every entry
/// unset by default, which is the paper's sine, so that an existing design is written as it was.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Wave {
    /// The shape; unset is [`Shape::Sine`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<Shape>,
    /// Rise fraction r of the period (sawtooth, trapezoid); unset 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rise: Option<f64>,
    /// Hold fraction h at +1 (trapezoid); unset 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold: Option<f64>,
    /// Offset voltage (V); unset 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// Fourier coefficients aₙ (cos) and bₙ (sin) of n = 1…8; unset 0, except b₁, unset 1 (so
    /// that `fourier` alone is the sine).
    #[serde(default, skip_serializing_if = "no_harmonics")]
    pub harmonics: [[Option<f64>; 2]; MAX_HARMONICS],
}

fn no_harmonics(h: &[[Option<f64>; 2]; MAX_HARMONICS]) -> bool {
    h.iter().flatten().all(Option::is_none)
}

impl Wave {
    /// The shape.
    pub fn shape(&self) -> Shape {
        self.shape.unwrap_or_default()
    }
    /// Whether it is the paper's sine with no offset: the run is then the sine's to the bit.
    pub fn is_plain_sine(&self) -> bool {
        self.shape() == Shape::Sine && self.offset() == 0.0
    }
    /// Rise fraction.
    pub fn rise(&self) -> f64 {
        self.rise.unwrap_or(0.5)
    }
    /// Hold fraction.
    pub fn hold(&self) -> f64 {
        self.hold.unwrap_or(0.0)
    }
    /// Offset (V).
    pub fn offset(&self) -> f64 {
        self.offset.unwrap_or(0.0)
    }
    /// `(aₙ, bₙ)` for n = 1…8.
    pub fn coefficients(&self) -> [(f64, f64); MAX_HARMONICS] {
        std::array::from_fn(|n| {
            let [a, b] = self.harmonics[n];
            (
                a.unwrap_or(0.0),
                b.unwrap_or(if n == 0 { 1.0 } else { 0.0 }),
            )
        })
    }
    /// The corners of a piecewise-linear shape over one period, `(θ, w)` with θ rising in
    /// [0, 2π); `None` for a sine or a Fourier series.
    pub fn corners(&self) -> Option<Vec<(f64, f64)>> {
        let turn = 2.0 * PI;
        let (r, h) = (self.rise(), self.hold());
        match self.shape() {
            Shape::Sine | Shape::Fourier => None,
            Shape::Sawtooth => Some(vec![(0.0, -1.0), (turn * r, 1.0)]),
            Shape::Trapezoid => {
                // A study may cross 2r + h <= 1 (the preset check refuses it): the shape
                // then stays a trapezoid within the period.
                let r = r.min(0.5);
                let h = h.min(1.0 - 2.0 * r);
                let mut c = vec![(0.0, -1.0), (turn * r, 1.0)];
                if h > 0.0 {
                    c.push((turn * (r + h), 1.0));
                }
                if 2.0 * r + h < 1.0 {
                    c.push((turn * (2.0 * r + h), -1.0));
                }
                Some(c)
            }
        }
    }
    /// `w(θ)` and `dw/dθ` (the slope after θ at a corner).
    pub fn value_and_slope(&self, theta: f64) -> (f64, f64) {
        let turn = 2.0 * PI;
        match self.corners() {
            None => {
                let (mut w, mut dw) = (0.0, 0.0);
                for (k, (a, b)) in self.coefficients().into_iter().enumerate() {
                    let n = (k + 1) as f64;
                    let (s, c) = (n * theta).sin_cos();
                    w += a * c + b * s;
                    dw += n * (b * c - a * s);
                }
                (w, dw)
            }
            Some(corners) => {
                let t = theta.rem_euclid(turn);
                let i = corners.iter().rposition(|(c, _)| *c <= t).unwrap_or(0);
                let (t0, w0) = corners[i];
                let (t1, w1) = corners.get(i + 1).copied().unwrap_or((turn, corners[0].1));
                let slope = (w1 - w0) / (t1 - t0);
                (w0 + slope * (t - t0), slope)
            }
        }
    }
}

/// The harmonic excitation of both stacks (preset section `[drive]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Drive {
    /// Shared voltage amplitude V (V).
    pub amplitude: f64,
    /// Drive frequency f (Hz).
    pub frequency: f64,
    /// Phase difference φ = φh − φv (rad); φv = 0.
    pub phase: f64,
    /// Amplitude of the horizontal stack when it differs from `amplitude` (V).
    pub horizontal_amplitude: Option<f64>,
    /// Amplitude of the vertical stack when it differs from `amplitude` (V).
    pub vertical_amplitude: Option<f64>,
    /// The horizontal stack's waveform (the sine unless set).
    #[serde(default, skip_serializing_if = "is_default_wave")]
    pub horizontal_wave: Wave,
    /// The vertical stack's waveform (the sine unless set).
    #[serde(default, skip_serializing_if = "is_default_wave")]
    pub vertical_wave: Wave,
}

fn is_default_wave(w: &Wave) -> bool {
    *w == Wave::default()
}

impl Drive {
    /// Voltage amplitude of the horizontal stack.
    pub fn horizontal(&self) -> f64 {
        self.horizontal_amplitude.unwrap_or(self.amplitude)
    }
    /// Voltage amplitude of the vertical stack.
    pub fn vertical(&self) -> f64 {
        self.vertical_amplitude.unwrap_or(self.amplitude)
    }
    /// Whether both stacks are driven by the paper's sine with no offset.
    pub fn is_sine(&self) -> bool {
        self.horizontal_wave.is_plain_sine() && self.vertical_wave.is_plain_sine()
    }
    /// Angular frequency ω = 2πf (rad/s).
    pub fn omega(&self) -> f64 {
        2.0 * PI * self.frequency
    }
}

/// How a run is measured (preset section `[simulation]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimSettings {
    /// Integration steps per cycle of the fastest horizontal internal mode. The stepping is exact;
    /// this only sets how finely friction events are searched for and power is integrated.
    pub steps_per_cycle: f64,
    /// Whole drive periods in the measurement window.
    pub window_periods: f64,
    /// Relative change of the once-per-period state below which the motion counts as steady.
    pub settle_tolerance: f64,
    /// Drive periods simulated at least before the window starts.
    pub min_settle_periods: f64,
    /// Drive periods after which settling gives up (the evaluation then fails as unsettled).
    pub max_settle_periods: f64,
    /// Work limit: integration steps per run, after which the run fails instead of going on.
    pub max_steps: f64,
    /// Work limit: friction events per run.
    pub max_events: f64,
    /// Largest energy-balance residual, relative to the input, of an accepted evaluation.
    pub energy_tolerance: f64,
}

/// NSGA-II settings (preset section `[optimizer]`), defaults from the paper's Table 3.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OptimizerSettings {
    /// Individuals per generation.
    pub population: usize,
    /// Generations to run.
    pub generations: u64,
    /// Probability of mutating each variable.
    pub mutation_rate: f64,
    /// Probability of crossing a pair of parents.
    pub crossover_rate: f64,
    /// Distribution index of SBX crossover.
    pub crossover_eta: f64,
    /// Distribution index of polynomial mutation.
    pub mutation_eta: f64,
    /// Seed of the random generator.
    pub seed: u64,
    /// Least normal force an acceptable design keeps (N); 0 allows designs at the edge of
    /// lift-off, a positive margin keeps the robot safely on the ground.
    pub normal_force_margin: f64,
}

/// A complete design: robot, drive, and how it is simulated and optimised.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// Bodies, stacks and contacts.
    pub robot: Robot,
    /// Excitation.
    pub drive: Drive,
    /// Measurement settings.
    pub simulation: SimSettings,
    /// Optimizer settings.
    pub optimizer: OptimizerSettings,
}

/// A named design of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Named {
    /// Table 1: the initial design.
    Table1,
    /// Table 4: the optimised design (the built-in default).
    Table4,
    /// Section 6: the fabricated prototype.
    Prototype,
}

impl Design {
    /// The Table 4 design with the defaults of `model.md`.
    pub fn table4() -> Self {
        Design {
            robot: Robot {
                main_mass: 0.050,
                horizontal_mass: 0.0147,
                vertical_mass: 0.0036,
                stiffness: 1.22e10,
                damping: 150.0,
                voltage_coefficient: 2.28,
                friction_coefficient: 0.5,
                gravity: 9.81,
                horizontal_capacitance: None,
                vertical_capacitance: None,
            },
            drive: Drive {
                amplitude: 100.0,
                frequency: 9306.0,
                phase: 0.35 * PI,
                horizontal_amplitude: None,
                vertical_amplitude: None,
                horizontal_wave: Wave::default(),
                vertical_wave: Wave::default(),
            },
            simulation: SimSettings::default(),
            optimizer: OptimizerSettings::default(),
        }
    }

    /// One of the paper's designs.
    pub fn named(which: Named) -> Self {
        let mut d = Self::table4();
        match which {
            Named::Table4 => {}
            Named::Table1 => {
                d.robot.horizontal_mass = 0.030;
                d.robot.vertical_mass = 0.005;
                d.drive.frequency = 7000.0;
                d.drive.phase = PI / 2.0;
            }
            Named::Prototype => {
                d.robot.main_mass = 0.030;
                d.robot.horizontal_mass = 0.035;
                d.robot.vertical_mass = 0.005;
                d.drive.frequency = 6000.0;
                d.drive.phase = PI / 2.0;
            }
        }
        d
    }

    /// The value of a key; `None` for an unknown key or an unset optional amplitude.
    pub fn get(&self, key: &str) -> Option<f64> {
        spec(key)?.get(self)
    }

    /// Sets a key after checking its range; the error names the key and the allowed range.
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), KeyError> {
        spec_or_error(key)?.set(self, value)
    }

    /// The same design with every key that follows another or a default set to the value it
    /// follows (the per-stack amplitudes, the capacitances, each waveform's entries): what a
    /// design sent elsewhere must carry so that no other preset fills them in.
    pub fn resolved(&self) -> Design {
        let mut d = *self;
        d.drive.horizontal_amplitude = Some(d.drive.horizontal());
        d.drive.vertical_amplitude = Some(d.drive.vertical());
        d.robot.horizontal_capacitance = Some(d.robot.horizontal_capacitance());
        d.robot.vertical_capacitance = Some(d.robot.vertical_capacitance());
        for w in [&mut d.drive.horizontal_wave, &mut d.drive.vertical_wave] {
            *w = Wave {
                shape: Some(w.shape()),
                rise: Some(w.rise()),
                hold: Some(w.hold()),
                offset: Some(w.offset()),
                harmonics: w.coefficients().map(|(a, b)| [Some(a), Some(b)]),
            };
        }
        d
    }

    /// Checks relations between keys that no single range can express.
    pub fn check_consistency(&self) -> Result<(), String> {
        for (channel, w) in [
            ("horizontal", &self.drive.horizontal_wave),
            ("vertical", &self.drive.vertical_wave),
        ] {
            if w.shape() == Shape::Trapezoid && 2.0 * w.rise() + w.hold() > 1.0 + 1e-12 {
                return Err(format!(
                    "`{channel}_rise` ({}) twice and `{channel}_hold` ({}) exceed the period: \
                     a trapezoid needs 2·rise + hold <= 1",
                    w.rise(),
                    w.hold()
                ));
            }
        }
        let s = &self.simulation;
        if s.min_settle_periods > s.max_settle_periods {
            return Err(format!(
                "`min_settle_periods` ({}) exceeds `max_settle_periods` ({})",
                s.min_settle_periods, s.max_settle_periods
            ));
        }
        Ok(())
    }

    /// Parses `KEY=VALUE` (as given to `--set`, the value with or without a unit of its key:
    /// `frequency=9.3kHz`, `phase=0.35pi`) and applies it. The key is checked before the value,
    /// so a mistyped key is named as such rather than blamed on its value.
    pub fn apply_assignment(&mut self, assignment: &str) -> Result<(), KeyError> {
        self.apply_assignment_once(assignment, &mut GivenKeys::default())
    }

    /// [`Design::apply_assignment`] for one of several assignments: a key that `given` holds
    /// already, under any of its names, is refused (`--set mu=… --set robot.mu=…`).
    pub fn apply_assignment_once(
        &mut self,
        assignment: &str,
        given: &mut GivenKeys,
    ) -> Result<(), KeyError> {
        let (key, value) = (assignment.split_once('=')).ok_or_else(|| KeyError::NotAssignment {
            text: assignment.to_string(),
        })?;
        let spec = given.add(key.trim())?;
        let number = spec.parse(value)?;
        spec.set(self, number)
    }
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            steps_per_cycle: 6.0,
            window_periods: 1.0,
            settle_tolerance: 1e-5,
            // No floor beyond one period: each stopping rule carries its own evidence. Newton's
            // test bounds the distance left with the period's exact Jacobian, so a warm start
            // already on the steady state stops after the one period that shows it; where
            // Newton has no step, the plain rule takes the contraction rate from the ratios it
            // has measured, counting those it has not as 1 unless a rate is known from Newton's
            // Jacobian or Anderson's secant (`Transient`). (It was 3; README, "Speed".)
            min_settle_periods: 1.0,
            // Lightly damped designs near lift-off and nearly frictionless ones contract slowly:
            // in the verified region some need 120,000 periods (see README, "Verified region").
            max_settle_periods: 200_000.0,
            max_steps: 2e7,
            max_events: 2e6,
            energy_tolerance: 1e-3,
        }
    }
}

impl Default for OptimizerSettings {
    fn default() -> Self {
        OptimizerSettings {
            population: 400,
            generations: 200,
            mutation_rate: 0.02,
            crossover_rate: 0.9,
            // Deb et al. (2002) ran NSGA-II with η_c = η_m = 20; pymoo defaults η_c to 15.
            crossover_eta: 20.0,
            mutation_eta: 20.0,
            seed: 1,
            normal_force_margin: 0.0,
        }
    }
}

impl Default for Design {
    fn default() -> Self {
        Self::table4()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_round_trips_through_get_and_set() {
        // Every key gets its own value before any is read back, so two keys writing one field
        // would fail.
        let value = |i: usize, p: &ParamSpec| {
            let max = p.max.min(p.min.abs().max(1.0) * 1e3);
            let v = p.min + (max - p.min) * (i + 1) as f64 / (PARAMS.len() + 2) as f64;
            if p.kind.is_whole() {
                v.round()
            } else {
                v
            }
        };
        let mut d = Design::table4();
        for (i, p) in PARAMS.iter().enumerate() {
            d.set(p.key, value(i, p)).unwrap();
        }
        let mut seen = Vec::new();
        for (i, p) in PARAMS.iter().enumerate() {
            assert_eq!(d.get(p.key), Some(value(i, p)), "{}", p.key);
            seen.push(value(i, p).to_bits());
        }
        // The two shapes (codes 0 to 3) cannot be told from the other keys by value: each
        // is checked against the other apart.
        let shapes = PARAMS
            .iter()
            .filter(|p| p.quantity == units::Quantity::Shape);
        let shapes: Vec<_> = shapes.map(|p| p.key).collect();
        assert_eq!(shapes, ["horizontal_shape", "vertical_shape"]);
        let mut both = Design::table4();
        both.set(shapes[0], 1.0).unwrap();
        both.set(shapes[1], 2.0).unwrap();
        assert_eq!(both.drive.horizontal_wave.shape, Some(Shape::Sawtooth));
        assert_eq!(both.drive.vertical_wave.shape, Some(Shape::Trapezoid));
        seen.sort_unstable();
        seen.dedup();
        assert!(
            seen.len() >= PARAMS.len() - shapes.len(),
            "test values must be distinct"
        );
    }

    #[test]
    fn out_of_range_names_key_and_range() {
        let mut d = Design::table4();
        let e = d.set("main_mass", -1.0).unwrap_err().to_string();
        assert!(
            e.contains("main_mass") && e.contains("[0.01, 0.2] kg"),
            "{e}"
        );
        assert!(d.set("friction_coefficient", f64::NAN).is_err());
        assert!(d
            .set("nonsense", 1.0)
            .unwrap_err()
            .to_string()
            .contains("unknown key"));
        assert!(d
            .set("window_periods", 2.5)
            .unwrap_err()
            .to_string()
            .contains("whole"));
    }

    #[test]
    fn assignments_accept_pi_multiples_and_sections() {
        let mut d = Design::table4();
        d.apply_assignment("drive.phase=0.5pi").unwrap();
        assert!((d.drive.phase - PI / 2.0).abs() < 1e-15);
        d.apply_assignment("robot.main_mass = 0.03").unwrap();
        assert_eq!(d.robot.main_mass, 0.03);
        assert!(d.apply_assignment("robot.phase=1").is_err());
    }
}
