//! A hilrig recording read back as data: per-topic tables of the JSON fields with their units,
//! the run's metadata, and what the file lacks (truncated, samples the logger dropped).
//!
//! It exists so every tool that works on a recording — `hilrig export`, `hilrig report`, and
//! later replay and identification — reads it one way. The file is read linearly, record by
//! record, never only through the summary index: a logger that was killed leaves no summary
//! and no footer, and every complete chunk before the cut must still count. How the file ends
//! — complete, truncated, corrupt — is found by `integrity` ([`FileEnd`]): a torn tail keeps
//! everything before it, damage before the end is refused unless read with
//! [`ReadMode::Salvage`].
//!
//! Each message is a JSON object ([`hilrig_ipc_schema::recording`]: the topics, the fields of
//! each, their encoding and the metadata keys); its fields become the columns of its topic's
//! [`Table`], in the order the schema lists them, numbers as `f64` (JSON `null`,
//! which the logger writes for a non-finite float, reads as NaN), strings as text, and a numeric
//! array `name: [a, b, …]` as columns `name_0`, `name_1`, …. Units come from the field names,
//! the project's convention: `speed_mps` is in m/s, `shaft_torque_nm` in N·m ([`unit_of`]); an
//! array's elements have the array's unit (`unit_power_w_2` is in W, [`column_unit`]).

use hilrig_ipc_schema::recording::{fields, json, meta, topic};
use serde::de::DeserializeSeed;
use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// Why a file could not be opened as a recording. Each names the file and the reason.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The file could not be read at all.
    #[error("cannot read '{path}': {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file is not MCAP.
    #[error("'{path}' is not an MCAP file: {reason}")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// Why not.
        reason: String,
    },
    /// The file is MCAP, but not written by a hilrig logger.
    #[error("'{path}' is not a hilrig recording: {reason}")]
    NotHilrig {
        /// The file.
        path: PathBuf,
        /// Why not.
        reason: String,
    },
    /// The file is damaged before its end (a strict read; a salvage read skips the damage).
    #[error("'{path}' is corrupt at byte {at_byte}: {reason} (--salvage reads what is intact)")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Byte offset of the damaged record.
        at_byte: u64,
        /// What is wrong.
        reason: String,
    },
}

/// One axle as the recording's metadata lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct AxleInfo {
    /// Axle id (`[[axle]] id`).
    pub id: String,
    /// Id of the unit driving it; `None` when undriven.
    pub unit: Option<String>,
}

/// What the `hilrig` metadata record says about the run. Missing keys are `None`/empty.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunInfo {
    /// Rig name.
    pub rig: Option<String>,
    /// `lockstep` or `realtime`.
    pub mode: Option<String>,
    /// Plant tick rate, Hz.
    pub rate_hz: Option<f64>,
    /// The axles in config order.
    pub axles: Vec<AxleInfo>,
    /// Where the config came from (`builtin:awd-car`, a path).
    pub config: Option<String>,
    /// The rig config's text as the logger stored it.
    pub config_text: Option<String>,
    /// The test plan's text, for a run of `hilrig test`.
    pub plan_text: Option<String>,
    /// Hash of the config text (16 hex digits).
    pub config_hash: Option<String>,
    /// `hilrig X.Y.Z` of the logger.
    pub software_version: Option<String>,
    /// Wire schema version.
    pub schema_version: Option<String>,
    /// Host the logger ran on.
    pub host: Option<String>,
    /// Wall-clock start of the recording, s since the Unix epoch.
    pub start_time_unix_s: Option<f64>,
}

/// The values of one column, one per row of its table.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// Numbers; NaN where the message had `null`, a non-number, or no such field.
    Number(Vec<f64>),
    /// Text; empty where the message had no such field.
    Text(Vec<String>),
}

impl Values {
    fn len(&self) -> usize {
        match self {
            Values::Number(v) => v.len(),
            Values::Text(v) => v.len(),
        }
    }
}

/// One field of a topic over the whole recording.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// JSON field name (`speed_mps`; `late_feedback_0` for element 0 of an array field).
    pub name: String,
    /// Unit symbol from the field name's suffix (`m/s`), `None` for dimensionless fields,
    /// counts and codes.
    pub unit: Option<&'static str>,
    /// The schema's description of the field (the logger writes the unit and meaning there).
    pub description: String,
    /// One value per row.
    pub values: Values,
}

