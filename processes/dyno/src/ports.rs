//! The unit's iceoryx2 ports: its answer blackboard (created first, so a second process for the
//! same unit is refused), its hello, the rig description, the tick event it wakes on, and the
//! plant's setpoint blackboard for its axle (opened once the plant has created it).
//!
//! Every answer carries the session id of the run the unit shook hands with (from the rig
//! description, or its first command when no description came), so the plant tells it from a
//! stale or foreign writer on the same blackboard.

use crate::{Inject, InjectKind};
use anyhow::{Result, anyhow};
use hilrig_config::{Rig, Unit};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, Blackboard, ENTRY_KEY, FixedStr, Ipc, NO_SESSION, OpenErrorKind,
    RigDescription, RigServices, RigState, SCHEMA_VERSION, UnitHello, wake_event_unit,
};
use hilrig_runtime::clock;
use hilrig_runtime::exit::Failure;
use hilrig_stand::StandMeasurement;
use iceoryx2::port::reader::EntryHandle;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::writer::EntryHandleMut;
use iceoryx2::prelude::*;
use std::time::Duration;

/// Everything the unit reads and writes in shared memory.
pub(crate) struct UnitPorts {
    pub(crate) answers: AnswerPort,
    hello: iceoryx2::port::publisher::Publisher<Ipc, UnitHello, ()>,
    description: iceoryx2::port::subscriber::Subscriber<Ipc, RigDescription, ()>,
    /// The newest rig description received.
    described: Option<RigDescription>,
    pub(crate) tick: iceoryx2::port::listener::Listener<Ipc>,
    /// The setpoint blackboard exists once the plant runs; opened while waiting for it.
    commands: Option<Setpoint>,
    axle_id: String,
    rig_name: String,
    /// The process's iceoryx2 node; it outlives every port (dropped last).
    _node: Node<Ipc>,
}

impl UnitPorts {
    /// Opens unit `unit_index`'s ports in `rig`, the answer blackboard first.
    pub(crate) fn open(rig: &Rig, unit: &Unit, unit_index: usize) -> Result<UnitPorts> {
        let axle_id = rig.axles[unit.axle].id.clone();
        let node = hilrig_runtime::node::create(&format!("dyno-{}", unit.id))?;
        let services = RigServices::new(&node, &rig.name);
        // The answer blackboard first: a second process for this unit fails here.
        let answer_service = hilrig_runtime::node::create_reclaiming(&node, || {
            services.create_axle_answer(&axle_id)
        })
        .map_err(|e| {
            if e.kind == OpenErrorKind::Exists {
                anyhow!(Failure::fault(format!(
                    "unit '{}' of rig '{}' is already running (another dyno process writes axle \
                     '{axle_id}''s answers): one process per unit",
                    unit.id, rig.name
                )))
            } else {
                anyhow!(e)
            }
        })?;
        let entry = answer_service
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
            entry,
            wake: services
                .plant_wake_event()?
                .notifier_builder()
                .create()
                .map_err(|e| anyhow!("cannot notify the plant: {e:?}"))?,
            wake_id: EventId::new(wake_event_unit(unit_index)),
            unit_index,
            session_id: NO_SESSION,
            _service: answer_service,
        };
        Ok(UnitPorts {
            answers,
            hello,
            description,
            described: None,
            tick,
            commands: None,
            axle_id,
            rig_name: rig.name.clone(),
            _node: node,
        })
    }

    /// Says hello to the plant: this unit, its schema version (another with `--inject schema`)
    /// and the config's hash.
    pub(crate) fn send_hello(&self, rig: &Rig, unit: &Unit, inject: Option<Inject>) -> Result<()> {
        let schema_version = match inject {
            Some(Inject {
                kind: InjectKind::Schema,
                ..
            }) => SCHEMA_VERSION + 1,
            _ => SCHEMA_VERSION,
        };
        self.hello
            .send_copy(UnitHello {
                unit_id: FixedStr::new_truncated(&unit.id),
                schema_version,
                pid: std::process::id(),
                config_hash: rig.source.hash,
            })
            .map_err(|e| anyhow!("cannot send hello: {e:?}"))?;
        Ok(())
    }

    /// Waiting for the plant: keeps every connection set up, so the first answer does not pay
    /// for mapping the peers' memory.
    pub(crate) fn keep_connections(&self) {
        let _ = self.hello.update_connections();
        let _ = self.answers.wake.update_connections();
    }

    /// The newest command in the setpoint blackboard, once a plant has written one (its
    /// initial value says "idle"). Opens the blackboard when the plant has created it.
    pub(crate) fn newest_command(&mut self) -> Result<Option<AxleCommand>> {
        if self.commands.is_none() {
            self.open_setpoint()?;
        }
        Ok(self.commands.as_ref().and_then(|setpoint| {
            let c = *setpoint.entry.get();
            (RigState::from_wire(c.rig_state) != RigState::Idle).then_some(c)
        }))
    }

    fn open_setpoint(&mut self) -> Result<()> {
        let axle_id = &self.axle_id;
        let services = RigServices::new(&self._node, &self.rig_name);
        match services.open_axle_setpoint(axle_id) {
            Ok(service) => {
                let entry = service
                    .reader_builder()
                    .create()
                    .map_err(|e| anyhow!("cannot read axle '{axle_id}''s setpoint: {e:?}"))?
                    .entry::<AxleCommand>(&ENTRY_KEY)
                    .map_err(|e| anyhow!("setpoint entry of axle '{axle_id}': {e:?}"))?;
                self.commands = Some(Setpoint {
                    _service: service,
                    entry,
                });
                Ok(())
            }
            Err(e) if e.kind == OpenErrorKind::Missing => Ok(()),
            Err(e) => Err(anyhow!(e)),
        }
    }

    /// The plant's newest rig description (`None`: it sent none yet).
    pub(crate) fn description(&mut self) -> Option<&RigDescription> {
        while let Ok(Some(d)) = self.description.receive() {
            self.described = Some(*d);
        }
        self.described.as_ref()
    }
}

