//! The `[uncertainty]` section of a preset (or of the file `--uncertainty` names):
//!
//! ```toml
//! [uncertainty]
//! friction_coefficient = { uniform = [0.3, 0.7] }
//! damping = { normal = ["150 N*s/m", 20.0] }   # mean, sd; truncated to the key's range
//! vertical_mass = { relative = 0.05 }          # normal, sd 5 % of the design's own value
//! samples = 32
//! seed = 1
//! sampling = "latin"                           # or "sobol", or "random" (plain Monte Carlo)
//! ```
//!
//! Errors name the file, the line, the key and what is allowed.

use super::{
    Distribution, Sampling, Uncertain, Uncertainty, DEFAULT_SAMPLES, DEFAULT_SEED, SAMPLES_RANGE,
};
use std::path::Path;
use stickslip_engine::model::preset::{line_of, number_of, read_text, PresetError};
use stickslip_engine::model::text::{cut, short_number};
use stickslip_engine::model::{spec, ParamSpec, PARAMS};
use toml::de::{DeTable, DeValue};

/// The section's name in a preset.
pub const SECTION: &str = "uncertainty";

/// The distributions a key may take, as written.
const DISTRIBUTIONS: &str = "{ uniform = [lo, hi] }, { normal = [mean, sd] }, { relative = share }";

/// The uncertainty a preset's text states; `None` without an `[uncertainty]` section.
pub fn from_preset(text: &str, source_name: &str) -> Result<Option<Uncertainty>, PresetError> {
    let error = |span: Option<std::ops::Range<usize>>, message: String| PresetError {
        source_name: source_name.to_string(),
        line: span.map(|s| line_of(text, s.start)),
        message,
    };
    let doc = DeTable::parse(text).map_err(|e| error(e.span(), e.message().trim().to_string()))?;
    let Some(section) = doc.get_ref().get(SECTION) else {
        return Ok(None);
    };
    let table = section
        .get_ref()
        .as_table()
        .ok_or_else(|| error(Some(section.span()), format!("`{SECTION}` must be a table")))?;
    let (mut keys, mut samples, mut seed) = (Vec::new(), DEFAULT_SAMPLES, DEFAULT_SEED);
    let mut sampling = Sampling::default();
    for (key, value) in table {
        let at = |m: String| error(Some(value.span()), format!("[{SECTION}] {m}"));
        match key.get_ref().as_ref() {
            "samples" => samples = whole(value.get_ref(), "samples", SAMPLES_RANGE).map_err(at)?,
            "seed" => seed = seed_of(value.get_ref()).map_err(at)?,
            "sampling" => sampling = sampling_of(value.get_ref()).map_err(at)?,
            name => {
                let spec = uncertain_spec(name).map_err(at)?;
                if keys.iter().any(|k: &Uncertain| k.spec == spec) {
                    return Err(at(format!("`{}` is given twice", spec.key)));
                }
                let distribution = distribution(spec, value.get_ref()).map_err(at)?;
                let line = Some(line_of(text, value.span().start));
                keys.push(Uncertain {
                    spec,
                    distribution,
                    line,
                });
            }
        }
    }
    if keys.is_empty() {
        let m = format!("[{SECTION}] names no uncertain key; e.g. friction_coefficient = {{ uniform = [0.3, 0.7] }}");
        return Err(error(Some(section.span()), m));
    }
    let mut u = Uncertainty::sampled(keys, samples, seed, sampling);
    u.source_name = source_name.to_string();
    Ok(Some(u))
}

/// The uncertainty of a file's `[uncertainty]` section (`--uncertainty FILE`); a file without
/// one is an error.
pub fn from_file(path: &Path) -> Result<Uncertainty, PresetError> {
    let name = path.display().to_string();
    from_preset(&read_text(path)?, &name)?.ok_or_else(|| PresetError {
        source_name: name,
        line: None,
        message: format!("no [{SECTION}] section"),
    })
}

