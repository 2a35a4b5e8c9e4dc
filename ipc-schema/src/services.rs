//! Service names of a rig and the one function per service that opens it.
//!
//! iceoryx2 lets the first process that creates a service fix its quality of service; a later
//! process may only ask for at most what exists. Every process therefore opens every service
//! through [`RigServices`], so they cannot disagree.
//!
//! QoS choices, and why:
//! - Everything the plant publishes keeps *safe overflow* on: a dead, stopped or slow subscriber
//!   (a logger under SIGSTOP) loses its oldest samples instead of stalling the plant.
//! - State-like services keep `history 1`, so a logger attaching at any time gets the latest
//!   value at once.
//! - Services with exactly one legitimate publisher (the plant's, or one unit's) allow exactly
//!   one: a second plant or a duplicate unit id for the same rig fails to create its publisher,
//!   and the process says so instead of interleaving its samples with the real one's.
//! - Subscriber buffers are large enough ([`SUBSCRIBER_BUFFER`]) for a logger to drain a couple
//!   of seconds of 1 kHz data in one go.
//!
//! Two channels carry the hard-timed data, and they are *blackboards*, not publish-subscribe:
//! the plant's setpoint to each axle's unit ([`RigServices::create_axle_setpoint`]) and each
//! unit's answer ([`RigServices::create_axle_answer`]). A publisher in iceoryx2 0.10 allocates
//! a small shared state on the heap for every loaned sample; a blackboard entry is updated in
//! place (a lock-free single-writer cell in shared memory) with no loan and no allocation, and a
//! reader always sees the newest value — exactly the semantics of a setpoint. Each blackboard
//! has one writer: the process that created it, so a second plant or a second process for the
//! same unit fails to create it and says so. Loggers do not read blackboards: the plant
//! republishes every command and every answer it consumed on the publish-subscribe services
//! `axle/<axle>/command` and `axle/<axle>/feedback` from a side thread, off its hard-timed path.

use crate::{
    AxleCommand, AxleFeedback, ControlRequest, ControlResponse, LoggerProgress, PlantEnergy,
    PlantState, PlantTiming, RigDescription, RigEvent, RigStatus, UnitHello,
};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::blackboard::{BlackboardCreateError, BlackboardOpenError};
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::{blackboard, event, publish_subscribe, request_response};
use std::fmt;
use std::time::{Duration, Instant};

/// The iceoryx2 service flavour every hilrig process uses (inter-process, single-threaded ports).
pub type Ipc = ipc::Service;
/// A publish-subscribe service of payload `T`.
pub type PubSub<T> = publish_subscribe::PortFactory<Ipc, T, ()>;
/// An event service.
pub type EventService = event::PortFactory<Ipc>;
/// The control service: [`ControlRequest`] in, [`ControlResponse`] out.
pub type Control = request_response::PortFactory<Ipc, ControlRequest, (), ControlResponse, ()>;
/// A blackboard service: one entry under [`ENTRY_KEY`], one writer, many readers.
pub type Blackboard = blackboard::PortFactory<Ipc, u64>;
/// Key of the single entry of every hilrig blackboard.
pub const ENTRY_KEY: u64 = 0;
/// Most readers of a blackboard: the other side, and tools.
pub const MAX_BLACKBOARD_READERS: usize = 4;

/// Largest subscriber buffer a service offers, in samples (≈ 2 s at 1 kHz).
pub const SUBSCRIBER_BUFFER: usize = 2048;
/// Most subscribers per service: the plant, units and several loggers.
pub const MAX_SUBSCRIBERS: usize = 8;
/// Most nodes (processes) that may use one service.
pub const MAX_NODES: usize = 32;
/// Most notifiers/listeners on an event service.
pub const MAX_EVENT_PORTS: usize = 16;

/// Event id a unit notifies on the plant-wake event: its unit index.
pub const fn wake_event_unit(unit_index: usize) -> usize {
    unit_index
}
/// Event id a logger notifies on the plant-wake event.
pub const WAKE_EVENT_LOGGER: usize = 32;
/// Largest event id used on any hilrig event service.
pub const MAX_EVENT_ID: usize = 63;
/// How long opening a blackboard that iceoryx2 reports as corrupted is retried: a creator
/// still setting it up takes microseconds; longer is a real error.
const BLACKBOARD_SETTLE: Duration = Duration::from_millis(500);

