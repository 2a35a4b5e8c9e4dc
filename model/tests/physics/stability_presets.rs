//! No NaN and no growing oscillation from standstill to 200 km/h and back to a stop, on every
//! tyre preset, at 500 Hz, 1 kHz, 2 kHz and 10 kHz plant rates.
//!
//! Each run: a motor-like torque on both axles (300 N·m up to base speed, 120 kW above) from
//! standstill until 200 km/h — on the low-μ presets the wheels spin at full torque for most of
//! the run — then full brake (8 kN·m per axle, enough to lock both axles on every preset), the
//! stop and a 3 s hold. No aero (so 200 km/h is reachable on ice), rolling resistance kept.
//!
//! "No growing oscillation" is measured on the body acceleration: its detrended peak-to-peak
//! over 0.5 s windows (oscillation + curvature of the trend) must never exceed what the launch
//! and brake-application transients produce at the start of their phase, and the vehicle must
//! end at rest with the wheels held.

use crate::common;

use hilrig_model::{AxleInput, Road, TyreCurve, Vehicle};

const RATES_HZ: [f64; 4] = [500.0, 1000.0, 2000.0, 10_000.0];
const TOP_SPEED_MPS: f64 = 200.0 / 3.6;
const PEAK_TORQUE_NM: f64 = 300.0;
const MAX_POWER_W: f64 = 120e3;

struct Run {
    drive_windows: Vec<f64>,
    brake_windows: Vec<f64>,
    drive_time_s: f64,
    max_wheel_speed_mps: f64,
    /// share of the braking phase (until the stop) with both wheels locked
    locked_share: f64,
}

fn windows(accel: &[f64], per_window: usize) -> Vec<f64> {
    accel
        .chunks(per_window)
        .filter(|c| c.len() == per_window)
        .map(common::detrended_peak_to_peak)
        .collect()
}

fn run(preset: &str, rate_hz: f64) -> Run {
    let mut p = common::car_with_tyre(preset);
    p.road_load = hilrig_model::RoadLoad::Physical {
        cd_a_m2: 0.0,
        air_density_kgpm3: 1.2,
        rolling_coeff: 0.011,
        wind_mps: 0.0,
    };
    for a in &mut p.axles {
        a.brake_torque_max_nm = 8000.0;
    }
    let gear = p.axles[0].gear_ratio;
    let radius = p.axles[0].wheel_radius_m;
    let dt = 1.0 / rate_hz;
    let mut v = Vehicle::new(p, 0.0).unwrap();
    let check = |v: &Vehicle| {
        let s = v.state();
        assert!(s.speed_mps.is_finite() && s.accel_mps2.is_finite() && s.distance_m.is_finite());
        for a in s.axles.iter().take(2) {
            assert!(
                a.omega_radps.is_finite()
                    && a.slip.is_finite()
                    && a.fx_n.is_finite()
                    && a.fz_n.is_finite(),
                "{preset} at {rate_hz} Hz: {a:?}"
            );
        }
    };
    let mut accel = Vec::new();
    let mut max_wheel_speed_mps: f64 = 0.0;
    while v.state().speed_mps < TOP_SPEED_MPS {
        let mut inputs = [AxleInput::default(); 2];
        for (input, a) in inputs.iter_mut().zip(v.state().axles.iter()) {
            let shaft_speed = (a.omega_radps * gear).abs();
            input.shaft_torque_nm = PEAK_TORQUE_NM.min(MAX_POWER_W / shaft_speed.max(1e-9));
        }
        v.step(dt, Road::default(), &inputs);
        check(&v);
        accel.push(v.state().accel_mps2);
        for a in v.state().axles.iter().take(2) {
            max_wheel_speed_mps = max_wheel_speed_mps.max(a.omega_radps * radius);
        }
        assert!(v.state().time_s < 400.0, "{preset}: never reached 200 km/h");
    }
    let drive_time_s = v.state().time_s;
    let per_window = (0.5 * rate_hz) as usize;
    let drive_windows = windows(&accel, per_window);
    accel.clear();
    let brake = [AxleInput {
        shaft_torque_nm: 0.0,
        brake: 1.0,
        ..Default::default()
    }; 2];
    let mut stopped_at = None;
    let (mut locked_steps, mut sliding_steps) = (0usize, 0usize);
    loop {
        v.step(dt, Road::default(), &brake);
        check(&v);
        if stopped_at.is_none() {
            sliding_steps += 1;
            if v.state().axles[0].held && v.state().axles[1].held {
                locked_steps += 1;
            }
        }
        accel.push(v.state().accel_mps2);
        let t = v.state().time_s;
        if stopped_at.is_none() && v.state().speed_mps.abs() < 1e-3 {
            stopped_at = Some(t);
        }
        if let Some(t0) = stopped_at
            && t > t0 + 5.0
        {
            break;
        }
        assert!(t < drive_time_s + 200.0, "{preset}: never stopped");
    }
    let s = v.state();
    assert!(s.speed_mps.abs() < 1e-3, "{preset}: {}", s.speed_mps);
    assert!(s.axles[0].held && s.axles[1].held, "{preset}: not held");
    // The last 2 s of the 5 s hold are still (the soft mf_ice tyre springs back from its
    // ≈ 7 cm sliding deflection over ≈ 2 s with the 0.7 low-speed damping; the others in < 1 s).
    let last = &accel[accel.len() - 2 * rate_hz as usize..];
    assert!(
        last.iter().all(|a| a.abs() < 1e-3),
        "{preset} {rate_hz} Hz: moving while held"
    );
    Run {
        drive_windows,
        brake_windows: windows(&accel, per_window),
        drive_time_s,
        max_wheel_speed_mps,
        locked_share: locked_steps as f64 / sliding_steps as f64,
    }
}

