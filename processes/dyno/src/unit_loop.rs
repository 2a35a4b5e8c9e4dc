//! The unit's loop, in stages: wait for the next tick, take the newest command, on the first one
//! learn the rig's timing mode, step the stand and answer; and the one way out of it, which
//! brings the stand to its safe state, says why in the last answer and returns the report.
//!
//! After the first command nothing here allocates, locks or prints: the answer goes into a
//! blackboard in place, and every exit's message is built only when the unit leaves.

use crate::backend::StandBackend;
use crate::plant_watch::PlantWatch;
use crate::ports::{UnitPorts, to_feedback};
use crate::report::{Counters, WithBackend};
use crate::{DynoOptions, Inject};
use anyhow::{Result, bail};
use hilrig_config::{Mode, Rig, Unit, UnitWake};
use hilrig_ipc_schema::{AxleCommand, NO_SESSION, RigState, dyno_mode, unit_status};
use hilrig_results::{DynoReport, SafeState};
use hilrig_runtime::handoff::{NoPolling, YieldPoll};
use hilrig_runtime::{alloc, clock, exit, shutdown};
use hilrig_stand::{DynoMode, StandCommand};
use std::time::Duration;

/// A running unit: its stand, its ports and what it knows of the plant's ticks.
pub(crate) struct UnitLoop<'r> {
    pub(crate) rig: &'r Rig,
    pub(crate) unit: &'r Unit,
    pub(crate) unit_index: usize,
    pub(crate) wake: UnitWake,
    pub(crate) inject: Option<Inject>,
    pub(crate) start_timeout_s: f64,
    pub(crate) ports: UnitPorts,
    pub(crate) backend: StandBackend,
    pub(crate) counters: Counters,
    /// The lockstep hand-off, decided on this thread at start; used once the plant says
    /// lockstep.
    pub(crate) lockstep_poll: YieldPoll,
    /// The hand-off in use (never polls until the first command says lockstep).
    pub(crate) handoff: YieldPoll,
    pub(crate) started_ns: u64,
    /// The last command answered.
    pub(crate) last_tick: Option<u64>,
    /// When it arrived, on this unit's clock, ns.
    pub(crate) last_fresh_ns: u64,
    /// The watchdog's budget, ns.
    pub(crate) watchdog_ns: u64,
    /// Lockstep with the plant on this host: its liveness, asked once it is silent past the
    /// watchdog's budget.
    pub(crate) plant: Option<PlantWatch>,
    /// The newest command read and not yet answered.
    pub(crate) newest: Option<AxleCommand>,
}

