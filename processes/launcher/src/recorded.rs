//! What the run's recording says when the plant left no report (it was killed, or crashed):
//! the plant publishes every tick's state and every transition for its loggers, so the
//! recording knows how far the plant got even when the plant could not say it itself.
//!
//! Read with the recording reader of `hilrig-report` (the one that `export` and `report` use),
//! after every child has exited and the logger has closed the file.

use hilrig_ipc_schema::RigState;
use hilrig_ipc_schema::recording::topic;
use hilrig_report::recording::{Recording, Values};
use hilrig_results::TransitionRecord;
use std::path::Path;

/// The plant's last recorded state.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LastState {
    /// Ticks the plant stepped, as far as the recording holds them (last state's tick + 1).
    pub(crate) ticks: u64,
    /// Simulated time of the last recorded state, s.
    pub(crate) time_s: f64,
    /// Vehicle speed then, m/s.
    pub(crate) speed_mps: f64,
    /// Distance travelled by then, m.
    pub(crate) distance_m: f64,
    /// Every transition the recording holds (`/rig/status`), in order.
    pub(crate) transitions: Vec<TransitionRecord>,
}

/// The last state in the recording `mcap`, or why there is none (no file, not readable, no
/// `/plant/state` message), for people.
pub(crate) fn last_state(mcap: &Path) -> Result<LastState, String> {
    let recording = Recording::open(mcap).map_err(|e| e.to_string())?;
    let state = recording
        .table(topic::PLANT_STATE)
        .filter(|t| !t.is_empty())
        .ok_or_else(|| format!("'{}' holds no {}", mcap.display(), topic::PLANT_STATE))?;
    let last = |name: &str| {
        state
            .numbers(name)
            .and_then(|v| v.last().copied())
            .filter(|v| v.is_finite())
    };
    let tick = last("tick").ok_or_else(|| {
        format!(
            "'{}': {} has no tick in its last message",
            mcap.display(),
            topic::PLANT_STATE
        )
    })?;
    Ok(LastState {
        ticks: tick as u64 + 1,
        time_s: last("time_s").unwrap_or(0.0),
        speed_mps: last("speed_mps").unwrap_or(0.0),
        distance_m: last("distance_m").unwrap_or(0.0),
        transitions: transitions(&recording),
    })
}

/// The recording's `/rig/status` messages as transitions (empty without any).
fn transitions(recording: &Recording) -> Vec<TransitionRecord> {
    let Some(status) = recording.table(topic::RIG_STATUS) else {
        return Vec::new();
    };
    let numbers = |name: &str| status.numbers(name).unwrap_or(&[]);
    let (states, ticks, times) = (numbers("state"), numbers("tick"), numbers("time_s"));
    let reasons = match status.column("reason").map(|c| &c.values) {
        Some(Values::Text(v)) => v.as_slice(),
        _ => &[],
    };
    (0..status.len())
        .map(|i| TransitionRecord {
            state: states
                .get(i)
                .map_or("unknown", |&s| RigState::from_wire(s as u32).name())
                .to_string(),
            tick: ticks.get(i).map_or(0, |&t| t as u64),
            time_s: times.get(i).copied().unwrap_or(0.0),
            reason: reasons.get(i).cloned().unwrap_or_default(),
        })
        .collect()
}
