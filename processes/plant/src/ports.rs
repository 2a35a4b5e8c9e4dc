//! The plant's iceoryx2 ports, created once before the first tick, and the waits around them.
//!
//! The hard-timed data goes through blackboards (see `hilrig_ipc_schema::services`): the tick
//! writes each axle's setpoint in place and reads each unit's newest answer in place — no loan,
//! no allocation. Everything for loggers goes to the fan-out thread ([`crate::fanout`]).

use crate::fanout::{ControlFlags, Fanout, Out};
use crate::finish::Ending;
use anyhow::{Result, anyhow};
use hilrig_config::{Mode, Rig};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, AxleInfo, Blackboard, ENTRY_KEY, FixedStr, Ipc, LoggerProgress,
    MAX_AXLES, MAX_UNITS, OpenErrorKind, PlantEnergy, PlantState, PlantTiming, RigDescription,
    RigEvent, RigServices, RigState, RigStatus, SCHEMA_VERSION, UnitHello, control_command,
    rig_mode,
};
use hilrig_plant_core::session::{AnswerGate, Seen};
use hilrig_runtime::exit::Failure;
use hilrig_runtime::handoff::YieldPoll;
use hilrig_runtime::process_watch::ProcessWatch;
use hilrig_runtime::{alloc, clock, shutdown};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::reader::EntryHandle;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::writer::EntryHandleMut;
use std::time::Duration;

/// A unit's answer blackboard, opened once the unit said hello (it creates it before).
/// Why a lockstep wait ended without every answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum AwaitTimeout {
    /// These units (bit i = unit index i) did not answer in time.
    Units(u32),
    /// The logger the plant waits for fell more than its window behind.
    Logger,
}

struct Answer {
    _service: Blackboard,
    entry: EntryHandle<Ipc, u64, AxleFeedback>,
}

/// How a lockstep wait ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Handoff {
    /// Everything was there, or came while the plant polled.
    Awake,
    /// The plant slept on its wake event at least once.
    Slept,
}

pub(crate) struct Ports {
    /// Per axle: the setpoint blackboard (kept alive) and its entry.
    _setpoint_services: Vec<Blackboard>,
    setpoints: Vec<EntryHandleMut<Ipc, u64, AxleCommand>>,
    /// Per unit, from the handshake on.
    answers: Vec<Option<Answer>>,
    /// Per unit, its hello subscriber; `None` for a virtual unit (the plant runs it).
    hellos: Vec<Option<Subscriber<Ipc, UnitHello, ()>>>,
    progress: Subscriber<Ipc, LoggerProgress, ()>,
    tick: Notifier<Ipc>,
    wake: Listener<Ipc>,
    fanout: Fanout,
    /// Lockstep: the fan-out queue never drops, the tick waits for room instead.
    lossless: bool,
    /// This run's session id: stamped on every command, required of every answer.
    session_id: u64,
    /// Per unit: tells a new answer of this run from the last one seen and from a foreign write.
    gates: [AnswerGate; MAX_UNITS],
    /// Newest answer of this run per unit and whether it arrived since the last read.
    latest: [AxleFeedback; MAX_UNITS],
    fresh: [bool; MAX_UNITS],
    /// Process id each unit gave in its hello (0 before it).
    hello_pids: [u32; MAX_UNITS],
    /// The logger the plant waits for, watched from its first progress on (`None` before it).
    logger: Option<ProcessWatch>,
    /// Last command per axle (for the terminal command).
    last_commands: [AxleCommand; MAX_AXLES],
    fault_count: u32,
    /// Samples loaned from iceoryx2 publishers on the hard-timed path so far: none since the
    /// data path uses blackboards; kept as evidence.
    pub(crate) loans: u64,
    /// Heap allocations made inside iceoryx2 calls on the hard-timed path so far (the tick
    /// event's notify may allocate when its listeners change); counted so the loop can prove
    /// that it allocates nothing itself.
    pub(crate) ipc_allocations: u64,
}

