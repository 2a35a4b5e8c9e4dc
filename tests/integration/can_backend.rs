//! The `can` backend through real processes: `hilrig run` on the built-in `awd-car-can` rig,
//! whose units talk to their stands in DBC-described CAN frames (here to the in-process
//! simulated stand, `interface = "sim"`).
//!
//! - a short lockstep run lands where the same run with `sim` units lands, within what the
//!   DBC's resolution explains, and repeats bit for bit;
//! - with injected bad frames the run completes, `summary.json` counts exactly the frames the
//!   simulated stands sent per kind, and the physics is bit-identical to the clean run;
//! - a unit on a real interface this kernel cannot open is refused at start with its message
//!   and exit code, `hilrig run` reports it and leaves nothing behind; where the kernel has a
//!   vcan interface, a run over it with a simulated stand on the other socket runs instead.

use crate::harness::*;
use hilrig_dyno::hilrig_can::{SocketCanTransport, TransportError};
use hilrig_ipc_schema::recording::topic;
use std::time::{Duration, Instant};

/// The built-in CAN car with `mode`, `cycle` and `duration_s`, as `car_config` does for the
/// sim car.
fn can_car_config(mode: &str, cycle: &str, duration_s: f64) -> String {
    let base = include_str!("../../config/rigs/awd-car-can.toml");
    base.replace("mode = \"lockstep\"", &format!("mode = \"{mode}\""))
        .replace(
            "cycle = \"builtin:hilrig-default\"",
            &format!("cycle = \"{cycle}\""),
        )
        .replace("[run]\n", &format!("[run]\nduration_s = {duration_s}\n"))
}

/// Both units' simulated stands send a malformed frame every `every` steps.
fn with_injection(config: &str, every: u64) -> String {
    config.replace(
        "reading_timeout_s = 0.02   #",
        &format!("inject_bad_frames_every = {every}\nreading_timeout_s = 0.02   #"),
    )
}

/// The physics of a run: what bad frames must not change.
fn physics(s: &serde_json::Value) -> serde_json::Value {
    let units: Vec<serde_json::Value> = s["units"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| {
            serde_json::json!([
                u["energy_kwh_positive"],
                u["energy_kwh_negative"],
                u["late_feedback"]
            ])
        })
        .collect();
    serde_json::json!([
        s["ticks"],
        s["sim_time_s"],
        s["final_speed_kmh"],
        s["distance_m"],
        s["speed_error_kmh"],
        units
    ])
}

/// Each axle's recorded shaft torque, tick by tick.
fn torque_traces(mcap: &std::path::Path) -> Vec<(String, Vec<f64>)> {
    let topics = by_topic(&mcap_messages(mcap));
    ["front", "rear"]
        .iter()
        .map(|axle| {
            let trace = topics[&topic::axle_feedback(axle)]
                .iter()
                .map(|p| {
                    let v: serde_json::Value = serde_json::from_slice(p).unwrap();
                    v["shaft_torque_nm"].as_f64().unwrap_or(f64::NAN)
                })
                .collect();
            (axle.to_string(), trace)
        })
        .collect()
}

