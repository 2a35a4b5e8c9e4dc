//! The recording's encoding: each sample one JSON object, each topic's schema a JSON Schema.
//!
//! JSON with a JSON Schema is an MCAP encoding the Foxglove app plots and every `mcap` reader
//! decodes without extra packages. Both are made from the [`Recorded`] tables, so a message and
//! its schema list the same fields in the same order. Floats print in Rust's shortest
//! round-trip form (deterministic: equal bits, equal text, and they read back to the same
//! bits); non-finite values, which JSON cannot carry, are written as `null`. Arrays keep every
//! element at its index (`null` for a non-finite one).

use super::{Field, Recorded, Value};
use std::fmt::Write;

/// The MCAP message encoding of every recorded channel.
pub const MESSAGE_ENCODING: &str = "json";
/// The MCAP schema encoding of every recorded schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Appends `sample` as one JSON object of every recorded field.
pub fn write<T: Recorded>(sample: &T, out: &mut String) {
    write_fields(sample, T::FIELDS, out);
}

/// Appends `sample` as one JSON object of `fields` only (a partial message, for tests of
/// readers).
pub fn write_fields<T>(sample: &T, fields: &[Field<T>], out: &mut String) {
    out.push('{');
    for (i, field) in fields.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push('"');
        out.push_str(field.name);
        out.push_str("\":");
        write_value((field.get)(sample), out);
    }
    out.push('}');
}

/// The JSON Schema of `T`'s messages.
pub fn schema<T: Recorded>() -> String {
    schema_of(T::FIELDS)
}

/// The JSON Schema of messages holding `fields` of `T` only.
pub fn schema_of<T: Recorded>(fields: &[Field<T>]) -> String {
    let mut s = String::from("{\"type\":\"object\",\"title\":\"");
    s.push_str(T::SCHEMA_NAME);
    s.push_str("\",\"properties\":{");
    let example = T::default();
    for (i, field) in fields.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        let _ = write!(
            s,
            "\"{}\":{{\"type\":{},\"description\":\"{}\"}}",
            field.name,
            json_type((field.get)(&example)),
            field.description
        );
    }
    s.push_str("}}");
    s
}

/// The JSON Schema `type` of a value's kind (a float may be `null`: non-finite).
fn json_type(value: Value<'_>) -> &'static str {
    match value {
        Value::Float(_) => "[\"number\", \"null\"]",
        Value::Integer(_) => "\"integer\"",
        Value::Floats(_) | Value::Integers(_) => "\"array\"",
        Value::Text(_) => "\"string\"",
    }
}

fn write_value(value: Value<'_>, out: &mut String) {
    match value {
        Value::Float(x) => write_float(x, out),
        Value::Integer(n) => out.push_str(itoa::Buffer::new().format(n)),
        Value::Floats(items) => write_array(items, out, |x, out| write_float(*x, out)),
        Value::Integers(items) => write_array(items, out, |n, out| {
            out.push_str(itoa::Buffer::new().format(*n))
        }),
        Value::Text(text) => write_text(text, out),
    }
}

fn write_float(x: f64, out: &mut String) {
    if x.is_finite() {
        // The shortest text that reads back to the same bits (like `{}`, 2–3× faster).
        out.push_str(ryu::Buffer::new().format_finite(x));
    } else {
        out.push_str("null");
    }
}

fn write_array<X>(items: &[X], out: &mut String, item: impl Fn(&X, &mut String)) {
    out.push('[');
    for (i, x) in items.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        item(x, out);
    }
    out.push(']');
}

/// A JSON string: quotes, backslashes and control characters escaped.
pub(super) fn write_text(text: &str, out: &mut String) {
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}
