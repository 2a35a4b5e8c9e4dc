//! The dyno process: one per unit, it runs that unit's stand against the plant's setpoints.
//!
//! Event-driven on the plant's tick event: wake, read the newest command for this unit's axle
//! (its setpoint blackboard), advance the stand by one plant period, write the measured shaft
//! torque and speed with the command's tick echoed into the axle's answer blackboard, notify the
//! plant. Blackboards are updated in place: no loan, no allocation (an iceoryx2 0.10 publisher
//! allocates for every sample it loans). Nothing here waits on a slower process: the wait for
//! the next tick has a deadline, and that deadline is the unit's own watchdog.
//!
//! Safety is local (docs/architecture.md, "Safety, in layers", layer 1): when the plant says
//! the rig has stopped or faulted, when no fresh command arrives within the watchdog budget, or on
//! SIGINT/SIGTERM, the unit brings its stand to its safe state by itself — torque request 0,
//! dyno speed setpoint ramped to 0 at the unit's `safe_ramp_radps2` — and reports it.
//!
//! The stand sits behind [`backend::StandBackend`]: `sim` simulates it ([`hilrig_stand::Stand`];
//! its safe-state ramp runs in simulated time as fast as the CPU allows, so a simulated rig
//! shuts down at once); `can` reaches it over CAN ([`can_unit`]; safe state over CAN in real
//! time).

pub mod backend;
pub mod can_unit;

/// The CAN crate of the `can` backend (for peers such as test stands on a vcan interface).
pub use hilrig_can;

use anyhow::{Result, anyhow, bail};
use backend::StandBackend;
use hilrig_config::{Mode, Rig, UnitWake};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, Blackboard, ENTRY_KEY, FixedStr, Ipc, OpenErrorKind, RigServices,
    RigState, SCHEMA_VERSION, UnitHello, dyno_mode, unit_status, wake_event_unit,
};
use hilrig_results::DynoReport;
use hilrig_runtime::handoff::{NoPolling, YieldPoll};
use hilrig_runtime::realtime::{self, RealtimeRequest};
use hilrig_runtime::{alloc, clock, exit, shutdown};
use hilrig_stand::{DynoMode, StandCommand, StandMeasurement};
use iceoryx2::port::reader::EntryHandle;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::writer::EntryHandleMut;
use iceoryx2::prelude::*;
use std::time::Duration;

/// How the dyno is started (from the CLI).
#[derive(Clone, Debug)]
pub struct DynoOptions {
    /// Unit id.
    pub unit: String,
    /// Give up when no plant has sent a first command within this time, s.
    pub start_timeout_s: f64,
    /// How to wait for commands: block on the tick event (no CPU while waiting, one wake-up
    /// latency per tick), or spin on the command blackboard (lowest latency, one core at
    /// 100 % — for isolated cores).
    pub wake: UnitWake,
    /// CPU pinning, SCHED_FIFO, mlockall.
    pub realtime: RealtimeRequest,
    /// Fault injection for the fault-injection suite (`hilrig dyno --inject`); `None` in use.
    pub inject: Option<Inject>,
}

/// A deliberate defect in this unit's answers or hello, to prove the plant's supervision from
/// the outside (`hilrig dyno --inject KIND@TICK[+COUNT]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Inject {
    /// What goes wrong.
    pub kind: InjectKind,
    /// First command tick whose answer is broken.
    pub at_tick: u64,
    /// How many consecutive answers are broken (≥ 1).
    pub count: u64,
}

/// What [`Inject`] breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InjectKind {
    /// Shaft torque NaN (`nan-torque`).
    NanTorque,
    /// Shaft torque +∞ (`inf-torque`).
    InfTorque,
    /// Shaft speed −∞ (`neg-inf-speed`).
    NegInfSpeed,
    /// Shaft torque 10× the unit's plausibility limit (`over-torque`).
    OverTorque,
    /// The answer echoes a tick already answered (`past-echo`).
    PastEcho,
    /// The hello names another schema version (`schema`; the tick is ignored).
    Schema,
}

