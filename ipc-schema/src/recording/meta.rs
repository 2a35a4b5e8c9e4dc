//! The recording's metadata: two MCAP metadata records and their keys. Values are text.
//!
//! [`RUN`] describes the run. The logger writes [`RIG`], [`CONFIG_HASH`],
//! [`PLANT_SCHEMA_VERSION`], [`SESSION_ID`], [`MODE`], [`RATE_HZ`] and [`AXLES`] from the plant's rig
//! description; whoever starts the logger adds [`SOFTWARE_VERSION`], [`SCHEMA_VERSION`],
//! [`HOST`], [`START_TIME_UNIX_S`] and, when it knows the config, [`CONFIG`] and
//! [`CONFIG_TEXT`] (and, for a test plan, [`PLAN`] and [`PLAN_TEXT`]). [`DROPPED`], written last, counts the samples the logger lost, keyed by
//! topic.

/// Name of the record that describes the run.
pub const RUN: &str = "hilrig";
/// Name of the record of samples lost per topic (topic → count), written when the file is
/// finished (a truncated file lacks it).
pub const DROPPED: &str = "hilrig.dropped_samples";

/// Rig name.
pub const RIG: &str = "rig";
/// `lockstep` or `realtime`.
pub const MODE: &str = "mode";
/// Plant tick rate, Hz.
pub const RATE_HZ: &str = "rate_hz";
/// The axles in config order with their units: [`axles_text`].
pub const AXLES: &str = "axles";
/// Where the config came from (`builtin:awd-car`, a path).
pub const CONFIG: &str = "config";
/// The rig config's text.
pub const CONFIG_TEXT: &str = "config_text";
/// The test plan's file as given (`hilrig test` runs only).
pub const PLAN: &str = "plan";
/// The test plan's text: replay runs the same steps.
pub const PLAN_TEXT: &str = "plan_text";
/// Hash of the config text, 16 hex digits.
pub const CONFIG_HASH: &str = "config_hash";
/// `hilrig X.Y.Z` of the logger.
pub const SOFTWARE_VERSION: &str = "software_version";
/// The logger's wire schema version ([`crate::SCHEMA_VERSION`]).
pub const SCHEMA_VERSION: &str = "schema_version";
/// The plant's wire schema version, from its rig description.
pub const PLANT_SCHEMA_VERSION: &str = "plant_schema_version";
/// The run's session id ([`crate::RigDescription::session_id`]), 16 hex digits: here once,
/// never in a sample, so the samples of two lockstep runs stay identical. Absent from
/// recordings of schema v4 and older.
pub const SESSION_ID: &str = "session_id";
/// Host the logger ran on.
pub const HOST: &str = "host";
/// Wall-clock start of the recording, s since the Unix epoch.
pub const START_TIME_UNIX_S: &str = "start_time_unix_s";

/// The [`AXLES`] value: `axle:unit` per axle (`unit` empty for an undriven axle), joined by
/// commas (`front:front,rear:`).
pub fn axles_text<'a>(axles: impl IntoIterator<Item = (&'a str, &'a str)>) -> String {
    let entries: Vec<String> = axles
        .into_iter()
        .map(|(axle, unit)| format!("{axle}:{unit}"))
        .collect();
    entries.join(",")
}

/// The axles of an [`AXLES`] value, each with its unit (`None` when undriven); blanks around
/// the ids are ignored.
pub fn parse_axles(text: &str) -> Vec<(&str, Option<&str>)> {
    text.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|entry| {
            let (axle, unit) = entry.split_once(':').unwrap_or((entry, ""));
            let unit = unit.trim();
            (axle.trim(), (!unit.is_empty()).then_some(unit))
        })
        .collect()
}
