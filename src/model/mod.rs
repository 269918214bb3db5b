//! The design of a 2DOF stick-slip microrobot: its parameters with units and allowed ranges,
//! the named designs of the paper, and the settings of the simulation and the optimizer.
//!
//! Every numeric setting has one [`ParamSpec`] in [`PARAMS`]: its preset section and key, unit,
//! allowed range and meaning. Presets, `--set KEY=VALUE`, `evaluate`'s JSON lines, sweeps and the
//! explorer all read and write values through [`Design::get`] / [`Design::set`], so a key means
//! the same thing everywhere and is validated in one place.

pub mod preset;
pub mod text;

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use text::{cut, short_number};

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
    pub population: f64,
    /// Generations to run.
    pub generations: f64,
    /// Probability of mutating each variable.
    pub mutation_rate: f64,
    /// Probability of crossing a pair of parents.
    pub crossover_rate: f64,
    /// Distribution index of SBX crossover.
    pub crossover_eta: f64,
    /// Distribution index of polynomial mutation.
    pub mutation_eta: f64,
    /// Seed of the random generator.
    pub seed: f64,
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

/// Whether a value is any real or must be a whole number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueKind {
    /// Any finite real.
    Real,
    /// A whole number.
    Integer,
}

/// The specification of one numeric key.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// Preset section (`robot`, `drive`, `simulation`, `optimizer`).
    pub section: &'static str,
    /// Key, unique across sections.
    pub key: &'static str,
    /// SI unit as shown to users.
    pub unit: &'static str,
    /// Lower bound.
    pub min: f64,
    /// Whether `min` itself is allowed.
    pub min_inclusive: bool,
    /// Upper bound (inclusive).
    pub max: f64,
    /// Real or whole number.
    pub kind: ValueKind,
    /// One line for help texts and preset comments.
    pub doc: &'static str,
}

impl ParamSpec {
    /// The allowed range in words, e.g. `(0, 1000] kg` or `(0, 1e15] N/m`.
    pub fn range_text(&self) -> String {
        let open = if self.min_inclusive { '[' } else { '(' };
        let max = if self.max.is_infinite() {
            "inf)".to_string()
        } else {
            format!("{}]", short_number(self.max))
        };
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!("{open}{}, {max}{unit}", short_number(self.min))
    }

    /// Checks a value against the range and kind. The error says why, without the location, and
    /// reads on after the key: "`phase` must be a finite number, allowed …".
    pub fn check(&self, value: f64) -> Result<(), String> {
        if !value.is_finite() {
            return Err(format!(
                "must be a finite number, allowed {}",
                self.range_text()
            ));
        }
        let below = if self.min_inclusive {
            value < self.min
        } else {
            value <= self.min
        };
        if below || value > self.max {
            return Err(format!(
                "must lie in {}, got {}",
                self.range_text(),
                short_number(value)
            ));
        }
        if self.kind == ValueKind::Integer && value.fract() != 0.0 {
            return Err(format!(
                "must be a whole number, got {}",
                short_number(value)
            ));
        }
        Ok(())
    }
}

macro_rules! spec {
    ($section:literal, $key:literal, $unit:literal, $min:expr, $incl:expr, $max:expr, $kind:ident, $doc:literal) => {
        ParamSpec {
            section: $section,
            key: $key,
            unit: $unit,
            min: $min,
            min_inclusive: $incl,
            max: $max,
            kind: ValueKind::$kind,
            doc: $doc,
        }
    };
}