impl Inject {
    /// Parses `KIND@TICK[+COUNT]`, e.g. `nan-torque@300` or `past-echo@120+5`.
    pub fn parse(text: &str) -> Result<Inject, String> {
        let usage = "use KIND@TICK[+COUNT], KIND one of nan-torque, inf-torque, neg-inf-speed, \
                     over-torque, past-echo, schema";
        let (kind, rest) = text
            .split_once('@')
            .ok_or_else(|| format!("'{text}': {usage}"))?;
        let kind = match kind {
            "nan-torque" => InjectKind::NanTorque,
            "inf-torque" => InjectKind::InfTorque,
            "neg-inf-speed" => InjectKind::NegInfSpeed,
            "over-torque" => InjectKind::OverTorque,
            "past-echo" => InjectKind::PastEcho,
            "schema" => InjectKind::Schema,
            other => return Err(format!("'{other}' is not a kind of fault: {usage}")),
        };
        let (tick, count) = rest.split_once('+').unwrap_or((rest, "1"));
        let number = |t: &str| {
            t.parse::<u64>()
                .map_err(|_| format!("'{t}' in '{text}' is not a whole number: {usage}"))
        };
        let count = number(count)?;
        if count == 0 {
            return Err(format!("'{text}': COUNT must be at least 1"));
        }
        Ok(Inject {
            kind,
            at_tick: number(tick)?,
            count,
        })
    }

    /// Breaks `answer` when its tick is in the injected span.
    fn apply(&self, answer: &mut AxleFeedback, torque_limit_nm: f64) {
        let t = answer.tick_echo;
        if t < self.at_tick || t - self.at_tick >= self.count {
            return;
        }
        match self.kind {
            InjectKind::NanTorque => answer.shaft_torque_nm = f64::NAN,
            InjectKind::InfTorque => answer.shaft_torque_nm = f64::INFINITY,
            InjectKind::NegInfSpeed => answer.shaft_speed_radps = f64::NEG_INFINITY,
            InjectKind::OverTorque => answer.shaft_torque_nm = 10.0 * torque_limit_nm,
            InjectKind::PastEcho => answer.tick_echo = t.saturating_sub(2),
            InjectKind::Schema => {}
        }
    }
}

/// Attaching what the backend knows to a unit's report.
trait WithBackend {
    /// The same report with the dyno's energy books and, for CAN, its counters.
    fn with_backend(self, backend: &StandBackend) -> Self;
}

impl WithBackend for DynoReport {
    fn with_backend(self, backend: &StandBackend) -> Self {
        let m = backend.measurement();
        let (drawn_j, returned_j) = backend.pu_electrical_energy_j();
        Self {
            can: backend.report(),
            dyno_energy_absorbed_kwh: DynoReport::kwh(m.dyno_energy_absorbed_j),
            dyno_energy_motoring_kwh: DynoReport::kwh(m.dyno_energy_motoring_j),
            pu_electrical_drawn_kwh: DynoReport::kwh(drawn_j),
            pu_electrical_returned_kwh: DynoReport::kwh(returned_j),
            ..self
        }
    }
}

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

fn to_feedback(
    tick: u64,
    unit_index: usize,
    status: u32,
    setpoint_radps: f64,
    accel_radps2: f64,
    m: &StandMeasurement,
) -> AxleFeedback {
    AxleFeedback {
        tick_echo: tick,
        status,
        unit_index: unit_index as u32,
        shaft_speed_radps: m.shaft_speed_radps,
        shaft_torque_nm: m.shaft_torque_nm,
        shaft_accel_radps2: accel_radps2,
        shaft_speed_setpoint_radps: setpoint_radps,
        pu_torque_request_nm: m.pu_torque_request_nm,
        pu_torque_nm: m.pu_torque_nm,
        dyno_torque_nm: m.dyno_torque_nm,
        dyno_energy_absorbed_j: m.dyno_energy_absorbed_j,
        dyno_energy_motoring_j: m.dyno_energy_motoring_j,
        pu_electrical_power_w: f64::NAN,
        answered_ns: clock::now_ns(),
        consumed_tick: 0,
    }
}

