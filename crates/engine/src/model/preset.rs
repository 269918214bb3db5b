//! Presets: designs as TOML files, read with errors that name the file, line and key, and
//! written with a comment per key so that a saved design documents itself.

use super::text::cut;
use super::{keys_of, spec, Design, GivenKeys, Section, PARAMS};
use std::fmt::Write as _;
use std::path::Path;

/// The built-in default design (Table 4), embedded so that no file is needed.
pub const BUILTIN_TABLE4: &str = include_str!("../../../../presets/table4-optimized.toml");

/// A preset that could not be read; the message names where and what.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{source_name}{}: {message}", .line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct PresetError {
    /// File name (or `<built-in>`).
    pub source_name: String,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// What is wrong, naming the key and the allowed range.
    pub message: String,
}

/// Reads a preset file. Text that is not UTF-8 is an error naming the line where it stops.
pub fn load(path: &Path) -> Result<Design, PresetError> {
    parse(&read_text(path)?, &path.display().to_string())
}

/// The text of a preset file (at most [`crate::files::READ_LIMIT`] bytes); text that is not
/// UTF-8 is an error naming the line where it stops.
pub fn read_text(path: &Path) -> Result<String, PresetError> {
    let bytes = crate::files::read_file(path).map_err(|e| PresetError {
        source_name: path.display().to_string(),
        line: None,
        message: format!("cannot read: {e}"),
    })?;
    utf8_text(bytes, &path.display().to_string())
}

/// Bytes as text, or an error naming the line where they stop being UTF-8.
pub fn utf8_text(bytes: Vec<u8>, source_name: &str) -> Result<String, PresetError> {
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        PresetError {
            source_name: source_name.to_string(),
            line: Some(good.iter().filter(|&&b| b == b'\n').count() + 1),
            message: "not UTF-8 text".into(),
        }
    })
}

/// Reads a preset from text. Keys that are absent keep the built-in (Table 4) value.
pub fn parse(text: &str, source_name: &str) -> Result<Design, PresetError> {
    let error = |span: Option<Span>, message: String| PresetError {
        source_name: source_name.to_string(),
        line: span.map(|s| line_of(text, s.start)),
        message,
    };
    let doc = toml::de::DeTable::parse(text)
        .map_err(|e| error(e.span(), e.message().trim().to_string()))?;
    let mut design = Design::table4();
    // Where each key was set, so that an error between keys can point at a line.
    let mut spans: Vec<(&str, Span)> = Vec::new();
    let mut given = GivenKeys::default();
    for (section_name, section_value) in doc.get_ref() {
        let section_name = section_name.get_ref().as_ref();
        // `[study]` and `[uncertainty]` are read by `study::from_preset` and
        // `robust::from_preset`; a design does not depend on them.
        if matches!(section_name, "description" | "study" | "uncertainty") {
            continue;
        }
        let span = section_value.span();
        let (section, table) = section_table(section_name, section_value.get_ref())
            .map_err(|m| error(Some(span), m))?;
        for (key, value) in table {
            let span = value.span();
            let key = set_key(
                &mut design,
                section,
                key.get_ref(),
                value.get_ref(),
                &mut given,
            )
            .map_err(|m| error(Some(span.clone()), m))?;
            spans.push((key, span));
        }
    }
    design.check_consistency().map_err(|m| {
        // The later of the two settle bounds is the line to fix.
        let span = spans
            .iter()
            .filter(|(k, _)| k.ends_with("_settle_periods"))
            .max_by_key(|(_, s)| s.start)
            .map(|(_, s)| s.clone());
        error(span, m)
    })?;
    Ok(design)
}

/// Byte offsets of a TOML item in the text.
type Span = std::ops::Range<usize>;

/// The section of a top-level entry and its table, or why it is not a section of keys.
fn section_table<'v, 'a>(
    name: &str,
    value: &'v toml::de::DeValue<'a>,
) -> Result<(Section, &'v toml::de::DeTable<'a>), String> {
    let Some(section) = Section::from_name(name) else {
        return Err(match spec(name) {
            Some(p) => format!(
                "`{}` is a key of [{}]: put it under a `[{}]` line",
                p.key, p.section, p.section
            ),
            None => format!(
                "unknown section `{}`; allowed: [robot], [drive], [simulation], [optimizer], [study], [uncertainty] and `description`",
                cut(name)
            ),
        });
    };
    let table = value
        .as_table()
        .ok_or_else(|| format!("`{name}` must be a table"))?;
    Ok((section, table))
}

