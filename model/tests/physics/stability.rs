//! Test 4: launch from standstill on dry and ice with a constant shaft torque, and a full brake
//! lock-up at speed on wet — at dt = 1e-4, 1e-3 and 2e-3 s. No NaN, no growing oscillation,
//! and the same trajectory whatever the plant period (sub-stepping makes the result converge).

use crate::common;

use hilrig_model::{AxleInput, GRAVITY_MPS2, Road, TyreCurve, Vehicle};

const DTS_S: [f64; 3] = [1e-4, 1e-3, 2e-3];

struct Trace {
    speed_mps: Vec<f64>,
    accel_mps2: Vec<f64>,
    slip_velocity_mps: Vec<f64>,
    distance_m: Vec<f64>,
    held: Vec<bool>,
}

/// Runs for `duration_s`, recording every 1 ms (the coarsest step that divides all periods
/// is 2 ms, so records are taken at each step and compared at common times).
fn run(tyre: &str, v0_mps: f64, input: AxleInput, dt_s: f64, duration_s: f64) -> Trace {
    let mut p = common::car_with_tyre(tyre);
    // Brakes strong enough to lock the loaded front axle (r·μ_peak·Fz,f ≈ 3.1 kN·m on wet).
    for a in &mut p.axles {
        a.brake_torque_max_nm = 5000.0;
    }
    let mut v = Vehicle::new(p, v0_mps).unwrap();
    let steps = (duration_s / dt_s).round() as usize;
    let mut t = Trace {
        speed_mps: vec![],
        accel_mps2: vec![],
        slip_velocity_mps: vec![],
        distance_m: vec![],
        held: vec![],
    };
    for _ in 0..steps {
        v.step(dt_s, Road::default(), &[input; 2]);
        let s = v.state();
        for a in s.axles.iter().take(2) {
            assert!(a.omega_radps.is_finite() && a.slip.is_finite() && a.fx_n.is_finite());
        }
        assert!(s.speed_mps.is_finite() && s.accel_mps2.is_finite());
        t.speed_mps.push(s.speed_mps);
        t.accel_mps2.push(s.accel_mps2);
        t.slip_velocity_mps
            .push(s.axles[0].omega_radps * 0.32 - s.speed_mps);
        t.distance_m.push(s.distance_m);
        t.held.push(s.axles[0].held && s.axles[1].held);
    }
    t
}

#[test]
fn launch_on_dry_is_smooth_and_dt_independent() {
    let torque = AxleInput {
        shaft_torque_nm: 100.0,
        brake: 0.0,
        ..Default::default()
    };
    let mut final_speeds = vec![];
    for dt in DTS_S {
        let t = run("dry_asphalt", 0.0, torque, dt, 5.0);
        let n = t.speed_mps.len();
        // Monotonic speed after the first 50 ms: no oscillation strong enough to reverse.
        let start = (0.05 / dt) as usize;
        assert!(t.speed_mps[start..].windows(2).all(|w| w[1] >= w[0]));
        // Acceleration settles: in the last second it is smooth (jitter < 0.01 m/s² per step)
        // and it matches the rigid-tyre estimate a = (ΣG·η·T/r − F_road)/m_eff within 2 %.
        let last_second = &t.accel_mps2[n - (1.0 / dt) as usize..];
        assert!(
            common::max_jump(last_second) < 0.01,
            "{}",
            common::max_jump(last_second)
        );
        let p = common::car_with_tyre("dry_asphalt");
        let v_end = t.speed_mps[n - 1];
        let drive_n = 2.0 * 9.0 * 0.96 * 100.0 / 0.32;
        let expected =
            (drive_n - p.road_load.force_n(v_end, 1800.0 * GRAVITY_MPS2)) / p.effective_mass_kg();
        let a_end = t.accel_mps2[n - 1];
        println!("dry launch dt {dt}: v(5 s) {v_end:.4} m/s, a {a_end:.4} vs {expected:.4} m/s²");
        assert!((a_end - expected).abs() < 0.02 * expected);
        final_speeds.push(v_end);
    }
    let spread = final_speeds
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max)
        - final_speeds.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(spread < 1e-3 * final_speeds[0], "{final_speeds:?}");
}

