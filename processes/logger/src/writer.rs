//! The writer thread: encoding (the recording's JSON, [`hilrig_ipc_schema::recording::json`]),
//! compression and MCAP writing, off the receive path.
//!
//! Chunks are small (64 KiB) and closed at least once a second, so a logger killed mid-run
//! leaves a file whose complete chunks still read (and `mcap recover` rebuilds the rest). Message log times are the samples'
//! simulated times, so two lockstep runs write the same messages with the same times.

use anyhow::{Context, Result, anyhow};
use hilrig_ipc_schema::recording::{Recorded, json, meta};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, PlantEnergy, PlantState, PlantTiming, RigEvent, RigStatus,
};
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
    /// `/plant/energy`: the DC circuit every tick (rigs with `[energy]` equipment only).
    Energy,
    Event,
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
    /// Each topic's name and kind, in channel order.
    pub(crate) fn entries(&self) -> &[(String, Kind)] {
        &self.entries
    }
}

/// The schema name a topic kind is recorded with.
pub(crate) fn schema_name(kind: Kind) -> &'static str {
    match kind {
        Kind::State => PlantState::SCHEMA_NAME,
        Kind::Status => RigStatus::SCHEMA_NAME,
        Kind::Command => AxleCommand::SCHEMA_NAME,
        Kind::Feedback => AxleFeedback::SCHEMA_NAME,
        Kind::Timing => PlantTiming::SCHEMA_NAME,
        Kind::Energy => PlantEnergy::SCHEMA_NAME,
        Kind::Event => RigEvent::SCHEMA_NAME,
    }
}

