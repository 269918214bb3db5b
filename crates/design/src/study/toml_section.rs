//! The `[study]` section of a preset:
//!
//! ```toml
//! [study]
//! variables = { frequency = ["5 kHz", "20 kHz"], amplitude = [20, 160] }
//! objectives = ["max mean_velocity", "min input_power"]
//! constraints = ["min_normal_force >= 0.1 N", "mean_power <= 88uW"]
//! allow_separation = false
//! select = "max mean_velocity"   # default: the largest v̄/P̄
//! ```
//!
//! Each entry is optional; an absent list is the default study's.

use super::{Constraint, Objective, Study, StudyError, Variable};
use stickslip_engine::model::preset::{line_of, number_of, PresetError};
use stickslip_engine::model::text::cut;
use stickslip_engine::model::{spec_or_error, Design};
use toml::de::{DeTable, DeValue};

type Spanned<'a> = toml::Spanned<DeValue<'a>>;

/// The study a preset states, on top of the default study around `base`; `None` when it has no
/// `[study]` section. Errors name the file, the line and what is allowed.
pub fn from_preset(
    text: &str,
    source_name: &str,
    base: &Design,
) -> Result<Option<Study>, PresetError> {
    let error = |span: Option<std::ops::Range<usize>>, message: String| PresetError {
        source_name: source_name.to_string(),
        line: span.map(|s| line_of(text, s.start)),
        message,
    };
    let doc = DeTable::parse(text).map_err(|e| error(e.span(), e.message().trim().to_string()))?;
    let Some(section) = doc.get_ref().get("study") else {
        return Ok(None);
    };
    let table = section
        .get_ref()
        .as_table()
        .ok_or_else(|| error(Some(section.span()), "`study` must be a table".into()))?;
    let mut study = Study::constrained(base);
    for (key, value) in table {
        apply(&mut study, key.get_ref(), value).map_err(|m| error(Some(value.span()), m))?;
    }
    study
        .check()
        .map_err(|m| error(Some(section.span()), format!("[study]: {m}")))?;
    Ok(Some(study))
}

/// Sets one entry of `[study]`.
fn apply(study: &mut Study, key: &str, value: &Spanned<'_>) -> Result<(), String> {
    let v = value.get_ref();
    match key {
        "variables" => study.variables = variables(v)?,
        "objectives" => study.objectives = strings(key, v, Objective::parse)?,
        "constraints" => study.constraints = strings(key, v, Constraint::parse)?,
        "select" => {
            let text = v
                .as_str()
                .ok_or_else(|| "`select` must be a string such as \"max ratio\"".to_string())?;
            study.select = Some(Objective::parse(text)?);
        }
        "allow_separation" => {
            study.allow_separation = v
                .as_bool()
                .ok_or_else(|| "`allow_separation` must be true or false".to_string())?
        }
        other => {
            return Err(format!(
                "unknown key `{}` in [study]; allowed: variables, objectives, constraints, allow_separation, select",
                cut(other)
            ))
        }
    }
    Ok(())
}

/// `{ key = [lo, hi], … }`, each bound a number (SI) or a string with a unit.
fn variables(v: &DeValue<'_>) -> Result<Vec<Variable>, String> {
    let table = v
        .as_table()
        .ok_or_else(|| "`variables` must be a table: { key = [lo, hi], … }".to_string())?;
    let mut out = Vec::new();
    for (key, bounds) in table {
        let key = key.get_ref().as_ref();
        let spec = spec_or_error(key)?;
        let pair = bounds
            .get_ref()
            .as_array()
            .filter(|a| a.len() == 2)
            .ok_or_else(|| format!("variable `{}` must be [lo, hi]", spec.key))?;
        let bound = |b: &Spanned<'_>| {
            let value = b.get_ref();
            spec.value_of(number_of(value), value.as_str(), || {
                format!(
                    "a bound of `{}` must be a number or a string with a unit",
                    spec.key
                )
            })
        };
        out.push(Variable::new(key, bound(&pair[0])?, bound(&pair[1])?)?);
    }
    Ok(out)
}

/// An array of strings, each parsed.
fn strings<T>(
    key: &str,
    v: &DeValue<'_>,
    parse: fn(&str) -> Result<T, StudyError>,
) -> Result<Vec<T>, String> {
    let array = v
        .as_array()
        .ok_or_else(|| format!("`{key}` must be an array of strings"))?;
    array
        .iter()
        .map(|item| {
            let text = item
                .get_ref()
                .as_str()
                .ok_or_else(|| format!("`{key}` must be an array of strings"))?;
            Ok(parse(text)?)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_study_section_reads_with_units_and_errors_give_the_line() {
        let text = "[drive]\nfrequency = 9306\n[study]\n\
            variables = { frequency = [\"5 kHz\", \"20 kHz\"], amplitude = [20, 160] }\n\
            objectives = [\"max mean_velocity\", \"min input_power\"]\n\
            constraints = [\"min_normal_force >= 0.1 N\"]\n";
        let base = Design::table4();
        let s = from_preset(text, "s.toml", &base).unwrap().unwrap();
        assert_eq!(s.variables[0].spec.key, "frequency");
        assert_eq!((s.variables[1].lo, s.variables[1].hi), (20.0, 160.0));
        assert_eq!(s.objectives[1].measure.figure.key, "input_power");
        assert_eq!(s.constraints[0].bound, 0.1);
        assert!(from_preset("[drive]\nphase = 1\n", "s.toml", &base)
            .unwrap()
            .is_none());
        for (bad, line, says) in [
            (
                "[study]\nvariables = { phase = [0, 200] }\n",
                2,
                "[-100, 100] rad",
            ),
            (
                "[study]\nobjectives = [\"max a\", \"min b\"]\n",
                2,
                "unknown figure `a`",
            ),
            (
                "[study]\nconstrain = []\n",
                2,
                "unknown key `constrain` in [study]",
            ),
            ("[study]\nobjectives = []\n", 1, "1 to 3 objectives"),
        ] {
            let e = from_preset(bad, "s.toml", &base).unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("s.toml:{line}:")) && e.contains(says),
                "{bad}: {e}"
            );
        }
        // The design part of such a preset still reads.
        assert!(stickslip_engine::model::preset::parse(text, "s.toml").is_ok());
    }
}
