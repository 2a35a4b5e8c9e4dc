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

#![warn(missing_docs)]

pub mod backend;
pub mod can_unit;
mod inject;
mod plant_watch;
mod ports;
mod report;
mod unit_loop;

/// The CAN crate of the `can` backend (for peers such as test stands on a vcan interface).
pub use hilrig_can;
pub use inject::{Inject, InjectKind};

use anyhow::{Result, anyhow};
use backend::StandBackend;
use hilrig_config::{Rig, Unit, UnitWake};
use hilrig_results::DynoReport;
use hilrig_runtime::realtime::{self, RealtimeRequest};
use hilrig_runtime::shutdown;
use ports::UnitPorts;
use report::Counters;
use unit_loop::UnitLoop;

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

/// Runs unit `options.unit` of `rig` until the rig ends, the watchdog fires, or a signal.
pub fn run(rig: &Rig, options: &DynoOptions) -> Result<DynoReport> {
    let (unit_index, unit) = find_unit(rig, &options.unit)?;
    // Before any shared memory exists: a unit that cannot reach its stand on this machine is
    // refused without leaving anything behind.
    let backend = match StandBackend::open(rig, unit) {
        Ok(b) => b,
        Err(refusal) => return Ok(Counters::refused(unit, refusal)),
    };
    let ports = UnitPorts::open(rig, unit, unit_index)?;
    shutdown::install();
    let grant = realtime::apply(&options.realtime);
    let counters = Counters::new(&unit.id, grant.line());
    // The lockstep hand-off is decided in the loop's constructor, on the thread that waits,
    // after its scheduling class is set.
    let mut unit_loop = UnitLoop::new(rig, (unit_index, unit), options, ports, backend, counters);
    // The plant's setpoint opened before the hello, when the plant is there: a plant that
    // refuses the hello at once ends the rig before this unit's first look otherwise.
    unit_loop.ports.newest_command()?;
    unit_loop.ports.send_hello(rig, unit, options.inject)?;
    eprintln!(
        "dyno[{}]: unit '{}' on axle '{}' ready (pid {}); waiting for the plant; {}",
        rig.name,
        unit.id,
        rig.axles[unit.axle].id,
        std::process::id(),
        unit_loop.lockstep_poll.describe()
    );
    unit_loop.run()
}

/// Unit `id` of `rig` with its index, or an error that lists the rig's units.
fn find_unit<'r>(rig: &'r Rig, id: &str) -> Result<(usize, &'r Unit)> {
    rig.unit(id).ok_or_else(|| {
        let ids: Vec<&str> = rig.units.iter().map(|u| u.id.as_str()).collect();
        anyhow!(
            "{}: no unit '{}' in this rig (units: {})",
            rig.source.label,
            id,
            if ids.is_empty() {
                "none".to_string()
            } else {
                ids.join(", ")
            }
        )
    })
}
