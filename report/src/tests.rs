//! Tests on small recordings written here with the `mcap` crate, laid out as the logger lays
//! its files out (JSON messages, JSON Schemas, `hilrig` metadata), with figures small enough to
//! compute by hand.

use crate::csv;
use crate::energy;
use crate::html;
use crate::metrics;
use crate::recording::{FileEnd, OpenError, Recording};
use crate::testing::{TestRecording, ns};
use hilrig_ipc_schema::recording::Recorded;
use hilrig_ipc_schema::recording::{fields, json, meta, topic};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, FixedStr, PlantEnergy, PlantState, PlantTiming, RigStatus,
};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// 10 Hz: Δt = 0.1 s.
const RATE_HZ: f64 = 10.0;

/// A config the recording can carry: the built-in car starting at 36 km/h (10 m/s) on the
/// accel-brake cycle (longer than the 0.4 s recorded).
fn config_text() -> String {
    let base = hilrig_config::BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == "awd-car")
        .unwrap()
        .1;
    let text = base
        .replace(
            "cycle = \"builtin:hilrig-default\"",
            "cycle = \"builtin:accel-brake\"",
        )
        .replace("initial_speed_kmh = 0.0", "initial_speed_kmh = 36");
    assert!(text.contains("initial_speed_kmh = 36"));
    assert!(hilrig_config::parse(&text, "t", None).is_ok());
    text
}

/// Four ticks at 10 Hz of a two-axle rig: `front` driven by unit `fu`, `rear` undriven. The
/// rig faults at 0.3 s. With `config`, the metadata carries a config text.
fn synthetic(config: bool) -> Vec<u8> {
    synthetic_with(config, None)
}

/// What `/plant/energy` a synthetic recording holds.
#[derive(Clone, Copy, PartialEq)]
enum EnergyData {
    /// The channel, as a rig without `[energy]` leaves it: no message.
    Empty,
    /// The genset and brake resistor of `truck_6x6` (the config, with `config`, says so).
    Diesel,
    /// Also a storage, with a state of charge.
    Hybrid,
}

/// The [`config_text`] with `[energy]` equipment (`preset`).
fn energy_config_text(preset: &str) -> String {
    let text = format!("{}\n[energy]\npreset = \"{preset}\"\n", config_text());
    let rig = hilrig_config::parse(&text, "t", None).unwrap();
    assert!(rig.energy.is_some());
    text
}

/// Books of the synthetic DC circuit's sample at tick `k` (cumulative: the earlier samples'
/// are smaller, only the last one counts). Those of the last (tick 3), J: fuel 2 kWh, delivered
/// 0.7 kWh, recuperated 0.1 kWh, stored −1800 J, nothing unserved, and the dissipation that
/// leaves a residual of exactly 36 J.
fn books(k: usize, e: PlantEnergy) -> PlantEnergy {
    let at = |last_j: f64| last_j * (k + 1) as f64 / 4.0;
    PlantEnergy {
        fuel_j: at(7.2e6),
        delivered_j: at(2.52e6),
        recuperated_j: at(0.36e6),
        stored_j: at(-1800.0),
        dissipated_j: at(5_041_764.0),
        unserved_j: at(0.0),
        ..e
    }
}

