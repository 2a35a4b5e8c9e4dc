//! Same parameters, seed and commands → bit-identical measurements.

use hilrig_stand::{Stand, StandCommand, StandMeasurement, StandParams};

fn bits(m: &StandMeasurement) -> [u64; 9] {
    [
        m.shaft_speed_radps.to_bits(),
        m.shaft_torque_nm.to_bits(),
        m.pu_torque_nm.to_bits(),
        m.pu_torque_request_nm.to_bits(),
        m.dyno_torque_nm.to_bits(),
        m.dyno_energy_absorbed_j.to_bits(),
        m.dyno_energy_motoring_j.to_bits(),
        m.pu_energy_motoring_j.to_bits(),
        m.pu_energy_generating_j.to_bits(),
    ]
}

/// A deterministic but irregular command sequence (sinusoidal setpoint, pedal/regen switching,
/// varying tick lengths).
fn run(seed: u64, ticks: usize) -> Vec<[u64; 9]> {
    let mut p = StandParams::car_default();
    p.sensor.seed = seed;
    p.sensor.noise_std_nm = 0.5;
    let mut stand = Stand::new(p, 10.0).unwrap();
    let mut out = Vec::with_capacity(ticks);
    let mut t_s = 0.0f64;
    for k in 0..ticks {
        let dt_s = [1e-3, 2.5e-4, 1e-3, 1.7e-3][k % 4];
        let w = 300.0 * (1.3 * t_s).sin();
        let a = 300.0 * 1.3 * (1.3 * t_s).cos();
        let phase = (k / 500) % 3;
        let cmd = StandCommand {
            shaft_speed_setpoint_radps: w,
            shaft_accel_setpoint_radps2: a,
            pedal: if phase == 0 { 0.7 } else { 0.0 },
            regen: if phase == 1 { 0.5 } else { 0.0 },
            ..Default::default()
        };
        out.push(bits(&stand.step(dt_s, &cmd)));
        t_s += dt_s;
    }
    out
}

#[test]
fn same_seed_gives_bit_identical_measurements() {
    let a = run(7, 5000);
    let b = run(7, 5000);
    assert_eq!(a, b);
}

#[test]
fn different_seed_changes_only_the_noise() {
    let a = run(7, 2000);
    let b = run(8, 2000);
    // Torque readings differ...
    assert!(a.iter().zip(&b).any(|(x, y)| x[1] != y[1]));
    // ...while the physics (speed, dyno torque) does not depend on the sensor noise.
    assert!(a.iter().zip(&b).all(|(x, y)| x[0] == y[0] && x[4] == y[4]));
}

#[test]
fn clone_continues_identically() {
    let mut p = StandParams::car_default();
    p.sensor.noise_std_nm = 0.3;
    let mut s1 = Stand::new(p, 0.0).unwrap();
    let cmd = StandCommand {
        shaft_speed_setpoint_radps: 50.0,
        shaft_accel_setpoint_radps2: 0.0,
        pedal: 0.4,
        regen: 0.0,
        ..Default::default()
    };
    for _ in 0..100 {
        s1.step(1e-3, &cmd);
    }
    let mut s2 = s1.clone();
    for _ in 0..100 {
        assert_eq!(bits(&s1.step(1e-3, &cmd)), bits(&s2.step(1e-3, &cmd)));
    }
}

#[test]
fn plant_rate_does_not_change_the_physics() {
    // A 1 kHz and a 10 kHz plant sending the same ramp (setpoint + derivative) see the same
    // stand: the stand sub-steps at 10 kHz either way and extrapolates the setpoint inside the
    // tick. Only round-off of the sub-step length differs.
    let mut p = StandParams::car_default();
    p.sensor.noise_std_nm = 0.0;
    let mut slow = Stand::new(p.clone(), 0.0).unwrap();
    let mut fast = Stand::new(p, 0.0).unwrap();
    let cmd_at = |t_s: f64| StandCommand {
        shaft_speed_setpoint_radps: 100.0 * t_s,
        shaft_accel_setpoint_radps2: 100.0,
        pedal: 0.6,
        regen: 0.0,
        ..Default::default()
    };
    let mut worst_speed = 0.0f64;
    let mut worst_torque = 0.0f64;
    for k in 0..2000 {
        let a = slow.step(1e-3, &cmd_at(k as f64 * 1e-3));
        let mut b = fast.measurement();
        for j in 0..10 {
            b = fast.step(1e-4, &cmd_at(k as f64 * 1e-3 + j as f64 * 1e-4));
        }
        worst_speed = worst_speed.max((a.shaft_speed_radps - b.shaft_speed_radps).abs());
        worst_torque = worst_torque.max((a.shaft_torque_nm - b.shaft_torque_nm).abs());
    }
    eprintln!(
        "1 kHz vs 10 kHz plant: speed {worst_speed:.2e} rad/s, torque {worst_torque:.2e} N·m"
    );
    assert!(worst_speed < 1e-6);
    assert!(worst_torque < 0.011); // one sensor quantum
}