impl Column {
    /// The numbers, or `None` for a text column.
    pub fn numbers(&self) -> Option<&[f64]> {
        match &self.values {
            Values::Number(v) => Some(v),
            Values::Text(_) => None,
        }
    }
}

/// Every message of one topic: row `i` is the topic's `i`-th message in file order.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Topic name (`/plant/state`).
    pub topic: String,
    /// Schema name (`hilrig.PlantState`), empty without a schema.
    pub schema_name: String,
    /// Log time of each row, ns of simulated time.
    pub log_time_ns: Vec<u64>,
    /// The fields, in schema order, then in the order they first appeared.
    pub columns: Vec<Column>,
    /// Messages that were not a JSON object (counted, not in the rows).
    pub undecodable: u64,
    /// Rows read before the first damage of a salvaged file (`None`: all of them).
    intact: Option<usize>,
    index: HashMap<String, usize>,
    /// Column of each field position in the last message.
    layout: Vec<usize>,
}

impl Table {
    fn new(topic: &str, schema_name: &str) -> Table {
        Table {
            topic: topic.to_string(),
            schema_name: schema_name.to_string(),
            log_time_ns: Vec::new(),
            columns: Vec::new(),
            undecodable: 0,
            intact: None,
            index: HashMap::new(),
            layout: Vec::new(),
        }
    }

    /// Number of rows (messages).
    pub fn len(&self) -> usize {
        self.log_time_ns.len()
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.log_time_ns.is_empty()
    }

    /// Rows read before the first damage of a salvaged file: the topic's messages with nothing
    /// missing between them (all rows when nothing was skipped).
    pub fn intact_len(&self) -> usize {
        self.intact.unwrap_or(self.log_time_ns.len())
    }

    /// Keeps the first `rows` rows.
    fn truncate(&mut self, rows: usize) {
        self.log_time_ns.truncate(rows);
        for c in &mut self.columns {
            match &mut c.values {
                Values::Number(v) => v.truncate(rows),
                Values::Text(v) => v.truncate(rows),
            }
        }
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.index.get(name).map(|&i| &self.columns[i])
    }

    /// The texts of column `name`, if it exists and is text.
    pub fn texts(&self, name: &str) -> Option<&[String]> {
        match &self.column(name)?.values {
            Values::Text(v) => Some(v),
            Values::Number(_) => None,
        }
    }

    /// The numbers of column `name`, if it exists and is numeric.
    pub fn numbers(&self, name: &str) -> Option<&[f64]> {
        self.column(name).and_then(Column::numbers)
    }

    /// Log times in s.
    pub fn times_s(&self) -> Vec<f64> {
        self.log_time_ns.iter().map(|&t| t as f64 * 1e-9).collect()
    }

    /// A table with numeric columns `names`, for other modules' tests.
    #[cfg(test)]
    pub(crate) fn for_tests(topic: &str, names: &[&str]) -> Table {
        let mut t = Table::new(topic, "");
        for n in names {
            t.add_column(n, "", false);
        }
        t
    }

    /// Appends one row per value to a one-column table (log time = row index, ms).
    #[cfg(test)]
    pub(crate) fn push_numbers_for_tests(&mut self, values: &[f64]) {
        let name = self.columns[0].name.clone();
        for (i, &v) in values.iter().enumerate() {
            self.push_row(
                i as u64 * 1_000_000,
                &[(Cow::Borrowed(name.as_str()), Field::Number(v))],
            );
        }
    }

    fn add_column(&mut self, name: &str, description: &str, text: bool) -> usize {
        if let Some(&i) = self.index.get(name) {
            return i;
        }
        let rows = self.log_time_ns.len();
        let values = if text {
            Values::Text(vec![String::new(); rows])
        } else {
            Values::Number(vec![f64::NAN; rows])
        };
        self.columns.push(Column {
            name: name.to_string(),
            unit: column_unit(name).map(|(_, u)| u),
            description: description.to_string(),
            values,
        });
        self.index.insert(name.to_string(), self.columns.len() - 1);
        self.columns.len() - 1
    }