/// As [`synthetic`], with `/plant/energy` as `energy` says (`None`: no such topic at all, as in
/// a recording of an older logger).
fn synthetic_with(config: bool, energy: Option<EnergyData>) -> Vec<u8> {
    let mut w = TestRecording::new(1 << 20);
    let (state_f, cmd_f, fb_f) = (
        fields::PLANT_STATE,
        fields::AXLE_COMMAND,
        fields::AXLE_FEEDBACK,
    );
    let state_fields = [
        state_f.tick,
        state_f.time_s,
        state_f.rig_state,
        state_f.speed_mps,
        state_f.distance_m,
        state_f.accel_mps2,
        state_f.pedal,
        state_f.brake,
        state_f.target_speed_mps,
        state_f.deadline_misses,
        state_f.late_feedback,
    ];
    w.channel(topic::PLANT_STATE, &state_fields);
    w.channel(topic::RIG_STATUS, RigStatus::FIELDS);
    w.channel(topic::PLANT_TIMING, PlantTiming::FIELDS);
    let command_fields = [
        cmd_f.tick,
        cmd_f.time_s,
        cmd_f.rig_state,
        cmd_f.shaft_speed_setpoint_radps,
        cmd_f.omega_radps,
        cmd_f.slip,
        cmd_f.fz_n,
        cmd_f.brake_torque_nm,
    ];
    let (front, rear) = (topic::axle_command("front"), topic::axle_command("rear"));
    w.channel(&front, &command_fields);
    w.channel(&rear, &command_fields);
    let front_feedback = topic::axle_feedback("front");
    let feedback_fields = [
        fb_f.tick_echo,
        fb_f.shaft_speed_radps,
        fb_f.shaft_torque_nm,
        fb_f.consumed_tick,
    ];
    w.channel(&front_feedback, &feedback_fields);
    if let Some(data) = energy {
        w.channel(topic::PLANT_ENERGY, PlantEnergy::FIELDS);
        if data != EnergyData::Empty {
            let voltage = [750.0, 745.5, 760.0, 752.0];
            let genset = [50e3, 80e3, 60e3, 10e3];
            let storage = if data == EnergyData::Hybrid {
                [0.0, 20e3, -30e3, -5e3]
            } else {
                [0.0; 4]
            };
            let soc = if data == EnergyData::Hybrid {
                [0.6, 0.59, 0.6, 0.61]
            } else {
                [f64::NAN; 4]
            };
            let resistor = [0.0, 0.0, 1000.0, 500.0];
            let units = [[40e3, 10e3], [70e3, 25e3], [-20e3, -15e3], [5e3, 2.5e3]];
            let motoring = [1.0, 0.8, 1.0, 1.0];
            let generating = [1.0, 1.0, 1.0, 0.5];
            for k in 0..4 {
                let t = (k + 1) as f64 / RATE_HZ;
                let mut unit_power_w = [0.0; hilrig_ipc_schema::MAX_AXLES];
                unit_power_w[..2].copy_from_slice(&units[k]);
                let sample = PlantEnergy {
                    tick: k as u64,
                    time_s: t,
                    dc_link_voltage_v: voltage[k],
                    genset_command_w: genset[k] * 1.1,
                    genset_power_w: genset[k],
                    fuel_power_w: genset[k] * 2.5,
                    storage_power_w: storage[k],
                    storage_soc: soc[k],
                    brake_resistor_power_w: resistor[k],
                    units_power_w: units[k][0] + units[k][1],
                    unit_power_w,
                    motoring_scale: motoring[k],
                    generating_scale: generating[k],
                    ..Default::default()
                };
                w.sample(
                    topic::PLANT_ENERGY,
                    ns(t),
                    &books(k, sample),
                    PlantEnergy::FIELDS,
                );
            }
        }
    }
    let text = match energy {
        Some(EnergyData::Hybrid) => energy_config_text("truck_6x6_hybrid"),
        Some(EnergyData::Diesel) => energy_config_text("truck_6x6"),
        _ => config_text(),
    };
    let mut entries = vec![
        (meta::RIG, "synth"),
        (meta::MODE, "lockstep"),
        (meta::RATE_HZ, "10"),
        (meta::AXLES, "front:fu,rear:"),
        (meta::CONFIG_HASH, "0123456789abcdef"),
        (meta::SOFTWARE_VERSION, "hilrig test"),
        (meta::START_TIME_UNIX_S, "1700000000.5"),
    ];
    if config {
        entries.push((meta::CONFIG_TEXT, &text));
    }
    w.metadata(meta::RUN, &entries);

    let status = |state: u32, fault_count: u32, tick: u64, time_s: f64, reason: &str| RigStatus {
        state,
        fault_count,
        tick,
        time_s,
        reason: FixedStr::new_truncated(reason),
    };
    w.sample(
        topic::RIG_STATUS,
        0,
        &status(2, 0, 0, 0.0, "running"),
        RigStatus::FIELDS,
    );
    let speed = [10.5, 11.0, 11.0, 10.0];
    let accel = [5.0, 5.0, 0.0, -10.0];
    let target = [9.5, 10.5, 12.0, 11.0];
    let misses = [0, 0, 1, 3];
    let late = [0, 1, 1, 2];
    let torque = [100.0, 50.0, -20.0, -40.0];
    let shaft = [10.0, 20.0, 20.0, 10.0];
    let brake = [0.0, 0.0, 100.0, 200.0];
    let omega = [30.0, 30.0, -30.0, 20.0];
    let slip = [0.01, -0.05, 0.02, 0.0];
    for k in 0..4 {
        let t = (k + 1) as f64 / RATE_HZ;
        let state = PlantState {
            tick: k as u64,
            time_s: t,
            rig_state: 2,
            speed_mps: speed[k],
            distance_m: k as f64,
            accel_mps2: accel[k],
            pedal: 0.5,
            brake: f64::NAN,
            target_speed_mps: target[k],
            deadline_misses: misses[k],
            late_feedback: late[k],
            ..Default::default()
        };
        w.sample(topic::PLANT_STATE, ns(t), &state, &state_fields);
        for axle in [&front, &rear] {
            let command = AxleCommand {
                tick: k as u64,
                time_s: t,
                rig_state: 2,
                shaft_speed_setpoint_radps: shaft[k],
                omega_radps: omega[k],
                slip: slip[k],
                fz_n: 5000.0,
                brake_torque_nm: if *axle == front { brake[k] } else { 0.0 },
                ..Default::default()
            };
            w.sample(axle, ns(t), &command, &command_fields);
        }
        let answer = AxleFeedback {
            tick_echo: k as u64,
            shaft_speed_radps: shaft[k],
            shaft_torque_nm: torque[k],
            consumed_tick: (k + 1) as u64,
            ..Default::default()
        };
        w.sample(&front_feedback, ns(t), &answer, &feedback_fields);
        if k == 2 {
            let fault = status(5, 1, 2, 0.3, "unit \"fu\" left the rig (fault, watchdog)");
            w.sample(topic::RIG_STATUS, ns(t), &fault, RigStatus::FIELDS);
            // Two units' late answers: shorter than the logger's array of every unit index.
            w.message(
                topic::PLANT_TIMING,
                ns(t),
                r#"{"tick":2,"time_s":0.3,"deadline_misses":1,"late_feedback":[1,0],"wake_lateness_max_ns":1500,"compute_max_ns":800,"round_trip_max_ns":2500}"#,
            );
        }
    }
    // The terminal command repeats the last tick, stopped: not counted in the brake energy.
    let terminal = AxleCommand {
        tick: 4,
        time_s: 0.4,
        rig_state: 5,
        shaft_speed_setpoint_radps: 10.0,
        omega_radps: 20.0,
        slip: 0.9,
        fz_n: 5000.0,
        brake_torque_nm: 500.0,
        ..Default::default()
    };
    w.sample(&front, ns(0.4), &terminal, &command_fields);
    w.metadata(
        meta::DROPPED,
        &[(topic::PLANT_STATE, "0"), (front_feedback.as_str(), "2")],
    );
    w.finish()
}

