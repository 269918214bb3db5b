//! The parameter table: one line per preset key, from which every lookup, range check, unit,
//! label and accessor is derived (presets, `--set`, `evaluate`'s JSON, sweeps, the explorer's
//! fields, the reports).

use super::error::{KeyError, ValueError};
use super::text::short_number;
use super::units::{Quantity, Unit};
use super::Design;

/// A preset section.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Section {
    /// `[robot]`: bodies, stacks, contacts.
    Robot,
    /// `[drive]`: the excitation.
    Drive,
    /// `[simulation]`: how a run is measured.
    Simulation,
    /// `[optimizer]`: NSGA-II settings.
    Optimizer,
}

impl Section {
    /// Every section, in preset order.
    pub const ALL: [Section; 4] = [
        Section::Robot,
        Section::Drive,
        Section::Simulation,
        Section::Optimizer,
    ];

    /// The name in a preset (`robot`).
    pub const fn name(self) -> &'static str {
        match self {
            Section::Robot => "robot",
            Section::Drive => "drive",
            Section::Simulation => "simulation",
            Section::Optimizer => "optimizer",
        }
    }

    /// The section of a name, if it is one.
    pub fn from_name(name: &str) -> Option<Section> {
        Section::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Whether its keys describe the robot or its drive (rather than how it is computed).
    pub const fn is_design(self) -> bool {
        matches!(self, Section::Robot | Section::Drive)
    }
}

impl std::fmt::Display for Section {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What values a key takes and how it is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueKind {
    /// Any finite real.
    Real,
    /// A whole number held as a real (a limit that enters real arithmetic).
    Integer,
    /// A whole number held as an integer (population, generations).
    Count,
    /// A random seed, held as an unsigned integer.
    Seed,
}

impl ValueKind {
    /// Whether the value must be whole.
    pub const fn is_whole(self) -> bool {
        !matches!(self, ValueKind::Real)
    }
}

/// The specification of one numeric key.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    /// Preset section.
    pub section: Section,
    /// Key, unique across sections.
    pub key: &'static str,
    /// Short symbol for screens and plots (`mh`, `f`, `phi`).
    pub label: &'static str,
    /// What it measures, and so its units.
    pub quantity: Quantity,
    /// SI unit, as in files (empty for a pure number).
    pub unit: &'static str,
    /// Lower bound.
    pub min: f64,
    /// Whether `min` itself is allowed.
    pub min_inclusive: bool,
    /// Upper bound (inclusive).
    pub max: f64,
    /// Real or whole, and how it is held.
    pub kind: ValueKind,
    /// One line for help texts and preset comments.
    pub doc: &'static str,
    read: fn(&Design) -> Option<f64>,
    write: fn(&mut Design, f64),
}

/// Keys are unique, so a key is its line.
impl PartialEq for ParamSpec {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}

/// A field of [`Design`] that a key reads and writes as an f64.
trait Slot {
    fn read(&self) -> Option<f64>;
    fn write(&mut self, v: f64);
}

impl Slot for f64 {
    fn read(&self) -> Option<f64> {
        Some(*self)
    }
    fn write(&mut self, v: f64) {
        *self = v;
    }
}

/// An optional amplitude: unset reads as `None`; setting it sets it.
impl Slot for Option<f64> {
    fn read(&self) -> Option<f64> {
        *self
    }
    fn write(&mut self, v: f64) {
        *self = Some(v);
    }
}

/// An optional shape, held in the table as its code ([`super::Shape::ALL`]).
impl Slot for Option<super::Shape> {
    fn read(&self) -> Option<f64> {
        self.map(|s| s as usize as f64)
    }
    fn write(&mut self, v: f64) {
        *self = Some(super::Shape::ALL[(v.max(0.0) as usize).min(3)]);
    }
}

// Counts and seeds are checked whole and in range (≤ 2^53) before they are written, so the
// conversions are exact.
impl Slot for usize {
    fn read(&self) -> Option<f64> {
        Some(*self as f64)
    }
    fn write(&mut self, v: f64) {
        *self = v as usize;
    }
}

impl Slot for u64 {
    fn read(&self) -> Option<f64> {
        Some(*self as f64)
    }
    fn write(&mut self, v: f64) {
        *self = v as u64;
    }
}

macro_rules! section {
    (robot) => {
        Section::Robot
    };
    (drive) => {
        Section::Drive
    };
    (simulation) => {
        Section::Simulation
    };
    (optimizer) => {
        Section::Optimizer
    };
}

