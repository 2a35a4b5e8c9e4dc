//! The shaft torque sensor against docs/physics.md, "Mechanics":
//! `T_s = T_pu − T_f,pu − J_pu·dω/dt`.

use crate::common;

use common::{TICK_S, ideal_sensor_params, ramp_setpoint, tick};
use hilrig_stand::params::PU_FRICTION_SHARE;
use hilrig_stand::{ShaftParams, Stand, StandParams};

/// Runs 0.5 s standstill, then a 0 → 300 rad/s ramp in 3 s, then 1 s hold, with pedal 0.5, and
/// returns (max |T_s − closed form| during the steady ramp, same at constant speed).
fn sensor_errors(p: StandParams) -> (f64, f64) {
    let t_pu_nm = 0.5 * p.power_unit.peak_torque_nm;
    let j_pu = p.power_unit.inertia_kgm2;
    let f_pu_nm = PU_FRICTION_SHARE * p.shaft.friction_nm;
    let mut stand = Stand::new(p, 0.0).unwrap();
    let (mut ramp_err, mut hold_err) = (0.0f64, 0.0f64);
    for k in 0..4500 {
        let t_s = k as f64 * TICK_S - 0.5;
        let (w, a) = ramp_setpoint(t_s, 300.0, 3.0);
        let (m, _) = tick(&mut stand, w, a, 0.5, 0.0);
        if (0.5..2.9).contains(&t_s) {
            // Steady acceleration at 100 rad/s²: 150 − 0.75 − 0.05·100 = 144.25 N·m.
            ramp_err = ramp_err.max((m.shaft_torque_nm - (t_pu_nm - f_pu_nm - j_pu * a)).abs());
        } else if t_s > 3.5 {
            // Constant speed: 150 − 0.75 = 149.25 N·m.
            hold_err = hold_err.max((m.shaft_torque_nm - (t_pu_nm - f_pu_nm)).abs());
        }
    }
    (ramp_err, hold_err)
}

#[test]
fn rigid_sensor_reads_pu_torque_minus_rotor_acceleration_torque() {
    let (ramp_err, hold_err) = sensor_errors(ideal_sensor_params());
    eprintln!("rigid: ramp {ramp_err:.2e} N·m, hold {hold_err:.2e} N·m");
    // Measured: ramp 2.3e-10, hold 3.0e-10 N·m (compliant shaft: 1.1e-7 both).
    assert!(ramp_err < 1e-3);
    assert!(hold_err < 1e-6);
}

#[test]
fn compliant_sensor_reads_the_same_in_steady_state() {
    // 20 kN·m/rad on J_red = 0.04 kg·m² → shaft mode √(k/J_red) ≈ 707 rad/s (113 Hz),
    // damped with c = 2 N·m·s/rad (ζ = c/(2·√(k·J_red)) ≈ 0.035, a lightly damped steel shaft).
    let mut p = ideal_sensor_params();
    p.shaft = ShaftParams {
        stiffness_nm_per_rad: 20e3,
        damping_nm_s_per_rad: 2.0,
        friction_nm: p.shaft.friction_nm,
    };
    let (ramp_err, hold_err) = sensor_errors(p);
    eprintln!("compliant: ramp {ramp_err:.2e} N·m, hold {hold_err:.2e} N·m");
    assert!(ramp_err < 1e-2);
    assert!(hold_err < 1e-4);
}

#[test]
fn realistic_sensor_stays_close_to_truth() {
    // Default sensor: 0.05 N·m noise, 0.01 N·m quantum, 0.5 ms delay. At constant speed and
    // torque the delay does not matter; the error is noise + half a quantum, bounded by
    // 6σ + q/2 (Irwin–Hall tails end at 6σ).
    let p = StandParams::car_default();
    let bound_nm = 6.0 * p.sensor.noise_std_nm + 0.5 * p.sensor.quantum_nm + 1e-9;
    let expected_nm = 0.5 * p.power_unit.peak_torque_nm - PU_FRICTION_SHARE * p.shaft.friction_nm;
    let mut stand = Stand::new(p, 200.0).unwrap();
    let (mut sum, mut sum_sq, mut n) = (0.0, 0.0, 0.0);
    for k in 0..3000 {
        let (m, _) = tick(&mut stand, 200.0, 0.0, 0.5, 0.0);
        if k > 1000 {
            let e = m.shaft_torque_nm - expected_nm;
            assert!(e.abs() <= bound_nm, "{e}");
            sum += e;
            sum_sq += e * e;
            n += 1.0;
            // Readings are multiples of the quantum.
            let q = m.shaft_torque_nm / 0.01;
            assert!((q - q.round()).abs() < 1e-6);
        }
    }
    let std = (sum_sq / n - (sum / n) * (sum / n)).sqrt();
    eprintln!(
        "default sensor: mean error {:.4} N·m, std {std:.4} N·m",
        sum / n
    );
    assert!((std - 0.05).abs() < 0.01);
}
