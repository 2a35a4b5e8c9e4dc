//! Closed-loop checks without any process: a "recording" made by simulating the rig's own
//! vehicle with a known torque profile (`common::simulate`), identified back, and the recovered
//! torques compared with the known ones against tolerances derived from the physics.
//!
//! The profile (`common::total_torque_nm`): 30 s at 1 kHz of the built-in AWD car from 8 m/s,
//! a 1 s fade-in, then 60 N·m + 200 N·m at 0.1 Hz + 80 N·m at 0.45 Hz of total unit torque
//! (drive and regeneration, up to half the 650 N·m of peak torque).

use crate::common;

use common::*;
use hilrig_identify::{IdentifyError, IdentifyOptions, Tracking, identify};

/// The error of a pure time shift δ of a torque T: δ·rms(dT/dt). Two shifts make up the
/// tolerance of a correct method on a record whose split it knows:
/// * the loop's one-step delay Δ (each PI acts on the error at the start of its step);
/// * the lag between a torque and the body acceleration it causes: the wheel–tyre mode, a
///   second-order low-pass with group delay 2ζ/ω_n at low frequency; ζ ≤ 1 bounds it by
///   2/ω_n (ω_n at the lowest normal load of the run; ≈ 15 ms for the car).
///
/// The PI (bandwidth kp = 5 rad/s) removes part of the shift error below its bandwidth; the
/// bound does not count on that, so it is conservative.
fn shift_bound_nm(rig: &hilrig_config::Rig, i: usize, fz_min_n: f64, true_nm: &[f64]) -> f64 {
    let dt = 1.0 / rig.rate_hz;
    (dt + 2.0 / wheel_tyre_mode_radps(rig, i, fz_min_n)) * rms_rate(true_nm, dt)
}

/// Speed only, the split known (300:350, the default: proportional to the units' peak
/// torques). Tolerance per axle: the shift bound above (car: ≈ 0.45 % of peak torque), for the
/// identified torque and for the inverse dynamics alike. Also the speed tracking must be
/// within the best figure the thesis reports (0.05 % RMS).
#[test]
fn speed_only_recovers_the_torques_of_a_known_split() {
    let rig = awd_car();
    let truth = simulate(&rig, 30.0, 8.0, peak_split);
    let id = identify(&rig, &speed_only(&truth), &IdentifyOptions::default()).unwrap();
    assert_eq!(id.tracking, Tracking::Speed);
    assert_eq!(id.time_s.len(), 30_000);
    println!(
        "speed tracking: {:.5} m/s RMS = {:.4} % (max {:.4} m/s)",
        id.speed_tracking.rms_error_mps,
        id.speed_tracking.rms_error_pct,
        id.speed_tracking.max_abs_error_mps
    );
    assert!(id.speed_tracking.rms_error_pct < 0.05);
    for (i, a) in id.axles.iter().enumerate() {
        let truth_nm = a.true_shaft_torque_nm.as_ref().unwrap();
        let (fz_min, _) = min_max(&a.fz_n);
        let bound = shift_bound_nm(&rig, i, fz_min, truth_nm);
        let e = a.torque_error.unwrap();
        let inv = a.inverse_torque_error.unwrap();
        let peak = a.peak_torque_nm.unwrap();
        println!(
            "{}: identified {:.3} N·m RMS ({:.3} % of peak), inverse {:.3} N·m ({:.3} %), \
             bound {:.3} N·m ({:.3} %)",
            a.id,
            e.rms_error_nm,
            e.rms_error_pct_of_peak.unwrap(),
            inv.rms_error_nm,
            inv.rms_error_pct_of_peak.unwrap(),
            bound,
            100.0 * bound / peak
        );
        assert!(e.rms_error_nm <= bound, "{}: {e:?} > {bound}", a.id);
        assert!(inv.rms_error_nm <= bound, "{}: {inv:?} > {bound}", a.id);
        // Not a trivial bound: the torque itself varies by far more.
        assert!(rms(truth_nm) > 20.0 * bound);
    }
}