/// Why a service could not be opened, with the service name, for people.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OpenError {
    /// Full service name.
    pub service: String,
    /// What went wrong.
    pub reason: String,
    /// What kind of failure it was, for callers that react to it.
    pub kind: OpenErrorKind,
}

/// The failures a caller may react to; everything else is [`OpenErrorKind::Other`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OpenErrorKind {
    /// Opening a blackboard that its writer has not created (yet): retry or wait.
    Missing,
    /// Creating a blackboard that exists: another process already writes it.
    Exists,
    /// The service exists with another message type: the process that made it was built from
    /// another hilrig version (another schema). A refusal, like a hello of another schema.
    OtherSchema,
    /// Anything else; see the reason.
    Other,
}

impl fmt::Display for OpenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "cannot open iceoryx2 service '{}': {}",
            self.service, self.reason
        )
    }
}

impl std::error::Error for OpenError {}

fn pubsub_reason(e: &PublishSubscribeOpenOrCreateError) -> String {
    use PublishSubscribeOpenError as O;
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(O::IncompatibleTypes) => {
            format!(
                "the message type differs from this build's (hilrig schema v{}): the other process \
             was built from another hilrig version",
                crate::SCHEMA_VERSION
            )
        }
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(O::VersionMismatch) => {
            "another process uses a different iceoryx2 version".to_string()
        }
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            O::ExceedsMaxNumberOfNodes | O::DoesNotSupportRequestedAmountOfNodes,
        ) => "too many processes are attached to this rig".to_string(),
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            O::ServiceInCorruptedState,
        )
        | PublishSubscribeOpenOrCreateError::PublishSubscribeCreateError(
            PublishSubscribeCreateError::ServiceInCorruptedState,
        ) => {
            "the service is in a corrupted state (were iceoryx2 files removed by hand?)".to_string()
        }
        other => format!("{other:?}"),
    }
}

/// Opens the services of one rig on one node. Cheap to construct; holds only the rig name.
pub struct RigServices<'node> {
    node: &'node Node<Ipc>,
    rig: String,
}

impl<'node> RigServices<'node> {
    /// The services of rig `rig_name`, opened through `node`.
    pub fn new(node: &'node Node<Ipc>, rig_name: &str) -> Self {
        Self {
            node,
            rig: rig_name.to_string(),
        }
    }

    /// The rig's name.
    pub fn rig_name(&self) -> &str {
        &self.rig
    }

    /// `hilrig/<rig>/<tail>`.
    pub fn service_name(&self, tail: &str) -> String {
        format!("hilrig/{}/{}", self.rig, tail)
    }