/// Runs unit `options.unit` of `rig` until the rig ends, the watchdog fires, or a signal.
pub fn run(rig: &Rig, options: &DynoOptions) -> Result<DynoReport> {
    let (unit_index, unit) = rig.unit(&options.unit).ok_or_else(|| {
        let ids: Vec<&str> = rig.units.iter().map(|u| u.id.as_str()).collect();
        anyhow!(
            "{}: no unit '{}' in this rig (units: {})",
            rig.source.label,
            options.unit,
            if ids.is_empty() {
                "none".to_string()
            } else {
                ids.join(", ")
            }
        )
    })?;
    // Before any shared memory exists: a unit that cannot reach its stand on this machine is
    // refused without leaving anything behind.
    let mut backend = match StandBackend::open(rig, unit) {
        Ok(b) => b,
        Err(refusal) => return Ok(Counters::refused(unit, refusal)),
    };
    let axle_id = rig.axles[unit.axle].id.clone();
    let node = hilrig_runtime::node::create(&format!("dyno-{}", unit.id))?;
    let services = RigServices::new(&node, &rig.name);

    // The answer blackboard first: a second process for this unit fails here.
    let answer_service = hilrig_runtime::node::create_reclaiming(&node, || {
        services.create_axle_answer(&axle_id)
    })
    .map_err(|e| {
        if e.kind == OpenErrorKind::Exists {
            anyhow!(
                "unit '{}' of rig '{}' is already running (another dyno process writes axle \
                 '{axle_id}''s answers): one process per unit",
                unit.id,
                rig.name
            )
        } else {
            anyhow!(e)
        }
    })?;
    let feedback = answer_service
        .writer_builder()
        .create()
        .map_err(|e| anyhow!("cannot write the answers of axle '{axle_id}': {e:?}"))?
        .entry::<AxleFeedback>(&ENTRY_KEY)
        .map_err(|e| anyhow!("answer entry of axle '{axle_id}': {e:?}"))?;
    let hello = services
        .unit_hello(&unit.id)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("cannot publish the hello of unit '{}': {e:?}", unit.id))?;
    // The setpoint blackboard exists once the plant runs; opened while waiting for it.
    let mut commands: Option<Setpoint> = None;
    let description = services
        .rig_description()?
        .subscriber_builder()
        .buffer_size(2)
        .create()
        .map_err(|e| anyhow!("cannot subscribe to the rig description: {e:?}"))?;
    let tick = services
        .tick_event()?
        .listener_builder()
        .create()
        .map_err(|e| anyhow!("cannot listen to the tick event: {e:?}"))?;
    let answers = AnswerPort {
        entry: feedback,
        wake: services
            .plant_wake_event()?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow!("cannot notify the plant: {e:?}"))?,
        wake_id: EventId::new(wake_event_unit(unit_index)),
        unit_index,
    };
    shutdown::install();
    let grant = realtime::apply(&options.realtime);
    // Decided now, on the thread that waits, after its scheduling class is set; used only once
    // the plant's description says lockstep.
    let lockstep_poll = YieldPoll::for_this_thread(rig.timing.lockstep_yield_us);
    let mut handoff = YieldPoll::never(NoPolling::Realtime);
    let mut counters = Counters {
        unit: unit.id.clone(),
        realtime: grant.line(),
        ..Counters::default()
    };

    hello
        .send_copy(UnitHello {
            unit_id: FixedStr::new_truncated(&unit.id),
            schema_version: match options.inject {
                Some(Inject {
                    kind: InjectKind::Schema,
                    ..
                }) => SCHEMA_VERSION + 1,
                _ => SCHEMA_VERSION,
            },
            pid: std::process::id(),
            config_hash: rig.source.hash,
        })
        .map_err(|e| anyhow!("cannot send hello: {e:?}"))?;
    eprintln!(
        "dyno[{}]: unit '{}' on axle '{axle_id}' ready (pid {}); waiting for the plant; {}",
        rig.name,
        unit.id,
        std::process::id(),
        lockstep_poll.describe()
    );

    let period_s = rig.period_s();
    let started_ns = clock::now_ns();
    let mut last_tick: Option<u64> = None;
    let mut last_fresh_ns = started_ns;
    let mut watchdog_ns = (unit.watchdog_s * 1e9) as u64;
    let mut newest: Option<AxleCommand> = None;

    loop {
        if let Some(signal) = shutdown::requested() {
            let safe = backend.safe_state(unit.safe_ramp_radps2);
            answers.publish_final(last_tick, unit_status::SAFE_STATE, backend.measurement());
            return Ok(counters
                .outcome(
                    exit::ABORTED,
                    format!(
                        "stopped by signal {signal}: stand in safe state ({})",
                        safe.describe()
                    ),
                )
                .with_backend(&backend));
        }
        let slice_ns = if last_tick.is_some() {
            watchdog_ns
                .saturating_sub(clock::now_ns().saturating_sub(last_fresh_ns))
                .min(50_000_000)
        } else {
            10_000_000
        };
        match options.wake {
            // Lockstep: the next command usually follows the answer within tens of µs.
            UnitWake::Event if last_tick.is_some() && handoff.again(last_fresh_ns) => {}
            // The event's timed wait is only as fine as the kernel's socket timeout (a few ms
            // per wait here): near the watchdog's deadline the unit sleeps in 1 ms steps on the
            // high-resolution clock instead, so the watchdog fires at its budget, not a few
            // wake-ups after it. That only happens when the plant has been silent for most of
            // the budget; a command arriving then is still read on the next step.
            UnitWake::Event if last_tick.is_some() && slice_ns < fine_ns(watchdog_ns) => {
                std::thread::sleep(Duration::from_nanos(slice_ns.clamp(50_000, 1_000_000)));
            }
            UnitWake::Event => {
                let _ = tick.timed_wait(
                    |_| {},
                    Duration::from_nanos(
                        slice_ns
                            .saturating_sub(if last_tick.is_some() {
                                fine_ns(watchdog_ns)
                            } else {
                                0
                            })
                            .max(100_000),
                    ),
                );
            }
            UnitWake::BusyPoll => {
                // Drain the tick event's socket now and then so it cannot fill up.
                if (last_tick.unwrap_or(0) & 0xff) == 0 {
                    let _ = tick.try_wait(|_| {});
                }
                core::hint::spin_loop();
            }
        }
        if commands.is_none() {
            match services.open_axle_setpoint(&axle_id) {
                Ok(service) => {
                    let entry = service
                        .reader_builder()
                        .create()
                        .map_err(|e| anyhow!("cannot read axle '{axle_id}''s setpoint: {e:?}"))?
                        .entry::<AxleCommand>(&ENTRY_KEY)
                        .map_err(|e| anyhow!("setpoint entry of axle '{axle_id}': {e:?}"))?;
                    commands = Some(Setpoint {
                        _service: service,
                        entry,
                    });
                }
                Err(e) if e.kind == OpenErrorKind::Missing => {}
                Err(e) => return Err(anyhow!(e)),
            }
        }
        if let Some(setpoint) = &commands {
            // The blackboard's initial value says "idle": no plant has written it yet.
            let c = *setpoint.entry.get();
            if RigState::from_wire(c.rig_state) != RigState::Idle {
                newest = Some(c);
            }
        }
        let now = clock::now_ns();
        let command = match newest {
            Some(c)
                if last_tick.is_none_or(|t| {
                    c.tick > t || RigState::from_wire(c.rig_state).is_terminal()
                }) =>
            {
                c
            }
            _ => {
                if last_tick.is_some() && now.saturating_sub(last_fresh_ns) > watchdog_ns {
                    let safe = backend.safe_state(unit.safe_ramp_radps2);
                    // Measured on this unit's own clock: from the last fresh command to the
                    // stand in its safe state (for a CAN stand that includes its real ramp).
                    let safe_after_s = clock::now_ns().saturating_sub(last_fresh_ns) as f64 * 1e-9;
                    answers.publish_final(
                        last_tick,
                        unit_status::WATCHDOG | unit_status::SAFE_STATE,
                        backend.measurement(),
                    );
                    return Ok(counters
                        .outcome(
                            exit::FAULT,
                            format!(
                                "watchdog: no fresh command for {:.3} s (budget {:.3} s); stand \
                                 brought to its safe state (torque request 0, {}); safe state \
                                 reached {safe_after_s:.3} s after the last fresh command",
                                now.saturating_sub(last_fresh_ns) as f64 * 1e-9,
                                watchdog_ns as f64 * 1e-9,
                                safe.describe()
                            ),
                        )
                        .with_backend(&backend));
                }
                if last_tick.is_none() {
                    // Waiting for the plant: keep every connection set up, so the first
                    // answer does not pay for mapping the peers' memory.
                    let _ = hello.update_connections();
                    let _ = answers.wake.update_connections();
                    if now.saturating_sub(started_ns) as f64 * 1e-9 > options.start_timeout_s {
                        bail!(
                            "no command from a plant of rig '{}' within {} s: is `hilrig plant` running with the same prefix?",
                            rig.name,
                            options.start_timeout_s
                        );
                    }
                }
                continue;
            }
        };
        newest = None;
        let rig_state = RigState::from_wire(command.rig_state);
        if last_tick.is_none() {
            // First command: the plant is ticking. Lockstep stands still between commands, so
            // the watchdog only needs to catch a dead plant there.
            let mut mode = rig.mode;
            while let Ok(Some(d)) = description.receive() {
                mode = if d.is_lockstep() {
                    Mode::Lockstep
                } else {
                    Mode::Realtime
                };
            }
            if mode == Mode::Lockstep {
                watchdog_ns = watchdog_ns.max(((rig.lockstep_timeout_s + 1.0) * 1e9) as u64);
                handoff = lockstep_poll;
            }
            if let Err(refusal) = backend.check_mode(mode) {
                answers.publish_final(
                    Some(command.tick),
                    unit_status::FAULT,
                    backend.measurement(),
                );
                return Ok(counters
                    .outcome(refusal.exit_code, refusal.message)
                    .with_backend(&backend));
            }
        }
        if rig_state.is_terminal() {
            let safe = backend.safe_state(unit.safe_ramp_radps2);
            answers.publish_final(
                Some(command.tick),
                unit_status::SAFE_STATE,
                backend.measurement(),
            );
            return Ok(counters
                .outcome(
                    exit::OK,
                    format!(
                        "rig {} at tick {}: stand in safe state ({})",
                        rig_state.name(),
                        command.tick,
                        safe.describe()
                    ),
                )
                .with_backend(&backend));
        }
        let stepped = backend.step(
            period_s,
            &to_stand_command(&command),
            command.pu_torque_limit_nm,
        );
        let (m, accel_radps2, electrical_power_w) = match stepped {
            Ok(answer) => (
                answer.measurement,
                answer.shaft_accel_radps2,
                answer.pu_electrical_power_w,
            ),
            Err(fault) => {
                let safe = backend.safe_state(unit.safe_ramp_radps2);
                answers.publish_final(
                    last_tick,
                    unit_status::FAULT | unit_status::SAFE_STATE,
                    backend.measurement(),
                );
                return Ok(counters
                    .outcome(
                        exit::FAULT,
                        format!(
                            "{}; stand brought to its safe state ({})",
                            fault.reason,
                            safe.describe()
                        ),
                    )
                    .with_backend(&backend));
            }
        };
        let mut answer = to_feedback(
            command.tick,
            unit_index,
            unit_status::TRACKING,
            command.shaft_speed_setpoint_radps,
            accel_radps2,
            &m,
        );
        answer.pu_electrical_power_w = electrical_power_w;
        if let Some(inject) = &options.inject {
            inject.apply(&mut answer, unit.torque_limit_nm);
        }
        let before_send = alloc::allocations();
        answers.answer(answer);
        let ipc_allocations = alloc::allocations() - before_send;
        last_tick = Some(command.tick);
        last_fresh_ns = now;
        counters.answered(ipc_allocations);
    }
}

