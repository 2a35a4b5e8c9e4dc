//! The virtual power unit (no dyno, the speed imposed by the plant) against closed forms: the
//! envelope's first-order lag and power limit, the DC link's torque limit, the energy books, and
//! the induction variant tracking its request. Also: it runs the stand's own power-unit code.

use hilrig_stand::{
    PowerUnitParams, Stand, StandCommand, StandParams, VirtualPowerUnit, VirtualUnitCommand,
    VirtualUnitParams,
};

const TICK_S: f64 = 1e-3;

fn envelope() -> VirtualPowerUnit {
    VirtualPowerUnit::new(
        VirtualUnitParams::from_stand(&StandParams::car_default()),
        0.0,
    )
    .unwrap()
}

fn hold(speed_radps: f64, pedal: f64, regen: f64, limit: Option<f64>) -> VirtualUnitCommand {
    VirtualUnitCommand {
        shaft_speed_radps: speed_radps,
        shaft_accel_radps2: 0.0,
        pedal,
        regen,
        torque_limit_nm: limit,
    }
}

#[test]
fn below_base_speed_torque_settles_to_pedal_times_peak_with_the_lag() {
    // Car unit: 300 N·m, base speed 400 rad/s, τ = 5 ms. At 200 rad/s and pedal 0.6 the request
    // is 180 N·m and the sub-stepped lag is the exact discretisation: T(t) = T*(1 − e^(−t/τ)).
    let mut u = envelope();
    let pu = PowerUnitParams::car_default();
    let target_nm = 0.6 * pu.peak_torque_nm;
    let mut worst = 0.0f64;
    for k in 1..=50 {
        let out = u.step(TICK_S, &hold(200.0, 0.6, 0.0, None));
        let t_s = k as f64 * TICK_S;
        let expected_nm = target_nm * -(-t_s / pu.torque_time_constant_s).exp_m1();
        worst = worst.max((out.torque_nm - expected_nm).abs());
        assert_eq!(out.torque_request_nm, target_nm);
    }
    println!("lag: worst |T − T*(1 − e^(−t/τ))| = {worst:.2e} N·m over 50 ms");
    assert!(worst < 1e-9 * target_nm, "{worst}");
    // Settled after 10·τ: within e^(−10) of the target.
    let settled = u.last_output().torque_nm;
    assert!((settled - target_nm).abs() < 5e-5 * target_nm, "{settled}");
}

#[test]
fn above_base_speed_the_power_limit_holds() {
    // 800 rad/s: T_max = 120 kW / 800 = 150 N·m; pedal 1 → mechanical power → 120 kW. During a
    // ramp 500 → 1200 rad/s, T·ω never exceeds P_max (the envelope is clamped at each sub-step's
    // speed).
    let pu = PowerUnitParams::car_default();
    let mut u = VirtualPowerUnit::new(
        VirtualUnitParams::from_stand(&StandParams::car_default()),
        800.0,
    )
    .unwrap();
    for _ in 0..100 {
        u.step(TICK_S, &hold(800.0, 1.0, 0.0, None));
    }
    let out = u.last_output();
    // After 100 ms = 20·τ the lag is within e^(−20) ≈ 2e-9 of the envelope.
    assert!(
        (out.torque_nm - 150.0).abs() < 1e-6 * 150.0,
        "{}",
        out.torque_nm
    );
    assert!((out.mechanical_power_w - pu.max_power_w).abs() < 1e-6 * pu.max_power_w);
    let mut worst_w = 0.0f64;
    for k in 0..700 {
        let w = 500.0 + k as f64;
        let out = u.step(
            TICK_S,
            &VirtualUnitCommand {
                shaft_speed_radps: w,
                shaft_accel_radps2: 1000.0,
                pedal: 1.0,
                ..Default::default()
            },
        );
        worst_w = worst_w.max(out.mechanical_power_w);
    }
    println!("ramp above base speed: largest mean mechanical power {worst_w:.3} W");
    assert!(worst_w <= pu.max_power_w * (1.0 + 1e-12), "{worst_w}");
}

