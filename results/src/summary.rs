//! `summary.json`: what happened in a run, for CI and for people (written by `hilrig run`).
//!
//! Contract fields (other tools rely on them): `rig`, `mode`, `ticks`, `sim_time_s`,
//! `wall_time_s`, `outcome` (`completed` | `fault` | `aborted`), `faults`, `speed_error_kmh`
//! {`mean_abs`, `rms`, `max_abs`}, `deadline_misses`, `late_feedback`, `processes` [{`role`,
//! `unit`, `pid`, `exit_code`}], `units` [{`id`, `axle`, `energy_kwh_positive`,
//! `energy_kwh_negative`}], `mcap` (null without a recording). More fields may be added, never
//! removed or renamed.
//!
//! Faults and reactions: `first_fault` {`reaction`, `tick`, `time_s`, `reason`} (null when
//! none), `reactions` [same], `transitions` [{`state`, `tick`, `time_s`, `reason`}], `limits`
//! [{`channel`, `warnings`, `tripped`}], and per unit `rejected` {`non_finite`,
//! `beyond_limit`, `echo`, `foreign`} and `lost`.
//!
//! Energy equipment (rigs with `[energy]`): `energy` {`fuel_kwh`, `delivered_kwh`,
//! `recuperated_kwh`, `stored_kwh`, `dissipated_kwh`, `residual_kwh`, `relative_residual`,
//! `tolerance`, `balance_closes`, DC link extremes and limits, `limited_ticks`, `units` […]}
//! ([`EnergyReport`]); per unit `backend` (`sim`, `can`, `virtual`).
//!
//! Test plans (`hilrig test`): `test` {`plan`, `verdict`, `steps` […]} ([`TestReport`]).

use crate::exit::Outcome;
use crate::{
    CanReport, EnergyReport, LimitReport, ReactionRecord, SpeedError, TestReport, TimingReport,
    TransitionRecord, UnitEnergy,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole of `summary.json`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    /// Rig name.
    pub rig: String,
    /// `lockstep` or `realtime`.
    pub mode: String,
    /// Ticks the plant stepped.
    pub ticks: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Wall time of the whole run, launcher start to end, s.
    pub wall_time_s: f64,
    /// `completed`, `fault` or `aborted`.
    pub outcome: Outcome,
    /// Every fault, in order: the plant's (with their simulated time), then the launcher's.
    pub faults: Vec<String>,
    /// Speed error against the cycle.
    pub speed_error_kmh: SpeedError,
    /// Periods the plant missed, counted from the clock (realtime).
    pub deadline_misses: u64,
    /// Unit answers that were late (all units).
    pub late_feedback: u64,
    /// Every child process of the run.
    pub processes: Vec<ProcessRecord>,
    /// Per unit, in config order.
    pub units: Vec<UnitSummary>,
    /// Path of the run's recording; null when the run made none (`--no-log`, or a logger that
    /// died before it created the file).
    pub mcap: Option<String>,
    /// Why the run ended.
    pub end_reason: String,
    /// Config as given (`builtin:NAME` or a path).
    pub config: String,
    /// Its hash (16 hex digits).
    pub config_hash: String,
    /// Final speed, km/h (forward positive).
    pub final_speed_kmh: f64,
    /// Distance travelled, m.
    pub distance_m: f64,
    /// Simulated seconds per wall second of the plant loop.
    pub realtime_factor: f64,
    /// Loop timing: wake lateness, round trip, compute time percentiles (µs), misses, policy,
    /// real-time grant, hot-path allocations; plus each unit's late answers.
    pub timing: Timing,
    /// The first fault: what caused it, when (tick and simulated time), and the reaction it
    /// got; null when the run had none.
    pub first_fault: Option<ReactionRecord>,
    /// Every reaction the plant took (controlled stop, torque-off), in order.
    pub reactions: Vec<ReactionRecord>,
    /// Every state the rig went through, with the reason.
    pub transitions: Vec<TransitionRecord>,
    /// Each configured `[[limit]]`: warnings and whether it tripped.
    pub limits: Vec<LimitReport>,
    /// What the run's logger recorded and lost (absent with `--no-log`, or when the logger
    /// died before it could say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub logger: Option<LoggerSummary>,
    /// Where the energy went (rigs with `[energy]` equipment only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<EnergyReport>,
    /// The stands' supply in the mutual-load scheme, summed over the simulated stands (absent
    /// without one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mutual_load: Option<RigMutualLoad>,
    /// The test plan's results (`hilrig test` only; see [`TestReport`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub test: Option<TestReport>,
}

