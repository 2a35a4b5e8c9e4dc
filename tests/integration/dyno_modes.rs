//! The two ways to load a stand, through the whole rig: speed mode (the dyno tracks the virtual
//! shaft speed, the measured torque drives the virtual wheel — the thesis's method and the
//! default) and torque mode (the dyno applies the road's load torque computed by the plant, the
//! measured speed drives the wheel — the alternative the thesis compares against).

use crate::harness::*;
use hilrig_ipc_schema::recording::topic;
use std::time::Duration;

/// The built-in car with every unit's dyno in `mode`.
fn car_in_mode(mode: &str) -> String {
    let base = car_config("lockstep", "builtin:accel-brake", 8.0);
    if mode == "speed" {
        return base;
    }
    // Each [[unit]] gets a [unit.dyno] table before the next section.
    let mut out = String::new();
    let mut in_unit = false;
    for line in base.lines() {
        if line.starts_with('[') && in_unit {
            out.push_str(&format!("[unit.dyno]\nmode = \"{mode}\"\n\n"));
            in_unit = false;
        }
        if line == "[[unit]]" {
            in_unit = true;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

fn json(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).unwrap()
}

#[test]
fn torque_mode_drives_the_rig_and_tracks_worse_than_speed_mode() {
    let sb = Sandbox::new("dyno-modes");
    let speed = sb.run_ok(
        "speed.toml",
        &car_in_mode("speed"),
        Duration::from_secs(120),
    );
    let out = sb.run(
        &[
            "run",
            sb.write("torque.toml", &car_in_mode("torque"))
                .to_str()
                .unwrap(),
            "--out",
            "torque",
        ],
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "{}", describe(&out));
    let torque = read_json(&sb.dir.join("torque/summary.json"));
    for s in [&speed, &torque] {
        assert_eq!(s["outcome"], "completed", "{s:#}");
        assert_eq!(s["ticks"], 8000);
    }

    // Torque mode really runs the dynos on torque: every command says so and carries a load
    // torque, and each dyno applies what it was sent one tick earlier, through its drive's
    // 1 ms lag (τ = Δt: the applied torque moves 1 − e⁻¹ = 63 % of the way per tick).
    let messages = mcap_messages(std::path::Path::new(torque["mcap"].as_str().unwrap()));
    let topics = by_topic(&messages);
    for axle in ["front", "rear"] {
        let commands: Vec<_> = topics[&topic::axle_command(axle)]
            .iter()
            .map(|b| json(b))
            .collect();
        let feedback: Vec<_> = topics[&topic::axle_feedback(axle)]
            .iter()
            .map(|b| json(b))
            .collect();
        assert!(commands.iter().all(|c| c["dyno_mode"] == 1), "{axle}");
        let peak = commands
            .iter()
            .map(|c| c["dyno_torque_setpoint_nm"].as_f64().unwrap().abs())
            .fold(0.0, f64::max);
        assert!(peak > 50.0, "{axle}: load torque peak {peak} N·m");
        // Where the setpoint changes slowly and is inside the drive's limit (2 × the unit's
        // peak torque: 600 and 700 N·m), the applied torque follows it closely.
        let mut worst: f64 = 0.0;
        let mut compared = 0;
        for f in feedback.iter().skip(1000) {
            let echo = f["tick_echo"].as_u64().unwrap() as usize;
            if echo < 2 || echo + 1 >= commands.len() {
                continue;
            }
            let sent = commands[echo]["dyno_torque_setpoint_nm"].as_f64().unwrap();
            let before = commands[echo - 1]["dyno_torque_setpoint_nm"]
                .as_f64()
                .unwrap();
            if (sent - before).abs() < 0.5 && sent.abs() < 500.0 {
                let applied = f["dyno_torque_nm"].as_f64().unwrap();
                worst = worst.max((applied - sent).abs());
                compared += 1;
            }
        }
        assert!(compared > 1000, "{axle}: {compared} ticks compared");
        // Where the wheel–tyre oscillation has grown to the drive's limit (README's figure).
        if let Some(tick) = commands
            .iter()
            .position(|c| c["dyno_torque_setpoint_nm"].as_f64().unwrap().abs() >= 600.0)
        {
            let state = json(&topics[topic::PLANT_STATE][tick]);
            println!(
                "{axle}: torque-mode setpoint first at the drive's 600 N·m limit at t = {:.2} s, {:.1} m/s",
                state["time_s"].as_f64().unwrap(),
                state["speed_mps"].as_f64().unwrap()
            );
        }
        assert!(
            worst < 5.0,
            "{axle}: dyno torque off its setpoint by {worst} N·m"
        );
    }

    // Both follow the cycle; speed mode closer, as the thesis found: torque mode closes the
    // wheel's inertia loop through a measured, one-tick-old acceleration and the tyre force
    // through a delayed shaft speed (see the model's docs on the shaft-speed coupling). At
    // 1 kHz the car's wheel–tyre mode is undamped in torque mode above ≈ 6 m/s and grows into a
    // limit cycle bounded by the dyno's torque limit; the vehicle still follows the cycle.
    let rms = |s: &serde_json::Value| s["speed_error_kmh"]["rms"].as_f64().unwrap();
    let max = |s: &serde_json::Value| s["speed_error_kmh"]["max_abs"].as_f64().unwrap();
    println!(
        "speed error vs cycle, rms / max: speed mode {:.3} / {:.3} km/h, torque mode {:.3} / {:.3} km/h",
        rms(&speed),
        max(&speed),
        rms(&torque),
        max(&torque)
    );
    assert!(max(&torque) < 2.0, "{torque:#}");
    assert!(
        rms(&speed) < rms(&torque),
        "speed {speed:#}\ntorque {torque:#}"
    );
    sb.assert_no_ipc_leftovers();
}