/// Checks one `key = value` of a section and sets it; returns the key's canonical name. A
/// value is a number (SI) or a string with a unit of the key (`"9.306 kHz"`, `"0.35pi"`). A key
/// may be written `"robot.main_mass"` in its section too, but only once under either name.
fn set_key(
    design: &mut Design,
    section: Section,
    key: &str,
    value: &toml::de::DeValue<'_>,
    given: &mut GivenKeys,
) -> Result<&'static str, String> {
    let spec = spec(key).filter(|p| p.section == section).ok_or_else(|| {
        let allowed = format!("allowed: {}", keys_of(section).join(", "));
        let names = PARAMS.iter().filter(|p| p.section == section);
        let names = names.flat_map(|p| [p.key, p.label]);
        format!(
            "unknown key `{}` in [{section}]; {}",
            cut(key),
            super::error::suggestion(key, names, &allowed)
        )
    })?;
    given.note(spec, key)?;
    let number = spec
        .value_of(number_of(value), value.as_str(), || {
            format!(
                "`{key}` must be a number ({}) or a string with a unit ({}), got {}",
                spec.range_text(),
                spec.quantity.units_text(),
                value.type_str()
            )
        })
        .map_err(|m| format!("key {m}"))?;
    spec.set(design, number).map_err(|m| format!("key {m}"))?;
    Ok(spec.key)
}

/// The built-in default design.
pub fn builtin() -> Design {
    parse(BUILTIN_TABLE4, "<built-in>").expect("the built-in preset is valid")
}

/// The design from `--preset FILE`, or the built-in one.
pub fn load_or_builtin(path: Option<&Path>) -> Result<Design, PresetError> {
    match path {
        Some(p) => load(p),
        None => Ok(builtin()),
    }
}

/// The value of a TOML integer or float.
pub fn number_of(value: &toml::de::DeValue<'_>) -> Option<f64> {
    if let Some(i) = value.as_integer() {
        let digits = i.as_str().replace('_', "");
        let digits = digits
            .trim_start_matches("0x")
            .trim_start_matches("0o")
            .trim_start_matches("0b");
        return i64::from_str_radix(digits, i.radix())
            .ok()
            .map(|v| v as f64);
    }
    value.as_float()?.as_str().replace('_', "").parse().ok()
}

/// The 1-based line of a byte offset.
pub fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Writes a design as a commented TOML preset that [`parse`] reads back exactly.
pub fn to_toml(design: &Design, description: &str) -> String {
    to_toml_with(design, description, &[])
}

/// [`to_toml`] with more comment lines at the top (each written as `# line`): what the design
/// does and where it came from, for a saved or selected design.
pub fn to_toml_with(design: &Design, description: &str, comments: &[String]) -> String {
    let mut out = String::new();
    for line in comments {
        let _ = writeln!(out, "# {line}");
    }
    let _ = writeln!(
        out,
        "# stickslip preset. SI units; every key is optional (absent keys take the"
    );
    let _ = writeln!(
        out,
        "# built-in Table 4 value). Unknown keys and out-of-range values are errors."
    );
    let _ = writeln!(
        out,
        "description = {}",
        toml::Value::String(description.into())
    );
    let mut section = None;
    for p in PARAMS {
        let Some(value) = p.get(design) else {
            continue;
        };
        if section != Some(p.section) {
            section = Some(p.section);
            let section = p.section;
            let _ = writeln!(out, "\n[{section}]");
        }
        let unit = if p.unit.is_empty() {
            String::new()
        } else {
            format!(" ({})", p.unit)
        };
        let _ = writeln!(out, "# {}{unit}, allowed {}", p.doc, p.range_text());
        // `{:?}` prints the shortest text that parses back to the same f64.
        let text = if p.quantity == super::units::Quantity::Shape {
            format!("\"{}\"", super::Shape::name_of(value))
        } else if p.kind.is_whole() {
            format!("{}", value as i64)
        } else {
            format!("{value:?}")
        };
        let _ = writeln!(out, "{} = {text}", p.key);
    }
    out
}

/// `value` rounded to `digits` significant digits (1 to 17; 17 keeps every f64 as it is).
pub fn round_significant(value: f64, digits: usize) -> f64 {
    if value == 0.0 || !value.is_finite() {
        return value;
    }
    let digits = digits.clamp(1, 17);
    format!("{value:.*e}", digits - 1).parse().unwrap_or(value)
}

