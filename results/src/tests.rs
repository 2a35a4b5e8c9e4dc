//! The files' key names and formats, pinned: what outside readers rely on.

use super::*;
use serde_json::Value;

/// Every key path in `v` (`a.b`, arrays as `a[]`), sorted.
fn key_paths(v: &Value) -> Vec<String> {
    fn walk(v: &Value, at: &str, out: &mut Vec<String>) {
        match v {
            Value::Object(m) => {
                for (k, x) in m {
                    let path = if at.is_empty() {
                        k.clone()
                    } else {
                        format!("{at}.{k}")
                    };
                    out.push(path.clone());
                    walk(x, &path, out);
                }
            }
            Value::Array(items) => {
                for x in items.iter().take(1) {
                    walk(x, &format!("{at}[]"), out);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(v, "", &mut out);
    out.sort();
    out
}

fn assert_keys<T: ResultFile>(file: &T, expected: &[&str]) {
    let v: Value = serde_json::from_str(&file.to_json_text()).unwrap();
    let mut expected: Vec<String> = expected.iter().map(|k| k.to_string()).collect();
    expected.sort();
    assert_eq!(key_paths(&v), expected);
}

const PERCENTILES: [&str; 5] = ["count", "p50", "p99", "p99_9", "max"];

fn timing_keys(at: &str) -> Vec<String> {
    let mut keys: Vec<String> = [
        "deadline_misses",
        "policy",
        "realtime",
        "hot_path_allocations",
        "ipc_loans",
        "ipc_allocations",
        "logger_items_dropped",
        "lockstep_handoff",
        "lockstep_waits_awake",
        "lockstep_waits_slept",
    ]
    .iter()
    .map(|k| format!("{at}.{k}"))
    .collect();
    for p in ["wake_lateness_us", "loop_round_trip_us", "compute_us"] {
        keys.push(format!("{at}.{p}"));
        keys.extend(PERCENTILES.iter().map(|k| format!("{at}.{p}.{k}")));
    }
    keys
}

fn energy_keys(at: &str) -> Vec<String> {
    [
        "dispatch",
        "fuel_kwh",
        "fuel_kg",
        "genset_output_kwh",
        "delivered_kwh",
        "recuperated_kwh",
        "stored_kwh",
        "storage_stored_kwh",
        "dissipated_kwh",
        "brake_resistor_kwh",
        "genset_loss_kwh",
        "storage_loss_kwh",
        "unserved_kwh",
        "residual_kwh",
        "relative_residual",
        "tolerance",
        "balance_closes",
        "dc_link_min_voltage_v",
        "dc_link_max_voltage_v",
        "dc_link_limits_v",
        "time_outside_limits_s",
        "limited_ticks",
        "units",
        "units[].id",
        "units[].delivered_kwh",
        "units[].recuperated_kwh",
    ]
    .iter()
    .map(|k| format!("{at}.{k}"))
    .collect()
}

const UNIT_ENERGY: [&str; 12] = [
    "id",
    "axle",
    "energy_kwh_positive",
    "energy_kwh_negative",
    "late_feedback",
    "rejected",
    "rejected.non_finite",
    "rejected.beyond_limit",
    "rejected.echo",
    "rejected.foreign",
    "lost",
    "backend",
];

const RECORDS: [&str; 24] = [
    "first_fault",
    "first_fault.reaction",
    "first_fault.tick",
    "first_fault.time_s",
    "first_fault.reason",
    "reactions",
    "reactions[].reaction",
    "reactions[].tick",
    "reactions[].time_s",
    "reactions[].reason",
    "transitions",
    "transitions[].state",
    "transitions[].tick",
    "transitions[].time_s",
    "transitions[].reason",
    "limits",
    "limits[].channel",
    "limits[].warnings",
    "limits[].tripped",
    "speed_error_kmh",
    "speed_error_kmh.mean_abs",
    "speed_error_kmh.rms",
    "speed_error_kmh.max_abs",
    "units",
];

fn can_keys(at: &str) -> Vec<String> {
    let bad = [
        "unknown_id",
        "wrong_dlc",
        "remote",
        "out_of_range",
        "other",
        "total",
    ];
    let mut keys: Vec<String> = [
        "interface",
        "dbc",
        "frames_sent",
        "frames_received",
        "bad_frames",
        "send_errors",
        "receive_errors",
        "bus_errors",
        "setpoints_limited",
        "drains_limited",
        "fault",
        "safe_state",
        "safe_state.duration_s",
        "safe_state.simulated",
        "safe_state.steps",
        "safe_state.reached",
        "safe_state.standby",
        "sim_stand",
        "sim_stand.steps",
        "sim_stand.frames_sent",
        "sim_stand.frames_received",
        "sim_stand.bad_frames",
        "sim_stand.alive_counter_errors",
        "sim_stand.send_errors",
        "sim_stand.injected",
        "sim_stand.injected.wrong_dlc",
        "sim_stand.injected.unknown_id",
        "sim_stand.injected.out_of_range",
        "sim_stand.injected.total",
    ]
    .iter()
    .map(|k| format!("{at}.{k}"))
    .collect();
    for b in bad {
        keys.push(format!("{at}.bad_frames.{b}"));
        keys.push(format!("{at}.sim_stand.bad_frames.{b}"));
    }
    keys
}

fn can_report() -> CanReport {
    CanReport {
        fault: Some("stale readings".to_string()),
        safe_state: Some(SafeState::default()),
        sim_stand: Some(SimStandReport::default()),
        ..CanReport::default()
    }
}

fn plant_report() -> PlantReport {
    PlantReport {
        units: vec![UnitEnergy::default()],
        first_fault: Some(ReactionRecord::default()),
        reactions: vec![ReactionRecord::default()],
        transitions: vec![TransitionRecord::default()],
        limits: vec![LimitReport::default()],
        energy: Some(EnergyReport {
            units: vec![UnitElectrical::default()],
            ..EnergyReport::default()
        }),
        ..PlantReport::default()
    }
}

fn summary() -> Summary {
    let plant = plant_report();
    Summary {
        test: None,
        rig: "car".to_string(),
        mode: "lockstep".to_string(),
        ticks: 3,
        sim_time_s: 0.003,
        wall_time_s: 1.5,
        outcome: Outcome::Completed,
        faults: vec!["t=0.001s: a fault".to_string()],
        speed_error_kmh: SpeedError::default(),
        deadline_misses: 0,
        late_feedback: 0,
        processes: vec![ProcessRecord {
            role: "dyno".to_string(),
            unit: Some("front".to_string()),
            pid: 42,
            exit_code: 0,
            cpu_s: Some(0.5),
        }],
        units: vec![UnitSummary {
            energy: UnitEnergy::default(),
            can: Some(can_report()),
            dyno_energy_absorbed_kwh: Some(1.0),
            dyno_energy_motoring_kwh: Some(0.5),
            mutual_load: Some(MutualLoad::new(2.0, 1.0, 1.0, 0.5, 0.9)),
            host: Some("stand-2".to_string()),
        }],
        mcap: Some("/tmp/run.mcap".to_string()),
        end_reason: "end of cycle".to_string(),
        config: "builtin:awd-car".to_string(),
        config_hash: "0123456789abcdef".to_string(),
        final_speed_kmh: 0.0,
        distance_m: 10.0,
        realtime_factor: 2.0,
        timing: Timing {
            plant: plant.timing.clone(),
            late_per_unit: [("front".to_string(), 0)].into(),
            unit_hot_path_allocations: [("front".to_string(), 0)].into(),
            unit_ipc_loans: [("front".to_string(), 0)].into(),
            unit_ipc_allocations: [("front".to_string(), 0)].into(),
            unit_realtime: [("front".to_string(), "none".to_string())].into(),
            cpu_stolen_ms: Some(0),
        },
        first_fault: plant.first_fault.clone(),
        reactions: plant.reactions.clone(),
        transitions: plant.transitions.clone(),
        limits: plant.limits.clone(),
        logger: Some(LoggerSummary {
            written: [("/any/topic".to_string(), 3)].into(),
            dropped: [("/any/topic".to_string(), 0)].into(),
            samples_lost: 0,
            mcap_bytes: 1000,
        }),
        energy: plant.energy.clone(),
        mutual_load: RigMutualLoad::of(&[MutualLoad::new(2.0, 1.0, 1.0, 0.5, 0.9)]),
    }
}

#[test]
fn plant_json_keeps_its_keys() {
    let mut keys: Vec<String> = [
        "rig",
        "mode",
        "ticks",
        "sim_time_s",
        "wall_time_s",
        "outcome",
        "end_reason",
        "faults",
        "deadline_misses",
        "late_feedback",
        "final_speed_kmh",
        "distance_m",
        "config_hash",
        "timing",
        "energy",
    ]
    .iter()
    .chain(&RECORDS)
    .map(|k| k.to_string())
    .collect();
    keys.extend(UNIT_ENERGY.iter().map(|k| format!("units[].{k}")));
    keys.extend(timing_keys("timing"));
    keys.extend(energy_keys("energy"));
    let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
    assert_keys(&plant_report(), &keys);
}

#[test]
fn dyno_json_keeps_its_keys() {
    let mut keys: Vec<String> = [
        "unit",
        "exit_code",
        "message",
        "ticks",
        "hot_path_allocations",
        "ipc_loans",
        "ipc_allocations",
        "realtime",
        "can",
        "dyno_energy_absorbed_kwh",
        "dyno_energy_motoring_kwh",
        "pu_electrical_drawn_kwh",
        "pu_electrical_returned_kwh",
    ]
    .iter()
    .map(|k| k.to_string())
    .collect();
    keys.extend(can_keys("can"));
    let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
    let report = DynoReport {
        can: Some(can_report()),
        ..DynoReport::default()
    };
    assert_keys(&report, &keys);
}

#[test]
fn logger_and_bridge_json_keep_their_keys() {
    let logger = LoggerReport {
        dropped: [("/any/topic".to_string(), 0)].into(),
        end_reason: "rig stopped".to_string(),
        written: [("/any/topic".to_string(), 3)].into(),
    };
    assert_keys(
        &logger,
        &[
            "dropped",
            "dropped./any/topic",
            "end_reason",
            "written",
            "written./any/topic",
        ],
    );
    assert_keys(
        &BridgeReport::default(),
        &[
            "exit_code",
            "message",
            "down",
            "up",
            "refused",
            "refused_peers",
        ],
    );
}

#[test]
fn summary_json_keeps_its_keys() {
    let mut keys: Vec<String> = [
        "rig",
        "mode",
        "ticks",
        "sim_time_s",
        "wall_time_s",
        "outcome",
        "faults",
        "deadline_misses",
        "late_feedback",
        "processes",
        "processes[].role",
        "processes[].unit",
        "processes[].pid",
        "processes[].exit_code",
        "processes[].cpu_s",
        "mcap",
        "end_reason",
        "config",
        "config_hash",
        "final_speed_kmh",
        "distance_m",
        "realtime_factor",
        "timing",
        "timing.late_per_unit",
        "timing.late_per_unit.front",
        "timing.unit_hot_path_allocations",
        "timing.unit_hot_path_allocations.front",
        "timing.unit_ipc_loans",
        "timing.unit_ipc_loans.front",
        "timing.unit_ipc_allocations",
        "timing.unit_ipc_allocations.front",
        "timing.unit_realtime",
        "timing.unit_realtime.front",
        "timing.cpu_stolen_ms",
        "logger",
        "logger.written",
        "logger.written./any/topic",
        "logger.dropped",
        "logger.dropped./any/topic",
        "logger.samples_lost",
        "logger.mcap_bytes",
        "energy",
        "mutual_load",
        "mutual_load.stands",
        "mutual_load.drawn_from_supply_kwh",
        "mutual_load.returned_to_supply_kwh",
        "mutual_load.dissipated_kwh",
        "units[].dyno_energy_absorbed_kwh",
        "units[].dyno_energy_motoring_kwh",
        "units[].host",
        "units[].can",
        "units[].mutual_load",
    ]
    .iter()
    .chain(&RECORDS)
    .map(|k| k.to_string())
    .collect();
    keys.extend(UNIT_ENERGY.iter().map(|k| format!("units[].{k}")));
    keys.extend(can_keys("units[].can"));
    keys.extend(
        [
            "pu_drawn_kwh",
            "pu_returned_kwh",
            "dyno_absorbed_kwh",
            "dyno_motoring_kwh",
            "dyno_drive_efficiency",
            "drawn_from_supply_kwh",
            "returned_to_supply_kwh",
            "dissipated_kwh",
        ]
        .iter()
        .map(|k| format!("units[].mutual_load.{k}")),
    );
    // The plant's timing is flattened into `timing`.
    keys.extend(timing_keys("timing"));
    keys.extend(energy_keys("energy"));
    let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
    assert_keys(&summary(), &keys);
}

#[test]
fn every_file_reads_back_what_it_wrote() {
    fn round_trip<T: ResultFile + PartialEq + std::fmt::Debug>(file: &T) {
        let back: T = serde_json::from_str(&file.to_json_text()).unwrap();
        assert_eq!(&back, file);
    }
    round_trip(&plant_report());
    round_trip(&DynoReport {
        can: Some(can_report()),
        dyno_energy_absorbed_kwh: None,
        ..DynoReport::default()
    });
    round_trip(&LoggerReport::default());
    round_trip(&BridgeReport::default());
    round_trip(&summary());

    let dir = std::env::temp_dir().join(format!("hilrig-results-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(Summary::FILE_NAME);
    summary().write(&path).unwrap();
    assert_eq!(Summary::read(&path).unwrap(), summary());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_that_cannot_be_read_is_named() {
    let path = std::env::temp_dir().join("hilrig-results-no-such-dir/plant.json");
    let e = PlantReport::read(&path).unwrap_err();
    assert_eq!(e.path, path);
    assert!(
        e.to_string()
            .starts_with(&format!("'{}': ", path.display()))
    );
}

#[test]
fn unknown_energies_are_null_and_files_end_with_a_newline() {
    assert_eq!(DynoReport::kwh(f64::NAN), None);
    assert_eq!(DynoReport::kwh(f64::INFINITY), None);
    assert_eq!(DynoReport::kwh(3.6e6), Some(1.0));
    let report = DynoReport {
        pu_electrical_drawn_kwh: DynoReport::kwh(f64::NAN),
        ..DynoReport::default()
    };
    let text = report.to_json_text();
    assert!(
        text.contains("\n  \"pu_electrical_drawn_kwh\": null,\n"),
        "{text}"
    );
    assert!(
        !text.contains("\"can\""),
        "no CAN section for other backends: {text}"
    );
    assert!(text.ends_with("}\n"));
}

#[test]
fn logger_json_is_in_its_key_order() {
    let logger = LoggerReport {
        dropped: [("/b".to_string(), 0), ("/a".to_string(), 1)].into(),
        end_reason: "rig stopped".to_string(),
        written: [("/a".to_string(), 2)].into(),
    };
    assert_eq!(
        logger.to_json_text(),
        "{\n  \"dropped\": {\n    \"/a\": 1,\n    \"/b\": 0\n  },\n  \"end_reason\": \"rig \
         stopped\",\n  \"written\": {\n    \"/a\": 2\n  }\n}\n"
    );
}

#[test]
fn the_mutual_load_books_close() {
    let m = MutualLoad::new(2.0, 1.0, 1.0, 0.5, 0.8);
    assert_eq!(m.drawn_from_supply_kwh, 2.0 + 0.5 / 0.8);
    assert_eq!(m.returned_to_supply_kwh, 1.0 + 0.8 * 1.0);
    assert_eq!(
        m.dissipated_kwh,
        m.drawn_from_supply_kwh - m.returned_to_supply_kwh
    );
    let rig = RigMutualLoad::of([&m, &m]).unwrap();
    assert_eq!(rig.stands, 2);
    assert_eq!(rig.dissipated_kwh, 2.0 * m.dissipated_kwh);
    assert_eq!(RigMutualLoad::of([]), None);
}

#[test]
fn a_plant_report_finishes_with_its_outcome() {
    let mut r = PlantReport {
        outcome: Outcome::Completed,
        aborted: true,
        ..PlantReport::default()
    };
    r.finish();
    assert_eq!(r.outcome, Outcome::Aborted);
    r.fault(1.23456, "unit 'front' lost");
    r.finish();
    assert_eq!(r.outcome, Outcome::Fault);
    assert_eq!(r.faults, ["t=1.235s: unit 'front' lost"]);
    assert!(!r.to_json_text().contains("aborted"));
}

#[test]
fn rejections_of_schema_v4_results_read_with_no_foreign_answers() {
    let old: crate::Rejected =
        serde_json::from_str(r#"{"non_finite": 1, "beyond_limit": 0, "echo": 2}"#).unwrap();
    assert_eq!(
        old,
        crate::Rejected {
            non_finite: 1,
            echo: 2,
            ..Default::default()
        }
    );
}
