//! Energy books: PU mechanical energy − dyno absorbed + dyno motoring − friction (− damping)
//! = Δ(kinetic + spring energy) of the stand.
//!
//! With torques held over each sub-step, the work `T·ω_mid·h` equals the kinetic-energy change
//! it causes exactly, so the residual is round-off (measured ≈ 1e-12 relative), far inside the
//! required 0.5 %.

use crate::common;

use common::{TICK_S, ideal_sensor_params};
use hilrig_stand::{DynoMode, ShaftParams, Stand, StandCommand, StandParams};

fn stored_j(stand: &Stand) -> f64 {
    stand.kinetic_energy_j() + stand.spring_energy_j()
}

/// Net energy put into the stand by the machines, minus losses, J.
fn net_input_j(stand: &Stand) -> f64 {
    let m = stand.measurement();
    m.pu_energy_motoring_j - m.pu_energy_generating_j - m.dyno_energy_absorbed_j
        + m.dyno_energy_motoring_j
        - stand.friction_energy_j()
        - stand.damping_energy_j()
}

/// A mixed cycle: pedal ramp into the constant-power region, hold, regen braking, a rate-limited
/// setpoint step, reverse rotation; then torque mode: the dyno motoring forward against regen,
/// absorbing against full pedal, and back to speed mode.
fn command_at(t_s: f64) -> StandCommand {
    if (7.0..9.0).contains(&t_s) {
        let (torque_nm, pedal, regen) = if t_s < 8.0 {
            (-120.0, 0.0, 0.4) // dyno motoring, PU regenerating
        } else {
            (350.0, 1.0, 0.0) // dyno absorbing more than the PU gives: decelerates
        };
        return StandCommand {
            dyno_mode: DynoMode::Torque,
            dyno_torque_setpoint_nm: torque_nm,
            pedal,
            regen,
            ..Default::default()
        };
    }
    let (w, a, pedal, regen) = if t_s < 2.0 {
        (300.0 * t_s, 300.0, 0.8, 0.0) // to 600 rad/s, above base speed
    } else if t_s < 3.0 {
        (600.0, 0.0, 0.3, 0.0)
    } else if t_s < 5.0 {
        (600.0 - 275.0 * (t_s - 3.0), -275.0, 0.0, 0.7) // regen down to 50 rad/s
    } else if t_s < 6.0 {
        (300.0, 0.0, 0.0, 0.0) // step, slewed by the rate limit
    } else if t_s < 7.0 {
        (-100.0, 0.0, 0.2, 0.0) // reverse, PU driving forward against it
    } else {
        (200.0, 0.0, 0.5, 0.0) // speed mode again after the torque-mode phases
    };
    StandCommand {
        shaft_speed_setpoint_radps: w,
        shaft_accel_setpoint_radps2: a,
        pedal,
        regen,
        ..Default::default()
    }
}

fn check_balance(params: StandParams, label: &str) {
    let pu_eff = params.power_unit.efficiency;
    let mut stand = Stand::new(params, 0.0).unwrap();
    let stored0_j = stored_j(&stand);
    let mut worst_relative = 0.0f64;
    let mut ke_at_ramp_end_j = 0.0;
    let mut residual_at_ramp_end_j = 0.0;
    for k in 0..10_000 {
        let t_s = k as f64 * TICK_S;
        stand.step(TICK_S, &command_at(t_s));
        let m = stand.measurement();
        let throughput_j = m.pu_energy_motoring_j
            + m.pu_energy_generating_j
            + m.dyno_energy_absorbed_j
            + m.dyno_energy_motoring_j;
        let residual_j = net_input_j(&stand) - (stored_j(&stand) - stored0_j);
        if throughput_j > 0.0 {
            worst_relative = worst_relative.max(residual_j.abs() / throughput_j);
        }
        if k == 1999 {
            ke_at_ramp_end_j = stored_j(&stand) - stored0_j;
            residual_at_ramp_end_j = residual_j;
        }
    }
    let m = stand.measurement();
    eprintln!(
        "{label}: ΔKE(ramp) {ke_at_ramp_end_j:.1} J, residual {residual_at_ramp_end_j:.2e} J; worst residual/throughput {worst_relative:.2e}; \
         PU +{:.0}/−{:.0} J, dyno absorbed {:.0} J motoring {:.0} J, friction {:.1} J, damping {:.2} J",
        m.pu_energy_motoring_j,
        m.pu_energy_generating_j,
        m.dyno_energy_absorbed_j,
        m.dyno_energy_motoring_j,
        stand.friction_energy_j(),
        stand.damping_energy_j()
    );
    // Required: within 0.5 % of ΔKE. ΔKE of the ramp is ½·0.25·600² = 45 kJ.
    assert!(ke_at_ramp_end_j > 40e3);
    assert!(residual_at_ramp_end_j.abs() <= 0.005 * ke_at_ramp_end_j);
    // In fact round-off only.
    assert!(worst_relative < 1e-9);
    // Every book moved in this cycle.
    assert!(m.pu_energy_generating_j > 1e3);
    assert!(m.dyno_energy_motoring_j > 1e3);
    assert!(m.dyno_energy_absorbed_j > 1e3);
    // Electrical books follow the constant efficiency.
    let drawn = stand.pu_electrical_energy_drawn_j();
    let returned = stand.pu_electrical_energy_returned_j();
    assert!((drawn - m.pu_energy_motoring_j / pu_eff).abs() <= 1e-9 * drawn);
    assert!((returned - m.pu_energy_generating_j * pu_eff).abs() <= 1e-9 * returned);
}

#[test]
fn energy_balances_on_a_rigid_stand() {
    check_balance(ideal_sensor_params(), "rigid");
}

#[test]
fn energy_balances_on_a_compliant_shaft() {
    let mut p = StandParams::car_default();
    p.shaft = ShaftParams {
        stiffness_nm_per_rad: 20e3,
        damping_nm_s_per_rad: 2.0,
        friction_nm: 1.5,
    };
    check_balance(p, "compliant");
}
