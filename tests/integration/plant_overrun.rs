//! A plant slower than its period is named as the cause, not a healthy unit: in realtime, a
//! tick whose period the plant overran (its commands went out after the next deadline) leaves
//! no unit time to answer, so it does not count against the unit's staleness budget; when the
//! silence passes the budget in such ticks, the rig faults with "the plant overran for N
//! periods". The plant overruns on purpose (`hilrig plant --inject stall@TICK+COUNT`: those
//! ticks last three periods longer), with real units answering as they always do.

use crate::harness::*;
use std::time::Duration;

/// Staleness budget of the case, ticks.
const BUDGET: u64 = 50;
/// The first tick that overruns, and how many do.
const STALL_AT: u64 = 500;
const STALL_TICKS: u64 = 300;

// Does not reproduce the staleness yet: with the plant stalled three periods per tick
// (`hilrig plant` and two dynos started by hand, no logger) both units still answered every
// late command before the next tick read it, so no tick was stale and the run completed
// (3000 ticks, 2 138 periods missed). The rule is in `answers.rs::judge_lateness`.
#[test]
#[ignore = "the injected stall does not make the units stale on this machine (see above)"]
fn a_plant_slower_than_its_period_is_named_and_no_unit_is_blamed() {
    let sb = Sandbox::new("plant-overrun");
    let config = car_config("realtime", "builtin:accel-brake", 3.0).replace(
        &format!("stale_feedback_ticks = {TEST_STALE_TICKS}"),
        &format!("stale_feedback_ticks = {BUDGET}"),
    );
    let path = sb.write("car.toml", &config);
    let path = path.to_str().unwrap();
    let stall = format!("stall@{STALL_AT}+{STALL_TICKS}");
    let plant = sb.spawn(&[
        "plant",
        path,
        "--hello-timeout",
        "30",
        "--result",
        "plant.json",
        "--inject",
        &stall,
    ]);
    let units: Vec<_> = ["front", "rear"]
        .into_iter()
        .map(|unit| sb.spawn(&["dyno", path, "--unit", unit, "--start-timeout", "30"]))
        .collect();
    let out = wait_output(plant, Duration::from_secs(60), "plant");
    for unit in units {
        let _ = wait_output(unit, Duration::from_secs(30), "dyno");
    }
    let report = read_json(&sb.dir.join("plant.json"));
    let first = &report["first_fault"];
    eprintln!(
        "stalled from tick {STALL_AT}: fault at tick {} after {} missed periods: {}",
        first["tick"], report["deadline_misses"], first["reason"]
    );
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
    let reason = first["reason"].as_str().unwrap();
    assert!(
        reason.starts_with("the plant overran for ")
            && reason.contains("period 1.00 ms): unit 'front' had no time to answer for 51 ticks"),
        "{report:#}"
    );
    assert_eq!(first["reaction"], "torque_off", "{report:#}");
    // Within the stalled span, once the budget is passed (every tick of it is stale unless a
    // unit answered within microseconds of a late command, which restarts the count).
    let tick = first["tick"].as_u64().unwrap();
    assert!(
        (STALL_AT + BUDGET + 1..STALL_AT + STALL_TICKS).contains(&tick),
        "{report:#}"
    );
    // Three periods per stalled tick at least.
    assert!(
        report["deadline_misses"].as_u64().unwrap() >= 3 * BUDGET,
        "{report:#}"
    );
    for reaction in report["reactions"].as_array().unwrap() {
        let why = reaction["reason"].as_str().unwrap();
        assert!(
            !why.contains("did not answer"),
            "a unit was blamed: {report:#}"
        );
    }
    sb.assert_no_ipc_leftovers();
}

#[test]
fn the_plants_injection_is_refused_on_a_real_rig() {
    let sb = Sandbox::new("plant-inject-can0");
    let config = include_str!("../../config/rigs/awd-car-can.toml")
        .replace("mode = \"lockstep\"", "mode = \"realtime\"")
        .replacen("\ninterface = \"sim\"", "\ninterface = \"can0\"", 1);
    let path = sb.write("can0.toml", &config);
    let out = sb.run(
        &["plant", path.to_str().unwrap(), "--inject", "stall@10"],
        Duration::from_secs(20),
    );
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--inject refused") && err.contains("'can0'"),
        "{err}"
    );
    sb.assert_no_ipc_leftovers();
}
