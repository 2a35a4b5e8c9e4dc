//! `summary.json` ([`Summary`]) assembled from the files the run's processes left: the plant's
//! [`PlantReport`], each unit's [`DynoReport`] and the logger's [`LoggerReport`], each read
//! through its type in `hilrig-results`.

use hilrig_config::{Mode, Rig};
use hilrig_results::{
    DynoReport, LoggerReport, LoggerSummary, MutualLoad, Outcome, PlantReport, ProcessRecord,
    ResultFile, RigMutualLoad, SpeedError, Summary, Timing, UnitSummary,
};
use std::path::Path;

/// Builds the summary from the plant's report; a missing report is a fault, and the run's
/// recording `mcap` (when there is one) says how far the plant got.
pub fn assemble(
    rig: &Rig,
    mode: Mode,
    plant_report: &Path,
    processes: Vec<ProcessRecord>,
    mcap: Option<&Path>,
    wall_time_s: f64,
) -> Summary {
    let mut s = Summary {
        rig: rig.name.clone(),
        mode: mode.name().to_string(),
        ticks: 0,
        sim_time_s: 0.0,
        wall_time_s,
        outcome: Outcome::Fault,
        faults: Vec::new(),
        speed_error_kmh: SpeedError::default(),
        deadline_misses: 0,
        late_feedback: 0,
        processes,
        units: Vec::new(),
        mcap: mcap.map(|p| p.display().to_string()),
        end_reason: String::new(),
        config: rig.source.label.clone(),
        config_hash: format!("{:016x}", rig.source.hash),
        final_speed_kmh: 0.0,
        distance_m: 0.0,
        realtime_factor: 0.0,
        timing: Timing::default(),
        first_fault: None,
        reactions: Vec::new(),
        transitions: Vec::new(),
        limits: Vec::new(),
        logger: None,
        energy: None,
        mutual_load: None,
        test: None,
    };
    match PlantReport::read(plant_report) {
        Ok(r) => take_plant_report(&mut s, r, rig),
        Err(_) => take_recording(&mut s, mcap),
    }
    s
}

/// The plant left no report: its ticks, time, last state and transitions from the recording,
/// as far as it holds them (nothing without one).
fn take_recording(s: &mut Summary, mcap: Option<&Path>) {
    let recorded = match mcap {
        Some(path) => crate::recorded::last_state(path),
        None => Err("the run made no recording".to_string()),
    };
    match recorded {
        Ok(last) => {
            s.faults.push(format!(
                "the plant left no report (it died): ticks, time and state are its recording's, \
                 whose last state is tick {} at t = {:.3} s",
                last.ticks - 1,
                last.time_s
            ));
            s.end_reason = format!(
                "the plant died after {} ticks ({:.3} s simulated; from its recording)",
                last.ticks, last.time_s
            );
            s.ticks = last.ticks;
            s.sim_time_s = last.time_s;
            s.final_speed_kmh = last.speed_mps * 3.6;
            s.distance_m = last.distance_m;
            s.transitions = last.transitions;
        }
        Err(why) => {
            s.faults.push(format!(
                "the plant left no report (it died), and how far it got is unknown: {why}"
            ));
            s.end_reason = "the plant died; how far it got is unknown".to_string();
        }
    }
}

/// The plant's figures into the summary; each unit gets its host when it ran on another.
fn take_plant_report(s: &mut Summary, r: PlantReport, rig: &Rig) {
    s.ticks = r.ticks;
    s.sim_time_s = r.sim_time_s;
    s.outcome = r.outcome;
    s.test = r.test.clone();
    s.faults = r.faults;
    s.speed_error_kmh = r.speed_error_kmh;
    s.deadline_misses = r.deadline_misses;
    s.late_feedback = r.late_feedback;
    s.timing.plant = r.timing;
    s.timing.late_per_unit = r
        .units
        .iter()
        .map(|u| (u.id.clone(), u.late_feedback))
        .collect();
    s.units = r
        .units
        .into_iter()
        .map(|energy| UnitSummary {
            host: rig
                .unit(&energy.id)
                .map(|(_, u)| u)
                .filter(|u| rig.is_remote(u))
                .and_then(|u| u.host.clone()),
            energy,
            can: None,
            dyno_energy_absorbed_kwh: None,
            dyno_energy_motoring_kwh: None,
            mutual_load: None,
        })
        .collect();
    s.end_reason = r.end_reason;
    s.first_fault = r.first_fault;
    s.reactions = r.reactions;
    s.transitions = r.transitions;
    s.limits = r.limits;
    s.energy = r.energy;
    s.final_speed_kmh = r.final_speed_kmh;
    s.distance_m = r.distance_m;
    s.realtime_factor = if r.wall_time_s > 0.0 {
        r.sim_time_s / r.wall_time_s
    } else {
        0.0
    };
}

/// Adds each unit's own report (`dyno-<id>.json` in `dir`: hot-path allocations, real-time
/// grant, CAN counters, energy books) and the stands' mutual-load accounts (per unit, with the
/// dyno drive efficiency `rig` resolved for it, and the rig's total in `mutual_load`).
pub fn add_unit_reports(s: &mut Summary, dir: &Path, rig: &Rig) {
    for unit in &mut s.units {
        let id = unit.energy.id.clone();
        let Ok(d) = DynoReport::read(&dir.join(DynoReport::file_name(&id))) else {
            continue;
        };
        let t = &mut s.timing;
        t.unit_hot_path_allocations
            .insert(id.clone(), d.hot_path_allocations);
        t.unit_ipc_allocations.insert(id.clone(), d.ipc_allocations);
        t.unit_ipc_loans.insert(id.clone(), d.ipc_loans);
        t.unit_realtime.insert(id.clone(), d.realtime);
        unit.can = d.can;
        unit.dyno_energy_absorbed_kwh = d.dyno_energy_absorbed_kwh;
        unit.dyno_energy_motoring_kwh = d.dyno_energy_motoring_kwh;
        if let (Some(drawn), Some(returned), Some(absorbed), Some(motoring), Some((_, config))) = (
            d.pu_electrical_drawn_kwh,
            d.pu_electrical_returned_kwh,
            d.dyno_energy_absorbed_kwh,
            d.dyno_energy_motoring_kwh,
            rig.unit(&id),
        ) {
            let eta = config.dyno_drive_efficiency;
            unit.mutual_load = Some(MutualLoad::new(drawn, returned, absorbed, motoring, eta));
        }
    }
    s.mutual_load = RigMutualLoad::of(s.units.iter().filter_map(|u| u.mutual_load.as_ref()));
}

/// Adds the logger's account (`logger.json` in `dir`, written by `hilrig log --result`) and the
/// size of its recording `mcap`.
pub fn add_logger_report(s: &mut Summary, dir: &Path, mcap: &Path) {
    let Ok(l) = LoggerReport::read(&dir.join(LoggerReport::FILE_NAME)) else {
        return;
    };
    s.logger = Some(LoggerSummary {
        samples_lost: l.dropped.values().sum(),
        written: l.written,
        dropped: l.dropped,
        mcap_bytes: std::fs::metadata(mcap).map_or(0, |m| m.len()),
    });
}