/// Where the CAN path differs from the sim path, and the bounds. Each unit's torque request
/// travels in 0.1 N·m steps (≤ 0.05 N·m off), setpoints and readings in 0.1 mrad/s and
/// 1 mN·m steps; in-process (`processes/dyno/tests/can_backend.rs`) that keeps each stand's
/// shaft torque within 0.05 N·m of the sim stand's for the same commands. In the closed loop
/// a 0.05 N·m difference at the shaft is 0.05 · 9 / 0.33 = 1.4 N at the wheel, 0.7 mm/s² on
/// the 1850 kg car: even all of one sign for 4 s, 3 mm/s = 0.01 km/h. The driver's PI then
/// answers the speed difference with a pedal difference, so the torques drift apart a little
/// more than the open-loop 0.05 N·m. Bounds: final speed within 0.02 km/h, distance within
/// 0.01 m, per-axle shaft torque within 0.5 N·m at every recorded tick (0.17 % of peak; the
/// coupling test's own tolerance is 2 %), energies within 0.5 %.
#[test]
fn a_lockstep_can_run_lands_on_the_sim_run_and_repeats_bit_for_bit() {
    let sb = Sandbox::new("can-lockstep");
    let duration_s = 4.0;
    let sim = sb.write(
        "sim.toml",
        &car_config("lockstep", "builtin:accel-brake", duration_s),
    );
    let can = sb.write(
        "can.toml",
        &can_car_config("lockstep", "builtin:accel-brake", duration_s),
    );
    let mut summaries = Vec::new();
    for (config, out) in [(&sim, "sim"), (&can, "can-a"), (&can, "can-b")] {
        let started = Instant::now();
        let run = sb.run(
            &["run", config.to_str().unwrap(), "--out", out],
            Duration::from_secs(180),
        );
        assert!(run.status.success(), "{out}: {}", describe(&run));
        eprintln!(
            "{out}: {duration_s} s simulated in {:.1} s wall",
            started.elapsed().as_secs_f64()
        );
        summaries.push(read_json(&sb.dir.join(out).join("summary.json")));
    }
    let (s, a, b) = (&summaries[0], &summaries[1], &summaries[2]);

    // Bit for bit: summary numbers (CAN counters included) and every recorded payload.
    assert_eq!(
        repeatable_summary(a.clone()),
        repeatable_summary(b.clone()),
        "two lockstep CAN runs differ"
    );
    let rec_a = by_topic(&mcap_messages(&sb.dir.join("can-a/run.mcap")));
    let rec_b = by_topic(&mcap_messages(&sb.dir.join("can-b/run.mcap")));
    assert_eq!(
        rec_a.keys().collect::<Vec<_>>(),
        rec_b.keys().collect::<Vec<_>>()
    );
    for (topic, x) in &rec_a {
        let y = &rec_b[topic];
        assert_eq!(x.len(), y.len(), "{topic}: message counts differ");
        if let Some(i) = x.iter().zip(y).position(|(p, q)| p != q) {
            panic!(
                "{topic}: message {i} differs:\n{}\n{}",
                String::from_utf8_lossy(&x[i]),
                String::from_utf8_lossy(&y[i])
            );
        }
    }

    // The CAN path really ran: every tick's commands out, readings back, nothing rejected.
    let ticks = a["ticks"].as_u64().unwrap();
    assert_eq!(ticks, s["ticks"].as_u64().unwrap());
    for u in a["units"].as_array().unwrap() {
        let c = &u["can"];
        assert_eq!(c["interface"], "sim", "{c:#}");
        assert_eq!(c["dbc"], "builtin:hilrig-stand");
        assert!(c["frames_sent"].as_u64().unwrap() >= 2 * ticks, "{c:#}");
        assert!(c["frames_received"].as_u64().unwrap() >= 3 * ticks, "{c:#}");
        assert_eq!(c["bad_frames"]["total"], 0, "{c:#}");
        assert_eq!(c["sim_stand"]["alive_counter_errors"], 0, "{c:#}");
        assert!(c["fault"].is_null(), "{c:#}");
        assert_eq!(c["safe_state"]["reached"], true, "{c:#}");
    }
    assert!(
        s["units"][0].get("can").is_none(),
        "sim units carry no CAN report"
    );
    // The CAN tick allocates nothing of its own (only iceoryx2's calls may), as for sim units.
    let timing = &a["timing"];
    for unit in ["front", "rear"] {
        assert_eq!(
            timing["unit_hot_path_allocations"][unit], timing["unit_ipc_allocations"][unit],
            "dyno {unit} allocated outside iceoryx2 on its CAN path: {timing:#}"
        );
        assert!(
            timing["unit_hot_path_allocations"][unit].is_u64(),
            "{timing:#}"
        );
    }

    // Close to the sim run.
    let speed_diff_kmh =
        (a["final_speed_kmh"].as_f64().unwrap() - s["final_speed_kmh"].as_f64().unwrap()).abs();
    let distance_diff_m =
        (a["distance_m"].as_f64().unwrap() - s["distance_m"].as_f64().unwrap()).abs();
    let mut worst_torque_nm: f64 = 0.0;
    for ((axle, x), (_, y)) in torque_traces(&sb.dir.join("sim/run.mcap"))
        .iter()
        .zip(&torque_traces(&sb.dir.join("can-a/run.mcap")))
    {
        assert_eq!(x.len(), y.len(), "{axle}: recorded ticks differ");
        let worst = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        eprintln!("{axle}: shaft torque CAN vs sim: max difference {worst:.4} N·m");
        worst_torque_nm = worst_torque_nm.max(worst);
    }
    eprintln!(
        "CAN vs sim after {duration_s} s: final speed {:.4} vs {:.4} km/h (Δ {speed_diff_kmh:.5}), \
         distance Δ {distance_diff_m:.5} m, shaft torque Δ ≤ {worst_torque_nm:.4} N·m",
        a["final_speed_kmh"], s["final_speed_kmh"]
    );
    assert!(
        a["final_speed_kmh"].as_f64().unwrap() > 5.0,
        "the car moved: {a:#}"
    );
    assert!(
        speed_diff_kmh < 0.02,
        "final speeds differ by {speed_diff_kmh} km/h"
    );
    assert!(
        distance_diff_m < 0.01,
        "distances differ by {distance_diff_m} m"
    );
    assert!(
        worst_torque_nm < 0.5,
        "shaft torques differ by {worst_torque_nm} N·m"
    );
    for (x, y) in s["units"]
        .as_array()
        .unwrap()
        .iter()
        .zip(a["units"].as_array().unwrap())
    {
        let (e_sim, e_can) = (
            x["energy_kwh_positive"].as_f64().unwrap(),
            y["energy_kwh_positive"].as_f64().unwrap(),
        );
        assert!(
            (e_sim - e_can).abs() <= 0.005 * e_sim.abs(),
            "{}: energy {e_can} kWh over CAN vs {e_sim} kWh",
            x["id"]
        );
    }
    sb.assert_no_ipc_leftovers();
}

