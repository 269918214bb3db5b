//! Human and machine renderings of results: the text summary of a run, its JSON object, and
//! SVG plots ([`plots`]).

pub mod plots;

use serde_json::{json, Map, Value};
use std::fmt::Write as _;
use stickslip_engine::figures::Fig;
use stickslip_engine::metrics::{self, EvalError, Evaluation};
use stickslip_engine::model::{preset, Design, Shape};

/// The design in one line, in the units a user thinks in: `M 50 g, mh 14.7 g, …`.
pub fn design_line(d: &Design) -> String {
    let separate = d.drive.horizontal_amplitude.is_some() || d.drive.vertical_amplitude.is_some();
    let amplitudes: &[&str] = if separate {
        &["horizontal_amplitude", "vertical_amplitude"]
    } else {
        &["amplitude"]
    };
    let keys = [
        "main_mass",
        "horizontal_mass",
        "vertical_mass",
        "frequency",
        "phase",
    ]
    .iter()
    .chain(amplitudes)
    .chain(&["friction_coefficient", "damping"]);
    let mut parts: Vec<String> = keys
        .filter_map(|&k| {
            let s = stickslip_engine::model::spec(k)?;
            // An unset per-stack amplitude is the shared one.
            let value = s.get(d).unwrap_or(d.drive.amplitude);
            Some(format!("{} {}", s.label, s.show(value)))
        })
        .collect();
    parts.extend(wave_keys(d).iter().filter_map(|k| key_text(d, k)));
    parts.join(", ")
}

/// The keys that make a stack's drive other than the paper's sine: its shape, the fractions
/// that shape reads, a nonzero offset and the Fourier coefficients other than the sine's.
/// None for a plain sine, so the paper's designs are described as they always were.
pub fn wave_keys(d: &Design) -> Vec<String> {
    let mut keys = Vec::new();
    for (channel, w) in [
        ("horizontal", &d.drive.horizontal_wave),
        ("vertical", &d.drive.vertical_wave),
    ] {
        if w.is_plain_sine() {
            continue;
        }
        let mut own = vec!["shape".to_string()];
        match w.shape() {
            Shape::Sawtooth => own.push("rise".into()),
            Shape::Trapezoid => own.extend(["rise".into(), "hold".into()]),
            Shape::Fourier => {
                for (i, (a, b)) in w.coefficients().iter().enumerate() {
                    let n = i + 1;
                    if *a != 0.0 {
                        own.push(format!("a{n}"));
                    }
                    if *b != f64::from(u8::from(n == 1)) {
                        own.push(format!("b{n}"));
                    }
                }
            }
            Shape::Sine => {}
        }
        if w.offset() != 0.0 {
            own.push("offset".into());
        }
        keys.extend(own.iter().map(|k| format!("{channel}_{k}")));
    }
    keys
}

/// `label value` of a key, the value as in force (an unset rise is the 0.5 it reads as).
pub fn key_text(d: &Design, key: &str) -> Option<String> {
    let s = stickslip_engine::model::spec(key)?;
    Some(format!("{} {}", s.label, s.show(s.get(&d.resolved())?)))
}

/// What the stacks draw, for `simulate`'s text, on two lines: each stack's RMS and peak current
/// and voltage range, and the apparent power of both (in the figure's unit: W are VA here).
fn stacks_line(e: &Evaluation) -> String {
    let channel = |name: &str, rms: Fig, peak: Fig, lo: Fig, hi: Fig| {
        format!(
            "{name} {} rms, {} peak, {} to {}",
            shown_short(rms, e),
            shown_short(peak, e),
            shown_short(lo, e),
            shown_short(hi, e)
        )
    };
    format!(
        "stacks              {}\n                    {}; apparent power {}",
        channel(
            "horizontal",
            Fig::HorizontalRmsCurrent,
            Fig::HorizontalPeakCurrent,
            Fig::HorizontalMinVoltage,
            Fig::HorizontalMaxVoltage
        ),
        channel(
            "vertical",
            Fig::VerticalRmsCurrent,
            Fig::VerticalPeakCurrent,
            Fig::VerticalMinVoltage,
            Fig::VerticalMaxVoltage
        ),
        shown_short(Fig::ApparentPower, e)
    )
}