/// The plant's setpoint blackboard for this unit's axle (kept alive) and its entry.
struct Setpoint {
    _service: Blackboard,
    entry: EntryHandle<Ipc, u64, AxleCommand>,
}

/// Where the unit answers the plant: its answer blackboard entry and the plant's wake event.
pub(crate) struct AnswerPort {
    entry: EntryHandleMut<Ipc, u64, AxleFeedback>,
    wake: iceoryx2::port::notifier::Notifier<Ipc>,
    wake_id: EventId,
    unit_index: usize,
    /// The session id of the run this unit shook hands with, in every answer
    /// ([`NO_SESSION`] until it knows one).
    session_id: u64,
    /// The answer blackboard (kept alive).
    _service: Blackboard,
}

impl AnswerPort {
    /// The run whose session id every answer carries from now on.
    pub(crate) fn bind(&mut self, session_id: u64) {
        self.session_id = session_id;
    }

    /// The session id answers carry ([`NO_SESSION`] before [`AnswerPort::bind`]).
    pub(crate) fn session_id(&self) -> u64 {
        self.session_id
    }

    /// Writes an answer, with the run's session id, and wakes the plant (the hard-timed path:
    /// no allocation).
    pub(crate) fn answer(&self, feedback: AxleFeedback) {
        self.entry.update_with_copy(AxleFeedback {
            session_id: self.session_id,
            ..feedback
        });
        let _ = self.wake.notify_with_custom_event_id(self.wake_id);
    }

    /// The unit's last answer (`status` says why it leaves), then a moment so the plant reads
    /// it before the blackboard disappears.
    pub(crate) fn publish_final(&self, tick: Option<u64>, status: u32, m: StandMeasurement) {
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

/// How long a unit keeps its ports after its last answer.
const FINAL_LINGER: Duration = Duration::from_millis(100);

/// An answer to command `tick` from the stand's measurement `m` (`status`: why it answers).
pub(crate) fn to_feedback(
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
        session_id: NO_SESSION,
    }
}
