//! Deserializers that take numbers or strings, and lists or comma-separated strings, so that
//! flat string maps (URL queries) deserialize as JSON does.

use serde::de::{self, Deserializer, SeqAccess, Visitor};

/// A list as it came: a string (to split) or numbers.
pub(crate) enum Numbers {
    /// A string, not yet split.
    Text(String),
    /// A list of numbers (each a number or a numeric string).
    List(Vec<f64>),
}

fn parse_number<E: de::Error>(s: &str) -> Result<f64, E> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| E::custom(format!("{:?} is not a number", crate::error::clip(s))))
}

struct NumberVisitor;

impl<'de> Visitor<'de> for NumberVisitor {
    type Value = f64;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a number (or a string holding one)")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        Ok(v)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<f64, E> {
        parse_number(v)
    }
}

/// A present optional field (flat string maps have no "option" to offer, so a field's
/// presence is its `Some`; its absence is the default `None`).
pub(crate) fn some<'de, D: Deserializer<'de>, T: serde::Deserialize<'de>>(
    d: D,
) -> Result<Option<T>, D::Error> {
    T::deserialize(d).map(Some)
}

/// A number, or a string holding one.
pub(crate) fn number<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    d.deserialize_any(NumberVisitor)
}

/// [`number`], present.
pub(crate) fn opt_number<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    number(d).map(Some)
}

struct NumbersVisitor;

impl<'de> Visitor<'de> for NumbersVisitor {
    type Value = Numbers;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a list of numbers, or a string of comma-separated numbers")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Numbers, E> {
        Ok(Numbers::List(vec![v]))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Numbers, E> {
        Ok(Numbers::List(vec![v as f64]))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Numbers, E> {
        Ok(Numbers::List(vec![v as f64]))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Numbers, E> {
        Ok(Numbers::Text(v.to_string()))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Numbers, A::Error> {
        #[derive(serde::Deserialize)]
        struct One(#[serde(deserialize_with = "number")] f64);
        let mut out = vec![];
        while let Some(One(v)) = seq.next_element()? {
            out.push(v);
            if out.len() > 16 {
                return Err(de::Error::custom("too many numbers in a list"));
            }
        }
        Ok(Numbers::List(out))
    }
}

/// A list of numbers or a string, not yet split.
pub(crate) fn numbers<'de, D: Deserializer<'de>>(d: D) -> Result<Numbers, D::Error> {
    d.deserialize_any(NumbersVisitor)
}

fn list<E: de::Error>(n: Numbers) -> Result<Vec<f64>, E> {
    match n {
        Numbers::List(v) => Ok(v),
        Numbers::Text(t) => t.split(',').map(parse_number).collect(),
    }
}

/// A list of numbers (any length; lengths are checked by `validate`).
pub(crate) fn opt_list<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
    list(numbers(d)?).map(Some)
}

/// A list of exactly `N` numbers.
pub(crate) fn opt_array<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Option<[f64; N]>, D::Error> {
    let v: Vec<f64> = list(numbers(d)?)?;
    let n = v.len();
    v.try_into()
        .map(Some)
        .map_err(|_| de::Error::custom(format!("expected {N} comma-separated numbers, got {n}")))
}

struct NamesVisitor;

impl<'de> Visitor<'de> for NamesVisitor {
    type Value = Vec<String>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a list of names, or a string of comma-separated names")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Vec<String>, E> {
        Ok(v.split(',').map(|s| s.trim().to_string()).collect())
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<String>, A::Error> {
        let mut out = vec![];
        while let Some(s) = seq.next_element::<String>()? {
            out.push(s);
            if out.len() > 64 {
                return Err(de::Error::custom("too many names in a list"));
            }
        }
        Ok(out)
    }
}

/// A list of names or a comma-separated string of them.
pub(crate) fn opt_names<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<String>>, D::Error> {
    d.deserialize_any(NamesVisitor).map(Some)
}
