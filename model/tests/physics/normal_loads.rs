//! Test 2: normal loads against statics.

use hilrig_model::{AxleParams, GRAVITY_MPS2, RoadLoad, Vehicle, VehicleParams};

fn vehicle_with_axles(xs: &[f64], stiffness: &[f64]) -> Vehicle {
    let mut p = VehicleParams::example_car();
    p.road_load = RoadLoad::Coastdown {
        a_n: 0.0,
        b_n_per_mps: 0.0,
        c_n_per_mps2: 0.0,
    };
    p.axles = xs
        .iter()
        .zip(stiffness)
        .map(|(&x, &k)| {
            let mut a = AxleParams::example_car_axle(x);
            a.stiffness_rel = k;
            a
        })
        .collect();
    Vehicle::new(p, 0.0).unwrap()
}

#[test]
fn two_axles_exact_formula() {
    let v = Vehicle::new(VehicleParams::example_car(), 0.0).unwrap();
    let p = v.params().clone();
    let (m, h) = (p.mass_kg, p.cg_height_m);
    let (lf, lr) = (1.3, 1.5);
    let l = lf + lr;
    for &(accel, speed, grade) in &[
        (0.0, 0.0, 0.0),
        (3.0, 10.0, 0.0),
        (-8.0, 25.0, 0.0),
        (0.5, 5.0, 0.18),
        (-1.0, 20.0, -0.18),
    ] {
        let theta: f64 = f64::atan(grade);
        let f_aero = p.road_load.aero_force_n(speed);
        // docs/physics.md, "Normal loads and load transfer" (aero acting at the CG height).
        let fz_f = (m * GRAVITY_MPS2 * theta.cos() * lr
            - m * (accel + GRAVITY_MPS2 * theta.sin()) * h
            - f_aero * h)
            / l;
        let fz_r = m * GRAVITY_MPS2 * theta.cos() - fz_f;
        let mut out = [0.0; 2];
        v.normal_loads(accel, speed, grade, &mut out);
        assert!((out[0] - fz_f).abs() < 1e-6, "{out:?} vs {fz_f}");
        assert!((out[1] - fz_r).abs() < 1e-6, "{out:?} vs {fz_r}");
    }
    // Static, flat: the front carries m·g·lr/L.
    let mut out = [0.0; 2];
    v.normal_loads(0.0, 0.0, 0.0, &mut out);
    assert!((out[0] - m * GRAVITY_MPS2 * lr / l).abs() < 1e-9);
}

#[test]
fn two_axles_order_does_not_matter_and_wheelie_clamps() {
    // Rear axle listed first.
    let v = vehicle_with_axles(&[-1.5, 1.3], &[1.0, 1.0]);
    let mut out = [0.0; 2];
    v.normal_loads(0.0, 0.0, 0.0, &mut out);
    let w = 1800.0 * GRAVITY_MPS2;
    assert!((out[1] - w * 1.5 / 2.8).abs() < 1e-9);
    // A huge acceleration would lift the front: clamped to 0, the rear carries the weight.
    v.normal_loads(50.0, 0.0, 0.0, &mut out);
    assert_eq!(out[1], 0.0);
    assert!((out[0] - w).abs() < 1e-9);
}

#[test]
fn one_axle_carries_everything() {
    let v = vehicle_with_axles(&[0.0], &[1.0]);
    let mut out = [0.0; 1];
    v.normal_loads(2.0, 10.0, 0.1, &mut out);
    let cos = 1.0 / (1.0f64 + 0.01).sqrt();
    assert!((out[0] - 1800.0 * GRAVITY_MPS2 * cos).abs() < 1e-9);
}

