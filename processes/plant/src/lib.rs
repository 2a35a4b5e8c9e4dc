//! The plant process: the hard-timed loop that steps the virtual vehicle against the units.
//!
//! One tick k (ARCHITECTURE.md, "One tick"):
//! 1. pace: lockstep waits until every unit has answered tick k−1; realtime sleeps until
//!    `t0 + k·Δ` and never waits for anyone (missed periods are counted from the clock);
//! 2. read each unit's newest feedback and check its tick echo (late answers are counted and
//!    the last valid torque is reused, until the staleness budget says fault);
//! 3. driver → pedals; vehicle step by Δ with the measured shaft torques;
//! 4. write each axle's command (setpoint, its derivative, pedal, wheel state) into its setpoint
//!    blackboard; notify the tick event the units wake on; queue the commands, the answers the
//!    step consumed and the vehicle state for the fan-out thread, which publishes them to
//!    loggers.
//!
//! Everything the loop touches is created before the first tick: ports, the vehicle, the
//! driver, the cycle cursor, fixed arrays of per-unit bookkeeping. The loop itself does no
//! allocation, no locking and no I/O besides iceoryx2's shared memory (blackboards: in-place,
//! no loans) and the tick event's socket.

mod fanout;
mod ports;
mod report;
mod timing;

pub use report::{PlantReport, SpeedError, UnitEnergy};
pub use timing::{OverrunPolicy, TimingOptions, TimingReport};

use anyhow::{Context, Result, bail};
use hilrig_config::{CycleSpec, Mode, Rig};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, MAX_AXLES, MAX_UNITS, PlantState, PlantTiming, RigState, dyno_mode,
    unit_status,
};
use hilrig_model::{AxleCoupling, AxleInput, CycleSample, Driver, Pedals, Vehicle};
use hilrig_runtime::realtime::{self, RealtimeRequest};
use hilrig_runtime::{alloc, clock, shutdown};
use ports::Ports;
use timing::{LoopTiming, Notice, Reporter};

/// How the plant is started (from the CLI).
#[derive(Clone, Debug)]
pub struct PlantOptions {
    /// Overrides the config's `[rig] mode`.
    pub mode: Option<Mode>,
    /// Wait for a logger to attach before ticking, and (lockstep) never run more than
    /// [`LOGGER_WINDOW_TICKS`] ahead of it, so its recording holds every tick.
    pub wait_logger: bool,
    /// How long to wait for every unit's hello (and the logger), s.
    pub hello_timeout_s: f64,
    /// Overrun policy and deadline spin.
    pub timing: TimingOptions,
    /// CPU pinning, SCHED_FIFO, mlockall for the loop thread.
    pub realtime: RealtimeRequest,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            mode: None,
            wait_logger: false,
            hello_timeout_s: 30.0,
            timing: TimingOptions::default(),
            realtime: RealtimeRequest::default(),
        }
    }
}

/// In lockstep with `wait_logger`, the plant stays at most this many ticks ahead of the logger
/// (well inside the logger's subscriber buffer, so nothing can overflow).
pub const LOGGER_WINDOW_TICKS: u64 = 512;

/// Per-unit bookkeeping of the loop (fixed size, no allocation).
#[derive(Clone, Copy, Debug, Default)]
struct UnitTrack {
    /// Last feedback accepted.
    last: AxleFeedback,
    /// Has any feedback been accepted yet?
    seen: bool,
    /// Consecutive ticks without a fresh answer.
    stale_ticks: u64,
    /// Ticks on which this unit's answer was late.
    late: u64,
    /// Shaft energy, motoring (≥ 0) and generating (≤ 0), J.
    energy_pos_j: f64,
    energy_neg_j: f64,
}

/// Speed-error accumulators against the cycle (km/h).
#[derive(Clone, Copy, Debug, Default)]
struct ErrorAcc {
    count: u64,
    sum_abs: f64,
    sum_sq: f64,
    max_abs: f64,
}

impl ErrorAcc {
    fn add(&mut self, error_kmh: f64) {
        self.count += 1;
        self.sum_abs += error_kmh.abs();
        self.sum_sq += error_kmh * error_kmh;
        self.max_abs = self.max_abs.max(error_kmh.abs());
    }
}