    fn pubsub<T: core::fmt::Debug + ZeroCopySend + Copy + 'static>(
        &self,
        tail: &str,
        max_publishers: usize,
    ) -> Result<PubSub<T>, OpenError> {
        let full = self.service_name(tail);
        let name: ServiceName = full.as_str().try_into().map_err(|e| OpenError {
            service: full.clone(),
            reason: format!("not a valid service name: {e:?}"),
            kind: OpenErrorKind::Other,
        })?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(true)
            .history_size(1)
            .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
            .subscriber_max_borrowed_samples(2)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_publishers(max_publishers)
            .max_nodes(MAX_NODES)
            .open_or_create()
            .map_err(|e| OpenError {
                service: full,
                reason: pubsub_reason(&e),
                kind: match e {
                    PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                        PublishSubscribeOpenError::IncompatibleTypes,
                    ) => OpenErrorKind::OtherSchema,
                    _ => OpenErrorKind::Other,
                },
            })
    }

    fn event(&self, tail: &str) -> Result<EventService, OpenError> {
        let full = self.service_name(tail);
        let name: ServiceName = full.as_str().try_into().map_err(|e| OpenError {
            service: full.clone(),
            reason: format!("not a valid service name: {e:?}"),
            kind: OpenErrorKind::Other,
        })?;
        self.node
            .service_builder(&name)
            .event()
            .max_notifiers(MAX_EVENT_PORTS)
            .max_listeners(MAX_EVENT_PORTS)
            .max_nodes(MAX_NODES)
            .event_id_max_value(MAX_EVENT_ID)
            .open_or_create()
            .map_err(|e: EventOpenOrCreateError| OpenError {
                service: full,
                reason: format!("{e:?}"),
                kind: OpenErrorKind::Other,
            })
    }

    fn name(&self, tail: &str) -> Result<(String, ServiceName), OpenError> {
        let full = self.service_name(tail);
        let name: ServiceName = full.as_str().try_into().map_err(|e| OpenError {
            service: full.clone(),
            reason: format!("not a valid service name: {e:?}"),
            kind: OpenErrorKind::Other,
        })?;
        Ok((full, name))
    }

    fn create_blackboard<T: core::fmt::Debug + ZeroCopySend + Copy + 'static>(
        &self,
        tail: &str,
        initial: T,
    ) -> Result<Blackboard, OpenError> {
        let (full, name) = self.name(tail)?;
        self.node
            .service_builder(&name)
            .blackboard_creator::<u64>()
            .max_readers(MAX_BLACKBOARD_READERS)
            .max_nodes(MAX_NODES)
            .add::<T>(ENTRY_KEY, initial)
            .create()
            .map_err(|e| OpenError {
                service: full,
                kind: if e == BlackboardCreateError::AlreadyExists {
                    OpenErrorKind::Exists
                } else {
                    OpenErrorKind::Other
                },
                reason: match e {
                    BlackboardCreateError::AlreadyExists => {
                        "it exists: another process already writes it".to_string()
                    }
                    other => format!("{other:?}"),
                },
            })
    }

    fn open_blackboard(&self, tail: &str) -> Result<Blackboard, OpenError> {
        let (full, name) = self.name(tail)?;
        // iceoryx2 0.10 reports a blackboard whose creator is still setting it up (between its
        // static and its dynamic parts) as corrupted; seen once in hundreds of parallel test
        // runs. A creator takes microseconds, so only a state that lasts is an error.
        let settle_until = Instant::now() + BLACKBOARD_SETTLE;
        let opened = loop {
            match self
                .node
                .service_builder(&name)
                .blackboard_opener::<u64>()
                .open()
            {
                Err(BlackboardOpenError::ServiceInCorruptedState)
                    if Instant::now() < settle_until =>
                {
                    std::thread::sleep(Duration::from_millis(1));
                }
                other => break other,
            }
        };
        opened.map_err(|e| OpenError {
            service: full,
            kind: if e == BlackboardOpenError::DoesNotExist {
                OpenErrorKind::Missing
            } else {
                OpenErrorKind::Other
            },
            reason: match e {
                BlackboardOpenError::DoesNotExist => "its writer has not created it".to_string(),
                BlackboardOpenError::ServiceInCorruptedState => format!(
                    "ServiceInCorruptedState: still half-created after {} ms (a creator \
                         that crashed? `hilrig` cleans up dead nodes at start)",
                    BLACKBOARD_SETTLE.as_millis()
                ),
                BlackboardOpenError::IncompatibleKeys => format!(
                    "the entry layout differs from this build's (hilrig schema v{})",
                    crate::SCHEMA_VERSION
                ),
                other => format!("{other:?}"),
            },
        })
    }

    /// Creates `hilrig/<rig>/axle/<axle>/setpoint`, the blackboard of the plant's newest
    /// [`AxleCommand`] for that axle. Writer: the plant (creating it fails if another plant
    /// runs this rig). Reader: the axle's unit.
    pub fn create_axle_setpoint(&self, axle_id: &str) -> Result<Blackboard, OpenError> {
        self.create_blackboard(&format!("axle/{axle_id}/setpoint"), AxleCommand::default())
    }

    /// Opens the setpoint blackboard of `axle_id` ([`OpenErrorKind::Missing`] until a plant runs).
    pub fn open_axle_setpoint(&self, axle_id: &str) -> Result<Blackboard, OpenError> {
        self.open_blackboard(&format!("axle/{axle_id}/setpoint"))
    }

    /// Creates `hilrig/<rig>/axle/<axle>/answer`, the blackboard of the unit's newest
    /// [`AxleFeedback`]. Writer: the axle's unit (creating it fails if that unit already runs).
    /// Reader: the plant.
    pub fn create_axle_answer(&self, axle_id: &str) -> Result<Blackboard, OpenError> {
        self.create_blackboard(&format!("axle/{axle_id}/answer"), AxleFeedback::default())
    }

    /// Opens the answer blackboard of `axle_id` ([`OpenErrorKind::Missing`] until its unit runs).
    pub fn open_axle_answer(&self, axle_id: &str) -> Result<Blackboard, OpenError> {
        self.open_blackboard(&format!("axle/{axle_id}/answer"))
    }

    /// `hilrig/<rig>/plant/state`: the vehicle, every tick. Publisher: the plant.
    pub fn plant_state(&self) -> Result<PubSub<PlantState>, OpenError> {
        self.pubsub("plant/state", 1)
    }

    /// `hilrig/<rig>/plant/timing`: live timing counters, 10 Hz. Publisher: the plant.
    pub fn plant_timing(&self) -> Result<PubSub<PlantTiming>, OpenError> {
        self.pubsub("plant/timing", 1)
    }

    /// `hilrig/<rig>/plant/energy`: the DC circuit and its books, every tick of a rig with
    /// `[energy]` equipment. Publisher: the plant (its side thread).
    pub fn plant_energy(&self) -> Result<PubSub<PlantEnergy>, OpenError> {
        self.pubsub("plant/energy", 1)
    }

    /// `hilrig/<rig>/axle/<axle>/command`: setpoint and wheel state, every tick, for loggers.
    /// Publisher: the plant (its side thread; units read the setpoint blackboard).
    pub fn axle_command(&self, axle_id: &str) -> Result<PubSub<AxleCommand>, OpenError> {
        self.pubsub(&format!("axle/{axle_id}/command"), 1)
    }

    /// `hilrig/<rig>/axle/<axle>/feedback`: every answer of the axle's unit the plant consumed,
    /// for loggers. Publisher: the plant (its side thread, republishing the answer blackboard).
    pub fn axle_feedback(&self, axle_id: &str) -> Result<PubSub<AxleFeedback>, OpenError> {
        self.pubsub(&format!("axle/{axle_id}/feedback"), 1)
    }

    /// `hilrig/<rig>/unit/<unit>/hello`: schema + config hash handshake. Publisher: the unit.
    pub fn unit_hello(&self, unit_id: &str) -> Result<PubSub<UnitHello>, OpenError> {
        self.pubsub(&format!("unit/{unit_id}/hello"), 1)
    }

    /// `hilrig/<rig>/rig`: the rig description. Publisher: the plant.
    pub fn rig_description(&self) -> Result<PubSub<RigDescription>, OpenError> {
        self.pubsub("rig", 1)
    }

    /// `hilrig/<rig>/status`: rig state changes with reasons. Publisher: the plant.
    pub fn status(&self) -> Result<PubSub<RigStatus>, OpenError> {
        self.pubsub("status", 1)
    }

    /// `hilrig/<rig>/events`: limit crossings, rejected answers, lost units, stop requests.
    /// Publisher: the plant (its side thread).
    pub fn events(&self) -> Result<PubSub<RigEvent>, OpenError> {
        self.pubsub("events", 1)
    }

    /// `hilrig/<rig>/control`: stop and e-stop requests (`hilrig stop`). Server: the plant (one);
    /// clients: anyone.
    pub fn control(&self) -> Result<Control, OpenError> {
        let (full, name) = self.name("control")?;
        self.node
            .service_builder(&name)
            .request_response::<ControlRequest, ControlResponse>()
            .max_servers(1)
            .max_clients(MAX_EVENT_PORTS)
            .max_nodes(MAX_NODES)
            .max_active_requests_per_client(2)
            .max_response_buffer_size(2)
            .open_or_create()
            .map_err(|e| OpenError {
                service: full,
                reason: format!("{e:?}"),
                kind: OpenErrorKind::Other,
            })
    }

    /// `hilrig/<rig>/logger/progress`: how far each logger has received. Publishers: loggers.
    pub fn logger_progress(&self) -> Result<PubSub<LoggerProgress>, OpenError> {
        self.pubsub("logger/progress", MAX_EVENT_PORTS)
    }

    /// `hilrig/<rig>/tick`: the plant notifies after publishing a tick's commands; units wake on it.
    pub fn tick_event(&self) -> Result<EventService, OpenError> {
        self.event("tick")
    }

    /// `hilrig/<rig>/plant/wake`: units notify after publishing feedback (event id
    /// [`wake_event_unit`]), loggers after receiving ([`WAKE_EVENT_LOGGER`]). The plant waits on
    /// it in lockstep mode only.
    pub fn plant_wake_event(&self) -> Result<EventService, OpenError> {
        self.event("plant/wake")
    }
}
