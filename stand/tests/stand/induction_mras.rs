//! MRAS speed observer on the thesis's induction machine (sensorless: the estimate replaces
//! the encoder in the controller), against the thesis's findings (§1.5):
//! insensitive to a 2× rotor-resistance error, sensitive to a stator-resistance error, poor
//! near zero speed.
//!
//! Method: the dyno holds the shaft at a constant speed (speed-controlled stand, as on the rig);
//! the unit runs at a fixed pedal; after a settling time the relative estimation error
//! `mean |ω̂ − ω| / ω` over the last second is taken. Theory for the bounds (see
//! `stand/src/induction/mras.rs`):
//! - an `Rr` error enters only the adjustable model's slip, so ω̂ is off by the slip error:
//!   `Δω ≈ ω_slip·|1 − Rr,est/Rr|/p`. At base speed and half rated torque the slip is
//!   ≈ 0.9 % of speed, so a 2× error (either way) costs ≤ ≈ 1 %; bound 2 %;
//! - an `Rs` error adds `ΔRs·is` to the integrated back-EMF; relative to the back-EMF
//!   `ω_e·ψs` it grows as `1/ω_e`, so it is tested at 10 % of base speed, where the thesis's
//!   sensitivity shows, against the same `Rr` error at the same point;
//! - near zero speed the back-EMF vanishes: at 2 % of base speed the error is compared with
//!   that at 50 %.

use hilrig_stand::induction::MrasParams;
use hilrig_stand::{PowerUnitModel, SpeedFeedback, Stand, StandCommand, StandParams};

/// Base speed of the thesis unit (synchronous speed at 43 Hz, 3 pole pairs), rad/s.
const BASE_RADPS: f64 = 2.0 * std::f64::consts::PI * 43.0 / 3.0;

struct Outcome {
    /// mean |ω̂ − ω| / ω over the last second (∞ if anything went non-finite).
    relative_error: f64,
    /// mean of ω̂ over the last second, rad/s.
    mean_estimate_radps: f64,
}

fn sensorless(rs_factor: f64, rr_factor: f64) -> StandParams {
    let mut p = StandParams::thesis_induction();
    p.sensor.noise_std_nm = 0.0;
    if let PowerUnitModel::Induction(ind) = &mut p.power_unit_model {
        ind.speed_feedback = SpeedFeedback::Mras(MrasParams::default_tuning());
        ind.estimates.stator_resistance_factor = rs_factor;
        ind.estimates.rotor_resistance_factor = rr_factor;
    }
    p
}

fn hold(p: StandParams, speed_radps: f64, pedal: f64, seconds: f64) -> Outcome {
    let mut stand = Stand::new(p, speed_radps).unwrap();
    let cmd = StandCommand {
        shaft_speed_setpoint_radps: speed_radps,
        shaft_accel_setpoint_radps2: 0.0,
        pedal,
        regen: 0.0,
        ..Default::default()
    };
    let ticks = (seconds / 1e-3) as usize;
    let window = 1000;
    let (mut err_sum, mut est_sum) = (0.0, 0.0);
    for k in 0..ticks {
        let m = stand.step(1e-3, &cmd);
        if k >= ticks - window {
            let est = stand
                .induction_diagnostics()
                .unwrap()
                .speed_estimate_radps
                .unwrap();
            if !est.is_finite() {
                return Outcome {
                    relative_error: f64::INFINITY,
                    mean_estimate_radps: f64::NAN,
                };
            }
            err_sum += (est - m.shaft_speed_radps).abs() / speed_radps;
            est_sum += est;
        }
    }
    Outcome {
        relative_error: err_sum / window as f64,
        mean_estimate_radps: est_sum / window as f64,
    }
}

#[test]
fn estimate_converges_at_mid_and_high_speed() {
    // Exact parameters: the error is only what the two models' discretisations leave.
    for (speed_radps, pedal) in [
        (0.5 * BASE_RADPS, 0.5),
        (BASE_RADPS, 0.5),
        (1.5 * BASE_RADPS, 0.8),
    ] {
        let o = hold(sensorless(1.0, 1.0), speed_radps, pedal, 4.0);
        eprintln!(
            "exact, ω = {speed_radps:.1} rad/s, pedal {pedal}: relative error {:.2e}, mean ω̂ {:.3}",
            o.relative_error, o.mean_estimate_radps
        );
        // Measured: 0.038 % at half and base speed, 0.20 % at 1.5× base (field weakening).
        assert!(
            o.relative_error < 5e-3,
            "{speed_radps}: {}",
            o.relative_error
        );
    }
}

#[test]
fn insensitive_to_twice_the_rotor_resistance() {
    // Observer/controller believe Rr is half (hot rotor, plant 2× the estimate) or double.
    for rr_factor in [0.5, 2.0] {
        let o = hold(sensorless(1.0, rr_factor), BASE_RADPS, 0.5, 4.0);
        eprintln!(
            "Rr × {rr_factor} at base speed, half torque: relative error {:.3} %",
            100.0 * o.relative_error
        );
        assert!(o.relative_error < 0.02, "{}", o.relative_error);
    }
}

#[test]
fn sensitive_to_stator_resistance_at_low_speed() {
    // Half rated torque. For this machine (τr = 0.7 s) an Rr error shows as the slip error,
    // whose *relative* size grows only as 1/ω; an Rs error corrupts the integrated flux by
    // ΔRs·is/ω_e, whose effect grows as ≈ 1/ω². Measured (relative speed error):
    //   speed / base   Rr × 0.5   Rs × 2
    //   20 %           2.59 %     0.60 %
    //    5 %           10.3 %     14.3 %
    // i.e. from 20 % to 5 % speed the Rs error grows 24×, the Rr error 4×, and at 5 % the Rs
    // error is the larger. Bounds: growth ratio > 3× the Rr one; Rs error > Rr error at 5 %.
    let at = |frac: f64, rs: f64, rr: f64| {
        hold(sensorless(rs, rr), frac * BASE_RADPS, 0.5, 4.0).relative_error
    };
    let rr_20 = at(0.2, 1.0, 0.5);
    let rr_5 = at(0.05, 1.0, 0.5);
    let rs_20 = at(0.2, 2.0, 1.0);
    let rs_5 = at(0.05, 2.0, 1.0);
    eprintln!(
        "half torque: Rr × 0.5 → {:.3} % at 20 %, {:.3} % at 5 % speed; Rs × 2 → {:.3} % at 20 %, {:.3} % at 5 %",
        100.0 * rr_20,
        100.0 * rr_5,
        100.0 * rs_20,
        100.0 * rs_5
    );
    assert!(rs_5 / rs_20 > 3.0 * (rr_5 / rr_20));
    assert!(rs_5 > rr_5);
}

#[test]
fn poor_near_zero_speed() {
    // Exact parameters, and a stator 1.5× warmer than the controller believes. Measured: exact
    // 0.019 % at 50 % vs 0.60 % at 2 % speed (31×).
    for rs_factor in [1.0, 1.5] {
        let mid = hold(sensorless(rs_factor, 1.0), 0.5 * BASE_RADPS, 0.3, 4.0);
        let slow = hold(sensorless(rs_factor, 1.0), 0.02 * BASE_RADPS, 0.3, 4.0);
        eprintln!(
            "Rs × {rs_factor}, 30 % pedal: 50 % speed → {:.3} %, 2 % speed → {:.3} %",
            100.0 * mid.relative_error,
            100.0 * slow.relative_error
        );
        assert!(slow.relative_error > 10.0 * mid.relative_error);
    }
}
