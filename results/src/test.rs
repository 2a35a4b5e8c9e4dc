//! A test plan's results (`summary.json` `test`, and `plant.json`'s): the plan's verdict, and
//! per step when it ran, how it ended, what it measured and how each check came out.
//!
//! Contract fields: `plan`, `verdict` (`passed` | `failed` | `error`), `steps` [{`index`,
//! `name`, `kind`, `start_s`, `end_s`, `outcome`, `results` {name: value}, `checks` [{`name`,
//! `value`, `low`, `high`, `passed`, `severity`}]}]. A bound that is open is `null`; a value
//! that was never measured is `null`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A plan's results.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct TestReport {
    /// The plan's name.
    pub plan: String,
    /// `passed`: every step ran to its end and every `fail` check passed; `failed`: a `fail`
    /// check failed or a step timed out, on a healthy rig; `error`: the rig faulted or was
    /// stopped before the plan ended, so the plan has no verdict of its own.
    pub verdict: String,
    /// Every step, in plan order, those that never began included.
    pub steps: Vec<StepReport>,
}

/// One step's results.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct StepReport {
    /// Position in the plan, from 0.
    pub index: usize,
    /// Its name.
    pub name: String,
    /// `hold`, `ramp`, `drive`, `set`, `coastdown`, `dyno_step` or `efficiency_map`.
    pub kind: String,
    /// The point of a sweep (or the `repeat` count of a repeat) the step ran at; absent
    /// outside one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<BTreeMap<String, f64>>,
    /// Simulated time it began, s (`null`: it never began).
    pub start_s: Option<f64>,
    /// Simulated time it ended, s (`null`: it did not end).
    pub end_s: Option<f64>,
    /// `completed`, `timed_out`, `running` (the run ended during it) or `pending`.
    pub outcome: String,
    /// Each result's value by name: the measures, in their channel's unit (`null`: the
    /// window saw no tick), and what the step's kind computed (a drive's trace compliance, a
    /// coastdown's fit; `null` when it could not).
    pub results: BTreeMap<String, Option<f64>>,
    /// Each check.
    pub checks: Vec<CheckReport>,
    /// A drive with a trace rule: the first times the speed left the band (at most 64; the
    /// `excursions` result counts them all). Absent for other steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excursions: Option<Vec<ExcursionReport>>,
}

/// A time a drive's speed was outside its trace band.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ExcursionReport {
    /// Cycle time it left the band, s from the drive's start.
    pub start_s: f64,
    /// Cycle time it was back, s (the drive's end if it never was).
    pub end_s: f64,
    /// Farthest it was outside the band, km/h.
    pub worst_kmh: f64,
    /// Above the band (too fast) rather than below.
    pub above: bool,
}

/// One check's outcome.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct CheckReport {
    /// Its name.
    pub name: String,
    /// The value checked (`null`: not measured).
    pub value: Option<f64>,
    /// Lowest passing value (`null`: unbounded).
    pub low: Option<f64>,
    /// Highest passing value (`null`: unbounded).
    pub high: Option<f64>,
    /// Whether it passed (`null`: its step did not end).
    pub passed: Option<bool>,
    /// `fail` or `warn`.
    pub severity: String,
}
