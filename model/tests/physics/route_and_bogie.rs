//! Tandem bogies (load split 50/50, statics), friction zones (adhesion changes only inside the
//! zone, per axle by its own position) and the grade profile (linear interpolation, replaces
//! the cycle's grade).

use hilrig_model::{
    AxleInput, AxleParams, FrictionZone, GRAVITY_MPS2, ModelError, Road, RoadLoad, Route,
    TandemBogie, TyreCurve, Vehicle, VehicleParams, ZoneFriction,
};

fn vehicle(xs: &[f64], ks: &[f64], bogies: &[[usize; 2]]) -> Result<Vehicle, ModelError> {
    let mut p = VehicleParams::example_car();
    p.mass_kg = 24_000.0;
    p.cg_height_m = 1.2;
    p.road_load = RoadLoad::Coastdown {
        a_n: 0.0,
        b_n_per_mps: 0.0,
        c_n_per_mps2: 0.0,
    };
    p.axles = xs
        .iter()
        .zip(ks)
        .map(|(&x, &k)| {
            let mut a = AxleParams::example_car_axle(x);
            a.stiffness_rel = k;
            a
        })
        .collect();
    p.bogies = bogies.iter().map(|&axles| TandemBogie { axles }).collect();
    Vehicle::new(p, 0.0)
}

const CASES: [(f64, f64); 5] = [
    (0.0, 0.0),
    (2.0, 0.0),
    (-5.0, 0.0),
    (0.0, 0.18),
    (1.0, -0.18),
];

/// Two supports at +lf (front) and −lb (rear): Fz_f = (W·lb − M)/(lf + lb), M = m(a + g sin θ)h.
fn two_support_front_n(m: f64, h: f64, lf: f64, lb: f64, accel: f64, grade: f64) -> (f64, f64) {
    let cos = 1.0 / (1.0 + grade * grade).sqrt();
    let w = m * GRAVITY_MPS2 * cos;
    let moment = m * (accel + GRAVITY_MPS2 * grade * cos) * h;
    let front = (w * lb - moment) / (lf + lb);
    (front, w - front)
}

#[test]
fn three_axle_truck_with_rear_tandem_is_the_two_support_formula() {
    // Front 2.6 m, tandem at −1.3 / −2.7 m (centre −2.0 m); stiffnesses do not matter any
    // more: two supports are statically determinate.
    for ks in [[0.8, 1.0, 1.0], [1.0, 3.0, 0.5]] {
        let v = vehicle(&[2.6, -1.3, -2.7], &ks, &[[1, 2]]).unwrap();
        for (accel, grade) in CASES {
            let mut out = [0.0; 3];
            v.normal_loads(accel, 0.0, grade, &mut out);
            let (front, rear) = two_support_front_n(24_000.0, 1.2, 2.6, 2.0, accel, grade);
            assert!((out[0] - front).abs() < 1e-6 * front, "{out:?} vs {front}");
            assert_eq!(out[1], out[2], "50/50 split");
            assert!((out[1] + out[2] - rear).abs() < 1e-6 * rear);
            let cos = 1.0 / (1.0f64 + grade * grade).sqrt();
            let sum: f64 = out.iter().sum();
            assert!((sum - 24_000.0 * GRAVITY_MPS2 * cos).abs() < 1e-6 * sum);
        }
    }
    // Without the bogie the same truck shares the rear load unequally (stiffness solve).
    let v = vehicle(&[2.6, -1.3, -2.7], &[0.8, 1.0, 1.0], &[]).unwrap();
    let mut out = [0.0; 3];
    v.normal_loads(0.0, 0.0, 0.0, &mut out);
    assert!((out[1] - out[2]).abs() > 1000.0, "{out:?}");
}

