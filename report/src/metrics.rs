//! The figures a test engineer looks for first, computed from a recording alone: how well the
//! vehicle followed the cycle, how much energy each axle's shaft moved, whether the loop kept
//! its period, and every fault the rig reported.
//!
//! They are computed as the plant computes its own (`summary.json`), from what it recorded, so
//! the two agree on a complete recording:
//! - speed error at tick k: the vehicle speed at the start of the tick (the previous tick's
//!   `speed_mps`, or the initial speed for tick 0) minus the cycle's target for that tick
//!   (`target_speed_mps`, sampled at the tick's start), over the ticks that start within the
//!   cycle (its length from the recorded config; without a readable config, every tick);
//! - shaft energy per axle: Σ `shaft_torque_nm` · `shaft_speed_radps` · Δt over the feedback the
//!   plant consumed in a step (one per tick; `consumed_tick` up to the last state's tick — the
//!   answers lockstep collects after the last step are left out), positive (driving) and
//!   negative (braking, regeneration)
//!   summed apart; friction-brake energy Σ `brake_torque_nm` · |`omega_radps`| · Δt over the
//!   axle's commands of running ticks;
//! - the DC circuit's energy balance (rigs with `[energy]`): the books of the last
//!   `/plant/energy` sample ([`crate::energy`]).

use crate::recording::{Recording, Values};
use hilrig_ipc_schema::recording::{fields, topic};

/// J per kWh.
const J_PER_KWH: f64 = 3.6e6;
/// Wire value of the running rig state.
const RUNNING: f64 = 2.0;

/// Wire values of the rig state, as `RigState::to_wire` writes them.
pub fn rig_state_name(value: f64) -> &'static str {
    match value as i64 {
        0 => "idle",
        1 => "armed",
        2 => "running",
        3 => "stopping",
        4 => "stopped",
        _ => "fault",
    }
}

/// Speed tracking against the cycle, km/h.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedError {
    /// Mean of |error|, km/h.
    pub mean_abs_kmh: f64,
    /// Root mean square, km/h.
    pub rms_kmh: f64,
    /// Largest |error|, km/h.
    pub max_abs_kmh: f64,
    /// Time of the largest error (start of that tick), s.
    pub max_at_s: f64,
    /// Ticks counted.
    pub samples: usize,
    /// Over which ticks, for people.
    pub window: String,
}

/// One axle's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct AxleMetrics {
    /// Axle id.
    pub axle: String,
    /// Unit driving it, if any.
    pub unit: Option<String>,
    /// Shaft energy while driving (T·ω > 0), kWh, ≥ 0. `None` without feedback.
    pub driving_kwh: Option<f64>,
    /// Shaft energy while braking (T·ω < 0: regeneration), kWh, ≤ 0.
    pub braking_kwh: Option<f64>,
    /// Energy the friction brake dissipated, kWh, ≥ 0. `None` without commands.
    pub friction_brake_kwh: Option<f64>,
    /// Largest |shaft torque|, N·m.
    pub peak_torque_nm: Option<f64>,
    /// Largest |slip|.
    pub peak_slip: Option<f64>,
    /// Feedback samples the plant consumed.
    pub feedback_samples: usize,
}

/// One entry of `/rig/status`.
#[derive(Clone, Debug, PartialEq)]
pub struct StatusEvent {
    /// Simulated time, s.
    pub time_s: f64,
    /// Plant tick.
    pub tick: f64,
    /// State name (`running`, `fault`, …).
    pub state: String,
    /// Faults so far.
    pub fault_count: f64,
    /// Why, for people.
    pub reason: String,
}

/// Timing of the plant's loop.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoopTiming {
    /// Periods the plant missed (last `/plant/state` value), counted from the clock.
    pub missed_periods: Option<u64>,
    /// Unit answers not there in time (last `/plant/state` value).
    pub late_answers: Option<u64>,
    /// Largest wake lateness (last `/plant/timing`), µs; realtime only.
    pub wake_lateness_max_us: Option<f64>,
    /// Largest compute time, µs.
    pub compute_max_us: Option<f64>,
    /// Largest loop round trip, µs.
    pub round_trip_max_us: Option<f64>,
}

