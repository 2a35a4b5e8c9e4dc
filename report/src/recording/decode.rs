//! The recording's JSON read without building a `serde_json::Value` per message: each message
//! object straight into its fields ([`ObjectSeed`]), and a JSON Schema into its property names
//! and descriptions ([`schema_fields`]).

use serde::de::{self, DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor};
use std::borrow::Cow;
use std::fmt;

/// One JSON value of a message field, as the tables keep it.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Field {
    Number(f64),
    Text(String),
    Array(Vec<f64>),
    Other,
}

/// Deserializes one JSON object into `(key, value)` pairs, in document order (a map would sort
/// them), borrowing keys from the input where it can.
pub(super) struct ObjectSeed<'a, 'de> {
    pub(super) out: &'a mut Vec<(Cow<'de, str>, Field)>,
}

impl<'de> DeserializeSeed<'de> for ObjectSeed<'_, 'de> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for ObjectSeed<'_, 'de> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON object")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while let Some(key) = map.next_key::<Key<'de>>()? {
            let value = map.next_value::<Field>()?;
            self.out.push((key.0, value));
        }
        Ok(())
    }
}

struct Key<'de>(Cow<'de, str>);

impl<'de> de::Deserialize<'de> for Key<'de> {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Key<'de>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a string key")
            }
            fn visit_borrowed_str<E: de::Error>(self, v: &'de str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Borrowed(v)))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Owned(v.to_string())))
            }
        }
        d.deserialize_str(V)
    }
}

impl<'de> de::Deserialize<'de> for Field {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Field;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a JSON value")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Field, E> {
                Ok(Field::Number(v))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Field, E> {
                Ok(Field::Number(v as f64))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Field, E> {
                Ok(Field::Number(v as f64))
            }
            fn visit_bool<E>(self, v: bool) -> Result<Field, E> {
                Ok(Field::Number(if v { 1.0 } else { 0.0 }))
            }
            fn visit_unit<E>(self) -> Result<Field, E> {
                Ok(Field::Number(f64::NAN))
            }
            fn visit_none<E>(self) -> Result<Field, E> {
                Ok(Field::Number(f64::NAN))
            }
            fn visit_str<E>(self, v: &str) -> Result<Field, E> {
                Ok(Field::Text(v.to_string()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Field, A::Error> {
                let mut items = Vec::new();
                while let Some(item) = seq.next_element::<Field>()? {
                    items.push(match item {
                        Field::Number(x) => x,
                        _ => f64::NAN,
                    });
                }
                Ok(Field::Array(items))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Field, A::Error> {
                while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
                Ok(Field::Other)
            }
        }
        d.deserialize_any(V)
    }
}

/// The fields a JSON Schema's `properties` lists, in order: (name, description, is text).
/// Array-typed fields are left out (their length shows only in the messages). A schema that is
/// not such an object yields nothing.
pub(super) fn schema_fields(schema: &[u8]) -> Vec<(String, String, bool)> {
    let mut entries: Vec<(String, serde_json::Value)> = Vec::new();
    let mut de = serde_json::Deserializer::from_slice(schema);
    if (SchemaSeed { out: &mut entries })
        .deserialize(&mut de)
        .is_err()
    {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (name, prop) in entries {
        let types: Vec<&str> = match &prop["type"] {
            serde_json::Value::String(s) => vec![s.as_str()],
            serde_json::Value::Array(a) => a.iter().filter_map(|v| v.as_str()).collect(),
            _ => Vec::new(),
        };
        if types.contains(&"array") || types.contains(&"object") {
            continue;
        }
        let description = prop["description"].as_str().unwrap_or("").to_string();
        out.push((name, description, types == ["string"]));
    }
    out
}

/// The top-level schema object: finds `properties` and hands it to [`PropertiesSeed`].
struct SchemaSeed<'a> {
    out: &'a mut Vec<(String, serde_json::Value)>,
}

impl<'de> DeserializeSeed<'de> for SchemaSeed<'_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for SchemaSeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON Schema object")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while let Some(key) = map.next_key::<Key<'de>>()? {
            if key.0 == "properties" {
                map.next_value_seed(PropertiesSeed {
                    out: &mut *self.out,
                })?;
            } else {
                map.next_value::<IgnoredAny>()?;
            }
        }
        Ok(())
    }
}

/// A schema's `properties` object, in document order.
struct PropertiesSeed<'a> {
    out: &'a mut Vec<(String, serde_json::Value)>,
}

impl<'de> DeserializeSeed<'de> for PropertiesSeed<'_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for PropertiesSeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON object of properties")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while let Some(key) = map.next_key::<Key<'de>>()? {
            let value = map.next_value::<serde_json::Value>()?;
            self.out.push((key.0.into_owned(), value));
        }
        Ok(())
    }
}
