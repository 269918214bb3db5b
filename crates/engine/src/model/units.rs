//! Physical quantities and the units a value may be written in.
//!
//! Values are SI inside the program and in files. Where a person types a value (`--set`, TOML
//! and JSON strings, the explorer, sweep ranges, study bounds and constraints) it may carry a
//! unit of its key's quantity: `9.306 kHz`, `14.7g`, `0.35pi`, `88uW`. A bare number is SI,
//! except in the explorer, where it is in the field's display unit. A unit of another quantity
//! is refused, naming the units the key takes.

use super::error::UnitError;
use std::f64::consts::PI;

/// What a value measures; each quantity has an SI unit, a display unit and the units accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// A pure number (μ, counts, tolerances).
    Number,
    /// kg.
    Mass,
    /// N/m.
    Stiffness,
    /// N·s/m.
    Damping,
    /// N/V.
    ForcePerVolt,
    /// m/s².
    Acceleration,
    /// V.
    Voltage,
    /// Hz.
    Frequency,
    /// rad.
    Angle,
    /// N.
    Force,
    /// W.
    Power,
    /// m/s.
    Velocity,
    /// (m/s)/W, the speed per power of friction.
    VelocityPerPower,
    /// s.
    Time,
    /// m.
    Length,
    /// J.
    Energy,
    /// F (a stack's capacitance).
    Capacitance,
    /// A (a stack's current).
    Current,
    /// A drive waveform's shape, held as its code ([`crate::model::Shape`]) and written by name.
    Shape,
}

/// A unit: its symbol and its size in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    /// As written (`kHz`).
    pub symbol: &'static str,
    /// SI value of one of it (1e3).
    pub factor: f64,
}

impl Unit {
    /// The SI value of `value` of this unit. A decimal submultiple divides by its exact
    /// reciprocal, so `14.7 g` is the same f64 as `0.0147` (multiplying by the inexact 1e-3
    /// would not always be).
    pub fn to_si(self, value: f64) -> f64 {
        let per = (1.0 / self.factor).round();
        if self.factor < 1.0 && (per * self.factor - 1.0).abs() < 1e-12 {
            value / per
        } else {
            value * self.factor
        }
    }

    /// `value` (SI) in this unit.
    pub fn from_si(self, value: f64) -> f64 {
        let per = (1.0 / self.factor).round();
        if self.factor < 1.0 && (per * self.factor - 1.0).abs() < 1e-12 {
            value * per
        } else {
            value / self.factor
        }
    }
}

const fn unit(symbol: &'static str, factor: f64) -> Unit {
    Unit { symbol, factor }
}

