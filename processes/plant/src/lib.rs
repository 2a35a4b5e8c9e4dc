//! The plant process: the hard-timed loop that steps the virtual vehicle against the units.
//!
//! The tick's computation (driver, vehicle, DC circuit, commands) is the library
//! `hilrig-plant-core`; this crate wraps it in everything a process does around it. One run:
//! 1. **start** ([`start`]): open the ports, wait for every unit's hello (and the logger's,
//!    when asked), optionally hold the rig armed until a start request; a stop, or an e-stop
//!    (over the control service, or the e-stop signal through the plant's pid record), ends
//!    the run before it ticks;
//! 2. **the loop** ([`tick_loop`]), one tick k in named stages (docs/architecture.md, "One
//!    tick"):
//!    - *pace*: lockstep waits until every unit has answered tick k−1; realtime sleeps until
//!      `t0 + k·Δ` and never waits for anyone (missed periods are counted from the clock);
//!    - *requests*: a signal or a stop/e-stop over the control service;
//!    - *take answers* ([`answers`]): each unit's newest answer is supervised (plausibility,
//!      tick echo, lateness against its budget) and only an accepted one enters the model;
//!    - *step*: driver → pedals; vehicle step by Δ with the measured shaft torques;
//!    - *publish*: each axle's command into its setpoint blackboard, the tick event the units
//!      wake on, and the commands, answers and state queued for the loggers' fan-out thread;
//!      virtual units step with their command;
//!    - *watch limits*: every `[[limit]]` on the state this tick produced;
//!    - *end of run*: cycle over, duration reached, or a controlled stop at standstill;
//! 3. **finish** ([`finish`]): lockstep collects the last answers, every unit is told the
//!    terminal state, and the one place that completes the [`PlantReport`] does so.
//!
//! Every fault goes through one path, [`tick_loop::PlantLoop::react`]: the state machine
//! decides the reaction, and its event and state change are published.
//!
//! Everything the loop touches is created before the first tick: ports, the vehicle, the
//! driver, the cycle cursor, fixed arrays of per-unit bookkeeping. The loop itself does no
//! allocation, no locking and no I/O besides iceoryx2's shared memory (blackboards: in-place,
//! no loans) and the tick event's socket.

#![warn(missing_docs)]

mod answers;
pub mod control;
mod fanout;
mod finish;
mod inject;
mod ports;
mod report;
mod session;
mod start;
mod state_machine;
mod supervise;
mod test_plan;
mod tick_loop;
mod timing;

pub use control::{ControlAnswer, ControlCommand, ControlError, request};
pub use inject::PlantInject;
pub use timing::{OverrunPolicy, TimingOptions};

use anyhow::Result;
use hilrig_config::{Mode, Rig};
use hilrig_results::PlantReport;
use hilrig_runtime::realtime::RealtimeRequest;
use start::Start;
use tick_loop::PlantLoop;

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
    /// A deliberate overrun (the fault-injection suite; never on a real rig).
    pub inject: Option<PlantInject>,
    /// A test plan to run (`hilrig test`): its steps drive the vehicle instead of the cycle,
    /// and the run ends with its last step.
    pub plan: Option<hilrig_plan::Plan>,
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
            inject: None,
            plan: None,
        }
    }
}

/// In lockstep with `wait_logger`, the plant stays at most this many ticks ahead of the logger
/// (well inside the logger's subscriber buffer, so nothing can overflow).
pub const LOGGER_WINDOW_TICKS: u64 = 512;

/// Runs the plant of `rig` until the run ends, a fault, or a signal. Returns the report that
/// `hilrig run` merges into `summary.json`.
pub fn run(rig: &Rig, options: &PlantOptions) -> Result<PlantReport> {
    let mut start = Start::open(rig, options)?;
    // From here on the e-stop signal is handled: `hilrig stop --estop` may use the record.
    let _pid_record = hilrig_runtime::pid_record::write(&rig.name)?;
    if let Err(ending) = start.handshake(options) {
        return Ok(start.end_before_running(ending));
    }
    if options.hold
        && let Err(ending) = start.hold_armed(options)
    {
        return Ok(start.end_before_running(ending));
    }
    let mut plant = PlantLoop::new(start, options)?;
    plant.run();
    plant.wind_down();
    Ok(plant.finish())
}