/// One unit in `summary.json`: the plant's account of it (flattened: `id`, `axle`,
/// `energy_kwh_positive`, `energy_kwh_negative`, `late_feedback`, …), plus what the unit
/// reported itself.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct UnitSummary {
    /// The plant's figures for the unit.
    #[serde(flatten)]
    pub energy: UnitEnergy,
    /// `backend = "can"` units: the unit's CAN counters as in its `dyno-<id>.json`; absent for
    /// other backends.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub can: Option<CanReport>,
    /// Energy the unit's dyno absorbed from the shaft (regenerated to its supply or burnt),
    /// kWh (≥ 0), as the unit reported it; absent if the unit did not report or does not know.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dyno_energy_absorbed_kwh: Option<f64>,
    /// Energy the unit's dyno delivered to the shaft (motoring), kWh (≥ 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dyno_energy_motoring_kwh: Option<f64>,
    /// The stand's mutual-load account (simulated stands: their power unit's DC energy is
    /// known); absent for virtual units and for CAN stands.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mutual_load: Option<MutualLoad>,
    /// The host the unit ran on, when not the plant's (`[[unit]] host`, through the bridges);
    /// its own report stays on that host.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub host: Option<String>,
}

/// A stand's energy in the mutual-load scheme (the thesis's two-machine stand): the power unit
/// and the dynamometer share the laboratory's supply, so what the dyno absorbs goes back to it
/// (less its drive's losses) and the supply provides only what is dissipated. kWh, each ≥ 0.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct MutualLoad {
    /// The power unit's electrical energy from the supply.
    pub pu_drawn_kwh: f64,
    /// The power unit's electrical energy back to the supply (regenerating).
    pub pu_returned_kwh: f64,
    /// Mechanical energy the dyno absorbed from the shaft.
    pub dyno_absorbed_kwh: f64,
    /// Mechanical energy the dyno delivered to the shaft (motoring).
    pub dyno_motoring_kwh: f64,
    /// The dyno drive's efficiency assumed (`[unit.dyno] drive_efficiency`), 0..1.
    pub dyno_drive_efficiency: f64,
    /// Drawn from the supply: `pu_drawn + dyno_motoring/η_d`.
    pub drawn_from_supply_kwh: f64,
    /// Returned to the supply: `pu_returned + η_d·dyno_absorbed`.
    pub returned_to_supply_kwh: f64,
    /// What the supply really provided, drawn − returned: the stand's losses (power unit,
    /// dyno drive, friction; the shaft ends at rest), dissipated as heat.
    pub dissipated_kwh: f64,
}

impl MutualLoad {
    /// The account from the power unit's electrical energies (drawn, returned), the dyno's
    /// mechanical ones (absorbed, motoring), all kWh, and the dyno drive's efficiency `eta`.
    pub fn new(pu_drawn: f64, pu_returned: f64, absorbed: f64, motoring: f64, eta: f64) -> Self {
        let drawn = pu_drawn + motoring / eta;
        let returned = pu_returned + eta * absorbed;
        MutualLoad {
            pu_drawn_kwh: pu_drawn,
            pu_returned_kwh: pu_returned,
            dyno_absorbed_kwh: absorbed,
            dyno_motoring_kwh: motoring,
            dyno_drive_efficiency: eta,
            drawn_from_supply_kwh: drawn,
            returned_to_supply_kwh: returned,
            dissipated_kwh: drawn - returned,
        }
    }
}

