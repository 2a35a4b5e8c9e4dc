//! The dyno process: one per unit, it runs that unit's stand against the plant's setpoints.
//!
//! Event-driven on the plant's tick event: wake, read the newest command for this unit's axle,
//! advance the stand by one plant period, publish the measured shaft torque and speed with the
//! command's tick echoed, notify the plant. Nothing here waits on a slower process: the wait for
//! the next tick has a deadline, and that deadline is the unit's own watchdog.
//!
//! Safety is local (ARCHITECTURE.md, "Safety, in layers", layer 1): when the plant says the rig
//! has stopped or faulted, when no fresh command arrives within the watchdog budget, or on
//! SIGINT/SIGTERM, the unit brings its stand to its safe state by itself — torque request 0,
//! dyno speed setpoint ramped to 0 at the unit's `safe_ramp_radps2` — and reports it.
//!
//! The `sim` backend simulates the stand ([`hilrig_stand::Stand`]); its safe-state ramp runs in
//! simulated time as fast as the CPU allows, so a simulated rig shuts down at once.

use anyhow::{Context, Result, anyhow, bail};
use hilrig_config::{Backend, Mode, Rig};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, FixedStr, Ipc, RigServices, RigState, SCHEMA_VERSION, UnitHello,
    unit_status, wake_event_unit,
};
use hilrig_runtime::realtime::{self, RealtimeRequest};
use hilrig_runtime::{alloc, clock, exit, shutdown};
use hilrig_stand::{Stand, StandCommand, StandMeasurement};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use serde::Serialize;
use std::time::Duration;

/// How a unit waits for the plant's next command.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wake {
    /// Block on the tick event (default): no CPU while waiting, one wake-up latency per tick.
    #[default]
    Event,
    /// Spin on the command subscriber: lowest latency, one core at 100 % — for isolated cores.
    BusyPoll,
}

/// How the dyno is started (from the CLI).
#[derive(Clone, Debug)]
pub struct DynoOptions {
    /// Unit id.
    pub unit: String,
    /// Give up when no plant has sent a first command within this time, s.
    pub start_timeout_s: f64,
    /// How to wait for commands.
    pub wake: Wake,
    /// CPU pinning, SCHED_FIFO, mlockall.
    pub realtime: RealtimeRequest,
}

/// How a dyno run ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DynoOutcome {
    /// Unit id.
    pub unit: String,
    /// Exit code for the process ([`hilrig_runtime::exit`]).
    pub exit_code: i32,
    /// For people.
    pub message: String,
    /// Commands answered.
    pub ticks: u64,
    /// Heap allocations between the first and the last answered command.
    pub hot_path_allocations: u64,
    /// iceoryx2 samples loaned in that span.
    pub ipc_loans: u64,
    /// Of `hot_path_allocations`, those inside iceoryx2's send and notify (0.10 allocates an
    /// `Arc` per loan, and occasionally more); the rest, which must be 0, are ours.
    pub ipc_allocations: u64,
    /// What real-time scheduling was granted.
    pub realtime: String,
}

/// Speed below which the stand counts as stopped in its safe state, rad/s.
const SAFE_SPEED_RADPS: f64 = 0.5;
/// Longest simulated safe-state ramp before giving up, s.
const SAFE_RAMP_MAX_S: f64 = 600.0;
/// Step of the simulated safe-state ramp, s.
const SAFE_RAMP_STEP_S: f64 = 1e-3;

fn to_stand_command(c: &AxleCommand) -> StandCommand {
    StandCommand {
        shaft_speed_setpoint_radps: c.shaft_speed_setpoint_radps,
        shaft_accel_setpoint_radps2: c.shaft_accel_setpoint_radps2,
        pedal: c.pedal,
        regen: c.regen,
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
        answered_ns: clock::now_ns(),
    }
}

