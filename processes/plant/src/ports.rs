//! The plant's iceoryx2 ports, created once before the first tick, and the waits around them.
//!
//! The hard-timed data goes through blackboards (see `hilrig_ipc_schema::services`): the tick
//! writes each axle's setpoint in place and reads each unit's newest answer in place — no loan,
//! no allocation. Everything for loggers goes to the fan-out thread ([`crate::fanout`]).

use crate::fanout::{Fanout, Out};
use anyhow::{Result, anyhow};
use hilrig_config::{Mode, Rig};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, AxleInfo, Blackboard, ENTRY_KEY, FixedStr, Ipc, LoggerProgress,
    MAX_AXLES, MAX_UNITS, OpenErrorKind, PlantState, PlantTiming, RigDescription, RigServices,
    RigState, RigStatus, SCHEMA_VERSION, UnitHello, unit_status,
};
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
struct Answer {
    _service: Blackboard,
    entry: EntryHandle<Ipc, u64, AxleFeedback>,
}

pub(crate) struct Ports {
    rig_name: String,
    /// Per axle: the setpoint blackboard (kept alive) and its entry.
    _setpoint_services: Vec<Blackboard>,
    setpoints: Vec<EntryHandleMut<Ipc, u64, AxleCommand>>,
    /// Per unit, from the handshake on.
    answers: Vec<Option<Answer>>,
    hellos: Vec<Subscriber<Ipc, UnitHello, ()>>,
    progress: Subscriber<Ipc, LoggerProgress, ()>,
    tick: Notifier<Ipc>,
    wake: Listener<Ipc>,
    fanout: Fanout,
    /// Lockstep: the fan-out queue never drops, the tick waits for room instead.
    lossless: bool,
    /// Newest answer per unit and whether it arrived since the last read.
    latest: [AxleFeedback; MAX_UNITS],
    fresh: [bool; MAX_UNITS],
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

fn describe(rig: &Rig, mode: Mode) -> RigDescription {
    let mut d = RigDescription {
        rig_name: FixedStr::new_truncated(&rig.name),
        schema_version: SCHEMA_VERSION,
        mode: match mode {
            Mode::Lockstep => 0,
            Mode::Realtime => 1,
        },
        config_hash: rig.source.hash,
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
    /// Creates every port and starts the fan-out thread, which publishes the rig description.
    pub(crate) fn open(node: &Node<Ipc>, rig: &Rig, mode: Mode) -> Result<Ports> {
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
                    anyhow!(
                        "another plant is already running for rig '{}' (it writes '{}'); stop \
                         it first or give this rig another name",
                        rig.name,
                        e.service
                    )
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
            hellos.push(
                services
                    .unit_hello(&unit.id)?
                    .subscriber_builder()
                    .buffer_size(4)
                    .create()
                    .map_err(|e| {
                        anyhow!("cannot subscribe to hello of unit '{}': {e:?}", unit.id)
                    })?,
            );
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
        let fanout = Fanout::start(rig, describe(rig, mode))?;
        Ok(Ports {
            rig_name: rig.name.clone(),
            _setpoint_services: setpoint_services,
            setpoints,
            answers: (0..rig.units.len()).map(|_| None).collect(),
            hellos,
            progress,
            tick,
            wake,
            fanout,
            lossless: mode == Mode::Lockstep,
            latest: [AxleFeedback::default(); MAX_UNITS],
            fresh: [false; MAX_UNITS],
            last_commands: [AxleCommand::default(); MAX_AXLES],
            fault_count: 0,
            loans: 0,
            ipc_allocations: 0,
        })
    }

    /// Publishes a state change and prints it (not on the hard-timed path: only at changes).
    pub(crate) fn set_status(&mut self, state: RigState, tick: u64, time_s: f64, reason: &str) {
        if state == RigState::Fault {
            self.fault_count += 1;
        }
        eprintln!(
            "plant[{}]: {} at tick {tick} (t = {time_s:.3} s): {reason}",
            self.rig_name,
            state.name()
        );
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

    /// Waits until every unit has said hello with our schema version and config hash.
    /// Opens each unit's answer blackboard as it says hello.
    pub(crate) fn await_hellos(
        &mut self,
        node: &Node<Ipc>,
        rig: &Rig,
        timeout_s: f64,
    ) -> Result<(), String> {
        let deadline = clock::now_ns() + (timeout_s * 1e9) as u64;
        let mut said = vec![false; rig.units.len()];
        loop {
            for (ui, unit) in rig.units.iter().enumerate() {
                while let Ok(Some(hello)) = self.hellos[ui].receive() {
                    if hello.schema_version != SCHEMA_VERSION {
                        return Err(format!(
                            "unit '{}' (pid {}) speaks schema v{}, this plant v{}: rebuild both \
                             from the same hilrig version",
                            unit.id, hello.pid, hello.schema_version, SCHEMA_VERSION
                        ));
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
                        ));
                    }
                    if hello.unit_id.as_str() != unit.id {
                        return Err(format!(
                            "hello on unit '{}''s service names unit '{}'",
                            unit.id,
                            hello.unit_id.as_str()
                        ));
                    }
                    said[ui] = true;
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
                        Err(e) => return Err(e.to_string()),
                    }
                }
            }
            if self.answers.iter().all(Option::is_some) {
                return Ok(());
            }
            if shutdown::requested().is_some() {
                return Err("stopped by a signal while waiting for units".to_string());
            }
            if clock::now_ns() > deadline {
                let missing: Vec<&str> = rig
                    .units
                    .iter()
                    .zip(&said)
                    .filter(|(_, s)| !**s)
                    .map(|(u, _)| u.id.as_str())
                    .collect();
                return Err(format!(
                    "no hello within {timeout_s} s from unit(s): {} (start `hilrig dyno CONFIG --unit ID` for each)",
                    missing.join(", ")
                ));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Waits until a logger has reported in.
    pub(crate) fn await_logger(&mut self, timeout_s: f64) -> Result<(), String> {
        let deadline = clock::now_ns() + (timeout_s * 1e9) as u64;
        loop {
            if let Ok(Some(_)) = self.progress.receive() {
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

    /// Reads unit `ui`'s answer blackboard; a new answer (new publication time) is fresh.
    fn poll_feedback(&mut self, ui: usize) {
        if let Some(answer) = &self.answers[ui] {
            let value = *answer.entry.get();
            if value.answered_ns != self.latest[ui].answered_ns {
                self.latest[ui] = value;
                self.fresh[ui] = true;
            }
        }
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

    /// Lockstep: blocks until every unit has answered `tick` (and, with a logger to wait for,
    /// until the logger is within its window). Returns early on a termination request (the
    /// loop handles it); an error names the unit that did not answer in time.
    pub(crate) fn await_answers(
        &mut self,
        rig: &Rig,
        tick: u64,
        timeout_ns: u64,
        mut logger: Option<(&mut u64, u64, u64)>,
    ) -> Result<(), String> {
        let start = clock::now_ns();
        loop {
            let mut all = true;
            for ui in 0..rig.units.len() {
                self.poll_feedback(ui);
                if self.fresh[ui] && self.latest[ui].status & unit_status::ENDED != 0 {
                    // The unit gave up (fault, watchdog): no answer to wait for.
                    return Ok(());
                }
                if self.latest[ui].tick_echo != tick || !self.fresh[ui] {
                    all = false;
                }
            }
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
                }
            }
            if all || shutdown::requested().is_some() {
                return Ok(());
            }
            let waited = clock::now_ns().saturating_sub(start);
            if waited > timeout_ns {
                let late: Vec<&str> = rig
                    .units
                    .iter()
                    .enumerate()
                    .filter(|(ui, _)| self.latest[*ui].tick_echo != tick || !self.fresh[*ui])
                    .map(|(_, u)| u.id.as_str())
                    .collect();
                return Err(if late.is_empty() {
                    format!(
                        "the logger fell more than its window behind for {:.1} s",
                        rig.lockstep_timeout_s
                    )
                } else {
                    format!(
                        "unit(s) {} did not answer tick {tick} within {} s (lockstep timeout)",
                        late.join(", "),
                        rig.lockstep_timeout_s
                    )
                });
            }
            let slice = Duration::from_nanos((timeout_ns - waited).min(50_000_000));
            let _ = self.wake.timed_wait(|_| {}, slice);
        }
    }

    /// Writes axle `axle`'s setpoint and queues the command for loggers.
    pub(crate) fn send_command(&mut self, axle: usize, command: &AxleCommand) {
        self.last_commands[axle] = *command;
        self.setpoints[axle].update_with_copy(*command);
        self.fanout
            .push(Out::Command(axle as u8, *command), self.lossless);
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
        let n = alloc::allocations() - before;
        if n > 0 {
            eprintln!(
                "DEBUG notify allocated {n} at loans {} t={}",
                self.ipc_allocations,
                clock::now_ns()
            );
        }
        self.ipc_allocations += n;
    }

    /// Sets up every connection now, so the first ticks do not pay for it: called after the
    /// handshake, before the clock starts.
    pub(crate) fn prime(&self) {
        // The tick notifier connects to the units' listeners lazily, on its first notify, and
        // that allocates: connect now, the units are listening since before their hello.
        let _ = self.tick.update_connections();
        let _ = self.progress.update_connections();
        for h in &self.hellos {
            let _ = h.update_connections();
        }
    }

    /// Tells every unit the rig has ended: torque request 0, terminal rig state, setpoint held
    /// at the last value (each unit ramps its dyno down within its own limits).
    pub(crate) fn publish_terminal(&mut self, rig: &Rig, state: RigState, tick: u64, time_s: f64) {
        for ai in 0..rig.axles.len() {
            let mut c = self.last_commands[ai];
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
