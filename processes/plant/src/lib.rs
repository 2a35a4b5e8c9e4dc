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

pub mod control;
pub mod core;
mod fanout;
mod ports;
mod report;
mod state_machine;
mod supervise;
mod timing;
pub mod virtual_units;

pub use control::{ControlAnswer, ControlCommand, ControlError, request};
pub use timing::{OverrunPolicy, TimingOptions};

use crate::core::{PlantCore, apply_answer, unit_electrical_power_w};
use crate::virtual_units::VirtualUnits;
use ::core::fmt::Write;
use anyhow::{Result, bail};
use hilrig_config::{InvalidFeedback, Mode, Reaction, Rig};
use hilrig_ipc_schema::{
    AxleFeedback, MAX_AXLES, MAX_UNITS, PlantTiming, RigState, control_command, dyno_mode,
    event_kind, reaction, unit_status,
};
use hilrig_model::AxleInput;
use hilrig_results::{LimitReport, PlantReport, ReactionRecord, Rejected, SpeedError, UnitEnergy};
use hilrig_runtime::handoff::{NoPolling, YieldPoll};
use hilrig_runtime::realtime::{self, RealtimeRequest};
use hilrig_runtime::{alloc, clock, shutdown};
use ports::{AwaitTimeout, Handoff, Ports};
use report::{energy_report, new_report};
use state_machine::{Cause, Publish, Record, StateMachine};
use supervise::{CountRejection, LimitOutcome, LimitWatch, Reason, channel_value, check_answer};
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
    /// Hold the rig `armed` until a start request (`hilrig start`); a unit that dies meanwhile
    /// may be restarted and rejoins.
    pub hold: bool,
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
            hold: false,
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
    /// The unit is out of the rig (lost, left, or its answers refused): the plant neither waits
    /// for it nor integrates anything from it.
    lost: bool,
    /// Consecutive ticks without a fresh answer.
    stale_ticks: u64,
    /// Ticks on which this unit's answer was late.
    late: u64,
    /// Answers refused by the plausibility checks, per kind.
    rejected: Rejected,
    /// Shaft energy, motoring (≥ 0) and generating (≤ 0), J.
    energy_pos_j: f64,
    energy_neg_j: f64,
}