/// The JSON Schema text of a topic kind.
pub(crate) fn json_schema(kind: Kind) -> String {
    match kind {
        Kind::State => json::schema::<PlantState>(),
        Kind::Status => json::schema::<RigStatus>(),
        Kind::Command => json::schema::<AxleCommand>(),
        Kind::Feedback => json::schema::<AxleFeedback>(),
        Kind::Timing => json::schema::<PlantTiming>(),
        Kind::Energy => json::schema::<PlantEnergy>(),
        Kind::Event => json::schema::<RigEvent>(),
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
    /// Topic index and the DC circuit of one tick.
    Energy(usize, PlantEnergy),
    /// Topic index and a supervision event.
    Event(usize, RigEvent),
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

/// Appends `sample` to `text` as the file records it (one JSON object) and returns its topic
/// index and log time in ns; `None` for [`Sample::End`]. The live view encodes with this too, so
/// what it serves is what the file holds.
///
/// Feedback carries ticks, not a time: it is logged at the start of the tick whose step used it,
/// consumed_tick·Δ (= (tick_echo + 1)·Δ when it was on time), which is also the time of that
/// tick's command.
pub(crate) fn encode(sample: &Sample, text: &mut String, period_ns: f64) -> Option<(usize, u64)> {
    Some(match sample {
        Sample::State(s) => {
            json::write(s, text);
            (STATE_TOPIC, ns(s.time_s))
        }
        Sample::Status(s) => {
            json::write(s, text);
            (STATUS_TOPIC, ns(s.time_s))
        }
        Sample::Command(topic, c) => {
            json::write(c, text);
            (*topic, ns(c.time_s))
        }
        Sample::Feedback(topic, f) => {
            json::write(f, text);
            (*topic, (f.consumed_tick as f64 * period_ns).round() as u64)
        }
        Sample::Timing(topic, t) => {
            json::write(t, text);
            (*topic, ns(t.time_s))
        }
        Sample::Energy(topic, e) => {
            json::write(e, text);
            (*topic, ns(e.time_s))
        }
        Sample::Event(topic, e) => {
            json::write(e, text);
            (*topic, ns(e.time_s))
        }
        Sample::End(_) => return None,
    })
}

/// Topic index of `/plant/state` (the first topic the logger adds).
pub(crate) const STATE_TOPIC: usize = 0;
/// Topic index of `/rig/status` (the second).
pub(crate) const STATUS_TOPIC: usize = 1;

/// The open chunk is closed and written out at least this often, so a killed logger loses at
/// most this much of a slow recording (a fast one fills a 64 KiB chunk far sooner).
const FLUSH_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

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
        // Level 1 in this thread: the data are float digits, which level 3 compresses only 4 %
        // better at half the speed, and zstd's worker threads would compete with the rig's
        // processes for the machine's cores (measured in the README, "Recording").
        .compression_level(1)
        .compression_threads(0)
        .profile("")
        .library(format!("hilrig {}", env!("CARGO_PKG_VERSION")));
    let mut out = mcap::Writer::with_options(BufWriter::new(file), options)
        .map_err(|e| anyhow!("cannot start MCAP file '{}': {e}", path.display()))?;

    let mut schema_ids = BTreeMap::new();
    for kind in [
        Kind::State,
        Kind::Status,
        Kind::Command,
        Kind::Feedback,
        Kind::Timing,
        Kind::Energy,
        Kind::Event,
    ] {
        let name = schema_name(kind);
        let id = out.add_schema(name, json::SCHEMA_ENCODING, json_schema(kind).as_bytes())?;
        schema_ids.insert(name, id);
    }
    let mut channels = Vec::new();
    for (topic, kind) in &topics.entries {
        let schema = schema_ids[schema_name(*kind)];
        channels.push(out.add_channel(schema, topic, json::MESSAGE_ENCODING, &BTreeMap::new())?);
    }
    out.write_metadata(&mcap::records::Metadata {
        name: meta::RUN.to_string(),
        metadata: metadata.into_iter().collect(),
    })?;

    let handle = std::thread::Builder::new()
        .name("mcap-writer".into())
        .spawn(move || -> Result<TopicCounts> {
            let mut counts = vec![0u64; channels.len()];
            let mut sequence = vec![0u32; channels.len()];
            let mut text = String::with_capacity(1024);
            let period_ns = 1e9 / rate_hz;
            let mut drops = Vec::new();
            let mut last_flush = std::time::Instant::now();
            let mut unflushed = false;
            loop {
                // A slow topic (or a paused rig) still reaches the disk within FLUSH_EVERY.
                if unflushed && last_flush.elapsed() >= FLUSH_EVERY {
                    out.flush()?;
                    last_flush = std::time::Instant::now();
                    unflushed = false;
                }
                let sample = match rx.recv_timeout(FLUSH_EVERY) {
                    Ok(sample) => sample,
                    Err(crossbeam::channel::RecvTimeoutError::Timeout) => continue,
                    Err(crossbeam::channel::RecvTimeoutError::Disconnected) => break,
                };
                text.clear();
                let Some((topic, time)) = encode(&sample, &mut text, period_ns) else {
                    if let Sample::End(d) = sample {
                        drops = d;
                    }
                    continue;
                };
                unflushed = true;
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
                name: meta::DROPPED.to_string(),
                metadata: drop_meta,
            })?;
            out.finish()?;
            Ok(topics.names().into_iter().zip(counts).collect())
        })
        .context("cannot start the MCAP writer thread")?;
    Ok(handle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hilrig_ipc_schema::recording::topic;

    /// Messages of a written file: topic, log time in ns, JSON text.
    type Written = Vec<(String, u64, String)>;

    /// Writes a recording of `samples` on the logger's fixed topics plus `/plant/energy` and
    /// returns each topic's message count as the file's summary states it, and the messages.
    fn write(name: &str, samples: Vec<Sample>) -> (BTreeMap<String, u64>, Written) {
        let mut topics = Topics::default();
        topics.add(topic::PLANT_STATE, Kind::State);
        topics.add(topic::RIG_STATUS, Kind::Status);
        topics.add(topic::PLANT_TIMING, Kind::Timing);
        topics.add(topic::PLANT_ENERGY, Kind::Energy);
        let path = std::env::temp_dir().join(format!(
            "hilrig-logger-writer-{}-{name}.mcap",
            std::process::id()
        ));
        let (tx, rx) = crossbeam::channel::bounded(16);
        let handle = spawn(path.clone(), topics, Vec::new(), 1000.0, rx).unwrap();
        for s in samples {
            tx.send(s).unwrap();
        }
        tx.send(Sample::End(Vec::new())).unwrap();
        drop(tx);
        let written = handle.join().unwrap().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let stats = summary.stats.expect("statistics");
        let mut counts = BTreeMap::new();
        for (id, channel) in &summary.channels {
            let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
            counts.insert(channel.topic.clone(), n);
        }
        let written: BTreeMap<String, u64> = written.into_iter().collect();
        assert_eq!(written, counts, "the writer's counts are the file's");
        let messages = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (
                    m.channel.topic.clone(),
                    m.log_time,
                    String::from_utf8(m.data.to_vec()).unwrap(),
                )
            })
            .collect();
        (counts, messages)
    }

    #[test]
    fn energy_samples_go_to_their_topic_at_their_time() {
        let energy = PlantEnergy {
            tick: 4,
            time_s: 0.005,
            dc_link_voltage_v: 640.5,
            ..Default::default()
        };
        let (counts, messages) = write(
            "energy",
            vec![
                Sample::State(PlantState {
                    tick: 4,
                    time_s: 0.005,
                    ..Default::default()
                }),
                Sample::Energy(3, energy),
            ],
        );
        assert_eq!(counts[topic::PLANT_ENERGY], 1);
        let (topic, time, json) = &messages[1];
        assert_eq!(topic, topic::PLANT_ENERGY);
        assert_eq!(*time, 5_000_000);
        assert!(json.starts_with("{\"tick\":4,") && json.contains("\"dc_link_voltage_v\":640.5"));
    }

    #[test]
    fn a_rig_without_energy_leaves_an_empty_channel_in_a_readable_file() {
        // As the timing topic in lockstep: the channel is there, with no message.
        let (counts, messages) = write("no-energy", vec![Sample::State(PlantState::default())]);
        assert_eq!(counts[topic::PLANT_ENERGY], 0);
        assert_eq!(counts[topic::PLANT_TIMING], 0);
        assert_eq!(counts[topic::PLANT_STATE], 1);
        assert_eq!(messages.len(), 1);
    }
}