/// Everything the report's table shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// Ticks recorded (`/plant/state` rows).
    pub ticks: usize,
    /// Simulated time of the last state, s.
    pub sim_time_s: f64,
    /// Distance at the end, m.
    pub distance_m: Option<f64>,
    /// Speed at the end, km/h.
    pub final_speed_kmh: Option<f64>,
    /// `None` without a cycle (coasting, pedal profile) or without states.
    pub speed_error: Option<SpeedError>,
    /// Why there is no speed error, when there is none.
    pub speed_error_missing: Option<String>,
    /// Per axle, in config order.
    pub axles: Vec<AxleMetrics>,
    /// Loop timing.
    pub timing: LoopTiming,
    /// Every status entry, in order.
    pub status: Vec<StatusEvent>,
    /// The status entries that are faults.
    pub faults: Vec<StatusEvent>,
    /// The DC circuit's energy balance (`/plant/energy`); `None` for a rig without `[energy]`.
    pub energy: Option<crate::energy::EnergyMetrics>,
}

/// What the recorded config says about the cycle.
struct CycleInfo {
    /// Cycle length, s; `None`: no cycle.
    length_s: Option<f64>,
    initial_speed_mps: f64,
    label: String,
}

fn cycle_info(rec: &Recording) -> Result<CycleInfo, String> {
    let text = rec
        .info
        .config_text
        .as_deref()
        .ok_or("the recording holds no config text")?;
    let rig = hilrig_config::parse(text, "recorded config", None).map_err(|e| {
        format!(
            "the recorded config does not load here: {}",
            e.0.first().map(|e| e.to_string()).unwrap_or_default()
        )
    })?;
    Ok(match &rig.driver.cycle {
        hilrig_config::CycleSpec::Table { label, cycle } => CycleInfo {
            length_s: Some(cycle.duration_s()),
            initial_speed_mps: rig.driver.initial_speed_mps,
            label: label.clone(),
        },
        hilrig_config::CycleSpec::Coast => CycleInfo {
            length_s: None,
            initial_speed_mps: rig.driver.initial_speed_mps,
            label: String::new(),
        },
    })
}

fn last_finite(v: &[f64]) -> Option<f64> {
    v.iter().rev().copied().find(|x| x.is_finite())
}

fn max_abs(v: &[f64]) -> Option<f64> {
    v.iter()
        .filter(|x| x.is_finite())
        .map(|x| x.abs())
        .fold(None, |m, x| Some(m.map_or(x, |m: f64| m.max(x))))
}

