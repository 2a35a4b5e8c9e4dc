//! A record from a hilrig recording: an MCAP written here the way the logger lays its files
//! out (JSON messages with JSON Schemas, the `hilrig` metadata with the config text), from a
//! simulated run of the built-in car with the plant's timing: the state of tick k at (k+1)·Δ,
//! the answer consumed at tick c at c·Δ with `tick_echo` = c − 1 (on time), its shaft speed the
//! one the stand measured at c·Δ and its torque the one the plant integrated over tick c.

use crate::common;

use common::*;
use hilrig_identify::{
    IdentifyOptions, Record, ShaftSpeedSource, Tracking, identify, rig_from_recording,
};
use hilrig_ipc_schema::recording::{fields, meta, topic};
use hilrig_ipc_schema::{AxleCommand, AxleFeedback, PlantState};
use hilrig_model::{AxleInput, MAX_AXLES, Vehicle};
use hilrig_report::recording::Recording;
use hilrig_report::testing::{TestRecording, ns};
use std::path::PathBuf;

/// What the synthetic run was: per tick the true sensor torque of each axle.
struct Run {
    bytes: Vec<u8>,
    sensor_nm: Vec<Vec<f64>>,
}

/// `ticks` plant ticks of the car on the known split; `with_config` puts the config text in the
/// metadata; `skip_states` leaves those /plant/state rows out (a hole).
fn synthetic_run(ticks: usize, with_config: bool, skip_states: std::ops::Range<usize>) -> Run {
    let rig = awd_car();
    let dt = 1.0 / rig.rate_hz;
    let mut w = TestRecording::new(1 << 20);
    let state_fields = {
        let f = fields::PLANT_STATE;
        [f.tick, f.time_s, f.speed_mps, f.grade]
    };
    let command_fields = {
        let f = fields::AXLE_COMMAND;
        [f.tick, f.time_s, f.shaft_speed_setpoint_radps]
    };
    let feedback_fields = {
        let f = fields::AXLE_FEEDBACK;
        [
            f.tick_echo,
            f.shaft_speed_radps,
            f.shaft_torque_nm,
            f.consumed_tick,
        ]
    };
    let axles = ["front", "rear"];
    w.channel(topic::PLANT_STATE, &state_fields);
    for axle in axles {
        w.channel(&topic::axle_command(axle), &command_fields);
        w.channel(&topic::axle_feedback(axle), &feedback_fields);
    }
    let config_text = hilrig_config::BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == "awd-car")
        .unwrap()
        .1;
    let mut entries = vec![
        (meta::RIG, "awd-car"),
        (meta::MODE, "lockstep"),
        (meta::RATE_HZ, "1000"),
        (meta::AXLES, "front:front,rear:rear"),
        (meta::CONFIG, "builtin:awd-car"),
    ];
    if with_config {
        entries.push((meta::CONFIG_TEXT, config_text));
    }
    w.metadata(meta::RUN, &entries);

    let mut v = Vehicle::new(rig.vehicle.clone(), 8.0).unwrap();
    let mut inputs = [AxleInput::default(); MAX_AXLES];
    let mut sensor_nm = vec![Vec::new(); 2];
    for k in 0..ticks {
        let before = *v.state();
        let t = peak_split((k as f64 + 0.5) * dt);
        for i in 0..2 {
            inputs[i] = AxleInput {
                shaft_torque_nm: t[i],
                shaft_accel_radps2: 0.0,
                shaft_speed_radps: f64::NAN,
                brake: 0.0,
            };
        }
        v.step_on_route(dt, &rig.route, 0.0, &inputs[..2]);
        let after = v.state();
        for (i, axle) in axles.iter().enumerate() {
            let ju = rig.vehicle.axles[i].unit_inertia_kgm2;
            let sensor = t[i] - ju * after.axles[i].shaft_accel_radps2;
            sensor_nm[i].push(sensor);
            let command = AxleCommand {
                tick: k as u64,
                time_s: after.time_s,
                shaft_speed_setpoint_radps: after.axles[i].shaft_speed_radps,
                ..Default::default()
            };
            let at = ns((k + 1) as f64 * dt);
            w.sample(&topic::axle_command(axle), at, &command, &command_fields);
            if k > 0 {
                // Logged at the start of tick k, which consumed it.
                let answer = AxleFeedback {
                    tick_echo: (k - 1) as u64,
                    shaft_speed_radps: before.axles[i].shaft_speed_radps,
                    shaft_torque_nm: sensor,
                    consumed_tick: k as u64,
                    ..Default::default()
                };
                let at = ns(k as f64 * dt);
                w.sample(&topic::axle_feedback(axle), at, &answer, &feedback_fields);
            }
        }
        if !skip_states.contains(&k) {
            let state = PlantState {
                tick: k as u64,
                time_s: after.time_s,
                speed_mps: after.speed_mps,
                grade: 0.0,
                ..Default::default()
            };
            let at = ns((k + 1) as f64 * dt);
            w.sample(topic::PLANT_STATE, at, &state, &state_fields);
        }
    }
    // The terminal state repeats the last one.
    let last = v.state();
    let state = PlantState {
        tick: (ticks - 1) as u64,
        time_s: last.time_s,
        speed_mps: last.speed_mps,
        grade: 0.0,
        ..Default::default()
    };
    let at = ns(ticks as f64 * dt);
    w.sample(topic::PLANT_STATE, at, &state, &state_fields);
    Run {
        bytes: w.finish(),
        sensor_nm,
    }
}

fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "hilrig-identify-mcap-{}-{name}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// The record's timing and values are the run's: speed at the state times, shaft speeds the
/// model's there, torques the mean of the two ticks around each state time (the torque of tick c
/// placed at (c + ½)·Δ). The identification from the recording (the rig from its config text)
/// tracks the shaft speeds and recovers the torques within the closed-loop tests' shift bound
/// ((Δ + 2/ω_n)·rms(dT/dt), tests/closed_loop.rs).
#[test]
fn a_recording_identifies_like_the_run_it_recorded() {
    let ticks = 10_000;
    let run = synthetic_run(ticks, true, 0..0);
    let path = temp_file("run.mcap", &run.bytes);
    let rec = Recording::open(&path).unwrap();
    let rig = rig_from_recording(&rec).unwrap();
    assert_eq!(rig.name, "awd-car");
    let record = Record::from_recording(&rec).unwrap();
    assert_eq!(
        record.len(),
        ticks,
        "the repeated terminal state is dropped"
    );
    assert!((record.time_s[0] - 0.001).abs() < 1e-12);
    let front = record.axle("front").unwrap();
    let torque = front.shaft_torque_nm.as_ref().unwrap();
    // State time (k+1)·Δ lies between the torques of ticks k and k+1.
    for k in [10, 5000, 9000] {
        let expected = 0.5 * (run.sensor_nm[0][k] + run.sensor_nm[0][k + 1]);
        assert!(
            (torque[k] - expected).abs() < 1e-9,
            "{k}: {} vs {expected}",
            torque[k]
        );
    }
    assert_eq!(Record::from_mcap_file(&path).unwrap(), record);
    // The stands of this run track perfectly: the plant model's shaft speeds (the commands)
    // are the measured ones — but for the last state, whose measurement no tick consumed (the
    // reader holds the one before).
    let model = Record::from_recording_with(&rec, ShaftSpeedSource::PlantModel).unwrap();
    for (a, b) in model.axles.iter().zip(&record.axles) {
        let (wa, wb) = (
            a.shaft_speed_radps.as_ref().unwrap(),
            b.shaft_speed_radps.as_ref().unwrap(),
        );
        let n = wa.len() - 1;
        let at = (0..n)
            .max_by(|&i, &j| (wa[i] - wb[i]).abs().total_cmp(&(wa[j] - wb[j]).abs()))
            .unwrap();
        let d = (wa[at] - wb[at]).abs();
        assert!(
            d < 1e-9,
            "{}: {d} at {at} of {n}: {:?} vs {:?}",
            a.id,
            &wa[at.saturating_sub(2)..(at + 2).min(n)],
            &wb[at.saturating_sub(2)..(at + 2).min(n)]
        );
    }

    let id = identify(&rig, &record, &IdentifyOptions::default()).unwrap();
    assert_eq!(id.tracking, Tracking::ShaftSpeeds);
    println!(
        "speed tracking {:.5} m/s ({:.4} %)",
        id.speed_tracking.rms_error_mps, id.speed_tracking.rms_error_pct
    );
    assert!(id.speed_tracking.rms_error_pct < 0.05);
    let dt = 1.0 / rig.rate_hz;
    for (i, a) in id.axles.iter().enumerate() {
        let truth = a.true_shaft_torque_nm.as_ref().unwrap();
        let (fz_min, _) = min_max(&a.fz_n);
        let bound = (dt + 2.0 / wheel_tyre_mode_radps(&rig, i, fz_min)) * rms_rate(truth, dt);
        let e = a.torque_error.unwrap();
        println!(
            "{}: {:.3} N·m RMS ({:.3} % of peak), bound {:.3} N·m",
            a.id,
            e.rms_error_nm,
            e.rms_error_pct_of_peak.unwrap(),
            bound
        );
        assert!(e.rms_error_nm <= bound);
    }
    let summary = id.summary_json();
    assert_eq!(summary["tracking"], "shaft_speeds");
    assert_eq!(summary["axles"][1]["id"], "rear");
    assert!(
        summary["axles"][0]["torque_error"]["rms_error_pct_of_peak"]
            .as_f64()
            .unwrap()
            < 1.0
    );
    let _ = std::fs::remove_dir_all(path.parent().unwrap());
}

#[test]
fn a_recording_without_config_or_with_a_hole_is_refused_by_name() {
    let run = synthetic_run(200, false, 100..120);
    let path = temp_file("holed.mcap", &run.bytes);
    let rec = Recording::open(&path).unwrap();
    let e = rig_from_recording(&rec).unwrap_err().to_string();
    assert!(
        e.contains("holed.mcap") && e.contains("no config text"),
        "{e}"
    );
    let e = Record::from_recording(&rec).unwrap_err().to_string();
    assert!(
        e.contains("holed.mcap") && e.contains("sample 100") && e.contains("gap of 0.021 s"),
        "{e}"
    );
    let e = Record::from_mcap_file(&path.with_extension("missing"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("holed.missing"), "{e}");
    let _ = std::fs::remove_dir_all(path.parent().unwrap());
}
