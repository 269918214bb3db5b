//! The figures of an evaluation by name: what studies optimise and constrain, and what reports
//! and the explorer label, each with its quantity (and so its units) written once.

use crate::metrics::Evaluation;
use crate::model::error::suggestion;
use crate::model::text::cut;
use crate::model::units::Quantity;

/// The figures by name, so that a misspelt figure is a compile error: each names its row of
/// [`FIGURES`], where its key, label, quantity and doc are written once.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fig {
    /// v̄.
    MeanVelocity,
    /// P̄, friction.
    MeanPower,
    /// Input power.
    InputPower,
    /// N_min.
    MinNormalForce,
    /// v̄/P̄.
    Ratio,
    /// max(0, −N_min).
    SeparationPenalty,
    /// 1 when the body lifts off.
    Separated,
    /// Share of the window M sticks.
    StickShareMain,
    /// Share of the window mh sticks.
    StickShareAux,
    /// Peak current of the horizontal stack.
    HorizontalPeakCurrent,
    /// RMS current of the horizontal stack.
    HorizontalRmsCurrent,
    /// Peak current of the vertical stack.
    VerticalPeakCurrent,
    /// RMS current of the vertical stack.
    VerticalRmsCurrent,
    /// Σ V_rms·I_rms.
    ApparentPower,
    /// Least horizontal voltage.
    HorizontalMinVoltage,
    /// Largest horizontal voltage.
    HorizontalMaxVoltage,
    /// Least vertical voltage.
    VerticalMinVoltage,
    /// Largest vertical voltage.
    VerticalMaxVoltage,
}

impl Fig {
    /// Its row of the table.
    pub const fn figure(self) -> &'static Figure {
        &FIGURES[self as usize]
    }

    /// Its name in files, studies and JSON (`mean_velocity`).
    pub const fn key(self) -> &'static str {
        self.figure().key
    }
}

/// One figure of an [`Evaluation`].
#[derive(Clone, Copy, Debug)]
pub struct Figure {
    /// Which figure it is.
    pub id: Fig,
    /// Name in files, studies and `evaluate`'s JSON (`mean_velocity`).
    pub key: &'static str,
    /// A short name one may type for it (`v`, `P`, `Nmin`: the explorer's).
    pub alias: &'static str,
    /// Short label for screens (`v̄`, `P̄ friction`).
    pub label: &'static str,
    /// What it measures.
    pub quantity: Quantity,
    /// One line for help and docs.
    pub doc: &'static str,
    read: fn(&Evaluation) -> f64,
}

impl PartialEq for Figure {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}

impl Figure {
    /// The figure's value in an evaluation (NaN where it is undefined, e.g. v̄/P̄ at no power).
    pub fn of(&self, e: &Evaluation) -> f64 {
        (self.read)(e)
    }
}

