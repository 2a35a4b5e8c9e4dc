//! The loop: one tick in named stages, each a method of [`PlantLoop`], and the one path every
//! fault takes ([`PlantLoop::react`]).
//!
//! Nothing here allocates, locks or prints after [`PlantLoop::new`]: reasons are fixed-size
//! strings, per-unit bookkeeping is fixed arrays, and the terminal notices go through the
//! [`Reporter`]'s thread.

use crate::answers::UnitTrack;
use crate::inject::{PlantInject, STALL_PERIODS};
use crate::ports::{AwaitTimeout, Handoff, Ports};
use crate::start::{Start, apply};
use crate::state_machine::{Cause, Record, StateMachine, Via};
use crate::supervise::{LimitOutcome, LimitWatch, Reason};
use crate::timing::{LoopTiming, Notice, Reporter};
use crate::{LOGGER_WINDOW_TICKS, PlantOptions};
use anyhow::Result;
use core::fmt::Write;
use hilrig_config::{Mode, Reaction, Rig};
use hilrig_ipc_schema::{
    Ipc, MAX_UNITS, PlantTiming, RigState, control_command, dyno_mode, event_kind, reaction,
};
use hilrig_plant_core::channels::channel_value;
use hilrig_plant_core::{PlantCore, TickContext, TickOutput, VirtualUnits};
use hilrig_results::PlantReport;
use hilrig_runtime::handoff::{NoPolling, YieldPoll};
use hilrig_runtime::realtime::{self, RealtimeGrant};
use hilrig_runtime::{alloc, clock, shutdown};
use iceoryx2::node::Node;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// Allocation and loan counters at a point of the loop (the hot-path tests compare them).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Counters {
    pub(crate) allocations: u64,
    pub(crate) loans: u64,
    pub(crate) ipc_allocations: u64,
}

/// The running plant: the tick's computation, its ports and everything the stages share.
pub(crate) struct PlantLoop<'r> {
    pub(crate) rig: &'r Rig,
    pub(crate) mode: Mode,
    pub(crate) wait_logger: bool,
    pub(crate) ports: Ports,
    pub(crate) sm: StateMachine,
    pub(crate) report: PlantReport,
    pub(crate) core: PlantCore,
    pub(crate) virtuals: VirtualUnits,
    pub(crate) tracks: [UnitTrack; MAX_UNITS],
    pub(crate) limits: Vec<LimitWatch>,
    pub(crate) unit_count: usize,
    /// Units whose answers travel through shared memory (the loop round trip is theirs).
    pub(crate) process_units: usize,
    pub(crate) lockstep_timeout_ns: u64,
    /// Late answers so far, all units.
    pub(crate) late_total: u64,
    /// The plant's own overrun has been named as a fault (once per run).
    pub(crate) overrun_blamed: bool,
    /// A deliberate overrun (`hilrig plant --inject`).
    pub(crate) inject: Option<PlantInject>,
    /// The test plan being run, if any.
    pub(crate) plan: Option<hilrig_plan::Sequencer>,
    /// The run-time parameters in force (a plan's `set`, `hilrig set`).
    pub(crate) conditions: hilrig_model::Conditions,
    /// The last tick the logger confirmed (lockstep with `wait_logger`).
    pub(crate) logger_tick: u64,
    pub(crate) handoff: YieldPoll,
    pub(crate) waits_awake: u64,
    pub(crate) waits_slept: u64,
    pub(crate) reporter: Reporter,
    pub(crate) timing: LoopTiming,
    /// Live timing is published every this many ticks (10 Hz).
    pub(crate) timing_every_ticks: u64,
    pub(crate) grant: RealtimeGrant,
    pub(crate) tick: u64,
    pub(crate) at_start: Counters,
    pub(crate) at_tick_end: Counters,
    pub(crate) wall_start: Instant,
    /// The process's iceoryx2 node; it outlives every port (dropped last).
    pub(crate) _node: Node<Ipc>,
}

