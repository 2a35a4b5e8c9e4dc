//! Helpers shared by the integration tests: a plant-like driver loop at a fixed tick.
#![allow(dead_code)]

use hilrig_stand::{Stand, StandCommand, StandMeasurement, StandParams};

/// Plant tick used by the tests, s (1 kHz, the slowest plant rate).
pub const TICK_S: f64 = 1e-3;

/// Car default with an ideal sensor (no noise, no quantisation, no delay), for closed forms.
pub fn ideal_sensor_params() -> StandParams {
    let mut p = StandParams::car_default();
    p.sensor.noise_std_nm = 0.0;
    p.sensor.quantum_nm = 0.0;
    p.sensor.delay_steps = 0;
    p
}

/// A ramp setpoint 0 → `final_radps` in `ramp_s`, then held.
pub fn ramp_setpoint(t_s: f64, final_radps: f64, ramp_s: f64) -> (f64, f64) {
    if t_s < 0.0 {
        (0.0, 0.0)
    } else if t_s < ramp_s {
        (final_radps * t_s / ramp_s, final_radps / ramp_s)
    } else {
        (final_radps, 0.0)
    }
}

/// Step the stand one tick with setpoint (speed, accel) at the tick start and return the
/// measurement plus the tracking error at the end of the tick: the extrapolated setpoint
/// `ω* + α*·dt` minus the measured speed.
pub fn tick(
    stand: &mut Stand,
    speed_radps: f64,
    accel_radps2: f64,
    pedal: f64,
    regen: f64,
) -> (StandMeasurement, f64) {
    let cmd = StandCommand {
        shaft_speed_setpoint_radps: speed_radps,
        shaft_accel_setpoint_radps2: accel_radps2,
        pedal,
        regen,
        ..Default::default()
    };
    let m = stand.step(TICK_S, &cmd);
    let error_radps = speed_radps + accel_radps2 * TICK_S - m.shaft_speed_radps;
    (m, error_radps)
}