/// Runs the plant of `rig` until the run ends, a fault, or a signal. Returns the report that
/// `hilrig run` merges into `summary.json`.
pub fn run(rig: &Rig, options: &PlantOptions) -> Result<PlantReport> {
    let mode = options.mode.unwrap_or(rig.mode);
    let wall_start = std::time::Instant::now();
    let node = hilrig_runtime::node::create("plant")?;
    let mut ports = Ports::open(&node, rig, mode)?;
    shutdown::install();

    let mut report = new_report(rig, mode);
    let mut sm = StateMachine::new(rig);
    apply(
        &mut ports,
        sm.enter(
            RigState::Idle,
            0,
            0.0,
            "plant started; waiting for every unit's hello",
        ),
        0,
        0.0,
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
        apply(
            &mut ports,
            sm.enter(RigState::Fault, 0, 0.0, &refusal),
            0,
            0.0,
        );
        ports.publish_terminal(rig, RigState::Fault, 0, 0.0);
        ports.finish();
        report.end_reason = refusal.clone();
        report.first_fault = Some(ReactionRecord {
            reaction: "torque_off".to_string(),
            tick: 0,
            time_s: 0.0,
            reason: refusal,
        });
        report.transitions = sm.transitions.iter().map(Record::transition).collect();
        report.wall_time_s = wall_start.elapsed().as_secs_f64();
        return Ok(report);
    }
    apply(
        &mut ports,
        sm.enter(
            RigState::Armed,
            0,
            0.0,
            "every unit said hello with schema and config matching",
        ),
        0,
        0.0,
    );

    if options.hold
        && let Err((state, reason)) = hold_armed(&node, &mut ports, &mut sm, rig, options)
    {
        if state == RigState::Fault {
            report.fault(0.0, &reason);
        } else {
            report.aborted = true;
            report.finish();
        }
        apply(&mut ports, sm.enter(state, 0, 0.0, &reason), 0, 0.0);
        ports.publish_terminal(rig, state, 0, 0.0);
        ports.finish();
        report.end_reason = reason;
        report.transitions = sm.transitions.iter().map(Record::transition).collect();
        report.wall_time_s = wall_start.elapsed().as_secs_f64();
        return Ok(report);
    }

    let mut core = PlantCore::new(rig)?;
    let mut virtuals = VirtualUnits::new(rig, core.state())?;
    for unit in &rig.units {
        if core.dyno_mode(unit.axle) == dyno_mode::TORQUE {
            eprintln!(
                "plant[{}]: unit '{}' runs its dyno in torque mode, the comparison method: it \
                 tracks the road load worse than speed mode and, at 1 kHz, the wheel–tyre mode \
                 of a car is undamped above a few m/s (bounded by the dyno's torque limit)",
                rig.name, unit.id
            );
        }
    }
    let period_s = rig.period_s();
    let axle_count = rig.axles.len();
    let unit_count = rig.units.len();
    if axle_count > MAX_AXLES || unit_count > MAX_UNITS {
        bail!("the rig has more axles or units than the schema carries");
    }
    let mut tracks = [UnitTrack::default(); MAX_UNITS];
    let mut limits: Vec<LimitWatch> = rig
        .limits
        .iter()
        .map(|l| LimitWatch::new(l, period_s))
        .collect();
    // No measured speed yet: a torque-mode wheel holds its initial speed until the first answer.
    let mut inputs = [AxleInput {
        shaft_speed_radps: f64::NAN,
        ..AxleInput::default()
    }; MAX_AXLES];
    // Each unit's electrical power from the answer the step uses, W (the DC circuit's books).
    let mut unit_power_w = [0.0_f64; MAX_UNITS];
    // Units whose answers travel through shared memory (the loop round trip is theirs).
    let process_units = rig.units.iter().filter(|u| !u.is_virtual()).count();
    let lockstep_timeout_ns = (rig.lockstep_timeout_s * 1e9) as u64;
    let mut late_total: u64 = 0;
    let mut logger_tick: u64 = u64::MAX;

    let grant = realtime::apply(&options.realtime);
    eprintln!("plant[{}]: {}", rig.name, grant.line());
    let handoff = match mode {
        Mode::Lockstep => YieldPoll::for_this_thread(rig.timing.lockstep_yield_us),
        Mode::Realtime => YieldPoll::never(NoPolling::Realtime),
    };
    if mode == Mode::Lockstep {
        eprintln!("plant[{}]: {}", rig.name, handoff.describe());
    }
    let (mut waits_awake, mut waits_slept) = (0u64, 0u64);
    let reporter = Reporter::start(&rig.name);
    let mut timing = LoopTiming::new(options.timing, rig.rate_hz);
    let timing_every_ticks = ((rig.rate_hz / 10.0).round() as u64).max(1);
    apply(
        &mut ports,
        sm.enter(RigState::Running, 0, 0.0, "running"),
        0,
        0.0,
    );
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
    // delay, as on any sampled rig). Nothing in it allocates: reasons are fixed strings.
    loop {
        let now_s = core.state().time_s;
        let now_speed = core.state().speed_mps;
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
                    let mut reason = Reason::empty();
                    let _ = write!(reason, "{why}: {} periods missed", timing.deadline_misses);
                    let (event, _) = sm.react(
                        Cause::new(event_kind::OVERRUN),
                        Reaction::TorqueOff,
                        reason,
                        tick,
                        now_s,
                        now_speed,
                    );
                    ports.send_event(event);
                }
            },
            Mode::Lockstep => {
                if tick > 0 {
                    let wait_logger = options.wait_logger;
                    let result = ports.await_answers(
                        &live_units(&tracks, &virtuals, unit_count)[..unit_count],
                        lockstep_timeout_ns,
                        &handoff,
                        wait_logger.then_some((&mut logger_tick, tick, LOGGER_WINDOW_TICKS)),
                    );
                    match result {
                        Ok(Handoff::Awake) => waits_awake += 1,
                        Ok(Handoff::Slept) => waits_slept += 1,
                        Err(AwaitTimeout::Units(missing)) => {
                            for (ui, unit) in rig.units.iter().enumerate() {
                                if missing & (1 << ui) != 0 && !tracks[ui].lost {
                                    tracks[ui].lost = true;
                                    let mut reason = Reason::empty();
                                    let _ = write!(
                                        reason,
                                        "unit '{}' did not answer tick {} within {} s (lockstep timeout)",
                                        unit.id,
                                        tick - 1,
                                        rig.lockstep_timeout_s
                                    );
                                    let mut cause = Cause::new(event_kind::UNIT_LOST);
                                    cause.unit_index = Some(ui);
                                    let reaction = lost_reaction(rig, &sm);
                                    react(
                                        &mut ports, &mut sm, cause, reaction, reason, tick, now_s,
                                        now_speed,
                                    );
                                }
                            }
                        }
                        Err(AwaitTimeout::Logger) => {
                            let mut reason = Reason::empty();
                            let _ = write!(
                                reason,
                                "the logger fell more than its window behind for {:.1} s",
                                rig.lockstep_timeout_s
                            );
                            sm.end_now(RigState::Fault, reason);
                            if sm.first_fault.is_none() {
                                sm.first_fault = Some(Record {
                                    tick,
                                    time_s: now_s,
                                    code: reaction::TORQUE_OFF,
                                    reason,
                                });
                            }
                        }
                    }
                    timing.round_trip_until(clock::now_ns());
                }
                timing.tick_started();
            }
        }
        if let Some(signal) = shutdown::requested() {
            let mut reason = Reason::empty();
            let _ = write!(reason, "stopped by signal {signal}");
            sm.on_request = true;
            sm.end_now(RigState::Stopped, reason);
            report.aborted = true;
        }
        ports
            .control()
            .tick
            .store(tick, std::sync::atomic::Ordering::Release);
        if let Some((command, pid)) = ports.control().take() {
            let (event, publish) = sm.request(
                command == control_command::ESTOP,
                pid,
                tick,
                now_s,
                now_speed,
            );
            ports.send_event(event);
            if let Some(p) = publish {
                apply(&mut ports, p, tick, now_s);
            }
        }
        if sm.end.is_some() {
            break;
        }

        // 2. feedback: only answers that pass every check enter the model.
        let mut answered_ns: u64 = 0;
        let mut all_answered = tick > 0;
        for (ui, unit) in rig.units.iter().enumerate() {
            let track = &mut tracks[ui];
            let axle = unit.axle;
            if track.lost {
                apply_answer(&mut inputs[axle], None, false);
                unit_power_w[ui] = 0.0;
                continue;
            }
            let mut answer = AxleFeedback::default();
            let fresh = tick > 0 && read_answer(&mut ports, &mut virtuals, ui, &mut answer);
            let expected = tick.wrapping_sub(1);
            let mut on_time = false;
            if fresh && answer.status & unit_status::ENDED != 0 {
                // The unit left on its own (its fault, its watchdog, a signal).
                track.lost = true;
                let mut reason = Reason::empty();
                let _ = write!(reason, "unit '{}' left the rig (", unit.id);
                let mut first = true;
                for (bit, name) in [
                    (unit_status::FAULT, "fault"),
                    (unit_status::WATCHDOG, "watchdog"),
                    (unit_status::SAFE_STATE, "safe state"),
                ] {
                    if answer.status & bit != 0 {
                        let _ = write!(reason, "{}{name}", if first { "" } else { ", " });
                        first = false;
                    }
                }
                let _ = write!(reason, "): see its log");
                let mut cause = Cause::new(event_kind::UNIT_ENDED);
                cause.unit_index = Some(ui);
                let reaction = lost_reaction(rig, &sm);
                react(
                    &mut ports, &mut sm, cause, reaction, reason, tick, now_s, now_speed,
                );
                inputs[axle].shaft_torque_nm = 0.0;
                inputs[axle].shaft_speed_radps = f64::NAN;
                inputs[axle].shaft_accel_radps2 = 0.0;
                unit_power_w[ui] = 0.0;
                continue;
            }
            if fresh {
                let accepted = track.seen.then_some(track.last.tick_echo);
                match check_answer(unit, &answer, accepted, expected) {
                    Ok(()) => {
                        track.last = answer;
                        track.seen = true;
                        on_time = answer.tick_echo == expected;
                    }
                    Err(rejection) => {
                        track.rejected.count(&rejection);
                        let reaction = match rig.safety.invalid_feedback {
                            InvalidFeedback::Fault => Reaction::ControlledStop,
                            InvalidFeedback::Reject => Reaction::Warn,
                        };
                        let mut cause = Cause::new(event_kind::FEEDBACK_REJECTED);
                        cause.unit_index = Some(ui);
                        cause.value = rejection.value();
                        let reason = rejection.describe(&unit.id);
                        if reaction == Reaction::ControlledStop {
                            // A unit whose answers cannot be trusted is out of the stop too.
                            track.lost = true;
                        }
                        react(
                            &mut ports, &mut sm, cause, reaction, reason, tick, now_s, now_speed,
                        );
                    }
                }
            }
            // Late or not is judged against the unit's own latency budget (a remote unit's
            // round trip may take a tick or two): the answer the step uses is on time when it
            // answers one of the last `latency_budget_ticks + 1` commands.
            let within_budget = on_time
                || (track.seen && track.last.tick_echo + unit.latency_budget_ticks >= expected);
            if tick > 0 {
                // The loop round trip is measured on ticks whose every answer is to the
                // previous command.
                if on_time {
                    answered_ns = answered_ns.max(track.last.answered_ns);
                } else {
                    all_answered = false;
                }
                if within_budget {
                    track.stale_ticks = 0;
                } else {
                    track.late += 1;
                    late_total += 1;
                    track.stale_ticks += 1;
                    if track.stale_ticks > unit.stale_feedback_ticks && !track.lost {
                        track.lost = true;
                        let mut reason = Reason::empty();
                        let _ = write!(
                            reason,
                            "unit '{}' did not answer for {} ticks (staleness budget {} ticks)",
                            unit.id, track.stale_ticks, unit.stale_feedback_ticks
                        );
                        let mut cause = Cause::new(event_kind::UNIT_LOST);
                        cause.unit_index = Some(ui);
                        let reaction = lost_reaction(rig, &sm);
                        react(
                            &mut ports, &mut sm, cause, reaction, reason, tick, now_s, now_speed,
                        );
                    }
                }
            }
            let track = &mut tracks[ui];
            let usable = track.seen && !track.lost;
            apply_answer(&mut inputs[axle], usable.then_some(&track.last), on_time);
            unit_power_w[ui] = unit_electrical_power_w(unit, usable.then_some(&track.last));
            // Every answer the step uses is recorded with the tick that used it: a fresh one,
            // or the last valid one again (late, or after a rejected one). Replay feeds exactly
            // these back.
            if usable {
                ports.record_feedback(ui, &track.last, tick);
            }
            if usable {
                let power_w = track.last.shaft_torque_nm * track.last.shaft_speed_radps;
                if power_w >= 0.0 {
                    track.energy_pos_j += power_w * period_s;
                } else {
                    track.energy_neg_j += power_w * period_s;
                }
            }
        }
        if mode == Mode::Realtime && all_answered && process_units > 0 {
            timing.round_trip_until(answered_ns);
        }
        if sm.end.is_some() {
            break;
        }

        // 3. driver and vehicle; in a controlled stop the brake follows a ramp to standstill
        //    and no unit is asked for torque.
        let out = core.step(
            rig,
            tick,
            &mut inputs,
            &unit_power_w,
            sm.state,
            sm.stop_ramp(),
            timing.deadline_misses,
            late_total,
        );

        // 4. publish
        for (ai, command) in out.commands.iter().take(axle_count).enumerate() {
            ports.send_command(ai, command);
        }
        for (ui, unit) in rig.units.iter().enumerate() {
            virtuals.answer(ui, ui as u32, &out.commands[unit.axle]);
        }
        ports.send_state(&out.state);
        if let Some(energy) = &out.energy {
            ports.send_energy(energy);
        }
        let state = core.state();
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

        // 5. limits, on the state this tick produced and the answers it used
        for watch in limits.iter_mut() {
            let value = channel_value(watch.limit.channel, state, |ui| {
                let t = &tracks[ui];
                (t.seen && !t.lost).then_some(t.last)
            });
            let Some(value) = value else { continue };
            let (kind, threshold, reaction) = match watch.observe(value) {
                None => continue,
                Some(LimitOutcome::Warn { threshold, .. }) => {
                    (event_kind::LIMIT_WARN, threshold, Reaction::Warn)
                }
                Some(LimitOutcome::Shutdown { threshold, .. }) => {
                    (event_kind::LIMIT_SHUTDOWN, threshold, watch.limit.reaction)
                }
            };
            let mut reason = Reason::empty();
            let level = if kind == event_kind::LIMIT_WARN {
                "warn"
            } else {
                "shutdown"
            };
            let name = watch.limit.name.as_str();
            let _ = write!(
                reason,
                "{name} = {value:.4} beyond its {level} level {threshold}"
            );
            let mut cause = Cause::new(kind);
            cause.channel = name;
            cause.value = value;
            cause.threshold = threshold;
            if let hilrig_config::Channel::Unit { unit, .. } = watch.limit.channel {
                cause.unit_index = Some(unit);
            }
            react(
                &mut ports,
                &mut sm,
                cause,
                reaction,
                reason,
                tick,
                state.time_s,
                state.speed_mps,
            );
        }

        tick += 1;
        allocations_at_tick_end = alloc::allocations();
        loans_at_tick_end = ports.loans;
        ipc_allocations_at_tick_end = ports.ipc_allocations;

        // end of run
        let t = state.time_s;
        if sm.state == RigState::Stopping {
            if let Some(event) = sm.check_stop(tick, t, state.speed_mps) {
                ports.send_event(event);
            }
            if sm.end.is_some() {
                break;
            }
            continue;
        }
        let slow = state.speed_mps.abs() < rig.run.stop_below_mps;
        // An open-loop pedal profile ends only with the run's duration.
        let cycle_over =
            !core.has_pedal_profile() && (!core.has_cycle() || t >= core.cycle_len_s());
        if cycle_over && slow && tick > 1 {
            let reason = if !core.has_cycle() {
                "coasted below the run's stop speed"
            } else {
                "cycle completed and vehicle stopped"
            };
            sm.end_now(RigState::Stopped, Reason::new_truncated(reason));
            break;
        }
        if t >= rig.run.duration_s - 0.5 * period_s {
            sm.end_now(
                RigState::Stopped,
                Reason::new_truncated("run duration reached"),
            );
            break;
        }
        if sm.end.is_some() {
            break;
        }
    }
    let end_state = sm.end.unwrap_or(RigState::Stopped);

    // Wind down. Lockstep first collects the answers to the last tick, so every run records
    // the same samples; then every unit is told the terminal state.
    if mode == Mode::Lockstep && end_state != RigState::Fault && !report.aborted && tick > 0 {
        let wait_logger = options.wait_logger;
        let _ = ports.await_answers(
            &live_units(&tracks, &virtuals, unit_count)[..unit_count],
            lockstep_timeout_ns,
            &handoff,
            wait_logger.then_some((&mut logger_tick, tick, 1)),
        );
        // Record those answers as the next tick would have consumed them, so every lockstep
        // recording ends with the answer to its last command.
        for (ui, track) in tracks.iter_mut().enumerate().take(unit_count) {
            if track.lost {
                continue;
            }
            if read_answer(&mut ports, &mut virtuals, ui, &mut track.last) {
                ports.record_feedback(ui, &track.last, tick);
            }
        }
    }
    let final_time_s = core.state().time_s;
    let end_reason = match sm.standstill_after_s() {
        Some(took_s) => format!(
            "{} (controlled stop to standstill in {took_s:.2} s)",
            sm.end_reason
        ),
        None => sm.end_reason.as_str().to_string(),
    };
    if end_state == RigState::Fault {
        report.fault(
            sm.first_fault.map_or(final_time_s, |f| f.time_s),
            sm.end_reason.as_str(),
        );
    }
    if sm.on_request && end_state != RigState::Fault {
        report.aborted = true;
    }
    let final_words = match end_state {
        RigState::Fault => format!("fault: {end_reason}"),
        _ => end_reason.clone(),
    };
    apply(
        &mut ports,
        sm.enter(end_state, tick, final_time_s, &final_words),
        tick,
        final_time_s,
    );
    ports.publish_terminal(rig, end_state, tick, final_time_s);

    report.ticks = tick;
    report.sim_time_s = final_time_s;
    report.wall_time_s = wall_start.elapsed().as_secs_f64();
    report.end_reason = end_reason;
    report.first_fault = sm.first_fault.map(|r| r.reaction());
    report.reactions = sm.reactions.iter().map(Record::reaction).collect();
    report.transitions = sm.transitions.iter().map(Record::transition).collect();
    report.limits = limits
        .iter()
        .map(|w| LimitReport {
            channel: w.limit.name.clone(),
            warnings: w.warnings,
            tripped: w.tripped,
        })
        .collect();
    report.deadline_misses = timing.deadline_misses;
    report.timing = timing.report(
        grant.line(),
        allocations_at_tick_end - allocations_at_start,
        loans_at_tick_end - loans_at_start,
        ipc_allocations_at_tick_end - ipc_allocations_at_start,
        ports.fanout_dropped(),
    );
    if mode == Mode::Lockstep {
        report.timing.lockstep_handoff = handoff.describe();
        report.timing.lockstep_waits_awake = waits_awake;
        report.timing.lockstep_waits_slept = waits_slept;
    }
    drop(reporter);
    report.late_feedback = late_total;
    report.final_speed_kmh = core.state().speed_mps * 3.6;
    report.distance_m = core.state().distance_m;
    let errors = core.errors;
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
            rejected: tracks[ui].rejected,
            lost: tracks[ui].lost,
            backend: match u.backend {
                hilrig_config::Backend::Sim(_) => "sim",
                hilrig_config::Backend::Can(_) => "can",
                hilrig_config::Backend::Virtual(_) => "virtual",
            }
            .to_string(),
        })
        .collect();
    report.energy = core
        .energy()
        .map(|system| energy_report(rig, system, core.energy_limited_ticks()));
    // Publishes what is still queued for loggers and keeps every port a moment, so units and
    // loggers read the terminal command and state before they disappear.
    ports.finish();
    Ok(report)
}