/// Speed and shaft speeds, the split unknown and wandering (front share 0.46 ± 0.2 at 0.07 Hz,
/// the feed-forward assuming 0.46 throughout). Tolerance per axle: the shift bound plus what
/// the differential loop leaves of the split error ΔT_i = T_i − s_i·ΣT: it integrates ΔT away
/// at the rate λ = J_i·ki·K_d/(1 + J_i·kp·K_d), K_d = G²·η·v/(r²·F_z·C_κ) (module doc of
/// `method`), so it trails by ≈ rms(dΔT_i/dt)/λ, taken at the slowest rate of the run (lowest
/// speed, highest normal load): ≈ 1.5 % of peak torque for the car.
///
/// Speed only cannot see the split: its error is the split error itself (within 10 %), and
/// shaft-speed tracking must beat it at least 5×.
#[test]
fn shaft_speeds_recover_the_torques_of_an_unknown_split() {
    let rig = awd_car();
    let truth = simulate(&rig, 30.0, 8.0, wandering_split);
    let options = IdentifyOptions::default();
    let id = identify(&rig, &truth, &options).unwrap();
    assert_eq!(id.tracking, Tracking::ShaftSpeeds);
    let speed = identify(&rig, &speed_only(&truth), &options).unwrap();
    assert_eq!(speed.tracking, Tracking::Speed);
    println!(
        "speed tracking: {:.5} m/s RMS = {:.4} %",
        id.speed_tracking.rms_error_mps, id.speed_tracking.rms_error_pct
    );
    assert!(id.speed_tracking.rms_error_pct < 0.05);

    let dt = 1.0 / rig.rate_hz;
    let truths: Vec<&Vec<f64>> = id
        .axles
        .iter()
        .map(|a| a.true_shaft_torque_nm.as_ref().unwrap())
        .collect();
    let total: Vec<f64> = (0..id.time_s.len())
        .map(|k| truths.iter().map(|t| t[k]).sum())
        .collect();
    let (v_min, _) = min_max(&id.record_speed_mps);
    let m_eff = effective_mass_kg(&rig);
    for (i, a) in id.axles.iter().enumerate() {
        let p = &rig.vehicle.axles[i];
        let (fz_min, fz_max) = min_max(&a.fz_n);
        let split_error: Vec<f64> = truths[i]
            .iter()
            .zip(&total)
            .map(|(t, s)| t - a.torque_share * s)
            .collect();
        let j_i = m_eff * p.wheel_radius_m.powi(2) / (p.gear_ratio.powi(2) * 2.0);
        let k_d = p.gear_ratio.powi(2) * p.gear_efficiency_drive * v_min
            / (p.wheel_radius_m.powi(2) * fz_max * p.tyre.curve.slip_stiffness());
        let lambda = j_i * options.shaft_speed_ki_per_s2 * k_d
            / (1.0 + j_i * options.shaft_speed_kp_per_s * k_d);
        let bound =
            shift_bound_nm(&rig, i, fz_min, truths[i]) + rms_rate(&split_error, dt) / lambda;
        let e = a.torque_error.unwrap();
        let e_speed = speed.axles[i].torque_error.unwrap();
        let w = a.shaft_speed_tracking.unwrap();
        println!(
            "{}: identified {:.3} N·m RMS ({:.3} % of peak), bound {:.3} N·m (λ = {lambda:.2}/s); \
             speed only {:.3} N·m, inverse {:.3} N·m, split error {:.3} N·m; shaft speed {:.4} \
             rad/s RMS ({:.4} %)",
            a.id,
            e.rms_error_nm,
            e.rms_error_pct_of_peak.unwrap(),
            bound,
            e_speed.rms_error_nm,
            a.inverse_torque_error.unwrap().rms_error_nm,
            rms(&split_error),
            w.rms_error_radps,
            w.rms_error_pct
        );
        assert!(e.rms_error_nm <= bound, "{}: {e:?} > {bound}", a.id);
        let ratio = e_speed.rms_error_nm / rms(&split_error);
        assert!(
            (0.9..1.1).contains(&ratio),
            "speed-only error / split error = {ratio}"
        );
        assert!(e.rms_error_nm * 5.0 < e_speed.rms_error_nm);
    }
}