    /// Appends one message's fields as a row.
    fn push_row(&mut self, log_time_ns: u64, fields: &[(Cow<'_, str>, Field)]) {
        let row = self.log_time_ns.len();
        for (position, (name, value)) in fields.iter().enumerate() {
            match value {
                Field::Array(items) => {
                    for (k, item) in items.iter().enumerate() {
                        let sub = element_column(name, k);
                        let i = self.column_for(&sub, false);
                        self.set(i, row, &Field::Number(*item));
                    }
                }
                other => {
                    // Messages of a topic list their fields in one order: the column at this
                    // position last time is almost always the one (no hashing).
                    let guess = self.layout.get(position).copied();
                    let i = match guess {
                        Some(i) if self.columns[i].name == name.as_ref() => i,
                        _ => {
                            let i = self.column_for(name, matches!(other, Field::Text(_)));
                            if position < self.layout.len() {
                                self.layout[position] = i;
                            } else if position == self.layout.len() {
                                self.layout.push(i);
                            }
                            i
                        }
                    };
                    self.set(i, row, other);
                }
            }
        }
        // Fields this message lacked.
        for c in &mut self.columns {
            match &mut c.values {
                Values::Number(v) if v.len() == row => v.push(f64::NAN),
                Values::Text(v) if v.len() == row => v.push(String::new()),
                _ => {}
            }
        }
        self.log_time_ns.push(log_time_ns);
    }

    fn column_for(&mut self, name: &str, text: bool) -> usize {
        match self.index.get(name) {
            Some(&i) => i,
            None => self.add_column(name, "", text),
        }
    }

    fn set(&mut self, i: usize, row: usize, value: &Field) {
        let column = &mut self.columns[i];
        if column.values.len() > row {
            return; // a repeated key: the first one counts
        }
        match (&mut column.values, value) {
            (Values::Number(v), Field::Number(x)) => v.push(*x),
            (Values::Number(v), _) => v.push(f64::NAN),
            (Values::Text(v), Field::Text(s)) => v.push(s.clone()),
            (Values::Text(v), Field::Number(x)) if x.is_finite() => v.push(x.to_string()),
            (Values::Text(v), _) => v.push(String::new()),
        }
    }
}

/// A recording, read.
#[derive(Clone, Debug)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// Its size, bytes.
    pub file_bytes: u64,
    /// The run, from the `hilrig` metadata record.
    pub info: RunInfo,
    /// Every metadata record by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Samples the logger lost per topic (`hilrig.dropped_samples`); `None` when the record is
    /// missing (a truncated file: the logger writes it last).
    pub dropped: Option<BTreeMap<String, u64>>,
    /// One table per JSON channel, in channel order.
    pub tables: Vec<Table>,
    /// How the file ended.
    pub end: FileEnd,
    /// What a salvage read skipped (empty otherwise).
    pub skipped: Skipped,
    /// Things that were skipped, for people (channels that are not JSON, …).
    pub notes: Vec<String>,
}

/// Builds the tables from the records in file order.
#[derive(Default)]
struct Builder {
    schemas: HashMap<u16, (String, String, Vec<u8>)>,
    /// Channel id → table index (`None`: a skipped channel).
    channels: HashMap<u16, Option<usize>>,
    tables: Vec<Table>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    notes: Vec<String>,
    unknown_channel_messages: u64,
    damaged: bool,
}

impl Visit for Builder {
    fn record(&mut self, record: mcap::records::Record<'_>) {
        use mcap::records::Record;
        match record {
            Record::Schema { header, data } => {
                self.schemas.entry(header.id).or_insert((
                    header.name,
                    header.encoding,
                    data.into_owned(),
                ));
            }
            Record::Channel(c) => self.channel(c),
            Record::Message { header, data } => self.message(&header, &data),
            Record::Metadata(m) => {
                self.metadata.insert(m.name, m.metadata);
            }
            _ => {}
        }
    }

    fn damaged(&mut self) {
        self.damaged = true;
        for t in &mut self.tables {
            t.intact.get_or_insert(t.log_time_ns.len());
        }
    }
}

impl Builder {
    fn channel(&mut self, c: mcap::records::Channel) {
        if self.channels.contains_key(&c.id) {
            return; // defined again (a later chunk repeats it)
        }
        if c.message_encoding != json::MESSAGE_ENCODING {
            self.notes.push(format!(
                "topic '{}' skipped: message encoding '{}', not json",
                c.topic, c.message_encoding
            ));
            self.channels.insert(c.id, None);
            return;
        }
        let schema = self.schemas.get(&c.schema_id);
        let mut table = Table::new(
            &c.topic,
            schema.map(|(name, _, _)| name.as_str()).unwrap_or(""),
        );
        if self.damaged {
            table.intact = Some(0);
        }
        if let Some((_, encoding, data)) = schema
            && encoding == json::SCHEMA_ENCODING
        {
            for (name, description, text) in schema_fields(data) {
                table.add_column(&name, &description, text);
            }
        }
        // A topic split over several channels (same name) fills one table.
        let index = match self.tables.iter().position(|t| t.topic == c.topic) {
            Some(i) => i,
            None => {
                self.tables.push(table);
                self.tables.len() - 1
            }
        };
        self.channels.insert(c.id, Some(index));
    }