/// The plant's setpoint blackboard for this unit's axle (kept alive) and its entry.
struct Setpoint {
    _service: Blackboard,
    entry: EntryHandle<Ipc, u64, AxleCommand>,
}

/// Where the unit answers the plant: its answer blackboard entry and the plant's wake event.
struct AnswerPort {
    entry: EntryHandleMut<Ipc, u64, AxleFeedback>,
    wake: iceoryx2::port::notifier::Notifier<Ipc>,
    wake_id: EventId,
    unit_index: usize,
}

impl AnswerPort {
    /// Writes an answer and wakes the plant (the hard-timed path: no allocation).
    fn answer(&self, feedback: AxleFeedback) {
        self.entry.update_with_copy(feedback);
        let _ = self.wake.notify_with_custom_event_id(self.wake_id);
    }

    /// The unit's last answer (`status` says why it leaves), then a moment so the plant reads
    /// it before the blackboard disappears.
    fn publish_final(&self, tick: Option<u64>, status: u32, m: StandMeasurement) {
        self.answer(to_feedback(
            tick.unwrap_or(0),
            self.unit_index,
            status,
            0.0,
            0.0,
            &m,
        ));
        std::thread::sleep(FINAL_LINGER);
    }
}

/// The last stretch before the watchdog's deadline that is slept on the high-resolution clock,
/// ns: a quarter of the budget, at most 20 ms (a unit answering every tick never gets there).
fn fine_ns(watchdog_ns: u64) -> u64 {
    (watchdog_ns / 4).min(20_000_000)
}

