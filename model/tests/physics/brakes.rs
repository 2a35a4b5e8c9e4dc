//! Test 3: the friction brakes hold a car on 18 % without creep or chatter; releasing them
//! lets it roll back.

use crate::common;

use hilrig_model::{AxleInput, Road, Vehicle, VehicleParams};

#[test]
fn brake_holds_on_18_percent_for_60_s_and_release_rolls_back() {
    for dt_s in [1e-4_f64, 1e-3, 2e-3] {
        let mut v = Vehicle::new(VehicleParams::example_car(), 0.0).unwrap();
        let road = Road::with_grade(0.18);
        let hold = [AxleInput {
            shaft_torque_nm: 0.0,
            brake: 1.0,
            ..Default::default()
        }; 2];
        let steps = (60.0 / dt_s).round() as usize;
        let mut settled_x = 0.0;
        let mut max_abs_x: f64 = 0.0;
        for k in 0..steps {
            v.step(dt_s, road, &hold);
            let s = v.state();
            max_abs_x = max_abs_x.max(s.distance_m.abs());
            assert!(
                s.axles[0].held && s.axles[1].held,
                "brake slipped at step {k}"
            );
            if k == (5.0 / dt_s) as usize {
                settled_x = s.distance_m;
            }
        }
        let s = *v.state();
        // The only motion is the tyre's elastic deflection under the grade force
        // (F/k ≈ m·g·sin θ·σ/(Fz·Cκ) ≈ 1.7 mm), no creep after it settled.
        println!(
            "dt {dt_s}: max |x| {:.3} mm, drift from 5 s to 60 s {:.2e} m",
            max_abs_x * 1e3,
            s.distance_m - settled_x
        );
        assert!(max_abs_x < 0.01, "moved {max_abs_x} m");
        assert!((s.distance_m - settled_x).abs() < 1e-5);
        assert!(s.speed_mps.abs() < 1e-6);
        assert!(s.axles.iter().take(2).all(|a| a.omega_radps == 0.0));
        // Held brakes carry the grade: Σ brake torque / r ≈ m·g·sin θ (minus nothing: no
        // rolling resistance at rest).
        let grade_force_n = 1800.0 * hilrig_model::GRAVITY_MPS2 * 0.18 / (1.0f64 + 0.0324).sqrt();
        let brake_force_n: f64 = s
            .axles
            .iter()
            .take(2)
            .map(|a| a.brake_torque_nm / 0.32)
            .sum();
        assert!((brake_force_n - grade_force_n).abs() < 0.01 * grade_force_n);

        // Release: the car rolls back down the hill.
        let release = [AxleInput::default(); 2];
        for _ in 0..(3.0 / dt_s) as usize {
            v.step(dt_s, road, &release);
        }
        let s = v.state();
        assert!(s.speed_mps < -2.0, "speed {} after release", s.speed_mps);
        assert!(s.distance_m < -2.0);
        assert!(!s.axles[0].held);
    }
}

#[test]
fn partial_brake_too_weak_slips_against_motion() {
    // 5 % brake (150 N·m per axle) cannot hold 18 %: the wheels turn backwards, braked.
    let mut v = Vehicle::new(VehicleParams::example_car(), 0.0).unwrap();
    let weak = [AxleInput {
        shaft_torque_nm: 0.0,
        brake: 0.05,
        ..Default::default()
    }; 2];
    for _ in 0..2000 {
        v.step(1e-3, Road::with_grade(0.18), &weak);
    }
    let s = v.state();
    assert!(s.speed_mps < -0.5);
    assert!(!s.axles[0].held);
    assert!((s.axles[0].brake_torque_nm - 150.0).abs() < 1e-9);
    assert!(s.energy.brake_j > 0.0);
}

#[test]
fn braking_to_a_stop_on_the_flat_stays_stopped() {
    let mut v = Vehicle::new(VehicleParams::example_car(), 15.0).unwrap();
    let brake = [AxleInput {
        shaft_torque_nm: 0.0,
        brake: 0.5,
        ..Default::default()
    }; 2];
    let mut x = Vec::new();
    for _ in 0..10_000 {
        v.step(1e-3, Road::default(), &brake);
        x.push(v.state().distance_m);
    }
    let s = v.state();
    assert!(s.speed_mps.abs() < 1e-6);
    assert!(s.axles[0].held && s.axles[1].held);
    // Stopped at ≈ 2.9 s; the body rocks on the tyre spring (≈ 5 Hz, decay time ≈ 0.3 s) and
    // is then at rest: over the last 3 s it moves less than 10 µm and no step exceeds 1 µm.
    let tail = &x[7000..];
    println!(
        "stop on the flat: motion over the last 3 s {:.2e} m",
        tail[tail.len() - 1] - tail[0]
    );
    assert!((tail[tail.len() - 1] - tail[0]).abs() < 1e-5);
    assert!(common::max_jump(tail) < 1e-6);
}
