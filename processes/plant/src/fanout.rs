//! The fan-out thread: everything loggers read, published off the hard-timed path.
//!
//! An iceoryx2 0.10 publisher allocates a small shared state on the heap for every sample it
//! loans, and a logger attaching changes connections that publishers then set up — neither may
//! happen inside a tick. So the tick only pushes plain copies into a preallocated lock-free
//! queue ([`crossbeam::queue::ArrayQueue`], no allocation, no lock), and this thread, at normal
//! priority, publishes them: the rig description and status changes, the plant state and
//! timing, and every axle command and unit answer the tick consumed.
//!
//! Nothing is lost silently. In lockstep the tick waits for room (lockstep is paced by its
//! slowest participant anyway); in realtime a full queue drops the item and counts it
//! ([`Fanout::dropped`]): loggers then see the gap in the ticks and count it as well.
//!
//! iceoryx2 ports of `ipc::Service` belong to the thread that made them, so this thread opens
//! its own node and ports and reports whether that worked before the plant goes on.
//!
//! The thread also does the plant's slow chores: it prints each state change and event to the
//! plant's log (terminal I/O stays off the tick), and it serves the control service
//! (`hilrig stop`): a request sets [`ControlFlags`], which the tick reads with one atomic load.

use anyhow::{Result, anyhow};
use crossbeam::queue::ArrayQueue;
use hilrig_config::Rig;
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, ControlRequest, ControlResponse, FixedStr, Ipc, PlantEnergy,
    PlantState, PlantTiming, RigDescription, RigEvent, RigServices, RigState, RigStatus,
    control_command, event_kind, reaction,
};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::update_connections::UpdateConnections;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Items queued per tick at most: state, timing, and one command and one answer per axle.
const QUEUE_CAPACITY: usize = 32 * 1024;
/// How long the thread sleeps when the queue is empty. Loggers do not need low latency; a
/// millisecond batches 1–10 ticks per wake-up.
const IDLE_SLEEP: Duration = Duration::from_millis(1);
/// How often late-joining loggers get the description and status history.
const REFRESH_EVERY: Duration = Duration::from_millis(100);
/// How long the ports stay after the last item, so loggers read it before they disappear.
const FINAL_LINGER: Duration = Duration::from_millis(100);

/// One thing for loggers.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Out {
    /// The vehicle after a tick.
    State(PlantState),
    /// Live timing counters (realtime only).
    Timing(PlantTiming),
    /// The DC circuit after a tick (rigs with `[energy]` only).
    Energy(PlantEnergy),
    /// The command sent to axle `.0` this tick.
    Command(u8, AxleCommand),
    /// The answer of unit `.0` the tick consumed (with `consumed_tick` set).
    Feedback(u8, AxleFeedback),
    /// A rig state change (also printed to the plant's log).
    Status(RigStatus),
    /// A supervision event (also printed to the plant's log).
    Event(RigEvent),
}

/// What the control service asked for, read by the tick with one atomic load.
#[derive(Debug, Default)]
pub(crate) struct ControlFlags {
    /// The strongest [`control_command`] received and not yet taken (0: none).
    request: AtomicU32,
    /// Requester's pid.
    requester: AtomicU32,
    /// A start request arrived (for a plant holding the rig armed).
    start: AtomicBool,
    /// Newest tick the plant started (for responses).
    pub(crate) tick: AtomicU64,
    /// [`RigState::to_wire`] of the newest state published.
    state: AtomicU32,
    /// `hilrig set` requests not yet taken: bit `p` for parameter number `p`.
    settings_pending: AtomicU32,
    /// The newest value asked for each parameter number (f64 bits), and by whom.
    settings: [AtomicU64; 4],
    setter: AtomicU32,
}

impl ControlFlags {
    /// Takes a pending start request.
    pub(crate) fn take_start(&self) -> bool {
        self.start.swap(false, Ordering::AcqRel)
    }

    /// Takes the pending `hilrig set` requests: the value (or NaN: none) for each parameter
    /// number, and the requester's pid. One atomic swap when there is none.
    pub(crate) fn take_settings(&self) -> Option<([f64; 4], u32)> {
        let pending = self.settings_pending.swap(0, Ordering::AcqRel);
        if pending == 0 {
            return None;
        }
        let mut values = [f64::NAN; 4];
        for (p, v) in values.iter_mut().enumerate() {
            if pending & (1 << p) != 0 {
                *v = f64::from_bits(self.settings[p].load(Ordering::Acquire));
            }
        }
        Some((values, self.setter.load(Ordering::Acquire)))
    }