/// A figure in its display unit at 4 significant digits: `5.395 mA`.
fn shown_short(id: Fig, e: &Evaluation) -> String {
    let f = id.figure();
    let unit = f.quantity.display();
    let value = stickslip_engine::model::preset::round_significant(unit.from_si(f.of(e)), 4);
    format!(
        "{} {}",
        stickslip_engine::model::text::short_number(value),
        unit.symbol
    )
}

/// A figure in its display unit at 6 decimals: `0.077622 mm/s`.
fn shown(id: Fig, e: &Evaluation) -> String {
    let f = id.figure();
    let unit = f.quantity.display();
    format!("{:.6} {}", unit.from_si(f.of(e)), unit.symbol)
}

/// The text summary printed by `simulate` and by the explorer when there is no terminal.
pub fn summary(d: &Design, e: &Evaluation) -> String {
    let mut s = String::new();
    let mean_mw = |joules: f64| joules / e.window_seconds * 1e3;
    let en = &e.energy;
    let _ = writeln!(s, "design              {}", design_line(d));
    let _ = writeln!(s, "mean velocity       {}", shown(Fig::MeanVelocity, e));
    let _ = writeln!(
        s,
        "P̄ friction          {} (Eq. 8: heat at the contacts)",
        shown(Fig::MeanPower, e)
    );
    let _ = writeln!(
        s,
        "P_in input power    {} (what both stacks deliver: friction + dampers)",
        shown(Fig::InputPower, e)
    );
    let sep = if e.separated {
        "SEPARATION: the body lifts off, the model's y = 0 is broken"
    } else {
        "no separation"
    };
    let _ = writeln!(
        s,
        "least normal force  {} ({sep})",
        shown(Fig::MinNormalForce, e)
    );
    match e.ratio() {
        Some(r) => {
            let _ = writeln!(s, "v/P                 {:.4} mm/s per mW", r);
        }
        None => {
            let _ = writeln!(s, "v/P                 - (needs v > 0)");
        }
    }
    let _ = writeln!(
        s,
        "sticking            M {:.1} % of the time, mh {:.1} %",
        e.stick_share_main * 100.0,
        e.stick_share_aux * 100.0
    );
    let _ = writeln!(
        s,
        "mean powers         in: horizontal stack {:.5} mW + vertical stack {:.5} mW; out: friction at M {:.5} mW + at mh {:.5} mW + dampers {:.5} mW",
        mean_mw(en.input_horizontal),
        mean_mw(en.input_vertical),
        mean_mw(en.friction_main),
        mean_mw(en.friction_aux),
        mean_mw(en.damper)
    );
    let _ = writeln!(s, "{}", stacks_line(e));
    let _ = writeln!(
        s,
        "energy balance      residual {:.2e} of input (stored-energy change {:.2e} J per window)",
        en.residual, en.stored_change
    );
    let settled = if e.settled {
        "steady"
    } else {
        "NOT steady (max_settle_periods reached)"
    };
    let _ = writeln!(
        s,
        "measured            {settled} after {} periods; window {} periods; {} steps and {:.1} friction events per period",
        e.settle_periods, e.window_periods, e.steps_per_period, e.events_per_period
    );
    s
}

/// The figures a saved preset's comment shows, at the digits `simulate` prints them.
pub fn figures_line(e: &Evaluation) -> String {
    figures_text(
        e.mean_velocity,
        e.mean_power,
        e.input_power,
        e.min_normal_force,
    )
}

/// [`figures_line`] from the figures themselves (SI: m/s, W, W, N).
pub fn figures_text(velocity: f64, friction: f64, input: f64, normal: f64) -> String {
    format!(
        "v̄ {:.6} mm/s, P̄ friction {:.6} mW, P_in {:.6} mW, N_min {:.6} N",
        velocity * 1e3,
        friction * 1e3,
        input * 1e3,
        normal
    )
}

/// Significant digits tried for a saved preset's values, fewest first; 17 keeps them exact.
const PRESET_DIGITS: [usize; 6] = [6, 7, 8, 10, 12, 17];

/// A design written as a preset that says what it does and where it came from.
pub struct DescribedPreset {
    /// The design as written (values rounded); the figures are this design's.
    pub design: Design,
    /// Its figures, or why it has none.
    pub figures: Result<Evaluation, EvalError>,
    /// The TOML text.
    pub text: String,
}

