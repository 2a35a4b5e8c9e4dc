//! `plant.json`: what the plant reports at the end of a run (`hilrig plant --result`), merged
//! into `summary.json` by `hilrig run`.

use crate::TestReport;
use crate::exit::Outcome;
use serde::{Deserialize, Serialize};

/// The plant's side of the run summary: the whole of `plant.json`.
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
    pub outcome: Outcome,
    /// Why the run ended.
    pub end_reason: String,
    /// Every fault, in order, with its simulated time (`t=1.234s: reason`).
    pub faults: Vec<String>,
    /// Speed error against the cycle.
    pub speed_error_kmh: SpeedError,
    /// Periods missed, counted from the clock (realtime).
    pub deadline_misses: u64,
    /// Unit answers that were late (all units).
    pub late_feedback: u64,
    /// Per unit, in config order.
    pub units: Vec<UnitEnergy>,
    /// Speed at the end, km/h (forward positive).
    pub final_speed_kmh: f64,
    /// Distance travelled, m.
    pub distance_m: f64,
    /// Config hash (16 hex digits).
    pub config_hash: String,
    /// Loop timing evidence.
    pub timing: TimingReport,
    /// The first fault: what caused it, when, and the reaction it got (absent when none).
    #[serde(default)]
    pub first_fault: Option<ReactionRecord>,
    /// Every reaction taken (controlled stop, torque-off), in order; the first 32.
    #[serde(default)]
    pub reactions: Vec<ReactionRecord>,
    /// Every state the rig went through, with its reason.
    #[serde(default)]
    pub transitions: Vec<TransitionRecord>,
    /// Each `[[limit]]`: warnings and whether it tripped.
    #[serde(default)]
    pub limits: Vec<LimitReport>,
    /// Where the energy went (rigs with `[energy]` equipment only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<EnergyReport>,
    /// The test plan's results (runs of `hilrig test` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub test: Option<TestReport>,
    /// Set by the plant while it runs when a signal stopped the run; never in the file (whose
    /// `outcome` says `aborted` once [`PlantReport::finish`] ran).
    #[serde(skip)]
    pub aborted: bool,
}

impl PlantReport {
    /// The file's name in a run's output folder.
    pub const FILE_NAME: &str = "plant.json";

    /// Records a fault at simulated time `time_s` (s) and makes the outcome `fault`.
    pub fn fault(&mut self, time_s: f64, reason: &str) {
        self.outcome = Outcome::Fault;
        self.faults.push(format!("t={time_s:.3}s: {reason}"));
    }

    /// Final outcome word, accounting for signals.
    pub fn finish(&mut self) {
        if self.outcome != Outcome::Fault && self.aborted {
            self.outcome = Outcome::Aborted;
        }
    }
}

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
    /// `sim`, `can`, or `virtual` (run by the plant itself, no dyno process).
    #[serde(default)]
    pub backend: String,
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
    /// Written with another session id than this run's: not the unit's own (a stale writer,
    /// another run, a replayed capture), checked before everything else. Not the unit's fault:
    /// it is counted, never integrated, and reacted to only when it displaces the unit's own
    /// answers for longer than the staleness budget. Absent (0) in results of schema v4.
    #[serde(default)]
    pub foreign: u64,
}

/// The balance of an energy report must close within this share of the energy delivered to
/// the units (issue 10: 0.5 %).
pub const ENERGY_BALANCE_TOLERANCE: f64 = 0.005;