/// The laboratory supply of all stands of the run (their [`MutualLoad`]s summed), kWh.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct RigMutualLoad {
    /// Stands accounted for.
    pub stands: usize,
    /// Drawn from the supply by power units and motoring dynos.
    pub drawn_from_supply_kwh: f64,
    /// Returned to it by regenerating power units and absorbing dynos.
    pub returned_to_supply_kwh: f64,
    /// Dissipated: what the supply really provided.
    pub dissipated_kwh: f64,
}

impl RigMutualLoad {
    /// The sum over `stands`; `None` when there is none.
    pub fn of<'a>(stands: impl IntoIterator<Item = &'a MutualLoad>) -> Option<RigMutualLoad> {
        let stands: Vec<&MutualLoad> = stands.into_iter().collect();
        if stands.is_empty() {
            return None;
        }
        let sum = |f: fn(&MutualLoad) -> f64| stands.iter().map(|m| f(m)).sum::<f64>();
        Some(RigMutualLoad {
            stands: stands.len(),
            drawn_from_supply_kwh: sum(|m| m.drawn_from_supply_kwh),
            returned_to_supply_kwh: sum(|m| m.returned_to_supply_kwh),
            dissipated_kwh: sum(|m| m.dissipated_kwh),
        })
    }
}

/// One child process of the run.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ProcessRecord {
    /// `plant`, `dyno`, `logger` or `bridge`.
    pub role: String,
    /// Unit id for a dyno, else null.
    pub unit: Option<String>,
    /// OS process id.
    pub pid: u32,
    /// Exit code (128 + signal when killed by one).
    pub exit_code: i32,
    /// User + system CPU time the process used over the run, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_s: Option<f64>,
}

/// The run's recording, as its logger accounted for it.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct LoggerSummary {
    /// Messages written, per topic.
    pub written: BTreeMap<String, u64>,
    /// Samples lost, per topic (ticks missing between the samples received).
    pub dropped: BTreeMap<String, u64>,
    /// Sum of `dropped`.
    pub samples_lost: u64,
    /// Size of the recording, bytes.
    pub mcap_bytes: u64,
}

/// The `timing` section.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Timing {
    /// The plant loop's timing (flattened).
    #[serde(flatten)]
    pub plant: TimingReport,
    /// Late answers per unit id.
    pub late_per_unit: BTreeMap<String, u64>,
    /// Heap allocations on each unit's hard-timed path, per unit id.
    pub unit_hot_path_allocations: BTreeMap<String, u64>,
    /// iceoryx2 loans on each unit's hard-timed path, per unit id.
    pub unit_ipc_loans: BTreeMap<String, u64>,
    /// Of each unit's hot-path allocations, those inside iceoryx2's send and notify, per unit id.
    pub unit_ipc_allocations: BTreeMap<String, u64>,
    /// Real-time grant per unit id.
    pub unit_realtime: BTreeMap<String, String>,
    /// CPU time the hypervisor took from this machine during the run, ms (`/proc/stat` steal,
    /// all CPUs; 0 on bare metal, null where unknown): time in which no process ran, whatever
    /// its priority, and so a cause of missed periods no setting can remove.
    pub cpu_stolen_ms: Option<u64>,
}

impl Summary {
    /// The file's name in a run's output folder.
    pub const FILE_NAME: &str = "summary.json";

    /// Records a fault and makes the outcome `fault`.
    pub fn add_fault(&mut self, fault: String) {
        self.outcome = Outcome::Fault;
        if self.first_fault.is_none() {
            self.first_fault = Some(ReactionRecord {
                reaction: "none".to_string(),
                tick: self.ticks,
                time_s: self.sim_time_s,
                reason: fault.clone(),
            });
        }
        self.faults.push(fault);
    }

