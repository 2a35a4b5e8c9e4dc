//! Test 1: coastdown time against the closed form of m_eff·dv/dt = −(A + B·v + C·v²).
//!
//! Integrating dt = −m_eff·dv/(A + Bv + Cv²) from v1 down to v0 with Δ = 4AC − B² > 0 gives
//! t = (2·m_eff/√Δ)·[atan((2C·v1 + B)/√Δ) − atan((2C·v0 + B)/√Δ)].

use hilrig_model::{AxleInput, Road, RoadLoad, Vehicle, VehicleParams};

fn coastdown_time_s(m_eff_kg: f64, a: f64, b: f64, c: f64, v1_mps: f64, v0_mps: f64) -> f64 {
    let delta = 4.0 * a * c - b * b;
    assert!(delta > 0.0);
    let sd = delta.sqrt();
    2.0 * m_eff_kg / sd
        * (((2.0 * c * v1_mps + b) / sd).atan() - ((2.0 * c * v0_mps + b) / sd).atan())
}

/// Coasts from v1 to v0 and returns the time. The power units are unpowered (T_u = 0) and
/// track the commanded shaft speed perfectly, so each sensor reads T_s = −J_u·α_shaft of the
/// last step (one sample late, as on the rig).
fn simulate_coastdown(params: VehicleParams, dt_s: f64, v1_mps: f64, v0_mps: f64) -> f64 {
    let unit_inertia: Vec<f64> = params.axles.iter().map(|a| a.unit_inertia_kgm2).collect();
    let mut vehicle = Vehicle::new(params, v1_mps).unwrap();
    let mut inputs = [AxleInput::default(); 2];
    let mut prev_v = v1_mps;
    let mut prev_t = 0.0;
    loop {
        for (i, input) in inputs.iter_mut().enumerate() {
            input.shaft_torque_nm = -unit_inertia[i] * vehicle.state().axles[i].shaft_accel_radps2;
        }
        vehicle.step(dt_s, Road::default(), &inputs);
        let s = vehicle.state();
        if s.speed_mps <= v0_mps {
            // Linear interpolation of the crossing inside the last step.
            return prev_t + (prev_v - v0_mps) / (prev_v - s.speed_mps) * (s.time_s - prev_t);
        }
        prev_v = s.speed_mps;
        prev_t = s.time_s;
        assert!(s.time_s < 1000.0, "coastdown never reached v0");
    }
}

#[test]
fn coastdown_matches_closed_form() {
    let (a, b, c) = (150.0, 2.0, 0.4);
    let mut params = VehicleParams::example_car();
    params.road_load = RoadLoad::Coastdown {
        a_n: a,
        b_n_per_mps: b,
        c_n_per_mps2: c,
    };
    let m_eff = params.effective_mass_kg();
    // m_eff includes the rotating inertias: 1800 + 2·2.4/0.32².
    assert!((m_eff - (1800.0 + 2.0 * 2.4 / (0.32 * 0.32))).abs() < 1e-9);
    let (v1, v0) = (80.0 / 3.6, 15.0 / 3.6);
    let expected = coastdown_time_s(m_eff, a, b, c, v1, v0);
    let simulated = simulate_coastdown(params.clone(), 1e-3, v1, v0);
    let err = (simulated - expected) / expected;
    println!(
        "coastdown 80→15 km/h: expected {expected:.3} s, simulated {simulated:.3} s, error {:.4} %",
        err * 100.0
    );
    assert!(err.abs() < 0.005, "error {err}");

    // With a unit inertia on each axle (rotor on the stand, compensated by the model), m_eff
    // grows by G²·J_u/r² and the time scales with it. Lossless gears: the closed form has no
    // driveline loss for the rotor's kinetic energy flowing to the wheel.
    for axle in &mut params.axles {
        axle.unit_inertia_kgm2 = 0.05;
        axle.gear_efficiency_drive = 1.0;
        axle.gear_efficiency_overrun = 1.0;
    }
    let m_eff = params.effective_mass_kg();
    let expected = coastdown_time_s(m_eff, a, b, c, v1, v0);
    let simulated = simulate_coastdown(params, 1e-3, v1, v0);
    let err = (simulated - expected) / expected;
    println!(
        "with unit inertia: expected {expected:.3} s, simulated {simulated:.3} s, error {:.4} %",
        err * 100.0
    );
    assert!(err.abs() < 0.005, "error {err}");
}
