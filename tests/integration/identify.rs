//! `hilrig identify` on a run recorded by hilrig with simulated units, where the true shaft
//! torques are known (they are in the recording): the duplicate, tracking the record, recovers
//! each axle's torque.
//!
//! The run: the AWD car on open-loop pedals (0.3 for 3 s, then 0.1), no friction brake, below
//! both units' base speed — so each unit delivers pedal × its peak torque and the split is
//! known exactly (300 : 350 N·m, what `--tracking speed` assumes by default).
//!
//! Tolerances, as % of each unit's peak torque, RMS over the run:
//! - speed only: 0.5 %. The duplicate's torque trails the true one by about one step plus the
//!   tracking loop's settling through the wheel–tyre mode, ≈ 15 ms; times the pedal ramps'
//!   torque rate (0.3·350 N·m in 1 s) that is ≈ 1.6 N·m ≈ 0.45 % of peak while a ramp lasts,
//!   less over the whole run (measured: 0.03 %).
//! - speed and each axle's shaft speed (the plant's commanded ones, the default): 1 %.
//!
//! And on the built-in rigs' own default cycles, friction braking included: the duplicate
//! brakes as the recorded brake pedal says, and recovers every axle's torque within 1 % of peak
//! over the whole cycle, from the MCAP and from a CSV with a `brake` column alike; a CSV
//! without one is identified with the documented warning.

use crate::harness::*;
use std::time::Duration;

#[test]
fn identify_recovers_each_axles_torque_from_a_hilrig_recording() {
    let sb = Sandbox::new("identify");
    let text = car_config("lockstep", "builtin:accel-brake", 8.0).replace(
        "cycle = \"builtin:accel-brake\"",
        "pedal_profile = [[0, 0, 0], [1, 0.3, 0], [4, 0.3, 0], [5, 0.1, 0], [8, 0.1, 0]]",
    );
    let summary = sb.run_ok("car.toml", &text, Duration::from_secs(60));
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    let run = sb.dir.join("out/run.mcap");
    let config = sb.dir.join("car.toml");
    for (tracking, tolerance_pct) in [("speed", 0.5), ("shaft-speeds", 1.0)] {
        let out = sb.dir.join(format!("id-{tracking}"));
        let result = sb.run(
            &[
                "identify",
                config.to_str().unwrap(),
                "--record",
                run.to_str().unwrap(),
                "--tracking",
                tracking,
                "--out",
                out.to_str().unwrap(),
            ],
            Duration::from_secs(60),
        );
        assert_eq!(result.status.code(), Some(0), "{}", describe(&result));
        let id = read_json(&out.join("identify.json"));
        assert!(out.join("identified.csv").is_file());
        for axle in id["axles"].as_array().unwrap() {
            let pct = axle["torque_error"]["rms_error_pct_of_peak"]
                .as_f64()
                .unwrap();
            eprintln!(
                "{tracking}: axle {}: torque error {pct:.3} % of peak rms (tolerance {tolerance_pct} %)",
                axle["id"]
            );
            assert!(pct < tolerance_pct, "{tracking}: {axle:#}");
        }
        let speed_pct = id["speed_tracking"]["rms_error_pct"].as_f64().unwrap();
        assert!(
            speed_pct < 0.5,
            "{tracking}: speed tracked to {speed_pct} %"
        );
    }
    // A CSV without a speed column is refused with the header named (exit 2).
    let bad = sb.write("bad.csv", "\u{feff}time [s],pressure [bar]\n0,1\n1,1\n");
    let refused = sb.run(
        &[
            "identify",
            config.to_str().unwrap(),
            "--record",
            bad.to_str().unwrap(),
        ],
        Duration::from_secs(30),
    );
    assert_eq!(refused.status.code(), Some(2), "{}", describe(&refused));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("bad.csv"));
    sb.assert_no_ipc_leftovers();
}

