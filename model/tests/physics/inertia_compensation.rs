//! Inertia compensation of the stands' power units (see the `vehicle` module doc).
//!
//! The stand is simulated here: its rotor (J_u) follows the commanded shaft speed with a
//! first-order lag τ (a speed-controlled dyno), the unit produces T_u, and the sensor between
//! rotor and dyno reads T_s = T_u − J_u·α_rotor, which reaches the model one step late together
//! with the rotor acceleration the stand measured over the same step.

use hilrig_model::{AxleInput, Road, Vehicle, VehicleParams};

/// Simulated stand for one axle.
struct Stand {
    unit_inertia_kgm2: f64,
    tracking_lag_s: f64,
    rotor_speed_radps: f64,
    rotor_accel_radps2: f64,
}

impl Stand {
    /// Advances the rotor toward the setpoint over dt and returns the sensor torque.
    fn step(&mut self, dt_s: f64, setpoint_radps: f64, unit_torque_nm: f64) -> f64 {
        let before = self.rotor_speed_radps;
        if self.tracking_lag_s > 0.0 {
            // Exact discretisation of ω̇ = (ω* − ω)/τ over dt.
            let k = 1.0 - (-dt_s / self.tracking_lag_s).exp();
            self.rotor_speed_radps += k * (setpoint_radps - self.rotor_speed_radps);
        } else {
            self.rotor_speed_radps = setpoint_radps;
        }
        self.rotor_accel_radps2 = (self.rotor_speed_radps - before) / dt_s;
        unit_torque_nm - self.unit_inertia_kgm2 * self.rotor_accel_radps2
    }
}

fn lossless_car() -> VehicleParams {
    let mut p = VehicleParams::example_car();
    for a in &mut p.axles {
        a.gear_efficiency_drive = 1.0;
        a.gear_efficiency_overrun = 1.0;
        // A light virtual driveline (slip test) against a heavy rotor: G²·J_u = 81·0.06 =
        // 4.9 kg·m² > J = 2.4 kg·m².
        a.inertia_kgm2 = 2.4;
    }
    p
}

const UNIT_INERTIA_KGM2: f64 = 0.06;

/// Unit torque program: launch, lift off, regen.
fn unit_torque_nm(t_s: f64) -> f64 {
    if t_s < 4.0 {
        120.0
    } else if t_s < 6.0 {
        0.0
    } else {
        -60.0
    }
}

/// Runs the model against simulated stands; returns the speed trace (every step) and the
/// largest |shaft acceleration| (infinite when the wheel speed diverged).
fn run_with_stands(
    compensate: bool,
    tracking_lag_s: f64,
    dt_s: f64,
    duration_s: f64,
) -> (Vec<f64>, f64) {
    let mut p = lossless_car();
    for a in &mut p.axles {
        a.unit_inertia_kgm2 = if compensate { UNIT_INERTIA_KGM2 } else { 0.0 };
    }
    let mut v = Vehicle::new(p, 0.0).unwrap();
    let mut stands: Vec<Stand> = (0..2)
        .map(|_| Stand {
            unit_inertia_kgm2: UNIT_INERTIA_KGM2,
            tracking_lag_s,
            rotor_speed_radps: 0.0,
            rotor_accel_radps2: 0.0,
        })
        .collect();
    let mut inputs = [AxleInput::default(); 2];
    let mut speeds = vec![];
    let mut late_accel_max: f64 = 0.0;
    for _ in 0..(duration_s / dt_s).round() as usize {
        let t = v.state().time_s;
        v.step(dt_s, Road::default(), &inputs);
        let alpha = v.state().axles[0].shaft_accel_radps2;
        if !alpha.is_finite() || alpha.abs() > 1e9 {
            late_accel_max = f64::INFINITY;
            break;
        }
        late_accel_max = late_accel_max.max(alpha.abs());
        // The stands now track the new setpoints; their sensor readings go into the next step.
        for (i, stand) in stands.iter_mut().enumerate() {
            inputs[i].shaft_torque_nm = stand.step(
                dt_s,
                v.state().axles[i].shaft_speed_radps,
                unit_torque_nm(t),
            );
            inputs[i].shaft_accel_radps2 = stand.rotor_accel_radps2;
        }
        speeds.push(v.state().speed_mps);
    }
    (speeds, late_accel_max)
}

/// The reference: the vehicle with the rotor inertia simply added to the virtual inertia,
/// driven by the unit torque directly (what the rig should reproduce).
fn run_reference(dt_s: f64, duration_s: f64) -> Vec<f64> {
    let mut p = lossless_car();
    for a in &mut p.axles {
        a.inertia_kgm2 += a.gear_ratio * a.gear_ratio * UNIT_INERTIA_KGM2;
    }
    let mut v = Vehicle::new(p, 0.0).unwrap();
    let mut speeds = vec![];
    for _ in 0..(duration_s / dt_s).round() as usize {
        let t = v.state().time_s;
        let input = AxleInput {
            shaft_torque_nm: unit_torque_nm(t),
            brake: 0.0,
            ..Default::default()
        };
        v.step(dt_s, Road::default(), &[input; 2]);
        speeds.push(v.state().speed_mps);
    }
    speeds
}

#[test]
fn compensated_model_equals_vehicle_with_rotor_inertia() {
    let dt = 1e-3;
    let reference = run_reference(dt, 10.0);
    for lag_s in [0.0, 0.002, 0.005] {
        let (speeds, _) = run_with_stands(true, lag_s, dt, 10.0);
        assert_eq!(speeds.len(), reference.len(), "diverged with lag {lag_s}");
        let max_err = speeds
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let v_max = reference.iter().cloned().fold(0.0, f64::max);
        println!(
            "tracking lag {lag_s} s: max speed error {max_err:.2e} m/s (v_max {v_max:.2} m/s)"
        );
        // Perfect tracking: the same vehicle up to the one-step delay of the torque
        // (≤ 1 ms of 120 N·m); a lagging dyno adds a small transient error.
        let tolerance = if lag_s == 0.0 { 0.01 } else { 0.05 };
        assert!(max_err < tolerance, "lag {lag_s}: {max_err}");
    }
}

#[test]
fn without_compensation_a_heavy_rotor_makes_the_loop_unstable() {
    // G²·J_u/J = 4.86/2.4 ≈ 2: ω̇_k ≈ −2·ω̇_(k−1): the wheel acceleration alternates in
    // sign and doubles every step (the tyre force saturates and cannot stop it).
    let (bad, bad_accel) = run_with_stands(false, 0.0, 1e-3, 3.0);
    let (good, good_accel) = run_with_stands(true, 0.0, 1e-3, 3.0);
    println!(
        "uncompensated: |α_shaft| passed 1e9 rad/s² after {} steps; compensated: max |α_shaft| {good_accel:.1} rad/s² over {} steps",
        bad.len(),
        good.len()
    );
    assert!(bad_accel.is_infinite() && bad.len() < 100);
    assert!(good.len() == 3000 && good_accel < 2000.0);
}