impl<'r> PlantLoop<'r> {
    /// Builds the tick's computation and the loop's bookkeeping, applies the realtime requests
    /// and enters `running`. Everything the loop needs is allocated here.
    pub(crate) fn new(start: Start<'r>, options: &PlantOptions) -> Result<Self> {
        let Start {
            rig,
            mode,
            ports,
            sm,
            report,
            wall_start,
            node,
        } = start;
        let core = PlantCore::new(rig)?;
        let conditions = core.conditions();
        let virtuals = VirtualUnits::new(rig, core.state())?;
        warn_torque_mode(rig, &core);
        let grant = realtime::apply(&options.realtime);
        eprintln!("plant[{}]: {}", rig.name, grant.line());
        let handoff = match mode {
            Mode::Lockstep => YieldPoll::for_this_thread(rig.timing.lockstep_yield_us),
            Mode::Realtime => YieldPoll::never(NoPolling::Realtime),
        };
        if mode == Mode::Lockstep {
            eprintln!("plant[{}]: {}", rig.name, handoff.describe());
        }
        let mut plant = PlantLoop {
            rig,
            mode,
            wait_logger: options.wait_logger,
            ports,
            sm,
            report,
            core,
            virtuals,
            tracks: [UnitTrack::default(); MAX_UNITS],
            limits: rig
                .limits
                .iter()
                .map(|l| LimitWatch::new(l, rig.period_s()))
                .collect(),
            unit_count: rig.units.len(),
            process_units: rig.units.iter().filter(|u| !u.is_virtual()).count(),
            lockstep_timeout_ns: (rig.lockstep_timeout_s * 1e9) as u64,
            late_total: 0,
            overrun_blamed: false,
            inject: options.inject,
            plan: options.plan.clone().map(hilrig_plan::Sequencer::new),
            conditions,
            logger_tick: u64::MAX,
            handoff,
            waits_awake: 0,
            waits_slept: 0,
            reporter: Reporter::start(&rig.name),
            timing: LoopTiming::new(options.timing, rig.rate_hz),
            timing_every_ticks: ((rig.rate_hz / 10.0).round() as u64).max(1),
            grant,
            tick: 0,
            at_start: Counters::default(),
            at_tick_end: Counters::default(),
            wall_start,
            _node: node,
        };
        let publish = plant.sm.enter(RigState::Running, 0, 0.0, "running");
        apply(&mut plant.ports, publish, 0, 0.0);
        Ok(plant)
    }

    /// Ticks until the run ends. Tick 0 uses zero torque: no unit has answered yet (one sample
    /// of transport delay, as on any sampled rig).
    pub(crate) fn run(&mut self) {
        self.ports.prime();
        self.at_start = self.counters();
        self.at_tick_end = self.at_start;
        self.timing.start();
        loop {
            self.pace();
            self.take_requests();
            if self.sm.end.is_some() {
                break;
            }
            self.take_answers();
            if self.sm.end.is_some() {
                break;
            }
            let out = self.step();
            self.stall_if_injected();
            self.publish(&out);
            self.watch_limits();
            self.follow_plan();
            self.rearm_recovered_limits();
            self.tick += 1;
            self.at_tick_end = self.counters();
            if self.run_is_over() {
                break;
            }
        }
    }

    fn counters(&self) -> Counters {
        Counters {
            allocations: alloc::allocations(),
            loans: self.ports.loans,
            ipc_allocations: self.ports.ipc_allocations,
        }
    }

    /// Stage *pace*: realtime sleeps until this tick's deadline; lockstep waits for every
    /// live unit's answer to the previous tick (and for the logger, within its window).
    fn pace(&mut self) {
        match self.mode {
            Mode::Realtime => self.await_deadline(),
            Mode::Lockstep => {
                if self.tick > 0 {
                    self.await_answers();
                    self.timing.round_trip_until(clock::now_ns());
                }
                self.timing.tick_started();
            }
        }
    }

