//! The induction power unit (thesis 170 kW machine, encoder feedback) on its stand: torque
//! tracking, field weakening, energy plausibility, determinism and robustness.

use hilrig_stand::{
    InductionDiagnostics, PowerUnitModel, SpeedFeedback, Stand, StandCommand, StandParams,
};
use proptest::prelude::*;

const BASE_RADPS: f64 = 2.0 * std::f64::consts::PI * 43.0 / 3.0;
const TICK_S: f64 = 1e-3;

fn params() -> StandParams {
    let mut p = StandParams::thesis_induction();
    p.sensor.noise_std_nm = 0.0;
    p
}

fn hold_cmd(speed_radps: f64, pedal: f64) -> StandCommand {
    StandCommand {
        shaft_speed_setpoint_radps: speed_radps,
        shaft_accel_setpoint_radps2: 0.0,
        pedal,
        regen: 0.0,
        ..Default::default()
    }
}

fn diag(stand: &Stand) -> InductionDiagnostics {
    stand.induction_diagnostics().unwrap()
}

#[test]
fn default_stand_keeps_the_envelope_and_thesis_stand_validates() {
    assert_eq!(
        StandParams::car_default().power_unit_model,
        PowerUnitModel::Envelope
    );
    let p = StandParams::thesis_induction();
    p.validate().unwrap();
    assert!(p.induction().is_some());
    // The dyno can overpower the unit at every speed of its range.
    for w in [0.0, 50.0, BASE_RADPS, 150.0, 190.0] {
        assert!(p.dyno.torque_limit_nm(w) > p.power_unit.torque_limit_nm(w));
    }
    let mut bad = StandParams::thesis_induction();
    if let PowerUnitModel::Induction(ind) = &mut bad.power_unit_model {
        ind.electrical_step_max_s = 1e-3;
    }
    assert!(bad.validate().is_err());
}

/// Step the pedal at constant speed (the dyno holds it); sample the air-gap torque every
/// 0.1 ms: time to 90 % of the request, and the steady error after 0.5 s.
fn torque_step(speed_radps: f64, pedal: f64) -> (f64, f64, f64) {
    let mut stand = Stand::new(params(), speed_radps).unwrap();
    let cmd = hold_cmd(speed_radps, pedal);
    let mut t90_s = f64::INFINITY;
    let mut request_nm = 0.0;
    for k in 0..5000 {
        let m = stand.step(1e-4, &cmd);
        request_nm = m.pu_torque_request_nm;
        if t90_s.is_infinite() && stand.pu_torque_now_nm() >= 0.9 * request_nm {
            t90_s = (k + 1) as f64 * 1e-4;
        }
    }
    let torque_nm = stand.pu_torque_now_nm();
    (t90_s, torque_nm, request_nm)
}

#[test]
fn torque_tracks_the_request_fast_and_accurately() {
    // Below base speed (constant torque) and in field weakening. Measured: 90 % in 1.4–4.9 ms (the
    // voltage limit slows the 135 rad/s case),
    // steady error < 0.01 %. Bounds: 10 ms (the brief) and 2 % (the envelope's accuracy class).
    for (speed_radps, pedal) in [(0.0, 0.5), (45.0, 1.0), (85.0, 0.5), (135.0, 0.8)] {
        let (t90_s, torque_nm, request_nm) = torque_step(speed_radps, pedal);
        let rel = (torque_nm - request_nm).abs() / request_nm;
        eprintln!(
            "ω {speed_radps} rad/s, pedal {pedal}: request {request_nm:.1} N·m, 90 % after {:.2} ms, steady {torque_nm:.1} N·m ({:.3} %)",
            1e3 * t90_s,
            100.0 * rel
        );
        assert!(t90_s <= 10e-3, "{t90_s}");
        assert!(rel < 0.02, "{rel}");
    }
}

#[test]
fn field_weakening_keeps_rated_power_above_base_speed() {
    // Full pedal at 1.0, 1.5 and 1.9× base speed: the characteristic asks P/ω; the machine must
    // deliver it within the voltage limit, with the flux reduced ≈ 1/ω or more.
    // Measured: power 170.0 kW at all three; flux 1.30 → 0.86 → 0.62 Wb.
    let mut last_flux_wb = f64::INFINITY;
    for ratio in [1.0, 1.5, 1.9] {
        let speed_radps = ratio * BASE_RADPS;
        let mut stand = Stand::new(params(), speed_radps).unwrap();
        for _ in 0..2000 {
            stand.step(TICK_S, &hold_cmd(speed_radps, 1.0));
        }
        let d = diag(&stand);
        let power_w = stand.pu_torque_now_nm() * stand.pu_speed_radps();
        eprintln!(
            "{ratio}× base: P = {:.1} kW, flux {:.3} Wb, |u| {:.1} V of {:.1} V, |i| {:.1} A",
            power_w / 1e3,
            d.rotor_flux_wb,
            d.stator_voltage_v,
            d.voltage_limit_v,
            d.stator_current_a
        );
        assert!((power_w - 170e3).abs() < 0.03 * 170e3, "{power_w}");
        assert!(d.stator_voltage_v <= d.voltage_limit_v * (1.0 + 1e-9));
        assert!(d.rotor_flux_wb < last_flux_wb || ratio == 1.0);
        if ratio > 1.0 {
            assert!(d.rotor_flux_wb <= 1.30 / ratio * 1.01);
        }
        last_flux_wb = d.rotor_flux_wb;
    }
}

