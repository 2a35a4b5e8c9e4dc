//! What the plant reports at the end of a run (merged into `summary.json` by `hilrig run`).

use hilrig_config::{Mode, Rig};
use hilrig_runtime::exit::Outcome;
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
    /// `sim`, `can`, or `virtual` (run by the plant itself, no dyno process).
    #[serde(default)]
    pub backend: String,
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
    /// Change of stored energy: DC link and storage.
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
    /// Drawn from the DC link.
    pub delivered_kwh: f64,
    /// Returned to it.
    pub recuperated_kwh: f64,
}

impl EnergyReport {
    pub(crate) fn new(
        rig: &Rig,
        system: &hilrig_model::energy::EnergySystem,
        limited_ticks: u64,
    ) -> EnergyReport {
        const J_PER_KWH: f64 = 3.6e6;
        let l = system.ledger();
        let link = system.link_stats();
        let p = system.params();
        let relative_residual = l.relative_residual();
        EnergyReport {
            dispatch: match p.power_flow.mode {
                hilrig_model::energy::DispatchMode::PowerFlow => "power_flow",
                hilrig_model::energy::DispatchMode::OpenLoop => "open_loop",
            }
            .to_string(),
            fuel_kwh: l.fuel_j / J_PER_KWH,
            fuel_kg: l.fuel_kg,
            genset_output_kwh: l.genset_output_j / J_PER_KWH,
            delivered_kwh: l.delivered_j() / J_PER_KWH,
            recuperated_kwh: l.recuperated_j() / J_PER_KWH,
            stored_kwh: l.stored_j() / J_PER_KWH,
            storage_stored_kwh: l.storage_stored_j / J_PER_KWH,
            dissipated_kwh: l.dissipated_j() / J_PER_KWH,
            brake_resistor_kwh: l.brake_resistor_j / J_PER_KWH,
            genset_loss_kwh: l.genset_loss_j / J_PER_KWH,
            storage_loss_kwh: l.storage_loss_j / J_PER_KWH,
            unserved_kwh: l.unserved_j / J_PER_KWH,
            residual_kwh: l.residual_j() / J_PER_KWH,
            relative_residual,
            tolerance: ENERGY_BALANCE_TOLERANCE,
            balance_closes: relative_residual.abs() <= ENERGY_BALANCE_TOLERANCE,
            dc_link_min_voltage_v: link.min_voltage_v,
            dc_link_max_voltage_v: link.max_voltage_v,
            dc_link_limits_v: [
                p.dc_link.min_voltage_v,
                p.dc_link.nominal_voltage_v,
                p.dc_link.max_voltage_v,
            ],
            time_outside_limits_s: link.time_below_min_s + link.time_above_max_s,
            limited_ticks,
            units: rig
                .units
                .iter()
                .enumerate()
                .map(|(ui, u)| UnitElectrical {
                    id: u.id.clone(),
                    delivered_kwh: l.unit_delivered_j[ui] / J_PER_KWH,
                    recuperated_kwh: l.unit_recuperated_j[ui] / J_PER_KWH,
                })
                .collect(),
        }
    }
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
    /// How the run ended.
    pub outcome: Outcome,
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
    /// Where the energy went (rigs with `[energy]` equipment only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<EnergyReport>,
    /// Set when a signal stopped the run.
    #[serde(skip)]
    pub aborted: bool,
}

impl PlantReport {
    pub(crate) fn new(rig: &Rig, mode: Mode) -> Self {
        Self {
            rig: rig.name.clone(),
            mode: mode.name().to_string(),
            outcome: Outcome::Completed,
            config_hash: format!("{:016x}", rig.source.hash),
            ..Self::default()
        }
    }

    pub(crate) fn fault(&mut self, time_s: f64, reason: &str) {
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
