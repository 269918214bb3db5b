//! Presets: designs as TOML files, read with errors that name the file, line and key, and
//! written with a comment per key so that a saved design documents itself.

use super::{keys_of, spec, Design, PARAMS};
use std::fmt::Write as _;
use std::path::Path;

/// The built-in default design (Table 4), embedded so that no file is needed.
pub const BUILTIN_TABLE4: &str = include_str!("../../presets/table4-optimized.toml");

/// A preset that could not be read; the message names where and what.
#[derive(Debug, thiserror::Error)]
#[error("{source_name}{}: {message}", .line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct PresetError {
    /// File name (or `<built-in>`).
    pub source_name: String,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// What is wrong, naming the key and the allowed range.
    pub message: String,
}

/// Reads a preset file.
pub fn load(path: &Path) -> Result<Design, PresetError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| PresetError {
        source_name: name.clone(),
        line: None,
        message: format!("cannot read: {e}"),
    })?;
    parse(&text, &name)
}

/// Reads a preset from text. Keys that are absent keep the built-in (Table 4) value.
pub fn parse(text: &str, source_name: &str) -> Result<Design, PresetError> {
    let error = |span: Option<std::ops::Range<usize>>, message: String| PresetError {
        source_name: source_name.to_string(),
        line: span.map(|s| line_of(text, s.start)),
        message,
    };
    let doc = toml::de::DeTable::parse(text)
        .map_err(|e| error(e.span(), e.message().trim().to_string()))?;
    let mut design = Design::table4();
    for (section_name, section_value) in doc.get_ref() {
        let section_name = section_name.get_ref().as_ref();
        if section_name == "description" {
            continue;
        }
        let section_span = section_value.span();
        if keys_of(section_name).is_empty() {
            return Err(error(
                Some(section_span),
                format!(
                    "unknown section `{section_name}`; allowed: [robot], [drive], [simulation], [optimizer] and `description`"
                ),
            ));
        }
        let section = section_value.get_ref().as_table().ok_or_else(|| {
            error(
                Some(section_span.clone()),
                format!("`{section_name}` must be a table"),
            )
        })?;
        for (key, value) in section {
            let (key, span) = (key.get_ref().as_ref(), value.span());
            let spec = spec(key)
                .filter(|p| p.section == section_name)
                .ok_or_else(|| {
                    error(
                        Some(span.clone()),
                        format!(
                            "unknown key `{key}` in [{section_name}]; allowed: {}",
                            keys_of(section_name).join(", ")
                        ),
                    )
                })?;
            let number = number_of(value.get_ref()).ok_or_else(|| {
                error(
                    Some(span.clone()),
                    format!(
                        "key `{key}` must be a number ({}), got {}",
                        spec.range_text(),
                        value.get_ref().type_str()
                    ),
                )
            })?;
            design
                .set(key, number)
                .map_err(|m| error(Some(span), format!("key {m}")))?;
        }
    }
    design.check_consistency().map_err(|m| error(None, m))?;
    Ok(design)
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
fn number_of(value: &toml::de::DeValue<'_>) -> Option<f64> {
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

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Writes a design as a commented TOML preset that [`parse`] reads back exactly.
pub fn to_toml(design: &Design, description: &str) -> String {
    let mut out = String::new();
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
    let mut section = "";
    for p in PARAMS {
        let Some(value) = design.get(p.key) else {
            continue;
        };
        if p.section != section {
            section = p.section;
            let _ = writeln!(out, "\n[{section}]");
        }
        let unit = if p.unit.is_empty() {
            String::new()
        } else {
            format!(" ({})", p.unit)
        };
        let _ = writeln!(out, "# {}{unit}, allowed {}", p.doc, p.range_text());
        // `{:?}` prints the shortest text that parses back to the same f64.
        let text = match p.kind {
            super::ValueKind::Integer => format!("{}", value as i64),
            super::ValueKind::Real => format!("{value:?}"),
        };
        let _ = writeln!(out, "{} = {text}", p.key);
    }
    out
}

/// Writes a file atomically: a temporary file in the same folder, then a rename.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    let file_name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("path has no file name"))?;
    let tmp_name = format!(".{}.tmp{}", file_name.to_string_lossy(), std::process::id());
    let tmp = match dir {
        Some(d) => d.join(tmp_name),
        None => tmp_name.into(),
    };
    std::fs::write(&tmp, contents)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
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
        assert!(e.contains("allowed: amplitude, frequency"), "{e}");

        let e = parse("[drive]\nfrequency = \"x\"\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("must be a number"), "{e}");

        let e = parse("[robt]\nx = 1\n", "p.toml").unwrap_err().to_string();
        assert!(e.contains("unknown section `robt`"), "{e}");

        let e = parse("[robot\n", "p.toml").unwrap_err().to_string();
        assert!(e.starts_with("p.toml:1:"), "{e}");
    }

    #[test]
    fn builtin_is_table4() {
        assert_eq!(builtin(), Design::table4());
    }
}
