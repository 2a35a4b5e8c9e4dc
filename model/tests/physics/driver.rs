//! Test 8: the driver closes the loop around the vehicle with ideal torque sources
//! (shaft torque = accelerator · T_max) and follows the built-in cycles.

use hilrig_model::{AxleInput, Cycle, Driver, DriverParams, Pedals, Road, Vehicle, VehicleParams};

const SHAFT_TORQUE_MAX_NM: f64 = 200.0;

struct Run {
    mean_abs_error_kmh: f64,
    max_abs_error_kmh: f64,
    final_speed_mps: f64,
    final_pedals: Pedals,
}

fn follow(cycle_name: &str, dt_s: f64) -> Run {
    let params = VehicleParams::example_car();
    let drive_force_n: f64 = params
        .axles
        .iter()
        .map(|a| a.gear_ratio * a.gear_efficiency_drive * SHAFT_TORQUE_MAX_NM / a.wheel_radius_m)
        .sum();
    let brake_force_n: f64 = params
        .axles
        .iter()
        .map(|a| a.brake_torque_max_nm / a.wheel_radius_m)
        .sum();
    let mut driver = Driver::new(DriverParams {
        kp_per_mps: 0.5,
        ki_per_m: 0.1,
        max_drive_force_n: drive_force_n,
        max_brake_force_n: brake_force_n,
        mass_eff_kg: params.effective_mass_kg(),
        road_load: params.road_load.clone(),
        mass_kg: params.mass_kg,
    });
    let mut cycle = Cycle::builtin(cycle_name).unwrap();
    let mut vehicle = Vehicle::new(params, 0.0).unwrap();
    let steps = (cycle.duration_s() / dt_s).round() as usize;
    let (mut sum_err, mut max_err) = (0.0, 0.0f64);
    let mut pedals = Pedals::default();
    for _ in 0..steps {
        let t = vehicle.state().time_s;
        let target = cycle.sample(t);
        pedals = driver.update(dt_s, target, vehicle.state().speed_mps);
        assert!(pedals.accel == 0.0 || pedals.brake == 0.0, "{pedals:?}");
        assert!((0.0..=1.0).contains(&pedals.accel) && (0.0..=1.0).contains(&pedals.brake));
        let input = AxleInput {
            shaft_torque_nm: pedals.accel * SHAFT_TORQUE_MAX_NM,
            brake: pedals.brake,
            ..Default::default()
        };
        vehicle.step(dt_s, Road::with_grade(target.grade), &[input; 2]);
        let err =
            (cycle.sample(vehicle.state().time_s).speed_mps - vehicle.state().speed_mps).abs();
        sum_err += err;
        max_err = max_err.max(err);
    }
    Run {
        mean_abs_error_kmh: sum_err / steps as f64 * 3.6,
        max_abs_error_kmh: max_err * 3.6,
        final_speed_mps: vehicle.state().speed_mps,
        final_pedals: pedals,
    }
}

#[test]
fn follows_accel_brake_within_1_kmh() {
    for dt in [1e-4, 1e-3] {
        let r = follow("accel-brake", dt);
        println!(
            "accel-brake dt {dt}: mean |error| {:.3} km/h, max {:.2} km/h",
            r.mean_abs_error_kmh, r.max_abs_error_kmh
        );
        assert!(r.mean_abs_error_kmh < 1.0);
        assert!(r.final_speed_mps.abs() < 0.01);
        assert!(r.final_pedals.brake >= 0.3, "holds the brake at the end");
    }
}

#[test]
fn follows_the_hill_and_the_default_cycle() {
    for name in ["hill-18", "hilrig-default"] {
        let r = follow(name, 1e-3);
        println!(
            "{name}: mean |error| {:.3} km/h, max {:.2} km/h",
            r.mean_abs_error_kmh, r.max_abs_error_kmh
        );
        assert!(r.mean_abs_error_kmh < 1.0);
        assert!(r.final_speed_mps.abs() < 0.01);
    }
}

#[test]
fn holds_on_a_grade_at_standstill() {
    let params = VehicleParams::example_car();
    let mut driver = Driver::new(DriverParams {
        kp_per_mps: 0.5,
        ki_per_m: 0.1,
        max_drive_force_n: 10_000.0,
        max_brake_force_n: 18_750.0,
        mass_eff_kg: params.effective_mass_kg(),
        road_load: params.road_load.clone(),
        mass_kg: params.mass_kg,
    });
    let target = hilrig_model::CycleSample {
        speed_mps: 0.0,
        accel_mps2: 0.0,
        grade: 0.18,
    };
    let p = driver.update(1e-3, target, 0.0);
    assert_eq!(p.accel, 0.0);
    assert!(p.brake >= 0.3);
    // Starting off (target accelerating) releases the brake and drives.
    let launch = hilrig_model::CycleSample {
        speed_mps: 0.0,
        accel_mps2: 1.0,
        grade: 0.18,
    };
    let p = driver.update(1e-3, launch, 0.0);
    assert!(p.accel > 0.0 && p.brake == 0.0);
}