/// Every numeric key, in preset order.
pub const PARAMS: &[ParamSpec] = &[
    spec!(
        "robot",
        "main_mass",
        "kg",
        0.010,
        true,
        0.200,
        Real,
        "M, main body resting on the substrate"
    ),
    spec!(
        "robot",
        "horizontal_mass",
        "kg",
        0.002,
        true,
        0.200,
        Real,
        "mh, horizontal auxiliary mass, on the substrate"
    ),
    spec!(
        "robot",
        "vertical_mass",
        "kg",
        0.0005,
        true,
        0.050,
        Real,
        "mv, vertical auxiliary mass on top of M"
    ),
    spec!(
        "robot",
        "stiffness",
        "N/m",
        1e8,
        true,
        1e11,
        Real,
        "k, stiffness of each piezo stack"
    ),
    spec!(
        "robot",
        "damping",
        "N*s/m",
        10.0,
        true,
        1000.0,
        Real,
        "b, damping of each piezo stack"
    ),
    spec!(
        "robot",
        "voltage_coefficient",
        "N/V",
        0.1,
        true,
        10.0,
        Real,
        "kV, force per volt of each stack"
    ),
    spec!(
        "robot",
        "friction_coefficient",
        "",
        0.0,
        true,
        1.5,
        Real,
        "mu, Coulomb friction coefficient at both contacts"
    ),
    spec!(
        "robot",
        "gravity",
        "m/s^2",
        1.0,
        true,
        25.0,
        Real,
        "g, gravitational acceleration"
    ),
    spec!(
        "drive",
        "amplitude",
        "V",
        0.0,
        true,
        200.0,
        Real,
        "V, voltage amplitude of both stacks"
    ),
    spec!(
        "drive",
        "frequency",
        "Hz",
        1e3,
        true,
        5e4,
        Real,
        "f, drive frequency"
    ),
    spec!(
        "drive",
        "phase",
        "rad",
        -100.0,
        true,
        100.0,
        Real,
        "phi = phi_h - phi_v, phase difference (phi_v = 0)"
    ),
    spec!(
        "drive",
        "horizontal_amplitude",
        "V",
        0.0,
        true,
        200.0,
        Real,
        "horizontal stack amplitude, when not `amplitude`"
    ),
    spec!(
        "drive",
        "vertical_amplitude",
        "V",
        0.0,
        true,
        200.0,
        Real,
        "vertical stack amplitude, when not `amplitude`"
    ),
    spec!(
        "simulation",
        "steps_per_cycle",
        "",
        4.0,
        true,
        256.0,
        Real,
        "steps per cycle of the fastest internal mode"
    ),
    spec!(
        "simulation",
        "window_periods",
        "",
        1.0,
        true,
        1e4,
        Integer,
        "whole orbits measured (an orbit is 1 drive period, or 2 after period doubling)"
    ),
    spec!(
        "simulation",
        "settle_tolerance",
        "",
        1e-12,
        true,
        1e-2,
        Real,
        "relative per-period change that counts as steady"
    ),
    spec!(
        "simulation",
        "min_settle_periods",
        "",
        0.0,
        true,
        1e6,
        Integer,
        "drive periods simulated at least before measuring"
    ),
    spec!(
        "simulation",
        "max_settle_periods",
        "",
        1.0,
        true,
        1e6,
        Integer,
        "drive periods after which settling gives up (the evaluation then fails)"
    ),
    spec!(
        "simulation",
        "max_steps",
        "",
        1e3,
        true,
        1e10,
        Integer,
        "work limit: integration steps per run, after which it fails"
    ),
    spec!(
        "simulation",
        "max_events",
        "",
        1e2,
        true,
        1e9,
        Integer,
        "work limit: friction events per run, after which it fails"
    ),
    spec!(
        "simulation",
        "energy_tolerance",
        "",
        1e-9,
        true,
        0.1,
        Real,
        "largest energy-balance residual (share of the input) of an accepted run"
    ),
    spec!(
        "optimizer",
        "population",
        "",
        4.0,
        true,
        1e6,
        Integer,
        "individuals per generation"
    ),
    spec!(
        "optimizer",
        "generations",
        "",
        0.0,
        true,
        1e7,
        Integer,
        "generations to run"
    ),
    spec!(
        "optimizer",
        "mutation_rate",
        "",
        0.0,
        true,
        1.0,
        Real,
        "probability of mutating each variable"
    ),
    spec!(
        "optimizer",
        "crossover_rate",
        "",
        0.0,
        true,
        1.0,
        Real,
        "probability of crossing a pair"
    ),
    spec!(
        "optimizer",
        "crossover_eta",
        "",
        0.0,
        false,
        1e3,
        Real,
        "SBX distribution index"
    ),
    spec!(
        "optimizer",
        "mutation_eta",
        "",
        0.0,
        false,
        1e3,
        Real,
        "polynomial mutation distribution index"
    ),
    spec!(
        "optimizer",
        "seed",
        "",
        0.0,
        true,
        9.007_199_254_740_992e15,
        Integer,
        "random seed"
    ),
    spec!(
        "optimizer",
        "normal_force_margin",
        "N",
        0.0,
        true,
        1e3,
        Real,
        "least N_min an acceptable design keeps (0: up to the edge of lift-off)"
    ),
];

