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
    /// Answers refused by the plausibility checks (never integrated), per kind.
    #[serde(default)]
    pub rejected: Rejected,
    /// The unit dropped out of the run (lost, left, or its answers refused).
    #[serde(default)]
    pub lost: bool,
}

/// Refused answers of one unit, per kind.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
pub struct Rejected {
    /// A shaft torque, speed or acceleration that was NaN or ±∞.
    pub non_finite: u64,
    /// |shaft torque| or |shaft speed| beyond the unit's `torque_limit_nm` / `speed_limit_rpm`.
    pub beyond_limit: u64,
    /// A tick echo from the past (not newer than one accepted) or from the future.
    pub echo: u64,
}

/// One `[[limit]]` over the run.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct LimitReport {
    /// Channel name as configured.
    pub channel: String,
    /// Times the channel entered a warn band.
    pub warnings: u64,
    /// Whether a shutdown level tripped (and its reaction ran).
    pub tripped: bool,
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
    /// The first fault: what caused it, when, and the reaction it got (absent when none).
    #[serde(default)]
    pub first_fault: Option<crate::ReactionRecord>,
    /// Every reaction taken (controlled stop, torque-off), in order; the first 32.
    #[serde(default)]
    pub reactions: Vec<crate::ReactionRecord>,
    /// Every state the rig went through, with its reason.
    #[serde(default)]
    pub transitions: Vec<crate::TransitionRecord>,
    /// Each `[[limit]]`: warnings and whether it tripped.
    #[serde(default)]
    pub limits: Vec<LimitReport>,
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
