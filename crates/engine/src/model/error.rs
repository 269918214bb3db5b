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
    /// No such key in [`PARAMS`].
    #[error("unknown key `{}`; known keys: {}", cut(name), known_keys())]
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

fn known_keys() -> String {
    let all: Vec<&str> = PARAMS.iter().map(|p| p.key).collect();
    all.join(", ")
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
