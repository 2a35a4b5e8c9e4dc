//! Torque mode of the dyno: closed-form speed of the rigid stand, limits, bumpless switching.
//!
//! Closed form (rigid stand, `J = J_pu + J_dyno`, shaft above ≈ 10 rad/s so the smooth-sign
//! friction is the constant `T_f` in f64): with the PU request `T_pu∞` and the dyno setpoint
//! `T_dy∞` held from t = 0 and both torques first-order lags from `T_pu0`, `T_dy0`,
//!
//! `T_pu(t) = T_pu∞ + (T_pu0 − T_pu∞)·e^(−t/τ_pu)`,  `T_dy(t) = T_dy∞ + (T_dy0 − T_dy∞)·e^(−t/τ_dy)`,
//! `ω(t) = ω₀ + [(T_pu∞ − T_dy∞ − T_f)·t + (T_pu0 − T_pu∞)·τ_pu·(1 − e^(−t/τ_pu))
//!              − (T_dy0 − T_dy∞)·τ_dy·(1 − e^(−t/τ_dy))] / J`.
//!
//! The stand integrates with torques held over each sub-step h at their lagged value at the
//! sub-step's end (the lag itself is discretised exactly), i.e. a right Riemann sum of the
//! integral above. For a monotone integrand that sum differs from the integral by at most
//! `h·(total variation of the net torque)/J = h·(|T_pu∞ − T_pu0| + |T_dy∞ − T_dy0|)/J`, which is
//! the tolerance used (≈ 0.08 rad/s for the cases here); the lagged torques themselves are exact.

use crate::common;

use common::{TICK_S, ideal_sensor_params};
use hilrig_stand::{DynoMode, Stand, StandCommand, StandParams};

fn torque_cmd(pedal: f64, dyno_torque_nm: f64) -> StandCommand {
    StandCommand {
        dyno_mode: DynoMode::Torque,
        dyno_torque_setpoint_nm: dyno_torque_nm,
        pedal,
        ..Default::default()
    }
}

struct ClosedForm {
    j_kgm2: f64,
    w0_radps: f64,
    friction_nm: f64,
    pu: (f64, f64, f64),   // (T0, T∞, τ)
    dyno: (f64, f64, f64), // (T0, T∞, τ)
}

impl ClosedForm {
    fn lag_nm((t0, t_inf, tau): (f64, f64, f64), t_s: f64) -> f64 {
        t_inf + (t0 - t_inf) * (-t_s / tau).exp()
    }
    /// ∫₀ᵗ of a lagged torque.
    fn lag_integral_nms((t0, t_inf, tau): (f64, f64, f64), t_s: f64) -> f64 {
        t_inf * t_s + (t0 - t_inf) * tau * (1.0 - (-t_s / tau).exp())
    }
    fn speed_radps(&self, t_s: f64) -> f64 {
        self.w0_radps
            + (Self::lag_integral_nms(self.pu, t_s)
                - Self::lag_integral_nms(self.dyno, t_s)
                - self.friction_nm * t_s)
                / self.j_kgm2
    }
    /// The right-Riemann bound of the module doc, rad/s.
    fn tolerance_radps(&self, h_s: f64) -> f64 {
        h_s * ((self.pu.1 - self.pu.0).abs() + (self.dyno.1 - self.dyno.0).abs()) / self.j_kgm2
    }
}

