//! Speed tracking of the dyno speed loop against the plant's setpoint.
//!
//! Error figures are taken at the end of each 1 ms plant tick: the setpoint extrapolated to the
//! tick end minus the measured (encoder) speed.
//!
//! Closed-form bound used below: with feed-forward inertia = stand inertia, a step of the
//! setpoint acceleration Δα is missed only by the dyno torque lag τ: the accelerating torque
//! `J·Δα·(1 − e^(−t/τ))` falls short by `J·Δα·τ` of impulse, i.e. the speed lags by at most
//! `Δα·τ` (the PI then recovers it). For 100 rad/s² and τ = 1 ms: 0.1 rad/s.

use crate::common;

use common::{TICK_S, ideal_sensor_params, ramp_setpoint, tick};
use hilrig_stand::{Stand, StandParams};

#[derive(Debug)]
struct RampResult {
    /// max |error| in the first 50 ms after the ramp starts (acceleration step).
    ramp_start_max_radps: f64,
    /// max |error| while ramping, after those 50 ms.
    ramp_max_radps: f64,
    /// max |error| during the 1 s hold after the ramp (deceleration step included).
    hold_max_radps: f64,
    /// |error| at the very end.
    final_radps: f64,
}

/// 0.5 s at standstill with the PU at constant torque (pedal), then 0 → 300 rad/s in 3 s
/// (100 rad/s²), then 1 s hold. 300 rad/s is below the 400 rad/s base speed, so the PU torque
/// stays constant at pedal·300 N·m.
fn ramp_run(params: StandParams, pedal: f64) -> RampResult {
    let mut stand = Stand::new(params, 0.0).unwrap();
    let ramp_start_s = 0.5;
    let mut r = RampResult {
        ramp_start_max_radps: 0.0,
        ramp_max_radps: 0.0,
        hold_max_radps: 0.0,
        final_radps: 0.0,
    };
    let ticks = (4.5 / TICK_S).round() as usize;
    for k in 0..ticks {
        let t_s = k as f64 * TICK_S;
        let (w, a) = ramp_setpoint(t_s - ramp_start_s, 300.0, 3.0);
        let (_, e) = tick(&mut stand, w, a, pedal, 0.0);
        let since_start_s = t_s - ramp_start_s;
        if (0.0..0.05).contains(&since_start_s) {
            r.ramp_start_max_radps = r.ramp_start_max_radps.max(e.abs());
        } else if (0.05..3.0).contains(&since_start_s) {
            r.ramp_max_radps = r.ramp_max_radps.max(e.abs());
        } else if since_start_s >= 3.0 {
            r.hold_max_radps = r.hold_max_radps.max(e.abs());
        }
        r.final_radps = e.abs();
    }
    eprintln!("{r:?}");
    r
}

#[test]
fn ramp_with_constant_pu_torque_is_tracked_within_alpha_tau() {
    let p = ideal_sensor_params();
    let bound_radps = 100.0 * p.dyno.torque_time_constant_s; // Δα·τ = 0.1 rad/s
    // Measured: start 0.082, ramp (after 50 ms) 0.014, hold 0.079, final 2e-13 rad/s.
    let r = ramp_run(p, 0.5);
    assert!(r.ramp_start_max_radps <= bound_radps, "{r:?}");
    assert!(r.hold_max_radps <= bound_radps, "{r:?}");
    assert!(r.ramp_max_radps <= 0.02, "{r:?}");
    assert!(r.final_radps <= 1e-6, "{r:?}");
}

#[test]
fn ramp_with_five_times_dyno_inertia_retuned() {
    // Same bandwidth on the new combined inertia; feed-forward inertia updated by the tuner.
    let mut p = ideal_sensor_params();
    p.dyno.inertia_kgm2 *= 5.0;
    let j_total = p.dyno.inertia_kgm2 + p.power_unit.inertia_kgm2;
    p.dyno.tune_speed_loop(j_total, 50.0);
    // Measured: start 0.079, ramp 0.006, hold 0.079 rad/s.
    let r = ramp_run(p, 0.5);
    assert!(r.ramp_start_max_radps <= 0.1, "{r:?}");
    assert!(r.hold_max_radps <= 0.1, "{r:?}");
    assert!(r.ramp_max_radps <= 0.03, "{r:?}");
    assert!(r.final_radps <= 1e-6, "{r:?}");
}

