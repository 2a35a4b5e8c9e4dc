//! Test 5: steady state under constant wheel torque. Climbing a grade at constant speed with
//! the shaft torque balancing the grade, the transient slip settles to the quasi-static slip
//! (ω·r − v)/v, and that equals the inverse of the tyre curve at Fx/(λ·Fz).

use crate::common;

use hilrig_model::{AxleInput, GRAVITY_MPS2, Road, RoadLoad, Vehicle};

fn steady_state_check(tyre: &str, friction_scale: f64, grade: f64, torque_split: [f64; 2], b: f64) {
    let mut p = common::car_with_tyre(tyre);
    // A linear road load F_road = b·v gives one stable equilibrium speed (time constant
    // m_eff/b); the run lasts 12 time constants.
    p.road_load = RoadLoad::Coastdown {
        a_n: 0.0,
        b_n_per_mps: b,
        c_n_per_mps2: 0.0,
    };
    let v_target = 20.0;
    let cos = 1.0 / (1.0f64 + grade * grade).sqrt();
    let needed_n = p.mass_kg * GRAVITY_MPS2 * grade * cos + b * v_target;
    // Steady wheel: J·ω̇ = 0 ⇒ Fx_i = G·η·T_i/r, η = η_drive driving and 1/η_overrun when
    // the wheel drives the shaft.
    let eta = if needed_n >= 0.0 { 0.96 } else { 1.0 / 0.96 };
    let g_eta_over_r = 9.0 * eta / 0.32;
    let torques = torque_split.map(|share| share * needed_n / g_eta_over_r);
    let mut v = Vehicle::new(p, v_target).unwrap();
    let road = Road {
        grade,
        friction_scale,
    };
    let inputs = torques.map(|t| AxleInput {
        shaft_torque_nm: t,
        brake: 0.0,
        ..Default::default()
    });
    let steps = (12.0 * 1850.0 / b / 1e-3) as usize;
    for _ in 0..steps {
        v.step(1e-3, road, &inputs);
    }
    let s = v.state();
    assert!(
        (s.speed_mps - v_target).abs() < 1e-3,
        "speed {}",
        s.speed_mps
    );
    assert!(s.accel_mps2.abs() < 1e-6);
    let mut fz_expected = [0.0; 2];
    v.normal_loads(0.0, s.speed_mps, grade, &mut fz_expected);
    for (i, a) in s.axles.iter().take(2).enumerate() {
        let fx_expected = torques[i] * g_eta_over_r;
        assert!(
            (a.fx_n - fx_expected).abs() < 1e-3 * needed_n.abs(),
            "fx {} vs {fx_expected}",
            a.fx_n
        );
        assert!((a.fz_n - fz_expected[i]).abs() < 1e-6 * a.fz_n);
        let curve = v.params().axles[i].tyre.curve;
        let slip_expected = curve
            .slip_for_mu(a.fx_n / (friction_scale * a.fz_n))
            .expect("below the peak");
        let slip_kinematic = (a.omega_radps * 0.32 - s.speed_mps) / s.speed_mps;
        println!(
            "{tyre} λ={friction_scale} grade {grade}: axle {i} κ' {:.6} inverse curve {slip_expected:.6} kinematic {slip_kinematic:.6}",
            a.slip
        );
        assert!((a.slip - slip_expected).abs() < 1e-6 + 1e-4 * slip_expected.abs());
        assert!((slip_kinematic - a.slip).abs() < 1e-6 + 1e-4 * slip_expected.abs());
    }
}

#[test]
fn steady_climb_slip_is_inverse_tyre_curve() {
    steady_state_check("dry_asphalt", 1.0, 0.10, [0.5, 0.5], 400.0);
    steady_state_check("mf_dry", 1.0, 0.18, [0.3, 0.7], 400.0);
    steady_state_check("mf_wet", 0.8, 0.08, [0.6, 0.4], 400.0);
    steady_state_check("snow", 1.0, 0.05, [0.5, 0.5], 50.0);
}

#[test]
fn steady_descent_with_regen_has_negative_slip() {
    // Downhill, the units hold the speed by braking: negative torque, negative slip.
    steady_state_check("mf_dry", 1.0, -0.25, [0.5, 0.5], 150.0);
}
