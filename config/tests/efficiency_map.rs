//! `[[unit]] efficiency_map`: η over speed and torque, for simulated stands, virtual units and
//! (for the plant's estimate of their DC power) CAN stands; refused with the key named when its
//! grid is not one.

use hilrig_config::{Backend, parse};

const BASE: &str = include_str!("../rigs/awd-car.toml");
const CAN: &str = include_str!("../rigs/awd-car-can.toml");

/// The built-in car with `extra` added to its first `[[unit]]` (after its `id` line).
fn car_with(extra: &str) -> String {
    BASE.replacen(
        "id = \"front\"\nbackend",
        &format!("id = \"front\"\n{extra}\nbackend"),
        1,
    )
}

#[test]
fn a_map_is_read_in_rpm_and_interpolated() {
    let rig = parse(
        &car_with(
            "efficiency_map = { speeds_rpm = [0, 3000, 6000], torques_nm = [0, 300], \
             efficiency = [[0.6, 0.8], [0.7, 0.9], [0.8, 0.95]] }",
        ),
        "car.toml",
        None,
    )
    .unwrap();
    let pu = rig.units[0].power_unit();
    let rpm = std::f64::consts::PI / 30.0;
    assert!((pu.efficiency_at(0.0, 0.0) - 0.6).abs() < 1e-12);
    assert!((pu.efficiency_at(300.0, 3000.0 * rpm) - 0.9).abs() < 1e-12);
    // Halfway in both: the mean of the cell's corners.
    let mid = pu.efficiency_at(150.0, 4500.0 * rpm);
    assert!(
        (mid - (0.7 + 0.9 + 0.8 + 0.95) / 4.0).abs() < 1e-12,
        "{mid}"
    );
    // Generating reads the same point: P_el = P_m·η.
    assert!(
        (pu.electrical_power_w(-300.0, 3000.0 * rpm) + 300.0 * 3000.0 * rpm * 0.9).abs() < 1e-6
    );
    // The other unit keeps its constant efficiency.
    assert!(rig.units[1].power_unit().efficiency_map.is_none());
}

#[test]
fn a_can_stand_on_a_real_interface_takes_a_map_for_the_plants_estimate() {
    let text = CAN
        .replace("mode = \"lockstep\"", "mode = \"realtime\"")
        .replace("interface = \"sim\"", "interface = \"vcan0\"")
        .replacen(
            "rotor_inertia_kgm2 = 0.05",
            "rotor_inertia_kgm2 = 0.05\nefficiency_map = { speeds_rpm = [0, 10000], \
             torques_nm = [0, 300], efficiency = [[0.7, 0.9], [0.8, 0.95]] }",
            1,
        );
    let rig = parse(&text, "can.toml", None).unwrap_or_else(|e| panic!("{e}"));
    let Backend::Can(can) = &rig.units[0].backend else {
        panic!("a CAN unit")
    };
    assert!(can.power_unit.efficiency_map.is_some());
}

#[test]
fn a_bad_map_is_refused_with_its_key() {
    for (extra, key, words) in [
        (
            "efficiency = 0.9\nefficiency_map = { speeds_rpm = [0, 1], torques_nm = [0, 1], \
             efficiency = [[0.9, 0.9], [0.9, 0.9]] }",
            "unit[0].efficiency_map",
            "not both",
        ),
        (
            "efficiency_map = { speeds_rpm = [0, 3000, 2000], torques_nm = [0, 1], \
             efficiency = [[0.9, 0.9], [0.9, 0.9], [0.9, 0.9]] }",
            "unit[0].efficiency_map.speeds_rpm",
            "2000",
        ),
        (
            "efficiency_map = { speeds_rpm = [0, 3000], torques_nm = [0, 100], \
             efficiency = [[0.9, 0.9]] }",
            "unit[0].efficiency_map.efficiency",
            "one row per speed",
        ),
        (
            "efficiency_map = { speeds_rpm = [0, 3000], torques_nm = [0, 100], \
             efficiency = [[0.9, 0.9], [0.9, 1.2]] }",
            "unit[0].efficiency_map.efficiency",
            "(0, 1]",
        ),
        (
            "efficiency_map = { speeds_rpm = [0, 3000], torques = [0, 100], \
             efficiency = [[0.9, 0.9], [0.9, 0.9]] }",
            "torques",
            "torques_nm",
        ),
    ] {
        let err = parse(&car_with(extra), "car.toml", None)
            .expect_err(extra)
            .to_string();
        assert!(
            err.contains("car.toml") && err.contains(key) && err.contains(words),
            "{extra}\n→ {err}"
        );
        assert!(!err.contains("panicked"));
    }
}