/// Looks up a key, with or without its section (`main_mass` or `robot.main_mass`).
pub fn spec(key: &str) -> Option<&'static ParamSpec> {
    let (section, name) = match key.split_once('.') {
        Some((s, n)) => (Some(s), n),
        None => (None, key),
    };
    PARAMS
        .iter()
        .find(|p| p.key == name && section.is_none_or(|s| s == p.section))
}

/// The keys allowed in a section, for error messages.
pub fn keys_of(section: &str) -> Vec<&'static str> {
    PARAMS
        .iter()
        .filter(|p| p.section == section)
        .map(|p| p.key)
        .collect()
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
            },
            drive: Drive {
                amplitude: 100.0,
                frequency: 9306.0,
                phase: 0.35 * PI,
                horizontal_amplitude: None,
                vertical_amplitude: None,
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
        let spec = spec(key)?;
        let (r, d, s, o) = (&self.robot, &self.drive, &self.simulation, &self.optimizer);
        Some(match spec.key {
            "main_mass" => r.main_mass,
            "horizontal_mass" => r.horizontal_mass,
            "vertical_mass" => r.vertical_mass,
            "stiffness" => r.stiffness,
            "damping" => r.damping,
            "voltage_coefficient" => r.voltage_coefficient,
            "friction_coefficient" => r.friction_coefficient,
            "gravity" => r.gravity,
            "amplitude" => d.amplitude,
            "frequency" => d.frequency,
            "phase" => d.phase,
            "horizontal_amplitude" => return d.horizontal_amplitude,
            "vertical_amplitude" => return d.vertical_amplitude,
            "steps_per_cycle" => s.steps_per_cycle,
            "window_periods" => s.window_periods,
            "settle_tolerance" => s.settle_tolerance,
            "min_settle_periods" => s.min_settle_periods,
            "max_settle_periods" => s.max_settle_periods,
            "max_steps" => s.max_steps,
            "max_events" => s.max_events,
            "energy_tolerance" => s.energy_tolerance,
            "population" => o.population,
            "generations" => o.generations,
            "mutation_rate" => o.mutation_rate,
            "crossover_rate" => o.crossover_rate,
            "crossover_eta" => o.crossover_eta,
            "mutation_eta" => o.mutation_eta,
            "seed" => o.seed,
            "normal_force_margin" => o.normal_force_margin,
            _ => unreachable!("every spec key is matched"),
        })
    }

    /// Sets a key after checking its range; the error names the key and the allowed range.
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), String> {
        let spec = spec(key).ok_or_else(|| unknown_key_message(key))?;
        spec.check(value)
            .map_err(|e| format!("`{}` {e}", spec.key))?;
        let (r, d, s, o) = (
            &mut self.robot,
            &mut self.drive,
            &mut self.simulation,
            &mut self.optimizer,
        );
        let slot: &mut f64 = match spec.key {
            "main_mass" => &mut r.main_mass,
            "horizontal_mass" => &mut r.horizontal_mass,
            "vertical_mass" => &mut r.vertical_mass,
            "stiffness" => &mut r.stiffness,
            "damping" => &mut r.damping,
            "voltage_coefficient" => &mut r.voltage_coefficient,
            "friction_coefficient" => &mut r.friction_coefficient,
            "gravity" => &mut r.gravity,
            "amplitude" => &mut d.amplitude,
            "frequency" => &mut d.frequency,
            "phase" => &mut d.phase,
            "horizontal_amplitude" => d.horizontal_amplitude.insert(value),
            "vertical_amplitude" => d.vertical_amplitude.insert(value),
            "steps_per_cycle" => &mut s.steps_per_cycle,
            "window_periods" => &mut s.window_periods,
            "settle_tolerance" => &mut s.settle_tolerance,
            "min_settle_periods" => &mut s.min_settle_periods,
            "max_settle_periods" => &mut s.max_settle_periods,
            "max_steps" => &mut s.max_steps,
            "max_events" => &mut s.max_events,
            "energy_tolerance" => &mut s.energy_tolerance,
            "population" => &mut o.population,
            "generations" => &mut o.generations,
            "mutation_rate" => &mut o.mutation_rate,
            "crossover_rate" => &mut o.crossover_rate,
            "crossover_eta" => &mut o.crossover_eta,
            "mutation_eta" => &mut o.mutation_eta,
            "seed" => &mut o.seed,
            "normal_force_margin" => &mut o.normal_force_margin,
            _ => unreachable!("every spec key is matched"),
        };
        *slot = value;
        Ok(())
    }

    /// Checks relations between keys that no single range can express.
    pub fn check_consistency(&self) -> Result<(), String> {
        let s = &self.simulation;
        if s.min_settle_periods > s.max_settle_periods {
            return Err(format!(
                "`min_settle_periods` ({}) exceeds `max_settle_periods` ({})",
                s.min_settle_periods, s.max_settle_periods
            ));
        }
        Ok(())
    }

    /// Parses `KEY=VALUE` (as given to `--set`) and applies it. The key is checked before the
    /// value, so a mistyped key is named as such rather than blamed on its value.
    pub fn apply_assignment(&mut self, assignment: &str) -> Result<(), String> {
        let (key, value) = assignment
            .split_once('=')
            .ok_or_else(|| format!("`{}` is not KEY=VALUE", cut(assignment)))?;
        let (key, value) = (key.trim(), value.trim());
        if spec(key).is_none() {
            return Err(unknown_key_message(key));
        }
        let number: f64 = parse_number(value)
            .ok_or_else(|| format!("`{key}`: `{}` is not a number", cut(value)))?;
        self.set(key, number)
    }
}

