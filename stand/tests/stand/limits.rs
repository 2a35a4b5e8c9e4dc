//! Actuator limits and robustness under random commands (proptest).

use hilrig_stand::{DynoMode, ShaftParams, Stand, StandCommand, StandMeasurement, StandParams};
use proptest::prelude::*;

/// Relative tolerance on the dyno limits: the drive clamps at the speed sampled at the start of
/// the sub-step, the measurement reports the speed at its end (≤ ~0.4 rad/s later).
const LIMIT_TOLERANCE: f64 = 5e-3;

fn all_finite(m: &StandMeasurement) -> bool {
    [
        m.shaft_speed_radps,
        m.shaft_torque_nm,
        m.pu_torque_nm,
        m.pu_torque_request_nm,
        m.dyno_torque_nm,
        m.dyno_energy_absorbed_j,
        m.dyno_energy_motoring_j,
        m.pu_energy_motoring_j,
        m.pu_energy_generating_j,
    ]
    .iter()
    .all(|x| x.is_finite())
}

fn check_limits(p: &StandParams, stand: &Stand, m: &StandMeasurement) {
    let w = m.shaft_speed_radps;
    let t = m.dyno_torque_nm.abs();
    assert!(
        t <= p.dyno.torque_max_nm * (1.0 + 1e-12),
        "dyno torque {t} > {}",
        p.dyno.torque_max_nm
    );
    assert!(
        t * w.abs() <= p.dyno.power_max_w * (1.0 + LIMIT_TOLERANCE),
        "dyno power {} W > {} W at {w} rad/s",
        t * w.abs(),
        p.dyno.power_max_w
    );
    let pu_limit = p
        .power_unit
        .delivered_torque_limit_nm(stand.pu_speed_radps());
    assert!(m.pu_torque_nm.abs() <= pu_limit * (1.0 + LIMIT_TOLERANCE) + 1e-9);
    assert!(all_finite(m), "{m:?}");
}