/// Writes `design` as a preset whose values have the fewest significant digits (of
/// [`PRESET_DIGITS`]) that still give the same [`figures_line`], and whose first comment lines
/// are those figures and `origin` ("optimize seed 1, member 17 of 400"). Re-evaluating the file
/// gives the figures of its comment: they are computed from the rounded design itself.
pub fn described_preset(design: &Design, description: &str, origin: &str) -> DescribedPreset {
    let from = format!("from: {origin}; stickslip {}", env!("CARGO_PKG_VERSION"));
    let exact = match metrics::evaluate(design) {
        Ok(e) => e,
        Err(e) => {
            let comments = [format!("no figures: {e}"), from];
            return DescribedPreset {
                design: *design,
                text: preset::to_toml_with(design, description, &comments),
                figures: Err(e),
            };
        }
    };
    let shown = figures_line(&exact);
    let (digits, rounded, figures) = PRESET_DIGITS
        .iter()
        .find_map(|&n| {
            let d = preset::rounded(design, n);
            let e = metrics::evaluate(&d).ok()?;
            (figures_line(&e) == shown).then_some((n, d, e))
        })
        .unwrap_or((17, *design, exact));
    let comments = [
        shown,
        from,
        format!("values at {digits} significant digits, which give these figures"),
    ];
    DescribedPreset {
        design: rounded,
        text: preset::to_toml_with(&rounded, description, &comments),
        figures: Ok(figures),
    }
}

/// The JSON object of an evaluation: SI values under stable names.
pub fn evaluation_json(e: &Evaluation) -> Map<String, Value> {
    let mut m = match serde_json::to_value(e).expect("evaluation serialises") {
        Value::Object(m) => m,
        _ => unreachable!("a struct serialises to an object"),
    };
    m.insert(Fig::Ratio.key().into(), json!(e.ratio()));
    m
}

/// The members of [`evaluation_json`] as JSON text without the braces, in the struct's order
/// (then `ratio`): what `evaluate` writes on each line, without building the map, which cost a
/// fifth of a Table 4 line's CPU.
pub fn evaluation_members(e: &Evaluation) -> String {
    let object = serde_json::to_string(e).expect("evaluation serialises");
    let ratio = serde_json::to_string(&e.ratio()).expect("a number serialises");
    format!("{},\"ratio\":{ratio}", &object[1..object.len() - 1])
}

/// The keys of [`evaluation_members`], the same for every evaluation (found once, from `e`).
pub fn evaluation_keys(e: &Evaluation) -> &'static [String] {
    static KEYS: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    KEYS.get_or_init(|| evaluation_json(e).keys().cloned().collect())
}

/// Every preset key of a design with its value, for echoing inputs.
pub fn design_json(d: &Design) -> Map<String, Value> {
    stickslip_engine::model::PARAMS
        .iter()
        .filter(|p| p.section.is_design())
        .map(|p| (p.key.to_string(), json!(d.get(p.key))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `evaluate`'s members are the map's, value for value (the map's key order aside).
    #[test]
    fn evaluation_members_are_the_evaluation_json() {
        for design in [Design::table4(), stickslip_engine::fixtures::heavy()] {
            let e = metrics::evaluate(&design).unwrap();
            let members: Value =
                serde_json::from_str(&format!("{{{}}}", evaluation_members(&e))).unwrap();
            assert_eq!(members, Value::Object(evaluation_json(&e)));
        }
    }

    /// A plain sine adds nothing to the design line; another waveform names its shape and the
    /// keys it reads, and a Fourier drive only the coefficients other than the sine's.
    #[test]
    fn the_design_line_names_a_waveform_and_only_what_it_reads() {
        let set = |pairs: &[(&str, f64)]| {
            let mut d = Design::table4();
            for (k, v) in pairs {
                stickslip_engine::model::spec(k)
                    .unwrap()
                    .set(&mut d, *v)
                    .unwrap();
            }
            design_line(&d)
        };
        assert!(!set(&[]).contains("shape"));
        let saw = set(&[("horizontal_shape", 1.0), ("horizontal_rise", 0.9)]);
        assert!(
            saw.ends_with("b 150 N*s/m, shape_h sawtooth, rise_h 0.9"),
            "{saw}"
        );
        let fourier = set(&[("horizontal_shape", 3.0), ("horizontal_a2", 0.2)]);
        assert!(fourier.ends_with(", shape_h fourier, a2h 0.2"), "{fourier}");
        let offset = set(&[("vertical_offset", 20.0)]);
        assert!(offset.ends_with(", shape_v sine, Voff_v 20 V"), "{offset}");
    }
}
