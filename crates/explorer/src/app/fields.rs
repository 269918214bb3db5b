//! The design fields the explorer edits, in the units a user thinks in (g, kHz, π rad).

use std::f64::consts::PI;
use stickslip_engine::model::text::cut;
use stickslip_engine::model::{spec, ParamSpec};

/// How a field steps: by a factor (masses, frequency) or by an amount (phase, μ).
#[derive(Clone, Copy, Debug)]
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
}

/// One editable field: a preset key and how it steps. Its label, units and range come from the
/// parameter table.
#[derive(Clone, Copy, Debug)]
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
        };
        let s = self.spec();
        let lo = if s.min_inclusive {
            s.min
        } else {
            s.min + f64::EPSILON.max(s.min.abs() * 1e-12)
        };
        next.clamp(lo, s.max)
    }

    /// The allowed range in the field's unit, e.g. `[10, 200] g`.
    pub fn range_text(&self) -> String {
        let s = self.spec();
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
        let value = s.quantity.parse(text, s.display())?;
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
            Err(_) => Err(format!("{typed} is outside {}", self.range_text())),
        }
    }

    /// Whether `c` can be part of a value typed into the field (a pasted character that cannot
    /// is left out).
    pub fn admits(&self, c: char) -> bool {
        self.spec().quantity.admits(c)
    }

    /// The value as shown, with its unit.
    pub fn show(&self, value: f64) -> String {
        let v = self.shown(value);
        let digits = if v.abs() >= 100.0 {
            1
        } else if v.abs() >= 10.0 {
            2
        } else {
            3
        };
        format!("{v:.digits$} {}", self.unit())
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