/// One table line: `section.field, label, quantity, [min, max] (or above[min, max] for an
/// open lower bound), kind, doc`.
macro_rules! param {
    ($sec:ident . $field:ident, $label:literal, $q:ident, [$min:expr, $max:expr], $kind:ident, $doc:literal) => {
        param!(@ $sec.$field, $label, $q, $min, true, $max, $kind, $doc)
    };
    ($sec:ident . $field:ident, $label:literal, $q:ident, above[$min:expr, $max:expr], $kind:ident, $doc:literal) => {
        param!(@ $sec.$field, $label, $q, $min, false, $max, $kind, $doc)
    };
    (@ $sec:ident . $field:ident, $label:literal, $q:ident, $min:expr, $incl:expr, $max:expr, $kind:ident, $doc:literal) => {
        ParamSpec {
            section: section!($sec),
            key: stringify!($field),
            label: $label,
            quantity: Quantity::$q,
            unit: Quantity::$q.si(),
            min: $min,
            min_inclusive: $incl,
            max: $max,
            kind: ValueKind::$kind,
            doc: $doc,
            read: |d: &Design| Slot::read(&d.$sec.$field),
            write: |d: &mut Design, v: f64| Slot::write(&mut d.$sec.$field, v),
        }
    };
}

/// A table line of a field reached by a path (`drive.horizontal_wave.rise`): `key, |d| place,
/// label, quantity, [min, max] (or above[min, max]), kind, doc`.
macro_rules! param_at {
    ($key:literal, |$d:ident| $place:expr, $label:literal, $q:ident, [$min:expr, $max:expr], $kind:ident, $doc:literal) => {
        ParamSpec {
            section: Section::Drive,
            key: $key,
            label: $label,
            quantity: Quantity::$q,
            unit: Quantity::$q.si(),
            min: $min,
            min_inclusive: true,
            max: $max,
            kind: ValueKind::$kind,
            doc: $doc,
            read: |$d: &Design| Slot::read(&$place),
            write: |$d: &mut Design, v: f64| Slot::write(&mut $place, v),
        }
    };
}

/// Largest seed: every whole number up to it is exact as an f64.
const MAX_SEED: f64 = 9.007_199_254_740_992e15;