fn describe(rig: &Rig, mode: Mode, session_id: u64) -> RigDescription {
    let mut d = RigDescription {
        rig_name: FixedStr::new_truncated(&rig.name),
        schema_version: SCHEMA_VERSION,
        mode: match mode {
            Mode::Lockstep => rig_mode::LOCKSTEP,
            Mode::Realtime => rig_mode::REALTIME,
        },
        config_hash: rig.source.hash,
        session_id,
        rate_hz: rig.rate_hz,
        plant_pid: std::process::id(),
        axle_count: rig.axles.len() as u32,
        axles: [AxleInfo::default(); MAX_AXLES],
    };
    for (i, (axle, params)) in rig.axles.iter().zip(&rig.vehicle.axles).enumerate() {
        d.axles[i] = AxleInfo {
            axle_id: FixedStr::new_truncated(&axle.id),
            unit_id: axle
                .unit
                .map(|u| FixedStr::new_truncated(&rig.units[u].id))
                .unwrap_or_default(),
            gear_ratio: params.gear_ratio,
            wheel_radius_m: params.wheel_radius_m,
        };
    }
    d
}

impl Ports {
    /// Creates every port and starts the fan-out thread, which publishes the rig description
    /// of the run `session_id`.
    pub(crate) fn open(node: &Node<Ipc>, rig: &Rig, mode: Mode, session_id: u64) -> Result<Ports> {
        let services = RigServices::new(node, &rig.name);
        // The setpoint blackboards first: a second plant fails here, before touching anything.
        let mut setpoint_services = Vec::with_capacity(rig.axles.len());
        let mut setpoints = Vec::with_capacity(rig.axles.len());
        for axle in &rig.axles {
            let service = hilrig_runtime::node::create_reclaiming(node, || {
                services.create_axle_setpoint(&axle.id)
            })
            .map_err(|e| {
                if e.kind == OpenErrorKind::Exists {
                    anyhow!(Failure::fault(format!(
                        "another plant is already running for rig '{}' (it writes '{}'); stop \
                         it first or give this rig another name",
                        rig.name, e.service
                    )))
                } else {
                    anyhow!(e)
                }
            })?;
            let writer = service
                .writer_builder()
                .create()
                .map_err(|e| anyhow!("cannot write the setpoint of axle '{}': {e:?}", axle.id))?;
            setpoints.push(
                writer
                    .entry::<AxleCommand>(&ENTRY_KEY)
                    .map_err(|e| anyhow!("setpoint entry of axle '{}': {e:?}", axle.id))?,
            );
            setpoint_services.push(service);
        }
        let mut hellos = Vec::with_capacity(rig.units.len());
        for unit in &rig.units {
            if unit.is_virtual() {
                hellos.push(None);
                continue;
            }
            hellos.push(Some(
                services
                    .unit_hello(&unit.id)?
                    .subscriber_builder()
                    .buffer_size(4)
                    .create()
                    .map_err(|e| {
                        anyhow!("cannot subscribe to hello of unit '{}': {e:?}", unit.id)
                    })?,
            ));
        }
        let progress = services
            .logger_progress()?
            .subscriber_builder()
            .buffer_size(64)
            .create()
            .map_err(|e| anyhow!("cannot subscribe to logger progress: {e:?}"))?;
        let tick = services
            .tick_event()?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow!("cannot create the tick notifier: {e:?}"))?;
        let wake = services
            .plant_wake_event()?
            .listener_builder()
            .create()
            .map_err(|e| anyhow!("cannot create the plant wake listener: {e:?}"))?;
        let fanout = Fanout::start(rig, describe(rig, mode, session_id))?;
        Ok(Ports {
            _setpoint_services: setpoint_services,
            setpoints,
            answers: (0..rig.units.len()).map(|_| None).collect(),
            hellos,
            progress,
            tick,
            wake,
            fanout,
            lossless: mode == Mode::Lockstep,
            session_id,
            gates: [AnswerGate::new(session_id); MAX_UNITS],
            latest: [AxleFeedback::default(); MAX_UNITS],
            fresh: [false; MAX_UNITS],
            hello_pids: [0; MAX_UNITS],
            logger: None,
            last_commands: [AxleCommand::default(); MAX_AXLES],
            fault_count: 0,
            loans: 0,
            ipc_allocations: 0,
        })
    }

    /// Publishes a state change and prints it (not on the hard-timed path: only at changes).
    /// Publishes a state change (the fan-out thread prints it). No allocation.
    pub(crate) fn set_status(&mut self, state: RigState, tick: u64, time_s: f64, reason: &str) {
        if state == RigState::Fault {
            self.fault_count += 1;
        }
        self.fanout.push(
            Out::Status(RigStatus {
                state: state.to_wire(),
                fault_count: self.fault_count,
                tick,
                time_s,
                reason: FixedStr::new_truncated(reason),
            }),
            true,
        );
    }

    /// Publishes a supervision event (the fan-out thread prints it). Never dropped: events
    /// are rare and each one matters.
    pub(crate) fn send_event(&mut self, event: RigEvent) {
        self.fanout.push(Out::Event(event), true);
    }

    /// Stop requests from the control service.
    pub(crate) fn control(&self) -> &ControlFlags {
        &self.fanout.control
    }

    pub(crate) fn await_hellos(
        &mut self,
        node: &Node<Ipc>,
        rig: &Rig,
        timeout_s: f64,
    ) -> Result<(), Ending> {
        let deadline = clock::now_ns() + (timeout_s * 1e9) as u64;
        let mut said = vec![false; rig.units.len()];
        loop {
            for (ui, unit) in rig.units.iter().enumerate() {
                let Some(hellos) = &self.hellos[ui] else {
                    continue;
                };
                while let Ok(Some(hello)) = hellos.receive() {
                    if hello.schema_version != SCHEMA_VERSION {
                        return Err(format!(
                            "unit '{}' (pid {}) speaks schema v{}, this plant v{}: rebuild both \
                             from the same hilrig version",
                            unit.id, hello.pid, hello.schema_version, SCHEMA_VERSION
                        )
                        .into());
                    }
                    if hello.config_hash != rig.source.hash {
                        return Err(format!(
                            "unit '{}' (pid {}) loaded a different rig config (hash {:016x}, \
                             plant {:016x} from {}): start every process with the same file",
                            unit.id,
                            hello.pid,
                            hello.config_hash,
                            rig.source.hash,
                            rig.source.label
                        )
                        .into());
                    }
                    if hello.unit_id.as_str() != unit.id {
                        return Err(format!(
                            "hello on unit '{}''s service names unit '{}'",
                            unit.id,
                            hello.unit_id.as_str()
                        )
                        .into());
                    }
                    said[ui] = true;
                    self.hello_pids[ui] = hello.pid;
                }
                // The unit creates its answer blackboard before it says hello.
                if said[ui] && self.answers[ui].is_none() {
                    let axle_id = &rig.axles[unit.axle].id;
                    let services = RigServices::new(node, &rig.name);
                    match services.open_axle_answer(axle_id) {
                        Ok(service) => {
                            let entry = service
                                .reader_builder()
                                .create()
                                .map_err(|e| {
                                    format!("cannot read unit '{}''s answers: {e:?}", unit.id)
                                })?
                                .entry::<AxleFeedback>(&ENTRY_KEY)
                                .map_err(|e| {
                                    format!("unit '{}''s answer blackboard: {e:?}", unit.id)
                                })?;
                            self.answers[ui] = Some(Answer {
                                _service: service,
                                entry,
                            });
                        }
                        Err(e) if e.kind == OpenErrorKind::Missing => {}
                        Err(e) => return Err(e.to_string().into()),
                    }
                }
            }
            if self
                .answers
                .iter()
                .zip(&self.hellos)
                .all(|(answer, hello)| answer.is_some() || hello.is_none())
            {
                return Ok(());
            }
            if let Some(reason) = self.stop_before_running("waiting for every unit's hello") {
                return Err(Ending::refused(RigState::Stopped, reason));
            }
            if shutdown::requested().is_some() {
                return Err("stopped by a signal while waiting for units"
                    .to_string()
                    .into());
            }
            if clock::now_ns() > deadline {
                let missing: Vec<&str> = rig
                    .units
                    .iter()
                    .zip(&said)
                    .filter(|(u, s)| !**s && !u.is_virtual())
                    .map(|(u, _)| u.id.as_str())
                    .collect();
                return Err(format!(
                    "no hello within {timeout_s} s from unit(s): {} (start `hilrig dyno CONFIG --unit ID` for each)",
                    missing.join(", ")
                )
                .into());
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// A stop or e-stop that arrived before the first tick, over the control service or as
    /// [`shutdown::ESTOP_SIGNAL`]: the reason the rig ends with (`doing`: what the plant was
    /// doing). Nothing moves before the first tick, so either ends the run at once.
    pub(crate) fn stop_before_running(&self, doing: &str) -> Option<String> {
        if let Some(pid) = shutdown::take_estop() {
            return Some(format!(
                "e-stop by signal {} (pid {pid}) while {doing}",
                shutdown::ESTOP_SIGNAL_NAME
            ));
        }
        let (command, pid) = self.control().take()?;
        let what = if command == control_command::ESTOP {
            "e-stop"
        } else {
            "stop"
        };
        Some(format!(
            "{what} requested over the control service (pid {pid}) while {doing}"
        ))
    }

    /// Waits until a logger has reported in.
    /// Whether unit `ui`'s process (the pid of its hello) still runs.
    ///
    /// A remote unit's process is on another host: here, its stand-in is this host's bridge,
    /// and the unit is taken to run while the bridge does (the bridge ends when it loses it).
    pub(crate) fn unit_alive(&self, rig: &Rig, ui: usize) -> bool {
        let pid = self.hello_pids[ui];
        let unit = &rig.units[ui];
        if unit.is_virtual() {
            return true;
        }
        if rig.is_remote(unit) {
            return pid == 0 || hilrig_runtime::node::is_any_alive("bridge-up").unwrap_or(true);
        }
        pid == 0
            || hilrig_runtime::node::is_alive(&format!("dyno-{}", unit.id), pid).unwrap_or(true)
    }

    /// Whether the logger the plant waits for still runs, with its pid; true while unknown. One
    /// `poll` on its pidfd: no allocation, fit for the tick loop.
    pub(crate) fn logger_alive(&self) -> (bool, u32) {
        self.logger
            .as_ref()
            .map_or((true, 0), |w| (w.alive(), w.pid))
    }

    /// The pid unit `ui` gave in its hello.
    pub(crate) fn unit_pid(&self, ui: usize) -> u32 {
        self.hello_pids[ui]
    }

    /// Forgets unit `ui` (its process died before the rig ran): drops the plant's reader of
    /// its answers, so the dead process's services can go and a restarted one create them.
    pub(crate) fn forget_unit(&mut self, ui: usize) {
        self.answers[ui] = None;
        self.hello_pids[ui] = 0;
        self.fresh[ui] = false;
        self.latest[ui] = AxleFeedback::default();
        self.gates[ui].forget();
    }

    pub(crate) fn await_logger(&mut self, timeout_s: f64) -> Result<(), String> {
        let deadline = clock::now_ns() + (timeout_s * 1e9) as u64;
        loop {
            if let Ok(Some(p)) = self.progress.receive() {
                self.logger = Some(ProcessWatch::open(p.pid));
                return Ok(());
            }
            if shutdown::requested().is_some() {
                return Err("stopped by a signal while waiting for the logger".to_string());
            }
            if clock::now_ns() > deadline {
                return Err(format!("no logger attached within {timeout_s} s"));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Reads unit `ui`'s answer blackboard; a new answer (new publication time) of this run
    /// is fresh. A new write of another session is foreign: counted, never taken.
    fn poll_feedback(&mut self, ui: usize) {
        if let Some(answer) = &self.answers[ui] {
            let value = *answer.entry.get();
            if self.gates[ui].look(&value) == Seen::Own {
                self.latest[ui] = value;
                self.fresh[ui] = true;
            }
        }
    }

    /// Foreign writes seen on unit `ui`'s answer blackboard so far.
    pub(crate) fn foreign_answers(&self, ui: usize) -> u64 {
        self.gates[ui].foreign()
    }

    /// Copies unit `ui`'s newest feedback into `out`; true if any arrived since the last read.
    pub(crate) fn read_feedback(&mut self, ui: usize, out: &mut AxleFeedback) -> bool {
        self.poll_feedback(ui);
        let fresh = self.fresh[ui];
        if fresh {
            *out = self.latest[ui];
        }
        self.fresh[ui] = false;
        fresh
    }

    /// Lockstep: blocks until every unit marked `live` has written an answer since the last
    /// read (and, with a logger to wait for, until the logger is within its window). Polls
    /// within `poll`'s budget, then sleeps on the wake event; says which ended it. Returns
    /// early on a termination request (the loop handles it). No allocation: a timeout says who
    /// in a bit mask.
    pub(crate) fn await_answers(
        &mut self,
        live: &[bool],
        timeout_ns: u64,
        poll: &YieldPoll,
        mut logger: Option<(&mut u64, u64, u64)>,
    ) -> Result<Handoff, AwaitTimeout> {
        let start = clock::now_ns();
        let mut slept = false;
        loop {
            // A unit writes exactly one answer per command (or its last one, when it leaves):
            // any fresh write of this run is its answer, and the tick judges whether it is a
            // good one. A foreign write is no answer: the wait goes on for the unit's own.
            let mut all = true;
            let mut missing: u32 = 0;
            for (ui, &is_live) in live.iter().enumerate() {
                self.poll_feedback(ui);
                if is_live && !self.fresh[ui] {
                    all = false;
                    missing |= 1 << ui;
                }
            }
            let mut logger_behind = false;
            if let Some((logger_tick, next_tick, window)) = logger.as_mut() {
                while let Ok(Some(p)) = self.progress.receive() {
                    if p.last_tick != u64::MAX
                        && (**logger_tick == u64::MAX || p.last_tick > **logger_tick)
                    {
                        **logger_tick = p.last_tick;
                    }
                }
                let ahead = if **logger_tick == u64::MAX {
                    *next_tick
                } else {
                    next_tick.saturating_sub(**logger_tick)
                };
                if ahead > *window {
                    all = false;
                    logger_behind = true;
                }
            }
            if all || shutdown::requested().is_some() {
                return Ok(if slept {
                    Handoff::Slept
                } else {
                    Handoff::Awake
                });
            }
            let waited = clock::now_ns().saturating_sub(start);
            if waited > timeout_ns {
                return Err(if missing != 0 {
                    AwaitTimeout::Units(missing)
                } else {
                    debug_assert!(logger_behind);
                    AwaitTimeout::Logger
                });
            }
            if poll.again(start) {
                continue;
            }
            let slice = Duration::from_nanos((timeout_ns - waited).min(50_000_000));
            slept = true;
            let _ = self.wake.timed_wait(|_| {}, slice);
        }
    }

    /// Writes axle `axle`'s command, stamped with this run's session id, and queues it for
    /// loggers.
    pub(crate) fn send_command(&mut self, axle: usize, command: &AxleCommand) {
        let command = AxleCommand {
            session_id: self.session_id,
            ..*command
        };
        self.last_commands[axle] = command;
        self.setpoints[axle].update_with_copy(command);
        self.fanout
            .push(Out::Command(axle as u8, command), self.lossless);
    }

    /// Queues the answer of unit `ui` that tick `tick` consumed, for loggers.
    pub(crate) fn record_feedback(&mut self, ui: usize, feedback: &AxleFeedback, tick: u64) {
        let mut f = *feedback;
        f.consumed_tick = tick;
        self.fanout.push(Out::Feedback(ui as u8, f), self.lossless);
    }

    /// Queues the vehicle state for loggers.
    pub(crate) fn send_state(&mut self, state: &PlantState) {
        self.fanout.push(Out::State(*state), self.lossless);
    }

    /// Queues the DC circuit's tick for loggers.
    pub(crate) fn send_energy(&mut self, energy: &PlantEnergy) {
        self.fanout.push(Out::Energy(*energy), self.lossless);
    }

    /// Queues live timing for loggers.
    pub(crate) fn send_timing(&mut self, timing: &PlantTiming) {
        self.fanout.push(Out::Timing(*timing), self.lossless);
    }

    /// Items for loggers dropped because the fan-out queue was full (realtime only).
    pub(crate) fn fanout_dropped(&self) -> u64 {
        self.fanout.dropped
    }

    /// Wakes the units: their setpoints are written.
    pub(crate) fn notify_tick(&mut self) {
        let before = alloc::allocations();
        let _ = self.tick.notify();
        self.ipc_allocations += alloc::allocations() - before;
    }

    /// Sets up every connection now, so the first ticks do not pay for it: called after the
    /// handshake, before the clock starts.
    pub(crate) fn prime(&self) {
        // The tick notifier connects to the units' listeners lazily, on its first notify, and
        // that allocates: connect now, the units are listening since before their hello.
        let _ = self.tick.update_connections();
        let _ = self.progress.update_connections();
        for h in self.hellos.iter().flatten() {
            let _ = h.update_connections();
        }
    }

    /// Tells every unit the rig has ended: torque request 0, terminal rig state, setpoint held
    /// at the last value (each unit ramps its dyno down within its own limits).
    pub(crate) fn publish_terminal(&mut self, rig: &Rig, state: RigState, tick: u64, time_s: f64) {
        for ai in 0..rig.axles.len() {
            let mut c = self.last_commands[ai];
            c.session_id = self.session_id;
            c.tick = tick;
            c.time_s = time_s;
            c.rig_state = state.to_wire();
            c.axle_index = ai as u32;
            c.pedal = 0.0;
            c.regen = 0.0;
            c.shaft_accel_setpoint_radps2 = 0.0;
            self.setpoints[ai].update_with_copy(c);
            self.fanout.push(Out::Command(ai as u8, c), true);
        }
        self.notify_tick();
    }

    /// Publishes what is queued for loggers and closes the fan-out thread.
    pub(crate) fn finish(self) {
        self.fanout.finish();
    }
}
