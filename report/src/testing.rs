//! Small recordings for tests, laid out as the logger lays its files out: JSON messages on
//! channels with JSON Schemas from the recording's tables ([`hilrig_ipc_schema::recording`]),
//! metadata records, zstd chunks. A channel or a message may hold only some of its type's
//! fields, so a test writes just what its reader needs.
//!
//! Why here: the report's tests, identification's and replay's all need such files, and this
//! crate, which reads recordings, already depends on `mcap`. Not part of the crate's API
//! (hidden from its docs).

use hilrig_ipc_schema::recording::{Field, Recorded, json};
use std::collections::BTreeMap;
use std::io::Cursor;

/// An MCAP file being written in memory.
pub struct TestRecording {
    out: mcap::Writer<Cursor<Vec<u8>>>,
    channels: BTreeMap<String, u16>,
    sequence: u32,
}

/// Log time of a simulated time `time_s`, ns (rounded, as the logger does).
pub fn ns(time_s: f64) -> u64 {
    (time_s * 1e9).round() as u64
}

impl TestRecording {
    /// An empty file whose chunks close at `chunk_bytes`.
    pub fn new(chunk_bytes: u64) -> TestRecording {
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(chunk_bytes))
            .profile("");
        TestRecording {
            out: mcap::Writer::with_options(Cursor::new(Vec::new()), options).unwrap(),
            channels: BTreeMap::new(),
            sequence: 0,
        }
    }

    /// A JSON channel `topic` of `T` whose schema lists `fields` (all: `T::FIELDS`).
    pub fn channel<T: Recorded>(&mut self, topic: &str, fields: &[Field<T>]) {
        self.foreign_channel(topic, T::SCHEMA_NAME, &json::schema_of(fields));
    }

    /// A JSON channel `topic` with a schema of any name and text (a file not from hilrig).
    pub fn foreign_channel(&mut self, topic: &str, schema_name: &str, schema_text: &str) {
        let sid = self
            .out
            .add_schema(schema_name, json::SCHEMA_ENCODING, schema_text.as_bytes())
            .unwrap();
        let cid = self
            .out
            .add_channel(sid, topic, json::MESSAGE_ENCODING, &BTreeMap::new())
            .unwrap();
        self.channels.insert(topic.to_string(), cid);
    }

    /// A message of `fields` of `sample` on `topic`, logged at `log_time_ns`.
    pub fn sample<T>(&mut self, topic: &str, log_time_ns: u64, sample: &T, fields: &[Field<T>]) {
        let mut text = String::new();
        json::write_fields(sample, fields, &mut text);
        self.message(topic, log_time_ns, &text);
    }

    /// A message of any text on `topic`, logged at `log_time_ns`.
    pub fn message(&mut self, topic: &str, log_time_ns: u64, text: &str) {
        self.out
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: self.channels[topic],
                    sequence: self.sequence,
                    log_time: log_time_ns,
                    publish_time: log_time_ns,
                },
                text.as_bytes(),
            )
            .unwrap();
        self.sequence += 1;
    }

    /// A metadata record `name` of `entries` (key, value).
    pub fn metadata(&mut self, name: &str, entries: &[(&str, &str)]) {
        self.out
            .write_metadata(&mcap::records::Metadata {
                name: name.to_string(),
                metadata: entries
                    .iter()
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect(),
            })
            .unwrap();
    }

    /// The finished file.
    pub fn finish(mut self) -> Vec<u8> {
        self.out.finish().unwrap();
        self.out.into_inner().into_inner()
    }
}