/// Every numeric key, in preset order.
#[rustfmt::skip]
pub const PARAMS: &[ParamSpec] = &[
    param!(robot.main_mass, "M", Mass, [0.010, 0.200], Real, "M, main body resting on the substrate"),
    param!(robot.horizontal_mass, "mh", Mass, [0.002, 0.200], Real, "mh, horizontal auxiliary mass, on the substrate"),
    param!(robot.vertical_mass, "mv", Mass, [0.0005, 0.050], Real, "mv, vertical auxiliary mass on top of M"),
    param!(robot.stiffness, "k", Stiffness, [1e8, 1e11], Real, "k, stiffness of each piezo stack"),
    param!(robot.damping, "b", Damping, [10.0, 1000.0], Real, "b, damping of each piezo stack"),
    param!(robot.voltage_coefficient, "kV", ForcePerVolt, [0.1, 10.0], Real, "kV, force per volt of each stack"),
    param!(robot.friction_coefficient, "mu", Number, [1e-4, 1.5], Real, "mu, Coulomb friction coefficient at both contacts"),
    param!(robot.gravity, "g", Acceleration, [1.0, 25.0], Real, "g, gravitational acceleration"),
    param!(robot.horizontal_capacitance, "Ch", Capacitance, above[0.0, 1e-3], Real, "capacitance of the horizontal stack (unset: kV^2/(k*0.49), docs/model.md)"),
    param!(robot.vertical_capacitance, "Cv", Capacitance, above[0.0, 1e-3], Real, "capacitance of the vertical stack (unset: kV^2/(k*0.49), docs/model.md)"),
    param!(drive.amplitude, "V", Voltage, [0.0, 200.0], Real, "V, voltage amplitude of both stacks"),
    param!(drive.frequency, "f", Frequency, [1e3, 5e4], Real, "f, drive frequency"),
    param!(drive.phase, "phi", Angle, [-100.0, 100.0], Real, "phi = phi_h - phi_v, phase difference (phi_v = 0)"),
    param!(drive.horizontal_amplitude, "Vh", Voltage, [0.0, 200.0], Real, "horizontal stack amplitude, when not `amplitude`"),
    param!(drive.vertical_amplitude, "Vv", Voltage, [0.0, 200.0], Real, "vertical stack amplitude, when not `amplitude`"),
    param_at!("horizontal_shape", |d| d.drive.horizontal_wave.shape, "shape_h", Shape, [0.0, 3.0], Integer, "horizontal waveform: sine (default), sawtooth, trapezoid or fourier"),
    param_at!("horizontal_rise", |d| d.drive.horizontal_wave.rise, "rise_h", Number, [0.01, 0.99], Real, "horizontal sawtooth/trapezoid: rise fraction of the period (unset 0.5)"),
    param_at!("horizontal_hold", |d| d.drive.horizontal_wave.hold, "hold_h", Number, [0.0, 0.98], Real, "horizontal trapezoid: fraction of the period held at +1 (unset 0)"),
    param_at!("horizontal_offset", |d| d.drive.horizontal_wave.offset, "Voff_h", Voltage, [-200.0, 200.0], Real, "horizontal stack: offset voltage added to the waveform (unset 0)"),
    param_at!("horizontal_a1", |d| d.drive.horizontal_wave.harmonics[0][0], "a1h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of cos 1theta (unset 0)"),
    param_at!("horizontal_b1", |d| d.drive.horizontal_wave.harmonics[0][1], "b1h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of sin 1theta (unset 1)"),
    param_at!("horizontal_a2", |d| d.drive.horizontal_wave.harmonics[1][0], "a2h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of cos 2theta (unset 0)"),
    param_at!("horizontal_b2", |d| d.drive.horizontal_wave.harmonics[1][1], "b2h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of sin 2theta (unset 0)"),
    param_at!("horizontal_a3", |d| d.drive.horizontal_wave.harmonics[2][0], "a3h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of cos 3theta (unset 0)"),
    param_at!("horizontal_b3", |d| d.drive.horizontal_wave.harmonics[2][1], "b3h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of sin 3theta (unset 0)"),
    param_at!("horizontal_a4", |d| d.drive.horizontal_wave.harmonics[3][0], "a4h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of cos 4theta (unset 0)"),
    param_at!("horizontal_b4", |d| d.drive.horizontal_wave.harmonics[3][1], "b4h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of sin 4theta (unset 0)"),
    param_at!("horizontal_a5", |d| d.drive.horizontal_wave.harmonics[4][0], "a5h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of cos 5theta (unset 0)"),
    param_at!("horizontal_b5", |d| d.drive.horizontal_wave.harmonics[4][1], "b5h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of sin 5theta (unset 0)"),
    param_at!("horizontal_a6", |d| d.drive.horizontal_wave.harmonics[5][0], "a6h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of cos 6theta (unset 0)"),
    param_at!("horizontal_b6", |d| d.drive.horizontal_wave.harmonics[5][1], "b6h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of sin 6theta (unset 0)"),
    param_at!("horizontal_a7", |d| d.drive.horizontal_wave.harmonics[6][0], "a7h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of cos 7theta (unset 0)"),
    param_at!("horizontal_b7", |d| d.drive.horizontal_wave.harmonics[6][1], "b7h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of sin 7theta (unset 0)"),
    param_at!("horizontal_a8", |d| d.drive.horizontal_wave.harmonics[7][0], "a8h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of cos 8theta (unset 0)"),
    param_at!("horizontal_b8", |d| d.drive.horizontal_wave.harmonics[7][1], "b8h", Number, [-10.0, 10.0], Real, "horizontal fourier drive: coefficient of sin 8theta (unset 0)"),
    param_at!("vertical_shape", |d| d.drive.vertical_wave.shape, "shape_v", Shape, [0.0, 3.0], Integer, "vertical waveform: sine (default), sawtooth, trapezoid or fourier"),
    param_at!("vertical_rise", |d| d.drive.vertical_wave.rise, "rise_v", Number, [0.01, 0.99], Real, "vertical sawtooth/trapezoid: rise fraction of the period (unset 0.5)"),
    param_at!("vertical_hold", |d| d.drive.vertical_wave.hold, "hold_v", Number, [0.0, 0.98], Real, "vertical trapezoid: fraction of the period held at +1 (unset 0)"),
    param_at!("vertical_offset", |d| d.drive.vertical_wave.offset, "Voff_v", Voltage, [-200.0, 200.0], Real, "vertical stack: offset voltage added to the waveform (unset 0)"),
    param_at!("vertical_a1", |d| d.drive.vertical_wave.harmonics[0][0], "a1v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of cos 1theta (unset 0)"),
    param_at!("vertical_b1", |d| d.drive.vertical_wave.harmonics[0][1], "b1v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of sin 1theta (unset 1)"),
    param_at!("vertical_a2", |d| d.drive.vertical_wave.harmonics[1][0], "a2v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of cos 2theta (unset 0)"),
    param_at!("vertical_b2", |d| d.drive.vertical_wave.harmonics[1][1], "b2v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of sin 2theta (unset 0)"),
    param_at!("vertical_a3", |d| d.drive.vertical_wave.harmonics[2][0], "a3v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of cos 3theta (unset 0)"),
    param_at!("vertical_b3", |d| d.drive.vertical_wave.harmonics[2][1], "b3v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of sin 3theta (unset 0)"),
    param_at!("vertical_a4", |d| d.drive.vertical_wave.harmonics[3][0], "a4v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of cos 4theta (unset 0)"),
    param_at!("vertical_b4", |d| d.drive.vertical_wave.harmonics[3][1], "b4v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of sin 4theta (unset 0)"),
    param_at!("vertical_a5", |d| d.drive.vertical_wave.harmonics[4][0], "a5v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of cos 5theta (unset 0)"),
    param_at!("vertical_b5", |d| d.drive.vertical_wave.harmonics[4][1], "b5v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of sin 5theta (unset 0)"),
    param_at!("vertical_a6", |d| d.drive.vertical_wave.harmonics[5][0], "a6v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of cos 6theta (unset 0)"),
    param_at!("vertical_b6", |d| d.drive.vertical_wave.harmonics[5][1], "b6v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of sin 6theta (unset 0)"),
    param_at!("vertical_a7", |d| d.drive.vertical_wave.harmonics[6][0], "a7v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of cos 7theta (unset 0)"),
    param_at!("vertical_b7", |d| d.drive.vertical_wave.harmonics[6][1], "b7v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of sin 7theta (unset 0)"),
    param_at!("vertical_a8", |d| d.drive.vertical_wave.harmonics[7][0], "a8v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of cos 8theta (unset 0)"),
    param_at!("vertical_b8", |d| d.drive.vertical_wave.harmonics[7][1], "b8v", Number, [-10.0, 10.0], Real, "vertical fourier drive: coefficient of sin 8theta (unset 0)"),
    param!(simulation.steps_per_cycle, "steps/cycle", Number, [4.0, 256.0], Real, "steps per cycle of the fastest internal mode"),
    param!(simulation.window_periods, "window", Number, [1.0, 1e4], Integer, "whole orbits measured (an orbit is 1 drive period, or 2 after period doubling)"),
    param!(simulation.settle_tolerance, "settle tol", Number, [1e-12, 1e-2], Real, "relative per-period change that counts as steady"),
    param!(simulation.min_settle_periods, "min settle", Number, [0.0, 1e6], Integer, "drive periods simulated at least before measuring"),
    param!(simulation.max_settle_periods, "max settle", Number, [1.0, 1e6], Integer, "drive periods after which settling gives up (the evaluation then fails)"),
    param!(simulation.max_steps, "max steps", Number, [1e3, 1e10], Integer, "work limit: integration steps per run, after which it fails"),
    param!(simulation.max_events, "max events", Number, [1e2, 1e9], Integer, "work limit: friction events per run, after which it fails"),
    param!(simulation.energy_tolerance, "energy tol", Number, [1e-9, 0.1], Real, "largest energy-balance residual (share of the input) of an accepted run"),
    param!(optimizer.population, "population", Number, [4.0, 1e6], Count, "individuals per generation"),
    param!(optimizer.generations, "generations", Number, [0.0, 1e7], Count, "generations to run"),
    param!(optimizer.mutation_rate, "p_m", Number, [0.0, 1.0], Real, "probability of mutating each variable"),
    param!(optimizer.crossover_rate, "p_c", Number, [0.0, 1.0], Real, "probability of crossing a pair"),
    param!(optimizer.crossover_eta, "eta_c", Number, above[0.0, 1e3], Real, "SBX distribution index"),
    param!(optimizer.mutation_eta, "eta_m", Number, above[0.0, 1e3], Real, "polynomial mutation distribution index"),
    param!(optimizer.seed, "seed", Number, [0.0, MAX_SEED], Seed, "random seed"),
    param!(optimizer.normal_force_margin, "N margin", Force, [0.0, 1e3], Real, "least N_min an acceptable design keeps (0: up to the edge of lift-off)"),
];