    fn message(&mut self, header: &mcap::records::MessageHeader, data: &[u8]) {
        let Some(entry) = self.channels.get(&header.channel_id) else {
            self.unknown_channel_messages += 1;
            return;
        };
        let Some(index) = *entry else { return };
        let table = &mut self.tables[index];
        let mut fields: Vec<(Cow<'_, str>, Field)> = Vec::with_capacity(24);
        let mut de = serde_json::Deserializer::from_slice(data);
        let ok = (ObjectSeed { out: &mut fields })
            .deserialize(&mut de)
            .and_then(|_| de.end())
            .is_ok();
        if ok {
            table.push_row(header.log_time, &fields);
        } else {
            table.undecodable += 1;
        }
    }

    /// What was skipped, for people.
    fn finish_notes(&mut self) {
        if self.unknown_channel_messages > 0 {
            self.notes.push(format!(
                "{} messages on channels never defined were skipped",
                self.unknown_channel_messages
            ));
        }
        for t in &self.tables {
            if t.undecodable > 0 {
                self.notes.push(format!(
                    "topic '{}': {} messages were not JSON objects and were skipped",
                    t.topic, t.undecodable
                ));
            }
        }
    }
}

impl Recording {
    /// Reads `path` whole, strictly ([`Recording::open_with`]).
    pub fn open(path: &Path) -> Result<Recording, OpenError> {
        Recording::open_with(path, ReadMode::Strict)
    }

    /// Reads `path` whole. Fails when the file cannot be read, is not MCAP, is not a hilrig
    /// recording, or (strict `mode`) is corrupt; a torn tail is read up to the cut and said in
    /// [`Recording::end`].
    pub fn open_with(path: &Path, mode: ReadMode) -> Result<Recording, OpenError> {
        let bytes = std::fs::read(path).map_err(|source| OpenError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Recording::from_bytes_with(path, &bytes, mode)
    }

    /// Reads a recording from its bytes, strictly; `path` names it in messages.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, OpenError> {
        Recording::from_bytes_with(path, bytes, ReadMode::Strict)
    }

    /// Reads a recording from its bytes in `mode`; `path` names it in messages.
    pub fn from_bytes_with(
        path: &Path,
        bytes: &[u8],
        mode: ReadMode,
    ) -> Result<Recording, OpenError> {
        if bytes.len() < mcap::MAGIC.len() || &bytes[..mcap::MAGIC.len()] != mcap::MAGIC {
            return Err(OpenError::NotMcap {
                path: path.to_path_buf(),
                reason: if bytes.is_empty() {
                    "the file is empty".to_string()
                } else {
                    "it does not start with the MCAP magic bytes".to_string()
                },
            });
        }
        let mut b = Builder::default();
        let walked = integrity::walk(bytes, mode, &mut b);
        if let (ReadMode::Strict, FileEnd::Corrupt(d)) = (mode, &walked.end) {
            return Err(OpenError::Corrupt {
                path: path.to_path_buf(),
                at_byte: d.at_byte,
                reason: d.reason.clone(),
            });
        }
        if let Some(FileEnd::Truncated { at_byte, reason }) = &walked.tail {
            b.notes.push(format!(
                "after the damage, the file is truncated at byte {at_byte}: {reason}"
            ));
        }
        b.finish_notes();
        let hilrig_meta = b.metadata.get(meta::RUN);
        let has_state = b.tables.iter().any(|t| t.topic == topic::PLANT_STATE);
        if hilrig_meta.is_none() && !has_state {
            return Err(OpenError::NotHilrig {
                path: path.to_path_buf(),
                reason: not_hilrig_reason(&b, &walked.end),
            });
        }
        let info = run_info(hilrig_meta, &b.tables);
        let dropped = b.metadata.get(meta::DROPPED).map(|m| {
            m.iter()
                .map(|(k, v)| (k.clone(), v.trim().parse::<u64>().unwrap_or(0)))
                .collect()
        });
        Ok(Recording {
            path: path.to_path_buf(),
            file_bytes: bytes.len() as u64,
            info,
            metadata: b.metadata,
            dropped,
            tables: b.tables,
            end: walked.end,
            skipped: walked.skipped,
            notes: b.notes,
        })
    }