/// The section as preset text that [`from_preset`] reads back to the same uncertainty (values
/// SI, written to round-trip): what a checkpoint records.
pub fn to_toml(u: &Uncertainty) -> String {
    let mut text = format!("[{SECTION}]\nsamples = {}\nseed = {}\n", u.samples, u.seed);
    if u.sampling != Sampling::default() {
        text.push_str(&format!("sampling = \"{}\"\n", u.sampling.name()));
    }
    for k in &u.keys {
        let d = match k.distribution {
            Distribution::Uniform { lo, hi } => format!("uniform = [{lo:?}, {hi:?}]"),
            Distribution::Normal { mean, sd } => format!("normal = [{mean:?}, {sd:?}]"),
            Distribution::Relative { share } => format!("relative = {share:?}"),
        };
        text.push_str(&format!("{} = {{ {d} }}\n", k.spec.key));
    }
    text
}

/// A key that may be uncertain: a [robot] or [drive] key.
fn uncertain_spec(name: &str) -> Result<&'static ParamSpec, String> {
    spec(name).filter(|s| s.section.is_design()).ok_or_else(|| {
        let allowed: Vec<&str> = PARAMS
            .iter()
            .filter(|p| p.section.is_design())
            .map(|p| p.key)
            .collect();
        format!(
            "unknown key `{}`; allowed: samples, seed, sampling, {}",
            cut(name),
            allowed.join(", ")
        )
    })
}

/// `{ uniform = [lo, hi] }`, `{ normal = [mean, sd] }` or `{ relative = share }`, checked.
fn distribution(spec: &ParamSpec, v: &DeValue<'_>) -> Result<Distribution, String> {
    let key = spec.key;
    let table = v
        .as_table()
        .filter(|t| t.len() == 1)
        .ok_or_else(|| format!("`{key}` must be one of {DISTRIBUTIONS}"))?;
    let (name, value) = table.iter().next().expect("one entry");
    let in_range = |what: &str, x: f64| {
        spec.check(x)
            .map_err(|e| format!("`{key}` {what} {e}"))
            .map(|()| x)
    };
    match name.get_ref().as_ref() {
        "uniform" => {
            let [lo, hi] = pair(spec, value.get_ref(), "uniform = [lo, hi]")?;
            let (lo, hi) = (in_range("lower bound", lo)?, in_range("upper bound", hi)?);
            if lo >= hi {
                return Err(format!(
                    "`{key}` uniform needs lo < hi, got [{}, {}]",
                    short_number(lo),
                    short_number(hi)
                ));
            }
            Ok(Distribution::Uniform { lo, hi })
        }
        "normal" => {
            let [mean, sd] = pair(spec, value.get_ref(), "normal = [mean, sd]")?;
            let mean = in_range("mean", mean)?;
            if !(sd > 0.0 && sd.is_finite()) {
                return Err(format!(
                    "`{key}` normal needs sd > 0, got {}",
                    short_number(sd)
                ));
            }
            Ok(Distribution::Normal { mean, sd })
        }
        "relative" => {
            let share = number_of(value.get_ref())
                .filter(|s| *s > 0.0 && *s <= 1.0)
                .ok_or_else(|| {
                    format!("`{key}` relative must be a share in (0, 1], e.g. 0.05 for 5 %")
                })?;
            Ok(Distribution::Relative { share })
        }
        other => Err(format!(
            "`{key}`: unknown distribution `{}`; allowed: {DISTRIBUTIONS}",
            cut(other)
        )),
    }
}

/// Two values of the key, each a number (SI) or a string with a unit.
fn pair(spec: &ParamSpec, v: &DeValue<'_>, form: &str) -> Result<[f64; 2], String> {
    let items = v
        .as_array()
        .filter(|a| a.len() == 2)
        .ok_or_else(|| format!("`{}` must be {form}", spec.key))?;
    let one = |item: &toml::Spanned<DeValue<'_>>| {
        let value = item.get_ref();
        spec.value_of(number_of(value), value.as_str(), || {
            format!(
                "`{}` {form}: each value a number or a string with a unit ({})",
                spec.key,
                spec.quantity.units_text()
            )
        })
    };
    Ok([one(&items[0])?, one(&items[1])?])
}

/// A whole number in `[lo, hi]`.
fn whole(v: &DeValue<'_>, key: &str, (lo, hi): (usize, usize)) -> Result<usize, String> {
    number_of(v)
        .filter(|n| n.fract() == 0.0 && *n >= lo as f64 && *n <= hi as f64)
        .map(|n| n as usize)
        .ok_or_else(|| format!("`{key}` must be a whole number in [{lo}, {hi}]"))
}