impl ParamSpec {
    /// The value in a design; `None` for an unset optional amplitude.
    pub fn get(&self, design: &Design) -> Option<f64> {
        (self.read)(design)
    }

    /// Sets the value after checking it; the error names the key and the allowed range.
    pub fn set(&self, design: &mut Design, value: f64) -> Result<(), KeyError> {
        self.check(value).map_err(|error| KeyError::Value {
            key: self.key,
            error,
        })?;
        (self.write)(design, value);
        Ok(())
    }

    /// Reads a value as typed (`9.306 kHz`, `0.35pi`, `1e4`): a bare number is SI. The error
    /// names the key, the text and, for a wrong unit, the units the key takes.
    pub fn parse(&self, text: &str) -> Result<f64, KeyError> {
        (self.quantity)
            .parse(text, Quantity::Number.display())
            .map_err(|error| KeyError::Parse {
                key: self.key,
                error,
            })
    }

    /// A value as a file or an input line gives it (TOML, JSON): a number is SI, a string may
    /// carry a unit of the key (`"9.306 kHz"`, `"0.35pi"`). When it is neither, the error is
    /// `neither()`, which says so in the caller's terms (which key, which table).
    pub fn value_of(
        &self,
        number: Option<f64>,
        text: Option<&str>,
        neither: impl FnOnce() -> String,
    ) -> Result<f64, String> {
        match (number, text) {
            (Some(n), _) => Ok(n),
            (None, Some(text)) => Ok(self.parse(text)?),
            (None, None) => Err(neither()),
        }
    }

