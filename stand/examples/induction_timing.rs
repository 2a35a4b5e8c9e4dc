//! Rough cost of one 1 ms plant tick of the induction stand (10 sub-steps, 20 electrical
//! steps each), with the encoder and sensorless. Not a benchmark; no assertions.
//!
//! `cargo run --release -p hilrig-stand --example induction_timing`

use hilrig_stand::induction::MrasParams;
use hilrig_stand::{PowerUnitModel, SpeedFeedback, Stand, StandCommand, StandParams};
use std::time::Instant;

fn time(label: &str, p: StandParams) {
    let mut stand = Stand::new(p, 50.0).unwrap();
    let ticks = 20_000;
    let start = Instant::now();
    let mut sum = 0.0;
    for k in 0..ticks {
        let cmd = StandCommand {
            shaft_speed_setpoint_radps: 50.0 + 0.001 * k as f64,
            shaft_accel_setpoint_radps2: 1.0,
            pedal: 0.6,
            regen: 0.0,
            ..Default::default()
        };
        sum += stand.step(1e-3, &cmd).shaft_torque_nm;
    }
    let per_tick_us = start.elapsed().as_secs_f64() * 1e6 / ticks as f64;
    let steps = stand
        .induction_diagnostics()
        .map_or(0, |d| d.electrical_steps);
    println!(
        "{label}: {per_tick_us:.1} µs per 1 ms tick ({:.0} ns per electrical step), checksum {sum:.3}",
        if steps > 0 {
            per_tick_us * 1e3 * ticks as f64 / steps as f64
        } else {
            0.0
        }
    );
}

fn main() {
    time("envelope (car default)", StandParams::car_default());
    time("induction, encoder", StandParams::thesis_induction());
    let mut p = StandParams::thesis_induction();
    if let PowerUnitModel::Induction(ind) = &mut p.power_unit_model {
        ind.speed_feedback = SpeedFeedback::Mras(MrasParams::default_tuning());
    }
    time("induction, MRAS sensorless", p);
}