#[test]
fn torque_limit_caps_motoring_and_braking() {
    let mut u = envelope();
    // Motoring at 200 rad/s, pedal 1 (request 300 N·m), limit 100 N·m.
    let mut peak = 0.0f64;
    for _ in 0..100 {
        let out = u.step(TICK_S, &hold(200.0, 1.0, 0.0, Some(100.0)));
        peak = peak.max(out.torque_nm.abs());
        assert_eq!(
            out.torque_request_nm, 300.0,
            "the request is reported unlimited"
        );
    }
    assert!(peak <= 100.0);
    assert!((u.last_output().torque_nm - 100.0).abs() < 1e-6);
    // The limit drops to 40 N·m: the delivered torque is clamped on the first sub-step.
    let out = u.step(TICK_S, &hold(200.0, 1.0, 0.0, Some(40.0)));
    assert_eq!(out.torque_nm, 40.0);
    assert!(out.mean_torque_nm <= 40.0 * (1.0 + 1e-12));
    // Regenerating (request −250 N·m at 200 rad/s), limit 80: |T| ≤ 80, braking.
    for _ in 0..100 {
        let out = u.step(TICK_S, &hold(200.0, 0.0, 1.0, Some(80.0)));
        assert!(out.torque_nm >= -80.0 && out.torque_nm <= 40.0);
    }
    assert!((u.last_output().torque_nm + 80.0).abs() < 1e-6);
    // A lost (NaN) or negative limit means no torque; None means none.
    let out = u.step(TICK_S, &hold(200.0, 1.0, 0.0, Some(f64::NAN)));
    assert_eq!(out.torque_nm, 0.0);
    let out = u.step(TICK_S, &hold(200.0, 1.0, 0.0, Some(-5.0)));
    assert_eq!(out.torque_nm, 0.0);
    for _ in 0..100 {
        u.step(TICK_S, &hold(200.0, 1.0, 0.0, None));
    }
    assert!((u.last_output().torque_nm - 300.0).abs() < 1e-6);
}

/// A drive-like profile on the car unit: accelerate 0 → 900 rad/s at full pedal (through base
/// speed), cruise at part pedal, then regenerate back to 100 rad/s.
fn drive_profile(u: &mut VirtualPowerUnit) -> (f64, f64) {
    let mut w = 0.0;
    let mut electrical_sum_j = 0.0;
    let mut mechanical_sum_j = 0.0;
    let mut tick = |u: &mut VirtualPowerUnit, w: &mut f64, a: f64, pedal: f64, regen: f64| {
        let out = u.step(
            TICK_S,
            &VirtualUnitCommand {
                shaft_speed_radps: *w,
                shaft_accel_radps2: a,
                pedal,
                regen,
                torque_limit_nm: None,
            },
        );
        *w += a * TICK_S;
        electrical_sum_j += out.electrical_power_w * TICK_S;
        mechanical_sum_j += out.mechanical_power_w * TICK_S;
    };
    for _ in 0..3000 {
        tick(u, &mut w, 300.0, 1.0, 0.0);
    }
    for _ in 0..2000 {
        tick(u, &mut w, 0.0, 0.3, 0.0);
    }
    for _ in 0..4000 {
        tick(u, &mut w, -200.0, 0.0, 0.8);
    }
    (electrical_sum_j, mechanical_sum_j)
}