/// The gains' trade-off, on the car: a clean record and the same with measurement noise
/// (σ = 0.01 m/s on speed, 0.05 rad/s on the shaft speeds, white at 1 kHz).
///
/// * Speed loop (known split): the noisy error must stay within the clean bound plus the noise
///   it lets through, s_i·r_i/(G_i·η)·m_eff·σ_v·(√12/((2H)^1.5·Δ) + kp) (the window fit's
///   acceleration noise, 2H samples, and the P term's; added, not in quadrature: conservative);
///   the default kp = 5 must have the lowest clean + noisy sum of kp ∈ {2, 5, 10} (ki = kp²);
///   kp = 40 must lose the record (the loop closes through the wheel–tyre mode).
/// * Shaft loops (wandering split): the default kp = 20 must have the lowest noisy error of
///   kp ∈ {10, 20, 40} (ki = kp²).
#[test]
fn default_gains_balance_tracking_and_noise() {
    let rig = awd_car();
    let dt = 1.0 / rig.rate_hz;
    let known = simulate(&rig, 30.0, 8.0, peak_split);
    let known_noisy = noisy(&known, 0.01, 0.05, 7);
    let gains = |kp: f64| IdentifyOptions {
        speed_kp_per_s: kp,
        speed_ki_per_s2: kp * kp,
        shaft_speed_kp_per_s: kp,
        shaft_speed_ki_per_s2: kp * kp,
        ..IdentifyOptions::default()
    };
    let worst_pct = |id: &hilrig_identify::Identification| {
        id.axles
            .iter()
            .map(|a| a.torque_error.unwrap().rms_error_pct_of_peak.unwrap())
            .fold(0.0, f64::max)
    };

    // Noise bound at the defaults.
    let defaults = IdentifyOptions::default();
    let id = identify(&rig, &speed_only(&known_noisy), &defaults).unwrap();
    let m_eff = effective_mass_kg(&rig);
    let two_h = (defaults.accel_window_s / dt).round();
    for (i, a) in id.axles.iter().enumerate() {
        let p = &rig.vehicle.axles[i];
        let truth_nm = a.true_shaft_torque_nm.as_ref().unwrap();
        let (fz_min, _) = min_max(&a.fz_n);
        let noise_nm = a.torque_share * p.wheel_radius_m / (p.gear_ratio * p.gear_efficiency_drive)
            * m_eff
            * 0.01
            * (12f64.sqrt() / (two_h.powf(1.5) * dt) + defaults.speed_kp_per_s);
        let bound = shift_bound_nm(&rig, i, fz_min, truth_nm) + noise_nm;
        let e = a.torque_error.unwrap();
        println!(
            "noisy, speed only, {}: {:.3} N·m RMS ({:.3} %), bound {:.3} N·m",
            a.id,
            e.rms_error_nm,
            e.rms_error_pct_of_peak.unwrap(),
            bound
        );
        assert!(e.rms_error_nm <= bound);
    }

    let mut sums = Vec::new();
    for kp in [2.0, 5.0, 10.0] {
        let clean = worst_pct(&identify(&rig, &speed_only(&known), &gains(kp)).unwrap());
        let noisy = worst_pct(&identify(&rig, &speed_only(&known_noisy), &gains(kp)).unwrap());
        println!("speed loop kp {kp}: clean {clean:.3} %, noisy {noisy:.3} % of peak");
        sums.push((kp, clean + noisy));
    }
    let best = sums.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap().0;
    assert_eq!(best, defaults.speed_kp_per_s);
    match identify(&rig, &speed_only(&known), &gains(40.0)) {
        Err(IdentifyError::Diverged { time_s, reason }) => {
            println!("speed loop kp 40: lost the record at {time_s} s: {reason}")
        }
        other => panic!(
            "kp = 40 should lose the record: {:?}",
            other.map(|i| i.speed_tracking)
        ),
    }

    let wandering = noisy(&simulate(&rig, 30.0, 8.0, wandering_split), 0.01, 0.05, 11);
    let mut errors = Vec::new();
    for kp in [10.0, 20.0, 40.0] {
        let e = worst_pct(&identify(&rig, &wandering, &gains(kp)).unwrap());
        println!("shaft loops kp {kp}: noisy {e:.3} % of peak");
        errors.push((kp, e));
    }
    let best = errors.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap().0;
    assert_eq!(best, defaults.shaft_speed_kp_per_s);
}

