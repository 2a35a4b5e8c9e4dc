//! The induction power unit (thesis 170 kW machine, encoder feedback) on its stand: torque
//! tracking, field weakening, energy plausibility, determinism and robustness.

use hilrig_stand::{
    InductionDiagnostics, InductionParams, PowerUnitModel, SpeedFeedback, Stand, StandCommand,
    StandParams, pu_fault,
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
    // Below base speed (constant torque) and in field weakening. Measured: 90 % in 1.4–5.3 ms (the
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

/// Largest rise of `|i_s|` one electrical step of `h_e_s` can bring while the inverter switches,
/// A: `σLs·Δ|i_s| ≤ h_e·(|u_s| + |e|)` (the resistive drop only opposes the current) with
/// `|u_s| ≤ U_dc/√3` and the back-EMF `|e| = (Lm/Lr)·|1/τr − j·p·ω|·|ψr| ≤ (Lm/Lr)·(1/τr +
/// p·|ω|)·|ψr|`, for the speed `speed_radps` and rotor flux `flux_wb`.
fn one_step_current_rise_a(
    ind: &InductionParams,
    h_e_s: f64,
    speed_radps: f64,
    flux_wb: f64,
) -> f64 {
    let m = &ind.machine;
    let k = m.magnetising_inductance_h / m.rotor_inductance_h();
    let sigma_ls_h = m.leakage_factor() * m.stator_inductance_h();
    let back_emf_v =
        k * (1.0 / m.rotor_time_constant_s() + m.pole_pairs as f64 * speed_radps.abs()) * flux_wb;
    h_e_s * (ind.voltage_limit_v() + back_emf_v) / sigma_ls_h
}

/// A stand with the thesis machine, sensorless or not, and the controller's `Rs` and `Rr`
/// estimates off by the given factors.
fn detuned_params(sensorless: bool, rs_factor: f64, rr_factor: f64) -> StandParams {
    let mut p = StandParams::thesis_induction();
    if let PowerUnitModel::Induction(ind) = &mut p.power_unit_model {
        if sensorless {
            ind.speed_feedback =
                SpeedFeedback::Mras(hilrig_stand::induction::MrasParams::default_tuning());
        }
        ind.estimates.stator_resistance_factor = rs_factor;
        ind.estimates.rotor_resistance_factor = rr_factor;
    }
    p
}

#[test]
fn regen_near_the_voltage_limit_keeps_the_current_in_bounds() {
    // The case proptest shrank `no_nan_under_random_commands` to (kept exactly): sensorless,
    // Rs and Rr estimates at 0.678× and 0.5×, coasting from 199.86 rad/s (2.2× base speed, deep
    // field weakening), then regen 0.99 → 0.32 with the dyno braking towards 0. The regen request
    // needs almost the whole voltage. With the old d-axis-first voltage limiter the saturated q
    // loop had a negative effective resistance and the current ran away to 1315 A (2.9·I_max).
    // Measured now: peak 388 A, within the controller's own 450 A limit; no trip.
    let seq: [(f64, f64, f64, f64, f64); 7] = [
        (0.0, 0.0, 0.0, 0.0, 0.001347243630805847),
        (0.0, 0.0, 0.0, 0.0, 1e-5),
        (0.0, 0.0, 0.0, 0.0, 0.0011388045757253383),
        (0.0, 0.0, 0.0, 0.0, 0.0010251713896232706),
        (0.0, 0.0, 0.0, 0.0, 0.0027706326188936614),
        (0.0, 0.0, 0.0, 0.9905998725676759, 0.002685265266762421),
        (0.0, 0.0, 0.0, 0.3226614859399064, 0.002562674428980826),
    ];
    let p = detuned_params(true, 0.677798677651774, 0.5);
    let current_limit_a = p.induction().unwrap().control.current_limit_a;
    let mut stand = Stand::new(p, 199.85581421722037).unwrap();
    for (w, a, pedal, regen, dt_s) in seq {
        for _ in 0..5 {
            let m = stand.step(
                dt_s,
                &StandCommand {
                    shaft_speed_setpoint_radps: w,
                    shaft_accel_setpoint_radps2: a,
                    pedal,
                    regen,
                    ..Default::default()
                },
            );
            assert_eq!(m.pu_fault_bits, 0);
        }
    }
    let d = diag(&stand);
    eprintln!(
        "peak |i_s| {:.1} A, final {:.1} A, torque {:.0} N·m",
        d.stator_current_peak_a, d.stator_current_a, d.air_gap_torque_nm
    );
    assert_eq!(d.overcurrent_trips, 0);
    assert!(d.pulses_enabled);
    assert!(
        d.stator_current_peak_a <= current_limit_a,
        "{}",
        d.stator_current_peak_a
    );
    assert!(
        d.air_gap_torque_nm < 0.0,
        "still braking: {}",
        d.air_gap_torque_nm
    );
}

#[test]
fn overcurrent_trips_the_pulses_off_and_latches_until_reset() {
    // Provoked with a real cause: the rotor is twice as hot as the controller believes (Rr
    // estimate ×0.5), full regen at 150 rad/s (1.67× base speed). The indirect field orientation
    // slips (the estimated slip is half the real one), the true flux rises while the estimate
    // falls, the voltage saturates and the current climbs past 1.5·I_max. Measured: trip after
    // 0.236 s at 675.0 A; the current is zero 4.2 ms later, 1.0 kJ back in the DC link.
    let mut p = detuned_params(false, 1.0, 0.5);
    p.sensor.noise_std_nm = 0.0;
    let ind = p.induction().unwrap().clone();
    let trip_a = ind.control.overcurrent_trip_a;
    let h_e_s = ind.electrical_step_max_s;
    let speed_radps = 150.0;
    let mut stand = Stand::new(p, speed_radps).unwrap();
    let regen = StandCommand {
        regen: 1.0,
        ..hold_cmd(speed_radps, 0.0)
    };
    let tick_s = 1e-4;
    let mut k = 0;
    let m = loop {
        let m = stand.step(tick_s, &regen);
        k += 1;
        if m.pu_fault_bits != 0 || k >= 5000 {
            break m;
        }
        assert!(diag(&stand).stator_current_a <= trip_a);
    };
    let d = diag(&stand);
    let returned_at_trip_j = stand.pu_electrical_energy_returned_j();
    eprintln!(
        "trip after {:.4} s: peak {:.1} A, flux {:.3} Wb",
        k as f64 * tick_s,
        d.stator_current_peak_a,
        d.rotor_flux_wb
    );
    assert_eq!(m.pu_fault_bits, pu_fault::OVERCURRENT_TRIP);
    assert_eq!(d.overcurrent_trips, 1);
    assert!(!d.pulses_enabled);
    // The comparator acts within one electrical step.
    let speed_at_trip_radps = m.shaft_speed_radps;
    let rise_a = one_step_current_rise_a(&ind, h_e_s, speed_at_trip_radps, d.rotor_flux_wb);
    assert!(d.stator_current_peak_a > trip_a && d.stator_current_peak_a <= trip_a + rise_a);

    // Pulses off: the diodes oppose the current with at least U_dc/√3 against the back-EMF
    // |e| ≤ (Lm/Lr)·(1/τr + p·ω)·|ψr|, so |is| reaches zero within σLs·|is|/(U_dc/√3 − |e|).
    let machine = &ind.machine;
    let back_emf_v = machine.magnetising_inductance_h / machine.rotor_inductance_h()
        * (1.0 / machine.rotor_time_constant_s()
            + machine.pole_pairs as f64 * speed_at_trip_radps.abs())
        * d.rotor_flux_wb;
    let sigma_ls_h = machine.leakage_factor() * machine.stator_inductance_h();
    let decay_bound_s =
        sigma_ls_h * d.stator_current_peak_a / (ind.voltage_limit_v() - back_emf_v) + h_e_s;
    let mut t_zero_s = f64::INFINITY;
    let mut t_s = 0.0;
    // Regen stays requested for 2.5 s (3.6 τr): the fault stays latched, no torque, the dyno
    // holds the speed, and the rotor flux dies away.
    while t_s < 2.5 {
        let m = stand.step(tick_s, &regen);
        t_s += tick_s;
        let d = diag(&stand);
        assert_eq!(m.pu_fault_bits, pu_fault::OVERCURRENT_TRIP);
        assert!(!d.pulses_enabled);
        if d.stator_current_a == 0.0 && t_zero_s.is_infinite() {
            t_zero_s = t_s;
        }
        if t_s > decay_bound_s + tick_s {
            assert_eq!(d.stator_current_a, 0.0, "after {t_s} s");
            assert!(m.pu_torque_nm.abs() < 1e-9, "{}", m.pu_torque_nm);
        }
    }
    let d = diag(&stand);
    eprintln!(
        "current zero {:.2} ms after the trip (bound {:.2} ms); {:.0} J back to the DC link; \
         flux {:.3} Wb after 2.5 s",
        1e3 * t_zero_s,
        1e3 * decay_bound_s,
        stand.pu_electrical_energy_returned_j() - returned_at_trip_j,
        d.rotor_flux_wb
    );
    assert!(
        t_zero_s <= decay_bound_s,
        "{t_zero_s} s > {decay_bound_s} s"
    );
    // The decaying current (leakage and part of the main field) fed the DC link.
    assert!(stand.pu_electrical_energy_returned_j() > returned_at_trip_j);
    assert!((stand.measurement().shaft_speed_radps - speed_radps).abs() < 0.5);
    assert!(d.rotor_flux_wb < 0.1 * ind.control.rated_rotor_flux_wb);
    assert_eq!(d.overcurrent_trips, 1);

    // Reset after demagnetisation: the inverter switches again, re-magnetises the machine and
    // motors on a moderate pedal. (Its torque is off by the same Rr error: measured +44 %.)
    stand.reset_pu_faults();
    let pedal = hold_cmd(speed_radps, 0.3);
    let mut m = stand.measurement();
    for _ in 0..5000 {
        m = stand.step(tick_s, &pedal);
        assert_eq!(m.pu_fault_bits, 0);
    }
    let d = diag(&stand);
    eprintln!(
        "after reset: {:.0} N·m for {:.0} N·m requested, flux {:.3} Wb",
        m.pu_torque_nm, m.pu_torque_request_nm, d.rotor_flux_wb
    );
    assert!(d.pulses_enabled && d.overcurrent_trips == 1);
    assert!(d.rotor_flux_wb > 0.5);
    assert!(m.pu_torque_nm > 0.5 * m.pu_torque_request_nm);
    assert!(m.pu_torque_nm < 2.0 * m.pu_torque_request_nm);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Random setpoints, pedal/regen, tick lengths, sensorless or not, parameter errors:
    /// everything stays finite and the current never exceeds what the inverter's overcurrent
    /// trip allows.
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
        let p = detuned_params(sensorless, rs_factor, rr_factor);
        let ind = p.induction().unwrap().clone();
        let trip_a = ind.control.overcurrent_trip_a;
        let lm_over_tau_r = ind.machine.magnetising_inductance_h / ind.machine.rotor_time_constant_s();
        let total_inertia_kgm2 = p.power_unit.inertia_kgm2 + p.dyno.inertia_kgm2;
        let stand_torque_max_nm = p.dyno.torque_max_nm + p.shaft.friction_nm;
        let mut stand = Stand::new(p, initial_radps).unwrap();
        let mut speed_radps = initial_radps;
        let mut flux_wb = diag(&stand).rotor_flux_wb;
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
                prop_assert_eq!(m.pu_fault_bits != 0, !d.pulses_enabled);
                prop_assert_eq!(m.pu_fault_bits, if d.overcurrent_trips > 0 { pu_fault::OVERCURRENT_TRIP } else { 0 });
                // Physical invariant: the trip comparator checks |i_s| after every electrical
                // step (h_e ≤ electrical_step_max_s) and the pulses are off from the next one;
                // with the pulses off the freewheel diodes only let |i_s| fall (the back-EMF
                // stays inside the DC link here: the flux schedule holds ω·ψr at ≤ 117 Wb·rad/s,
                // conduction needs ≈ 149). So |i_s| never exceeds the trip level by more than
                // what one electrical step can add with the inverter switching. That rise is
                // evaluated with the speed and flux at their largest over the tick: their
                // values at its ends plus what they can change within it (flux:
                // |dψr/dt| ≤ (Lm·|i_s| + |ψr|)/τr; speed: all the stand's torques over its
                // inertia), for |i_s| ≤ 2·I_trip (a larger current fails the check anyway).
                let current_hi_a = 2.0 * trip_a;
                let flux_hi_wb = flux_wb.max(d.rotor_flux_wb);
                let flux_hi_wb = flux_hi_wb
                    + dt_s * (lm_over_tau_r * current_hi_a + flux_hi_wb / ind.machine.rotor_time_constant_s());
                let pu_torque_hi_nm = ind.machine.torque_constant_nm_per_a_wb() * flux_hi_wb * current_hi_a;
                let speed_hi_radps = speed_radps.abs().max(m.shaft_speed_radps.abs())
                    + dt_s * (pu_torque_hi_nm + stand_torque_max_nm) / total_inertia_kgm2;
                let bound_a = trip_a
                    + one_step_current_rise_a(&ind, ind.electrical_step_max_s, speed_hi_radps, flux_hi_wb);
                prop_assert!(
                    d.stator_current_peak_a <= bound_a,
                    "peak {} A > {} A", d.stator_current_peak_a, bound_a
                );
                speed_radps = m.shaft_speed_radps;
                flux_wb = d.rotor_flux_wb;
            }
        }
    }
}