/// Brings a simulated stand to rest: pedal 0, setpoint ramped to 0 at `ramp_radps2`.
/// Returns the simulated time it took, s.
fn ramp_to_safe_state(stand: &mut Stand, ramp_radps2: f64) -> f64 {
    let mut setpoint = stand.measurement().shaft_speed_radps;
    let mut t = 0.0;
    while t < SAFE_RAMP_MAX_S {
        let step = ramp_radps2 * SAFE_RAMP_STEP_S;
        let accel = if setpoint > 0.0 {
            -ramp_radps2
        } else if setpoint < 0.0 {
            ramp_radps2
        } else {
            0.0
        };
        setpoint = if setpoint.abs() <= step {
            0.0
        } else {
            setpoint - step * setpoint.signum()
        };
        let m = stand.step(
            SAFE_RAMP_STEP_S,
            &StandCommand {
                shaft_speed_setpoint_radps: setpoint,
                shaft_accel_setpoint_radps2: if setpoint == 0.0 { 0.0 } else { accel },
                pedal: 0.0,
                regen: 0.0,
            },
        );
        t += SAFE_RAMP_STEP_S;
        if setpoint == 0.0 && m.shaft_speed_radps.abs() < SAFE_SPEED_RADPS {
            break;
        }
    }
    t
}

/// Runs unit `options.unit` of `rig` until the rig ends, the watchdog fires, or a signal.
pub fn run(rig: &Rig, options: &DynoOptions) -> Result<DynoOutcome> {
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
    let Backend::Sim(stand_params) = &unit.backend;
    let axle_id = rig.axles[unit.axle].id.clone();
    let node = hilrig_runtime::node::create(&format!("dyno-{}", unit.id))?;
    let services = RigServices::new(&node, &rig.name);

    let feedback = services
        .axle_feedback(&axle_id)?
        .publisher_builder()
        .create()
        .map_err(|e| {
            if format!("{e:?}").contains("ExceedsMaxSupportedPublishers") {
                anyhow!(
                    "unit '{}' of rig '{}' is already running (another dyno process publishes \
                     axle '{axle_id}''s feedback): one process per unit",
                    unit.id,
                    rig.name
                )
            } else {
                anyhow!("cannot publish feedback for axle '{axle_id}': {e:?}")
            }
        })?;
    let hello = services
        .unit_hello(&unit.id)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("cannot publish the hello of unit '{}': {e:?}", unit.id))?;
    let commands = services
        .axle_command(&axle_id)?
        .subscriber_builder()
        .buffer_size(4)
        .create()
        .map_err(|e| anyhow!("cannot subscribe to commands of axle '{axle_id}': {e:?}"))?;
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
    let wake = services
        .plant_wake_event()?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("cannot notify the plant: {e:?}"))?;
    shutdown::install();
    let grant = realtime::apply(&options.realtime);
    let mut counters = Counters {
        unit: unit.id.clone(),
        realtime: grant.line(),
        ..Counters::default()
    };

    hello
        .send_copy(UnitHello {
            unit_id: FixedStr::new_truncated(&unit.id),
            schema_version: SCHEMA_VERSION,
            pid: std::process::id(),
            config_hash: rig.source.hash,
        })
        .map_err(|e| anyhow!("cannot send hello: {e:?}"))?;
    eprintln!(
        "dyno[{}]: unit '{}' on axle '{axle_id}' ready (pid {}); waiting for the plant",
        rig.name,
        unit.id,
        std::process::id()
    );

    let period_s = rig.period_s();
    let wake_id = EventId::new(wake_event_unit(unit_index));
    let started_ns = clock::now_ns();
    let mut stand: Option<Stand> = None;
    let mut last_tick: Option<u64> = None;
    let mut last_fresh_ns = started_ns;
    let mut watchdog_ns = (unit.watchdog_s * 1e9) as u64;
    let mut newest: Option<AxleCommand> = None;

    loop {
        if let Some(signal) = shutdown::requested() {
            let took = stand
                .as_mut()
                .map_or(0.0, |s| ramp_to_safe_state(s, unit.safe_ramp_radps2));
            publish_final(
                &feedback,
                &wake,
                wake_id,
                last_tick,
                unit_index,
                unit_status::SAFE_STATE,
                stand.as_ref(),
            );
            return Ok(counters.outcome(
                exit::ABORTED,
                format!(
                    "stopped by signal {signal}: stand in safe state (simulated ramp-down {took:.2} s)"
                ),
            ));
        }
        let slice_ns = if last_tick.is_some() {
            watchdog_ns
                .saturating_sub(clock::now_ns().saturating_sub(last_fresh_ns))
                .min(50_000_000)
        } else {
            10_000_000
        };
        match options.wake {
            Wake::Event => {
                let _ = tick.timed_wait(|_| {}, Duration::from_nanos(slice_ns.max(100_000)));
            }
            Wake::BusyPoll => {
                // Drain the tick event's socket now and then so it cannot fill up.
                if (last_tick.unwrap_or(0) & 0xff) == 0 {
                    let _ = tick.try_wait(|_| {});
                }
                core::hint::spin_loop();
            }
        }
        while let Ok(Some(sample)) = commands.receive() {
            newest = Some(*sample);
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
                    let took = stand
                        .as_mut()
                        .map_or(0.0, |s| ramp_to_safe_state(s, unit.safe_ramp_radps2));
                    publish_final(
                        &feedback,
                        &wake,
                        wake_id,
                        last_tick,
                        unit_index,
                        unit_status::WATCHDOG | unit_status::SAFE_STATE,
                        stand.as_ref(),
                    );
                    return Ok(counters.outcome(
                        exit::FAULT,
                        format!(
                            "watchdog: no fresh command for {:.3} s (budget {:.3} s); stand brought \
                             to its safe state (torque request 0, dyno ramped to 0 in {took:.2} s)",
                            now.saturating_sub(last_fresh_ns) as f64 * 1e-9,
                            watchdog_ns as f64 * 1e-9
                        ),
                    ));
                }
                if last_tick.is_none() {
                    // Waiting for the plant: keep every connection set up, so the first
                    // answer does not pay for mapping the peers' memory.
                    let _ = hello.update_connections();
                    let _ = feedback.update_connections();
                    let _ = commands.update_connections();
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
                mode = if d.mode == 0 {
                    Mode::Lockstep
                } else {
                    Mode::Realtime
                };
            }
            if mode == Mode::Lockstep {
                watchdog_ns = watchdog_ns.max(((rig.lockstep_timeout_s + 1.0) * 1e9) as u64);
            }
        }
        let stand = match &mut stand {
            Some(s) => s,
            None => stand.insert(
                Stand::new(stand_params.clone(), command.shaft_speed_setpoint_radps)
                    .context("cannot build the simulated stand")?,
            ),
        };
        if rig_state.is_terminal() {
            let took = ramp_to_safe_state(stand, unit.safe_ramp_radps2);
            publish_final(
                &feedback,
                &wake,
                wake_id,
                Some(command.tick),
                unit_index,
                unit_status::SAFE_STATE,
                Some(stand),
            );
            return Ok(counters.outcome(
                exit::OK,
                format!(
                    "rig {} at tick {}: stand in safe state (ramp-down {took:.2} s simulated)",
                    rig_state.name(),
                    command.tick
                ),
            ));
        }
        let speed_before_radps = stand.measurement().shaft_speed_radps;
        let m = stand.step(period_s, &to_stand_command(&command));
        let accel_radps2 = (m.shaft_speed_radps - speed_before_radps) / period_s;
        let before_send = alloc::allocations();
        let _ = feedback.send_copy(to_feedback(
            command.tick,
            unit_index,
            unit_status::TRACKING,
            command.shaft_speed_setpoint_radps,
            accel_radps2,
            &m,
        ));
        let _ = wake.notify_with_custom_event_id(wake_id);
        let ipc_allocations = alloc::allocations() - before_send;
        last_tick = Some(command.tick);
        last_fresh_ns = now;
        counters.answered(ipc_allocations);
    }
}

