//! Virtual power units and the energy equipment (issue 10): a truck whose third axle and
//! diesel-generator set run inside the plant agrees with the fully virtual truck; the energy
//! balance closes; a source too weak for the demand is held by the power-flow controller (and
//! is not without it); the mining dump truck climbs 18 % and descends on electric braking.

use crate::harness::*;
use crate::rig_text::all_virtual;
use hilrig_ipc_schema::recording::topic;
use serde_json::Value;
use std::time::Duration;

const TRUCK_ENERGY: &str = include_str!("../../config/rigs/truck-6x6-energy.toml");
const MINING_TRUCK: &str = include_str!("../../config/rigs/mining-dump-truck.toml");
/// g, m/s².
const G_MPS2: f64 = 9.80665;

/// The two-stand truck (front and middle on simulated stands, rear virtual, genset) on `cycle`
/// for `duration_s`.
fn truck(cycle: &str, duration_s: f64) -> String {
    TRUCK_ENERGY
        .replace(
            "cycle = \"builtin:hilrig-default\"",
            &format!("cycle = \"{cycle}\""),
        )
        .replace("[run]\n", &format!("[run]\nduration_s = {duration_s}\n"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// |a − b| ≤ rel·|b|, with the figures in the message.
fn assert_close(what: &str, a: f64, b: f64, rel: f64) {
    assert!(
        (a - b).abs() <= rel * b.abs(),
        "{what}: {a} against {b} (more than {:.2} % apart)",
        rel * 100.0
    );
}

#[test]
fn a_truck_with_a_virtual_axle_and_genset_agrees_with_the_fully_virtual_truck() {
    let sb = Sandbox::new("energy-mixed");
    let mixed_text = truck("builtin:accel-brake", 20.0);
    let mixed = sb.run_ok("mixed.toml", &mixed_text, Duration::from_secs(240));
    let virtual_sb = Sandbox::new("energy-virtual");
    let fully = virtual_sb.run_ok(
        "virtual.toml",
        &all_virtual(&mixed_text),
        Duration::from_secs(240),
    );
    for s in [&mixed, &fully] {
        assert_eq!(s["outcome"], "completed", "{s:#}");
        assert_eq!(s["timing"]["hot_path_allocations"], 0, "{s:#}");
    }

    // Who ran where: two dynos for the stands, none for the virtual rear axle; fully virtual,
    // the plant alone (and its logger).
    let dynos = |s: &Value| -> Vec<String> {
        s["processes"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["role"] == "dyno")
            .map(|p| p["unit"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(dynos(&mixed), ["front", "middle"]);
    assert!(dynos(&fully).is_empty());
    let backends: Vec<&str> = mixed["units"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u["backend"].as_str().unwrap())
        .collect();
    assert_eq!(backends, ["sim", "sim", "virtual"]);

    // The genset (370 kW) cannot feed three 170 kW motors on the launch: the controller
    // limited them in both runs.
    let (me, fe) = (&mixed["energy"], &fully["energy"]);
    for (name, s) in [("mixed", &mixed), ("fully virtual", &fully)] {
        let e = &s["energy"];
        eprintln!(
            "{name}: fuel {:.4} kWh, delivered {:.4} kWh, distance {:.2} m, speed error rms \
             {:.3} km/h, DC link {:.1}..{:.1} V, limited on {} ticks",
            f(&e["fuel_kwh"]),
            f(&e["delivered_kwh"]),
            f(&s["distance_m"]),
            f(&s["speed_error_kmh"]["rms"]),
            f(&e["dc_link_min_voltage_v"]),
            f(&e["dc_link_max_voltage_v"]),
            e["limited_ticks"]
        );
    }
    assert!(me["limited_ticks"].as_u64().unwrap() > 1000, "{me:#}");
    assert!(fe["limited_ticks"].as_u64().unwrap() > 1000, "{fe:#}");

    // Agreement. A simulated stand differs from a virtual unit by its dyno's speed tracking
    // (the shaft's speed error, the sensor's lag); measured on this cycle the two runs agree to
    // 0.1 % in energy and distance. Stated tolerance: 1 % for every energy (fuel, delivered,
    // dissipated, each unit's shaft energy), 0.5 % for the distance, 0.2 km/h for the speed
    // error's rms, and 5 % of nominal for the DC link's extremes: the link stores 1.7 kJ, 4.6 ms
    // of the genset's power, so one tick of a stand drawing 100 kW more than planned moves it
    // by 25 V (measured: 722 V against 750 V lowest).
    assert_close(
        "distance",
        f(&mixed["distance_m"]),
        f(&fully["distance_m"]),
        0.005,
    );
    for key in ["fuel_kwh", "delivered_kwh", "dissipated_kwh"] {
        assert_close(key, f(&me[key]), f(&fe[key]), 0.01);
    }
    for (m, v) in mixed["units"]
        .as_array()
        .unwrap()
        .iter()
        .zip(fully["units"].as_array().unwrap())
    {
        assert_close(
            &format!("unit {} shaft energy", m["id"]),
            f(&m["energy_kwh_positive"]),
            f(&v["energy_kwh_positive"]),
            0.01,
        );
    }
    let rms = |s: &Value| f(&s["speed_error_kmh"]["rms"]);
    assert!(
        (rms(&mixed) - rms(&fully)).abs() < 0.2,
        "speed error rms {} against {}",
        rms(&mixed),
        rms(&fully)
    );
    for key in ["dc_link_min_voltage_v", "dc_link_max_voltage_v"] {
        assert!(
            (f(&me[key]) - f(&fe[key])).abs() < 0.05 * 750.0,
            "{key}: {} against {}",
            me[key],
            fe[key]
        );
    }

    // The stands were limited through their commands: the front stand's delivered torque
    // stayed within the limit its command carried (to its 10 ms torque lag: the limit rises
    // while the torque follows it).
    let messages = mcap_messages(std::path::Path::new(mixed["mcap"].as_str().unwrap()));
    let commands = topic_json(&messages, &topic::axle_command("front"));
    let answers = topic_json(&messages, &topic::axle_feedback("front"));
    let limited: Vec<&Value> = commands
        .iter()
        .filter(|c| c["pu_torque_limit_nm"].is_number())
        .collect();
    assert!(limited.len() > 1000, "{} limited commands", limited.len());
    let mut checked = 0;
    for a in &answers {
        let tick = a["tick_echo"].as_u64().unwrap() as usize;
        let Some(limit) = commands[tick]["pu_torque_limit_nm"].as_f64() else {
            continue;
        };
        let request = f(&a["pu_torque_request_nm"]);
        let torque = f(&a["pu_torque_nm"]);
        assert!(
            torque <= limit + 0.1 * request.abs() + 1.0,
            "tick {tick}: torque {torque} N·m beyond its limit {limit} N·m (request {request})"
        );
        checked += 1;
    }
    assert!(checked > 1000);

    // The mixed recording replays bit for bit: the virtual unit's answers and the DC circuit
    // are part of the plant's computation like any stand's.
    let replay = sb.run(
        &["replay", mixed["mcap"].as_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(replay.status.code(), Some(0), "{}", describe(&replay));
    sb.assert_no_ipc_leftovers();
    virtual_sb.assert_no_ipc_leftovers();
}

#[test]
fn the_energy_balance_closes_within_half_a_percent_of_the_energy_delivered() {
    // The hybrid (supercapacitor) with electric braking: fuel, storage, recuperation and the
    // brake resistor all carry energy.
    let sb = Sandbox::new("energy-balance");
    let config = all_virtual(&truck("builtin:accel-brake", 25.0))
        .replace("preset = \"truck_6x6\"", "preset = \"truck_6x6_hybrid\"")
        .replace(
            "initial_speed_kmh = 0.0",
            "initial_speed_kmh = 0.0\nregen_share = 0.8",
        );
    let s = sb.run_ok("hybrid.toml", &config, Duration::from_secs(240));
    assert_eq!(s["outcome"], "completed", "{s:#}");
    let e = &s["energy"];
    for key in [
        "fuel_kwh",
        "delivered_kwh",
        "recuperated_kwh",
        "brake_resistor_kwh",
    ] {
        assert!(f(&e[key]) >= 0.0, "{key}: {e:#}");
    }
    assert!(f(&e["recuperated_kwh"]) > 0.05, "{e:#}");
    assert!(f(&e["storage_stored_kwh"]).abs() > 1e-3, "{e:#}");
    assert!(
        f(&e["relative_residual"]).abs() <= 0.005,
        "the books: {e:#}"
    );
    assert_eq!(e["balance_closes"], true);

    // An independent account, from the recording's powers alone: the link's energy change
    // from its voltage, ½·C·(U_end² − U_0²), against Σ(P_genset + P_storage − P_units −
    // P_resistor)·h over every tick; the fuel against Σ P_fuel·h; the units' electrical
    // energy against their shaft energy (the plant's ∫T·ω) through their efficiency.
    let messages = mcap_messages(std::path::Path::new(s["mcap"].as_str().unwrap()));
    let energy = topic_json(&messages, topic::PLANT_ENERGY);
    assert_eq!(energy.len() as u64, s["ticks"].as_u64().unwrap());
    let h_s = 1e-3;
    let (mut net_j, mut fuel_j, mut drawn_j, mut returned_j) = (0.0, 0.0, 0.0, 0.0);
    for x in &energy {
        net_j += (f(&x["genset_power_w"]) + f(&x["storage_power_w"])
            - f(&x["units_power_w"])
            - f(&x["brake_resistor_power_w"]))
            * h_s;
        fuel_j += f(&x["fuel_power_w"]) * h_s;
        for p in x["unit_power_w"].as_array().unwrap().iter().take(3) {
            drawn_j += f(p).max(0.0) * h_s;
            returned_j += (-f(p)).max(0.0) * h_s;
        }
    }
    let last = energy.last().unwrap();
    let capacitance_f = 6e-3;
    let u_end = f(&last["dc_link_voltage_v"]);
    let link_j = 0.5 * capacitance_f * (u_end * u_end - 750.0 * 750.0);
    let delivered_j = f(&e["delivered_kwh"]) * 3.6e6;
    assert!(
        (net_j - link_j).abs() <= 0.005 * delivered_j,
        "link energy {link_j} J from its voltage, {net_j} J from the powers, delivered {delivered_j} J"
    );
    assert_close("fuel", fuel_j, f(&last["fuel_j"]), 1e-9);
    assert_close("delivered", drawn_j, delivered_j, 1e-9);
    assert_close(
        "recuperated",
        returned_j,
        f(&e["recuperated_kwh"]) * 3.6e6,
        1e-9,
    );
    // Shaft side: the units drive with P_el = P_m/η and brake with P_el = P_m·η (η = 0.92
    // unless configured). Over the run, Σ P_el (drawn − returned) and the shaft energy agree
    // to the rotors' kinetic energy and the per-tick sampling (1 %).
    let efficiency = 0.92;
    let (mut shaft_pos_j, mut shaft_neg_j) = (0.0, 0.0);
    for u in s["units"].as_array().unwrap() {
        shaft_pos_j += f(&u["energy_kwh_positive"]) * 3.6e6;
        shaft_neg_j += -f(&u["energy_kwh_negative"]) * 3.6e6;
    }
    assert_close(
        "electrical against shaft energy",
        drawn_j - returned_j,
        shaft_pos_j / efficiency - shaft_neg_j * efficiency,
        0.01,
    );
    sb.assert_no_ipc_leftovers();
}

#[test]
fn a_source_too_weak_is_held_by_the_power_flow_controller_and_collapses_without_it() {
    // A 100 kW genset against three 170 kW motors on a full-pedal launch, no storage. The rear
    // unit virtual, the other two on their stands: the limit reaches both kinds.
    let weak = truck("builtin:accel-brake", 6.0).replace(
        "preset = \"truck_6x6\"",
        "preset = \"truck_6x6\"\n\n[energy.genset]\nmax_power_kw = 100.0",
    );
    let sb = Sandbox::new("energy-weak");
    let held = sb.run_ok("weak.toml", &weak, Duration::from_secs(240));
    assert_eq!(held["outcome"], "completed", "{held:#}");
    assert_eq!(held["ticks"], 6000);
    let e = &held["energy"];
    // The link stays inside its 600–900 V and the units got less than they asked.
    assert!(f(&e["dc_link_min_voltage_v"]) >= 600.0, "{e:#}");
    assert!(f(&e["dc_link_max_voltage_v"]) <= 900.0, "{e:#}");
    assert_eq!(f(&e["time_outside_limits_s"]), 0.0, "{e:#}");
    assert_eq!(f(&e["unserved_kwh"]), 0.0, "{e:#}");
    assert!(e["limited_ticks"].as_u64().unwrap() > 3000, "{e:#}");
    let messages = mcap_messages(std::path::Path::new(held["mcap"].as_str().unwrap()));
    for axle in ["front", "middle", "rear"] {
        let answers = topic_json(&messages, &topic::axle_feedback(axle));
        let reduced = answers
            .iter()
            .filter(|a| {
                let request = f(&a["pu_torque_request_nm"]);
                request > 100.0 && f(&a["pu_torque_nm"]) < 0.5 * request
            })
            .count();
        assert!(
            reduced > 1000,
            "axle {axle}: torque below half its request on {reduced} ticks"
        );
    }
    // The units' electrical power stays within what the genset gives (plus the link's small
    // store): no tick draws more than 1.5 × 100 kW.
    let peak_w = topic_json(&messages, topic::PLANT_ENERGY)
        .iter()
        .map(|x| f(&x["units_power_w"]))
        .fold(0.0, f64::max);
    assert!(peak_w < 150e3, "units drew {peak_w} W");
    sb.assert_no_ipc_leftovers();

    // The same rig without the controller: the link collapses.
    let sb = Sandbox::new("energy-open-loop");
    let open = sb.run(
        &[
            "run",
            sb.write(
                "open.toml",
                &weak.replace(
                    "preset = \"truck_6x6\"",
                    "preset = \"truck_6x6\"\ndispatch = \"open_loop\"",
                ),
            )
            .to_str()
            .unwrap(),
            "--out",
            sb.dir.join("out").to_str().unwrap(),
        ],
        Duration::from_secs(240),
    );
    let s = read_json(&sb.dir.join("out/summary.json"));
    let e = &s["energy"];
    assert_eq!(e["dispatch"], "open_loop", "{}", describe(&open));
    assert!(f(&e["dc_link_min_voltage_v"]) < 600.0, "{e:#}");
    assert!(f(&e["time_outside_limits_s"]) > 0.5, "{e:#}");
    assert!(f(&e["unserved_kwh"]) > 0.0, "{e:#}");
    assert_eq!(e["limited_ticks"], 0);
    sb.assert_no_ipc_leftovers();
}

#[test]
fn the_mining_dump_truck_climbs_18_percent_and_descends_on_electric_braking() {
    let sb = Sandbox::new("energy-mining");
    let s = sb.run_ok("mining.toml", MINING_TRUCK, Duration::from_secs(240));
    assert_eq!(s["outcome"], "completed", "{s:#}");
    let mass_kg = 237e3;
    let messages = mcap_messages(std::path::Path::new(s["mcap"].as_str().unwrap()));
    let states = topic_json(&messages, topic::PLANT_STATE);
    let rear = topic_json(&messages, &topic::axle_command("rear"));
    let front = topic_json(&messages, &topic::axle_command("front"));
    let energy = topic_json(&messages, topic::PLANT_ENERGY);
    let h_s = 1e-3;
    let (mut climbed_m, mut descended_m) = (0.0, 0.0);
    let (mut climb_speeds, mut descent_speeds) = (Vec::new(), Vec::new());
    for (k, x) in states.iter().enumerate() {
        let grade = f(&x["grade"]);
        let speed = f(&x["speed_mps"]);
        let rise_m = speed * grade.atan().sin() * h_s;
        if grade > 0.179 {
            climbed_m += rise_m;
            climb_speeds.push(speed * 3.6);
        } else if grade < -0.179 {
            descended_m -= rise_m;
            descent_speeds.push(speed * 3.6);
            // Electric braking only: no friction brake on either axle.
            assert_eq!(f(&rear[k]["brake_torque_nm"]), 0.0, "tick {k}");
            assert_eq!(f(&front[k]["brake_torque_nm"]), 0.0, "tick {k}");
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // The climb: at the 8 km/h a 1.1 MW diesel gives this truck, ≥ 10 m up.
    assert!(
        climb_speeds.len() > 20_000,
        "{} ticks on 18 %",
        climb_speeds.len()
    );
    assert!(
        (7.0..9.0).contains(&mean(&climb_speeds)),
        "{}",
        mean(&climb_speeds)
    );
    assert!(climbed_m > 10.0, "climbed {climbed_m} m");
    // The descent: held at 15 km/h by the motor alone.
    assert!(descent_speeds.len() > 20_000);
    let (lo, hi) = descent_speeds
        .iter()
        .skip(8000)
        .fold((f64::MAX, 0.0_f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    assert!(lo > 13.5 && hi < 16.5, "descent between {lo} and {hi} km/h");

    // Physics bounds: the motor gave the shaft at least the potential energy of the climb;
    // electric braking returned at most what the descent released, and the resistor burnt most
    // of it (no storage).
    let unit = &s["units"][0];
    let lifted_j = mass_kg * G_MPS2 * climbed_m;
    let released_j = mass_kg * G_MPS2 * descended_m;
    let shaft_pos_j = f(&unit["energy_kwh_positive"]) * 3.6e6;
    assert!(
        shaft_pos_j > lifted_j,
        "{shaft_pos_j} J to lift {lifted_j} J"
    );
    let e = &s["energy"];
    let recuperated_j = f(&e["recuperated_kwh"]) * 3.6e6;
    assert!(
        recuperated_j > 0.5 * released_j && recuperated_j < released_j,
        "recuperated {recuperated_j} J of {released_j} J released"
    );
    assert!(
        f(&e["brake_resistor_kwh"]) > 0.8 * f(&e["recuperated_kwh"]),
        "{e:#}"
    );
    // The diesel was the limit on the climb, and the link held its 1200–1800 V throughout.
    assert!(e["limited_ticks"].as_u64().unwrap() > 1000, "{e:#}");
    assert!(f(&e["dc_link_min_voltage_v"]) >= 1200.0, "{e:#}");
    assert!(f(&e["dc_link_max_voltage_v"]) <= 1800.0, "{e:#}");
    assert!(f(&e["relative_residual"]).abs() <= 0.005, "{e:#}");
    let peak_genset_w = energy
        .iter()
        .map(|x| f(&x["genset_power_w"]))
        .fold(0.0, f64::max);
    assert!(peak_genset_w <= 1133e3 * (1.0 + 1e-9), "{peak_genset_w} W");
    assert!(peak_genset_w > 0.95 * 1133e3, "{peak_genset_w} W");
    sb.assert_no_ipc_leftovers();
}

#[test]
fn a_can_stands_dc_power_is_estimated_through_its_efficiency_map() {
    // The CAN car (its simulated stands behind the frames report no DC power) on the truck's
    // transmission; the front unit's efficiency rises with torque, 0.7 at rest to 0.9 at 300 N·m.
    let config = include_str!("../../config/rigs/awd-car-can.toml")
        .replace(
            "cycle = \"builtin:hilrig-default\"",
            "cycle = \"builtin:accel-brake\"",
        )
        .replace("[run]\n", "[run]\nduration_s = 5.0\n")
        .replacen(
            "rotor_inertia_kgm2 = 0.05",
            "rotor_inertia_kgm2 = 0.05\nefficiency_map = { speeds_rpm = [0, 20000], \
             torques_nm = [0, 300], efficiency = [[0.7, 0.9], [0.7, 0.9]] }",
            1,
        )
        .replace("[driver]", "[energy]\npreset = \"truck_6x6\"\n\n[driver]");
    let sb = Sandbox::new("energy-map");
    let s = sb.run_ok("can.toml", &config, Duration::from_secs(240));
    assert_eq!(s["outcome"], "completed", "{s:#}");
    let messages = mcap_messages(std::path::Path::new(s["mcap"].as_str().unwrap()));
    let energy = topic_json(&messages, topic::PLANT_ENERGY);
    let feedback = topic_json(&messages, &topic::axle_feedback("front"));
    let rotor_kgm2 = 0.05;
    let mut checked = 0;
    for a in &feedback {
        let tick = a["consumed_tick"].as_u64().unwrap() as usize;
        let Some(e) = energy.get(tick) else { continue };
        assert_eq!(e["tick"].as_u64().unwrap() as usize, tick);
        assert!(
            a["pu_electrical_power_w"].is_null(),
            "a CAN stand reports no DC power"
        );
        let torque_nm = f(&a["shaft_torque_nm"]) + rotor_kgm2 * f(&a["shaft_accel_radps2"]);
        let mechanical_w = torque_nm * f(&a["shaft_speed_radps"]);
        let eta = 0.7 + 0.2 * (torque_nm.abs() / 300.0).min(1.0);
        let expected_w = if mechanical_w >= 0.0 {
            mechanical_w / eta
        } else {
            mechanical_w * eta
        };
        let booked_w = f(&e["unit_power_w"][0]);
        assert!(
            (booked_w - expected_w).abs() <= 1e-9 * expected_w.abs().max(1.0),
            "tick {tick}: booked {booked_w} W, the map gives {expected_w} W"
        );
        checked += 1;
    }
    assert!(checked > 4000, "{checked} ticks checked");
    sb.assert_no_ipc_leftovers();
}
