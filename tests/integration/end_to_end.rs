//! The whole rig runs: plant, a dyno per unit and a logger as separate processes over iceoryx2.

use crate::harness::*;
use hilrig_ipc_schema::recording::{Field, fields, topic};
use hilrig_ipc_schema::{AxleCommand, AxleFeedback, PlantState};
use std::time::Duration;

/// Fields every recorded state must hold as numbers.
const STATE_FIELDS: [Field<PlantState>; 7] = {
    let f = fields::PLANT_STATE;
    [
        f.time_s,
        f.speed_mps,
        f.distance_m,
        f.accel_mps2,
        f.grade,
        f.pedal,
        f.brake,
    ]
};
/// Fields every recorded command must hold as numbers.
const COMMAND_FIELDS: [Field<AxleCommand>; 5] = {
    let f = fields::AXLE_COMMAND;
    [
        f.omega_radps,
        f.slip,
        f.fx_n,
        f.fz_n,
        f.shaft_speed_setpoint_radps,
    ]
};
/// Fields every recorded answer must hold as numbers.
const FEEDBACK_FIELDS: [Field<AxleFeedback>; 3] = {
    let f = fields::AXLE_FEEDBACK;
    [
        f.shaft_torque_nm,
        f.shaft_speed_radps,
        f.shaft_speed_setpoint_radps,
    ]
};