/// The design with every real value rounded to `digits` significant digits, so that it is
/// written as `11352.8` rather than `11352.817607604315`. Whole-number keys are kept, and so is
/// a value whose rounding would leave its range.
pub fn rounded(design: &Design, digits: usize) -> Design {
    let mut d = *design;
    for p in PARAMS.iter().filter(|p| p.kind == super::ValueKind::Real) {
        if let Some(v) = design.get(p.key) {
            if d.set(p.key, round_significant(v, digits)).is_err() {
                let _ = d.set(p.key, v);
            }
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Named;

    #[test]
    fn written_preset_reads_back_bit_identical() {
        for which in [Named::Table1, Named::Table4, Named::Prototype] {
            let mut d = Design::named(which);
            d.drive.vertical_amplitude = Some(0.0);
            let text = to_toml(&d, "test");
            assert_eq!(parse(&text, "t").unwrap(), d, "{text}");
        }
    }

    /// The waveform keys: a shape is written by name, and everything reads back as it was; a
    /// shape that is none is refused naming the shapes.
    #[test]
    fn waveforms_are_written_by_name_and_read_back() {
        let mut d = Design::table4();
        d.apply_assignment("horizontal_shape=trapezoid").unwrap();
        d.apply_assignment("horizontal_rise=0.2").unwrap();
        d.apply_assignment("horizontal_hold=0.3").unwrap();
        d.apply_assignment("vertical_shape=fourier").unwrap();
        d.apply_assignment("vertical_b3=-0.25").unwrap();
        d.apply_assignment("vertical_offset=30 V").unwrap();
        d.apply_assignment("horizontal_capacitance=1.8 uF").unwrap();
        let c = d.robot.horizontal_capacitance.unwrap();
        assert!((c - 1.8e-6).abs() < 1e-21, "{c}");
        let text = to_toml(&d, "test");
        assert!(
            text.contains("horizontal_shape = \"trapezoid\"\n"),
            "{text}"
        );
        assert_eq!(parse(&text, "t").unwrap(), d, "{text}");
        let e = parse("[drive]\nhorizontal_shape = \"square\"\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("p.toml:2:") && e.contains("sine, sawtooth, trapezoid, fourier"),
            "{e}"
        );
        let e = parse(
            "[drive]\nhorizontal_shape = \"trapezoid\"\nhorizontal_rise = 0.6\n",
            "p.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("horizontal_rise") && e.contains("2·rise + hold <= 1"),
            "{e}"
        );
    }

    #[test]
    fn errors_name_file_line_key_and_range() {
        let text = "[robot]\nmain_mass = 0.05\nhorizontal_mass = -1\n";
        let e = parse(text, "p.toml").unwrap_err().to_string();
        assert!(e.starts_with("p.toml:3:"), "{e}");
        assert!(
            e.contains("horizontal_mass") && e.contains("[0.002, 0.2] kg"),
            "{e}"
        );

        let e = parse("[drive]\nfrequncy = 5\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.toml:2:") && e.contains("frequncy"), "{e}");
        assert!(e.contains("did you mean `frequency`?"), "{e}");
        let e = parse("[drive]\nspeed = 5\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("allowed: amplitude, frequency"), "{e}");

        let e = parse("[drive]\nfrequency = \"x\"\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`x` is not a number"), "{e}");
        let e = parse("[drive]\nfrequency = \"9 kg\"\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("p.toml:2:") && e.contains("Hz, kHz, MHz"),
            "{e}"
        );
        let e = parse("[drive]\nfrequency = true\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("must be a number") && e.contains("kHz"), "{e}");

        let e = parse("[robt]\nx = 1\n", "p.toml").unwrap_err().to_string();
        assert!(e.contains("unknown section `robt`"), "{e}");

        let e = parse("[robot\n", "p.toml").unwrap_err().to_string();
        assert!(e.starts_with("p.toml:1:"), "{e}");
    }

    #[test]
    fn string_values_take_the_units_of_their_key() {
        let text = "[robot]\nhorizontal_mass = \"14.7 g\"\nvertical_mass = \"3.6g\"\n\
                    [drive]\nfrequency = \"9.306 kHz\"\nphase = \"0.35pi\"\n";
        assert_eq!(parse(text, "p.toml").unwrap(), Design::table4());
    }

    #[test]
    fn rounding_keeps_the_digits_asked_for_and_reads_back() {
        assert_eq!(round_significant(11352.817607604315, 6), 11352.8);
        assert_eq!(round_significant(-0.00123456789, 3), -0.00123);
        assert_eq!(round_significant(0.1 + 0.2, 17), 0.1 + 0.2);
        let mut d = Design::table4();
        d.drive.frequency = 11352.817607604315;
        let r = rounded(&d, 6);
        assert_eq!(r.drive.frequency, 11352.8);
        assert_eq!(r.optimizer.population, d.optimizer.population);
        let text = to_toml_with(&r, "t", &["v 1 mm/s".into()]);
        assert!(text.starts_with("# v 1 mm/s\n"), "{text}");
        assert!(text.contains("frequency = 11352.8\n"), "{text}");
        assert_eq!(parse(&text, "t").unwrap(), r);
    }

    #[test]
    fn builtin_is_table4() {
        assert_eq!(builtin(), Design::table4());
    }
}