fn open(bytes: &[u8]) -> Recording {
    Recording::from_bytes(Path::new("synthetic.mcap"), bytes).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

fn temp_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("hilrig-report-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn tables_hold_every_message_with_units_and_metadata() {
    let rec = open(&synthetic(true));
    assert_eq!(rec.end, FileEnd::Complete);
    let state = rec.table(topic::PLANT_STATE).unwrap();
    assert_eq!(state.len(), 4);
    assert_eq!(
        state.numbers("speed_mps").unwrap(),
        [10.5, 11.0, 11.0, 10.0]
    );
    assert!(state.numbers("brake").unwrap().iter().all(|b| b.is_nan()));
    assert_eq!(state.column("speed_mps").unwrap().unit, Some("m/s"));
    assert_eq!(state.column("pedal").unwrap().unit, None);
    assert_eq!(
        state.log_time_ns,
        [100_000_000, 200_000_000, 300_000_000, 400_000_000]
    );
    assert_eq!(rec.table(&topic::axle_command("front")).unwrap().len(), 5);
    let timing = rec.table(topic::PLANT_TIMING).unwrap();
    assert_eq!(timing.numbers("late_feedback_0").unwrap(), [1.0]);
    assert_eq!(timing.numbers("late_feedback_1").unwrap(), [0.0]);
    assert_eq!(rec.info.rig.as_deref(), Some("synth"));
    assert_eq!(rec.info.rate_hz, Some(10.0));
    assert_eq!(rec.info.axles.len(), 2);
    assert_eq!(rec.info.axles[0].unit.as_deref(), Some("fu"));
    assert_eq!(rec.info.axles[1].unit, None);
    assert_eq!(rec.period_s(), Some(0.1));
    let dropped = rec.dropped.as_ref().unwrap();
    assert_eq!(dropped[&topic::axle_feedback("front")], 2);
}

#[test]
fn metrics_match_hand_computed_values() {
    // Speed at each tick's start: 10 (initial, from the config), 10.5, 11, 11; targets 9.5,
    // 10.5, 12, 11 → errors 0.5, 0, −1, 0 m/s = 1.8, 0, −3.6, 0 km/h.
    for with_config in [true, false] {
        let rec = open(&synthetic(with_config));
        let m = metrics::compute(&rec);
        let e = m.speed_error.as_ref().unwrap();
        assert_eq!(e.samples, 4);
        assert!(close(e.mean_abs_kmh, (1.8 + 3.6) / 4.0), "{e:?}");
        assert!(close(
            e.rms_kmh,
            ((1.8f64.powi(2) + 3.6f64.powi(2)) / 4.0).sqrt()
        ));
        assert!(close(e.max_abs_kmh, 3.6));
        assert!(close(e.max_at_s, 0.2));
        if with_config {
            assert!(e.window.contains("accel-brake"), "{}", e.window);
        } else {
            // The initial speed comes from the first state less one step of acceleration.
            assert!(e.window.contains("every tick"), "{}", e.window);
        }
        // Front shaft: P = 1000, 1000, −400 W for 0.1 s each in the steps of ticks 1, 2, 3;
        // the answer to tick 3 (consumed_tick 4) came after the last step and counts nothing.
        let front = &m.axles[0];
        assert_eq!(front.axle, "front");
        assert!(close(front.driving_kwh.unwrap(), 200.0 / 3.6e6));
        assert!(close(front.braking_kwh.unwrap(), -40.0 / 3.6e6));
        // Friction brake: (100·30 + 200·20) N·m·rad/s · 0.1 s; the stopped row is left out.
        assert!(close(front.friction_brake_kwh.unwrap(), 700.0 / 3.6e6));
        assert!(close(front.peak_torque_nm.unwrap(), 100.0));
        assert!(close(front.peak_slip.unwrap(), 0.05));
        assert_eq!(front.feedback_samples, 4);
        let rear = &m.axles[1];
        assert_eq!(rear.driving_kwh, None);
        assert_eq!(rear.friction_brake_kwh, Some(0.0));
        // Timing and faults.
        assert_eq!(m.timing.missed_periods, Some(3));
        assert_eq!(m.timing.late_answers, Some(2));
        assert!(close(m.timing.wake_lateness_max_us.unwrap(), 1.5));
        assert_eq!(m.faults.len(), 1);
        assert!(close(m.faults[0].time_s, 0.3));
        assert!(m.faults[0].reason.contains("\"fu\""));
        assert_eq!(m.status.len(), 2);
        assert_eq!(m.ticks, 4);
        assert!(close(m.sim_time_s, 0.4));
    }
}

#[test]
fn csv_export_writes_one_quoted_file_per_topic() {
    let rec = open(&synthetic(true));
    let dir = temp_dir("csv");
    let files = csv::export(&rec, &dir).unwrap();
    assert_eq!(files.len(), 6);
    let state = std::fs::read_to_string(dir.join("plant_state.csv")).unwrap();
    let lines: Vec<&str> = state.lines().collect();
    assert_eq!(
        lines[0],
        "time [s],tick,rig_state,speed [m/s],distance [m],accel [m/s²],pedal,brake,\
         target_speed [m/s],deadline_misses,late_feedback"
    );
    assert_eq!(lines.len(), 5);
    assert_eq!(lines[1], "0.1,0,2,10.5,0,5,0.5,,9.5,0,0");
    let status = std::fs::read_to_string(dir.join("rig_status.csv")).unwrap();
    assert!(
        status.contains("0.3,5,1,2,\"unit \"\"fu\"\" left the rig (fault, watchdog)\"\n"),
        "{status}"
    );
    let timing = std::fs::read_to_string(dir.join("plant_timing.csv")).unwrap();
    assert!(timing.starts_with(
        "time [s],tick,deadline_misses,wake_lateness_max [ns],compute_max [ns],\
         round_trip_max [ns],late_feedback_0,late_feedback_1\n"
    ));
    let feedback = std::fs::read_to_string(dir.join("axle_front_feedback.csv")).unwrap();
    assert!(feedback.starts_with("time [s],tick_echo,shaft_speed [rad/s],shaft_torque [N·m]"));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metadata.json")).unwrap()).unwrap();
    assert_eq!(meta["metadata"]["hilrig"]["rig"], "synth");
    assert_eq!(meta["complete"], true);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn truncated_file_keeps_every_complete_chunk() {
    // Many small chunks, then the file cut as a killed logger leaves it.
    let mut w = TestRecording::new(2048);
    let f = fields::PLANT_STATE;
    w.channel(topic::PLANT_STATE, &[f.tick, f.speed_mps]);
    w.metadata(meta::RUN, &[(meta::RIG, "cut"), (meta::RATE_HZ, "1000")]);
    let n = 5000;
    for k in 0..n {
        let t = (k + 1) as f64 * 1e-3;
        let state = PlantState {
            tick: k as u64,
            speed_mps: k as f64 * 0.5,
            ..Default::default()
        };
        w.sample(topic::PLANT_STATE, ns(t), &state, &[f.tick, f.speed_mps]);
    }
    let full = w.finish();
    let whole = open(&full);
    assert_eq!(whole.table(topic::PLANT_STATE).unwrap().len(), n);
    for fraction in [0.3, 0.5, 0.9] {
        let cut = &full[..(full.len() as f64 * fraction) as usize];
        let rec = open(cut);
        assert!(rec.truncated(), "cut at {fraction}");
        let FileEnd::Truncated { reason, at_byte } = &rec.end else {
            unreachable!()
        };
        assert!(reason.contains("the file ends inside"), "{reason}");
        assert!(*at_byte < cut.len() as u64, "{at_byte}");
        let state = rec.table(topic::PLANT_STATE).unwrap();
        assert!(!state.is_empty() && state.len() < n, "{} rows", state.len());
        // What is read is exactly the start of the recording.
        let ticks = state.numbers("tick").unwrap();
        assert!(ticks.iter().enumerate().all(|(i, &t)| t == i as f64));
        assert_eq!(rec.info.rig.as_deref(), Some("cut"));
        assert_eq!(rec.dropped, None);
        // Every stage still works on it.
        let m = metrics::compute(&rec);
        assert_eq!(m.ticks, state.len());
        let page = html::render(&rec, &m);
        assert!(page.contains("Truncated recording"));
    }
    // Cut inside the first record: not readable as MCAP.
    let e = Recording::from_bytes(Path::new("cut.mcap"), &full[..12]).unwrap_err();
    assert!(
        matches!(e, OpenError::NotMcap { .. } | OpenError::NotHilrig { .. }),
        "{e}"
    );
}

#[test]
fn foreign_mcap_is_refused_and_other_encodings_are_skipped() {
    let mut w = TestRecording::new(1 << 16);
    w.foreign_channel(
        "/camera",
        "Image",
        r#"{"type":"object","properties":{"width":{"type":"integer"}}}"#,
    );
    w.message("/camera", ns(0.1), r#"{"width":640}"#);
    let bytes = w.finish();
    let e = Recording::from_bytes(Path::new("/data/foreign.mcap"), &bytes).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, OpenError::NotHilrig { .. }), "{text}");
    assert!(
        text.contains("/data/foreign.mcap") && text.contains("/camera"),
        "{text}"
    );

    // A hilrig recording with an extra protobuf channel and a message that is not JSON.
    let mut out = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
    let sid = out.add_schema("x", "protobuf", b"\x01").unwrap();
    let proto = out
        .add_channel(sid, "/proto", "protobuf", &BTreeMap::new())
        .unwrap();
    let sid = out.add_schema("s", json::SCHEMA_ENCODING, b"{}").unwrap();
    let state = out
        .add_channel(
            sid,
            topic::PLANT_STATE,
            json::MESSAGE_ENCODING,
            &BTreeMap::new(),
        )
        .unwrap();
    for (channel, data) in [
        (proto, &b"\x08\x01"[..]),
        (state, br#"{"tick":0,"speed_mps":1}"#),
        (state, b"not json"),
        (state, b"[1,2]"),
    ] {
        out.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: 0,
                log_time: 1,
                publish_time: 1,
            },
            data,
        )
        .unwrap();
    }
    out.finish().unwrap();
    let rec = open(&out.into_inner().into_inner());
    assert_eq!(rec.table(topic::PLANT_STATE).unwrap().len(), 1);
    assert_eq!(rec.table(topic::PLANT_STATE).unwrap().undecodable, 2);
    assert!(rec.table("/proto").is_none());
    assert!(
        rec.notes.iter().any(|n| n.contains("/proto")),
        "{:?}",
        rec.notes
    );
    // The report still renders without metadata, axles or a config.
    let m = metrics::compute(&rec);
    let page = html::render(&rec, &m);
    assert!(page.contains("data-plot=\"speed\""));
}

