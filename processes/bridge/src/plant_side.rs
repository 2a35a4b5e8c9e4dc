//! The plant's host: the bridge stands in for each remote unit.
//!
//! - down thread: wakes on the plant's tick event, reads each remote unit's setpoint blackboard
//!   and sends every new command (and the rig description) to the unit's host;
//! - up thread: receives the units' answers and hellos, writes each answer into the unit's
//!   answer blackboard (stamped with this host's clock, so the plant's round trip is measured on
//!   one clock) and wakes the plant, publishes each hello as the unit's own.

use crate::{ALIVE_CHECK, Board, LINGER, Shared, ipc, put, relay_publisher, unit_of_key};
use anyhow::{Result, anyhow};
use hilrig_config::Rig;
use hilrig_ipc_schema::wire::{self, Message};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, ENTRY_KEY, OpenErrorKind, RigDescription, RigServices, RigState,
    wake_event_unit,
};
use hilrig_runtime::{clock, node};
use iceoryx2::prelude::EventId;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use zenoh::Wait;

pub(crate) fn down(
    rig: &Rig,
    units: &[usize],
    session: &zenoh::Session,
    shared: &Shared,
    ready: &std::sync::mpsc::Sender<Result<()>>,
) -> Result<()> {
    let node = node::create("bridge-down")?;
    let services = RigServices::new(&node, &rig.name);
    let tick = services
        .tick_event()?
        .listener_builder()
        .create()
        .map_err(ipc("cannot listen to the plant's tick"))?;
    let description = services
        .rig_description()?
        .subscriber_builder()
        .buffer_size(2)
        .create()
        .map_err(ipc("cannot subscribe to the rig description"))?;
    let mut publishers = Vec::new();
    for &u in units {
        publishers.push(relay_publisher(session, rig, u, "down")?);
    }
    let _ = ready.send(Ok(()));
    let mut setpoints: Vec<Option<Board<AxleCommand>>> = units.iter().map(|_| None).collect();
    let mut sent: Vec<Option<(u64, u32)>> = vec![None; units.len()];
    let mut ended: Vec<bool> = vec![false; units.len()];
    let mut rig_description: Option<RigDescription> = None;
    let mut bytes = Vec::with_capacity(512);
    let mut ended_at: Option<Instant> = None;
    let mut last_alive_check = Instant::now();
    loop {
        if shared.stopping() {
            return Ok(());
        }
        // A plant that dies without ending the rig (SIGKILL) ends the bridge: the remote units'
        // watchdogs have already acted on the silence.
        if let Some(d) = &rig_description
            && ended_at.is_none()
            && last_alive_check.elapsed() >= ALIVE_CHECK
        {
            last_alive_check = Instant::now();
            if !node::is_alive("plant", d.plant_pid).unwrap_or(true) {
                shared.fail(format!(
                    "the plant (pid {}) ended without ending the rig",
                    d.plant_pid
                ));
                return Ok(());
            }
        }
        if let Some(at) = ended_at
            && at.elapsed() > LINGER
        {
            return Ok(());
        }
        let _ = tick.timed_wait(|_| {}, Duration::from_millis(5));
        let mut fresh_description = false;
        while let Ok(Some(d)) = description.receive() {
            rig_description = Some(*d);
            fresh_description = true;
        }
        let resend = shared.resend_description.swap(0, Ordering::AcqRel);
        if let Some(d) = &rig_description {
            for (i, &u) in units.iter().enumerate() {
                if fresh_description || resend & (1 << u) != 0 {
                    wire::encode(&Message::Rig(*d), &mut bytes);
                    put(&publishers[i], &bytes, &rig.units[u].id)?;
                    shared.relayed(&shared.down);
                }
            }
        } else {
            // Nothing goes down before the unit knows the rig (its mode, from the description).
            continue;
        }
        for (i, &u) in units.iter().enumerate() {
            let axle_id = &rig.axles[rig.units[u].axle].id;
            Board::open_into(&mut setpoints[i], || services.open_axle_setpoint(axle_id))?;
            let Some(setpoint) = &setpoints[i] else {
                continue;
            };
            let command = *setpoint.entry.get();
            let state = RigState::from_wire(command.rig_state);
            let key = (command.tick, command.rig_state);
            // The blackboard's initial value says idle: no plant has written it yet.
            if state == RigState::Idle || sent[i] == Some(key) {
                continue;
            }
            wire::encode(&Message::Command(command), &mut bytes);
            put(&publishers[i], &bytes, &rig.units[u].id)?;
            shared.relayed(&shared.down);
            sent[i] = Some(key);
            if state.is_terminal() {
                ended[i] = true;
            }
        }
        if ended_at.is_none() && ended.iter().all(|e| *e) {
            ended_at = Some(Instant::now());
        }
    }
}