#[test]
fn injected_bad_frames_are_counted_exactly_and_never_trusted() {
    let sb = Sandbox::new("can-bad-frames");
    let every = 7;
    // 3 s: standing, then accelerating (a trusted bad frame would show in the physics).
    let clean = sb.write(
        "clean.toml",
        &can_car_config("lockstep", "builtin:accel-brake", 3.0),
    );
    let dirty = sb.write(
        "dirty.toml",
        &with_injection(
            &can_car_config("lockstep", "builtin:accel-brake", 3.0),
            every,
        ),
    );
    let mut summaries = Vec::new();
    for (config, out) in [(&clean, "clean"), (&dirty, "dirty")] {
        let run = sb.run(
            &["run", config.to_str().unwrap(), "--out", out],
            Duration::from_secs(120),
        );
        assert!(run.status.success(), "{out}: {}", describe(&run));
        summaries.push(read_json(&sb.dir.join(out).join("summary.json")));
    }
    let (c, d) = (&summaries[0], &summaries[1]);
    assert_eq!(d["outcome"], "completed", "{d:#}");
    assert_eq!(physics(c), physics(d), "a bad frame changed the physics");

    let ticks = d["ticks"].as_u64().unwrap();
    for u in d["units"].as_array().unwrap() {
        let can = &u["can"];
        let sim = &can["sim_stand"];
        // The stand steps once per tick and once per safe-state period after the run.
        let steps = sim["steps"].as_u64().unwrap();
        assert_eq!(
            steps,
            ticks + can["safe_state"]["steps"].as_u64().unwrap(),
            "{can:#}"
        );
        let n = steps / every;
        let expected = serde_json::json!({
            // The rotation: wrong DLC, unknown id, out of range, wrong DLC, …
            "unknown_id": (n + 1) / 3,
            "wrong_dlc": n.div_ceil(3),
            "remote": 0,
            "out_of_range": n / 3,
            "other": 0,
            "total": n,
        });
        eprintln!(
            "unit {}: {steps} stand steps, a bad frame every {every}: {}",
            u["id"], can["bad_frames"]
        );
        assert_eq!(can["bad_frames"], expected, "{can:#}");
        assert_eq!(sim["injected"]["total"], n, "{can:#}");
        assert!(can["fault"].is_null(), "{can:#}");
    }
    sb.assert_no_ipc_leftovers();
}

/// What to expect of `interface` here: `Ok(())` if a socket opens on it.
fn socket_available(interface: &str) -> Result<(), TransportError> {
    // `open` probes the kernel first and names the interface either way.
    SocketCanTransport::open(interface).map(|_| ())
}