fn publish_final(
    feedback: &iceoryx2::port::publisher::Publisher<Ipc, AxleFeedback, ()>,
    wake: &iceoryx2::port::notifier::Notifier<Ipc>,
    wake_id: EventId,
    tick: Option<u64>,
    unit_index: usize,
    status: u32,
    stand: Option<&Stand>,
) {
    let m = stand.map(Stand::measurement).unwrap_or_default();
    let _ = feedback.send_copy(to_feedback(
        tick.unwrap_or(0),
        unit_index,
        status,
        0.0,
        0.0,
        &m,
    ));
    let _ = wake.notify_with_custom_event_id(wake_id);
    // Samples still queued for a subscriber go with their publisher: stay a moment so the
    // plant and the loggers read this last answer before the port disappears.
    std::thread::sleep(FINAL_LINGER);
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

    fn outcome(&self, exit_code: i32, message: String) -> DynoOutcome {
        DynoOutcome {
            unit: self.unit.clone(),
            exit_code,
            message,
            ticks: self.ticks,
            hot_path_allocations: self.allocations_after_last.saturating_sub(
                self.allocations_after_first
                    .unwrap_or(self.allocations_after_last),
            ),
            ipc_loans: self.ticks.saturating_sub(1),
            ipc_allocations: self.ipc_allocations,
            realtime: self.realtime.clone(),
        }
    }
}