    /// Takes the pending stop request: `(command, requester pid)`.
    pub(crate) fn take(&self) -> Option<(u32, u32)> {
        match self.request.swap(0, Ordering::AcqRel) {
            0 => None,
            command => Some((command, self.requester.load(Ordering::Acquire))),
        }
    }
}

/// The plant's side of the fan-out thread.
pub(crate) struct Fanout {
    queue: Arc<ArrayQueue<Out>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    /// Items dropped because the queue was full (realtime only).
    pub(crate) dropped: u64,
    /// Stop requests from the control service.
    pub(crate) control: Arc<ControlFlags>,
}

struct Publishers {
    description: Publisher<Ipc, RigDescription, ()>,
    status: Publisher<Ipc, RigStatus, ()>,
    state: Publisher<Ipc, PlantState, ()>,
    timing: Publisher<Ipc, PlantTiming, ()>,
    energy: Publisher<Ipc, PlantEnergy, ()>,
    commands: Vec<Publisher<Ipc, AxleCommand, ()>>,
    feedback: Vec<Publisher<Ipc, AxleFeedback, ()>>,
    events: Publisher<Ipc, RigEvent, ()>,
    control: Server<Ipc, ControlRequest, (), ControlResponse, ()>,
    rig: String,
    /// The vehicle's road load (what a `hilrig set` of the wind is checked against).
    road_load: hilrig_model::RoadLoad,
}