impl<'r> UnitLoop<'r> {
    /// The loop of `unit` (index `unit_index`) with its opened ports and stand.
    pub(crate) fn new(
        rig: &'r Rig,
        (unit_index, unit): (usize, &'r Unit),
        options: &DynoOptions,
        ports: UnitPorts,
        backend: StandBackend,
        counters: Counters,
    ) -> Self {
        let started_ns = clock::now_ns();
        UnitLoop {
            rig,
            unit,
            unit_index,
            wake: options.wake,
            inject: options.inject,
            start_timeout_s: options.start_timeout_s,
            ports,
            backend,
            counters,
            lockstep_poll: YieldPoll::for_this_thread(rig.timing.lockstep_yield_us),
            handoff: YieldPoll::never(NoPolling::Realtime),
            started_ns,
            last_tick: None,
            last_fresh_ns: started_ns,
            watchdog_ns: (unit.watchdog_s * 1e9) as u64,
            plant: None,
            newest: None,
        }
    }

    /// Answers commands until the rig ends, the watchdog fires, the stand faults, or a signal.
    pub(crate) fn run(&mut self) -> Result<DynoReport> {
        loop {
            if let Some(signal) = shutdown::requested() {
                let words = move |safe: &SafeState| {
                    format!(
                        "stopped by signal {signal}: stand in safe state ({})",
                        safe.describe()
                    )
                };
                let tick = self.last_tick;
                return Ok(self.leave_safe(tick, unit_status::SAFE_STATE, exit::ABORTED, words));
            }
            self.wait();
            if let Some(c) = self.ports.newest_command()? {
                self.newest = Some(c);
            }
            let now = clock::now_ns();
            let Some(command) = self.take_fresh() else {
                if let Some(report) = self.watch(now)? {
                    return Ok(report);
                }
                continue;
            };
            if self.last_tick.is_none()
                && let Some(report) = self.first_command(&command)
            {
                return Ok(report);
            }
            let rig_state = RigState::from_wire(command.rig_state);
            if rig_state.is_terminal() {
                return Ok(self.rig_ended(&command, rig_state));
            }
            if let Some(report) = self.step_and_answer(&command, now) {
                return Ok(report);
            }
        }
    }

    /// The plant says the rig has ended (`rig_state`, terminal): the stand to its safe state.
    /// Exit 0, except a rig that faulted before this unit answered anything: the plant refused
    /// the handshake (this unit's or another's hello, or a unit that never came), exit 1.
    fn rig_ended(&mut self, command: &AxleCommand, rig_state: RigState) -> DynoReport {
        let refused = self.last_tick.is_none() && rig_state == RigState::Fault;
        let words = |safe: &SafeState| {
            if refused {
                format!(
                    "the plant refused the rig before it ran (a unit's hello refused or missing; \
                     the plant's log says which): stand in safe state ({})",
                    safe.describe()
                )
            } else {
                format!(
                    "rig {} at tick {}: stand in safe state ({})",
                    rig_state.name(),
                    command.tick,
                    safe.describe()
                )
            }
        };
        let code = if refused { exit::FAULT } else { exit::OK };
        let tick = Some(command.tick);
        self.leave_safe(tick, unit_status::SAFE_STATE, code, words)
    }

    /// Stage *wait*: until the plant's next tick, or the watchdog's next check.
    fn wait(&mut self) {
        let now = clock::now_ns();
        let answering = self.last_tick.is_some();
        let slice_ns = if answering {
            self.until_next_look_ns(now).min(50_000_000)
        } else {
            10_000_000
        };
        // Past the watchdog's deadline (a live lockstep plant, asked again at its next check)
        // the event wakes the unit for a command meanwhile: no finer sleep is needed.
        let past_deadline = now >= self.last_fresh_ns + self.watchdog_ns;
        let fine = if answering && !past_deadline {
            fine_ns(self.watchdog_ns)
        } else {
            0
        };
        match self.wake {
            // Lockstep: the next command usually follows the answer within tens of µs.
            UnitWake::Event if answering && self.handoff.again(self.last_fresh_ns) => {}
            // The event's timed wait is only as fine as the kernel's socket timeout (a few ms
            // per wait here): near the watchdog's deadline the unit sleeps in 1 ms steps on the
            // high-resolution clock instead, so the watchdog fires at its budget, not a few
            // wake-ups after it. That only happens when the plant has been silent for most of
            // the budget; a command arriving then is still read on the next step.
            UnitWake::Event if slice_ns < fine => {
                std::thread::sleep(Duration::from_nanos(slice_ns.clamp(50_000, 1_000_000)));
            }
            UnitWake::Event => {
                let timeout = Duration::from_nanos(slice_ns.saturating_sub(fine).max(100_000));
                let _ = self.ports.tick.timed_wait(|_| {}, timeout);
            }
            UnitWake::BusyPoll => {
                // Drain the tick event's socket now and then so it cannot fill up.
                if (self.last_tick.unwrap_or(0) & 0xff) == 0 {
                    let _ = self.ports.tick.try_wait(|_| {});
                }
                core::hint::spin_loop();
            }
        }
    }

    /// How long until the unit must look at the plant again, ns: the watchdog's deadline, or,
    /// past it with a live lockstep plant, its next liveness check.
    fn until_next_look_ns(&self, now: u64) -> u64 {
        let deadline = self.last_fresh_ns + self.watchdog_ns;
        match &self.plant {
            Some(plant) if now >= deadline => plant.next_check_ns().max(now + 100_000) - now,
            _ => deadline.saturating_sub(now),
        }
    }

    /// Stage *take*: the newest command, when it is one this unit has not answered (or the
    /// rig's terminal state). A command of another run than the one this unit shook hands
    /// with is none: the unit never answers it (its watchdog acts on the silence).
    fn take_fresh(&mut self) -> Option<AxleCommand> {
        let c = self.newest?;
        let bound = self.ports.answers.session_id();
        if bound != NO_SESSION && c.session_id != bound {
            self.newest = None;
            return None;
        }
        let fresh = self
            .last_tick
            .is_none_or(|t| c.tick > t || RigState::from_wire(c.rig_state).is_terminal());
        if fresh {
            self.newest = None;
        }
        fresh.then_some(c)
    }

    /// No fresh command at `now` (ns): the watchdog fires once the budget is spent after the
    /// last one; before the first, the unit keeps its connections warm and gives up after its
    /// start timeout.
    fn watch(&mut self, now: u64) -> Result<Option<DynoReport>> {
        let silent_ns = now.saturating_sub(self.last_fresh_ns);
        if self.last_tick.is_some() && silent_ns > self.watchdog_ns {
            let plant_dead = match self.plant_waits(now, silent_ns) {
                Some(true) => return Ok(None),
                Some(false) => self.plant.as_ref().map(|p| p.process.pid),
                None => None,
            };
            let (last_fresh_ns, watchdog_ns) = (self.last_fresh_ns, self.watchdog_ns);
            let words = |safe: &SafeState| {
                // Measured on this unit's own clock: from the last fresh command to the stand
                // in its safe state (for a CAN stand that includes its real ramp).
                let safe_after_s = clock::now_ns().saturating_sub(last_fresh_ns) as f64 * 1e-9;
                let dead = plant_dead.map_or(String::new(), |pid| {
                    format!(" and the plant (pid {pid}) is gone: its iceoryx2 node is dead")
                });
                format!(
                    "watchdog: no fresh command for {:.3} s (budget {:.3} s){dead}; stand \
                     brought to its safe state (torque request 0, {}); safe state reached \
                     {safe_after_s:.3} s after the last fresh command",
                    silent_ns as f64 * 1e-9,
                    watchdog_ns as f64 * 1e-9,
                    safe.describe()
                )
            };
            let status = unit_status::WATCHDOG | unit_status::SAFE_STATE;
            let tick = self.last_tick;
            return Ok(Some(self.leave_safe(tick, status, exit::FAULT, words)));
        }
        if self.last_tick.is_none() {
            self.ports.keep_connections();
            self.learn_session();
            if now.saturating_sub(self.started_ns) as f64 * 1e-9 > self.start_timeout_s {
                bail!(
                    "no command from a plant of rig '{}' within {} s: is `hilrig plant` running with the same prefix?",
                    self.rig.name,
                    self.start_timeout_s
                );
            }
        }
        Ok(None)
    }

    /// Lockstep with a local plant, silent `silent_ns` past the watchdog's budget at `now`:
    /// `Some(true)` while its process lives and it may still be waiting for someone,
    /// `Some(false)` when it is dead; `None` without a plant to ask, or once a live plant has been
    /// silent beyond its lockstep budget.
    fn plant_waits(&mut self, now: u64, silent_ns: u64) -> Option<bool> {
        let plant = self.plant.as_mut()?;
        match plant.alive(now) {
            true if silent_ns <= plant.may_wait_ns => Some(true),
            true => None,
            false => Some(false),
        }
    }

    /// Before the first command: the run's session id from the rig description, once one
    /// came, so even an answer before the first command (leaving on a signal) is this run's.
    fn learn_session(&mut self) {
        if self.ports.answers.session_id() == NO_SESSION
            && let Some(session_id) = self.ports.description().map(|d| d.session_id)
        {
            self.ports.answers.bind(session_id);
        }
    }

    /// The first command: the plant is ticking, and its session is this unit's from now on
    /// (the description's, or the command's when none came). Lockstep stands still between
    /// commands, so the watchdog only needs to catch a dead plant there; a stand that cannot
    /// run in the rig's mode is refused: the report it leaves with.
    fn first_command(&mut self, command: &AxleCommand) -> Option<DynoReport> {
        self.learn_session();
        if self.ports.answers.session_id() == NO_SESSION {
            self.ports.answers.bind(command.session_id);
        }
        let described = self
            .ports
            .description()
            .map(|d| (d.is_lockstep(), d.plant_pid));
        let mode = match described {
            Some((true, _)) => Mode::Lockstep,
            Some((false, _)) => Mode::Realtime,
            None => self.rig.mode,
        };
        if mode == Mode::Lockstep {
            let lockstep_ns = ((self.rig.lockstep_timeout_s + 1.0) * 1e9) as u64;
            let may_wait_ns = self.watchdog_ns.max(lockstep_ns);
            match described {
                // The plant is on this host: its node says whether it lives.
                Some((_, pid)) if pid != 0 && !self.rig.is_remote(self.unit) => {
                    self.plant = Some(PlantWatch::new(pid, may_wait_ns));
                }
                // Through the bridges (or without a description) silence is all there is: the
                // plant may be waiting for another unit up to its lockstep timeout.
                _ => self.watchdog_ns = may_wait_ns,
            }
            self.handoff = self.lockstep_poll;
        }
        let refusal = match self.backend.check_mode(mode) {
            Ok(()) => return None,
            Err(refusal) => refusal,
        };
        let m = self.backend.measurement();
        self.ports
            .answers
            .publish_final(Some(command.tick), unit_status::FAULT, m);
        Some(
            self.counters
                .outcome(refusal.exit_code, refusal.message)
                .with_backend(&self.backend),
        )
    }

    /// Stage *step and answer*: the stand advances one plant period holding `command`
    /// (received at `now`, ns) and its measurement goes back with the command's tick echoed.
    /// A stand fault brings it to its safe state instead: the report it leaves with.
    fn step_and_answer(&mut self, command: &AxleCommand, now: u64) -> Option<DynoReport> {
        let stepped = self.backend.step(
            self.rig.period_s(),
            &to_stand_command(command),
            command.pu_torque_limit_nm,
        );
        let answer = match stepped {
            Ok(answer) => answer,
            Err(fault) => {
                let words = |safe: &SafeState| {
                    format!(
                        "{}; stand brought to its safe state ({})",
                        fault.reason,
                        safe.describe()
                    )
                };
                let status = unit_status::FAULT | unit_status::SAFE_STATE;
                let tick = self.last_tick;
                return Some(self.leave_safe(tick, status, exit::FAULT, words));
            }
        };
        let mut feedback = to_feedback(
            command.tick,
            self.unit_index,
            unit_status::TRACKING,
            command.shaft_speed_setpoint_radps,
            answer.shaft_accel_radps2,
            &answer.measurement,
        );
        feedback.pu_electrical_power_w = answer.pu_electrical_power_w;
        if let Some(inject) = &self.inject {
            inject.apply(&mut feedback, self.unit.torque_limit_nm);
        }
        let before_send = alloc::allocations();
        self.ports.answers.answer(feedback);
        let ipc_allocations = alloc::allocations() - before_send;
        self.last_tick = Some(command.tick);
        self.last_fresh_ns = now;
        self.counters.answered(ipc_allocations);
        None
    }

    /// The one way out: the stand to its safe state, the last answer (answering `tick`, with
    /// `status` saying why), and the report with `exit_code` and the `words` built from the
    /// safe state reached.
    fn leave_safe(
        &mut self,
        tick: Option<u64>,
        status: u32,
        exit_code: i32,
        words: impl FnOnce(&SafeState) -> String,
    ) -> DynoReport {
        let safe = self.backend.safe_state(self.unit.safe_ramp_radps2);
        let message = words(&safe);
        let m = self.backend.measurement();
        self.ports.answers.publish_final(tick, status, m);
        self.counters
            .outcome(exit_code, message)
            .with_backend(&self.backend)
    }
}

/// What the stand is asked for by a command.
fn to_stand_command(c: &AxleCommand) -> StandCommand {
    // A controlled stop asks no torque of the power unit, whatever the command carries.
    let torque_allowed = RigState::from_wire(c.rig_state) == RigState::Running;
    StandCommand {
        shaft_speed_setpoint_radps: c.shaft_speed_setpoint_radps,
        shaft_accel_setpoint_radps2: c.shaft_accel_setpoint_radps2,
        dyno_mode: if c.dyno_mode == dyno_mode::TORQUE {
            DynoMode::Torque
        } else {
            DynoMode::Speed
        },
        dyno_torque_setpoint_nm: c.dyno_torque_setpoint_nm,
        pedal: if torque_allowed { c.pedal } else { 0.0 },
        regen: if torque_allowed { c.regen } else { 0.0 },
    }
}

/// The last stretch before the watchdog's deadline that is slept on the high-resolution clock,
/// ns: a quarter of the budget, at most 20 ms (a unit answering every tick never gets there).
fn fine_ns(watchdog_ns: u64) -> u64 {
    (watchdog_ns / 4).min(20_000_000)
}
