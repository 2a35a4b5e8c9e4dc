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
        // A perfect stand with the unit at zero torque: the sensor reads the rotor's inertia
        // torque −J_u·α, and the stand reports the acceleration α it measured with it.
        for (i, input) in inputs.iter_mut().enumerate() {
            let alpha = vehicle.state().axles[i].shaft_accel_radps2;
            input.shaft_torque_nm = -unit_inertia[i] * alpha;
            input.shaft_accel_radps2 = alpha;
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

#[test]
fn coastdown_from_115_kmh_matches_closed_form() {
    let (a, b, c) = (150.0, 2.0, 0.4);
    let mut params = VehicleParams::example_car();
    params.road_load = RoadLoad::Coastdown {
        a_n: a,
        b_n_per_mps: b,
        c_n_per_mps2: c,
    };
    let m_eff = params.effective_mass_kg();
    let (v1, v0) = (115.0 / 3.6, 15.0 / 3.6);
    let expected = coastdown_time_s(m_eff, a, b, c, v1, v0);
    for dt in [1e-3, 1e-4] {
        let simulated = simulate_coastdown(params.clone(), dt, v1, v0);
        let err = (simulated - expected) / expected;
        println!(
            "coastdown 115→15 km/h dt {dt}: expected {expected:.3} s, simulated {simulated:.3} s, error {:.4} %",
            err * 100.0
        );
        assert!(err.abs() < 0.005, "error {err}");
    }
}

/// EPA target coefficients (lbf, lbf/mph, lbf/mph²) of a mid-size car. The closed form is
/// evaluated here entirely in EPA units — force in lbf, speed in mph, mass in lbf per (mph/s)
/// — so it checks the model's unit conversion independently.
#[test]
fn epa_coefficients_give_the_same_coastdown_as_si() {
    let (a_lbf, b_lbf_per_mph, c_lbf_per_mph2) = (30.0, 0.25, 0.019);
    let mut params = VehicleParams::example_car();
    params.road_load = RoadLoad::from_epa(a_lbf, b_lbf_per_mph, c_lbf_per_mph2);
    let m_eff_kg = params.effective_mass_kg();
    // F = m·a: m in lbf/(mph/s) = m_kg · (0.44704 m/s² per mph/s) / (4.4482216152605 N/lbf).
    let m_eff_epa = m_eff_kg * 0.44704 / 4.4482216152605;
    let (v1_mph, v0_mph) = (115.0 / 1.609344, 15.0 / 1.609344);
    let expected = coastdown_time_s(
        m_eff_epa,
        a_lbf,
        b_lbf_per_mph,
        c_lbf_per_mph2,
        v1_mph,
        v0_mph,
    );
    // The same coefficients converted by hand to SI give the same closed-form time.
    let si_expected = coastdown_time_s(
        m_eff_kg,
        a_lbf * 4.4482216152605,
        b_lbf_per_mph * 4.4482216152605 / 0.44704,
        c_lbf_per_mph2 * 4.4482216152605 / (0.44704 * 0.44704),
        115.0 / 3.6,
        15.0 / 3.6,
    );
    assert!((expected - si_expected).abs() < 1e-9 * expected);
    let simulated = simulate_coastdown(params, 1e-3, 115.0 / 3.6, 15.0 / 3.6);
    let err = (simulated - expected) / expected;
    println!(
        "EPA coastdown 115→15 km/h: expected {expected:.3} s, simulated {simulated:.3} s, error {:.4} %",
        err * 100.0
    );
    assert!(err.abs() < 0.005, "error {err}");

    // WLTP f0, f1, f2 (N, N/(km/h), N/(km/h)²): the closed form in km/h units.
    let (f0, f1, f2) = (140.0, 0.9, 0.032);
    let mut params = VehicleParams::example_car();
    params.road_load = RoadLoad::from_wltp(f0, f1, f2);
    // m in N/((km/h)/s) = m_kg / 3.6.
    let expected = coastdown_time_s(params.effective_mass_kg() / 3.6, f0, f1, f2, 115.0, 15.0);
    let simulated = simulate_coastdown(params, 1e-3, 115.0 / 3.6, 15.0 / 3.6);
    let err = (simulated - expected) / expected;
    println!(
        "WLTP coastdown 115→15 km/h: expected {expected:.3} s, simulated {simulated:.3} s, error {:.4} %",
        err * 100.0
    );
    assert!(err.abs() < 0.005, "error {err}");
}