/// Every figure a study may name.
pub const FIGURES: &[Figure] = &[
    Figure {
        id: Fig::MeanVelocity,
        key: "mean_velocity",
        alias: "v",
        label: "v\u{304}",
        quantity: Quantity::Velocity,
        doc: "mean velocity of the main body over the window",
        read: |e| e.mean_velocity,
    },
    Figure {
        id: Fig::MeanPower,
        key: "mean_power",
        alias: "P",
        label: "P\u{304} friction",
        quantity: Quantity::Power,
        doc: "mean friction power at both contacts (the paper's Eq. 8)",
        read: |e| e.mean_power,
    },
    Figure {
        id: Fig::InputPower,
        key: "input_power",
        alias: "P_in",
        label: "P in",
        quantity: Quantity::Power,
        doc: "mean power both piezo stacks deliver (friction plus damper losses when steady)",
        read: |e| e.input_power,
    },
    Figure {
        id: Fig::MinNormalForce,
        key: "min_normal_force",
        alias: "Nmin",
        label: "N_min",
        quantity: Quantity::Force,
        doc: "least normal force on the main body over the window (below 0: lift-off)",
        read: |e| e.min_normal_force,
    },
    Figure {
        id: Fig::Ratio,
        key: "ratio",
        alias: "v/P",
        label: "v\u{304}/P\u{304}",
        quantity: Quantity::VelocityPerPower,
        doc: "mean velocity per friction power, the paper's selection figure",
        read: |e| {
            if e.mean_velocity > 0.0 && e.mean_power > 0.0 {
                e.mean_velocity / e.mean_power
            } else {
                f64::NAN
            }
        },
    },
    Figure {
        id: Fig::SeparationPenalty,
        key: "separation_penalty",
        alias: "sep",
        label: "sep",
        quantity: Quantity::Force,
        doc: "max(0, -N_min): how far the body would need to pull on the ground",
        read: |e| (-e.min_normal_force).max(0.0),
    },
    Figure {
        id: Fig::Separated,
        key: "separated",
        alias: "lift_off",
        label: "lift-off",
        quantity: Quantity::Number,
        doc: "1 when the body lifts off (N_min <= 0), else 0; its mean over a robust study's 4096 separation robots (steady state) is separation_probability",
        read: |e| if e.separated { 1.0 } else { 0.0 },
    },
    Figure {
        id: Fig::StickShareMain,
        key: "stick_share_main",
        alias: "stick_M",
        label: "stick M",
        quantity: Quantity::Number,
        doc: "share of the window the main body sticks",
        read: |e| e.stick_share_main,
    },
    Figure {
        id: Fig::StickShareAux,
        key: "stick_share_aux",
        alias: "stick_mh",
        label: "stick mh",
        quantity: Quantity::Number,
        doc: "share of the window the horizontal mass sticks",
        read: |e| e.stick_share_aux,
    },
    Figure {
        id: Fig::HorizontalPeakCurrent,
        key: "horizontal_peak_current",
        alias: "Ih_peak",
        label: "Ih peak",
        quantity: Quantity::Current,
        doc: "largest current the horizontal stack draws, C*|dV/dt| (a pure capacitor)",
        read: |e| e.horizontal_peak_current,
    },
    Figure {
        id: Fig::HorizontalRmsCurrent,
        key: "horizontal_rms_current",
        alias: "Ih_rms",
        label: "Ih rms",
        quantity: Quantity::Current,
        doc: "RMS current of the horizontal stack",
        read: |e| e.horizontal_rms_current,
    },
    Figure {
        id: Fig::VerticalPeakCurrent,
        key: "vertical_peak_current",
        alias: "Iv_peak",
        label: "Iv peak",
        quantity: Quantity::Current,
        doc: "largest current the vertical stack draws, C*|dV/dt|",
        read: |e| e.vertical_peak_current,
    },
    Figure {
        id: Fig::VerticalRmsCurrent,
        key: "vertical_rms_current",
        alias: "Iv_rms",
        label: "Iv rms",
        quantity: Quantity::Current,
        doc: "RMS current of the vertical stack",
        read: |e| e.vertical_rms_current,
    },
    Figure {
        id: Fig::ApparentPower,
        key: "apparent_power",
        alias: "S",
        label: "S",
        quantity: Quantity::Power,
        doc: "sum of V_rms*I_rms of both stacks, in VA: what the amplifiers supply, reactive included",
        read: |e| e.apparent_power,
    },
    Figure {
        id: Fig::HorizontalMinVoltage,
        key: "horizontal_min_voltage",
        alias: "Vh_min",
        label: "Vh min",
        quantity: Quantity::Voltage,
        doc: "least voltage on the horizontal stack",
        read: |e| e.horizontal_min_voltage,
    },
    Figure {
        id: Fig::HorizontalMaxVoltage,
        key: "horizontal_max_voltage",
        alias: "Vh_max",
        label: "Vh max",
        quantity: Quantity::Voltage,
        doc: "largest voltage on the horizontal stack",
        read: |e| e.horizontal_max_voltage,
    },
    Figure {
        id: Fig::VerticalMinVoltage,
        key: "vertical_min_voltage",
        alias: "Vv_min",
        label: "Vv min",
        quantity: Quantity::Voltage,
        doc: "least voltage on the vertical stack",
        read: |e| e.vertical_min_voltage,
    },
    Figure {
        id: Fig::VerticalMaxVoltage,
        key: "vertical_max_voltage",
        alias: "Vv_max",
        label: "Vv max",
        quantity: Quantity::Voltage,
        doc: "largest voltage on the vertical stack",
        read: |e| e.vertical_max_voltage,
    },
];

/// A figure by name or by its short name (`min_normal_force` or `Nmin`).
pub fn figure(key: &str) -> Option<&'static Figure> {
    (FIGURES.iter().find(|f| f.key == key)).or_else(|| FIGURES.iter().find(|f| f.alias == key))
}

/// A figure by name, or a message with the nearest name or the names allowed.
pub fn figure_or_error(key: &str) -> Result<&'static Figure, String> {
    figure(key).ok_or_else(|| {
        let all: Vec<&str> = FIGURES.iter().map(|f| f.key).collect();
        let listed = format!("figures: {}", all.join(", "));
        let names = FIGURES.iter().flat_map(|f| [f.key, f.alias]);
        format!(
            "unknown figure `{}`; {}",
            cut(key),
            suggestion(key, names, &listed)
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_figure_names_its_own_row() {
        for (i, f) in FIGURES.iter().enumerate() {
            assert_eq!(f.id as usize, i, "`{}` is out of the table's order", f.key);
            assert_eq!(f.id.key(), f.key);
        }
    }

    #[test]
    fn figures_read_table4_and_input_power_exceeds_friction_power() {
        let e = crate::metrics::evaluate(&crate::Design::table4()).unwrap();
        let get = |k| figure(k).unwrap().of(&e);
        assert_eq!(get("mean_velocity"), e.mean_velocity);
        assert_eq!(get("separation_penalty"), 0.0);
        assert_eq!(get("ratio"), e.ratio().unwrap());
        // Steady: what the stacks deliver is lost in friction and the dampers.
        let damper = e.energy.damper / e.window_seconds;
        let p_in = get("input_power");
        assert!(p_in > e.mean_power, "{p_in} vs {}", e.mean_power);
        assert!(((p_in - e.mean_power - damper) / p_in).abs() < 1e-3);
        assert!(figure_or_error("speed")
            .unwrap_err()
            .contains("mean_velocity"));
    }
}