/// Runs `duration_s` of torque mode from `w0_radps` and checks speed, PU and dyno torque against
/// the closed form at every tick end.
fn closed_form_run(w0_radps: f64, pedal: f64, dyno_setpoint_nm: f64, duration_s: f64) {
    let p = ideal_sensor_params();
    let j = p.power_unit.inertia_kgm2 + p.dyno.inertia_kgm2;
    let friction_nm = p.shaft.friction_nm;
    let mut stand = Stand::new(p.clone(), w0_radps).unwrap();
    let m0 = stand.measurement();
    let cf = ClosedForm {
        j_kgm2: j,
        w0_radps,
        // The sign of the speed is fixed over the run (checked below), so the smooth-sign
        // friction is ±T_f exactly.
        friction_nm: friction_nm * w0_radps.signum(),
        pu: (
            m0.pu_torque_nm,
            pedal * p.power_unit.peak_torque_nm,
            p.power_unit.torque_time_constant_s,
        ),
        dyno: (
            m0.dyno_torque_nm,
            dyno_setpoint_nm,
            p.dyno.torque_time_constant_s,
        ),
    };
    let tolerance = cf.tolerance_radps(p.sub_step_s);
    let mut worst_speed = 0.0f64;
    let mut worst_torque = 0.0f64;
    let ticks = (duration_s / TICK_S).round() as usize;
    for k in 1..=ticks {
        let m = stand.step(TICK_S, &torque_cmd(pedal, dyno_setpoint_nm));
        let t_s = k as f64 * TICK_S;
        // Below base speed and above the friction's smooth-sign region: the closed form holds.
        assert!(m.shaft_speed_radps.abs() > 10.0 && m.shaft_speed_radps.abs() < 400.0);
        assert!(m.shaft_speed_radps.signum() == w0_radps.signum());
        worst_speed = worst_speed.max((m.shaft_speed_radps - cf.speed_radps(t_s)).abs());
        worst_torque =
            worst_torque.max((m.dyno_torque_nm - ClosedForm::lag_nm(cf.dyno, t_s)).abs());
        assert!((m.pu_torque_nm - ClosedForm::lag_nm(cf.pu, t_s)).abs() < 1e-9);
    }
    eprintln!(
        "ω0 {w0_radps} rad/s, pedal {pedal}, T_dy* {dyno_setpoint_nm} N·m, {duration_s} s: \
         max |ω − ω_closed| {worst_speed:.3e} rad/s (bound {tolerance:.3e}), \
         max |T_dy − T_closed| {worst_torque:.1e} N·m"
    );
    assert!(worst_speed <= tolerance, "{worst_speed} > {tolerance}");
    assert!(worst_torque < 1e-9, "{worst_torque}");
}

#[test]
fn rigid_stand_follows_the_closed_form_with_both_lags() {
    // Accelerating: 150 − 50 − 1.5 N·m on 0.25 kg·m² → ≈ 394 rad/s², 100 → 375 rad/s.
    closed_form_run(100.0, 0.5, 50.0, 0.7);
    // Decelerating with the dyno absorbing more than the PU delivers: 300 → ≈ 16 rad/s.
    closed_form_run(300.0, 0.2, 160.0, 0.7);
    // Reverse rotation, PU off: a positive setpoint acts backwards whatever the speed, so the
    // dyno motors the shaft further into reverse (−50 → ≈ −127 rad/s).
    closed_form_run(-50.0, 0.0, 40.0, 0.5);
}

#[test]
fn torque_setpoint_respects_the_drive_limits() {
    let p = ideal_sensor_params();
    // Far beyond the 600 N·m torque limit: clamped at standstill-ish speeds...
    let mut stand = Stand::new(p.clone(), 20.0).unwrap();
    let mut m = stand.measurement();
    for _ in 0..50 {
        m = stand.step(TICK_S, &torque_cmd(0.0, -1e4));
        assert!(m.dyno_torque_nm.abs() <= p.dyno.torque_max_nm * (1.0 + 1e-12));
    }
    assert!((m.dyno_torque_nm + p.dyno.torque_limit_nm(m.shaft_speed_radps)).abs() < 1.0);
    // ...and on the power limit at speed: 180 kW / 1000 rad/s = 180 N·m.
    let mut stand = Stand::new(p.clone(), 1000.0).unwrap();
    for _ in 0..200 {
        let m = stand.step(TICK_S, &torque_cmd(0.0, 1e4));
        let limit_nm = p.dyno.torque_limit_nm(m.shaft_speed_radps);
        // The drive clamps at the sub-step's starting speed; the speed falls, so the limit at
        // the end is higher: no tolerance needed.
        assert!(
            m.dyno_torque_nm <= limit_nm,
            "{} > {limit_nm}",
            m.dyno_torque_nm
        );
    }
    let m = stand.measurement();
    assert!(m.dyno_torque_nm > 0.99 * p.dyno.torque_limit_nm(m.shaft_speed_radps));
    // Non-finite setpoints hold the last finite one.
    let before = stand.measurement().dyno_torque_nm;
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let m = stand.step(TICK_S, &torque_cmd(0.0, bad));
        assert!(m.dyno_torque_nm.is_finite());
        assert!(
            (m.dyno_torque_nm - before).abs() < 2.0,
            "{}",
            m.dyno_torque_nm
        );
    }
}