/// Runs the plant of `rig` until the run ends, a fault, or a signal. Returns the report that
/// `hilrig run` merges into `summary.json`.
pub fn run(rig: &Rig, options: &PlantOptions) -> Result<PlantReport> {
    let mode = options.mode.unwrap_or(rig.mode);
    let wall_start = std::time::Instant::now();
    let node = hilrig_runtime::node::create("plant")?;
    let mut ports = Ports::open(&node, rig, mode)?;
    shutdown::install();

    let mut report = PlantReport::new(rig, mode);
    ports.set_status(
        RigState::Idle,
        0,
        0.0,
        "plant started; waiting for every unit's hello",
    );

    // Handshake: every configured unit with the same schema and config (and the logger, when
    // asked); a refusal ends the run as a fault before anything moves.
    let handshake = ports
        .await_hellos(&node, rig, options.hello_timeout_s)
        .and_then(|()| {
            if options.wait_logger {
                ports.await_logger(options.hello_timeout_s)
            } else {
                Ok(())
            }
        });
    if let Err(refusal) = handshake {
        report.fault(0.0, &refusal);
        ports.set_status(RigState::Fault, 0, 0.0, &refusal);
        ports.publish_terminal(rig, RigState::Fault, 0, 0.0);
        ports.finish();
        report.wall_time_s = wall_start.elapsed().as_secs_f64();
        return Ok(report);
    }
    ports.set_status(
        RigState::Armed,
        0,
        0.0,
        "every unit said hello with schema and config matching",
    );

    let mut vehicle = Vehicle::new(rig.vehicle.clone(), rig.driver.initial_speed_mps)
        .context("cannot build the vehicle model")?;
    // Speed-mode dynos (the default) drive their wheel with the measured torque; torque-mode
    // dynos impose the measured speed on it and get the road's load torque back.
    let mut dyno_modes = [dyno_mode::SPEED; MAX_AXLES];
    for unit in &rig.units {
        let coupling = unit.coupling();
        vehicle.set_coupling(unit.axle, coupling).with_context(|| {
            format!(
                "{}: unit '{}': cannot run its dyno in torque mode",
                rig.source.label, unit.id
            )
        })?;
        if coupling != AxleCoupling::ShaftTorque {
            dyno_modes[unit.axle] = dyno_mode::TORQUE;
            eprintln!(
                "plant[{}]: unit '{}' runs its dyno in torque mode, the comparison method: it \
                 tracks the road load worse than speed mode and, at 1 kHz, the wheel–tyre mode \
                 of a car is undamped above a few m/s (bounded by the dyno's torque limit)",
                rig.name, unit.id
            );
        }
    }
    let mut driver = Driver::new(rig.driver.params.clone());
    let (mut cycle, cycle_len_s) = match &rig.driver.cycle {
        CycleSpec::Table { cycle, .. } => (Some(cycle.clone()), cycle.duration_s()),
        CycleSpec::Coast => (None, 0.0),
    };
    // Open-loop pedals replace the driver when the config gives them (then there is no cycle).
    let mut pedal_profile = rig.driver.pedal_profile.as_ref().map(|p| p.profile.clone());
    let period_s = rig.period_s();
    let axle_count = rig.axles.len();
    let unit_count = rig.units.len();
    if axle_count > MAX_AXLES || unit_count > MAX_UNITS {
        bail!("the rig has more axles or units than the schema carries");
    }
    let mut tracks = [UnitTrack::default(); MAX_UNITS];
    // No measured speed yet: a torque-mode wheel holds its initial speed until the first answer.
    let mut inputs = [AxleInput {
        shaft_speed_radps: f64::NAN,
        ..AxleInput::default()
    }; MAX_AXLES];
    let mut errors = ErrorAcc::default();
    let stale_budget = rig.stale_feedback_ticks;
    let lockstep_timeout_ns = (rig.lockstep_timeout_s * 1e9) as u64;
    let mut late_total: u64 = 0;
    let mut logger_tick: u64 = u64::MAX;
    let mut end_state = RigState::Stopped;
    let end_reason: String;

    let grant = realtime::apply(&options.realtime);
    eprintln!("plant[{}]: {}", rig.name, grant.line());
    let reporter = Reporter::start(&rig.name);
    let mut timing = LoopTiming::new(options.timing, rig.rate_hz);
    let timing_every_ticks = ((rig.rate_hz / 10.0).round() as u64).max(1);
    ports.set_status(RigState::Running, 0, 0.0, "running");
    let mut tick: u64 = 0;
    ports.prime();
    let allocations_at_start = alloc::allocations();
    let loans_at_start = ports.loans;
    let ipc_allocations_at_start = ports.ipc_allocations;
    let mut allocations_at_tick_end = allocations_at_start;
    let mut loans_at_tick_end = loans_at_start;
    let mut ipc_allocations_at_tick_end = ipc_allocations_at_start;
    timing.start();

    // The loop. Tick 0 uses zero torque: no unit has answered yet (one sample of transport
    // delay, as on any sampled rig).
    loop {
        // 1. pace
        match mode {
            Mode::Realtime => match timing.wait_deadline() {
                Ok(0) => {}
                Ok(missed) => reporter.notice(Notice::Missed {
                    tick,
                    missed,
                    total: timing.deadline_misses,
                }),
                Err(why) => {
                    end_state = RigState::Fault;
                    end_reason = format!("{why}: {} periods missed", timing.deadline_misses);
                    break;
                }
            },
            Mode::Lockstep => {
                if tick > 0 {
                    let wait_logger = options.wait_logger;
                    let result = ports.await_answers(
                        rig,
                        tick - 1,
                        lockstep_timeout_ns,
                        wait_logger.then_some((&mut logger_tick, tick, LOGGER_WINDOW_TICKS)),
                    );
                    if let Err(which) = result {
                        end_state = RigState::Fault;
                        end_reason = which;
                        break;
                    }
                    timing.round_trip_until(clock::now_ns());
                }
                timing.tick_started();
            }
        }
        if let Some(signal) = shutdown::requested() {
            end_state = RigState::Stopped;
            end_reason = format!("stopped by signal {signal}");
            report.aborted = true;
            break;
        }

        // 2. feedback
        let mut fault: Option<usize> = None;
        let mut unit_ended: Option<(usize, u32)> = None;
        let mut answered_ns: u64 = 0;
        let mut all_answered = tick > 0;
        for (ui, unit) in rig.units.iter().enumerate() {
            let track = &mut tracks[ui];
            let fresh = ports.read_feedback(ui, &mut track.last);
            let expected = tick.wrapping_sub(1);
            if fresh && track.last.status & unit_status::ENDED != 0 && unit_ended.is_none() {
                unit_ended = Some((ui, track.last.status));
            }
            let on_time = tick > 0 && fresh && track.last.tick_echo == expected;
            if tick > 0 {
                if on_time {
                    track.seen = true;
                    track.stale_ticks = 0;
                    answered_ns = answered_ns.max(track.last.answered_ns);
                } else {
                    all_answered = false;
                    track.late += 1;
                    late_total += 1;
                    track.stale_ticks += 1;
                    if track.stale_ticks > stale_budget {
                        fault = Some(ui);
                    }
                }
            }
            let torque_nm = if track.seen && track.last.shaft_torque_nm.is_finite() {
                track.last.shaft_torque_nm
            } else {
                0.0
            };
            if track.seen {
                ports.record_feedback(ui, &track.last, tick);
            }
            inputs[unit.axle].shaft_torque_nm = torque_nm;
            // Torque mode: a late answer's speed is old; NaN makes the wheel hold its speed.
            inputs[unit.axle].shaft_speed_radps = if on_time {
                track.last.shaft_speed_radps
            } else {
                f64::NAN
            };
            inputs[unit.axle].shaft_accel_radps2 =
                if track.seen && track.last.shaft_accel_radps2.is_finite() {
                    track.last.shaft_accel_radps2
                } else {
                    0.0
                };
            if track.seen {
                let power_w = track.last.shaft_torque_nm * track.last.shaft_speed_radps;
                if power_w.is_finite() {
                    if power_w >= 0.0 {
                        track.energy_pos_j += power_w * period_s;
                    } else {
                        track.energy_neg_j += power_w * period_s;
                    }
                }
            }
        }
        if mode == Mode::Realtime && all_answered && unit_count > 0 {
            timing.round_trip_until(answered_ns);
        }
        if let Some((ui, status)) = unit_ended {
            end_state = RigState::Fault;
            let mut what = Vec::new();
            for (bit, name) in [
                (unit_status::FAULT, "fault"),
                (unit_status::WATCHDOG, "watchdog"),
                (unit_status::SAFE_STATE, "safe state"),
            ] {
                if status & bit != 0 {
                    what.push(name);
                }
            }
            end_reason = format!(
                "unit '{}' left the rig ({}): see its log",
                rig.units[ui].id,
                what.join(", ")
            );
            break;
        }
        if let Some(ui) = fault {
            end_state = RigState::Fault;
            end_reason = format!(
                "unit '{}' did not answer for {} ticks (staleness budget {} ticks)",
                rig.units[ui].id, tracks[ui].stale_ticks, stale_budget
            );
            break;
        }

        // 3. driver and vehicle
        let time_s = vehicle.state().time_s;
        let (target, cycle_grade) = match cycle.as_mut() {
            Some(c) => {
                let s = c.sample(time_s);
                (Some(s), s.grade)
            }
            None => (None, 0.0),
        };
        let speed_mps = vehicle.state().speed_mps;
        let pedals = match (target, pedal_profile.as_mut()) {
            (Some(t), _) => driver.update(period_s, t, speed_mps),
            (None, Some(profile)) => profile.sample(time_s),
            (None, None) => Pedals::default(),
        };
        let grade = rig
            .route
            .grade_at(vehicle.state().distance_m)
            .unwrap_or(cycle_grade);
        if let Some(t) = target
            && time_s <= cycle_len_s
        {
            errors.add((speed_mps - t.speed_mps) * 3.6);
        }
        let friction_brake = pedals.brake * (1.0 - rig.driver.regen_share);
        for input in inputs.iter_mut().take(axle_count) {
            input.brake = friction_brake;
        }
        vehicle.step_on_route(period_s, &rig.route, cycle_grade, &inputs[..axle_count]);

        // 4. publish
        let state = vehicle.state();
        let regen = pedals.brake * rig.driver.regen_share;
        for (ai, axle) in state.axles.iter().take(axle_count).enumerate() {
            let command = AxleCommand {
                tick,
                time_s: state.time_s,
                rig_state: RigState::Running.to_wire(),
                axle_index: ai as u32,
                shaft_speed_setpoint_radps: axle.shaft_speed_radps,
                shaft_accel_setpoint_radps2: axle.shaft_accel_radps2,
                pedal: pedals.accel,
                regen,
                brake: friction_brake,
                omega_radps: axle.omega_radps,
                slip: axle.slip,
                fx_n: axle.fx_n,
                fz_n: axle.fz_n,
                brake_torque_nm: axle.brake_torque_nm,
                shaft_torque_used_nm: inputs[ai].shaft_torque_nm,
                dyno_torque_setpoint_nm: axle.dyno_torque_setpoint_nm,
                dyno_mode: dyno_modes[ai],
                reserved: 0,
            };
            ports.send_command(ai, &command);
        }
        ports.send_state(&PlantState {
            tick,
            time_s: state.time_s,
            rig_state: RigState::Running.to_wire(),
            axle_count: axle_count as u32,
            speed_mps: state.speed_mps,
            distance_m: state.distance_m,
            accel_mps2: state.accel_mps2,
            grade,
            pedal: pedals.accel,
            brake: pedals.brake,
            target_speed_mps: target.map_or(0.0, |t: CycleSample| t.speed_mps),
            deadline_misses: timing.deadline_misses,
            late_feedback: late_total,
        });
        ports.notify_tick();
        timing.commands_sent();
        // Live timing is wall-clock evidence: realtime only, so lockstep recordings stay
        // bit-for-bit repeatable.
        if mode == Mode::Realtime && tick.is_multiple_of(timing_every_ticks) {
            let (wake_max, compute_max, rtt_max) = timing.maxima_ns();
            let mut late = [0u64; MAX_AXLES];
            for (ui, t) in tracks.iter().enumerate().take(unit_count) {
                late[ui] = t.late;
            }
            ports.send_timing(&PlantTiming {
                tick,
                time_s: state.time_s,
                deadline_misses: timing.deadline_misses,
                late_feedback: late,
                wake_lateness_max_ns: wake_max,
                compute_max_ns: compute_max,
                round_trip_max_ns: rtt_max,
            });
        }
        tick += 1;
        allocations_at_tick_end = alloc::allocations();
        loans_at_tick_end = ports.loans;
        ipc_allocations_at_tick_end = ports.ipc_allocations;

        // end of run
        let t = state.time_s;
        let slow = state.speed_mps.abs() < rig.run.stop_below_mps;
        // An open-loop pedal profile ends only with the run's duration.
        let cycle_over = pedal_profile.is_none() && (cycle.is_none() || t >= cycle_len_s);
        if cycle_over && slow && tick > 1 {
            end_reason = if cycle.is_none() {
                format!("coasted below {:.2} km/h", rig.run.stop_below_mps * 3.6)
            } else {
                "cycle completed and vehicle stopped".to_string()
            };
            break;
        }
        if t >= rig.run.duration_s - 0.5 * period_s {
            end_reason = format!("run duration of {} s reached", rig.run.duration_s);
            break;
        }
    }

    // Wind down. Lockstep first collects the answers to the last tick, so every run records
    // the same samples; then every unit is told the terminal state.
    if mode == Mode::Lockstep && end_state != RigState::Fault && !report.aborted && tick > 0 {
        let wait_logger = options.wait_logger;
        let _ = ports.await_answers(
            rig,
            tick - 1,
            lockstep_timeout_ns,
            wait_logger.then_some((&mut logger_tick, tick, 1)),
        );
        // Record those answers as the next tick would have consumed them, so every lockstep
        // recording ends with the answer to its last command.
        for (ui, track) in tracks.iter_mut().enumerate().take(unit_count) {
            if ports.read_feedback(ui, &mut track.last) {
                ports.record_feedback(ui, &track.last, tick);
            }
        }
    }
    let final_time_s = vehicle.state().time_s;
    if end_state == RigState::Fault {
        report.fault(final_time_s, &end_reason);
    }
    ports.set_status(end_state, tick, final_time_s, &end_reason);
    ports.publish_terminal(rig, end_state, tick, final_time_s);

    report.ticks = tick;
    report.sim_time_s = final_time_s;
    report.wall_time_s = wall_start.elapsed().as_secs_f64();
    report.end_reason = end_reason;
    report.deadline_misses = timing.deadline_misses;
    report.timing = timing.report(
        grant.line(),
        allocations_at_tick_end - allocations_at_start,
        loans_at_tick_end - loans_at_start,
        ipc_allocations_at_tick_end - ipc_allocations_at_start,
        ports.fanout_dropped(),
    );
    drop(reporter);
    report.late_feedback = late_total;
    report.final_speed_kmh = vehicle.state().speed_mps * 3.6;
    report.distance_m = vehicle.state().distance_m;
    report.speed_error_kmh = SpeedError {
        mean_abs: if errors.count > 0 {
            errors.sum_abs / errors.count as f64
        } else {
            0.0
        },
        rms: if errors.count > 0 {
            (errors.sum_sq / errors.count as f64).sqrt()
        } else {
            0.0
        },
        max_abs: errors.max_abs,
    };
    report.units = rig
        .units
        .iter()
        .enumerate()
        .map(|(ui, u)| UnitEnergy {
            id: u.id.clone(),
            axle: rig.axles[u.axle].id.clone(),
            energy_kwh_positive: tracks[ui].energy_pos_j / 3.6e6,
            energy_kwh_negative: tracks[ui].energy_neg_j / 3.6e6,
            late_feedback: tracks[ui].late,
        })
        .collect();
    // Publishes what is still queued for loggers and keeps every port a moment, so units and
    // loggers read the terminal command and state before they disappear.
    ports.finish();
    Ok(report)
}
