//! The recording's contract: what a hilrig MCAP file holds and how. Topic names ([`topic`]),
//! each recorded type's fields ([`fields`]: name, unit and meaning, value), the encoding of a
//! sample and of its schema ([`json`]), and the metadata the file carries ([`meta`]).
//!
//! Why here, beside the wire types: a recording is what crossed the wire, written down. The
//! logger writes it; replay, the report, the CSV export and identification read it, each
//! possibly built at another time. With one table per recorded type, next to the struct it
//! records, the writer and every reader derive the same field list, and a field renamed or
//! added to a wire type fails to compile until the table says how it is recorded — instead of a
//! reader silently finding no such column. Another encoding of the samples (binary instead of
//! JSON) is one more module beside [`json`] that walks the same tables.
//!
//! A recorded type implements [`Recorded`]: its schema name and its [`Field`]s in declaration
//! order. Each field's `get` reads its [`Value`] from a sample. [`fields`] also names every field
//! one by one (`fields::PLANT_STATE.speed_mps`), for readers that want a particular column.

pub mod fields;
pub mod json;
pub mod meta;
pub mod topic;

use crate::FixedStr;

/// A type the logger records: one MCAP schema, one message per sample.
pub trait Recorded: Sized + Default + 'static {
    /// The schema name in the MCAP file (`hilrig.PlantState`), also the JSON Schema's title.
    const SCHEMA_NAME: &'static str;
    /// The recorded fields, in the order of the struct's declaration (and of every message).
    const FIELDS: &'static [Field<Self>];
}

/// One recorded field of `T`.
pub struct Field<T> {
    /// The field's name, in the struct and in the recording (`speed_mps`).
    pub name: &'static str,
    /// Its unit first, then what it means (`m/s, from the cycle`); empty for a plain count or
    /// an index. The JSON Schema's `description`.
    pub description: &'static str,
    /// Reads the field from a sample.
    pub get: fn(&T) -> Value<'_>,
}

// By hand: derives would demand `T: Clone`/`T: Debug`, which a table of accessors does not need.
impl<T> Clone for Field<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Field<T> {}

impl<T> std::fmt::Debug for Field<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Field")
            .field("name", &self.name)
            .field("description", &self.description)
            .finish_non_exhaustive()
    }
}

impl<T> Field<T> {
    /// The field of `sample` as a number: a float or an integer (`u64` as `f64`); `None` for an
    /// array or text.
    pub fn number(&self, sample: &T) -> Option<f64> {
        (self.get)(sample).number()
    }
}

/// The value of one recorded field of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value<'a> {
    /// A float; it may be non-finite (NaN: not known, +∞: not limited).
    Float(f64),
    /// A count, tick, code or bit set (`u32` fields widened).
    Integer(u64),
    /// Floats by index (per unit index, of length [`crate::MAX_AXLES`]).
    Floats(&'a [f64]),
    /// Counts by index.
    Integers(&'a [u64]),
    /// Text.
    Text(&'a str),
}

impl Value<'_> {
    /// A float or an integer as `f64`; `None` for an array or text.
    pub fn number(&self) -> Option<f64> {
        match *self {
            Value::Float(x) => Some(x),
            Value::Integer(n) => Some(n as f64),
            _ => None,
        }
    }
}

/// A field type the tables can record.
pub(crate) trait ToValue {
    /// The field as a [`Value`].
    fn to_value(&self) -> Value<'_>;
}

impl ToValue for f64 {
    fn to_value(&self) -> Value<'_> {
        Value::Float(*self)
    }
}

impl ToValue for u64 {
    fn to_value(&self) -> Value<'_> {
        Value::Integer(*self)
    }
}

impl ToValue for u32 {
    fn to_value(&self) -> Value<'_> {
        Value::Integer(u64::from(*self))
    }
}

impl<const N: usize> ToValue for [f64; N] {
    fn to_value(&self) -> Value<'_> {
        Value::Floats(self)
    }
}

impl<const N: usize> ToValue for [u64; N] {
    fn to_value(&self) -> Value<'_> {
        Value::Integers(self)
    }
}

impl<const N: usize> ToValue for FixedStr<N> {
    fn to_value(&self) -> Value<'_> {
        Value::Text(self.as_str())
    }
}

#[cfg(test)]
mod tests;