    fn await_deadline(&mut self) {
        match self.timing.wait_deadline() {
            Ok(0) => {}
            Ok(missed) => self.reporter.notice(Notice::Missed {
                tick: self.tick,
                missed,
                total: self.timing.deadline_misses,
            }),
            Err(why) => {
                let mut reason = Reason::empty();
                let _ = write!(
                    reason,
                    "{why}: {} periods missed",
                    self.timing.deadline_misses
                );
                let cause = Cause::new(event_kind::OVERRUN);
                self.react(cause, Reaction::TorqueOff, reason);
            }
        }
    }

    fn await_answers(&mut self) {
        let live = self.live_units();
        let window =
            self.wait_logger
                .then_some((&mut self.logger_tick, self.tick, LOGGER_WINDOW_TICKS));
        let result = self.ports.await_answers(
            &live[..self.unit_count],
            self.lockstep_timeout_ns,
            &self.handoff,
            window,
        );
        match result {
            Ok(Handoff::Awake) => self.waits_awake += 1,
            Ok(Handoff::Slept) => self.waits_slept += 1,
            Err(AwaitTimeout::Units(missing)) => self.lose_silent_units(missing),
            Err(AwaitTimeout::Logger) => self.logger_fell_behind(),
        }
    }

    /// Every unit in `missing` (a bit per unit index) did not answer within the lockstep
    /// timeout: it is lost.
    fn lose_silent_units(&mut self, missing: u32) {
        for ui in 0..self.unit_count {
            if missing & (1 << ui) == 0 || self.tracks[ui].lost {
                continue;
            }
            self.tracks[ui].lost = true;
            let mut reason = Reason::empty();
            let _ = write!(
                reason,
                "unit '{}' did not answer tick {} within {} s (lockstep timeout)",
                self.rig.units[ui].id,
                self.tick - 1,
                self.rig.lockstep_timeout_s
            );
            crate::answers::foreign_seen(&mut reason, self.ports.foreign_answers(ui));
            self.lose_unit(ui, event_kind::UNIT_LOST, reason);
        }
    }

    /// The logger the plant waits for did not come within its window for the lockstep
    /// timeout: dead (its node says so), or alive and too slow.
    fn logger_fell_behind(&mut self) {
        let mut reason = Reason::empty();
        let (alive, pid) = self.ports.logger_alive();
        let _ = if alive {
            write!(
                reason,
                "the logger fell more than its window behind for {:.1} s",
                self.rig.lockstep_timeout_s
            )
        } else if self.logger_tick == u64::MAX {
            write!(
                reason,
                "the logger (pid {pid}) is gone: its process exited before it received a tick"
            )
        } else {
            write!(
                reason,
                "the logger (pid {pid}) is gone: its process exited after it received tick {}",
                self.logger_tick
            )
        };
        self.sm.end_now(RigState::Fault, reason);
        if self.sm.first_fault.is_none() {
            self.sm.first_fault = Some(Record {
                tick: self.tick,
                time_s: self.core.state().time_s,
                code: reaction::TORQUE_OFF,
                reason,
            });
        }
    }

    /// Stage *requests*: a signal ends the run now; a stop or e-stop over the control service,
    /// or an e-stop signal, goes to the state machine. The control service learns the tick.
    fn take_requests(&mut self) {
        if let Some(signal) = shutdown::requested() {
            let mut reason = Reason::empty();
            let _ = write!(reason, "stopped by signal {signal}");
            self.sm.on_request = true;
            self.sm.end_now(RigState::Stopped, reason);
            self.report.aborted = true;
        }
        self.ports
            .control()
            .tick
            .store(self.tick, Ordering::Release);
        let requests = [
            self.ports
                .control()
                .take()
                .map(|(command, pid)| (command, pid, Via::Service)),
            shutdown::take_estop().map(|pid| (control_command::ESTOP, pid, Via::Signal)),
        ];
        for (command, pid, via) in requests.into_iter().flatten() {
            let (time_s, speed_mps) = self.now();
            let estop = command == control_command::ESTOP;
            let (event, publish) = self
                .sm
                .request(estop, pid, via, self.tick, time_s, speed_mps);
            self.ports.send_event(event);
            if let Some(p) = publish {
                apply(&mut self.ports, p, self.tick, time_s);
            }
        }
    }

