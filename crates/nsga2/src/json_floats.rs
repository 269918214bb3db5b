//! JSON has no infinities or NaN (crowding distances are infinite at a front's ends, a failed
//! evaluation reports NaN): such values are written as the strings `inf`, `-inf` and `nan`.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum Float {
    Number(f64),
    Text(String),
}

fn wrap(v: f64) -> Float {
    if v.is_finite() {
        Float::Number(v)
    } else {
        Float::Text(v.to_string().to_lowercase())
    }
}

fn unwrap<E: serde::de::Error>(f: Float) -> Result<f64, E> {
    match f {
        Float::Number(v) => Ok(v),
        Float::Text(t) => t
            .parse()
            .map_err(|_| E::custom(format!("not a number: {t}"))),
    }
}

pub mod one {
    use super::*;
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        wrap(*v).serialize(s)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        unwrap(Float::deserialize(d)?)
    }
}

pub mod many {
    use super::*;
    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        v.iter().map(|x| wrap(*x)).collect::<Vec<_>>().serialize(s)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<Float>::deserialize(d)?
            .into_iter()
            .map(unwrap)
            .collect()
    }
}