    /// The recording cut to what was read before its first damage (itself when nothing was
    /// skipped): every table holds its topic's messages without a gap, as a truncated file
    /// does. Its end stays `Corrupt`.
    pub fn into_intact_prefix(mut self) -> Recording {
        for t in &mut self.tables {
            if let Some(rows) = t.intact.take() {
                t.truncate(rows);
            }
        }
        self
    }

    /// The last plant tick in `/plant/state`, if any.
    pub fn last_tick(&self) -> Option<u64> {
        let ticks = self
            .table(topic::PLANT_STATE)?
            .numbers(fields::PLANT_STATE.tick.name)?;
        ticks.last().filter(|t| t.is_finite()).map(|&t| t as u64)
    }

    /// How the file ended and what was read, for people (`None` for a complete file): the
    /// line every tool prints for a truncated or salvaged recording.
    pub fn end_summary(&self) -> Option<String> {
        let file = self.path.display();
        let messages = self.message_count();
        let up_to = self
            .last_tick()
            .map_or(String::new(), |t| format!(", up to tick {t}"));
        match &self.end {
            FileEnd::Complete => None,
            FileEnd::Truncated { at_byte, reason } => Some(format!(
                "'{file}' is truncated at byte {at_byte} ({reason}); read the {messages} \
                 messages before it{up_to}"
            )),
            FileEnd::Corrupt(d) => Some(format!(
                "'{file}' is corrupt from byte {} ({}); salvaged {messages} messages{up_to}{}, \
                 skipped {} damaged region(s) of {} bytes in all",
                d.at_byte,
                d.reason,
                self.state_gaps().map_or(String::new(), |missing| format!(
                    " ({missing} ticks missing)"
                )),
                self.skipped.regions,
                self.skipped.bytes
            )),
        }
    }

    /// Ticks missing between the first and the last `/plant/state` tick.
    fn state_gaps(&self) -> Option<u64> {
        let state = self.table(topic::PLANT_STATE)?;
        let ticks = state.numbers(fields::PLANT_STATE.tick.name)?;
        let (first, last) = (*ticks.first()?, *ticks.last()?);
        let span = (last - first + 1.0).max(0.0) as u64;
        Some(span.saturating_sub(ticks.len() as u64))
    }

    /// The table of `topic`.
    pub fn table(&self, topic: &str) -> Option<&Table> {
        self.tables.iter().find(|t| t.topic == topic)
    }

    /// True when the file did not end properly (truncated, or salvaged from damage).
    pub fn truncated(&self) -> bool {
        self.end != FileEnd::Complete
    }

    /// Plant tick period, s: from the metadata's `rate_hz`, else from `/plant/state`'s tick
    /// and time columns. `None` when neither tells.
    pub fn period_s(&self) -> Option<f64> {
        if let Some(rate) = self.info.rate_hz.filter(|r| r.is_finite() && *r > 0.0) {
            return Some(1.0 / rate);
        }
        let state = self.table(topic::PLANT_STATE)?;
        let ticks = state.numbers(fields::PLANT_STATE.tick.name)?;
        let n = state.len();
        if n < 2 {
            return None;
        }
        let dt = (state.log_time_ns[n - 1] as f64 - state.log_time_ns[0] as f64) * 1e-9;
        let dn = ticks[n - 1] - ticks[0];
        (dn > 0.0 && dt > 0.0).then(|| dt / dn)
    }