/// A random command in either dyno mode (torque setpoints up to 2× the drive's limit).
fn command() -> impl Strategy<Value = (StandCommand, f64)> {
    (
        (-1600.0f64..1600.0, -5000.0f64..5000.0),
        -0.2f64..1.2,
        -0.2f64..1.2,
        1e-5f64..5e-3,
        (any::<bool>(), -1200.0f64..1200.0),
    )
        .prop_map(|((w, a), pedal, regen, dt, (torque_mode, torque_nm))| {
            (
                StandCommand {
                    shaft_speed_setpoint_radps: w,
                    shaft_accel_setpoint_radps2: a,
                    pedal,
                    regen,
                    dyno_mode: if torque_mode {
                        DynoMode::Torque
                    } else {
                        DynoMode::Speed
                    },
                    dyno_torque_setpoint_nm: torque_nm,
                },
                dt,
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn limits_hold_and_nothing_is_nan(
        initial in -1500.0f64..1500.0,
        // Each command is held for `hold` ticks so the stand has time to reach the limits.
        cmds in prop::collection::vec((command(), 1usize..200), 1..40),
    ) {
        let p = StandParams::car_default();
        let mut stand = Stand::new(p.clone(), initial).unwrap();
        for ((cmd, dt), hold) in &cmds {
            for _ in 0..*hold {
                let m = stand.step(*dt, cmd);
                check_limits(&p, &stand, &m);
            }
        }
    }

    #[test]
    fn compliant_shafts_and_sensors_stay_finite(
        stiffness in prop_oneof![Just(0.0), 1e2f64..1e7],
        damping in 0.0f64..50.0,
        delay in 0usize..=64,
        noise in 0.0f64..5.0,
        quantum in 0.0f64..1.0,
        seed in any::<u64>(),
        cmds in prop::collection::vec((command(), 1usize..100), 1..20),
    ) {
        let mut p = StandParams::car_default();
        p.shaft = ShaftParams { stiffness_nm_per_rad: stiffness, damping_nm_s_per_rad: damping, friction_nm: 1.5 };
        p.sensor.delay_steps = delay;
        p.sensor.noise_std_nm = noise;
        p.sensor.quantum_nm = quantum;
        p.sensor.seed = seed;
        let mut stand = Stand::new(p.clone(), 0.0).unwrap();
        for ((cmd, dt), hold) in &cmds {
            for _ in 0..*hold {
                let m = stand.step(*dt, cmd);
                check_limits(&p, &stand, &m);
                prop_assert!(stand.shaft_twist_rad().is_finite());
            }
        }
    }
}

#[test]
fn dyno_saturates_at_the_power_limit_and_recovers_without_windup() {
    // 800 → 100 rad/s with full pedal. The setpoint slews at 960 rad/s², but at 800 rad/s the
    // dyno has only P_max/ω = 225 N·m against the PU's 150 N·m, so it sits on its power limit
    // (then its torque limit) for > 1 s while the error is hundreds of rad/s. It arrives at
    // 100 rad/s decelerating at α_arr ≈ 1200 rad/s² (600 N·m − 300 N·m on 0.25 kg·m²).
    // A wind-up-free loop (double pole at ω_n, e(0) = 0, ė(0) = α_arr) dips by
    // α_arr/(e·ω_n) ≈ 8.9 rad/s; a wound-up integrator would add to that. Measured 9.2 rad/s.
    let p = StandParams::car_default();
    let cmd = StandCommand {
        shaft_speed_setpoint_radps: 100.0,
        shaft_accel_setpoint_radps2: 0.0,
        pedal: 1.0,
        regen: 0.0,
        ..Default::default()
    };
    let mut stand = Stand::new(p.clone(), 800.0).unwrap();
    let mut saturated_ticks = 0;
    let mut undershoot_radps = 0.0f64;
    let mut arrival_rate_radps2 = 0.0f64;
    let mut previous_radps = 800.0;
    let mut arrived = false;
    for _ in 0..3000 {
        let m = stand.step(1e-3, &cmd);
        check_limits(&p, &stand, &m);
        let limit = p.dyno.torque_limit_nm(m.shaft_speed_radps);
        if m.dyno_torque_nm >= limit * 0.99 {
            saturated_ticks += 1;
        }
        if !arrived {
            arrival_rate_radps2 = (previous_radps - m.shaft_speed_radps) / 1e-3;
            arrived = m.shaft_speed_radps < 110.0;
        }
        previous_radps = m.shaft_speed_radps;
        undershoot_radps = undershoot_radps.max(100.0 - m.shaft_speed_radps);
    }
    let closed_form_radps = arrival_rate_radps2
        / (std::f64::consts::E * hilrig_stand::params::DEFAULT_SPEED_LOOP_BANDWIDTH_RADPS);
    eprintln!(
        "saturated ticks {saturated_ticks}, arrival {arrival_rate_radps2:.0} rad/s², \
         undershoot {undershoot_radps:.3} rad/s (closed form {closed_form_radps:.3})"
    );
    assert!(saturated_ticks > 1000);
    assert!(undershoot_radps <= 1.1 * closed_form_radps);
    assert!((stand.measurement().shaft_speed_radps - 100.0).abs() < 1e-3);
}

#[test]
fn non_finite_commands_are_harmless() {
    let p = StandParams::car_default();
    let mut stand = Stand::new(p.clone(), 100.0).unwrap();
    let bad = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MAX,
        -f64::MAX,
    ];
    for &x in &bad {
        for &y in &bad {
            let m = stand.step(
                1e-3,
                &StandCommand {
                    shaft_speed_setpoint_radps: x,
                    shaft_accel_setpoint_radps2: y,
                    pedal: y,
                    regen: x,
                    ..Default::default()
                },
            );
            check_limits(&p, &stand, &m);
        }
    }
    // dt ≤ 0 and NaN are no-ops.
    let before = stand.measurement();
    for dt in [0.0, -1.0, f64::NAN] {
        assert_eq!(stand.step(dt, &StandCommand::default()), before);
    }
}