#[test]
fn three_and_four_axles_balance_and_stiffness() {
    for (xs, ks) in [
        (vec![1.5, -1.0, -2.4], vec![1.0, 1.0, 1.0]),
        (vec![2.0, 0.8, -1.2, -2.0], vec![1.0, 1.0, 1.5, 1.5]),
    ] {
        let v = vehicle_with_axles(&xs, &ks);
        for &(accel, grade) in &[
            (0.0, 0.0),
            (2.0, 0.0),
            (-5.0, 0.0),
            (0.0, 0.18),
            (1.0, -0.18),
        ] {
            let mut out = [0.0; 4];
            v.normal_loads(accel, 0.0, grade, &mut out[..xs.len()]);
            let sum: f64 = out.iter().sum();
            let cos = 1.0 / (1.0f64 + grade * grade).sqrt();
            let w_normal = 1800.0 * GRAVITY_MPS2 * cos;
            assert!(
                (sum - w_normal).abs() < 1e-6 * w_normal,
                "sum {sum} vs {w_normal}"
            );
            assert!(out.iter().all(|f| *f >= 0.0));
            // Pitch balance about the CG (no axle lifted here): Σ Fz·x = −m(a + g sin θ)·h.
            let sin = grade * cos;
            let moment: f64 = out.iter().zip(&xs).map(|(f, x)| f * x).sum();
            let expected = -1800.0 * (accel + GRAVITY_MPS2 * sin) * 0.55;
            assert!(
                (moment - expected).abs() < 1e-6 * w_normal,
                "{moment} vs {expected}"
            );
        }
    }
    // Symmetric tandem: equal stiffness → equal loads on the two rear axles only if symmetric;
    // a stiffer axle at the same position as a softer one carries more.
    let v = vehicle_with_axles(&[1.5, -1.0, -1.0], &[1.0, 1.0, 3.0]);
    let mut out = [0.0; 3];
    v.normal_loads(0.0, 0.0, 0.0, &mut out);
    assert!((out[2] / out[1] - 3.0).abs() < 1e-9, "{out:?}");
    // Stiffening one axle of three shifts load onto it.
    let soft = vehicle_with_axles(&[1.5, -0.7, -1.7], &[1.0, 1.0, 1.0]);
    let stiff = vehicle_with_axles(&[1.5, -0.7, -1.7], &[1.0, 2.0, 1.0]);
    let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    soft.normal_loads(0.0, 0.0, 0.0, &mut a);
    stiff.normal_loads(0.0, 0.0, 0.0, &mut b);
    assert!(b[1] > a[1] * 1.2, "{a:?} {b:?}");
    // Braking shifts load forward.
    let mut braking = [0.0; 3];
    soft.normal_loads(-6.0, 0.0, 0.0, &mut braking);
    assert!(braking[0] > a[0] && braking[2] < a[2]);
}

#[test]
fn three_axles_lifted_axle_is_clamped_and_renormalised() {
    let v = vehicle_with_axles(&[1.5, -1.0, -2.4], &[1.0, 1.0, 1.0]);
    let mut out = [0.0; 3];
    v.normal_loads(100.0, 0.0, 0.0, &mut out); // absurd launch lifts the front
    assert_eq!(out[0], 0.0);
    let sum: f64 = out.iter().sum();
    assert!((sum - 1800.0 * GRAVITY_MPS2).abs() < 1e-6);
}

#[test]
fn step_reports_loads_with_transfer() {
    // Braking hard: the reported loads shift forward and sum to the weight.
    let mut v = Vehicle::new(VehicleParams::example_car(), 20.0).unwrap();
    let inputs = [hilrig_model::AxleInput {
        shaft_torque_nm: 0.0,
        brake: 0.6,
        ..Default::default()
    }; 2];
    for _ in 0..300 {
        v.step(1e-3, hilrig_model::Road::default(), &inputs);
    }
    let s = v.state();
    let sum = s.axles[0].fz_n + s.axles[1].fz_n;
    assert!((sum - 1800.0 * GRAVITY_MPS2).abs() < 1e-6);
    let mut static_loads = [0.0; 2];
    v.normal_loads(0.0, 0.0, 0.0, &mut static_loads);
    assert!(
        s.axles[0].fz_n > static_loads[0] + 1000.0,
        "{:?}",
        s.axles[0]
    );
}
