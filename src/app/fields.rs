//! The design fields the explorer edits, in the units a user thinks in (g, kHz, π rad).

use crate::model::spec;
use std::f64::consts::PI;

/// How a field steps: by a factor (masses, frequency) or by an amount (phase, μ).
#[derive(Clone, Copy, Debug)]
pub enum Stepping {
    /// Multiply by (1 ± small) or (1 ± large).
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
}

/// One editable field.
#[derive(Clone, Copy, Debug)]
pub struct Field {
    /// Preset key.
    pub key: &'static str,
    /// Label.
    pub label: &'static str,
    /// Display unit.
    pub unit: &'static str,
    /// Display value = SI value × this.
    pub to_display: f64,
    /// Step rule.
    pub stepping: Stepping,
}

impl Field {
    /// The value after one step in `direction` (±1), kept inside the key's range.
    pub fn step(&self, value: f64, direction: f64, large: bool) -> f64 {
        let next = match self.stepping {
            Stepping::Relative { small, large: big } => {
                value * (1.0 + direction * if large { big } else { small })
            }
            Stepping::Absolute { small, large: big } => {
                value + direction * if large { big } else { small }
            }
        };
        let s = spec(self.key).expect("fields are preset keys");
        let lo = if s.min_inclusive {
            s.min
        } else {
            s.min + f64::EPSILON.max(s.min.abs() * 1e-12)
        };
        next.clamp(lo, s.max)
    }

    /// SI value of a typed display value.
    pub fn from_display(&self, shown: f64) -> f64 {
        shown / self.to_display
    }

    /// The allowed range in the field's unit, e.g. `[10, 200] g`.
    pub fn range_text(&self) -> String {
        let s = spec(self.key).expect("fields are preset keys");
        let open = if s.min_inclusive { '[' } else { '(' };
        let (lo, hi) = (s.min * self.to_display, s.max * self.to_display);
        format!("{open}{}, {}]{}", tidy(lo), tidy(hi), self.unit_suffix())
    }

    /// ` g`, or nothing for a field without a unit.
    fn unit_suffix(&self) -> String {
        if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        }
    }

    /// The SI value of a value typed in the field's unit, or why it is refused, in that unit
    /// (the preset's range check decides; only the words are the field's).
    pub fn parse_display(&self, shown: f64) -> Result<f64, String> {
        let s = spec(self.key).expect("fields are preset keys");
        let value = self.from_display(shown);
        // A bound typed as shown (200 g, 1 pi rad) must not fall out by a rounding of the
        // unit conversion.
        let value = [s.min, s.max]
            .into_iter()
            .find(|b| (value - b).abs() <= 1e-12 * b.abs())
            .unwrap_or(value);
        match s.check(value) {
            Ok(()) => Ok(value),
            Err(_) if !shown.is_finite() => Err(format!(
                "{shown} is not a finite number; allowed {}",
                self.range_text()
            )),
            Err(_) => Err(format!(
                "{}{} is outside {}",
                tidy(shown),
                self.unit_suffix(),
                self.range_text()
            )),
        }
    }

    /// The value as shown, with its unit.
    pub fn show(&self, value: f64) -> String {
        let v = value * self.to_display;
        let digits = if v.abs() >= 100.0 {
            1
        } else if v.abs() >= 10.0 {
            2
        } else {
            3
        };
        format!("{v:.digits$} {}", self.unit)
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

const fn field(
    key: &'static str,
    label: &'static str,
    unit: &'static str,
    to_display: f64,
    stepping: Stepping,
) -> Field {
    Field {
        key,
        label,
        unit,
        to_display,
        stepping,
    }
}

/// The fields in display order.
pub const FIELDS: [Field; 8] = [
    field("main_mass", "M", "g", 1e3, BY_ONE_AND_TEN_PERCENT),
    field("horizontal_mass", "mh", "g", 1e3, BY_ONE_AND_TEN_PERCENT),
    field("vertical_mass", "mv", "g", 1e3, BY_ONE_AND_TEN_PERCENT),
    field("frequency", "f", "kHz", 1e-3, BY_ONE_AND_TEN_PERCENT),
    field(
        "phase",
        "phi",
        "pi rad",
        1.0 / PI,
        Stepping::Absolute {
            small: 0.01 * PI,
            large: 0.1 * PI,
        },
    ),
    field("amplitude", "V", "V", 1.0, BY_ONE_AND_TEN_PERCENT),
    field(
        "friction_coefficient",
        "mu",
        "",
        1.0,
        Stepping::Absolute {
            small: 0.01,
            large: 0.1,
        },
    ),
    field(
        "damping",
        "b",
        "N*s/m",
        1.0,
        Stepping::Relative {
            small: 0.05,
            large: 0.5,
        },
    ),
];