#[test]
fn ramp_with_five_times_dyno_inertia_feedforward_only() {
    // Default gains (now ω_n ≈ 24 rad/s, ζ ≈ 0.5 on 1.05 kg·m²), feed-forward inertia updated:
    // the feed-forward carries the acceleration torque, so tracking stays within 0.15 rad/s.
    let mut p = ideal_sensor_params();
    p.dyno.inertia_kgm2 *= 5.0;
    p.dyno.feedforward_inertia_kgm2 = p.dyno.inertia_kgm2 + p.power_unit.inertia_kgm2;
    // Measured: start 0.0995, ramp 0.038, hold 0.088 rad/s.
    let r = ramp_run(p.clone(), 0.5);
    assert!(r.ramp_start_max_radps <= 0.15, "{r:?}");
    assert!(r.hold_max_radps <= 0.15, "{r:?}");
    assert!(r.ramp_max_radps <= 0.05, "{r:?}");

    // Without the feed-forward update 80 N·m of acceleration torque must come from the PI:
    // ≈ 1.8 rad/s error, an order of magnitude worse. This is why J_ff must include J_dyno.
    p.dyno.feedforward_inertia_kgm2 = 0.25;
    let r_no_ff = ramp_run(p, 0.5);
    assert!(r_no_ff.ramp_start_max_radps > 10.0 * r.ramp_start_max_radps);
}

#[test]
fn setpoint_step_is_rate_limited_and_settles() {
    let p = ideal_sensor_params();
    let rate_limit_radps2 = p.dyno.setpoint_rate_limit_radps2;
    let mut stand = Stand::new(p, 300.0).unwrap();
    for _ in 0..500 {
        tick(&mut stand, 300.0, 0.0, 0.5, 0.0);
    }
    let mut overshoot_radps = 0.0f64;
    let mut settled_at_s = None;
    let mut max_rate_radps2 = 0.0f64;
    let mut previous_radps = stand.measurement().shaft_speed_radps;
    let mut previous_setpoint_radps = stand.limited_setpoint_radps();
    for k in 0..1000 {
        let (m, _) = tick(&mut stand, 350.0, 0.0, 0.5, 0.0);
        // The limited setpoint never moves faster than the limit.
        let setpoint_radps = stand.limited_setpoint_radps();
        assert!(
            (setpoint_radps - previous_setpoint_radps).abs()
                <= rate_limit_radps2 * TICK_S * (1.0 + 1e-12)
        );
        previous_setpoint_radps = setpoint_radps;
        let t_s = (k + 1) as f64 * TICK_S;
        overshoot_radps = overshoot_radps.max(m.shaft_speed_radps - 350.0);
        max_rate_radps2 = max_rate_radps2.max((m.shaft_speed_radps - previous_radps) / TICK_S);
        previous_radps = m.shaft_speed_radps;
        if (m.shaft_speed_radps - 350.0).abs() > 0.5 {
            settled_at_s = None;
        } else if settled_at_s.is_none() {
            settled_at_s = Some(t_s);
        }
    }
    let settled_at_s = settled_at_s.expect("never settled");
    eprintln!(
        "step 300→350 rad/s: overshoot {overshoot_radps:.3} rad/s, settled (±0.5) at {settled_at_s} s, max rate {max_rate_radps2:.0} rad/s²"
    );
    // Slewing takes 50/960 = 52 ms; measured: settled at 61 ms, overshoot 0.88 rad/s.
    assert!(settled_at_s <= 0.08);
    assert!(overshoot_radps <= 1.5);
    // The speed itself briefly exceeds the limit while it catches up the α·τ lag of the
    // slew start (measured 1037 rad/s² against 960).
    assert!(max_rate_radps2 <= rate_limit_radps2 * 1.1);
    assert!((stand.measurement().shaft_speed_radps - 350.0).abs() < 1e-6);
}

#[test]
fn pu_torque_step_dip_is_below_closed_form() {
    // Setpoint constant at 200 rad/s; pedal steps 0 → 0.5 (150 N·m). For the PI with a double
    // pole at ω_n on J, a torque step ΔT gives a peak speed deviation ΔT/(e·J·ω_n); the PU's
    // own 5 ms lag and the dyno's 1 ms lag change that by a few %, the PU lag reducing it.
    let p = ideal_sensor_params();
    let j = p.dyno.inertia_kgm2 + p.power_unit.inertia_kgm2;
    let closed_form_radps = 150.0 / (std::f64::consts::E * j * 50.0);
    let mut stand = Stand::new(p, 200.0).unwrap();
    let mut peak_radps = 0.0f64;
    for _ in 0..500 {
        let (m, _) = tick(&mut stand, 200.0, 0.0, 0.5, 0.0);
        peak_radps = peak_radps.max(m.shaft_speed_radps - 200.0);
    }
    eprintln!("pedal step dip: {peak_radps:.3} rad/s (closed form {closed_form_radps:.3})");
    assert!(peak_radps <= closed_form_radps * 1.05);
    assert!(peak_radps >= closed_form_radps * 0.7);
    assert!((stand.measurement().shaft_speed_radps - 200.0).abs() < 1e-3);
}