    /// Messages in all tables.
    pub fn message_count(&self) -> usize {
        self.tables.iter().map(Table::len).sum()
    }
}

/// Why a file with neither the run's metadata nor a plant state is not a recording.
fn not_hilrig_reason(b: &Builder, end: &FileEnd) -> String {
    let topics = if b.tables.is_empty() && b.channels.is_empty() {
        "none".to_string()
    } else if b.tables.is_empty() {
        "none in JSON".to_string()
    } else {
        let names: Vec<&str> = b.tables.iter().map(|t| t.topic.as_str()).collect();
        names.join(", ")
    };
    let cut = match end {
        FileEnd::Truncated { at_byte, .. } => format!("; the file is truncated at byte {at_byte}"),
        _ => String::new(),
    };
    format!(
        "it has no '{}' metadata record and no {} topic in JSON (topics: {topics}){cut}",
        meta::RUN,
        topic::PLANT_STATE,
    )
}

fn run_info(record: Option<&BTreeMap<String, String>>, tables: &[Table]) -> RunInfo {
    let get = |key: &str| {
        record
            .and_then(|m| m.get(key))
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
    };
    let axles = match get(meta::AXLES) {
        Some(text) => meta::parse_axles(&text)
            .into_iter()
            .map(|(id, unit)| AxleInfo {
                id: id.to_string(),
                unit: unit.map(str::to_string),
            })
            .collect(),
        // Without metadata, the axles are the command topics, driven if they have feedback.
        None => tables
            .iter()
            .filter_map(|t| topic::command_axle(&t.topic))
            .map(|id| AxleInfo {
                id: id.to_string(),
                unit: tables
                    .iter()
                    .any(|t| t.topic == topic::axle_feedback(id))
                    .then(|| id.to_string()),
            })
            .collect(),
    };
    RunInfo {
        rig: get(meta::RIG),
        mode: get(meta::MODE),
        rate_hz: get(meta::RATE_HZ).and_then(|s| s.parse().ok()),
        axles,
        config: get(meta::CONFIG),
        config_text: record.and_then(|m| m.get(meta::CONFIG_TEXT)).cloned(),
        plan_text: record.and_then(|m| m.get(meta::PLAN_TEXT)).cloned(),
        config_hash: get(meta::CONFIG_HASH),
        software_version: get(meta::SOFTWARE_VERSION),
        schema_version: get(meta::SCHEMA_VERSION),
        host: get(meta::HOST),
        start_time_unix_s: get(meta::START_TIME_UNIX_S).and_then(|s| s.parse().ok()),
    }
}

/// The column of element `index` of array field `field`: `unit_power_w`, 2 → `unit_power_w_2`.
pub fn element_column(field: &str, index: usize) -> String {
    format!("{field}_{index}")
}

/// Unit suffixes of field names, longest match first, with their symbols.
const UNIT_SUFFIXES: &[(&str, &str)] = &[
    ("_radps2", "rad/s²"),
    ("_radps", "rad/s"),
    ("_mps2", "m/s²"),
    ("_mps", "m/s"),
    ("_kmh", "km/h"),
    ("_rpm", "rpm"),
    ("_kgm2", "kg·m²"),
    ("_kgpm3", "kg/m³"),
    ("_kwh", "kWh"),
    ("_kw", "kW"),
    ("_nm", "N·m"),
    ("_kn", "kN"),
    ("_n", "N"),
    ("_kj", "kJ"),
    ("_j", "J"),
    ("_w", "W"),
    ("_v", "V"),
    ("_ns", "ns"),
    ("_us", "µs"),
    ("_ms", "ms"),
    ("_s", "s"),
    ("_hz", "Hz"),
    ("_km", "km"),
    ("_m2", "m²"),
    ("_m", "m"),
    ("_kg", "kg"),
];

/// The unit a field name declares by its suffix: `speed_mps` → `("speed", "m/s")`,
/// `shaft_torque_nm` → `("shaft_torque", "N·m")`. `None` for names without one (`pedal`, `slip`,
/// `tick`: dimensionless, counts, codes).
pub fn unit_of(field: &str) -> Option<(&str, &'static str)> {
    UNIT_SUFFIXES.iter().find_map(|(suffix, unit)| {
        field
            .strip_suffix(suffix)
            .filter(|stem| !stem.is_empty())
            .map(|stem| (stem, *unit))
    })
}

/// The unit of a column, with the column's name without it: the field's ([`unit_of`]), or for
/// element `i` of an array field (column `name_i`) the array's — `unit_power_w_3` →
/// `("unit_power_3", "W")`, `dc_link_voltage_v` → `("dc_link_voltage", "V")`. `None` when
/// neither declares one (`late_feedback_3`, `pedal`).
pub fn column_unit(column: &str) -> Option<(Cow<'_, str>, &'static str)> {
    if let Some((stem, unit)) = unit_of(column) {
        return Some((Cow::Borrowed(stem), unit));
    }
    let (array, index) = column.rsplit_once('_')?;
    if index.is_empty() || !index.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let (stem, unit) = unit_of(array)?;
    Some((Cow::Owned(format!("{stem}_{index}")), unit))
}

mod decode;
mod integrity;
#[cfg(test)]
mod tests;

use decode::{Field, ObjectSeed, schema_fields};
use integrity::Visit;
pub use integrity::{Damage, FileEnd, ReadMode, Skipped};