#[test]
fn car_rig_runs_end_to_end_in_separate_processes() {
    let sb = Sandbox::new("e2e-car");
    let summary = sb.run_ok(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 6.0),
        Duration::from_secs(120),
    );
    assert_eq!(summary["rig"], "awd-car");
    assert_eq!(summary["mode"], "lockstep");
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    assert_eq!(summary["ticks"], 6000);
    assert!((summary["sim_time_s"].as_f64().unwrap() - 6.0).abs() < 1e-6);
    assert!(summary["wall_time_s"].as_f64().unwrap() > 0.0);
    assert_eq!(summary["faults"].as_array().unwrap().len(), 0);
    assert_eq!(summary["deadline_misses"], 0);
    assert_eq!(
        summary["late_feedback"], 0,
        "lockstep never reads a late answer"
    );
    for key in ["mean_abs", "rms", "max_abs"] {
        let v = summary["speed_error_kmh"][key].as_f64().unwrap();
        assert!((0.0..5.0).contains(&v), "speed_error_kmh.{key} = {v}");
    }

    // One process per role and unit, each its own OS process, all exited cleanly.
    let procs = summary["processes"].as_array().unwrap();
    let mut pids: Vec<u64> = procs.iter().map(|p| p["pid"].as_u64().unwrap()).collect();
    let roles: Vec<(&str, Option<&str>)> = procs
        .iter()
        .map(|p| (p["role"].as_str().unwrap(), p["unit"].as_str()))
        .collect();
    assert!(roles.contains(&("plant", None)));
    assert!(roles.contains(&("logger", None)));
    assert!(roles.contains(&("dyno", Some("front"))));
    assert!(roles.contains(&("dyno", Some("rear"))));
    pids.sort();
    pids.dedup();
    assert_eq!(pids.len(), 4, "distinct PIDs: {procs:?}");
    assert!(procs.iter().all(|p| p["exit_code"] == 0), "{procs:?}");

    // Both units delivered energy while the car accelerated, and took some back braking only if
    // regeneration was asked for (it is not, in this config).
    let units = summary["units"].as_array().unwrap();
    assert_eq!(units.len(), 2);
    for u in units {
        assert!(u["energy_kwh_positive"].as_f64().unwrap() > 0.001, "{u}");
        assert!(u["energy_kwh_negative"].as_f64().unwrap() <= 0.0, "{u}");
    }
    // Each dyno's own energy books against the plant's: over the run and the safe-state
    // ramp-down that ends it (from the final shaft speed to rest), the dyno absorbs what the
    // shaft sensor passed in during the run (∫T_s·ω, the plant's figure) plus the kinetic
    // energy the power unit's rotor gives up in the ramp, ½·J_pu·ω_end², less the stand's
    // friction and the plant's per-tick sampling (3 % here).
    let omega_end_radps = summary["final_speed_kmh"].as_f64().unwrap() / 3.6 / 0.33 * 9.0;
    for (u, rotor_kgm2) in units.iter().zip([0.05, 0.06]) {
        let shaft_kwh =
            u["energy_kwh_positive"].as_f64().unwrap() + u["energy_kwh_negative"].as_f64().unwrap();
        let rotor_kwh = 0.5 * rotor_kgm2 * omega_end_radps * omega_end_radps / 3.6e6;
        let dyno_kwh = u["dyno_energy_absorbed_kwh"].as_f64().unwrap()
            - u["dyno_energy_motoring_kwh"].as_f64().unwrap();
        let expected_kwh = shaft_kwh + rotor_kwh;
        assert!(
            dyno_kwh <= expected_kwh * 1.002 && dyno_kwh >= expected_kwh * 0.97,
            "dyno absorbed {dyno_kwh} kWh, shaft {shaft_kwh} + rotor {rotor_kwh}: {u}"
        );
        // Mutual load: the power unit drew at least what it gave the shaft, at most that and
        // its rotor's kinetic energy at the end over its efficiency (0.92), to 2 %; the
        // supply lost at least the power unit's conversion losses and the dyno drive's, and
        // less than the power unit drew.
        let m = &u["mutual_load"];
        let pu_drawn = m["pu_drawn_kwh"].as_f64().unwrap();
        let shaft_pos = u["energy_kwh_positive"].as_f64().unwrap();
        assert!(
            pu_drawn >= shaft_pos && pu_drawn <= (shaft_pos + rotor_kwh) / 0.92 * 1.02,
            "power unit drew {pu_drawn} kWh for {shaft_pos} kWh on the shaft: {m}"
        );
        let dissipated = m["dissipated_kwh"].as_f64().unwrap();
        let lower = 0.08 * shaft_pos + 0.05 * dyno_kwh * 0.97;
        assert!(
            dissipated >= lower && dissipated < pu_drawn,
            "supply lost {dissipated} kWh (at least {lower}): {m}"
        );
    }
    let rig_dissipated = summary["mutual_load"]["dissipated_kwh"].as_f64().unwrap();
    let units_dissipated: f64 = units
        .iter()
        .map(|u| u["mutual_load"]["dissipated_kwh"].as_f64().unwrap())
        .sum();
    assert!((rig_dissipated - units_dissipated).abs() < 1e-12);

    // The recording holds every tick of every topic, with the contract's fields.
    let mcap = summary["mcap"].as_str().unwrap();
    let messages = mcap_messages(std::path::Path::new(mcap));
    let topics = by_topic(&messages);
    assert_eq!(topics[topic::PLANT_STATE].len(), 6000);
    for axle in ["front", "rear"] {
        assert!(topics[&topic::axle_command(axle)].len() >= 6000);
        assert!(topics[&topic::axle_feedback(axle)].len() >= 6000);
    }
    let state: serde_json::Value =
        serde_json::from_slice(&topics[topic::PLANT_STATE][3000]).unwrap();
    for field in STATE_FIELDS.map(|f| f.name) {
        assert!(
            state[field].is_number(),
            "{} lacks {field}: {state}",
            topic::PLANT_STATE
        );
    }
    let command: serde_json::Value =
        serde_json::from_slice(&topics[&topic::axle_command("front")][3000]).unwrap();
    for field in COMMAND_FIELDS.map(|f| f.name) {
        assert!(
            command[field].is_number(),
            "command lacks {field}: {command}"
        );
    }
    let feedback: serde_json::Value =
        serde_json::from_slice(&topics[&topic::axle_feedback("front")][3000]).unwrap();
    for field in FEEDBACK_FIELDS.map(|f| f.name) {
        assert!(
            feedback[field].is_number(),
            "feedback lacks {field}: {feedback}"
        );
    }
    // Physics across the process boundary: the stand tracks the setpoint it was sent.
    let sent = command["shaft_speed_setpoint_radps"].as_f64().unwrap();
    let measured = feedback["shaft_speed_radps"].as_f64().unwrap();
    assert!(
        (sent - measured).abs() < 0.05 * sent.abs().max(10.0),
        "sent {sent}, measured {measured}"
    );
    assert_hot_paths_allocate_nothing(&summary, 2);
    sb.assert_no_ipc_leftovers();
}