#[test]
fn report_page_is_self_contained_with_every_plot() {
    let rec = open(&synthetic(true));
    let m = metrics::compute(&rec);
    let page = html::render(&rec, &m);
    // Nothing loaded from anywhere.
    for needle in ["src=", "href=", "http://", "https://", "@import", "url("] {
        let hits: Vec<_> = page.match_indices(needle).collect();
        // The SVG namespace is an identifier, not a load.
        let loads = hits
            .iter()
            .filter(|(i, _)| !page[*i..].starts_with("http://www.w3.org/2000/svg"))
            .count();
        assert_eq!(loads, 0, "page refers to something outside: {needle}");
    }
    let ids = html::plot_ids(&rec);
    assert_eq!(
        ids,
        [
            "speed",
            "speed-error",
            "shaft-speed-front",
            "shaft-torque",
            "wheel-slip",
            "normal-load",
            "pedals",
            "loop-timing",
            "loop-timing-maxima"
        ]
    );
    for id in &ids {
        assert!(page.contains(&format!("data-plot=\"{id}\"")), "{id}");
    }
    assert!(page.contains("id=\"render-check\""));
    assert!(page.contains("unit &quot;fu&quot; left the rig"));
    assert!(page.contains("2023-11-14 22:13:20 UTC"));
    assert!(page.contains("<b>fault</b>"));
    assert!(page.contains("lost 2 samples"));
}

