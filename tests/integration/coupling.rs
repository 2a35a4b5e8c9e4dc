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
//! far less). Measured: 0.15–0.41 % and ≤ 0.048 km/h (`cargo test --test integration coupling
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
    let CycleSpec::Table { cycle, .. } = &rig.driver.cycle else {
        unreachable!()
    };
    let mut cycle = cycle.clone();
    let dt_s = rig.period_s();
    let mut vehicle = Vehicle::new(rig.vehicle.clone(), 0.0).unwrap();
    let mut driver = Driver::new(rig.driver.params.clone());
    let stand_params: Vec<_> = rig
        .units
        .iter()
        .map(|u| match &u.backend {
            Backend::Sim(p) => p.clone(),
            Backend::Can(_) | Backend::Virtual(_) => {
                unreachable!("the built-in car's units are simulated stands")
            }
        })
        .collect();
    let mut stands: Vec<Stand> = stand_params
        .iter()
        .map(|p| Stand::new(p.clone(), 0.0).unwrap())
        .collect();
    let mut measured_nm = vec![0.0; rig.units.len()];
    let mut measured_accel = vec![0.0; rig.units.len()];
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
            let input = &mut inputs[unit.axle];
            if through_stands {
                input.shaft_torque_nm = measured_nm[ui];
                input.shaft_accel_radps2 = measured_accel[ui];
            } else {
                // An ideal source: the request, at once, with no rotor ahead of a sensor.
                input.shaft_torque_nm =
                    pu.torque_request_nm(pedals.accel, 0.0, axle.shaft_speed_radps);
                input.shaft_accel_radps2 = 0.0;
            }
            // The unit torque the vehicle integrates (sensor torque + rotor inertia torque).
            trace.torque_nm[ui]
                .push(input.shaft_torque_nm + pu.inertia_kgm2 * input.shaft_accel_radps2);
        }
        for input in &mut inputs {
            input.brake = pedals.brake;
        }
        vehicle.step(
            dt_s,
            Road {
                grade: target.grade,
                ..Road::default()
            },
            &inputs,
        );
        let state = vehicle.state();
        for (ui, unit) in rig.units.iter().enumerate() {
            let axle = &state.axles[unit.axle];
            let before_radps = stands[ui].measurement().shaft_speed_radps;
            let m = stands[ui].step(
                dt_s,
                &StandCommand {
                    shaft_speed_setpoint_radps: axle.shaft_speed_radps,
                    shaft_accel_setpoint_radps2: axle.shaft_accel_radps2,
                    pedal: pedals.accel,
                    regen: 0.0,
                    ..Default::default()
                },
            );
            measured_nm[ui] = m.shaft_torque_nm;
            measured_accel[ui] = (m.shaft_speed_radps - before_radps) / dt_s;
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
            let rms = (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64)
                .sqrt();
            let rel = rms / unit.peak_torque_nm();
            eprintln!(
                "coupling {cycle}: unit {} torque difference rms {rms:.2} N·m = {:.2} % of peak; speed max {speed_max_kmh:.3} km/h",
                unit.id,
                100.0 * rel
            );
            assert!(
                rel < 0.02,
                "{cycle}: unit {} torque rms difference {:.2} % of peak",
                unit.id,
                100.0 * rel
            );
        }
        assert!(
            speed_max_kmh < 0.2,
            "{cycle}: speed traces differ by up to {speed_max_kmh} km/h"
        );
    }
}