const MASS: &[Unit] = &[unit("kg", 1.0), unit("g", 1e-3), unit("mg", 1e-6)];
const STIFFNESS: &[Unit] = &[
    unit("N/m", 1.0),
    unit("kN/m", 1e3),
    unit("MN/m", 1e6),
    unit("N/mm", 1e3),
    unit("N/um", 1e6),
    unit("N/\u{b5}m", 1e6),
    unit("N/\u{3bc}m", 1e6),
];
const DAMPING: &[Unit] = &[
    unit("N*s/m", 1.0),
    unit("N\u{b7}s/m", 1.0),
    unit("Ns/m", 1.0),
    unit("kg/s", 1.0),
];
const FORCE_PER_VOLT: &[Unit] = &[unit("N/V", 1.0), unit("mN/V", 1e-3)];
const ACCELERATION: &[Unit] = &[
    unit("m/s^2", 1.0),
    unit("m/s\u{b2}", 1.0),
    unit("m/s2", 1.0),
];
const VOLTAGE: &[Unit] = &[unit("V", 1.0), unit("mV", 1e-3), unit("kV", 1e3)];
const FREQUENCY: &[Unit] = &[unit("Hz", 1.0), unit("kHz", 1e3), unit("MHz", 1e6)];
const ANGLE: &[Unit] = &[
    unit("rad", 1.0),
    unit("pi", PI),
    unit("\u{3c0}", PI),
    unit("pi rad", PI),
    unit("\u{3c0} rad", PI),
    unit("deg", PI / 180.0),
    unit("\u{b0}", PI / 180.0),
];
const FORCE: &[Unit] = &[
    unit("N", 1.0),
    unit("mN", 1e-3),
    unit("uN", 1e-6),
    unit("\u{b5}N", 1e-6),
    unit("\u{3bc}N", 1e-6),
];
const POWER: &[Unit] = &[
    unit("W", 1.0),
    unit("mW", 1e-3),
    unit("uW", 1e-6),
    unit("\u{b5}W", 1e-6),
    unit("\u{3bc}W", 1e-6),
    unit("nW", 1e-9),
];
const VELOCITY: &[Unit] = &[
    unit("m/s", 1.0),
    unit("mm/s", 1e-3),
    unit("um/s", 1e-6),
    unit("\u{b5}m/s", 1e-6),
    unit("\u{3bc}m/s", 1e-6),
    unit("nm/s", 1e-9),
];
const VELOCITY_PER_POWER: &[Unit] = &[unit("(m/s)/W", 1.0), unit("(mm/s)/mW", 1.0)];
const TIME: &[Unit] = &[
    unit("s", 1.0),
    unit("ms", 1e-3),
    unit("us", 1e-6),
    unit("\u{b5}s", 1e-6),
    unit("\u{3bc}s", 1e-6),
];
const LENGTH: &[Unit] = &[
    unit("m", 1.0),
    unit("mm", 1e-3),
    unit("um", 1e-6),
    unit("\u{b5}m", 1e-6),
    unit("\u{3bc}m", 1e-6),
    unit("nm", 1e-9),
];
const CAPACITANCE: &[Unit] = &[
    unit("F", 1.0),
    unit("mF", 1e-3),
    unit("uF", 1e-6),
    unit("\u{b5}F", 1e-6),
    unit("\u{3bc}F", 1e-6),
    unit("nF", 1e-9),
];
const CURRENT: &[Unit] = &[
    unit("A", 1.0),
    unit("mA", 1e-3),
    unit("uA", 1e-6),
    unit("\u{b5}A", 1e-6),
    unit("\u{3bc}A", 1e-6),
];
const ENERGY: &[Unit] = &[
    unit("J", 1.0),
    unit("mJ", 1e-3),
    unit("uJ", 1e-6),
    unit("\u{b5}J", 1e-6),
    unit("\u{3bc}J", 1e-6),
];