/// Where the energy went over the run, for a rig with `[energy]` equipment. kWh unless the
/// name says otherwise. The balance: `fuel + recuperated + unserved = delivered + stored +
/// dissipated`, to `residual_kwh`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct EnergyReport {
    /// `power_flow` (the controller) or `open_loop` (none, for comparison).
    pub dispatch: String,
    /// Fuel energy burnt, at the lower heating value.
    pub fuel_kwh: f64,
    /// Fuel burnt, kg.
    pub fuel_kg: f64,
    /// Electrical energy the genset delivered to the DC link.
    pub genset_output_kwh: f64,
    /// Energy the units drew from the DC link (all units).
    pub delivered_kwh: f64,
    /// Energy the units returned to the DC link (regeneration).
    pub recuperated_kwh: f64,
    /// Change of stored energy: DC link and storage (positive when the store gained).
    pub stored_kwh: f64,
    /// Of which in the storage (0 without one).
    pub storage_stored_kwh: f64,
    /// Energy dissipated: genset losses, storage losses and the brake resistor.
    pub dissipated_kwh: f64,
    /// Of which in the brake resistor.
    pub brake_resistor_kwh: f64,
    /// Of which genset (engine and generator) losses.
    pub genset_loss_kwh: f64,
    /// Of which storage losses.
    pub storage_loss_kwh: f64,
    /// Energy the units drew from an empty link (0 unless it collapsed).
    pub unserved_kwh: f64,
    /// `fuel + recuperated + unserved − (delivered + stored + dissipated)`.
    pub residual_kwh: f64,
    /// The residual as a share of the energy delivered.
    pub relative_residual: f64,
    /// The share it must stay within ([`ENERGY_BALANCE_TOLERANCE`]).
    pub tolerance: f64,
    /// Whether it does.
    pub balance_closes: bool,
    /// Lowest DC link voltage of the run, V.
    pub dc_link_min_voltage_v: f64,
    /// Highest DC link voltage of the run, V.
    pub dc_link_max_voltage_v: f64,
    /// The link's limits as configured, V: `[min, nominal, max]`.
    pub dc_link_limits_v: [f64; 3],
    /// Time the link spent outside its limits, s.
    pub time_outside_limits_s: f64,
    /// Ticks on which the power-flow controller limited the units' torque.
    pub limited_ticks: u64,
    /// Per unit, in config order: its electrical energies.
    pub units: Vec<UnitElectrical>,
}

/// One unit's electrical energy over the run, kWh.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct UnitElectrical {
    /// Unit id.
    pub id: String,
    /// Drawn from the DC link (≥ 0).
    pub delivered_kwh: f64,
    /// Returned to it (≥ 0).
    pub recuperated_kwh: f64,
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

/// A transition in `plant.json` and `summary.json` (`transitions`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct TransitionRecord {
    /// State entered: `idle`, `armed`, `running`, `stopping`, `stopped` or `fault`.
    pub state: String,
    /// Tick at which it was entered.
    pub tick: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// Why.
    pub reason: String,
}

/// A reaction in `plant.json` and `summary.json` (`reactions`), and the first fault
/// (`first_fault`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ReactionRecord {
    /// `controlled_stop` or `torque_off` (`none` for a fault the launcher found, which got no
    /// reaction from the plant).
    pub reaction: String,
    /// Tick at which it was taken.
    pub tick: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// What caused it.
    pub reason: String,
}

/// The `timing` section of the plant report (flattened into `summary.json`'s `timing`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct TimingReport {
    /// Realtime: how late the loop woke after each deadline, µs.
    pub wake_lateness_us: Percentiles,
    /// Command published → all units' answers (lockstep: seen by the plant; realtime: the
    /// units' answer time stamps, same clock), µs.
    pub loop_round_trip_us: Percentiles,
    /// Wake → end of publishing, µs.
    pub compute_us: Percentiles,
    /// Periods missed, from the clock.
    pub deadline_misses: u64,
    /// Policy in force.
    pub policy: String,
    /// What real-time scheduling was granted.
    pub realtime: String,
    /// Heap allocations in the loop after start-up, counted by the global allocator.
    pub hot_path_allocations: u64,
    /// iceoryx2 samples loaned (published) in the loop: 0, the hard-timed data goes through
    /// blackboards (a publisher in iceoryx2 0.10 allocates for every loan).
    pub ipc_loans: u64,
    /// Of `hot_path_allocations`, those made inside iceoryx2 calls (the tick event's notify may
    /// allocate when its listeners change). The rest — which must be 0 — are ours.
    pub ipc_allocations: u64,
    /// Items for loggers (states, commands, answers, timing) the fan-out queue had no room for
    /// (realtime only; lockstep waits instead). Loggers count the same gaps per topic.
    pub logger_items_dropped: u64,
    /// Lockstep: what the plant's wait for the units' answers does (polls, yielding the CPU,
    /// for up to `[timing] lockstep_yield_us`, then sleeps on its event); empty in realtime.
    pub lockstep_handoff: String,
    /// Lockstep waits that ended without sleeping: the answers were there, or came while the
    /// plant polled.
    pub lockstep_waits_awake: u64,
    /// Lockstep waits that slept on the wake event at least once.
    pub lockstep_waits_slept: u64,
}

/// Percentiles of a latency distribution, µs (all 0 when nothing was recorded).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Percentiles {
    /// Samples recorded.
    pub count: u64,
    /// Median, µs.
    pub p50: f64,
    /// 99th percentile, µs.
    pub p99: f64,
    /// 99.9th percentile, µs.
    #[serde(rename = "p99_9")]
    pub p999: f64,
    /// Largest sample, µs.
    pub max: f64,
}
