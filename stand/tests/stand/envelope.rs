//! The power unit's speed characteristic and torque request against their closed forms, and
//! parameter validation.

use hilrig_stand::params::REGEN_FADE_SPEED_RADPS;
use hilrig_stand::{PowerUnitParams, StandError, StandParams};

fn pu() -> PowerUnitParams {
    PowerUnitParams::car_default()
}

#[test]
fn constant_torque_below_base_speed_constant_power_above() {
    let pu = pu();
    let base_radps = pu.max_power_w / pu.peak_torque_nm; // 400 rad/s
    assert_eq!(pu.base_speed_radps(), base_radps);
    for w in [0.0, 1.0, 100.0, 250.0, base_radps] {
        assert_eq!(pu.torque_limit_nm(w), pu.peak_torque_nm, "ω = {w}");
        assert_eq!(pu.torque_limit_nm(-w), pu.peak_torque_nm, "ω = −{w}");
    }
    // Constant power up to the fade region (0.95·1400 = 1330 rad/s).
    for w in [401.0, 600.0, 1000.0, 1330.0] {
        let t = pu.torque_limit_nm(w);
        assert!((t - pu.max_power_w / w).abs() < 1e-9, "ω = {w}: {t}");
        assert!((t * w - pu.max_power_w).abs() < 1e-6);
        assert_eq!(pu.torque_limit_nm(-w), t);
    }
}

#[test]
fn torque_fades_linearly_over_last_five_percent() {
    let pu = pu();
    let w_max = pu.max_speed_radps;
    let w_fade = 0.95 * w_max;
    let at_fade_start = pu.max_power_w / w_fade;
    let mid = 0.5 * (w_fade + w_max);
    let expected_mid = pu.max_power_w / mid * 0.5;
    assert!((pu.torque_limit_nm(mid) - expected_mid).abs() < 1e-9);
    assert!((pu.torque_limit_nm(w_fade) - at_fade_start).abs() < 1e-9);
    assert_eq!(pu.torque_limit_nm(w_max), 0.0);
    assert_eq!(pu.torque_limit_nm(2.0 * w_max), 0.0);
}

#[test]
fn request_scales_with_pedal() {
    let pu = pu();
    for w in [0.0, 200.0, 800.0, -300.0] {
        let t_max = pu.torque_limit_nm(w);
        for p in [0.0, 0.1, 0.5, 1.0] {
            assert!((pu.torque_request_nm(p, 0.0, w) - p * t_max).abs() < 1e-12);
        }
        // Out-of-range and NaN pedals are clamped.
        assert_eq!(pu.torque_request_nm(1.5, 0.0, w), t_max);
        assert_eq!(pu.torque_request_nm(-0.5, 0.0, w), 0.0);
        assert_eq!(pu.torque_request_nm(f64::NAN, 0.0, w), 0.0);
    }
}

#[test]
fn regen_opposes_rotation_and_respects_power_envelope() {
    let pu = pu();
    // Below P/regen_max = 480 rad/s the regen limit is the torque limit.
    assert_eq!(pu.torque_request_nm(0.0, 1.0, 200.0), -250.0);
    assert_eq!(pu.torque_request_nm(0.0, 0.4, 200.0), -100.0);
    assert_eq!(pu.torque_request_nm(0.0, 1.0, -200.0), 250.0);
    // Above, power-limited.
    let t = pu.torque_request_nm(0.0, 1.0, 1000.0);
    assert!((t + pu.max_power_w / 1000.0).abs() < 1e-9);
    // Beyond max speed regen is still available (braking an over-speeding shaft).
    assert!(pu.torque_request_nm(0.0, 1.0, 1500.0) < 0.0);
    // Fades out at standstill instead of chattering.
    assert_eq!(pu.torque_request_nm(0.0, 1.0, 0.0), 0.0);
    let slow = pu.torque_request_nm(0.0, 1.0, 0.5 * REGEN_FADE_SPEED_RADPS);
    assert!(slow < 0.0 && slow > -0.5 * 250.0);
    // Pedal wins.
    assert_eq!(
        pu.torque_request_nm(0.3, 1.0, 200.0),
        pu.torque_request_nm(0.3, 0.0, 200.0)
    );
}

#[test]
fn car_default_validates_and_documents_numbers() {
    let p = StandParams::car_default();
    p.validate().unwrap();
    assert_eq!(p.dyno.torque_max_nm, 600.0);
    assert_eq!(p.dyno.power_max_w, 180e3);
    assert!((p.dyno.feedforward_inertia_kgm2 - 0.25).abs() < 1e-12);
    assert!((p.dyno.speed_kp_nm_per_radps - 25.0).abs() < 1e-12);
    assert!((p.dyno.speed_ki_nm_per_rad - 625.0).abs() < 1e-9);
    assert!((p.dyno.setpoint_rate_limit_radps2 - 960.0).abs() < 1e-9);
    assert_eq!(p.sub_step_s, 1e-4);
    // The dyno can overpower the PU at every speed.
    for w in [0.0, 100.0, 400.0, 800.0, 1400.0] {
        assert!(p.dyno.torque_limit_nm(w) > p.power_unit.torque_limit_nm(w));
    }
}

#[test]
fn validation_names_parameter_value_and_unit() {
    let mut p = StandParams::car_default();
    p.dyno.inertia_kgm2 = -1.0;
    let err = p.validate().unwrap_err();
    assert!(matches!(
        err,
        StandError::InvalidParameter {
            parameter: "dyno.inertia_kgm2",
            unit: "kg·m²",
            ..
        }
    ));
    let text = err.to_string();
    assert!(text.contains("dyno.inertia_kgm2") && text.contains("-1") && text.contains("kg·m²"));

    type Mutation = fn(&mut StandParams);
    let cases: Vec<(Mutation, &str)> = vec![
        (|p| p.power_unit.efficiency = 1.2, "power_unit.efficiency"),
        (
            |p| p.power_unit.peak_torque_nm = f64::NAN,
            "power_unit.peak_torque_nm",
        ),
        (|p| p.sensor.delay_steps = 65, "sensor.delay_steps"),
        (|p| p.sub_step_s = 0.0, "sub_step_s"),
        (
            |p| p.dyno.speed_kp_nm_per_radps = 1e6,
            "dyno.speed_kp_nm_per_radps",
        ),
        (|p| p.shaft.friction_nm = 1e4, "shaft.friction_nm"),
        (
            |p| p.shaft.stiffness_nm_per_rad = -5.0,
            "shaft.stiffness_nm_per_rad",
        ),
        (
            |p| p.dyno.setpoint_rate_limit_radps2 = 0.0,
            "dyno.setpoint_rate_limit_radps2",
        ),
    ];
    for (mutate, name) in cases {
        let mut p = StandParams::car_default();
        mutate(&mut p);
        match p.validate() {
            Err(StandError::InvalidParameter { parameter, .. }) => assert_eq!(parameter, name),
            other => panic!("{name}: expected an error, got {other:?}"),
        }
    }
    assert!(hilrig_stand::Stand::new(StandParams::car_default(), f64::INFINITY).is_err());
}