pub(crate) fn up(
    rig: &Rig,
    units: &[usize],
    session: &zenoh::Session,
    shared: &Shared,
    ready: &std::sync::mpsc::Sender<Result<()>>,
) -> Result<()> {
    let node = node::create("bridge-up")?;
    let services = RigServices::new(&node, &rig.name);
    let mut answers = Vec::new();
    let mut hellos = Vec::new();
    for &u in units {
        let unit = &rig.units[u];
        let axle_id = &rig.axles[unit.axle].id;
        let service = node::create_reclaiming(&node, || services.create_axle_answer(axle_id))
            .map_err(|e| {
                if e.kind == OpenErrorKind::Exists {
                    anyhow!(
                        "unit '{}' already has a process on this host (axle '{axle_id}''s answers \
                         exist): a remote unit runs only on its own host",
                        unit.id
                    )
                } else {
                    anyhow!(e)
                }
            })?;
        let entry = service
            .writer_builder()
            .create()
            .map_err(ipc("cannot write a unit's answers"))?
            .entry::<AxleFeedback>(&ENTRY_KEY)
            .map_err(ipc("answer entry"))?;
        answers.push((service, entry));
        hellos.push(
            services
                .unit_hello(&unit.id)?
                .publisher_builder()
                .create()
                .map_err(ipc("cannot publish a unit's hello"))?,
        );
    }
    let wake = services
        .plant_wake_event()?
        .notifier_builder()
        .create()
        .map_err(ipc("cannot notify the plant"))?;
    let subscriber = session
        .declare_subscriber(format!("hilrig/{}/unit/*/up", rig.name))
        .wait()
        .map_err(|e| anyhow!("cannot subscribe to the remote units: {e}"))?;
    let _ = ready.send(Ok(()));
    while !shared.stopping() {
        let Ok(Some(sample)) = subscriber.recv_timeout(Duration::from_millis(10)) else {
            continue;
        };
        let Some((i, u)) = unit_of_key(rig, units, sample.key_expr().as_str()) else {
            shared.refused.fetch_add(1, Ordering::Relaxed);
            continue;
        };
        let unit = &rig.units[u];
        match wire::decode(&sample.payload().to_bytes()) {
            Ok(Message::Feedback(mut answer)) => {
                // On this host's clock: the plant's round trip then covers the whole link.
                answer.answered_ns = clock::now_ns();
                answers[i].1.update_with_copy(answer);
                let _ = wake.notify_with_custom_event_id(EventId::new(wake_event_unit(u)));
                shared.relayed(&shared.up);
            }
            Ok(Message::Hello(hello)) => {
                hellos[i]
                    .send_copy(hello)
                    .map_err(ipc("cannot publish a unit's hello"))?;
                shared.resend_description.fetch_or(1 << u, Ordering::AcqRel);
                shared.relayed(&shared.up);
            }
            other => shared.refuse(
                &format!(
                    "unit '{}' (host '{}')",
                    unit.id,
                    unit.host.as_deref().unwrap_or("?")
                ),
                other,
            ),
        }
    }
    // The last answers stay readable for a moment after the plant's end.
    std::thread::sleep(LINGER);
    drop(answers);
    Ok(())
}