/// The plant's loop and every dyno's loop allocated nothing after start-up — not even inside
/// iceoryx2: counted by the binary's global allocator, in the real processes, over every tick.
/// The hard-timed data goes through blackboards (updated in place, no loans); loggers are fed by
/// the plant's fan-out thread, off the loop. One allocation anywhere in a loop fails this.
fn assert_hot_paths_allocate_nothing(summary: &serde_json::Value, units: usize) {
    let timing = &summary["timing"];
    assert_eq!(
        timing["hot_path_allocations"].as_u64(),
        Some(0),
        "the plant loop allocated: {timing:#}"
    );
    assert_eq!(timing["ipc_loans"].as_u64(), Some(0), "{timing:#}");
    let per_unit = timing["unit_hot_path_allocations"].as_object().unwrap();
    assert_eq!(per_unit.len(), units, "every unit reports: {timing:#}");
    for (unit, n) in per_unit {
        assert_eq!(n.as_u64(), Some(0), "dyno {unit} allocated: {timing:#}");
    }
    assert!(timing["compute_us"]["count"].as_u64().unwrap() > 0);
    assert!(
        timing["realtime"]
            .as_str()
            .unwrap()
            .starts_with("real-time:")
    );
}

#[test]
fn truck_rig_with_three_units_runs() {
    let sb = Sandbox::new("e2e-truck");
    let summary = sb.run_ok(
        "truck.toml",
        &truck_config("lockstep", "builtin:hill-18", 4.0),
        Duration::from_secs(120),
    );
    assert_eq!(summary["outcome"], "completed");
    assert_eq!(summary["units"].as_array().unwrap().len(), 3);
    assert_eq!(summary["processes"].as_array().unwrap().len(), 5);
    sb.assert_no_ipc_leftovers();
}

#[test]
fn realtime_mode_keeps_its_period_and_completes() {
    let sb = Sandbox::new("e2e-realtime");
    let summary = sb.run_ok(
        "car.toml",
        &car_config("realtime", "builtin:accel-brake", 2.0),
        Duration::from_secs(60),
    );
    assert_eq!(summary["mode"], "realtime");
    assert_eq!(summary["outcome"], "completed");
    assert_eq!(summary["ticks"], 2000);
    // Realtime paces the wall clock: 2 s simulated cannot take much less than 2 s of wall time.
    let wall = summary["wall_time_s"].as_f64().unwrap();
    assert!(wall >= 1.9, "realtime run took only {wall} s");
    // Late answers and missed periods are counted, not hidden: the counters exist and are sane.
    assert!(summary["late_feedback"].as_u64().unwrap() <= 2 * 2000);
    assert!(summary["deadline_misses"].is_u64());
    // Timing evidence is there and self-consistent.
    let t = &summary["timing"];
    let wake = &t["wake_lateness_us"];
    assert_eq!(wake["count"], 2000, "one wake-up per tick: {t:#}");
    assert!(wake["p50"].as_f64().unwrap() <= wake["p99"].as_f64().unwrap());
    assert!(wake["p99"].as_f64().unwrap() <= wake["max"].as_f64().unwrap());
    assert!(
        t["loop_round_trip_us"]["count"].as_u64().unwrap() > 1000,
        "{t:#}"
    );
    assert_eq!(t["deadline_misses"], summary["deadline_misses"]);
    // What the hypervisor took meanwhile: the run's share of /proc/stat's steal, at most the
    // run's wall time on every CPU.
    let stolen_ms = t["cpu_stolen_ms"].as_u64().expect("steal time reported");
    let cpus = std::thread::available_parallelism().unwrap().get() as f64;
    assert!(stolen_ms as f64 <= wall * 1000.0 * cpus, "{t:#}");
    assert_hot_paths_allocate_nothing(&summary, 2);
    sb.assert_no_ipc_leftovers();
}