/// Maps a publisher creation failure to a message; a second plant is the usual cause.
pub(crate) fn publisher_error(rig: &str, service: &str, e: impl std::fmt::Debug) -> anyhow::Error {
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

impl Publishers {
    fn open(services: &RigServices<'_>, rig: &Rig) -> Result<Publishers> {
        let name = |tail: &str| services.service_name(tail);
        let err = |tail: &str, e: &dyn std::fmt::Debug| publisher_error(&rig.name, &name(tail), e);
        let mut commands = Vec::with_capacity(rig.axles.len());
        for axle in &rig.axles {
            let tail = format!("axle/{}/command", axle.id);
            commands.push(
                services
                    .axle_command(&axle.id)?
                    .publisher_builder()
                    .create()
                    .map_err(|e| err(&tail, &e))?,
            );
        }
        let mut feedback = Vec::with_capacity(rig.units.len());
        for unit in &rig.units {
            let axle_id = &rig.axles[unit.axle].id;
            let tail = format!("axle/{axle_id}/feedback");
            feedback.push(
                services
                    .axle_feedback(axle_id)?
                    .publisher_builder()
                    .create()
                    .map_err(|e| err(&tail, &e))?,
            );
        }
        Ok(Publishers {
            description: services
                .rig_description()?
                .publisher_builder()
                .create()
                .map_err(|e| err("rig", &e))?,
            status: services
                .status()?
                .publisher_builder()
                .create()
                .map_err(|e| err("status", &e))?,
            state: services
                .plant_state()?
                .publisher_builder()
                .create()
                .map_err(|e| err("plant/state", &e))?,
            timing: services
                .plant_timing()?
                .publisher_builder()
                .create()
                .map_err(|e| err("plant/timing", &e))?,
            energy: services
                .plant_energy()?
                .publisher_builder()
                .create()
                .map_err(|e| err("plant/energy", &e))?,
            events: services
                .events()?
                .publisher_builder()
                .create()
                .map_err(|e| err("events", &e))?,
            control: services
                .control()?
                .server_builder()
                .create()
                .map_err(|e| err("control", &e))?,
            commands,
            feedback,
            rig: rig.name.clone(),
            road_load: rig.vehicle.road_load.clone(),
        })
    }

    fn publish(&self, out: &Out) {
        let _ = match *out {
            Out::State(s) => self.state.send_copy(s),
            Out::Timing(t) => self.timing.send_copy(t),
            Out::Energy(e) => self.energy.send_copy(e),
            Out::Command(i, c) => self.commands[i as usize].send_copy(c),
            Out::Feedback(i, f) => self.feedback[i as usize].send_copy(f),
            Out::Status(s) => {
                eprintln!(
                    "plant[{}]: {} at tick {} (t = {:.3} s): {}",
                    self.rig,
                    RigState::from_wire(s.state).name(),
                    s.tick,
                    s.time_s,
                    s.reason
                );
                self.status.send_copy(s)
            }
            Out::Event(e) => {
                let what = match e.kind {
                    event_kind::LIMIT_WARN => "warning",
                    event_kind::LIMIT_SHUTDOWN => "limit",
                    event_kind::FEEDBACK_REJECTED => "rejected",
                    event_kind::UNIT_LOST => "unit lost",
                    event_kind::UNIT_ENDED => "unit ended",
                    event_kind::STOP_REQUEST => "request",
                    event_kind::STOP_TIMEOUT => "stop timeout",
                    event_kind::PARAMETER_SET => "set",
                    event_kind::PLAN_STEP => "step",
                    _ => "event",
                };
                let informs = matches!(e.kind, event_kind::PARAMETER_SET | event_kind::PLAN_STEP);
                let reacted = if informs {
                    ""
                } else {
                    reaction::name(e.reaction)
                };
                eprintln!(
                    "plant[{}]: {what} at tick {} (t = {:.3} s): {}{}{reacted}{}",
                    self.rig,
                    e.tick,
                    e.time_s,
                    e.reason,
                    if informs { "" } else { " [reaction: " },
                    if informs { "" } else { "]" },
                );
                self.events.send_copy(e)
            }
        };
    }

    /// Answers every pending control request and raises the flag the tick reads.
    fn serve_control(&self, flags: &ControlFlags) {
        while let Ok(Some(request)) = self.control.receive() {
            let r = *request.payload();
            let state = RigState::from_wire(flags.state.load(Ordering::Acquire));
            let tick = flags.tick.load(Ordering::Acquire);
            if r.command == control_command::SET {
                let (accepted, message) = self.answer_set(flags, &r, state);
                let _ = request.send_copy(ControlResponse {
                    accepted: u32::from(accepted),
                    state: state.to_wire(),
                    tick,
                    message: FixedStr::new_truncated(&message),
                });
                continue;
            }
            let stop = matches!(r.command, control_command::STOP | control_command::ESTOP);
            let start = r.command == control_command::START;
            let accepted = (stop && !state.is_terminal()) || (start && state == RigState::Armed);
            let message = if !(stop || start) {
                format!("unknown control command {}", r.command)
            } else if start && !accepted {
                format!(
                    "rig '{}' is {}: a start needs a plant holding it armed (`hilrig plant \
                     --hold`, every unit said hello)",
                    self.rig,
                    state.name()
                )
            } else if !accepted {
                format!("rig '{}' is already {}", self.rig, state.name())
            } else if start {
                flags.start.store(true, Ordering::Release);
                eprintln!(
                    "plant[{}]: start requested by pid {} ({})",
                    self.rig, r.pid, r.reason
                );
                "start requested: the rig runs".to_string()
            } else {
                if r.command > flags.request.load(Ordering::Acquire) {
                    flags.requester.store(r.pid, Ordering::Release);
                    flags.request.fetch_max(r.command, Ordering::AcqRel);
                }
                let what = if r.command == control_command::ESTOP {
                    "e-stop (immediate torque-off)"
                } else {
                    "controlled stop"
                };
                eprintln!(
                    "plant[{}]: {what} requested by pid {} ({}) at tick {tick}",
                    self.rig, r.pid, r.reason
                );
                if matches!(state, RigState::Idle | RigState::Armed) {
                    format!(
                        "{what} requested before the first tick (rig {}): the plant ends the \
                         run without starting it",
                        state.name()
                    )
                } else {
                    format!("{what} requested at tick {tick}, rig {}", state.name())
                }
            };
            let _ = request.send_copy(ControlResponse {
                accepted: u32::from(accepted),
                state: state.to_wire(),
                tick,
                message: FixedStr::new_truncated(&message),
            });
        }
    }

    /// A `hilrig set` request: checked (a known parameter, a value in its range, the rig not
    /// over) and handed to the tick, which applies it at its next boundary and records it.
    fn answer_set(
        &self,
        flags: &ControlFlags,
        r: &ControlRequest,
        state: RigState,
    ) -> (bool, String) {
        let Some(parameter) = hilrig_plan::Parameter::from_wire(r.parameter) else {
            return (
                false,
                format!("unknown run-time parameter number {}", r.parameter),
            );
        };
        if state.is_terminal() {
            return (
                false,
                format!("rig '{}' is already {}", self.rig, state.name()),
            );
        }
        let probe = hilrig_model::Conditions {
            friction_scale: 1.0,
            road_load_scale: 1.0,
            wind_mps: 0.0,
        };
        if let Err(why) = parameter.with(probe, r.value).check(&self.road_load) {
            return (false, format!("{}: {why}", parameter.name()));
        }
        let p = r.parameter as usize;
        flags.settings[p].store(r.value.to_bits(), Ordering::Release);
        flags.setter.store(r.pid, Ordering::Release);
        flags.settings_pending.fetch_or(1 << p, Ordering::AcqRel);
        eprintln!(
            "plant[{}]: {} = {} requested by pid {} ({})",
            self.rig,
            parameter.name(),
            r.value,
            r.pid,
            r.reason
        );
        (
            true,
            format!("{} = {} from the next tick", parameter.name(), r.value),
        )
    }

    fn refresh(&self) {
        let _ = self.description.update_connections();
        let _ = self.status.update_connections();
        let _ = self.state.update_connections();
        let _ = self.timing.update_connections();
        let _ = self.energy.update_connections();
        let _ = self.events.update_connections();
        for p in &self.commands {
            let _ = p.update_connections();
        }
        for p in &self.feedback {
            let _ = p.update_connections();
        }
    }
}

impl Fanout {
    /// Starts the thread, which opens its ports and publishes `description`; returns once that
    /// worked (or with why not, e.g. another plant owns the services).
    pub(crate) fn start(rig: &Rig, description: RigDescription) -> Result<Fanout> {
        let queue = Arc::new(ArrayQueue::new(QUEUE_CAPACITY));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel::<Result<()>>();
        let control = Arc::new(ControlFlags::default());
        let (q, s, c, rig) = (queue.clone(), stop.clone(), control.clone(), rig.clone());
        let thread = std::thread::Builder::new()
            .name("plant-fanout".into())
            .spawn(move || {
                let opened = hilrig_runtime::node::create("plant-fanout").and_then(|node| {
                    let services = RigServices::new(&node, &rig.name);
                    let publishers = Publishers::open(&services, &rig)?;
                    publishers
                        .description
                        .send_copy(description)
                        .map_err(|e| anyhow!("cannot publish the rig description: {e:?}"))?;
                    Ok((node, publishers))
                });
                let (_node, publishers) = match opened {
                    Ok(p) => {
                        let _ = ready_tx.send(Ok(()));
                        p
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                run(&q, &s, &c, &publishers);
            })
            .map_err(|e| anyhow!("cannot start the plant's fan-out thread: {e}"))?;
        let started = ready_rx
            .recv()
            .map_err(|_| anyhow!("the plant's fan-out thread ended before it was ready"));
        let fanout = Fanout {
            queue,
            stop,
            thread: Some(thread),
            dropped: 0,
            control,
        };
        started??;
        Ok(fanout)
    }

    /// Queues `out`. `wait` (lockstep) yields until there is room; otherwise a full queue drops
    /// the item and counts it. No allocation, no lock.
    pub(crate) fn push(&mut self, out: Out, wait: bool) {
        let mut item = out;
        loop {
            match self.queue.push(item) {
                Ok(()) => return,
                Err(back) if wait => {
                    item = back;
                    std::thread::yield_now();
                }
                Err(_) => {
                    self.dropped += 1;
                    return;
                }
            }
        }
    }

    /// Publishes what is queued, keeps the ports a moment for loggers, and ends the thread.
    pub(crate) fn finish(mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Fanout {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(
    queue: &ArrayQueue<Out>,
    stop: &AtomicBool,
    control: &ControlFlags,
    publishers: &Publishers,
) {
    let mut refreshed = Instant::now();
    loop {
        // Read the flag before draining: whatever was queued before it was set goes out.
        let stopping = stop.load(Ordering::Acquire);
        while let Some(out) = queue.pop() {
            if let Out::Status(s) = &out {
                control.state.store(s.state, Ordering::Release);
            }
            publishers.publish(&out);
        }
        publishers.serve_control(control);
        if refreshed.elapsed() >= REFRESH_EVERY {
            publishers.refresh();
            refreshed = Instant::now();
        }
        if stopping {
            break;
        }
        std::thread::sleep(IDLE_SLEEP);
    }
    publishers.refresh();
    std::thread::sleep(FINAL_LINGER);
}
