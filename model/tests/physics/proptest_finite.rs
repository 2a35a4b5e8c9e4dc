//! Test 9: random valid vehicles, roads and torque programs: every state stays finite, the
//! normal loads always sum to m·g·cos θ, and the energy ledger closes.

use hilrig_model::{
    AxleInput, AxleParams, GRAVITY_MPS2, Road, RoadLoad, TyreCurve, TyreParams, Vehicle,
    VehicleParams,
};
use proptest::prelude::*;

fn tyre_curve() -> impl Strategy<Value = TyreCurve> {
    prop_oneof![
        (0..TyreCurve::PRESET_NAMES.len())
            .prop_map(|i| TyreCurve::preset(TyreCurve::PRESET_NAMES[i]).unwrap()),
        (0.05f64..1.5, 0.03f64..0.5).prop_map(|(mu, k)| TyreCurve::from_peak(mu, k).unwrap()),
    ]
}

fn axle(x_m: f64) -> impl Strategy<Value = AxleParams> {
    (
        (
            0.2f64..0.8,
            0.3f64..30.0,
            1.0f64..20.0,
            0.8f64..=1.0,
            0.8f64..=1.0,
        ),
        (
            0.0f64..15_000.0,
            0.0f64..0.3,
            tyre_curve(),
            0.05f64..0.8,
            0.5f64..3.0,
        ),
    )
        .prop_map(
            move |((r, j, g, ed, eo), (tb, ju, curve, sigma, k))| AxleParams {
                x_m,
                wheel_radius_m: r,
                inertia_kgm2: j,
                gear_ratio: g,
                gear_efficiency_drive: ed,
                gear_efficiency_overrun: eo,
                brake_torque_max_nm: tb,
                unit_inertia_kgm2: ju,
                tyre: TyreParams {
                    curve,
                    relaxation_length_m: sigma,
                },
                stiffness_rel: k,
            },
        )
}

