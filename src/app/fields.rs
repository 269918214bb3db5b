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

/// The fields in display order.
pub const FIELDS: [Field; 8] = [
    Field {
        key: "main_mass",
        label: "M",
        unit: "g",
        to_display: 1e3,
        stepping: Stepping::Relative {
            small: 0.01,
            large: 0.1,
        },
    },
    Field {
        key: "horizontal_mass",
        label: "mh",
        unit: "g",
        to_display: 1e3,
        stepping: Stepping::Relative {
            small: 0.01,
            large: 0.1,
        },
    },
    Field {
        key: "vertical_mass",
        label: "mv",
        unit: "g",
        to_display: 1e3,
        stepping: Stepping::Relative {
            small: 0.01,
            large: 0.1,
        },
    },
    Field {
        key: "frequency",
        label: "f",
        unit: "kHz",
        to_display: 1e-3,
        stepping: Stepping::Relative {
            small: 0.01,
            large: 0.1,
        },
    },
    Field {
        key: "phase",
        label: "phi",
        unit: "pi rad",
        to_display: 1.0 / PI,
        stepping: Stepping::Absolute {
            small: 0.01 * PI,
            large: 0.1 * PI,
        },
    },
    Field {
        key: "amplitude",
        label: "V",
        unit: "V",
        to_display: 1.0,
        stepping: Stepping::Relative {
            small: 0.01,
            large: 0.1,
        },
    },
    Field {
        key: "friction_coefficient",
        label: "mu",
        unit: "",
        to_display: 1.0,
        stepping: Stepping::Absolute {
            small: 0.01,
            large: 0.1,
        },
    },
    Field {
        key: "damping",
        label: "b",
        unit: "N*s/m",
        to_display: 1.0,
        stepping: Stepping::Relative {
            small: 0.05,
            large: 0.5,
        },
    },
];