impl Quantity {
    /// The units a value of this quantity may be written in; the first is SI.
    pub const fn units(self) -> &'static [Unit] {
        match self {
            Quantity::Number => &[],
            Quantity::Mass => MASS,
            Quantity::Stiffness => STIFFNESS,
            Quantity::Damping => DAMPING,
            Quantity::ForcePerVolt => FORCE_PER_VOLT,
            Quantity::Acceleration => ACCELERATION,
            Quantity::Voltage => VOLTAGE,
            Quantity::Frequency => FREQUENCY,
            Quantity::Angle => ANGLE,
            Quantity::Force => FORCE,
            Quantity::Power => POWER,
            Quantity::Velocity => VELOCITY,
            Quantity::VelocityPerPower => VELOCITY_PER_POWER,
            Quantity::Time => TIME,
            Quantity::Length => LENGTH,
            Quantity::Energy => ENERGY,
            Quantity::Capacitance => CAPACITANCE,
            Quantity::Current => CURRENT,
            Quantity::Shape => &[],
        }
    }

    /// The SI unit's symbol, empty for a pure number.
    pub const fn si(self) -> &'static str {
        match self.units() {
            [first, ..] => first.symbol,
            [] => "",
        }
    }

    /// The unit values are shown in to people: g for masses, kHz, π rad, mm/s, mW.
    pub const fn display(self) -> Unit {
        match self {
            Quantity::Mass => MASS[1],
            Quantity::Frequency => FREQUENCY[1],
            Quantity::Angle => ANGLE[3],
            Quantity::Power => POWER[1],
            Quantity::Velocity => VELOCITY[1],
            Quantity::VelocityPerPower => VELOCITY_PER_POWER[1],
            Quantity::Capacitance => CAPACITANCE[2],
            Quantity::Current => CURRENT[1],
            Quantity::Number | Quantity::Shape => unit("", 1.0),
            _ => self.units()[0],
        }
    }

    /// Every quantity.
    pub const ALL: [Quantity; 19] = [
        Quantity::Number,
        Quantity::Mass,
        Quantity::Stiffness,
        Quantity::Damping,
        Quantity::ForcePerVolt,
        Quantity::Acceleration,
        Quantity::Voltage,
        Quantity::Frequency,
        Quantity::Angle,
        Quantity::Force,
        Quantity::Power,
        Quantity::Velocity,
        Quantity::VelocityPerPower,
        Quantity::Time,
        Quantity::Length,
        Quantity::Energy,
        Quantity::Capacitance,
        Quantity::Current,
        Quantity::Shape,
    ];

    /// What the quantity is called in messages.
    pub const fn name(self) -> &'static str {
        match self {
            Quantity::Number => "pure number",
            Quantity::Mass => "mass",
            Quantity::Stiffness => "stiffness",
            Quantity::Damping => "damping",
            Quantity::ForcePerVolt => "force per volt",
            Quantity::Acceleration => "acceleration",
            Quantity::Voltage => "voltage",
            Quantity::Frequency => "frequency",
            Quantity::Angle => "angle",
            Quantity::Force => "force",
            Quantity::Power => "power",
            Quantity::Velocity => "velocity",
            Quantity::VelocityPerPower => "velocity per power",
            Quantity::Time => "time",
            Quantity::Length => "length",
            Quantity::Energy => "energy",
            Quantity::Capacitance => "capacitance",
            Quantity::Current => "current",
            Quantity::Shape => "waveform shape",
        }
    }

    /// The units in words for a message: `Hz, kHz, MHz`, or `no unit`.
    pub fn units_text(self) -> String {
        if self == Quantity::Shape {
            return crate::model::Shape::NAMES.join(", ");
        }
        let names: Vec<&str> = self.units().iter().map(|u| u.symbol).collect();
        if names.is_empty() {
            "no unit (a pure number)".into()
        } else {
            names.join(", ")
        }
    }

    /// Reads `9.306 kHz`, `0.35pi`, `1e4`: a number, then optionally a unit of this quantity.
    /// A bare number is in `bare` (SI, or the display unit in the explorer); `pi` alone is π.
    pub fn parse(self, text: &str, bare: Unit) -> Result<f64, UnitError> {
        let t = text.trim();
        if self == Quantity::Shape {
            return crate::model::Shape::parse(t);
        }
        let (number, symbol) = split_number(t);
        let symbol = symbol.trim().trim_start_matches('*').trim();
        let value = match number {
            Some(v) => v,
            // `pi` alone is one π.
            None if t.len() == symbol.len() && self == Quantity::Angle && is_pi(symbol) => 1.0,
            None => return Err(UnitError::NotANumber { text: t.into() }),
        };
        if symbol.is_empty() {
            return Ok(bare.to_si(value));
        }
        match self.units().iter().find(|u| u.symbol == symbol) {
            Some(u) => Ok(u.to_si(value)),
            None => Err(UnitError::NotAUnit {
                text: t.into(),
                symbol: symbol.into(),
                quantity: self.name(),
                units: self.units_text(),
            }),
        }
    }
}

impl Quantity {
    /// Like [`Quantity::parse`], for values whose bare number would be ambiguous: the unit is
    /// required (`0.05mm/s`, not `0.05`).
    pub fn parse_with_unit(self, text: &str) -> Result<f64, UnitError> {
        let (_, symbol) = split_number(text.trim());
        if symbol.trim().is_empty() {
            return Err(UnitError::UnitRequired {
                text: text.trim().into(),
                quantity: self.name(),
                units: self.units_text(),
            });
        }
        self.parse(text, unit("", 1.0))
    }
}

/// Whether a symbol is π (with or without `rad`).
fn is_pi(symbol: &str) -> bool {
    ANGLE.iter().any(|u| u.symbol == symbol && u.factor == PI)
}