    /// Stage *step*: driver and vehicle; in a controlled stop the brake follows a ramp to
    /// standstill and no unit is asked for torque.
    fn step(&mut self) -> TickOutput {
        self.take_operator_settings();
        let plan = self.plan_directive();
        if let Some(d) = &plan {
            self.record_settings(d);
        }
        self.core.step(&TickContext {
            tick: self.tick,
            rig_state: self.sm.state,
            stop: self.sm.stop_ramp(),
            deadline_misses: self.timing.deadline_misses,
            late_feedback: self.late_total,
            plan,
            conditions: Some(self.conditions),
        })
    }

    /// A tick `--inject stall@…` covers lasts [`STALL_PERIODS`] periods longer: a busy wait
    /// on the clock, as a model too slow for the rate would take.
    fn stall_if_injected(&mut self) {
        if let Some(inject) = self.inject
            && inject.covers(self.tick)
        {
            let until = clock::now_ns() + STALL_PERIODS * self.timing.period_ns();
            while clock::now_ns() < until {
                core::hint::spin_loop();
            }
        }
    }

    /// Stage *publish*: commands to the units (and the tick event), virtual units stepped, the
    /// state and the DC circuit to the loggers; realtime also publishes live timing.
    fn publish(&mut self, out: &TickOutput) {
        for (ai, command) in out.commands.iter().take(self.rig.axles.len()).enumerate() {
            self.ports.send_command(ai, command);
        }
        for (ui, unit) in self.rig.units.iter().enumerate() {
            self.virtuals
                .answer(ui, ui as u32, &out.commands[unit.axle]);
        }
        self.ports.send_state(&out.state);
        if let Some(energy) = &out.energy {
            self.ports.send_energy(energy);
        }
        self.ports.notify_tick();
        self.timing.commands_sent();
        // Live timing is wall-clock evidence: realtime only, so lockstep recordings stay
        // bit-for-bit repeatable.
        if self.mode == Mode::Realtime && self.tick.is_multiple_of(self.timing_every_ticks) {
            self.send_timing();
        }
    }

    fn send_timing(&mut self) {
        let (wake_max, compute_max, rtt_max) = self.timing.maxima_ns();
        let mut late = [0u64; hilrig_ipc_schema::MAX_AXLES];
        for (ui, t) in self.tracks.iter().enumerate().take(self.unit_count) {
            late[ui] = t.late;
        }
        let timing = PlantTiming {
            tick: self.tick,
            time_s: self.core.state().time_s,
            deadline_misses: self.timing.deadline_misses,
            late_feedback: late,
            wake_lateness_max_ns: wake_max,
            compute_max_ns: compute_max,
            round_trip_max_ns: rtt_max,
        };
        self.ports.send_timing(&timing);
    }

    /// Stage *watch limits*: every `[[limit]]` on the state this tick produced and the answers
    /// it used.
    fn watch_limits(&mut self) {
        // Taken out for the pass so a reaction may borrow the loop (no allocation: the vector
        // moves and comes back).
        let mut limits = std::mem::take(&mut self.limits);
        for watch in limits.iter_mut() {
            let tracks = &self.tracks;
            let value = channel_value(watch.limit.channel, self.core.state(), |ui| {
                let t = &tracks[ui];
                (t.seen && !t.lost).then_some(t.last)
            });
            let Some(value) = value else { continue };
            let (kind, threshold, reaction, level) = match watch.observe(value) {
                None => continue,
                Some(LimitOutcome::Warn { threshold, .. }) => {
                    (event_kind::LIMIT_WARN, threshold, Reaction::Warn, "warn")
                }
                Some(LimitOutcome::Shutdown { threshold, .. }) => (
                    event_kind::LIMIT_SHUTDOWN,
                    threshold,
                    watch.limit.reaction,
                    "shutdown",
                ),
            };
            let name = watch.limit.name.as_str();
            let mut reason = Reason::empty();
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
            if kind == event_kind::LIMIT_SHUTDOWN
                && reaction == Reaction::ControlledStop
                && self.recover(&cause, &mut reason)
            {
                watch.rearm_after_recovery = true;
                continue;
            }
            self.react(cause, reaction, reason);
        }
        self.limits = limits;
    }