/// The plots a recording without `[energy]` shows, in page order.
const BASE_PLOTS: [&str; 9] = [
    "speed",
    "speed-error",
    "shaft-speed-front",
    "shaft-torque",
    "wheel-slip",
    "normal-load",
    "pedals",
    "loop-timing",
    "loop-timing-maxima",
];

#[test]
fn energy_section_has_the_balance_of_the_last_sample_and_the_circuit_plots() {
    let rec = open(&synthetic_with(true, Some(EnergyData::Diesel)));
    let table = rec.table(topic::PLANT_ENERGY).unwrap();
    assert_eq!(table.len(), 4);
    // The array's elements are columns with the array's unit.
    assert_eq!(table.numbers("unit_power_w_1").unwrap()[1], 25e3);
    assert_eq!(table.column("unit_power_w_1").unwrap().unit, Some("W"));
    assert_eq!(table.column("dc_link_voltage_v").unwrap().unit, Some("V"));
    assert!(
        table
            .numbers("storage_soc")
            .unwrap()
            .iter()
            .all(|x| x.is_nan())
    );

    let m = metrics::compute(&rec);
    let e = m.energy.as_ref().expect("energy metrics");
    assert_eq!(e.samples, 4);
    assert_eq!(e.last_tick, Some(3));
    assert!(close(e.last_time_s, 0.4));
    assert!(close(e.fuel_kwh.unwrap(), 2.0), "{e:?}");
    assert!(close(
        e.fuel_kg.unwrap(),
        7.2e6 / hilrig_model::energy::DIESEL_LOWER_HEATING_VALUE_J_PER_KG
    ));
    assert!(close(e.delivered_kwh.unwrap(), 0.7));
    assert!(close(e.recuperated_kwh.unwrap(), 0.1));
    assert!(close(e.stored_kwh.unwrap(), -1800.0 / 3.6e6));
    assert!(close(e.dissipated_kwh.unwrap(), 5_041_764.0 / 3.6e6));
    assert_eq!(e.unserved_kwh, Some(0.0));
    // fuel + recuperated + unserved − (delivered + stored + dissipated), of the last sample.
    assert_eq!(e.residual_j, Some(36.0));
    assert!(close(
        e.residual_percent_of_delivered.unwrap(),
        100.0 * 36.0 / 2.52e6
    ));
    assert_eq!(
        (e.voltage_min_v, e.voltage_max_v),
        (Some(745.5), Some(760.0))
    );
    assert_eq!(
        (e.motoring_limited_samples, e.generating_limited_samples),
        (1, 1)
    );
    let limits = e.limits.expect("limits from the recorded config");
    assert_eq!(
        (
            limits.min_voltage_v,
            limits.nominal_voltage_v,
            limits.max_voltage_v
        ),
        (600.0, 750.0, 900.0)
    );
    assert_eq!(limits.chopper_threshold_v, Some(820.0));

    // The page: the section, its table and its plots (no storage: no charge plot).
    let page = html::render(&rec, &m);
    let ids = html::plot_ids(&rec);
    let mut expected: Vec<&str> = BASE_PLOTS.to_vec();
    expected.extend([
        "dc-link-voltage",
        "dc-power",
        "unit-electrical-power",
        "power-flow-scale",
    ]);
    assert_eq!(ids, expected);
    for id in &ids {
        assert!(page.contains(&format!("data-plot=\"{id}\"")), "{id}");
    }
    let start = page.find("<h2 id=\"dc-energy\">").expect("energy section");
    let section = &page[start..page[start..].find("<h2 id=\"status\">").unwrap() + start];
    for (name, value) in [
        ("fuel [kWh]", "2.000"),
        ("fuel [kg]", &crate::html::fmt_sig(e.fuel_kg.unwrap(), 4)),
        ("delivered to the units [kWh]", "0.7000"),
        ("recuperated from the units [kWh]", "0.1000"),
        ("unserved (drawn from an empty link) [kWh]", "0"),
        ("balance residual [J]", "36.00"),
        ("balance residual [% of delivered]", "0.00143"),
    ] {
        let cell = format!("<tr><th>{name}</th><td class=\"n\">{value}</td></tr>");
        assert!(section.contains(&cell), "{cell} not in\n{section}");
    }
    assert!(section.contains("745.5 … 760.0 (limits 600.0 … 900.0, nominal 750.0)"));
    assert!(section.contains(&format!(
        "tick 3, 0.400 s (the last of 4 {} samples)",
        topic::PLANT_ENERGY
    )));
    for id in [
        "dc-link-voltage",
        "dc-power",
        "unit-electrical-power",
        "power-flow-scale",
    ] {
        assert!(section.contains(&format!("data-plot=\"{id}\"")), "{id}");
    }
    // The voltage with the config's limits; the units by the config's ids; no storage line.
    let plots = energy::plots(&rec);
    let labels = |id: &str| -> Vec<String> {
        plots
            .iter()
            .find(|p| p.id == id)
            .unwrap()
            .series
            .iter()
            .map(|s| s.label.clone())
            .collect()
    };
    assert_eq!(
        labels("dc-link-voltage"),
        ["DC link", "nominal", "min", "max", "chopper threshold"]
    );
    assert_eq!(labels("unit-electrical-power"), ["front", "rear"]);
    assert_eq!(
        labels("dc-power"),
        [
            "genset",
            "genset command",
            "brake resistor",
            "units, net (+ drawn)"
        ]
    );
    let unit_power = &plots[2].series[1].y;
    assert_eq!(unit_power, &[10.0, 25.0, -15.0, 2.5]);
}