    /// A few lines for people.
    pub fn human(&self) -> String {
        let mut out = format!(
            "rig {} ({}): {} — {}\n  {} ticks, {:.1} s simulated in {:.1} s wall, {:.2} km travelled, final speed {:.1} km/h\n",
            self.rig,
            self.mode,
            self.outcome,
            self.end_reason,
            self.ticks,
            self.sim_time_s,
            self.wall_time_s,
            self.distance_m / 1000.0,
            // Rounded to the printed precision first, so −0.03 km/h prints as 0.0, not −0.0.
            (self.final_speed_kmh * 10.0).round() / 10.0 + 0.0,
        );
        // A test plan drives the vehicle instead of the config's cycle: no error against it.
        if self.test.is_none() {
            out.push_str(&format!(
                "  speed error vs cycle: mean {:.2} km/h, rms {:.2} km/h, max {:.2} km/h\n",
                self.speed_error_kmh.mean_abs,
                self.speed_error_kmh.rms,
                self.speed_error_kmh.max_abs,
            ));
        }
        out.push_str(&format!(
            "  deadline misses {}, late unit answers {}\n",
            self.deadline_misses, self.late_feedback,
        ));
        if let Some(ms) = self.timing.cpu_stolen_ms.filter(|&ms| ms > 0)
            && self.mode == "realtime"
        {
            out.push_str(&format!(
                "  the hypervisor took {ms} ms of CPU from this machine during the run\n"
            ));
        }
        for u in self.units.iter().map(|u| &u.energy) {
            out.push_str(&format!(
                "  unit {:<8} axle {:<8} +{:.3} kWh / {:.3} kWh{}\n",
                u.id,
                u.axle,
                u.energy_kwh_positive,
                u.energy_kwh_negative,
                if u.backend == "virtual" {
                    " (virtual)"
                } else {
                    ""
                }
            ));
        }
        if let Some(e) = &self.energy {
            out.push_str(&human_energy(e));
        }
        for p in &self.processes {
            let cpu = p.cpu_s.map_or(String::new(), |s| format!(", cpu {s:.2} s"));
            out.push_str(&format!(
                "  {:<6} {:<8} pid {:<7} exit {}{cpu}\n",
                p.role,
                p.unit.as_deref().unwrap_or(""),
                p.pid,
                p.exit_code
            ));
        }
        for f in &self.faults {
            out.push_str(&format!("  FAULT: {f}\n"));
        }
        for r in &self.reactions {
            out.push_str(&format!(
                "  reaction: {} at t = {:.3} s (tick {}): {}\n",
                r.reaction, r.time_s, r.tick, r.reason
            ));
        }
        match (&self.mcap, &self.logger) {
            (Some(mcap), Some(l)) => out.push_str(&format!(
                "  recording: {mcap} ({} messages, {:.1} MB, {} samples lost)\n",
                l.written.values().sum::<u64>(),
                l.mcap_bytes as f64 / 1e6,
                l.samples_lost
            )),
            (Some(mcap), None) => out.push_str(&format!(
                "  recording: {mcap} (the logger left no account of it)\n"
            )),
            (None, _) => out.push_str("  recording: none\n"),
        }
        out
    }
}

/// The energy lines of [`Summary::human`].
fn human_energy(e: &EnergyReport) -> String {
    format!(
        "  energy: fuel {:.3} kWh ({:.2} kg), delivered {:.3} kWh, recuperated {:.3} kWh, \
         stored {:.3} kWh, dissipated {:.3} kWh; balance {:+.4} % of delivered ({})\n  \
         DC link {:.0}..{:.0} V (limits {:.0}..{:.0} V), units limited on {} ticks\n",
        e.fuel_kwh,
        e.fuel_kg,
        e.delivered_kwh,
        e.recuperated_kwh,
        e.stored_kwh,
        e.dissipated_kwh,
        100.0 * e.relative_residual,
        if e.balance_closes {
            "closes"
        } else {
            "DOES NOT CLOSE"
        },
        e.dc_link_min_voltage_v,
        e.dc_link_max_voltage_v,
        e.dc_link_limits_v[0],
        e.dc_link_limits_v[2],
        e.limited_ticks,
    )
}
