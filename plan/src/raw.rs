//! A plan file as TOML gives it: every table and key a plan may have, nothing else (unknown
//! keys are refused by name). [`crate::compile`] checks the values and turns them into a
//! [`crate::Plan`].

use serde::Deserialize;
use toml::Spanned;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPlan {
    pub(crate) plan: RawHeader,
    #[serde(default)]
    pub(crate) step: Vec<Spanned<RawStep>>,
}

/// `[plan]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHeader {
    pub(crate) name: String,
    /// The rig it runs on: a config path (relative to the plan's folder) or `builtin:NAME`.
    pub(crate) rig: Option<String>,
    pub(crate) description: Option<String>,
}

/// One `[[step]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStep {
    pub(crate) name: Option<String>,
    pub(crate) kind: String,
    /// `hold`: the speed the driver holds; `ramp`: `[from, to]`.
    pub(crate) speed_kmh: Option<RawValueOrRamp>,
    /// `hold`: the road grade (rise/run); `ramp`: `[from, to]`. Default 0 (level).
    pub(crate) grade: Option<RawValueOrRamp>,
    /// `hold`: pedal positions held instead of a speed.
    pub(crate) pedal: Option<RawPedal>,
    /// `hold`: one unit's torque request held instead of a speed or pedals.
    pub(crate) unit_torque: Option<RawUnitTorque>,
    pub(crate) duration_s: Option<f64>,
    pub(crate) until: Option<RawUntil>,
    pub(crate) timeout_s: Option<f64>,
    /// `drive`: the cycle (`builtin:NAME`, or `rig` for the rig's own).
    pub(crate) cycle: Option<String>,
    /// `drive`: the trace rule (`"epa"`, `"wltp"`, or a table).
    pub(crate) compliance: Option<RawCompliance>,
    /// `dyno_step`: `[FROM, TO]` shaft speed setpoints, rpm.
    pub(crate) speed_rpm: Option<RawValueOrRamp>,
    /// `dyno_step`: time at FROM before the step, s (default 1).
    pub(crate) settle_s: Option<f64>,
    /// `dyno_step`: time after the step, s (default 1).
    pub(crate) hold_s: Option<f64>,
    /// `efficiency_map`: grid speeds, rpm (default: the unit's configured map's, or 20, 40,
    /// 60 and 80 % of its maximum speed).
    pub(crate) speeds_rpm: Option<Vec<f64>>,
    /// `efficiency_map`: grid torques, N·m (default: the configured map's, or 25, 50, 75 and
    /// 100 % of peak).
    pub(crate) torques_nm: Option<Vec<f64>>,
    /// `efficiency_map`: measuring time per point, s (default 1).
    pub(crate) measure_s: Option<f64>,
    /// `dyno_step`: the stepped units' pedal from the step on (default 0).
    pub(crate) unit_pedal: Option<f64>,
    /// `dyno_step`: the stands stepped (default: every speed-controlled stand).
    pub(crate) units: Option<Vec<String>>,
    /// `sweep`: the points, a grid `{ KEY = [values…] }` (every combination) or a table
    /// `[{ KEY = value, … }, …]`.
    pub(crate) points: Option<RawPoints>,
    /// `repeat`: how many times.
    pub(crate) times: Option<u32>,
    /// `sweep` and `repeat`: the steps repeated.
    #[serde(default)]
    pub(crate) step: Vec<RawStep>,
    /// `"abort"` or `{ goto = "STEP", retries = N }`.
    pub(crate) on_fault: Option<RawOnFault>,
    /// `set`: parameter = value.
    pub(crate) set: Option<std::collections::BTreeMap<String, f64>>,
    #[serde(default)]
    pub(crate) measure: Vec<RawMeasure>,
    #[serde(default)]
    pub(crate) check: Vec<RawCheck>,
}

/// A value held, or a ramp `[from, to]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub(crate) enum RawValueOrRamp {
    Value(f64),
    Ramp([f64; 2]),
}

/// `compliance = "epa"` or `{ speed_kmh = …, time_s = …, max_excursion_s = …, … }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub(crate) enum RawCompliance {
    Named(String),
    Table(RawRule),
}

/// An explicit trace rule.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRule {
    /// Half-width in speed, km/h.
    pub(crate) speed_kmh: f64,
    /// Half-width in time, s.
    pub(crate) time_s: f64,
    /// Longest excursion tolerated, s (default 0).
    pub(crate) max_excursion_s: Option<f64>,
    /// Most excursions tolerated (default: any number).
    pub(crate) max_excursions: Option<u32>,
}

/// `on_fault`.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub(crate) enum RawOnFault {
    Word(String),
    Goto(RawGoto),
}

/// `on_fault = { goto = …, retries = … }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGoto {
    pub(crate) goto: String,
    pub(crate) retries: Option<u32>,
}

/// A sweep's points.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub(crate) enum RawPoints {
    Grid(std::collections::BTreeMap<String, Vec<f64>>),
    Table(Vec<std::collections::BTreeMap<String, f64>>),
}

/// A check's target: a number, or the name of another result of the step.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub(crate) enum RawTarget {
    Value(f64),
    Result(String),
}

/// `pedal = { accel = …, brake = … }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPedal {
    pub(crate) accel: Option<f64>,
    pub(crate) brake: Option<f64>,
}

/// `unit_torque = { unit = …, torque_nm = … }`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawUnitTorque {
    pub(crate) unit: String,
    pub(crate) torque_nm: f64,
}

/// `until = { channel = …, above = … }` (or `below`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawUntil {
    pub(crate) channel: String,
    pub(crate) above: Option<f64>,
    pub(crate) below: Option<f64>,
}

/// `[[step.measure]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMeasure {
    pub(crate) name: String,
    pub(crate) channel: String,
    pub(crate) stat: String,
    /// Window start, s after the step began (the time to settle); default 0.
    pub(crate) from_s: Option<f64>,
}

/// `[[step.check]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCheck {
    pub(crate) name: Option<String>,
    /// The name of a measure of this step.
    pub(crate) result: String,
    pub(crate) low: Option<f64>,
    pub(crate) high: Option<f64>,
    pub(crate) target: Option<RawTarget>,
    pub(crate) tolerance: Option<f64>,
    pub(crate) tolerance_pct: Option<f64>,
    pub(crate) severity: Option<String>,
}