/// Whether `c` can be part of a number: a digit, sign, point or exponent character.
fn is_number_char(c: char) -> bool {
    c.is_ascii_digit() || matches!(c, '+' | '-' | '.' | 'e' | 'E')
}

impl Quantity {
    /// Whether `c` can be part of a value of this quantity as [`Quantity::parse`] reads it: a
    /// character of the number, a space, the `*` before a unit, or one of its units' (`µ`, `π`).
    pub fn admits(self, c: char) -> bool {
        is_number_char(c)
            || matches!(c, ' ' | '*')
            || (self == Quantity::Shape && c.is_ascii_lowercase())
            || self.units().iter().any(|u| u.symbol.contains(c))
    }
}

/// The leading number of `text` (every leading digit, sign, point and exponent character, so
/// that `1e` or `1.2.3` is a malformed number rather than a number and a unit) and what follows.
fn split_number(text: &str) -> (Option<f64>, &str) {
    let end = text
        .char_indices()
        .find(|&(_, c)| !is_number_char(c))
        .map_or(text.len(), |(i, _)| i);
    (text[..end].parse().ok(), &text[end..])
}

#[cfg(test)]
mod tests {
    use super::*;

    const SI: Unit = unit("", 1.0);

    #[test]
    fn values_with_units_read_as_si() {
        let f = |q: Quantity, t: &str| q.parse(t, SI).unwrap();
        assert_eq!(f(Quantity::Frequency, "9.306 kHz"), 9306.0);
        assert_eq!(f(Quantity::Frequency, "9kHz"), 9000.0);
        assert_eq!(f(Quantity::Frequency, "1e4"), 1e4);
        assert_eq!(f(Quantity::Angle, "0.35pi"), 0.35 * PI);
        assert_eq!(f(Quantity::Angle, "0.35 * pi"), 0.35 * PI);
        assert_eq!(f(Quantity::Angle, "pi"), PI);
        assert_eq!(f(Quantity::Angle, "0.5 \u{3c0} rad"), 0.5 * PI);
        assert_eq!(f(Quantity::Angle, "90deg"), 90.0 * PI / 180.0);
        assert_eq!(f(Quantity::Mass, "14.7 g"), 0.0147);
        assert_eq!(f(Quantity::Mass, "3.6g"), 0.0036);
        assert_eq!(f(Quantity::Power, "88uW"), 88e-6);
        assert_eq!(f(Quantity::Power, "88\u{b5}W"), 88e-6);
        assert_eq!(f(Quantity::Velocity, "0.05mm/s"), 0.05e-3);
        assert_eq!(f(Quantity::Force, "-2e-1 N"), -0.2);
    }

    #[test]
    fn a_bare_number_is_in_the_unit_given() {
        assert_eq!(Quantity::Mass.parse("14.7", MASS[1]).unwrap(), 14.7e-3);
        assert_eq!(Quantity::Mass.parse("0.02 kg", MASS[1]).unwrap(), 0.02);
    }

    #[test]
    fn wrong_units_and_text_are_refused_with_the_text_typed() {
        let e = Quantity::Frequency
            .parse("9 kg", SI)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`9 kg`") && e.contains("Hz, kHz, MHz"), "{e}");
        let e = Quantity::Mass.parse("abc", SI).unwrap_err().to_string();
        assert!(e.contains("`abc` is not a number"), "{e}");
        let e = Quantity::Number.parse("0.5 N", SI).unwrap_err().to_string();
        assert!(e.contains("pure number"), "{e}");
        assert!(Quantity::Frequency.parse("", SI).is_err());
        assert!(Quantity::Mass.parse("pi", SI).is_err());
        let e = Quantity::Angle.parse("=1", SI).unwrap_err().to_string();
        assert!(e.contains("`=1` is not a number"), "{e}");
        for malformed in ["1e", "1.2.3", "--1", "1e5e", "e"] {
            let e = Quantity::Mass.parse(malformed, SI).unwrap_err().to_string();
            assert!(e.contains("is not a number"), "{malformed}: {e}");
        }
    }
}