/// `hilrig identify RIG --record RUN` and its `identify.json`.
fn identify(
    sb: &Sandbox,
    rig: &str,
    record: &std::path::Path,
    out: &str,
) -> (String, serde_json::Value) {
    let out = sb.dir.join(out);
    let args = [
        "identify",
        rig,
        "--record",
        record.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let result = sb.run(&args, Duration::from_secs(120));
    assert_eq!(result.status.code(), Some(0), "{}", describe(&result));
    (
        String::from_utf8_lossy(&result.stdout).to_string(),
        read_json(&out.join("identify.json")),
    )
}

/// Every axle's torque error, % of peak RMS over the whole record.
fn errors_pct(id: &serde_json::Value) -> Vec<f64> {
    id["axles"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|a| a["torque_error"]["rms_error_pct_of_peak"].as_f64())
        .collect()
}

#[test]
fn identify_recovers_the_default_cycles_torques_with_friction_braking() {
    let sb = Sandbox::new("identify-cycles");
    for rig in ["awd-car", "truck-6x6"] {
        let out = format!("run-{rig}");
        let run = sb.run(
            &["run", &format!("builtin:{rig}"), "--out", &out],
            Duration::from_secs(120),
        );
        assert_eq!(run.status.code(), Some(0), "{}", describe(&run));
        let record = sb.dir.join(&out).join("run.mcap");
        let (_, id) = identify(
            &sb,
            &format!("builtin:{rig}"),
            &record,
            &format!("id-{rig}"),
        );
        assert_eq!(id["brakes"], "from record");
        let pct = errors_pct(&id);
        eprintln!("{rig}: torque errors {pct:.3?} % of peak rms over the 190 s cycle");
        assert!(
            !pct.is_empty() && pct.iter().all(|p| *p < 1.0),
            "{rig}: {pct:?}"
        );
        for axle in id["axles"].as_array().unwrap() {
            let phases = axle["torque_error_by_phase"].as_object().unwrap();
            for phase in ["driving", "braking", "standstill"] {
                assert!(
                    phases[phase]["rms_error_pct_of_peak"].as_f64().unwrap() < 1.0,
                    "{axle:#}"
                );
            }
        }
    }
    // The car's record as a CSV: with its brake column it is identified as the MCAP is;
    // without, with the warning, and the friction braking lands on the units.
    let messages = mcap_messages(&sb.dir.join("run-awd-car/run.mcap"));
    let states = topic_json(&messages, "/plant/state");
    let by_tick = |topic: &str, tick: &str, field: &str| -> std::collections::BTreeMap<u64, f64> {
        topic_json(&messages, topic)
            .iter()
            .map(|m| (m[tick].as_u64().unwrap(), m[field].as_f64().unwrap()))
            .collect()
    };
    let setpoint = "shaft_speed_setpoint_radps";
    let (wf, wr) = (
        by_tick("/axle/front/command", "tick", setpoint),
        by_tick("/axle/rear/command", "tick", setpoint),
    );
    let (tf, tr) = (
        by_tick("/axle/front/feedback", "consumed_tick", "shaft_torque_nm"),
        by_tick("/axle/rear/feedback", "consumed_tick", "shaft_torque_nm"),
    );
    let header = "time [s],speed [m/s],grade,shaft_speed_front [rad/s],shaft_speed_rear [rad/s],\
                  shaft_torque_front [N·m],shaft_torque_rear [N·m]";
    let (mut with, mut without) = (format!("{header},brake\n"), format!("{header}\n"));
    for s in &states {
        let n = |k: &str| s[k].as_f64().unwrap();
        let k = s["tick"].as_u64().unwrap();
        let (Some(a), Some(b), Some(c), Some(d)) = (wf.get(&k), wr.get(&k), tf.get(&k), tr.get(&k))
        else {
            continue;
        };
        // A CSV record is of forward driving: the standstill's creep (tens of µm/s) is 0.
        let row = format!(
            "{},{},{},{a},{b},{c},{d}",
            n("time_s"),
            n("speed_mps").max(0.0),
            n("grade")
        );
        with.push_str(&format!("{row},{}\n", n("brake")));
        without.push_str(&format!("{row}\n"));
    }
    let with = sb.write("with-brake.csv", &with);
    let without = sb.write("without-brake.csv", &without);
    let (said, id) = identify(&sb, "builtin:awd-car", &with, "id-csv");
    assert_eq!(id["brakes"], "from record", "{said}");
    let pct = errors_pct(&id);
    eprintln!("awd-car from a CSV with its brake column: {pct:.3?} % of peak rms");
    assert!(pct.len() == 2 && pct.iter().all(|p| *p < 1.0), "{pct:?}");
    let (said, id) = identify(&sb, "builtin:awd-car", &without, "id-csv-nobrake");
    assert_eq!(
        id["brakes"],
        "unknown: identified torque includes friction braking"
    );
    assert!(
        said.contains("warning: the record has no brake pedal"),
        "{said}"
    );
    sb.assert_no_ipc_leftovers();
}