#[test]
fn a_unit_on_an_interface_this_machine_cannot_open_is_refused() {
    let interface = std::env::var("HILRIG_TEST_CAN_IF").unwrap_or_else(|_| "vcan0".into());
    let config = can_car_config("realtime", "builtin:accel-brake", 2.0).replacen(
        "\ninterface = \"sim\"",
        &format!("\ninterface = \"{interface}\""),
        1,
    );
    match socket_available(&interface) {
        Ok(()) => {
            crate::skipped::skipped(format!(
                "the refusal test: {interface} opens on this machine; running the rig over it"
            ));
            run_over_socket(&interface, &config);
        }
        Err(why) => {
            crate::skipped::skipped(format!(
                "the run over {interface}: {why} (create a vcan interface to run it); \
                 checking the refusal instead"
            ));
            refused(&interface, &config);
        }
    }
}

fn refused(interface: &str, config: &str) {
    let sb = Sandbox::new("can-refused");
    let path = sb.write("can0.toml", config);
    // By hand: the unit refuses at once, before it creates any shared memory.
    let out = sb.run(
        &["dyno", path.to_str().unwrap(), "--unit", "front"],
        Duration::from_secs(20),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("hilrig dyno: {}", err.trim());
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    for word in [
        "unit 'front'",
        &format!("CAN interface '{interface}'"),
        "interface = \"sim\"",
        "nothing was started",
    ] {
        assert!(err.contains(word), "missing {word:?}: {err}");
    }
    sb.assert_no_ipc_leftovers();

    // Through `hilrig run`: the plant waits its hello timeout for the refused unit, then
    // faults; every process ends and the refusal is in summary.json.
    let started = Instant::now();
    let out = sb.run(
        &["run", path.to_str().unwrap(), "--out", "out"],
        Duration::from_secs(120),
    );
    eprintln!(
        "hilrig run with a refused unit ended in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
    let summary = read_json(&sb.dir.join("out/summary.json"));
    assert_eq!(summary["outcome"], "fault", "{summary:#}");
    let faults = summary["faults"].to_string();
    assert!(
        faults.contains("dyno 'front' exited with code 2")
            && faults.contains(&format!("CAN interface '{interface}'")),
        "{summary:#}"
    );
    let front = summary["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["unit"] == "front")
        .unwrap();
    assert_eq!(front["exit_code"], 2, "{summary:#}");
    let left = live_pids_with(sb.dir.to_str().unwrap());
    assert!(left.is_empty(), "processes left behind: {left:?}");
    sb.assert_no_ipc_leftovers();
}

/// Where the kernel has the interface: the front unit runs over it, against a simulated stand
/// on a second socket of the same interface (this thread); the rear unit stays on "sim".
fn run_over_socket(interface: &str, config: &str) {
    use hilrig_dyno::can_unit::SimulatedStand;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};

    let sb = Sandbox::new("can-socket");
    let path = sb.write("vcan.toml", config);
    let rig = hilrig_config::load(path.to_str().unwrap()).unwrap();
    let hilrig_config::Backend::Can(can) = &rig.units[0].backend else {
        panic!("the front unit is a CAN unit");
    };
    let device = can.stand_interface().unwrap().device().unwrap();
    let params = hilrig_stand::StandParams::for_power_unit(can.power_unit.clone());
    let mut socket = SocketCanTransport::open(interface).unwrap();
    socket.set_receive_filter(&device.command_ids()).unwrap();
    let mut stand = SimulatedStand::new(device, params, socket, None).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let peer = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let period = Duration::from_millis(1);
            let mut next = Instant::now();
            while !stop.load(Ordering::Relaxed) {
                stand.step(period.as_secs_f64(), Instant::now());
                next += period;
                std::thread::sleep(next.saturating_duration_since(Instant::now()));
            }
            stand.report()
        })
    };
    let out = sb.run(
        &["run", path.to_str().unwrap(), "--out", "out"],
        Duration::from_secs(120),
    );
    stop.store(true, Ordering::Relaxed);
    let peer = peer.join().unwrap();
    assert!(out.status.success(), "{}", describe(&out));
    let summary = read_json(&sb.dir.join("out/summary.json"));
    let can = &summary["units"][0]["can"];
    println!("over {interface}: unit {can:#}, stand {peer:?}");
    assert_eq!(can["interface"], interface);
    assert!(can["frames_received"].as_u64().unwrap() > 1000, "{can:#}");
    assert_eq!(can["bad_frames"]["total"], 0, "{can:#}");
    assert!(peer.steps > 1000);
    sb.assert_no_ipc_leftovers();
}