fn speed_error(rec: &Recording) -> Result<SpeedError, String> {
    let f = fields::PLANT_STATE;
    let state = rec
        .table(topic::PLANT_STATE)
        .filter(|t| !t.is_empty())
        .ok_or_else(|| format!("no {} samples", topic::PLANT_STATE))?;
    let need = |name: &str| {
        state
            .numbers(name)
            .ok_or_else(|| format!("{} has no {name}", topic::PLANT_STATE))
    };
    let (speed, target, ticks) = (
        need(f.speed_mps.name)?,
        need(f.target_speed_mps.name)?,
        need(f.tick.name)?,
    );
    let end_times = match state.numbers(f.time_s.name) {
        Some(t) => t.to_vec(),
        None => state.times_s(),
    };
    let period = rec.period_s().unwrap_or(0.0);
    let (length_s, initial, window) = match cycle_info(rec) {
        Ok(c) => match c.length_s {
            Some(len) => (
                len,
                Some(c.initial_speed_mps),
                format!("ticks starting within the cycle ({}, {len} s)", c.label),
            ),
            None => return Err("the run follows no cycle (coasting or pedal profile)".into()),
        },
        Err(why) => (f64::INFINITY, None, format!("every tick ({why})")),
    };
    let (mut sum_abs, mut sum_sq, mut max, mut max_at, mut n) = (0.0, 0.0, 0.0f64, 0.0, 0usize);
    for k in 0..state.len() {
        // speed and time at the start of tick k
        let (start_speed, start_time) = if ticks[k] == 0.0 {
            let v0 = initial.unwrap_or_else(|| {
                // Without the config: back from the first state by one step.
                let a = state.numbers(f.accel_mps2.name).map_or(0.0, |a| a[0]);
                speed[0] - if a.is_finite() { a * period } else { 0.0 }
            });
            (v0, 0.0)
        } else if k > 0 && ticks[k - 1] == ticks[k] - 1.0 {
            (speed[k - 1], end_times[k - 1])
        } else {
            continue; // the previous tick was not recorded
        };
        if start_time > length_s {
            continue;
        }
        let e = (start_speed - target[k]) * 3.6;
        if !e.is_finite() {
            continue;
        }
        sum_abs += e.abs();
        sum_sq += e * e;
        if e.abs() > max {
            max = e.abs();
            max_at = start_time;
        }
        n += 1;
    }
    if n == 0 {
        return Err("no tick with a speed and a target".into());
    }
    Ok(SpeedError {
        mean_abs_kmh: sum_abs / n as f64,
        rms_kmh: (sum_sq / n as f64).sqrt(),
        max_abs_kmh: max,
        max_at_s: max_at,
        samples: n,
        window,
    })
}

fn axle_metrics(rec: &Recording, period_s: Option<f64>) -> Vec<AxleMetrics> {
    let (fb_f, cmd_f) = (fields::AXLE_FEEDBACK, fields::AXLE_COMMAND);
    let mut out = Vec::new();
    for axle in &rec.info.axles {
        let mut m = AxleMetrics {
            axle: axle.id.clone(),
            unit: axle.unit.clone(),
            driving_kwh: None,
            braking_kwh: None,
            friction_brake_kwh: None,
            peak_torque_nm: None,
            peak_slip: None,
            feedback_samples: 0,
        };
        if let Some(fb) = rec.table(&topic::axle_feedback(&axle.id)) {
            m.feedback_samples = fb.len();
            if let (Some(torque), Some(speed), Some(dt)) = (
                fb.numbers(fb_f.shaft_torque_nm.name),
                fb.numbers(fb_f.shaft_speed_radps.name),
                period_s,
            ) {
                // Lockstep collects the answers to the last tick after the last step: no step
                // used them, so they carry no energy.
                let last_tick = rec
                    .table(topic::PLANT_STATE)
                    .and_then(|t| t.numbers(fields::PLANT_STATE.tick.name))
                    .and_then(|t| t.iter().copied().filter(|x| x.is_finite()).reduce(f64::max));
                let consumed = fb.numbers(fb_f.consumed_tick.name);
                let used = |i: usize| match (last_tick, consumed) {
                    (Some(last), Some(c)) => c[i].is_nan() || c[i] <= last,
                    _ => true,
                };
                let (mut pos, mut neg) = (0.0, 0.0);
                for (i, (t, w)) in torque.iter().zip(speed).enumerate() {
                    if !used(i) {
                        continue;
                    }
                    let p = t * w;
                    if !p.is_finite() {
                        continue;
                    }
                    if p >= 0.0 {
                        pos += p * dt;
                    } else {
                        neg += p * dt;
                    }
                }
                m.driving_kwh = Some(pos / J_PER_KWH);
                m.braking_kwh = Some(neg / J_PER_KWH);
                m.peak_torque_nm = max_abs(torque);
            }
        }
        if let Some(cmd) = rec.table(&topic::axle_command(&axle.id)) {
            // Only the ticks the plant stepped (the terminal command repeats the last).
            let running = |i: usize| {
                cmd.numbers(cmd_f.rig_state.name)
                    .is_none_or(|s| s[i] == RUNNING || !s[i].is_finite())
            };
            if let (Some(brake), Some(omega), Some(dt)) = (
                cmd.numbers(cmd_f.brake_torque_nm.name),
                cmd.numbers(cmd_f.omega_radps.name),
                period_s,
            ) {
                let e: f64 = (0..brake.len().min(omega.len()))
                    .filter(|&i| running(i))
                    .map(|i| brake[i].abs() * omega[i].abs() * dt)
                    .filter(|e| e.is_finite())
                    .sum();
                m.friction_brake_kwh = Some(e / J_PER_KWH);
            }
            m.peak_slip = cmd.numbers(cmd_f.slip.name).and_then(|slip| {
                let running: Vec<f64> = (0..slip.len())
                    .filter(|&i| running(i))
                    .map(|i| slip[i])
                    .collect();
                max_abs(&running)
            });
        }
        out.push(m);
    }
    out
}

