//! Units: every key reads the same value from `--set`, a TOML string, an `evaluate` JSON string
//! and (for the explorer's fields) typed text, in every unit of its quantity; a unit of another
//! quantity is refused naming the units the key takes.

use crate::support::stickslip;
use stickslip::app::fields::FIELDS;
use stickslip::cli::evaluate::design_of_line;
use stickslip::model::units::{Quantity, Unit};
use stickslip::model::{preset, ParamSpec, Section, PARAMS};
use stickslip::Design;

/// A value inside the key's range, distinct per key (`i`), in `unit`: a number that is short
/// when written in that unit, so that the text is what a person would type.
fn shown_value(i: usize, p: &ParamSpec, unit: Unit) -> f64 {
    let (lo, hi) = (
        unit.from_si(p.min),
        unit.from_si(p.max.min(p.min.abs().max(1.0) * 1e3)),
    );
    let t = (i as f64 + 1.0) / (PARAMS.len() as f64 + 2.0);
    let v = lo + (hi - lo) * t;
    let scale = 10f64.powi(v.abs().log10().floor() as i32 - 3);
    if p.kind.is_whole() {
        v.round()
    } else {
        (v / scale).round() * scale
    }
}

/// Every (key, unit, text, SI value) to try: the key's SI unit and each other unit it takes.
fn cases() -> Vec<(&'static ParamSpec, String, f64)> {
    let mut out = Vec::new();
    for (i, p) in PARAMS.iter().enumerate() {
        let bare = Quantity::Number.display();
        let units = std::iter::once(bare).chain(p.quantity.units().iter().copied());
        for unit in units {
            // Whole-valued keys are pure numbers, so only the bare form applies.
            let v = shown_value(i, p, unit);
            let text = format!("{v}{}", unit.symbol);
            let si = unit.to_si(v);
            let plain = v * unit.factor;
            assert!(
                (si - plain).abs() <= 1e-12 * plain.abs(),
                "{text}: {si} vs {plain}"
            );
            if p.check(si).is_ok() {
                out.push((p, text, si));
            }
        }
    }
    out
}

#[test]
fn every_unit_of_every_key_reads_the_same_value_from_every_input() {
    let cases = cases();
    assert!(cases.len() > 60, "{} cases", cases.len());
    for (p, text, si) in cases {
        let mut d = Design::table4();
        d.apply_assignment(&format!("{}={text}", p.key)).unwrap();
        assert_eq!(d.get(p.key), Some(si), "--set {}={text}", p.key);

        let toml = format!("[{}]\n{} = \"{text}\"\n", p.section, p.key);
        let from_toml = preset::parse(&toml, "u.toml").unwrap();
        assert_eq!(from_toml.get(p.key), Some(si), "TOML {toml}");

        let line = serde_json::json!({ p.key: text }).to_string();
        let (from_json, _) = design_of_line(&Design::table4(), line.as_bytes()).unwrap();
        assert_eq!(from_json.get(p.key), Some(si), "JSON {line}");

        if let Some(f) = FIELDS.iter().find(|f| f.key == p.key) {
            if !text.ends_with(|c: char| c.is_ascii_digit()) {
                assert_eq!(
                    f.parse_text(&text),
                    Ok(si),
                    "explorer field {}: {text}",
                    p.key
                );
            }
        }
    }
}

#[test]
fn explorer_fields_take_bare_numbers_in_their_own_unit() {
    let field = |key| FIELDS.iter().find(|f| f.key == key).unwrap();
    assert_eq!(field("horizontal_mass").parse_text("14.7"), Ok(0.0147));
    assert_eq!(field("frequency").parse_text("9.306"), Ok(9306.0));
    assert_eq!(field("frequency").parse_text("11.3kHz"), Ok(11300.0));
    assert_eq!(
        field("phase").parse_text("0.35"),
        Ok(0.35 * std::f64::consts::PI)
    );
    let e = field("frequency").parse_text("abc").unwrap_err();
    assert!(e.contains("`abc` is not a number"), "{e}");
    let e = field("frequency").parse_text("60 kHz").unwrap_err();
    assert!(e.contains("`60 kHz` is outside [1, 50] kHz"), "{e}");
    let e = field("frequency").parse_text("60").unwrap_err();
    assert!(e.contains("60 kHz is outside [1, 50] kHz"), "{e}");
}

/// A unit of some other quantity than `q`.
fn foreign_unit(q: Quantity) -> &'static str {
    if q == Quantity::Mass {
        "Hz"
    } else {
        "kg"
    }
}

#[test]
fn a_unit_of_another_quantity_is_refused_naming_the_units_taken() {
    for p in PARAMS {
        let text = format!("1 {}", foreign_unit(p.quantity));
        let e = Design::table4()
            .apply_assignment(&format!("{}={text}", p.key))
            .unwrap_err()
            .to_string();
        assert!(e.contains(p.key), "{e}");
        assert!(e.contains(&p.quantity.units_text()), "{e}");
        let toml = format!("[{}]\n{} = \"{text}\"\n", p.section, p.key);
        let e = preset::parse(&toml, "u.toml").unwrap_err().to_string();
        assert!(
            e.starts_with("u.toml:2:") && e.contains(&p.quantity.units_text()),
            "{e}"
        );
    }
}

#[test]
fn sections_are_in_preset_order_and_every_key_has_a_unit_rule() {
    let order: Vec<Section> = PARAMS.iter().map(|p| p.section).collect();
    let mut sorted = order.clone();
    sorted.sort_by_key(|s| Section::ALL.iter().position(|x| x == s));
    assert_eq!(order, sorted);
    for p in PARAMS {
        assert_eq!(p.unit, p.quantity.si(), "{}", p.key);
        assert!(!p.label.is_empty(), "{}", p.key);
    }
}

#[test]
fn the_command_line_takes_units_in_set() {
    let run = |args: &[&str]| {
        let out = stickslip().args(args).output();
        out.assert_success();
        out.stdout
    };
    let si = run(&[
        "simulate",
        "--json",
        "--set",
        "frequency=9306",
        "--set",
        "horizontal_mass=0.0147",
    ]);
    let with_units = run(&[
        "simulate",
        "--json",
        "--set",
        "frequency=9.306kHz",
        "--set",
        "horizontal_mass=14.7 g",
        "--set",
        "phase=0.35pi",
    ]);
    assert_eq!(si, with_units);
}

#[test]
fn sweep_ranges_take_units() {
    let dir = tempfile::tempdir().unwrap();
    let csv = |from: &str, to: &str, name: &str| {
        let out_dir = dir.path().join(name);
        let out = stickslip()
            .args([
                "sweep",
                "key",
                "--key",
                "frequency",
                "--from",
                from,
                "--to",
                to,
            ])
            .args(["--steps", "2", "--out", out_dir.to_str().unwrap()])
            .output();
        out.assert_success();
        std::fs::read_to_string(out_dir.join("sweep.csv")).unwrap()
    };
    assert_eq!(csv("5kHz", "6 kHz", "units"), csv("5000", "6000", "si"));
    let out = stickslip()
        .args([
            "sweep",
            "key",
            "--key",
            "frequency",
            "--from",
            "5kg",
            "--to",
            "6kHz",
        ])
        .args(["--out", dir.path().join("bad").to_str().unwrap()])
        .output();
    let err = out.stderr_text();
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--from: `frequency`: `5kg`") && err.contains("Hz, kHz, MHz"),
        "{err}"
    );
}
