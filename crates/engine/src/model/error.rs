//! Why a key or a value was refused, as types: what callers match on, and each one's message
//! written once. The messages name what is wrong; the caller adds where (a preset's file and
//! line, an option's name). A `String` error can take any of them with `?`.

use super::text::cut;
use super::PARAMS;

/// A number refused by a key's range or kind; the message reads on after the key's name
/// ("`phase` must be a finite number, allowed …").
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ValueError {
    /// NaN or infinite.
    #[error("must be a finite number, allowed {range}")]
    NotFinite {
        /// The allowed range in words (`[0.01, 0.2] kg`).
        range: String,
    },
    /// Outside the range.
    #[error("must lie in {range}, got {value}")]
    OutOfRange {
        /// The allowed range in words.
        range: String,
        /// The value, as short as it reads exactly.
        value: String,
    },
    /// A fraction where the key counts whole things.
    #[error("must be a whole number, got {value}")]
    NotWhole {
        /// The value.
        value: String,
    },
}

/// Text that is not a value of a quantity (`9.306 kHz`, `0.35pi`, `1e4` are).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// No number where one was expected.
    #[error("`{}` is not a number", cut(text))]
    NotANumber {
        /// What was given.
        text: String,
    },
    /// A symbol that is no unit of the quantity.
    #[error(
        "`{}`: `{}` is not a unit of {quantity}; it takes {units}",
        cut(text),
        cut(symbol)
    )]
    NotAUnit {
        /// What was given.
        text: String,
        /// The symbol after the number.
        symbol: String,
        /// The quantity's name (`frequency`).
        quantity: &'static str,
        /// The units it takes, in words.
        units: String,
    },
    /// A name that is no waveform shape.
    #[error("`{}` is not a waveform shape; allowed: {allowed}", cut(text))]
    NotAShape {
        /// What was given.
        text: String,
        /// The shapes, in words.
        allowed: String,
    },
    /// A bare number where the unit is required.
    #[error("`{}`: give the {quantity} with a unit: {units}", cut(text))]
    UnitRequired {
        /// What was given.
        text: String,
        /// The quantity's name.
        quantity: &'static str,
        /// The units it takes.
        units: String,
    },
}

/// A key, or a key's value, refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum KeyError {
    /// No such key (or label) in [`PARAMS`].
    #[error("unknown key `{}`; {}", cut(name), suggestion(name, PARAMS.iter().flat_map(|p| [p.key, p.label]), KEYS_LISTED))]
    Unknown {
        /// The name given.
        name: String,
    },
    /// The key given twice, under one name or two.
    #[error("{}", twice_text(key, first, second))]
    Twice {
        /// The key.
        key: &'static str,
        /// The name it was given by first.
        first: String,
        /// The name it was given by again.
        second: String,
    },
    /// A value refused by the key's range.
    #[error("`{key}` {error}")]
    Value {
        /// The key.
        key: &'static str,
        /// Why.
        error: ValueError,
    },
    /// Text that is no value of the key.
    #[error("`{key}`: {error}")]
    Parse {
        /// The key.
        key: &'static str,
        /// Why.
        error: UnitError,
    },
    /// Not of the form `KEY=VALUE`.
    #[error("`{}` is not KEY=VALUE", cut(text))]
    NotAssignment {
        /// What was given.
        text: String,
    },
}

/// Where a user finds every key, with its unit and range.
const KEYS_LISTED: &str =
    "every key is listed, with its unit and range, by `stickslip preset table4`";

/// The name nearest `given` among `names` when it is close enough to be a slip of the keyboard
/// ("did you mean `frequency`?"), else where every name is listed.
pub fn suggestion<'a>(
    given: &str,
    names: impl IntoIterator<Item = &'a str>,
    listed: &str,
) -> String {
    match nearest(given, names) {
        Some(name) => format!("did you mean `{name}`?"),
        None => listed.to_string(),
    }
}

/// The name nearest `given` by edit distance, if within a third of its length (at least one
/// edit): `frequncy` finds `frequency`, `speed` finds nothing.
pub fn nearest<'a>(given: &str, names: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let given = given.trim();
    let limit = (given.chars().count() / 3).max(1);
    (names.into_iter())
        .map(|n| (strsim::damerau_levenshtein(given, n), n))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, n)| n)
}

fn twice_text(key: &str, first: &str, second: &str) -> String {
    if first == second {
        format!("key `{}` is given twice", cut(second))
    } else {
        format!(
            "key `{key}` is given twice, as `{}` and as `{}`",
            cut(first),
            cut(second)
        )
    }
}

macro_rules! into_string {
    ($($error:ty),*) => {$(
        impl From<$error> for String {
            fn from(e: $error) -> String {
                e.to_string()
            }
        }
    )*};
}
into_string!(ValueError, UnitError, KeyError);
