//! The method's coupling error: the same vehicle and cycle driven (a) by ideal torque sources
//! inside the plant and (b) through the dyno loop — each axle's simulated stand tracking the
//! virtual shaft speed, its measured shaft torque fed back one tick later, exactly as the plant
//! and dyno processes exchange them in lockstep (which computes the same numbers bit for bit;
//! see `determinism`). The difference is what the virtual-physical coupling itself costs.
//!
//! Where the difference comes from, and the tolerance: the stand's power unit answers its
//! request with a first-order lag (τ = 5 ms), the sensor reading is 0.5 ms late, and the loop
//! adds one 1 ms tick, ≈ 6.5 ms in all. A torque ramping at dT/dt trails by ≈ dT/dt·6.5 ms; the
//! driver moves the pedal at up to ≈ 3 /s, i.e. ≈ 1000 N·m/s on a 300 N·m unit, so the error
//! peaks near 6.5 N·m (≈ 2 % of peak) during pedal transients and is ≈ 0 in steady driving.
//! Bounds: per-axle torque difference RMS < 2 % of the unit's peak torque; speed traces within
//! 0.2 km/h everywhere (a force error of a few N·m·G/r for a few ms moves an 1850 kg car by
//! far less). Measured: 0.16–0.54 % and ≤ 0.065 km/h (`cargo test --test integration coupling
//! -- --nocapture` prints them).

use hilrig_config::{Backend, CycleSpec};
use hilrig_model::{AxleInput, Driver, Road, Vehicle};
use hilrig_stand::{Stand, StandCommand};

struct Trace {
    speed_mps: Vec<f64>,
    torque_nm: Vec<Vec<f64>>,
}

/// Runs the built-in car on `cycle`; `through_stands` picks (b) over (a).
fn drive(cycle: &str, through_stands: bool) -> Trace {
    let mut rig = hilrig_config::load("builtin:awd-car").unwrap();
    rig.driver.cycle = CycleSpec::Table {
        label: cycle.to_string(),
        cycle: hilrig_model::Cycle::builtin(cycle).unwrap(),
    };
    let CycleSpec::Table { cycle, .. } = &rig.driver.cycle else { unreachable!() };
    let mut cycle = cycle.clone();
    let dt_s = rig.period_s();
    let mut vehicle = Vehicle::new(rig.vehicle.clone(), 0.0).unwrap();
    let mut driver = Driver::new(rig.driver.params.clone());
    let stand_params: Vec<_> = rig
        .units
        .iter()
        .map(|u| match &u.backend {
            Backend::Sim(p) => p.clone(),
        })
        .collect();
    let mut stands: Vec<Stand> = stand_params.iter().map(|p| Stand::new(p.clone(), 0.0).unwrap()).collect();
    let mut measured_nm = vec![0.0; rig.units.len()];
    let n_axles = rig.axles.len();
    let mut inputs = vec![AxleInput::default(); n_axles];
    let mut trace = Trace {
        speed_mps: Vec::new(),
        torque_nm: vec![Vec::new(); rig.units.len()],
    };
    let ticks = (cycle.duration_s() / dt_s).round() as usize;
    for _ in 0..ticks {
        let state = *vehicle.state();
        let target = cycle.sample(state.time_s);
        let pedals = driver.update(dt_s, target, state.speed_mps);
        for (ui, unit) in rig.units.iter().enumerate() {
            let axle = &state.axles[unit.axle];
            let pu = &stand_params[ui].power_unit;
            inputs[unit.axle].shaft_torque_nm = if through_stands {
                measured_nm[ui]
            } else {
                // An ideal source delivers the request at once; the sensor of a perfect stand
                // reads it minus the rotor's inertia torque (the model adds that back).
                pu.torque_request_nm(pedals.accel, 0.0, axle.shaft_speed_radps)
                    - pu.inertia_kgm2 * axle.shaft_accel_radps2
            };
            trace.torque_nm[ui].push(inputs[unit.axle].shaft_torque_nm + pu.inertia_kgm2 * axle.shaft_accel_radps2);
        }
        for input in &mut inputs {
            input.brake = pedals.brake;
        }
        vehicle.step(dt_s, Road { grade: target.grade, ..Road::default() }, &inputs);
        let state = vehicle.state();
        for (ui, unit) in rig.units.iter().enumerate() {
            let axle = &state.axles[unit.axle];
            let m = stands[ui].step(
                dt_s,
                &StandCommand {
                    shaft_speed_setpoint_radps: axle.shaft_speed_radps,
                    shaft_accel_setpoint_radps2: axle.shaft_accel_radps2,
                    pedal: pedals.accel,
                    regen: 0.0,
                },
            );
            measured_nm[ui] = m.shaft_torque_nm;
        }
        trace.speed_mps.push(state.speed_mps);
    }
    trace
}

#[test]
fn dyno_loop_reproduces_ideal_torque_sources() {
    for cycle in ["accel-brake", "hill-18", "hilrig-default"] {
        let ideal = drive(cycle, false);
        let looped = drive(cycle, true);
        let speed_max_kmh = ideal
            .speed_mps
            .iter()
            .zip(&looped.speed_mps)
            .map(|(a, b)| (a - b).abs() * 3.6)
            .fold(0.0, f64::max);
        let rig = hilrig_config::load("builtin:awd-car").unwrap();
        for (ui, unit) in rig.units.iter().enumerate() {
            let a = &ideal.torque_nm[ui];
            let b = &looped.torque_nm[ui];
            let rms = (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
            let rel = rms / unit.peak_torque_nm();
            eprintln!(
                "coupling {cycle}: unit {} torque difference rms {rms:.2} N·m = {:.2} % of peak; speed max {speed_max_kmh:.3} km/h",
                unit.id,
                100.0 * rel
            );
            assert!(rel < 0.02, "{cycle}: unit {} torque rms difference {:.2} % of peak", unit.id, 100.0 * rel);
        }
        assert!(speed_max_kmh < 0.2, "{cycle}: speed traces differ by up to {speed_max_kmh} km/h");
    }
}