#[test]
fn electrical_input_covers_mechanical_output_when_motoring() {
    // Ramp 20 → 150 rad/s at full pedal (constant torque, then field weakening), then hold.
    // Books: E_el = E_mech + copper losses + ΔW_magnetic, to discretisation accuracy.
    // Measured: residual 1.0e-4 of E_el; efficiency 94.5 % (copper losses only: no iron,
    // friction or inverter losses in the model).
    let mut stand = Stand::new(params(), 20.0).unwrap();
    let w0 = diag(&stand).magnetic_energy_j;
    for k in 0..4000 {
        let t_s = k as f64 * TICK_S;
        let (w, a) = if t_s < 2.0 {
            (20.0 + 65.0 * t_s, 65.0)
        } else {
            (150.0, 0.0)
        };
        let cmd = StandCommand {
            shaft_speed_setpoint_radps: w,
            shaft_accel_setpoint_radps2: a,
            pedal: 1.0,
            regen: 0.0,
            ..Default::default()
        };
        stand.step(TICK_S, &cmd);
    }
    let d = diag(&stand);
    let residual_j = d.electrical_energy_j
        - d.mechanical_energy_j
        - d.copper_loss_j
        - (d.magnetic_energy_j - w0);
    eprintln!(
        "E_el {:.0} J, E_mech {:.0} J, copper {:.0} J, ΔW_mag {:.0} J, residual {:.2e} of E_el, η {:.4}",
        d.electrical_energy_j,
        d.mechanical_energy_j,
        d.copper_loss_j,
        d.magnetic_energy_j - w0,
        residual_j / d.electrical_energy_j,
        d.mechanical_energy_j / d.electrical_energy_j
    );
    assert!(d.mechanical_energy_j > 1e5);
    assert!(d.electrical_energy_j >= d.mechanical_energy_j);
    assert!(d.copper_loss_j > 0.0);
    assert!(residual_j.abs() < 1e-3 * d.electrical_energy_j);
    assert!(stand.pu_electrical_energy_drawn_j() >= d.electrical_energy_j);
}

fn run_bits(feedback: SpeedFeedback) -> Vec<[u64; 4]> {
    let mut p = StandParams::thesis_induction();
    p.sensor.noise_std_nm = 2.0;
    if let PowerUnitModel::Induction(ind) = &mut p.power_unit_model {
        ind.speed_feedback = feedback;
    }
    let mut stand = Stand::new(p, 10.0).unwrap();
    let mut out = Vec::new();
    let mut t_s = 0.0f64;
    for k in 0..3000 {
        let dt_s = [1e-3, 2.5e-4, 1e-3, 1.7e-3][k % 4];
        let w = 60.0 + 50.0 * (1.3 * t_s).sin();
        let phase = (k / 400) % 3;
        let cmd = StandCommand {
            shaft_speed_setpoint_radps: w,
            shaft_accel_setpoint_radps2: 65.0 * (1.3 * t_s).cos(),
            pedal: if phase == 0 { 0.7 } else { 0.0 },
            regen: if phase == 1 { 0.5 } else { 0.0 },
            ..Default::default()
        };
        let m = stand.step(dt_s, &cmd);
        let d = diag(&stand);
        out.push([
            m.shaft_speed_radps.to_bits(),
            m.shaft_torque_nm.to_bits(),
            m.pu_torque_nm.to_bits(),
            d.speed_estimate_radps.unwrap_or(0.0).to_bits(),
        ]);
        t_s += dt_s;
    }
    out
}

#[test]
fn reruns_are_bit_identical() {
    for fb in [
        SpeedFeedback::Encoder,
        SpeedFeedback::Mras(hilrig_stand::induction::MrasParams::default_tuning()),
    ] {
        assert_eq!(run_bits(fb.clone()), run_bits(fb));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Random setpoints, pedal/regen, tick lengths, sensorless or not, parameter errors:
    /// everything stays finite and the current stays near its limit.
    #[test]
    fn no_nan_under_random_commands(
        seq in prop::collection::vec(
            (-250.0f64..250.0, -2000.0f64..2000.0, -0.5f64..1.5, -0.5f64..1.5, 1e-5f64..3e-3),
            1..60,
        ),
        sensorless in any::<bool>(),
        rs_factor in 0.5f64..2.0,
        rr_factor in 0.5f64..2.0,
        initial_radps in -100.0f64..200.0,
    ) {
        let mut p = StandParams::thesis_induction();
        if let PowerUnitModel::Induction(ind) = &mut p.power_unit_model {
            if sensorless {
                ind.speed_feedback =
                    SpeedFeedback::Mras(hilrig_stand::induction::MrasParams::default_tuning());
            }
            ind.estimates.stator_resistance_factor = rs_factor;
            ind.estimates.rotor_resistance_factor = rr_factor;
        }
        let current_limit_a = p.induction().unwrap().control.current_limit_a;
        let mut stand = Stand::new(p, initial_radps).unwrap();
        for (w, a, pedal, regen, dt_s) in seq {
            for _ in 0..5 {
                let m = stand.step(dt_s, &StandCommand {
                    shaft_speed_setpoint_radps: w,
                    shaft_accel_setpoint_radps2: a,
                    pedal,
                    regen,
                    ..Default::default()
                });
                let d = diag(&stand);
                prop_assert!(m.shaft_speed_radps.is_finite() && m.shaft_torque_nm.is_finite());
                prop_assert!(m.pu_torque_nm.is_finite() && d.rotor_flux_wb.is_finite());
                prop_assert!(d.speed_estimate_radps.unwrap_or(0.0).is_finite());
                prop_assert!(d.stator_current_a < 2.0 * current_limit_a, "{}", d.stator_current_a);
            }
        }
    }
}