#[test]
fn four_axles_with_bogies_split_evenly_and_balance() {
    // Two tandems: two supports at +1.75 and −1.75 m.
    let v = vehicle(&[2.4, 1.1, -1.1, -2.4], &[1.0; 4], &[[0, 1], [3, 2]]).unwrap();
    for (accel, grade) in CASES {
        let mut out = [0.0; 4];
        v.normal_loads(accel, 0.0, grade, &mut out);
        let (front, rear) = two_support_front_n(24_000.0, 1.2, 1.75, 1.75, accel, grade);
        assert_eq!(out[0], out[1]);
        assert_eq!(out[2], out[3]);
        assert!((out[0] + out[1] - front).abs() < 1e-6 * front);
        assert!((out[2] + out[3] - rear).abs() < 1e-6 * rear);
    }
    // One tandem plus two free axles (three supports, indeterminate): split, sum, moment.
    let xs = [2.8, 1.2, -1.5, -2.9];
    let v = vehicle(&xs, &[1.0, 1.0, 1.2, 1.2], &[[2, 3]]).unwrap();
    for (accel, grade) in CASES {
        let mut out = [0.0; 4];
        v.normal_loads(accel, 0.0, grade, &mut out);
        assert_eq!(out[2], out[3]);
        let cos = 1.0 / (1.0f64 + grade * grade).sqrt();
        let w = 24_000.0 * GRAVITY_MPS2 * cos;
        let sum: f64 = out.iter().sum();
        assert!((sum - w).abs() < 1e-6 * w);
        let moment: f64 = out.iter().zip(&xs).map(|(f, x)| f * x).sum();
        let expected = -24_000.0 * (accel + GRAVITY_MPS2 * grade * cos) * 1.2;
        assert!(
            (moment - expected).abs() < 1e-6 * w,
            "{moment} vs {expected}"
        );
    }
    // The step reports the same split.
    let mut v = vehicle(&xs, &[1.0; 4], &[[2, 3]]).unwrap();
    for _ in 0..100 {
        v.step(
            1e-3,
            Road::with_grade(0.1),
            &[AxleInput {
                shaft_torque_nm: 200.0,
                brake: 0.0,
                ..Default::default()
            }; 4],
        );
    }
    assert_eq!(v.state().axles[2].fz_n, v.state().axles[3].fz_n);
}

#[test]
fn bogie_errors_name_the_bogie() {
    let param = |r: Result<Vehicle, ModelError>| match r {
        Err(ModelError::InvalidParameter {
            parameter, reason, ..
        }) => format!("{parameter}: {reason}"),
        other => panic!("{other:?}"),
    };
    let two = param(vehicle(&[1.3, -1.5], &[1.0; 2], &[[0, 1]]));
    assert!(
        two.starts_with("bogies[0].axles") && two.contains("3 or more"),
        "{two}"
    );
    let apart = param(vehicle(&[2.6, -1.3, -2.7], &[1.0; 3], &[[0, 2]]));
    assert!(apart.contains("neighbours"), "{apart}");
    let twice = param(vehicle(
        &[2.6, 1.0, -1.3, -2.7],
        &[1.0; 4],
        &[[0, 1], [1, 2]],
    ));
    assert!(
        twice.starts_with("bogies[1].axles") && twice.contains("another bogie"),
        "{twice}"
    );
    let missing = param(vehicle(&[2.6, -1.3, -2.7], &[1.0; 3], &[[1, 5]]));
    assert!(missing.contains("does not exist"), "{missing}");
    let same = param(vehicle(&[2.6, -1.3, -2.7], &[1.0; 3], &[[1, 1]]));
    assert!(same.contains("named twice"), "{same}");
    // Joining the two rear axles of this layout puts the bogie centre ahead of the CG.
    let tipped = param(vehicle(&[0.4, 0.2, -0.05], &[1.0; 3], &[[1, 2]]));
    assert!(
        tipped.starts_with("bogies:") && tipped.contains("CG"),
        "{tipped}"
    );
}

fn ice_patch(from_m: f64, to_m: f64) -> Route {
    Route::new(
        vec![],
        vec![FrictionZone {
            from_m,
            to_m,
            friction: ZoneFriction::Scale(0.05),
        }],
    )
    .unwrap()
}

#[test]
fn friction_zone_acts_per_axle_only_inside_the_zone() {
    let p = VehicleParams::example_car(); // front +1.3 m, rear −1.5 m, dry asphalt
    let (_, mu_peak) = p.axles[0].tyre.curve.peak();
    let route = ice_patch(30.0, 40.0);
    let dt = 1e-3;
    let drive = [AxleInput {
        shaft_torque_nm: 250.0,
        brake: 0.0,
        ..Default::default()
    }; 2];
    let mut on_route = Vehicle::new(p.clone(), 0.0).unwrap();
    let mut flat = Vehicle::new(p, 0.0).unwrap();
    let (mut front_only_steps, mut both_inside_steps) = (0, 0);
    while on_route.state().distance_m < 60.0 {
        let before = [0, 1].map(|i| on_route.axle_position_m(i).unwrap());
        on_route.step_on_route(dt, &route, 0.0, &drive);
        flat.step(dt, Road::default(), &drive);
        let s = on_route.state();
        let pos = [0, 1].map(|i| on_route.axle_position_m(i).unwrap());
        // The friction each axle saw in the last sub-step is the route's at its position
        // (position is known at the step ends: skip steps that straddle an edge).
        let inside = |i: usize| before[i] >= 30.0 && pos[i] < 40.0;
        let outside = |i: usize| pos[i] < 30.0 || before[i] >= 40.0;
        for i in 0..2 {
            let a = &s.axles[i];
            if inside(i) {
                assert_eq!(a.friction_scale, 0.05);
                assert!(
                    a.fx_n.abs() <= 0.05 * mu_peak * a.fz_n * (1.0 + 1e-9),
                    "{a:?}"
                );
            } else if outside(i) {
                assert_eq!(a.friction_scale, 1.0);
            }
        }
        if pos[0] < 30.0 {
            // Before the front axle reaches the patch nothing differs from the flat road.
            assert_eq!(s, flat.state(), "differs before the zone");
        }
        if inside(0) && outside(1) && pos[1] < 30.0 {
            // Front on ice, rear still on asphalt: the rear keeps far more than ice adhesion.
            front_only_steps += 1;
            let r = &s.axles[1];
            assert!(r.fx_n > 3.0 * 0.05 * mu_peak * r.fz_n, "{r:?}");
        }
        if inside(0) && inside(1) {
            both_inside_steps += 1;
        }
    }
    // The rear enters x_f − x_r = 2.8 m after the front.
    assert!(front_only_steps > 0 && both_inside_steps > 0);
    // After the patch both axles grip again: the trajectories differ only by the lost speed.
    assert!(on_route.state().speed_mps < flat.state().speed_mps);
    for a in on_route.state().axles.iter().take(2) {
        assert_eq!(a.friction_scale, 1.0);
    }
}