#[test]
fn launch_on_ice_spins_but_stays_bounded() {
    for (tyre, torque_nm) in [
        ("ice", 20.0),
        ("mf_ice", 20.0),
        ("ice", 200.0),
        ("mf_ice", 200.0),
    ] {
        let input = AxleInput {
            shaft_torque_nm: torque_nm,
            brake: 0.0,
            ..Default::default()
        };
        let curve = TyreCurve::preset(tyre).unwrap();
        let (_, mu_peak) = curve.peak();
        let mut final_speeds = vec![];
        for dt in DTS_S {
            let t = run(tyre, 0.0, input, dt, 5.0);
            let n = t.speed_mps.len();
            // Adhesion-limited: never more than μ_peak·g (+ the wheels' share of nothing).
            let start = (0.05 / dt) as usize;
            let a_max = t.accel_mps2[start..]
                .iter()
                .cloned()
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                a_max <= mu_peak * GRAVITY_MPS2 * 1.001,
                "{tyre}: a_max {a_max}"
            );
            assert!(t.speed_mps[n - 1] > 0.5);
            // No growing oscillation: the slip-velocity wiggle of the last second is no larger
            // than that of the second one.
            let w = (1.0 / dt) as usize;
            let late = common::detrended_peak_to_peak(&t.accel_mps2[n - w..]);
            let early = common::detrended_peak_to_peak(&t.accel_mps2[w..2 * w]);
            assert!(
                late <= early.max(1e-3) * 1.01,
                "{tyre} dt {dt}: {early} → {late}"
            );
            final_speeds.push(t.speed_mps[n - 1]);
            println!(
                "{tyre} {torque_nm} N·m dt {dt}: v(5 s) {:.4} m/s, slip velocity {:.2} m/s",
                t.speed_mps[n - 1],
                t.slip_velocity_mps[n - 1]
            );
        }
        let lo = final_speeds.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = final_speeds
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(hi - lo < 0.005 * hi, "{tyre}: {final_speeds:?}");
    }
}

#[test]
fn full_lock_up_on_wet_stops_and_stays() {
    let input = AxleInput {
        shaft_torque_nm: 0.0,
        brake: 1.0,
        ..Default::default()
    };
    let curve = TyreCurve::preset("mf_wet").unwrap();
    let (_, mu_peak) = curve.peak();
    let mu_locked = curve.mu(1.0);
    let mut stop_distances = vec![];
    for dt in DTS_S {
        let t = run("mf_wet", 25.0, input, dt, 6.0);
        let n = t.speed_mps.len();
        // The wheels lock within 0.2 s and stay locked.
        let lock = (0.2 / dt) as usize;
        assert!(t.held[lock..].iter().all(|h| *h));
        // While sliding above 5 m/s the deceleration is between the locked and the peak μ.
        for (v, a) in t.speed_mps.iter().zip(&t.accel_mps2).skip(lock) {
            if *v > 5.0 {
                assert!(-a >= mu_locked * GRAVITY_MPS2 * 0.97, "a {a} at v {v}");
                assert!(-a <= mu_peak * GRAVITY_MPS2 * 1.03, "a {a} at v {v}");
            }
        }
        let k_stop = t.speed_mps.iter().position(|v| *v <= 0.0).expect("stops");
        let x_stop = t.distance_m[k_stop];
        // After the stop the tyre's deflection springs back a little, then it is still.
        let x_min = t.distance_m[k_stop..]
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        assert!(x_stop - x_min < 0.05, "rocked back {} m", x_stop - x_min);
        assert!(t.speed_mps[n - 1].abs() < 1e-3);
        println!(
            "wet lock-up dt {dt}: stop at {:.3} s after {x_stop:.3} m, rock-back {:.1} mm",
            k_stop as f64 * dt,
            (x_stop - x_min) * 1e3
        );
        stop_distances.push(x_stop);
    }
    let lo = stop_distances.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = stop_distances
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(hi - lo < 0.01 * hi, "{stop_distances:?}");
    // Stopping distance is bracketed by the constant-μ formula v²/(2μg) for μ_peak and μ(1).
    let x = stop_distances[0];
    assert!(x > 25.0f64.powi(2) / (2.0 * mu_peak * GRAVITY_MPS2) * 0.97);
    assert!(x < 25.0f64.powi(2) / (2.0 * mu_locked * GRAVITY_MPS2) * 1.03);
}