#[test]
fn energy_with_storage_plots_its_charge_also_without_a_config() {
    let rec = open(&synthetic_with(false, Some(EnergyData::Hybrid)));
    let m = metrics::compute(&rec);
    let e = m.energy.as_ref().unwrap();
    assert_eq!(e.limits, None);
    assert_eq!(e.residual_j, Some(36.0));
    let plots = energy::plots(&rec);
    let ids: Vec<&str> = plots.iter().map(|p| p.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "dc-link-voltage",
            "dc-power",
            "storage-soc",
            "unit-electrical-power",
            "power-flow-scale"
        ]
    );
    // Without a config: the voltage alone, the units by index (one axle has a unit).
    assert_eq!(plots[0].series.len(), 1);
    assert_eq!(plots[2].series[0].y, [60.0, 59.0, 60.0, 61.0]);
    assert_eq!(plots[3].series.len(), 1);
    assert_eq!(plots[3].series[0].label, "unit 0");
    assert!(
        plots[1]
            .series
            .iter()
            .any(|s| s.label.starts_with("storage"))
    );
    let page = html::render(&rec, &m);
    assert!(page.contains("data-plot=\"storage-soc\""));
    assert!(
        page.contains("745.5 … 760.0</td>"),
        "no limits without a config"
    );
}

