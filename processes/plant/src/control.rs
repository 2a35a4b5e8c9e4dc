//! The client side of the plant's control service (`hilrig stop`, `hilrig start`,
//! `hilrig set`).
//!
//! The plant serves `hilrig/<rig>/control` from its side thread; a request raises a flag that
//! its tick reads, so a stop arrives within one tick of the response, and asking never touches
//! the hard-timed path.

use hilrig_ipc_schema::{
    ControlRequest, ControlResponse, FixedStr, RigServices, RigState, control_command,
};
use std::time::{Duration, Instant};

/// What to ask the plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlCommand {
    /// Controlled stop: units to zero torque, the vehicle braked to standstill, then stopped.
    Stop,
    /// Immediate torque-off: every unit to its safe state at once.
    Estop,
    /// Start a plant held in state `armed` (`hilrig plant --hold`).
    Start,
    /// Change a run-time parameter at the next tick boundary (`hilrig set`).
    Set(hilrig_plan::Parameter, f64),
}

impl ControlCommand {
    const fn wire(self) -> u32 {
        match self {
            ControlCommand::Stop => control_command::STOP,
            ControlCommand::Estop => control_command::ESTOP,
            ControlCommand::Start => control_command::START,
            ControlCommand::Set(..) => control_command::SET,
        }
    }
}

/// Why a control request got no answer.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// No plant serves this rig's control service.
    #[error("no plant is running rig '{0}' (nothing serves its control service)")]
    NoPlant(String),
    /// A plant is there but did not answer in time.
    #[error("the plant of rig '{rig}' did not answer within {timeout_s} s")]
    NoAnswer {
        /// Rig name.
        rig: String,
        /// How long we waited, s.
        timeout_s: f64,
    },
    /// This process cannot use the rig's shared memory at all (a bad prefix, a run directory
    /// or shared-memory names of another user).
    #[error("{0}")]
    Setup(hilrig_runtime::rundir::SetupError),
    /// The service could not be opened or used.
    #[error("{0}")]
    Ipc(String),
}

/// The plant's answer to a control request.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlAnswer {
    /// The plant took the request.
    pub accepted: bool,
    /// The rig's state when it arrived.
    pub state: RigState,
    /// The plant's tick when it arrived.
    pub tick: u64,
    /// For people.
    pub message: String,
}

/// Asks the plant of `rig` for `command` and waits up to `timeout` for its answer.
pub fn request(
    rig: &str,
    command: ControlCommand,
    timeout: Duration,
) -> Result<ControlAnswer, ControlError> {
    let node =
        hilrig_runtime::node::create("stop").map_err(|e| match e
            .downcast::<hilrig_runtime::rundir::SetupError>()
        {
            Ok(setup) => ControlError::Setup(setup),
            Err(e) => ControlError::Ipc(format!("{e:#}")),
        })?;
    let services = RigServices::new(&node, rig);
    let service = services
        .control()
        .map_err(|e| ControlError::Ipc(e.to_string()))?;
    let client = service
        .client_builder()
        .create()
        .map_err(|e| ControlError::Ipc(format!("cannot create a control client: {e:?}")))?;
    let (parameter, value) = match command {
        ControlCommand::Set(p, v) => (p.wire(), v),
        _ => (0, 0.0),
    };
    let request = ControlRequest {
        command: command.wire(),
        pid: std::process::id(),
        reason: FixedStr::new_truncated(match command {
            ControlCommand::Start => "hilrig start",
            ControlCommand::Set(..) => "hilrig set",
            _ => "hilrig stop",
        }),
        parameter,
        reserved: 0,
        value,
    };
    let pending = client
        .send_copy(request)
        .map_err(|e| ControlError::Ipc(format!("cannot send the request: {e:?}")))?;
    if pending.number_of_server_connections() == 0 {
        return Err(ControlError::NoPlant(rig.to_string()));
    }
    let start = Instant::now();
    loop {
        match pending.receive() {
            Ok(Some(response)) => {
                let r: ControlResponse = *response.payload();
                return Ok(ControlAnswer {
                    accepted: r.accepted != 0,
                    state: RigState::from_wire(r.state),
                    tick: r.tick,
                    message: r.message.as_str().to_string(),
                });
            }
            Ok(None) => {}
            Err(e) => return Err(ControlError::Ipc(format!("cannot read the answer: {e:?}"))),
        }
        if !pending.is_connected() && !pending.has_response() {
            return Err(ControlError::NoPlant(rig.to_string()));
        }
        if start.elapsed() > timeout {
            return Err(ControlError::NoAnswer {
                rig: rig.to_string(),
                timeout_s: timeout.as_secs_f64(),
            });
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}