fn vehicle_params() -> impl Strategy<Value = VehicleParams> {
    (1usize..=8)
        .prop_flat_map(|n| {
            // Axle positions: spread over a wheelbase with the CG inside.
            let xs = if n == 1 {
                vec![0.0]
            } else {
                (0..n)
                    .map(|i| 2.0 - 4.5 * i as f64 / (n - 1) as f64)
                    .collect()
            };
            let axles: Vec<_> = xs.into_iter().map(axle).collect();
            (
                axles,
                200.0f64..40_000.0,
                0.2f64..1.5,
                prop_oneof![
                    (0.3f64..10.0, 0.001f64..0.03, -10.0f64..10.0).prop_map(|(cda, fr, w)| {
                        RoadLoad::Physical {
                            cd_a_m2: cda,
                            air_density_kgpm3: 1.2,
                            rolling_coeff: fr,
                            wind_mps: w,
                        }
                    }),
                    (0.0f64..2000.0, 0.0f64..50.0, 0.0f64..5.0).prop_map(|(a, b, c)| {
                        RoadLoad::Coastdown {
                            a_n: a,
                            b_n_per_mps: b,
                            c_n_per_mps2: c,
                        }
                    }),
                ],
            )
        })
        .prop_map(|(axles, mass_kg, cg_height_m, road_load)| VehicleParams {
            mass_kg,
            cg_height_m,
            road_load,
            axles,
            sub_step_max_s: 2.5e-4,
            bogies: Vec::new(),
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn random_vehicles_stay_finite(
        params in vehicle_params(),
        v0 in -5.0f64..40.0,
        dt_index in 0usize..4,
        program in proptest::collection::vec((-1.0f64..1.0, 0.0f64..1.0, -0.3f64..0.3, 0.0f64..1.5), 4),
    ) {
        let dt = [1e-4, 5e-4, 1e-3, 2e-3][dt_index];
        let n = params.axles.len();
        let unit_inertia: Vec<f64> = params.axles.iter().map(|a| a.unit_inertia_kgm2).collect();
        let torque_scale: Vec<f64> = params
            .axles
            .iter()
            .map(|a| params.mass_kg * GRAVITY_MPS2 * a.wheel_radius_m / a.gear_ratio / n as f64)
            .collect();
        let mut v = Vehicle::new(params, v0).unwrap();
        let ke0 = v.kinetic_energy_j();
        let mut inputs = [AxleInput::default(); 8];
        let steps = (1.0 / dt) as usize;
        let mut abs_work = 0.0;
        for k in 0..steps {
            let (torque, brake, grade, friction) = program[k * program.len() / steps];
            let road = Road { grade, friction_scale: friction };
            // The stands (tracking perfectly): unit torque up to ~1 g of drive per axle, the sensor
            // sees −J_u·α…
            for i in 0..n {
                inputs[i] = AxleInput {
                    shaft_torque_nm: torque * torque_scale[i]
                        - unit_inertia[i] * v.state().axles[i].shaft_accel_radps2,
                    // …and reports the acceleration it measured with that reading.
                    shaft_accel_radps2: v.state().axles[i].shaft_accel_radps2,
                    brake: if torque > 0.0 { 0.0 } else { brake },
                    ..Default::default()
                };
            }
            let shaft_before = v.state().energy.shaft_j;
            v.step(dt, road, &inputs[..n]);
            let s = v.state();
            abs_work += (s.energy.shaft_j - shaft_before).abs();
            prop_assert!(s.speed_mps.is_finite() && s.distance_m.is_finite() && s.accel_mps2.is_finite());
            for a in s.axles.iter().take(n) {
                prop_assert!(a.omega_radps.is_finite() && a.slip.is_finite() && a.fx_n.is_finite());
                prop_assert!(a.fz_n >= 0.0 && a.brake_torque_nm >= 0.0);
                prop_assert!(a.slip.abs() <= 1.0);
            }
            let cos = 1.0 / (1.0 + grade * grade).sqrt();
            let w = v.params().mass_kg * GRAVITY_MPS2 * cos;
            let sum: f64 = s.axles.iter().take(n).map(|a| a.fz_n).sum();
            prop_assert!((sum - w).abs() < 1e-9 * w);
        }
        let e = v.state().energy;
        let rhs = v.kinetic_energy_j() - ke0 + e.grade_j + e.aero_roll_j + e.brake_j + e.tyre_slip_j + e.gear_loss_j;
        let scale = abs_work + ke0 + e.aero_roll_j + e.brake_j + e.grade_j.abs() + 1.0;
        prop_assert!((e.shaft_j - rhs).abs() < 1e-6 * scale, "ledger {} vs {}", e.shaft_j, rhs);
    }

    #[test]
    fn inputs_are_panic_free(
        torque in proptest::num::f64::ANY,
        brake in proptest::num::f64::ANY,
        grade in proptest::num::f64::ANY,
        friction in proptest::num::f64::ANY,
        dt in proptest::num::f64::ANY,
        count in 0usize..12,
    ) {
        let mut v = Vehicle::new(VehicleParams::example_car(), 10.0).unwrap();
        let inputs = vec![AxleInput { shaft_torque_nm: torque, brake, ..Default::default() }; count];
        v.step(dt, Road { grade, friction_scale: friction }, &inputs);
        // Torques beyond any machine (|T| ≫ 1e6 N·m) are not required to stay finite; sane ones are.
        if torque.abs() < 1e5 && (dt.is_nan() || dt < 1.0) {
            prop_assert!(v.state().speed_mps.is_finite());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    /// ShaftSpeed coupling (the dyno in torque mode) on every axle that accepts it, with
    /// arbitrary measured shaft speeds (ramps of random slope per segment, some not finite):
    /// every state stays finite, the setpoints too, and the ledger still closes — for imposed
    /// wheel speeds the scheme is exact by construction.
    #[test]
    fn random_vehicles_in_shaft_speed_coupling_stay_finite(
        params in vehicle_params(),
        v0 in -5.0f64..40.0,
        dt_index in 0usize..4,
        dyno_inertia_kgm2 in 0.0f64..1.0,
        program in proptest::collection::vec(
            (-15.0f64..15.0, 0.0f64..1.0, -0.3f64..0.3, 0.0f64..1.5, 0u8..8),
            4,
        ),
    ) {
        let dt = [1e-4, 5e-4, 1e-3, 2e-3][dt_index];
        let n = params.axles.len();
        let axles = params.axles.clone();
        let mut v = Vehicle::new(params, v0).unwrap();
        let coupling = hilrig_model::AxleCoupling::ShaftSpeed { dyno_inertia_kgm2 };
        let coupled: Vec<bool> = (0..n).map(|i| v.set_coupling(i, coupling).is_ok()).collect();
        let ke0 = v.kinetic_energy_j();
        let mut inputs = [AxleInput::default(); 8];
        let steps = (1.0 / dt) as usize;
        let mut surface_mps = v0;
        let mut abs_work = 0.0;
        for k in 0..steps {
            let (accel, brake, grade, friction, fault) = program[k * program.len() / steps];
            surface_mps += accel * dt;
            for (i, a) in axles.iter().enumerate() {
                let measured = surface_mps / a.wheel_radius_m * a.gear_ratio;
                inputs[i] = AxleInput {
                    shaft_speed_radps: if fault == 0 && k % 7 == 0 { f64::NAN } else { measured },
                    shaft_torque_nm: 0.0,
                    brake,
                    ..Default::default()
                };
            }
            let shaft_before = v.state().energy.shaft_j;
            v.step(dt, Road { grade, friction_scale: friction }, &inputs[..n]);
            let s = v.state();
            abs_work += (s.energy.shaft_j - shaft_before).abs();
            prop_assert!(s.speed_mps.is_finite() && s.distance_m.is_finite());
            for (a, c) in s.axles.iter().zip(&coupled).take(n) {
                prop_assert!(a.omega_radps.is_finite() && a.slip.is_finite() && a.fx_n.is_finite());
                prop_assert!(a.dyno_torque_setpoint_nm.is_finite());
                prop_assert!(*c || a.dyno_torque_setpoint_nm == 0.0);
                prop_assert!(a.slip.abs() <= 1.0 && a.brake_torque_nm >= 0.0);
            }
        }
        let e = v.state().energy;
        let rhs = v.kinetic_energy_j() - ke0 + e.grade_j + e.aero_roll_j + e.brake_j + e.tyre_slip_j + e.gear_loss_j;
        let scale = abs_work + ke0 + v.kinetic_energy_j() + e.aero_roll_j + e.brake_j + e.grade_j.abs() + 1.0;
        prop_assert!((e.shaft_j - rhs).abs() < 1e-6 * scale, "ledger {} vs {}", e.shaft_j, rhs);
    }
}