/// Parses a number, also `pi`-multiples such as `0.35pi` for phases.
pub fn parse_number(text: &str) -> Option<f64> {
    let t = text.trim();
    if let Some(m) = t.strip_suffix("pi").or_else(|| t.strip_suffix('π')) {
        let m = m.trim().trim_end_matches('*');
        let factor = if m.is_empty() {
            1.0
        } else {
            m.parse::<f64>().ok()?
        };
        return Some(factor * PI);
    }
    t.parse().ok()
}

/// The message for a key that is not in [`PARAMS`].
pub fn unknown_key_message(key: &str) -> String {
    let all: Vec<&str> = PARAMS.iter().map(|p| p.key).collect();
    format!("unknown key `{}`; known keys: {}", cut(key), all.join(", "))
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            steps_per_cycle: 6.0,
            window_periods: 1.0,
            settle_tolerance: 1e-5,
            min_settle_periods: 3.0,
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
            population: 400.0,
            generations: 200.0,
            mutation_rate: 0.02,
            crossover_rate: 0.9,
            // Deb et al. (2002) ran NSGA-II with η_c = η_m = 20; pymoo defaults η_c to 15.
            crossover_eta: 20.0,
            mutation_eta: 20.0,
            seed: 1.0,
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
            match p.kind {
                ValueKind::Integer => v.round(),
                ValueKind::Real => v,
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
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), PARAMS.len(), "test values must be distinct");
    }

    #[test]
    fn out_of_range_names_key_and_range() {
        let mut d = Design::table4();
        let e = d.set("main_mass", -1.0).unwrap_err();
        assert!(
            e.contains("main_mass") && e.contains("[0.01, 0.2] kg"),
            "{e}"
        );
        assert!(d.set("friction_coefficient", f64::NAN).is_err());
        assert!(d.set("nonsense", 1.0).unwrap_err().contains("unknown key"));
        assert!(d.set("window_periods", 2.5).unwrap_err().contains("whole"));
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