#[test]
fn no_energy_section_without_energy_samples() {
    // No topic at all (an older recording), and the empty channel of a rig without [energy].
    for energy in [None, Some(EnergyData::Empty)] {
        let rec = open(&synthetic_with(true, energy));
        assert_eq!(
            rec.table(topic::PLANT_ENERGY).map(|t| t.len()),
            energy.map(|_| 0)
        );
        let m = metrics::compute(&rec);
        assert_eq!(m.energy, None);
        assert!(energy::plots(&rec).is_empty());
        assert_eq!(html::plot_ids(&rec), BASE_PLOTS);
        let page = html::render(&rec, &m);
        assert!(!page.contains("id=\"dc-energy\""));
        assert!(!page.contains("data-plot=\"dc-link-voltage\""));
    }
}

#[test]
fn csv_export_writes_the_energy_topic_with_units() {
    let rec = open(&synthetic_with(true, Some(EnergyData::Diesel)));
    let dir = temp_dir("csv-energy");
    let files = csv::export(&rec, &dir).unwrap();
    let energy = files
        .iter()
        .find(|f| f.topic == topic::PLANT_ENERGY)
        .unwrap();
    assert_eq!(energy.rows, 4);
    assert_eq!(energy.path.file_name().unwrap(), "plant_energy.csv");
    let text = std::fs::read_to_string(&energy.path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "time [s],tick,dc_link_voltage [V],genset_command [W],genset_power [W],fuel_power [W],\
         storage_power [W],storage_soc,brake_resistor_power [W],units_power [W],\
         motoring_scale,generating_scale,fuel [J],delivered [J],recuperated [J],stored [J],\
         dissipated [J],unserved [J],unit_power_0 [W],unit_power_1 [W],unit_power_2 [W],\
         unit_power_3 [W],unit_power_4 [W],unit_power_5 [W],unit_power_6 [W],unit_power_7 [W]"
    );
    assert_eq!(lines.len(), 5);
    // The last row: its books, an empty cell for the state of charge (null: no storage).
    assert_eq!(
        lines[4],
        "0.4,3,752,11000,10000,25000,0,,500,7500,1,0.5,7200000,2520000,360000,-1800,5041764,0,\
         5000,2500,0,0,0,0,0,0"
    );
    // A rig without [energy]: the file is there, with the header only.
    let rec = open(&synthetic_with(true, Some(EnergyData::Empty)));
    let dir_empty = temp_dir("csv-energy-empty");
    let files = csv::export(&rec, &dir_empty).unwrap();
    let energy = files
        .iter()
        .find(|f| f.topic == topic::PLANT_ENERGY)
        .unwrap();
    assert_eq!(energy.rows, 0);
    let text = std::fs::read_to_string(&energy.path).unwrap();
    assert_eq!(text.lines().count(), 1);
    assert!(text.starts_with("time [s],tick,dc_link_voltage [V],"));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&dir_empty);
}
