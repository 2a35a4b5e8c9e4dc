//! A unit's host: the bridge stands in for the plant.
//!
//! - down thread: receives the plant's commands and rig description, writes each command into
//!   the axle's setpoint blackboard and notifies the tick (the dyno wakes on it), publishes the
//!   description;
//! - up thread: wakes on the dyno's answer event, sends every new answer to the plant's host,
//!   and the unit's hello (again every half second until the plant's first command arrives: a
//!   message sent before the other bridge listens is gone). It ends the bridge once every unit
//!   has ended: after the rig's end, a watchdog or a fault.

use crate::{ALIVE_CHECK, Board, LINGER, Shared, ipc, put, relay_publisher, unit_of_key};
use anyhow::{Result, anyhow};
use hilrig_config::Rig;
use hilrig_ipc_schema::wire::{self, Message};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, ENTRY_KEY, OpenErrorKind, RigServices, UnitHello, unit_status,
};
use hilrig_runtime::node;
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
    let mut setpoints = Vec::new();
    for &u in units {
        let axle_id = &rig.axles[rig.units[u].axle].id;
        let service = node::create_reclaiming(&node, || services.create_axle_setpoint(axle_id))
            .map_err(|e| {
                if e.kind == OpenErrorKind::Exists {
                    anyhow!(
                        "axle '{axle_id}''s setpoints already have a writer on this host (a \
                         second bridge, or a plant): one bridge per host"
                    )
                } else {
                    anyhow!(e)
                }
            })?;
        let entry = service
            .writer_builder()
            .create()
            .map_err(ipc("cannot write a setpoint"))?
            .entry::<AxleCommand>(&ENTRY_KEY)
            .map_err(ipc("setpoint entry"))?;
        setpoints.push((service, entry));
    }
    let tick = services
        .tick_event()?
        .notifier_builder()
        .create()
        .map_err(ipc("cannot notify the tick"))?;
    let description = services
        .rig_description()?
        .publisher_builder()
        .create()
        .map_err(ipc("cannot publish the rig description"))?;
    let subscriber = session
        .declare_subscriber(format!("hilrig/{}/unit/*/down", rig.name))
        .wait()
        .map_err(|e| anyhow!("cannot subscribe to the plant: {e}"))?;
    let _ = ready.send(Ok(()));
    while !shared.stopping() {
        let Ok(Some(sample)) = subscriber.recv_timeout(Duration::from_millis(10)) else {
            continue;
        };
        let Some((i, u)) = unit_of_key(rig, units, sample.key_expr().as_str()) else {
            // Another host's unit: not for this bridge.
            continue;
        };
        match wire::decode(&sample.payload().to_bytes()) {
            Ok(Message::Command(command)) => {
                setpoints[i].1.update_with_copy(command);
                let _ = tick.notify();
                shared.commanded.fetch_or(1 << u, Ordering::AcqRel);
                shared.relayed(&shared.down);
            }
            Ok(Message::Rig(d)) => {
                description
                    .send_copy(d)
                    .map_err(ipc("cannot publish the rig description"))?;
                shared.relayed(&shared.down);
            }
            other => shared.refuse(
                &format!(
                    "the plant's host '{}'",
                    rig.plant_host.as_deref().unwrap_or("?")
                ),
                other,
            ),
        }
    }
    // The dyno reads its last command (a terminal state) before the blackboard may go.
    std::thread::sleep(LINGER);
    drop(setpoints);
    Ok(())
}

/// Hellos are sent again this often until the plant's first command for the unit arrives.
const HELLO_REPEAT: Duration = Duration::from_millis(500);

pub(crate) fn up(
    rig: &Rig,
    units: &[usize],
    session: &zenoh::Session,
    shared: &Shared,
    ready: &std::sync::mpsc::Sender<Result<()>>,
) -> Result<()> {
    let node = node::create("bridge-up")?;
    let services = RigServices::new(&node, &rig.name);
    let wake = services
        .plant_wake_event()?
        .listener_builder()
        .create()
        .map_err(ipc("cannot listen to the units' answers"))?;
    let mut hellos = Vec::new();
    let mut publishers = Vec::new();
    for &u in units {
        hellos.push(
            services
                .unit_hello(&rig.units[u].id)?
                .subscriber_builder()
                .buffer_size(4)
                .create()
                .map_err(ipc("cannot subscribe to a unit's hello"))?,
        );
        publishers.push(relay_publisher(session, rig, u, "up")?);
    }
    let _ = ready.send(Ok(()));
    let n = units.len();
    let mut answers: Vec<Option<Board<AxleFeedback>>> = (0..n).map(|_| None).collect();
    let mut last_answer_ns = vec![0u64; n];
    let mut hello: Vec<Option<(UnitHello, Instant)>> = vec![None; n];
    let mut ended: Vec<Option<String>> = vec![None; n];
    let mut last_alive_check = Instant::now();
    let mut bytes = Vec::with_capacity(512);
    let mut ended_at: Option<Instant> = None;
    while !shared.stopping() {
        if let Some(at) = ended_at
            && at.elapsed() > LINGER
        {
            break;
        }
        let _ = wake.timed_wait(|_| {}, Duration::from_millis(5));
        for (i, &u) in units.iter().enumerate() {
            let unit = &rig.units[u];
            while let Ok(Some(h)) = hellos[i].receive() {
                hello[i] = Some((*h, Instant::now() - HELLO_REPEAT));
            }
            if let Some((h, sent_at)) = &mut hello[i]
                && shared.commanded.load(Ordering::Acquire) & (1 << u) == 0
                && sent_at.elapsed() >= HELLO_REPEAT
            {
                wire::encode(&Message::Hello(*h), &mut bytes);
                put(&publishers[i], &bytes, &unit.id)?;
                shared.relayed(&shared.up);
                *sent_at = Instant::now();
            }
            Board::open_into(&mut answers[i], || {
                services.open_axle_answer(&rig.axles[unit.axle].id)
            })?;
            let Some(answer) = &answers[i] else {
                continue;
            };
            let value = *answer.entry.get();
            if value.answered_ns == last_answer_ns[i] {
                continue;
            }
            last_answer_ns[i] = value.answered_ns;
            wire::encode(&Message::Feedback(value), &mut bytes);
            put(&publishers[i], &bytes, &unit.id)?;
            shared.relayed(&shared.up);
            if value.status & unit_status::ENDED != 0 && ended[i].is_none() {
                ended[i] = Some(describe_end(value.status));
            }
        }
        if last_alive_check.elapsed() >= ALIVE_CHECK {
            last_alive_check = Instant::now();
            for i in 0..n {
                if let Some((h, _)) = &hello[i]
                    && ended[i].is_none()
                    && !hilrig_runtime::process_runs(h.pid)
                {
                    ended[i] = Some("its process ended".to_string());
                }
            }
        }
        if ended_at.is_none() && ended.iter().all(Option::is_some) {
            ended_at = Some(Instant::now());
        }
    }
    // A unit that left on its own (watchdog, fault) ends this bridge with a fault.
    for (i, &u) in units.iter().enumerate() {
        if let Some(why) = &ended[i]
            && why != "safe state"
        {
            shared.fail(format!("unit '{}' ended: {why}", rig.units[u].id));
        }
    }
    Ok(())
}

/// Why a unit's final answer says it left.
fn describe_end(status: u32) -> String {
    if status & unit_status::WATCHDOG != 0 {
        "its watchdog fired (no fresh command from the plant within its budget)".to_string()
    } else if status & unit_status::FAULT != 0 {
        "it faulted (see its log)".to_string()
    } else {
        "safe state".to_string()
    }
}