#[test]
fn surface_zone_gives_each_tyre_the_surface_peak() {
    let mut p = VehicleParams::example_car();
    p.axles[1].tyre.curve = TyreCurve::preset("mf_wet").unwrap();
    let route = Route::new(
        vec![],
        vec![FrictionZone {
            from_m: -100.0,
            to_m: 100.0,
            friction: ZoneFriction::surface("snow").unwrap(),
        }],
    )
    .unwrap();
    let mut v = Vehicle::new(p.clone(), 10.0).unwrap();
    v.step_on_route(1e-3, &route, 0.0, &[AxleInput::default(); 2]);
    let snow = TyreCurve::preset("snow").unwrap().peak().1;
    for (a, axle) in v.state().axles.iter().zip(&p.axles) {
        let own = axle.tyre.curve.peak().1;
        assert!((a.friction_scale * own - snow).abs() < 1e-12, "{a:?}");
    }
}

#[test]
fn grade_profile_interpolates_and_replaces_the_cycle_grade() {
    let route = Route::new(
        vec![(0.0, 0.0), (100.0, 0.1), (200.0, 0.1), (300.0, -0.05)],
        vec![],
    )
    .unwrap();
    for (x, g) in [
        (-10.0, 0.0),
        (0.0, 0.0),
        (50.0, 0.05),
        (100.0, 0.1),
        (150.0, 0.1),
        (250.0, 0.025),
        (300.0, -0.05),
        (1e6, -0.05),
    ] {
        let got = route.grade_at(x).unwrap();
        assert!((got - g).abs() < 1e-15, "at {x}: {got} vs {g}");
        assert_eq!(route.road_at(x, 0.18, 1.0).grade, got, "profile wins");
    }
    assert_eq!(Route::flat().road_at(50.0, 0.18, 1.0).grade, 0.18);
    assert_eq!(Route::flat().grade_at(50.0), None);

    // A constant profile is exactly a constant-grade road.
    let constant = Route::new(vec![(0.0, 0.05)], vec![]).unwrap();
    let mut a = Vehicle::new(VehicleParams::example_car(), 15.0).unwrap();
    let mut b = Vehicle::new(VehicleParams::example_car(), 15.0).unwrap();
    let input = [AxleInput {
        shaft_torque_nm: 80.0,
        brake: 0.0,
        ..Default::default()
    }; 2];
    for _ in 0..2000 {
        a.step_on_route(1e-3, &constant, 0.0, &input);
        b.step(1e-3, Road::with_grade(0.05), &input);
    }
    assert_eq!(a.state(), b.state());

    // Driving over the ramp stores m·g·∫ sin(atan(grade(x))) dx of potential energy.
    let mut v = Vehicle::new(VehicleParams::example_car(), 20.0).unwrap();
    let drive = [AxleInput {
        shaft_torque_nm: 150.0,
        brake: 0.0,
        ..Default::default()
    }; 2];
    while v.state().distance_m < 280.0 {
        v.step_on_route(1e-3, &route, 0.0, &drive);
    }
    let x_end = v.state().distance_m;
    let n = 20_000; // Simpson on the profile
    let f = |x: f64| {
        let g = route.grade_at(x).unwrap();
        g / (1.0 + g * g).sqrt()
    };
    let h = x_end / n as f64;
    let mut integral = f(0.0) + f(x_end);
    for k in 1..n {
        integral += if k % 2 == 1 { 4.0 } else { 2.0 } * f(k as f64 * h);
    }
    integral *= h / 3.0;
    let expected = 1800.0 * GRAVITY_MPS2 * integral;
    let got = v.state().energy.grade_j;
    println!("grade profile: ΔPE {got:.1} J vs {expected:.1} J over {x_end:.1} m");
    assert!(
        (got - expected).abs() < 1e-4 * expected,
        "{got} vs {expected}"
    );
}