/// No window after the first exceeds the larger of the first window (the transient that
/// starts the phase) and `floor` m/s².
fn assert_not_growing(label: &str, w: &[f64], floor: f64) {
    let first = w.first().copied().unwrap_or(0.0).max(floor);
    let worst = w.iter().skip(1).copied().fold(0.0, f64::max);
    assert!(
        worst <= first,
        "{label}: window p2p {worst} > first {first} ({w:?})"
    );
}

#[test]
fn every_preset_at_every_rate_from_standstill_to_200_kmh_and_back() {
    for preset in TyreCurve::PRESET_NAMES {
        for rate_hz in RATES_HZ {
            let r = run(preset, rate_hz);
            let drive_worst = r.drive_windows.iter().skip(1).copied().fold(0.0, f64::max);
            let brake_worst = r.brake_windows.iter().skip(1).copied().fold(0.0, f64::max);
            println!(
                "{preset:>15} {rate_hz:>6} Hz: 0→200 km/h in {:6.1} s, max wheel speed {:6.1} m/s, locked {:.3}, \
                 accel p2p/0.5 s drive first {:.4} later ≤ {:.4}, brake first {:.4} later ≤ {:.4}",
                r.drive_time_s,
                r.max_wheel_speed_mps,
                r.locked_share,
                r.drive_windows[0],
                drive_worst,
                r.brake_windows[0],
                brake_worst
            );
            let label = format!("{preset} {rate_hz} Hz");
            assert_not_growing(&format!("{label} drive"), &r.drive_windows, 0.05);
            // Full brake locks both axles almost at once and keeps them locked to the stop.
            assert!(r.locked_share > 0.97, "{label}: locked {}", r.locked_share);
            // Full torque on ice spins the wheels far beyond the road speed.
            if preset.contains("ice") {
                assert!(
                    r.max_wheel_speed_mps > 2.0 * TOP_SPEED_MPS,
                    "{label}: no spin"
                );
            }
            assert_not_growing(&format!("{label} brake"), &r.brake_windows, 0.05);
        }
    }
}