#[test]
fn python_mcap_reads_every_message() {
    if !python_mcap_available("python_mcap_reads_every_message") {
        return;
    }
    let sb = Sandbox::new("e2e-python");
    let config = sb.write(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 2.0),
    );
    let out = sb.run(
        &["run", config.to_str().unwrap(), "--out", "out"],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", describe(&out));
    let script = r#"
import json, sys
from mcap.reader import make_reader
counts, fields = {}, {}
with open(sys.argv[1], "rb") as f:
    for schema, channel, message in make_reader(f).iter_messages():
        payload = json.loads(message.data)
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        fields.setdefault(channel.topic, set()).update(payload.keys())
print(json.dumps({"counts": counts, "fields": {k: sorted(v) for k, v in fields.items()}}))
"#;
    let py = std::process::Command::new("python3")
        .args(["-c", script, sb.dir.join("out/run.mcap").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(py.status.success(), "{}", describe(&py));
    let result: serde_json::Value = serde_json::from_slice(&py.stdout).unwrap();
    let rust_count = mcap_messages(&sb.dir.join("out/run.mcap")).len() as u64;
    let py_count: u64 = result["counts"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(
        py_count, rust_count,
        "Python reads every message the file holds"
    );
    let state_fields = result["fields"][topic::PLANT_STATE].as_array().unwrap();
    for f in STATE_FIELDS.map(|f| f.name) {
        assert!(
            state_fields.iter().any(|x| x == f),
            "{f} not decoded by Python"
        );
    }
    let cmd_fields = result["fields"][&topic::axle_command("front")]
        .as_array()
        .unwrap();
    let fb_fields = result["fields"][&topic::axle_feedback("front")]
        .as_array()
        .unwrap();
    for f in COMMAND_FIELDS.map(|f| f.name) {
        assert!(
            cmd_fields.iter().any(|x| x == f),
            "{f} not in {}",
            topic::axle_command("front")
        );
    }
    let torque = fields::AXLE_FEEDBACK.shaft_torque_nm.name;
    assert!(fb_fields.iter().any(|x| x == torque));
}

/// Every example rig, full default cycle (accelerate to 90 km/h, 18 % up and down, brake to a
/// stop): completes, follows the cycle like a driver, and every process exits cleanly.
fn full_cycle(rig: &str, max_error_kmh: f64) {
    let sb = Sandbox::new(&format!("full-{rig}"));
    let spec = format!("builtin:{rig}");
    let out = sb.run(&["run", &spec, "--out", "out"], Duration::from_secs(600));
    assert!(out.status.success(), "{}", describe(&out));
    let summary = read_json(&sb.dir.join("out/summary.json"));
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    assert_eq!(summary["end_reason"], "cycle completed and vehicle stopped");
    let e = &summary["speed_error_kmh"];
    assert!(e["mean_abs"].as_f64().unwrap() < 1.0, "{e}");
    assert!(e["max_abs"].as_f64().unwrap() < max_error_kmh, "{e}");
    assert!(summary["final_speed_kmh"].as_f64().unwrap().abs() < 0.5);
    sb.assert_no_ipc_leftovers();
}

#[test]
fn full_cycle_awd_car() {
    full_cycle("awd-car", 2.0);
}

#[test]
fn full_cycle_truck_6x6() {
    // 3 × 170 kW for 24 t: the car cycle's 0–90 km/h acceleration needs ≈ 1.5 MW, so the truck
    // falls behind there by physics (measured ≈ 6 km/h), while the mean stays small.
    full_cycle("truck-6x6", 10.0);
}

#[test]
fn full_cycle_awd_car_with_induction_units() {
    full_cycle("awd-car-induction", 2.0);
}

#[test]
fn full_cycle_awd_car_over_can() {
    // Both units over CAN (DBC-encoded frames to an in-process simulated stand).
    full_cycle("awd-car-can", 2.0);
}

/// An open-loop pedal profile replaces the driver: the car accelerates while the pedal is down,
/// then brakes to a stop, and the recorded pedal follows the profile.
#[test]
fn open_loop_pedal_profile_drives_the_rig() {
    let sb = Sandbox::new("pedal-profile");
    let text = car_config("lockstep", "builtin:accel-brake", 6.0).replace(
        "cycle = \"builtin:accel-brake\"",
        "pedal_profile = [[0, 0, 0], [0.5, 0.6, 0], [3, 0.6, 0], [3.5, 0, 0.8], [6, 0, 0.8]]",
    );
    let summary = sb.run_ok("pedals.toml", &text, Duration::from_secs(60));
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    assert!(summary["distance_m"].as_f64().unwrap() > 5.0, "{summary:#}");
    assert!(
        summary["final_speed_kmh"].as_f64().unwrap().abs() < 0.5,
        "{summary:#}"
    );
    let messages = mcap_messages(&sb.dir.join("out/run.mcap"));
    let states = &by_topic(&messages)[topic::PLANT_STATE];
    let at = |i: usize| serde_json::from_slice::<serde_json::Value>(&states[i]).unwrap();
    assert!((at(2000)["pedal"].as_f64().unwrap() - 0.6).abs() < 1e-9);
    assert!((at(5000)["brake"].as_f64().unwrap() - 0.8).abs() < 1e-9);
}