#[test]
fn envelope_energy_books_balance_with_the_losses() {
    // Motoring: E_el ≥ W (P_el = P_m/η); generating: E_el ≤ W (P_el = P_m·η); the differences
    // are the losses, booked from their own formula: (E_drawn − E_returned) − (W_mot − W_gen)
    // = E_loss.
    let mut u = envelope();
    let (electrical_sum_j, mechanical_sum_j) = drive_profile(&mut u);
    let out = u.last_output();
    let eta = PowerUnitParams::car_default().efficiency;
    assert!(out.electrical_energy_drawn_j > out.mechanical_energy_motoring_j);
    assert!(out.electrical_energy_returned_j < out.mechanical_energy_generating_j);
    assert!(
        out.mechanical_energy_generating_j > 1e5,
        "the profile regenerates"
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    // Σ(P/η·h) against (Σ P·h)/η over 90 000 sub-steps: round-off only.
    assert!(
        rel(
            out.electrical_energy_drawn_j,
            out.mechanical_energy_motoring_j / eta
        ) < 1e-10
    );
    assert!(
        rel(
            out.electrical_energy_returned_j,
            out.mechanical_energy_generating_j * eta
        ) < 1e-10
    );
    let electrical_net_j = out.electrical_energy_drawn_j - out.electrical_energy_returned_j;
    let mechanical_net_j = out.mechanical_energy_motoring_j - out.mechanical_energy_generating_j;
    let residual =
        (electrical_net_j - mechanical_net_j - out.loss_energy_j) / out.electrical_energy_drawn_j;
    // The tick means the plant reads add up to the same books.
    let tick_residual = (electrical_sum_j - electrical_net_j) / out.electrical_energy_drawn_j;
    let tick_mech_residual = (mechanical_sum_j - mechanical_net_j) / out.electrical_energy_drawn_j;
    println!(
        "envelope books: drawn {:.1} kJ, returned {:.1} kJ, losses {:.1} kJ; \
         residual {residual:.1e}, Σ tick means vs books {tick_residual:.1e} (el), \
         {tick_mech_residual:.1e} (mech)",
        out.electrical_energy_drawn_j / 1e3,
        out.electrical_energy_returned_j / 1e3,
        out.loss_energy_j / 1e3
    );
    assert!(residual.abs() < 1e-9, "{residual}");
    assert!(tick_residual.abs() < 1e-9, "{tick_residual}");
    assert!(tick_mech_residual.abs() < 1e-9, "{tick_mech_residual}");
}

#[test]
fn runs_the_stands_power_unit_code() {
    // Below base speed the envelope's request does not depend on the speed, so a stand and a
    // virtual unit with the same parameters and pedal must deliver bit-identical torques
    // although the stand's speed wanders under the dyno's control.
    let mut p = StandParams::car_default();
    p.sensor.noise_std_nm = 0.0;
    let mut stand = Stand::new(p.clone(), 150.0).unwrap();
    let mut unit = VirtualPowerUnit::new(VirtualUnitParams::from_stand(&p), 150.0).unwrap();
    for k in 0..500 {
        let pedal = if k < 250 { 0.7 } else { 0.2 };
        let m = stand.step(
            TICK_S,
            &StandCommand {
                shaft_speed_setpoint_radps: 150.0,
                pedal,
                ..Default::default()
            },
        );
        let out = unit.step(TICK_S, &hold(150.0, pedal, 0.0, None));
        assert_eq!(
            m.pu_torque_nm.to_bits(),
            out.torque_nm.to_bits(),
            "tick {k}"
        );
        assert_eq!(m.pu_torque_request_nm, out.torque_request_nm);
    }
}

#[test]
fn stand_applies_a_torque_limit_too() {
    let mut p = StandParams::car_default();
    p.sensor.noise_std_nm = 0.0;
    let mut stand = Stand::new(p, 150.0).unwrap();
    stand.set_pu_torque_limit_nm(Some(120.0));
    let cmd = StandCommand {
        shaft_speed_setpoint_radps: 150.0,
        pedal: 1.0,
        ..Default::default()
    };
    for _ in 0..100 {
        assert!(stand.step(TICK_S, &cmd).pu_torque_nm <= 120.0);
    }
    assert!((stand.measurement().pu_torque_nm - 120.0).abs() < 1e-6);
    stand.set_pu_torque_limit_nm(None);
    for _ in 0..100 {
        stand.step(TICK_S, &cmd);
    }
    assert!((stand.measurement().pu_torque_nm - 300.0).abs() < 1e-6);
}

#[test]
fn induction_variant_delivers_the_requested_torque() {
    // The thesis's 170 kW unit at 60 rad/s (below its 90 rad/s base speed), pedal 0.5 →
    // 944 N·m request. The current loops (1500 rad/s) reach the request within a few ms; what is
    // left is the slow residue of the current PI's integrator (≈ 0.2 %, decaying with its
    // 0.2 s integral time, see `induction::control`). Measured: tick-mean torque within 0.17 %
    // of the request from 20 ms on, 0.04 % at 0.3 s. Stated tolerance: 0.2 % from 20 ms, 0.05 %
    // at 0.3 s. The books close on the machine equations, E_el = W + E_copper + ΔW_magnetic, to
    // the machine integration's accuracy (measured 2e-5 of E_el; bound 1e-3).
    let params = VirtualUnitParams::from_stand(&StandParams::thesis_induction());
    let mut u = VirtualPowerUnit::new(params.clone(), 60.0).unwrap();
    let w0_j = u.last_output().magnetic_energy_j;
    let request_nm = 0.5 * params.power_unit.peak_torque_nm;
    let mut errors = Vec::new();
    for k in 0..300 {
        let out = u.step(TICK_S, &hold(60.0, 0.5, 0.0, None));
        assert!((out.torque_request_nm - request_nm).abs() < 1e-9);
        if k >= 20 {
            errors.push((out.mean_torque_nm - request_nm).abs() / request_nm);
        }
    }
    let worst = errors.iter().cloned().fold(0.0, f64::max);
    let last = *errors.last().unwrap();
    let out = u.last_output();
    let electrical_net_j = out.electrical_energy_drawn_j - out.electrical_energy_returned_j;
    let mechanical_net_j = out.mechanical_energy_motoring_j - out.mechanical_energy_generating_j;
    let residual =
        (electrical_net_j - mechanical_net_j - out.loss_energy_j - (out.magnetic_energy_j - w0_j))
            / electrical_net_j;
    println!(
        "induction: |T̄ − T*|/T* ≤ {worst:.2e} from 20 ms on, {last:.2e} at 0.3 s; \
         E_el {:.1} kJ, W {:.1} kJ, copper {:.2} kJ, residual {residual:.1e}; η {:.4}",
        electrical_net_j / 1e3,
        mechanical_net_j / 1e3,
        out.loss_energy_j / 1e3,
        mechanical_net_j / electrical_net_j
    );
    assert!(worst < 2e-3, "{worst}");
    assert!(last < 5e-4, "{last}");
    assert!(residual.abs() < 1e-3, "{residual}");
    assert!(out.electrical_energy_drawn_j > out.mechanical_energy_motoring_j);

    // With a limit of 500 N·m the request is capped and the machine follows it.
    for _ in 0..100 {
        u.step(TICK_S, &hold(60.0, 0.5, 0.0, Some(500.0)));
    }
    let limited = u.last_output().mean_torque_nm;
    println!("induction limited to 500 N·m: {limited:.2} N·m after 0.1 s");
    assert!((limited - 500.0).abs() < 2e-3 * 500.0, "{limited}");

    // Regenerating at 60 rad/s: it returns less than it takes in mechanically.
    let before = u.last_output();
    for _ in 0..300 {
        u.step(TICK_S, &hold(60.0, 0.0, 0.5, None));
    }
    let after = u.last_output();
    let returned_j = after.electrical_energy_returned_j - before.electrical_energy_returned_j;
    let generated_j = after.mechanical_energy_generating_j - before.mechanical_energy_generating_j;
    assert!(returned_j > 0.0 && returned_j < generated_j);
}

#[test]
fn identical_inputs_give_identical_outputs() {
    let run = || {
        let mut u = VirtualPowerUnit::new(
            VirtualUnitParams::from_stand(&StandParams::thesis_induction()),
            20.0,
        )
        .unwrap();
        let mut bits = Vec::new();
        for k in 0..400 {
            let out = u.step(
                [1e-3, 2.5e-4, 1.7e-3][k % 3],
                &VirtualUnitCommand {
                    shaft_speed_radps: 20.0 + 0.2 * k as f64,
                    shaft_accel_radps2: 200.0,
                    pedal: if k < 200 { 0.8 } else { 0.0 },
                    regen: 0.6,
                    torque_limit_nm: (k % 50 < 10).then_some(700.0),
                },
            );
            bits.push([
                out.torque_nm.to_bits(),
                out.electrical_power_w.to_bits(),
                out.loss_energy_j.to_bits(),
            ]);
        }
        bits
    };
    assert_eq!(run(), run());
}

#[test]
fn bad_parameters_and_inputs_are_refused_or_tolerated() {
    let mut p = VirtualUnitParams::from_stand(&StandParams::car_default());
    p.power_unit.efficiency = 1.2;
    let e = VirtualPowerUnit::new(p, 0.0).unwrap_err();
    assert!(e.to_string().contains("power_unit.efficiency"), "{e}");
    let mut p = VirtualUnitParams::from_stand(&StandParams::car_default());
    p.sub_step_s = 0.1;
    assert!(
        VirtualPowerUnit::new(p, 0.0)
            .unwrap_err()
            .to_string()
            .contains("sub_step_s")
    );
    let p = VirtualUnitParams::from_stand(&StandParams::car_default());
    assert!(VirtualPowerUnit::new(p, f64::NAN).is_err());

    // Non-positive tick: nothing happens. Non-finite speed: the last speed is held.
    let mut u = envelope();
    let before = u.last_output();
    assert_eq!(u.step(0.0, &hold(100.0, 1.0, 0.0, None)), before);
    assert_eq!(u.step(f64::NAN, &hold(100.0, 1.0, 0.0, None)), before);
    u.step(TICK_S, &hold(100.0, 0.5, 0.0, None));
    let out = u.step(
        TICK_S,
        &VirtualUnitCommand {
            shaft_speed_radps: f64::INFINITY,
            shaft_accel_radps2: f64::NAN,
            pedal: 0.5,
            ..Default::default()
        },
    );
    assert_eq!(out.shaft_speed_radps, 100.0);
    assert!(out.torque_nm.is_finite() && out.electrical_power_w.is_finite());
    // The demand the plant plans with: the request's electrical power by the envelope's η.
    let pu = PowerUnitParams::car_default();
    assert_eq!(
        u.electrical_demand_w(1.0, 0.0, 200.0),
        300.0 * 200.0 / pu.efficiency
    );
    assert_eq!(
        u.electrical_demand_w(0.0, 1.0, 200.0),
        -250.0 * 200.0 * pu.efficiency
    );
}
