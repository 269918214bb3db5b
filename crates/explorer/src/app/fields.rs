//! The design fields the explorer edits, in the units a user thinks in (g, kHz, π rad).

use std::f64::consts::PI;
use stickslip_engine::model::text::cut;
use stickslip_engine::model::units::Quantity;
use stickslip_engine::model::{spec, Design, ParamSpec, Shape, Wave, MAX_HARMONICS};

/// How a field steps: by a factor (masses, frequency), by an amount (phase, μ), or to the next
/// of its choices (a waveform's shape).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stepping {
    /// Multiply or divide by (1 + small) or (1 + large).
    Relative {
        /// Small step.
        small: f64,
        /// Large step.
        large: f64,
    },
    /// Add ± small or ± large (SI units).
    Absolute {
        /// Small step.
        small: f64,
        /// Large step.
        large: f64,
    },
    /// The next or previous whole code of the key's range, round from the last to the first:
    /// the choices are the table's (a shape's codes, [`Shape::ALL`]), not a list of the
    /// explorer's.
    Choice,
}

/// One editable field: a preset key and how it steps. Its label, units and range come from the
/// parameter table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field {
    /// Preset key.
    pub key: &'static str,
    /// Step rule.
    pub stepping: Stepping,
}

impl Field {
    /// The key's line of the parameter table.
    pub fn spec(&self) -> &'static ParamSpec {
        spec(self.key).expect("fields are preset keys")
    }

    /// Short label (`mh`).
    pub fn label(&self) -> &'static str {
        self.spec().label
    }

    /// The unit the field is shown and typed in (`g`).
    pub fn unit(&self) -> &'static str {
        self.spec().display().symbol
    }

    /// An SI value in the field's unit.
    fn shown(&self, value: f64) -> f64 {
        self.spec().display().from_si(value)
    }

    /// The value after one step in `direction` (±1), kept inside the key's range. A step up and
    /// a step down are inverses: up multiplies by (1 + s) or adds s, down divides or subtracts.
    pub fn step(&self, value: f64, direction: f64, large: bool) -> f64 {
        let next = match self.stepping {
            Stepping::Relative { small, large: big } => {
                let factor = 1.0 + if large { big } else { small };
                if direction > 0.0 {
                    value * factor
                } else {
                    value / factor
                }
            }
            Stepping::Absolute { small, large: big } => {
                value + direction * if large { big } else { small }
            }
            Stepping::Choice => return self.next_choice(value, direction),
        };
        let s = self.spec();
        let lo = if s.min_inclusive {
            s.min
        } else {
            s.min + f64::EPSILON.max(s.min.abs() * 1e-12)
        };
        next.clamp(lo, s.max)
    }

    /// The code after `value` in `direction` (±1) among the whole codes of the key's range,
    /// round from the last to the first.
    fn next_choice(&self, value: f64, direction: f64) -> f64 {
        let s = self.spec();
        let count = (s.max - s.min).round() + 1.0;
        let at = (value - s.min).round() + direction.signum();
        s.min + at.rem_euclid(count)
    }

    /// Whether ←/→ cycle its choices rather than step a number.
    pub fn is_choice(&self) -> bool {
        matches!(self.stepping, Stepping::Choice)
    }

    /// The allowed range in the field's unit, e.g. `[10, 200] g`; a choice's names.
    pub fn range_text(&self) -> String {
        let s = self.spec();
        if self.is_choice() {
            return s.quantity.units_text();
        }
        let open = if s.min_inclusive { '[' } else { '(' };
        let (lo, hi) = (self.shown(s.min), self.shown(s.max));
        format!("{open}{}, {}]{}", tidy(lo), tidy(hi), self.unit_suffix())
    }

    /// ` g`, or nothing for a field without a unit.
    fn unit_suffix(&self) -> String {
        if self.unit().is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit())
        }
    }

    /// The SI value of typed text: a bare number is in the field's unit (`14.7` in g), or the
    /// text carries any unit of the key (`0.02 kg`, `11.3kHz`, `0.35pi`). Refusals quote the
    /// text and give the range in the field's unit.
    pub fn parse_text(&self, text: &str) -> Result<f64, String> {
        let s = self.spec();
        let value = match s.quantity.parse(text, s.display()) {
            // The names alone: the engine's sentence does not fit the status line at 80.
            Err(_) if self.is_choice() => {
                return Err(format!(
                    "`{}` is none of {}",
                    cut(text.trim()),
                    self.range_text()
                ))
            }
            parsed => parsed?,
        };
        // A bound typed as shown (200 g, 1 pi rad) must not fall out by a rounding of the
        // unit conversion.
        let value = [s.min, s.max]
            .into_iter()
            .find(|b| (value - b).abs() <= 1e-12 * b.abs())
            .unwrap_or(value);
        let typed = text.trim();
        // A bare number is shown with the unit it was read in.
        let typed = if typed.parse::<f64>().is_ok() {
            format!("{typed}{}", self.unit_suffix())
        } else {
            format!("`{}`", cut(typed))
        };
        match s.check(value) {
            Ok(()) => Ok(value),
            Err(_) if self.is_choice() => Err(format!("{typed} is none of {}", self.range_text())),
            Err(_) => Err(format!("{typed} is outside {}", self.range_text())),
        }
    }

    /// Whether `c` can be part of a value typed into the field (a pasted character that cannot
    /// is left out).
    pub fn admits(&self, c: char) -> bool {
        self.spec().quantity.admits(c)
    }

    /// The value as shown, with its unit (a choice by its name).
    pub fn show(&self, value: f64) -> String {
        if self.is_choice() {
            return self.spec().show(value);
        }
        let v = self.shown(value);
        let digits = if v.abs() >= 100.0 {
            1
        } else if v.abs() >= 10.0 {
            2
        } else {
            3
        };
        format!("{v:.digits$} {}", self.unit())
            .trim_end()
            .to_string()
    }
}