    /// The unit values are shown in (g, kHz, π rad).
    pub fn display(&self) -> Unit {
        self.quantity.display()
    }

    /// A value as people read it: in the display unit, to 6 significant digits (`14.7 g`,
    /// `9.306 kHz`, `0.35 pi rad`).
    pub fn show(&self, value: f64) -> String {
        if self.quantity == Quantity::Shape {
            return super::Shape::name_of(value).to_string();
        }
        let unit = self.display();
        let rounded = super::preset::round_significant(unit.from_si(value), 6);
        match unit.symbol {
            "" => short_number(rounded),
            symbol => format!("{} {symbol}", short_number(rounded)),
        }
    }

    /// The allowed range in words, e.g. `[0.01, 0.2] kg`.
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
    pub fn check(&self, value: f64) -> Result<(), ValueError> {
        if !value.is_finite() {
            return Err(ValueError::NotFinite {
                range: self.range_text(),
            });
        }
        let below = if self.min_inclusive {
            value < self.min
        } else {
            value <= self.min
        };
        if below || value > self.max {
            return Err(ValueError::OutOfRange {
                range: self.range_text(),
                value: short_number(value),
            });
        }
        if self.kind.is_whole() && value.fract() != 0.0 {
            return Err(ValueError::NotWhole {
                value: short_number(value),
            });
        }
        Ok(())
    }
}

/// [`spec`], or the error that says the key is unknown.
pub fn spec_or_error(key: &str) -> Result<&'static ParamSpec, KeyError> {
    spec(key).ok_or_else(|| KeyError::Unknown {
        name: key.to_string(),
    })
}

/// Looks up a key by its name or its label, with or without its section (`main_mass`, `M`,
/// `robot.main_mass`): the labels are the names the explorer and the paper use.
pub fn spec(key: &str) -> Option<&'static ParamSpec> {
    let (section, name) = match key.split_once('.') {
        Some((s, n)) => (Some(s), n),
        None => (None, key),
    };
    let in_section = |p: &&ParamSpec| section.is_none_or(|s| s == p.section.name());
    let found =
        |by: fn(&ParamSpec) -> &str| PARAMS.iter().filter(in_section).find(|p| by(p) == name);
    found(|p| p.key).or_else(|| found(|p| p.label))
}

/// The keys one source (a preset, an input line, the `--set` options, a Python dict) has given,
/// each under the name it was given by. A key has two names, `friction_coefficient` and
/// `robot.friction_coefficient`; given under both, one value would silently win by the order
/// of the source, so a key given twice, under any of its names, is refused.
#[derive(Clone, Debug, Default)]
pub struct GivenKeys {
    given: Vec<(&'static str, String)>,
}

impl GivenKeys {
    /// Notes that `name` gave the key of `spec`; the error names both names when the key was
    /// given before.
    pub fn note(&mut self, spec: &'static ParamSpec, name: &str) -> Result<(), KeyError> {
        if let Some((_, first)) = self.given.iter().find(|(k, _)| *k == spec.key) {
            return Err(KeyError::Twice {
                key: spec.key,
                first: first.clone(),
                second: name.to_string(),
            });
        }
        self.given.push((spec.key, name.to_string()));
        Ok(())
    }

    /// The key `name` names (with or without its section), noted; an unknown key or one given
    /// before is an error.
    pub fn add(&mut self, name: &str) -> Result<&'static ParamSpec, KeyError> {
        let spec = spec_or_error(name)?;
        self.note(spec, name)?;
        Ok(spec)
    }
}

/// The keys of a section, for error messages.
pub fn keys_of(section: Section) -> Vec<&'static str> {
    PARAMS
        .iter()
        .filter(|p| p.section == section)
        .map(|p| p.key)
        .collect()
}