fn status_events(rec: &Recording) -> Vec<StatusEvent> {
    let Some(t) = rec.table(topic::RIG_STATUS) else {
        return Vec::new();
    };
    let f = fields::RIG_STATUS;
    let num = |name: &str, i: usize| t.numbers(name).map_or(f64::NAN, |v| v[i]);
    let reasons = match t.column(f.reason.name).map(|c| &c.values) {
        Some(Values::Text(v)) => Some(v),
        _ => None,
    };
    (0..t.len())
        .map(|i| StatusEvent {
            time_s: t
                .numbers(f.time_s.name)
                .map_or(t.log_time_ns[i] as f64 * 1e-9, |v| v[i]),
            tick: num(f.tick.name, i),
            state: rig_state_name(num(f.state.name, i)).to_string(),
            fault_count: num(f.fault_count.name, i),
            reason: reasons.map(|r| r[i].clone()).unwrap_or_default(),
        })
        .collect()
}

/// Computes the metrics of `rec`.
pub fn compute(rec: &Recording) -> Metrics {
    let (state_f, timing_f) = (fields::PLANT_STATE, fields::PLANT_TIMING);
    let state = rec.table(topic::PLANT_STATE);
    let state_last = |name: &str| state.and_then(|t| t.numbers(name)).and_then(last_finite);
    let timing = rec.table(topic::PLANT_TIMING).filter(|t| !t.is_empty());
    let timing_last_us = |name: &str| {
        timing
            .and_then(|t| t.numbers(name))
            .and_then(last_finite)
            .map(|ns| ns * 1e-3)
    };
    let (speed_error, speed_error_missing) = match speed_error(rec) {
        Ok(e) => (Some(e), None),
        Err(why) => (None, Some(why)),
    };
    let status = status_events(rec);
    let faults = status
        .iter()
        .filter(|s| s.state == "fault")
        .cloned()
        .collect();
    let missed = state_last(state_f.deadline_misses.name).or_else(|| {
        timing
            .and_then(|t| t.numbers(timing_f.deadline_misses.name))
            .and_then(last_finite)
    });
    Metrics {
        ticks: state.map_or(0, |t| t.len()),
        sim_time_s: state
            .and_then(|t| t.log_time_ns.last())
            .map_or(0.0, |&ns| ns as f64 * 1e-9),
        distance_m: state_last(state_f.distance_m.name),
        final_speed_kmh: state_last(state_f.speed_mps.name).map(|v| v * 3.6),
        speed_error,
        speed_error_missing,
        axles: axle_metrics(rec, rec.period_s()),
        timing: LoopTiming {
            missed_periods: missed.map(|v| v as u64),
            late_answers: state_last(state_f.late_feedback.name).map(|v| v as u64),
            wake_lateness_max_us: timing_last_us(timing_f.wake_lateness_max_ns.name),
            compute_max_us: timing_last_us(timing_f.compute_max_ns.name),
            round_trip_max_us: timing_last_us(timing_f.round_trip_max_ns.name),
        },
        status,
        faults,
        energy: crate::energy::compute(rec),
    }
}
