//! The writer thread: JSON encoding, compression and MCAP writing, off the receive path.
//!
//! Chunks are small (64 KiB) so a logger killed mid-run leaves a file whose complete chunks
//! still read (and `mcap recover` rebuilds the rest). Message log times are the samples'
//! simulated times, so two lockstep runs write the same messages with the same times.

use crate::records::Record;
use anyhow::{Context, Result, anyhow};
use hilrig_ipc_schema::{AxleCommand, AxleFeedback, PlantState, PlantTiming, RigStatus};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::PathBuf;
use std::thread::JoinHandle;

/// What a topic carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    State,
    Status,
    Command,
    Feedback,
    Timing,
}

/// The topics of one recording, in channel order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Topics {
    entries: Vec<(String, Kind)>,
}

impl Topics {
    pub(crate) fn add(&mut self, name: &str, kind: Kind) -> usize {
        self.entries.push((name.to_string(), kind));
        self.entries.len() - 1
    }
    pub(crate) fn len(&self) -> usize {
        self.entries.len()
    }
    pub(crate) fn names(&self) -> Vec<String> {
        self.entries.iter().map(|(n, _)| n.clone()).collect()
    }
}

/// A sample on its way to the file (fixed size, `Copy` payloads).
pub(crate) enum Sample {
    State(PlantState),
    Status(RigStatus),
    /// Topic index and the command.
    Command(usize, AxleCommand),
    /// Topic index and the feedback.
    Feedback(usize, AxleFeedback),
    /// Topic index and the live timing counters.
    Timing(usize, PlantTiming),
    /// End of recording, with the samples lost per topic (in topic order).
    End(Vec<(String, u64)>),
}

fn ns(time_s: f64) -> u64 {
    if time_s.is_finite() && time_s > 0.0 {
        (time_s * 1e9).round() as u64
    } else {
        0
    }
}

/// Messages per topic, in topic order.
pub(crate) type TopicCounts = Vec<(String, u64)>;

/// Starts the writer; the handle yields messages written per topic.
pub(crate) fn spawn(
    path: PathBuf,
    topics: Topics,
    metadata: Vec<(String, String)>,
    rate_hz: f64,
    rx: crossbeam::channel::Receiver<Sample>,
) -> Result<JoinHandle<Result<TopicCounts>>> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create '{}'", dir.display()))?;
    }
    let file = std::fs::File::create(&path)
        .with_context(|| format!("cannot create '{}'", path.display()))?;
    let options = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(64 * 1024))
        .profile("")
        .library(format!("hilrig {}", env!("CARGO_PKG_VERSION")));
    let mut out = mcap::Writer::with_options(BufWriter::new(file), options)
        .map_err(|e| anyhow!("cannot start MCAP file '{}': {e}", path.display()))?;

    let mut schema_ids = BTreeMap::new();
    for (name, schema) in [
        (PlantState::SCHEMA_NAME, PlantState::json_schema()),
        (RigStatus::SCHEMA_NAME, RigStatus::json_schema()),
        (AxleCommand::SCHEMA_NAME, AxleCommand::json_schema()),
        (AxleFeedback::SCHEMA_NAME, AxleFeedback::json_schema()),
        (PlantTiming::SCHEMA_NAME, PlantTiming::json_schema()),
    ] {
        let id = out.add_schema(name, "jsonschema", schema.as_bytes())?;
        schema_ids.insert(name, id);
    }
    let mut channels = Vec::new();
    for (topic, kind) in &topics.entries {
        let schema = match kind {
            Kind::State => PlantState::SCHEMA_NAME,
            Kind::Status => RigStatus::SCHEMA_NAME,
            Kind::Command => AxleCommand::SCHEMA_NAME,
            Kind::Feedback => AxleFeedback::SCHEMA_NAME,
            Kind::Timing => PlantTiming::SCHEMA_NAME,
        };
        channels.push(out.add_channel(schema_ids[schema], topic, "json", &BTreeMap::new())?);
    }
    out.write_metadata(&mcap::records::Metadata {
        name: "hilrig".to_string(),
        metadata: metadata.into_iter().collect(),
    })?;

    let handle = std::thread::Builder::new()
        .name("mcap-writer".into())
        .spawn(move || -> Result<TopicCounts> {
            let mut counts = vec![0u64; channels.len()];
            let mut sequence = vec![0u32; channels.len()];
            let mut text = String::with_capacity(1024);
            // Feedback carries ticks, not a time: it is logged at the start of the tick whose
            // step used it, consumed_tick·Δ (= (tick_echo + 1)·Δ when it was on time), which is
            // also the time of that tick's command.
            let period_ns = 1e9 / rate_hz;
            let mut drops = Vec::new();
            for sample in rx {
                text.clear();
                let (topic, time) = match &sample {
                    Sample::State(s) => {
                        s.write_json(&mut text);
                        (0, ns(s.time_s))
                    }
                    Sample::Status(s) => {
                        s.write_json(&mut text);
                        (1, ns(s.time_s))
                    }
                    Sample::Command(topic, c) => {
                        c.write_json(&mut text);
                        (*topic, ns(c.time_s))
                    }
                    Sample::Feedback(topic, f) => {
                        f.write_json(&mut text);
                        (*topic, (f.consumed_tick as f64 * period_ns).round() as u64)
                    }
                    Sample::Timing(topic, t) => {
                        t.write_json(&mut text);
                        (*topic, ns(t.time_s))
                    }
                    Sample::End(d) => {
                        drops = d.clone();
                        continue;
                    }
                };
                out.write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: channels[topic],
                        sequence: sequence[topic],
                        log_time: time,
                        publish_time: time,
                    },
                    text.as_bytes(),
                )?;
                sequence[topic] = sequence[topic].wrapping_add(1);
                counts[topic] += 1;
            }
            let mut drop_meta = BTreeMap::new();
            for (name, n) in &drops {
                drop_meta.insert(name.clone(), n.to_string());
            }
            out.write_metadata(&mcap::records::Metadata {
                name: "hilrig.dropped_samples".to_string(),
                metadata: drop_meta,
            })?;
            out.finish()?;
            Ok(topics.names().into_iter().zip(counts).collect())
        })
        .context("cannot start the MCAP writer thread")?;
    Ok(handle)
}