/// A number for messages: at most 10 decimals, no trailing zeros (0.01 kg shows as `10` g,
/// not `10.000000000000002`).
fn tidy(v: f64) -> String {
    let text = format!("{v:.10}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".to_string()
    } else {
        text.to_string()
    }
}

/// Masses, frequency and voltage step by 1 % and 10 % of their value.
const BY_ONE_AND_TEN_PERCENT: Stepping = Stepping::Relative {
    small: 0.01,
    large: 0.1,
};

const fn field(key: &'static str, stepping: Stepping) -> Field {
    Field { key, stepping }
}

/// The fields in display order.
pub const FIELDS: [Field; 8] = [
    field("main_mass", BY_ONE_AND_TEN_PERCENT),
    field("horizontal_mass", BY_ONE_AND_TEN_PERCENT),
    field("vertical_mass", BY_ONE_AND_TEN_PERCENT),
    field("frequency", BY_ONE_AND_TEN_PERCENT),
    field(
        "phase",
        Stepping::Absolute {
            small: 0.01 * PI,
            large: 0.1 * PI,
        },
    ),
    field("amplitude", BY_ONE_AND_TEN_PERCENT),
    field(
        "friction_coefficient",
        Stepping::Absolute {
            small: 0.01,
            large: 0.1,
        },
    ),
    field(
        "damping",
        Stepping::Relative {
            small: 0.05,
            large: 0.5,
        },
    ),
];

/// The drive's channels by the prefix of their keys in the parameter table (`horizontal_rise`).
pub const CHANNELS: [&str; 2] = ["horizontal", "vertical"];

/// A channel's waveform in a design.
pub fn wave(design: &Design, channel: usize) -> &Wave {
    match channel {
        0 => &design.drive.horizontal_wave,
        _ => &design.drive.vertical_wave,
    }
}

/// The field of a channel's key (`rise` of `horizontal`), stepping as its quantity does: a
/// shape by its choices, an offset by 1 V and 10 V, a fraction or a coefficient by 0.01 and
/// 0.1. `None` for a name the table does not have.
fn wave_field(channel: usize, name: &str) -> Option<Field> {
    let spec = spec(&format!("{}_{name}", CHANNELS[channel]))?;
    let stepping = match spec.quantity {
        Quantity::Shape => Stepping::Choice,
        Quantity::Voltage => Stepping::Absolute {
            small: 1.0,
            large: 10.0,
        },
        _ => Stepping::Absolute {
            small: 0.01,
            large: 0.1,
        },
    };
    Some(field(spec.key, stepping))
}

/// The names of a channel's waveform keys that its shape reads: the shape and the offset
/// always, the rise for a sawtooth or a trapezoid, the hold for a trapezoid, and for a Fourier
/// series the coefficients up to its highest harmonic and one more (so that a harmonic can be
/// added without a list of sixteen rows).
fn wave_names(w: &Wave) -> Vec<String> {
    let mut names = vec!["shape".to_string()];
    match w.shape() {
        Shape::Sine => {}
        Shape::Sawtooth => names.push("rise".into()),
        Shape::Trapezoid => names.extend(["rise".into(), "hold".into()]),
        Shape::Fourier => {
            let c = w.coefficients();
            let highest = c.iter().rposition(|&(a, b)| a != 0.0 || b != 0.0);
            let shown = highest.map_or(1, |n| n + 2).min(MAX_HARMONICS);
            for n in 1..=shown {
                names.extend([format!("a{n}"), format!("b{n}")]);
            }
        }
    }
    names.push("offset".into());
    names
}

/// The waveform fields a design's shapes read, both channels, in display order after
/// [`FIELDS`].
pub fn wave_fields(design: &Design) -> Vec<Field> {
    (0..CHANNELS.len())
        .flat_map(|c| {
            let names = wave_names(wave(design, c));
            names.into_iter().filter_map(move |n| wave_field(c, &n))
        })
        .collect()
}

/// A key's value as the engine reads it: set, or what an unset waveform key means (an unset
/// rise is 0.5, an unset b1 is 1, an unset shape the sine), so that a field shows and steps
/// from the value in force.
pub fn value_of(design: &Design, key: &str) -> Option<f64> {
    design.get(key).or_else(|| unset_wave_value(design, key))
}

/// The value in force of an unset waveform key, from the engine's own readings of a wave.
fn unset_wave_value(design: &Design, key: &str) -> Option<f64> {
    let (prefix, name) = key.split_once('_')?;
    let w = wave(design, CHANNELS.iter().position(|c| *c == prefix)?);
    match name {
        "shape" => Some(w.shape() as usize as f64),
        "rise" => Some(w.rise()),
        "hold" => Some(w.hold()),
        "offset" => Some(w.offset()),
        _ => {
            let (which, n) = name.split_at(1);
            let (a, b) = *w
                .coefficients()
                .get(n.parse::<usize>().ok()?.checked_sub(1)?)?;
            match which {
                "a" => Some(a),
                "b" => Some(b),
                _ => None,
            }
        }
    }
}