    /// Re-arms the limits whose trip a plan's recovery answered, once the recovery is over.
    pub(crate) fn rearm_recovered_limits(&mut self) {
        if self
            .plan
            .as_ref()
            .is_some_and(hilrig_plan::Sequencer::recovering)
        {
            return;
        }
        for w in self.limits.iter_mut().filter(|w| w.rearm_after_recovery) {
            w.rearm_after_recovery = false;
            w.rearm();
        }
    }

    /// Stage *end of run*, after the tick: a controlled stop at standstill (or timed out), the
    /// cycle over with the vehicle stopped, the run's duration reached, or an end decided
    /// during the tick. True when the loop ends.
    fn run_is_over(&mut self) -> bool {
        let (t, speed_mps) = self.now();
        if self.sm.state == RigState::Stopping {
            if let Some(event) = self.sm.check_stop(self.tick, t, speed_mps) {
                self.ports.send_event(event);
            }
            return self.sm.end.is_some();
        }
        // A test plan's run ends with its last step, and only so (every step has an end).
        if self.plan.is_some() {
            if self.plan_finished() {
                let reason = Reason::new_truncated("test plan completed");
                self.sm.end_now(RigState::Stopped, reason);
            }
            return self.sm.end.is_some();
        }
        let slow = speed_mps.abs() < self.rig.run.stop_below_mps;
        // An open-loop pedal profile ends only with the run's duration.
        let core = &self.core;
        let cycle_over =
            !core.has_pedal_profile() && (!core.has_cycle() || t >= core.cycle_len_s());
        if cycle_over && slow && self.tick > 1 {
            let reason = if !core.has_cycle() {
                "coasted below the run's stop speed"
            } else {
                "cycle completed and vehicle stopped"
            };
            self.sm
                .end_now(RigState::Stopped, Reason::new_truncated(reason));
            return true;
        }
        if t >= self.rig.run.duration_s - 0.5 * self.rig.period_s() {
            let reason = Reason::new_truncated("run duration reached");
            self.sm.end_now(RigState::Stopped, reason);
            return true;
        }
        self.sm.end.is_some()
    }

    /// The vehicle's time and speed now, s and m/s.
    pub(crate) fn now(&self) -> (f64, f64) {
        let state = self.core.state();
        (state.time_s, state.speed_mps)
    }

    /// The one fault path: the state machine records the cause and runs `reaction`; its event
    /// and any state change are published.
    pub(crate) fn react(&mut self, cause: Cause, reaction: Reaction, reason: Reason) {
        let (time_s, speed_mps) = self.now();
        let (event, publish) = self
            .sm
            .react(cause, reaction, reason, self.tick, time_s, speed_mps);
        self.ports.send_event(event);
        if let Some(p) = publish {
            apply(&mut self.ports, p, self.tick, time_s);
        }
    }

    /// Unit `ui` is out (`kind`: lost or ended): the configured reaction while running; in a
    /// controlled stop that is already under way, losing a second unit means torque-off.
    pub(crate) fn lose_unit(&mut self, ui: usize, kind: u32, reason: Reason) {
        let mut cause = Cause::new(kind);
        cause.unit_index = Some(ui);
        let reaction = if self.sm.state == RigState::Stopping {
            Reaction::TorqueOff
        } else {
            self.rig.safety.on_unit_lost
        };
        self.react(cause, reaction, reason);
    }

    /// Which units the plant still waits for: every one not lost whose answers come from
    /// another process (a virtual unit has answered when its step returned). No allocation.
    pub(crate) fn live_units(&self) -> [bool; MAX_UNITS] {
        let mut live = [false; MAX_UNITS];
        for (ui, l) in live.iter_mut().enumerate().take(self.unit_count) {
            *l = !self.tracks[ui].lost && !self.virtuals.is_virtual(ui);
        }
        live
    }
}

/// A torque-mode dyno is the comparison method: say what it costs.
fn warn_torque_mode(rig: &Rig, core: &PlantCore) {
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
}