/// How long a unit keeps its ports after its last answer.
const FINAL_LINGER: Duration = Duration::from_millis(100);

/// Ticks answered and the allocation evidence.
#[derive(Default)]
struct Counters {
    unit: String,
    realtime: String,
    ticks: u64,
    allocations_after_first: Option<u64>,
    allocations_after_last: u64,
    /// Allocations inside iceoryx2's send and notify after the first answer.
    ipc_allocations: u64,
}

impl Counters {
    /// After each answer: the hard-timed path is everything between the first and the last.
    fn answered(&mut self, ipc_allocations: u64) {
        self.ticks += 1;
        let now = alloc::allocations();
        if self.allocations_after_first.is_some() {
            self.ipc_allocations += ipc_allocations;
        }
        self.allocations_after_first.get_or_insert(now);
        self.allocations_after_last = now;
    }

    fn outcome(&self, exit_code: i32, message: String) -> DynoReport {
        DynoReport {
            unit: self.unit.clone(),
            exit_code,
            message,
            ticks: self.ticks,
            hot_path_allocations: self.allocations_after_last.saturating_sub(
                self.allocations_after_first
                    .unwrap_or(self.allocations_after_last),
            ),
            ipc_loans: 0,
            ipc_allocations: self.ipc_allocations,
            realtime: self.realtime.clone(),
            can: None,
            dyno_energy_absorbed_kwh: Some(0.0),
            dyno_energy_motoring_kwh: Some(0.0),
            pu_electrical_drawn_kwh: Some(0.0),
            pu_electrical_returned_kwh: Some(0.0),
        }
    }

    /// The outcome of a unit refused before it started anything.
    fn refused(unit: &hilrig_config::Unit, refusal: backend::Refusal) -> DynoReport {
        Counters {
            unit: unit.id.clone(),
            ..Counters::default()
        }
        .outcome(refusal.exit_code, refusal.message)
    }
}
