//! Start-up: the ports, every unit's hello, and the optional hold in `armed`; and the end of a
//! run that never ticked (a refused handshake, a stop while held).

use crate::PlantOptions;
use crate::finish::{Ending, complete_report};
use crate::ports::Ports;
use crate::report::new_report;
use crate::state_machine::{Publish, StateMachine};
use anyhow::Result;
use hilrig_config::{Mode, Rig};
use hilrig_ipc_schema::{Ipc, RigState};
use hilrig_results::{PlantReport, ReactionRecord};
use hilrig_runtime::shutdown;
use iceoryx2::node::Node;
use std::time::Instant;

/// The plant before its first tick: everything the loop takes over.
pub(crate) struct Start<'r> {
    pub(crate) rig: &'r Rig,
    pub(crate) mode: Mode,
    pub(crate) ports: Ports,
    pub(crate) sm: StateMachine,
    pub(crate) report: PlantReport,
    pub(crate) wall_start: Instant,
    /// The process's iceoryx2 node; it outlives every port (dropped last).
    pub(crate) node: Node<Ipc>,
}

impl<'r> Start<'r> {
    /// Opens the plant's ports for `rig`, installs the signal handlers and enters `idle`.
    pub(crate) fn open(rig: &'r Rig, options: &PlantOptions) -> Result<Self> {
        let mode = options.mode.unwrap_or(rig.mode);
        let wall_start = Instant::now();
        let node = hilrig_runtime::node::create("plant")?;
        let ports = Ports::open(&node, rig, mode, crate::session::draw()?)?;
        shutdown::install();
        shutdown::install_estop();
        let mut start = Start {
            rig,
            mode,
            ports,
            sm: StateMachine::new(rig),
            report: new_report(rig, mode),
            wall_start,
            node,
        };
        start.enter(
            RigState::Idle,
            "plant started; waiting for every unit's hello",
        );
        Ok(start)
    }

    /// Enters `state` before the first tick and publishes it.
    fn enter(&mut self, state: RigState, reason: &str) {
        apply(
            &mut self.ports,
            self.sm.enter(state, 0, 0.0, reason),
            0,
            0.0,
        );
    }

    /// Every configured unit with the same schema and config (and the logger, when asked);
    /// then `armed`. A refusal ends the run as a fault before anything moves.
    pub(crate) fn handshake(&mut self, options: &PlantOptions) -> Result<(), Ending> {
        self.ports
            .await_hellos(&self.node, self.rig, options.hello_timeout_s)?;
        if options.wait_logger {
            self.ports.await_logger(options.hello_timeout_s)?;
        }
        self.enter(
            RigState::Armed,
            "every unit said hello with schema and config matching",
        );
        Ok(())
    }

    /// `--hold`: keeps the rig armed until a start request. A unit whose process dies meanwhile
    /// is forgotten (the rig goes back to idle) and may be restarted: its new hello re-arms the
    /// rig. Returns how the rig ends when it ends before it ran.
    pub(crate) fn hold_armed(&mut self, options: &PlantOptions) -> Result<(), Ending> {
        let rig = self.rig;
        eprintln!(
            "plant[{}]: holding the rig armed: `hilrig start --rig {}` starts it",
            rig.name, rig.name
        );
        loop {
            if let Some(signal) = shutdown::requested() {
                let reason = format!("stopped by signal {signal} while armed");
                return Err(Ending::refused(RigState::Stopped, reason));
            }
            if self.ports.control().take_start() {
                return Ok(());
            }
            if let Some(reason) = self.ports.stop_before_running("armed") {
                return Err(Ending::refused(RigState::Stopped, reason));
            }
            for ui in 0..rig.units.len() {
                if !self.ports.unit_alive(rig, ui) {
                    self.rejoin(ui, options)?;
                }
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }

    /// Unit `ui` left while armed: back to idle until it says hello again, then armed.
    fn rejoin(&mut self, ui: usize, options: &PlantOptions) -> Result<(), Ending> {
        let unit = &self.rig.units[ui];
        let pid = self.ports.unit_pid(ui);
        self.ports.forget_unit(ui);
        self.node.try_cleanup_dead_nodes();
        let reason = format!(
            "unit '{}' (pid {pid}) left while armed: waiting for it to say hello again",
            unit.id
        );
        self.enter(RigState::Idle, &reason);
        self.ports
            .await_hellos(&self.node, self.rig, options.hello_timeout_s)?;
        let reason = format!(
            "unit '{}' rejoined (pid {})",
            unit.id,
            self.ports.unit_pid(ui)
        );
        self.enter(RigState::Armed, &reason);
        Ok(())
    }

    /// Ends a run that never ticked: its terminal state to every unit and logger, and the report.
    pub(crate) fn end_before_running(mut self, ending: Ending) -> PlantReport {
        let reason = ending.reason.clone();
        self.enter(ending.state, &reason);
        self.ports.publish_terminal(self.rig, ending.state, 0, 0.0);
        self.ports.finish();
        let first_fault = (ending.state == RigState::Fault).then(|| ReactionRecord {
            reaction: "torque_off".to_string(),
            tick: 0,
            time_s: 0.0,
            reason: reason.clone(),
        });
        complete_report(
            &mut self.report,
            &self.sm,
            &ending,
            first_fault,
            self.wall_start,
        );
        self.report
    }
}

/// Publishes what the state machine asks for.
pub(crate) fn apply(ports: &mut Ports, publish: Publish, tick: u64, time_s: f64) {
    let Publish::Status(state, reason) = publish;
    ports.set_status(state, tick, time_s, reason.as_str());
}