/// A sampling scheme's name.
fn sampling_of(v: &DeValue<'_>) -> Result<Sampling, String> {
    let names: Vec<String> = Sampling::ALL
        .iter()
        .map(|s| format!("\"{}\"", s.name()))
        .collect();
    v.as_str()
        .and_then(Sampling::from_name)
        .ok_or_else(|| format!("`sampling` must be one of {}", names.join(", ")))
}

/// A seed, with the range of the optimiser's.
fn seed_of(v: &DeValue<'_>) -> Result<u64, String> {
    let s = spec("seed").expect("seed is a key");
    let n = number_of(v)
        .ok_or_else(|| format!("`seed` must be a number, allowed {}", s.range_text()))?;
    s.check(n).map_err(|e| format!("`seed` {e}"))?;
    Ok(n as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_written_section_reads_back_the_same() {
        let text = "[uncertainty]\nsamples = 7\nseed = 12\nsampling = \"sobol\"\n\
            friction_coefficient = { uniform = [0.3, 0.7] }\n\
            damping = { normal = [\"150 N*s/m\", 20.1] }\nvertical_mass = { relative = 0.05 }\n";
        let u = from_preset(text, "t").unwrap().unwrap();
        let again = from_preset(&to_toml(&u), "t").unwrap().unwrap();
        assert_eq!(super::super::describe(&again), super::super::describe(&u));
        assert_eq!(to_toml(&again), to_toml(&u));
    }

    #[test]
    fn the_section_reads_with_units_and_defaults() {
        let text = "[drive]\nfrequency = 9306\n[uncertainty]\n\
            friction_coefficient = { uniform = [0.3, 0.7] }\n\
            damping = { normal = [\"150 N*s/m\", 20.0] }\n\
            vertical_mass = { relative = 0.05 }\nsamples = 64\n";
        let u = from_preset(text, "u.toml").unwrap().unwrap();
        assert_eq!((u.samples, u.seed, u.keys.len()), (64, DEFAULT_SEED, 3));
        assert_eq!(
            u.keys[1].distribution,
            Distribution::Normal {
                mean: 150.0,
                sd: 20.0
            }
        );
        assert!(from_preset("[drive]\nphase = 1\n", "u.toml")
            .unwrap()
            .is_none());
        // The design part of such a preset still reads.
        assert!(stickslip_engine::model::preset::parse(text, "u.toml").is_ok());
    }

    #[test]
    fn bad_sections_name_the_file_line_key_and_what_is_allowed() {
        for (bad, line, says) in [
            (
                "[uncertainty]\nfriction = { uniform = [0, 1] }\n",
                2,
                "unknown key `friction`; allowed: samples, seed, sampling, main_mass",
            ),
            (
                "[uncertainty]\n\ndamping = { lognormal = [1, 2] }\n",
                3,
                "unknown distribution `lognormal`",
            ),
            (
                "[uncertainty]\nfriction_coefficient = { uniform = [0.3, 2] }\n",
                2,
                "`friction_coefficient` upper bound must lie in [0.0001, 1.5]",
            ),
            (
                "[uncertainty]\ndamping = { normal = [150, 0] }\n",
                2,
                "sd > 0",
            ),
            (
                "[uncertainty]\ndamping = { normal = [150, 1] }\nsamples = 1\n",
                3,
                "`samples` must be a whole number in [2, 4096]",
            ),
            (
                "[uncertainty]\ndamping = { normal = [150, 1] }\nsamples = 5000\n",
                3,
                "[2, 4096]",
            ),
            ("[uncertainty]\nseed = 1\n", 1, "names no uncertain key"),
            (
                "[uncertainty]\ndamping = { normal = [150, 1] }\nsampling = \"halton\"\n",
                3,
                "`sampling` must be one of \"latin\", \"sobol\", \"random\"",
            ),
            (
                "[uncertainty]\nsettle_tolerance = { relative = 0.1 }\n",
                2,
                "unknown key `settle_tolerance`",
            ),
            (
                "[uncertainty]\nvertical_mass = { relative = 0 }\n",
                2,
                "(0, 1]",
            ),
            (
                "[uncertainty]\nfrequency = { uniform = [\"5 kg\", 6000] }\n",
                2,
                "Hz",
            ),
        ] {
            let e = from_preset(bad, "u.toml").unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("u.toml:{line}:")) && e.contains(says),
                "{bad}: {e}"
            );
        }
    }
}
