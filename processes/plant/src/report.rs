//! What the plant reports at the end of a run (merged into `summary.json` by `hilrig run`).

use hilrig_config::{Mode, Rig};
use serde::{Deserialize, Serialize};

/// Speed deviation from the cycle over the cycle's length, km/h.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct SpeedError {
    /// Mean of |v − v_cycle|.
    pub mean_abs: f64,
    /// Root mean square of v − v_cycle.
    pub rms: f64,
    /// Largest |v − v_cycle|.
    pub max_abs: f64,
}

/// Shaft energy of one unit over the run, from its measured torque and speed.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct UnitEnergy {
    /// Unit id.
    pub id: String,
    /// Axle it drives.
    pub axle: String,
    /// ∫ max(0, T·ω) dt: energy the unit delivered to the shaft, kWh (≥ 0).
    pub energy_kwh_positive: f64,
    /// ∫ min(0, T·ω) dt: energy the unit took back from the shaft (regeneration), kWh (≤ 0).
    pub energy_kwh_negative: f64,
    /// Ticks on which its answer was not there in time.
    pub late_feedback: u64,
}

/// The plant's side of the run summary.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PlantReport {
    /// Rig name.
    pub rig: String,
    /// `lockstep` or `realtime`.
    pub mode: String,
    /// Ticks stepped.
    pub ticks: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Wall time of the plant from start to end, s (includes the handshake).
    pub wall_time_s: f64,
    /// `completed`, `fault` or `aborted`.
    pub outcome: String,
    /// Why the run ended.
    pub end_reason: String,
    /// Every fault, in order, with its simulated time.
    pub faults: Vec<String>,
    /// Speed error against the cycle.
    pub speed_error_kmh: SpeedError,
    /// Periods missed, counted from the clock (realtime).
    pub deadline_misses: u64,
    /// Unit answers that were late (all units).
    pub late_feedback: u64,
    /// Per unit.
    pub units: Vec<UnitEnergy>,
    /// Speed at the end, km/h.
    pub final_speed_kmh: f64,
    /// Distance travelled, m.
    pub distance_m: f64,
    /// Config hash (hex).
    pub config_hash: String,
    /// Loop timing evidence.
    pub timing: crate::TimingReport,
    /// Set when a signal stopped the run.
    #[serde(skip)]
    pub aborted: bool,
}

impl PlantReport {
    pub(crate) fn new(rig: &Rig, mode: Mode) -> Self {
        Self {
            rig: rig.name.clone(),
            mode: mode.name().to_string(),
            outcome: "completed".to_string(),
            config_hash: format!("{:016x}", rig.source.hash),
            ..Self::default()
        }
    }

    pub(crate) fn fault(&mut self, time_s: f64, reason: &str) {
        self.outcome = "fault".to_string();
        self.faults.push(format!("t={time_s:.3}s: {reason}"));
    }

    /// Final outcome word, accounting for signals.
    pub fn finish(&mut self) {
        if self.outcome != "fault" && self.aborted {
            self.outcome = "aborted".to_string();
        }
    }
}