#[test]
fn switching_modes_is_bumpless() {
    let mut p = ideal_sensor_params();
    p.dyno.torque_time_constant_s = 1e-3;
    let mut stand = Stand::new(p.clone(), 200.0).unwrap();
    // 1 s in speed mode at 200 rad/s, half pedal: the integrator holds the PU torque.
    let hold = StandCommand {
        shaft_speed_setpoint_radps: 200.0,
        pedal: 0.5,
        ..Default::default()
    };
    for _ in 0..1000 {
        stand.step(TICK_S, &hold);
    }
    let absorbing_nm = stand.measurement().dyno_torque_nm;
    // Speed → torque with the torque the drive applies: the speed does not move.
    let m = stand.step(TICK_S, &torque_cmd(0.5, absorbing_nm));
    assert!(
        (m.shaft_speed_radps - 200.0).abs() < 1e-3,
        "{}",
        m.shaft_speed_radps
    );
    // 0.2 s of torque mode with more pedal (240 N·m) against 190 N·m: the shaft accelerates at
    // (240 − 190 − 1.5)/0.25 = 194 rad/s².
    let mut last = m;
    let mut previous_radps = m.shaft_speed_radps;
    for _ in 0..200 {
        previous_radps = last.shaft_speed_radps;
        last = stand.step(TICK_S, &torque_cmd(0.8, 190.0));
    }
    let accel_radps2 = (last.shaft_speed_radps - previous_radps) / TICK_S;
    assert!((accel_radps2 - 194.0).abs() < 1.0, "{accel_radps2}");
    // Torque → speed, the plant continuing the shaft's ramp: the PI takes over without a bump.
    // An integrator frozen at its speed-mode value (−148.5 N·m, the old PU torque) would
    // command 148.5 − J_ff·α = 100 N·m instead of 190 N·m (a 90 N·m step); one merely reset to
    // −T_cmd would add the feed-forward on top (a 48.5 N·m step).
    let mut worst_step_nm = 0.0f64;
    let mut worst_error_radps = 0.0f64;
    let mut w = last.shaft_speed_radps;
    let mut t_prev = last.dyno_torque_nm;
    for _ in 0..100 {
        let m = stand.step(
            TICK_S,
            &StandCommand {
                shaft_speed_setpoint_radps: w,
                shaft_accel_setpoint_radps2: accel_radps2,
                pedal: 0.8,
                ..Default::default()
            },
        );
        w += accel_radps2 * TICK_S;
        worst_step_nm = worst_step_nm.max((m.dyno_torque_nm - t_prev).abs());
        worst_error_radps = worst_error_radps.max((m.shaft_speed_radps - w).abs());
        t_prev = m.dyno_torque_nm;
    }
    eprintln!(
        "torque → speed: largest dyno torque change per tick {worst_step_nm:.2e} N·m, largest \
         tracking error {worst_error_radps:.2e} rad/s"
    );
    assert!(worst_step_nm < 1.0, "{worst_step_nm}");
    assert!(worst_error_radps < 0.2, "{worst_error_radps}");
}

#[test]
fn torque_mode_ignores_the_speed_setpoint() {
    let p = StandParams::car_default();
    let mut a = Stand::new(p.clone(), 50.0).unwrap();
    let mut b = Stand::new(p, 50.0).unwrap();
    for k in 0..500 {
        let cmd = torque_cmd(0.3, 20.0 * (k as f64 * 0.01).sin());
        let noisy = StandCommand {
            shaft_speed_setpoint_radps: 1e4 * (k as f64).sin(),
            shaft_accel_setpoint_radps2: f64::NAN,
            ..cmd
        };
        assert_eq!(a.step(TICK_S, &cmd), b.step(TICK_S, &noisy));
    }
}