/// `--hold`: keeps the rig armed until a start request. A unit whose process dies meanwhile is
/// forgotten (the rig goes back to idle) and may be restarted: its new hello re-arms the rig.
/// Returns the end state and reason when the rig ends before it ran.
fn hold_armed(
    node: &iceoryx2::node::Node<hilrig_ipc_schema::Ipc>,
    ports: &mut Ports,
    sm: &mut StateMachine,
    rig: &Rig,
    options: &PlantOptions,
) -> std::result::Result<(), (RigState, String)> {
    eprintln!(
        "plant[{}]: holding the rig armed: `hilrig start --rig {}` starts it",
        rig.name, rig.name
    );
    loop {
        if let Some(signal) = shutdown::requested() {
            return Err((
                RigState::Stopped,
                format!("stopped by signal {signal} while armed"),
            ));
        }
        if ports.control().take_start() {
            return Ok(());
        }
        if let Some((_, pid)) = ports.control().take() {
            return Err((
                RigState::Stopped,
                format!("stop requested over the control service (pid {pid}) while armed"),
            ));
        }
        for (ui, unit) in rig.units.iter().enumerate() {
            if ports.unit_alive(rig, ui) {
                continue;
            }
            let pid = ports.unit_pid(ui);
            ports.forget_unit(ui);
            node.try_cleanup_dead_nodes();
            let reason = format!(
                "unit '{}' (pid {pid}) left while armed: waiting for it to say hello again",
                unit.id
            );
            apply(ports, sm.enter(RigState::Idle, 0, 0.0, &reason), 0, 0.0);
            ports
                .await_hellos(node, rig, options.hello_timeout_s)
                .map_err(|refusal| (RigState::Fault, refusal))?;
            let reason = format!("unit '{}' rejoined (pid {})", unit.id, ports.unit_pid(ui));
            apply(ports, sm.enter(RigState::Armed, 0, 0.0, &reason), 0, 0.0);
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Unit `ui`'s newest answer into `out`: a virtual unit's from the plant's own step, any
/// other's from its answer blackboard. True if one arrived since the last read.
fn read_answer(
    ports: &mut Ports,
    virtuals: &mut VirtualUnits,
    ui: usize,
    out: &mut AxleFeedback,
) -> bool {
    if virtuals.is_virtual(ui) {
        virtuals.take(ui, out)
    } else {
        ports.read_feedback(ui, out)
    }
}

/// Which units the plant still waits for: every one not lost whose answers come from another
/// process (a virtual unit has answered when its step returned). Fixed size, no allocation.
fn live_units(
    tracks: &[UnitTrack; MAX_UNITS],
    virtuals: &VirtualUnits,
    unit_count: usize,
) -> [bool; MAX_UNITS] {
    let mut live = [false; MAX_UNITS];
    for (ui, (l, t)) in live.iter_mut().zip(tracks).take(unit_count).enumerate() {
        *l = !t.lost && !virtuals.is_virtual(ui);
    }
    live
}

/// Publishes what the state machine asks for.
fn apply(ports: &mut Ports, publish: Publish, tick: u64, time_s: f64) {
    let Publish::Status(state, reason) = publish;
    ports.set_status(state, tick, time_s, reason.as_str());
}

/// Runs a reaction and publishes its event and state change.
#[allow(clippy::too_many_arguments)]
fn react(
    ports: &mut Ports,
    sm: &mut StateMachine,
    cause: Cause,
    reaction: Reaction,
    reason: Reason,
    tick: u64,
    time_s: f64,
    speed_mps: f64,
) {
    let (event, publish) = sm.react(cause, reaction, reason, tick, time_s, speed_mps);
    ports.send_event(event);
    if let Some(p) = publish {
        apply(ports, p, tick, time_s);
    }
}

/// The reaction to a lost unit: the configured one while running; in a controlled stop that
/// is already under way, losing a second unit means torque-off.
fn lost_reaction(rig: &Rig, sm: &StateMachine) -> Reaction {
    if sm.state == RigState::Stopping {
        Reaction::TorqueOff
    } else {
        rig.safety.on_unit_lost
    }
}
