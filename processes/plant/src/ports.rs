//! The plant's iceoryx2 ports, created once before the first tick, and the waits around them.

use anyhow::{Context, Result, anyhow};
use hilrig_config::{Mode, Rig};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, AxleInfo, FixedStr, Ipc, LoggerProgress, MAX_AXLES, MAX_UNITS,
    PlantState, PlantTiming, RigDescription, RigServices, RigState, RigStatus, SCHEMA_VERSION,
    UnitHello,
};
use hilrig_runtime::{alloc, clock, shutdown};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use std::time::Duration;

pub(crate) struct Ports {
    rig_name: String,
    description: Publisher<Ipc, RigDescription, ()>,
    status: Publisher<Ipc, RigStatus, ()>,
    state: Publisher<Ipc, PlantState, ()>,
    timing: Publisher<Ipc, PlantTiming, ()>,
    commands: Vec<Publisher<Ipc, AxleCommand, ()>>,
    feedback: Vec<Subscriber<Ipc, AxleFeedback, ()>>,
    hellos: Vec<Subscriber<Ipc, UnitHello, ()>>,
    progress: Subscriber<Ipc, LoggerProgress, ()>,
    tick: Notifier<Ipc>,
    wake: Listener<Ipc>,
    /// Newest feedback per unit and whether it arrived since the last read.
    latest: [AxleFeedback; MAX_UNITS],
    fresh: [bool; MAX_UNITS],
    /// Last command per axle (for the terminal command).
    last_commands: [AxleCommand; MAX_AXLES],
    fault_count: u32,
    /// Samples loaned from iceoryx2 publishers so far.
    pub(crate) loans: u64,
    /// Heap allocations made inside iceoryx2's send and notify calls so far (0.10 allocates an
    /// `Arc` per loaned sample, and now and then more when connections change); counted so the
    /// loop can prove that it allocates nothing itself.
    pub(crate) ipc_allocations: u64,
}

fn publisher_error(rig: &str, service: &str, e: impl std::fmt::Debug) -> anyhow::Error {
    let text = format!("{e:?}");
    if text.contains("ExceedsMaxSupportedPublishers") {
        anyhow!(
            "another plant is already running for rig '{rig}' (it owns '{service}'); stop it \
             first or give this rig another name"
        )
    } else {
        anyhow!("cannot publish on '{service}': {text}")
    }
}

impl Ports {
    pub(crate) fn open(node: &Node<Ipc>, rig: &Rig) -> Result<Ports> {
        let services = RigServices::new(node, &rig.name);
        let name = |tail: &str| services.service_name(tail);
        // The command publishers first: a second plant fails here, before touching anything.
        let mut commands = Vec::with_capacity(rig.axles.len());
        for axle in &rig.axles {
            let service = services.axle_command(&axle.id)?;
            commands.push(service.publisher_builder().create().map_err(|e| {
                publisher_error(&rig.name, &name(&format!("axle/{}/command", axle.id)), e)
            })?);
        }
        let description = services
            .rig_description()?
            .publisher_builder()
            .create()
            .map_err(|e| publisher_error(&rig.name, &name("rig"), e))?;
        let status = services
            .status()?
            .publisher_builder()
            .create()
            .map_err(|e| publisher_error(&rig.name, &name("status"), e))?;
        let state = services
            .plant_state()?
            .publisher_builder()
            .create()
            .map_err(|e| publisher_error(&rig.name, &name("plant/state"), e))?;
        let timing = services
            .plant_timing()?
            .publisher_builder()
            .create()
            .map_err(|e| publisher_error(&rig.name, &name("plant/timing"), e))?;
        let mut feedback = Vec::with_capacity(rig.units.len());
        let mut hellos = Vec::with_capacity(rig.units.len());
        for unit in &rig.units {
            let axle_id = &rig.axles[unit.axle].id;
            feedback.push(
                services
                    .axle_feedback(axle_id)?
                    .subscriber_builder()
                    .buffer_size(16)
                    .create()
                    .map_err(|e| {
                        anyhow!("cannot subscribe to feedback of axle '{axle_id}': {e:?}")
                    })?,
            );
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
        Ok(Ports {
            rig_name: rig.name.clone(),
            description,
            status,
            state,
            timing,
            commands,
            feedback,
            hellos,
            progress,
            tick,
            wake,
            latest: [AxleFeedback::default(); MAX_UNITS],
            fresh: [false; MAX_UNITS],
            last_commands: [AxleCommand::default(); MAX_AXLES],
            fault_count: 0,
            loans: 0,
            ipc_allocations: 0,
        })
    }

    pub(crate) fn publish_description(&self, rig: &Rig, mode: Mode) -> Result<()> {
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
        self.description
            .send_copy(d)
            .map_err(|e| anyhow!("cannot publish the rig description: {e:?}"))
            .map(|_| ())
            .context("rig description")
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
        let _ = self.status.send_copy(RigStatus {
            state: state.to_wire(),
            fault_count: self.fault_count,
            tick,
            time_s,
            reason: FixedStr::new_truncated(reason),
        });
    }

    /// Waits until every unit has said hello with our schema version and config hash.
    pub(crate) fn await_hellos(&mut self, rig: &Rig, timeout_s: f64) -> Result<(), String> {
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
            }
            if said.iter().all(|s| *s) {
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
            let _ = self.description.update_connections();
            let _ = self.status.update_connections();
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
            let _ = self.description.update_connections();
            let _ = self.status.update_connections();
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn poll_feedback(&mut self, ui: usize) {
        while let Ok(Some(sample)) = self.feedback[ui].receive() {
            self.latest[ui] = *sample;
            self.fresh[ui] = true;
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

    pub(crate) fn send_command(&mut self, axle: usize, command: &AxleCommand) {
        self.last_commands[axle] = *command;
        self.loans += 1;
        let before = alloc::allocations();
        let _ = self.commands[axle].send_copy(*command);
        self.ipc_allocations += alloc::allocations() - before;
    }

    pub(crate) fn send_state(&mut self, state: &PlantState) {
        self.loans += 1;
        let before = alloc::allocations();
        let _ = self.state.send_copy(*state);
        self.ipc_allocations += alloc::allocations() - before;
    }

    pub(crate) fn send_timing(&mut self, timing: &PlantTiming) {
        self.loans += 1;
        let before = alloc::allocations();
        let _ = self.timing.send_copy(*timing);
        self.ipc_allocations += alloc::allocations() - before;
    }

    pub(crate) fn notify_tick(&mut self) {
        let before = alloc::allocations();
        let _ = self.tick.notify();
        self.ipc_allocations += alloc::allocations() - before;
    }

    /// Sets up every connection now (maps the peers' data segments, delivers history), so the
    /// first ticks do not pay for it: called after the handshake, before the clock starts.
    pub(crate) fn prime(&self) {
        for p in &self.commands {
            let _ = p.update_connections();
        }
        let _ = self.state.update_connections();
        let _ = self.timing.update_connections();
        let _ = self.description.update_connections();
        let _ = self.status.update_connections();
        for s in &self.feedback {
            let _ = s.update_connections();
        }
        let _ = self.progress.update_connections();
    }

    /// Delivers history to subscribers that joined since the last call (late loggers).
    pub(crate) fn refresh_late_joiners(&self) {
        let _ = self.description.update_connections();
        let _ = self.status.update_connections();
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
            let _ = self.commands[ai].send_copy(c);
        }
        self.notify_tick();
    }
}