/// Wheel spin on ice, full pedal from standstill, each dyno 5× heavier than its axle's virtual
/// inertia seen at the shaft (J/G²): the tyre lets go, the wheel (and the setpoint) accelerates
/// far faster than the car, and the dyno must follow it with its own, larger inertia — adding
/// the torque to accelerate itself (thesis §2.1.1), not adding a flywheel.
#[test]
fn dyno_follows_wheel_spin_on_ice_with_five_times_the_inertia() {
    let text = include_str!("../../config/rigs/awd-car.toml")
        .replace("tyre = \"dry_asphalt\"", "tyre = \"ice\"");
    let mut rig = hilrig_config::parse(&text, "ice.toml", None).unwrap();
    let dt_s = rig.period_s();
    for unit in &mut rig.units {
        let axle = &rig.vehicle.axles[unit.axle];
        let Backend::Sim(stand) = &mut unit.backend else {
            unreachable!("the built-in car's units are simulated")
        };
        let virtual_at_shaft = axle.inertia_kgm2 / (axle.gear_ratio * axle.gear_ratio);
        stand.dyno.inertia_kgm2 = 5.0 * virtual_at_shaft;
        let total = stand.dyno.inertia_kgm2 + stand.power_unit.inertia_kgm2;
        stand.dyno.tune_speed_loop(
            total,
            hilrig_stand::params::DEFAULT_SPEED_LOOP_BANDWIDTH_RADPS,
        );
        // A slip-test dyno: its rate limit is what its own torque can do to the stand's
        // inertia (the unit's torque helps while the wheel spins up).
        stand.dyno.setpoint_rate_limit_radps2 = 0.8 * stand.dyno.torque_max_nm / total;
    }
    let mut vehicle = Vehicle::new(rig.vehicle.clone(), 0.0).unwrap();
    let mut stands: Vec<Stand> = rig
        .units
        .iter()
        .map(|u| match &u.backend {
            Backend::Sim(p) => Stand::new(p.clone(), 0.0).unwrap(),
            Backend::Can(_) | Backend::Virtual(_) => {
                unreachable!("the built-in car's units are simulated stands")
            }
        })
        .collect();
    let mut inputs = vec![AxleInput::default(); rig.axles.len()];
    let pedal = 0.5;
    let mut worst_error_radps: f64 = 0.0;
    let mut peak_slip: f64 = 0.0;
    let mut peak_setpoint: f64 = 0.0;
    for tick in 0..3000 {
        vehicle.step(dt_s, Road::default(), &inputs);
        let state = vehicle.state();
        for (ui, unit) in rig.units.iter().enumerate() {
            let axle = &state.axles[unit.axle];
            let before_radps = stands[ui].measurement().shaft_speed_radps;
            let m = stands[ui].step(
                dt_s,
                &StandCommand {
                    shaft_speed_setpoint_radps: axle.shaft_speed_radps,
                    shaft_accel_setpoint_radps2: axle.shaft_accel_radps2,
                    pedal,
                    regen: 0.0,
                    ..Default::default()
                },
            );
            inputs[unit.axle].shaft_torque_nm = m.shaft_torque_nm;
            inputs[unit.axle].shaft_accel_radps2 = (m.shaft_speed_radps - before_radps) / dt_s;
            // Kinematic slip (ω·r − v)/max(ω·r, v): the transient slip state is clamped.
            let wheel_mps = axle.omega_radps * rig.vehicle.axles[unit.axle].wheel_radius_m;
            let kinematic =
                (wheel_mps - state.speed_mps) / wheel_mps.abs().max(state.speed_mps.abs()).max(0.1);
            peak_slip = peak_slip.max(kinematic);
            peak_setpoint = peak_setpoint.max(axle.shaft_speed_radps);
            if tick > 100 {
                // The stand answers the setpoint of the tick it was sent; compare like for like.
                worst_error_radps =
                    worst_error_radps.max((m.shaft_speed_radps - axle.shaft_speed_radps).abs());
            }
        }
    }
    eprintln!(
        "spin on ice: peak slip {peak_slip:.2}, peak shaft setpoint {peak_setpoint:.0} rad/s, worst tracking error {worst_error_radps:.2} rad/s"
    );
    assert!(
        peak_slip > 0.5,
        "the wheels must really spin (peak slip {peak_slip})"
    );
    assert!(vehicle.state().speed_mps.is_finite());
    // Within 2 % of the highest shaft speed: the dyno keeps up with a wheel that spins up.
    assert!(
        worst_error_radps < 0.02 * peak_setpoint,
        "tracking error {worst_error_radps} rad/s at setpoints up to {peak_setpoint} rad/s"
    );
}
