//! `dyno-<id>.json`: how one unit's dyno process ended (`hilrig dyno --result`), and for a CAN
//! unit its bus counters (copied into `summary.json` as `units[].can`).

use serde::{Deserialize, Serialize};

/// How a dyno run ended: the whole of `dyno-<id>.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DynoReport {
    /// Unit id.
    pub unit: String,
    /// Exit code of the process (`hilrig_runtime::exit`).
    pub exit_code: i32,
    /// For people.
    pub message: String,
    /// Commands answered.
    pub ticks: u64,
    /// Heap allocations between the first and the last answered command.
    pub hot_path_allocations: u64,
    /// iceoryx2 samples loaned in that span: 0, answers go through a blackboard.
    pub ipc_loans: u64,
    /// Of `hot_path_allocations`, those inside iceoryx2 calls (the plant-wake notify may
    /// allocate when its listeners change); the rest, which must be 0, are ours.
    pub ipc_allocations: u64,
    /// What real-time scheduling was granted.
    pub realtime: String,
    /// `backend = "can"`: frames, bad frames per kind, faults, safe state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub can: Option<CanReport>,
    /// Energy the dyno absorbed from the shaft over the run, kWh (≥ 0): what it fed back to
    /// its supply or burnt (the thesis: a dyno must dissipate it over long cycles). `null`
    /// when a CAN stand does not report its dyno torque.
    pub dyno_energy_absorbed_kwh: Option<f64>,
    /// Energy the dyno delivered to the shaft over the run (motoring), kWh (≥ 0); `null` like
    /// `dyno_energy_absorbed_kwh`.
    pub dyno_energy_motoring_kwh: Option<f64>,
    /// Electrical energy the power unit drew from its supply over the run, kWh (≥ 0; a
    /// simulated stand's model; `null` for a CAN stand, which reports no DC power).
    pub pu_electrical_drawn_kwh: Option<f64>,
    /// Electrical energy the power unit returned to its supply (regenerating), kWh (≥ 0;
    /// `null` for a CAN stand).
    pub pu_electrical_returned_kwh: Option<f64>,
}

impl DynoReport {
    /// The file's name in a run's output folder for unit `unit_id`.
    pub fn file_name(unit_id: &str) -> String {
        format!("dyno-{unit_id}.json")
    }

    /// An energy in kWh from one in J, as the file carries it: `None` (`null`) when not
    /// finite (not measured).
    pub fn kwh(energy_j: f64) -> Option<f64> {
        Some(energy_j / 3.6e6).filter(|kwh| kwh.is_finite())
    }
}

/// A CAN unit's counters, in its `dyno-<id>.json` and in `summary.json` (`units[].can`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CanReport {
    /// Interface name (`"sim"` for the simulated stand).
    pub interface: String,
    /// The DBC: resolved path or `builtin:NAME`.
    pub dbc: String,
    /// Frames the unit sent.
    pub frames_sent: u64,
    /// Frames the unit received, valid or not.
    pub frames_received: u64,
    /// Received frames rejected (never used), per kind.
    pub bad_frames: BadFrames,
    /// Frames that could not be sent (bus or queue full, interface down).
    pub send_errors: u64,
    /// Receive errors other than bus error frames.
    pub receive_errors: u64,
    /// Bus error frames (bus-off, error passive, …) received.
    pub bus_errors: u64,
    /// Ticks on which a setpoint or the torque request was limited to its DBC signal's range.
    pub setpoints_limited: u64,
    /// Ticks whose drain stopped at its frame limit (a flooding bus).
    pub drains_limited: u64,
    /// Why the unit faulted, if it did.
    pub fault: Option<String>,
    /// How the safe state went, if it was commanded.
    pub safe_state: Option<SafeState>,
    /// The simulated stand (`interface = "sim"`).
    pub sim_stand: Option<SimStandReport>,
}

/// Rejected frames per kind, as reported.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BadFrames {
    /// Identifier not in the DBC.
    pub unknown_id: u64,
    /// Length differs from the DBC.
    pub wrong_dlc: u64,
    /// Remote frame where data was expected.
    pub remote: u64,
    /// A signal outside its DBC range.
    pub out_of_range: u64,
    /// Anything else.
    pub other: u64,
    /// All of them.
    pub total: u64,
}

/// Malformed frames the simulated stand sent on purpose (`inject_bad_frames_every`), per kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct InjectedFrames {
    /// One byte short (DLC differs from the DBC).
    pub wrong_dlc: u64,
    /// An identifier the DBC does not define.
    pub unknown_id: u64,
    /// The torque sensor signal set outside its DBC range.
    pub out_of_range: u64,
    /// All of them.
    pub total: u64,
}

/// The simulated stand's side of the bus, as reported.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimStandReport {
    /// Device cycles (one per plant tick, one per safe-state period).
    pub steps: u64,
    /// Reading frames it sent (injected ones included).
    pub frames_sent: u64,
    /// Frames it received (the unit's commands).
    pub frames_received: u64,
    /// Frames it rejected.
    pub bad_frames: BadFrames,
    /// Command frames whose alive counter did not advance by exactly one.
    pub alive_counter_errors: u64,
    /// Frames it could not send (queue full).
    pub send_errors: u64,
    /// Malformed frames it sent on purpose.
    pub injected: InjectedFrames,
}

/// How the stand was brought to its safe state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SafeState {
    /// Time the ramp took, s: simulated for `sim`, wall-clock for `can`.
    pub duration_s: f64,
    /// Whether the ramp ran in simulated time (`sim` backend).
    pub simulated: bool,
    /// Ramp steps (periods) commanded.
    pub steps: u64,
    /// Whether the stand was seen (fresh speed reading) below the stop speed at the end.
    pub reached: bool,
    /// Whether the dyno drive was sent its standby mode afterwards (CAN, when mapped).
    pub standby: bool,
}

impl SafeState {
    /// For the unit's final message, e.g. "dyno ramped to 0 in 0.24 s real time over CAN".
    pub fn describe(&self) -> String {
        if self.simulated {
            format!("simulated ramp-down {:.2} s", self.duration_s)
        } else if self.steps == 0 {
            "the stand was never commanded; nothing sent".to_string()
        } else {
            format!(
                "torque request 0, dyno ramped to 0 over CAN in {:.2} s real time{}{}",
                self.duration_s,
                if self.reached {
                    ""
                } else {
                    " (standstill NOT confirmed by the readings)"
                },
                if self.standby {
                    "; dyno drive in standby"
                } else {
                    ""
                }
            )
        }
    }
}