/// Three axles: the 6×6 truck (three 1900 N·m units, middle share fixed, front 0.25 ± 0.1),
/// shaft-speed tracking at the default gains, with the tolerance of the 2-axle case (shift
/// bound plus the differential loop's trail, with J_i shared by 3); and the stability limit
/// the default shaft gain keeps its distance from: at kp = 80 (4×) the truck's wheel-level
/// loop (crossover kp·J_i/J_wheel ≈ 2600 rad/s, near π/Δ) loses the record.
#[test]
fn truck_three_axles_and_the_shaft_gain_limit() {
    let rig = truck();
    let truth = simulate(&rig, 20.0, 8.0, truck_split);
    let options = IdentifyOptions::default();
    let id = identify(&rig, &truth, &options).unwrap();
    assert_eq!(id.tracking, Tracking::ShaftSpeeds);
    let dt = 1.0 / rig.rate_hz;
    let truths: Vec<&Vec<f64>> = id
        .axles
        .iter()
        .map(|a| a.true_shaft_torque_nm.as_ref().unwrap())
        .collect();
    let total: Vec<f64> = (0..id.time_s.len())
        .map(|k| truths.iter().map(|t| t[k]).sum())
        .collect();
    let (v_min, _) = min_max(&id.record_speed_mps);
    let m_eff = effective_mass_kg(&rig);
    for (i, a) in id.axles.iter().enumerate() {
        let p = &rig.vehicle.axles[i];
        let (fz_min, fz_max) = min_max(&a.fz_n);
        let split_error: Vec<f64> = truths[i]
            .iter()
            .zip(&total)
            .map(|(t, s)| t - a.torque_share * s)
            .collect();
        let j_i = m_eff * p.wheel_radius_m.powi(2) / (p.gear_ratio.powi(2) * 3.0);
        let k_d = p.gear_ratio.powi(2) * p.gear_efficiency_drive * v_min
            / (p.wheel_radius_m.powi(2) * fz_max * p.tyre.curve.slip_stiffness());
        let lambda = j_i * options.shaft_speed_ki_per_s2 * k_d
            / (1.0 + j_i * options.shaft_speed_kp_per_s * k_d);
        let bound =
            shift_bound_nm(&rig, i, fz_min, truths[i]) + rms_rate(&split_error, dt) / lambda;
        let e = a.torque_error.unwrap();
        println!(
            "truck {}: {:.2} N·m RMS ({:.3} % of peak), bound {:.2} N·m; inverse {:.2} N·m",
            a.id,
            e.rms_error_nm,
            e.rms_error_pct_of_peak.unwrap(),
            bound,
            a.inverse_torque_error.unwrap().rms_error_nm
        );
        assert!(e.rms_error_nm <= bound, "{}: {e:?} > {bound}", a.id);
    }
    let too_high = IdentifyOptions {
        shaft_speed_kp_per_s: 80.0,
        shaft_speed_ki_per_s2: 6400.0,
        ..IdentifyOptions::default()
    };
    assert!(matches!(
        identify(&rig, &truth, &too_high),
        Err(IdentifyError::Diverged { .. })
    ));
}

/// A coarse record: the known-split run sampled at 10 Hz (speed and true torque), as a
/// spreadsheet would hold it. Resampled to 1 kHz it is piecewise linear; the feed-forward's
/// window widens to 3 record steps (0.3 s) and the identification must meet the same shift
/// bound as from the 1 kHz record.
#[test]
fn a_10_hz_record_meets_the_same_tolerance() {
    let rig = awd_car();
    let truth = simulate(&rig, 30.0, 8.0, peak_split);
    let idx: Vec<usize> = (0..truth.len()).step_by(100).collect();
    let pick = |x: &[f64]| idx.iter().map(|&k| x[k]).collect::<Vec<f64>>();
    let coarse = hilrig_identify::Record {
        origin: "10 Hz".into(),
        time_s: pick(&truth.time_s),
        speed_mps: pick(&truth.speed_mps),
        grade: None,
        brake: None,
        axles: truth
            .axles
            .iter()
            .map(|a| hilrig_identify::AxleRecord {
                id: a.id.clone(),
                shaft_speed_radps: None,
                shaft_torque_nm: Some(pick(a.shaft_torque_nm.as_ref().unwrap())),
            })
            .collect(),
    };
    let id = identify(&rig, &coarse, &IdentifyOptions::default()).unwrap();
    let fine = identify(&rig, &speed_only(&truth), &IdentifyOptions::default()).unwrap();
    for (i, a) in id.axles.iter().enumerate() {
        let (fz_min, _) = min_max(&a.fz_n);
        let bound = shift_bound_nm(
            &rig,
            i,
            fz_min,
            fine.axles[i].true_shaft_torque_nm.as_ref().unwrap(),
        );
        let e = a.torque_error.unwrap();
        println!(
            "10 Hz, {}: {:.3} N·m RMS ({:.3} % of peak), bound {:.3} N·m",
            a.id,
            e.rms_error_nm,
            e.rms_error_pct_of_peak.unwrap(),
            bound
        );
        assert!(e.rms_error_nm <= bound);
    }
}
