//! `hilrig bridge CONFIG --host NAME`: one per host of a rig whose stands are not all on the
//! plant's machine. It carries the unit services between this host's iceoryx2 domain and the
//! other hosts' bridges over Zenoh, so that neither the plant nor a dyno knows the difference.
//!
//! Why a process of its own and Zenoh: shared memory ends at the machine's edge, and a socket
//! protocol of our own would have to solve what Zenoh already solves (discovery we do not want,
//! reconnection, flow control, framing, liveliness). iceoryx2's own bridge ("link") is a
//! prototype in 0.10, relays whole services generically and cannot stand in for a blackboard, so
//! hilrig relays its few unit services itself, on the `zenoh` crate, TCP only.
//!
//! What each side stands in for:
//! - On the **plant's host**, for each remote unit, the bridge plays the unit: it writes the
//!   unit's answer blackboard, publishes its hello and wakes the plant ([`plant_side`]). The
//!   plant treats it like any local unit: same handshake (the hello is the remote unit's own,
//!   with its schema version and config hash), same supervision, its own budgets
//!   (`[[unit]] latency_budget_ticks`, `stale_feedback_ticks`).
//! - On a **unit's host**, the bridge plays the plant: it writes the axle's setpoint
//!   blackboard, publishes the rig description and notifies the tick ([`unit_side`]). The dyno's
//!   watchdog guards the stand as it does locally: a cut link is silence, and silence is a safe
//!   state within the unit's budget.
//!
//! Per unit two Zenoh keys carry [`hilrig_ipc_schema::wire`] messages: `hilrig/<rig>/unit/<id>/down`
//! (commands, rig description) and `…/up` (answers, hello); reliable, blocking, express,
//! real-time priority. Each key has one publisher, so messages arrive in order. A liveliness
//! token `hilrig/<rig>/bridge/<host>` per bridge tells the others when a link goes.
//!
//! Only the endpoints the config names are opened (the host's `listen`, its peers' for
//! connecting); multicast and gossip scouting are off. The link is QUIC, whose TLS 1.3
//! handshake authenticates both ends ([`link`]): a peer without a certificate of the rig's CA is refused in the
//! handshake, before it has a Zenoh session, and counted ([`refusals`]); a rig that says
//! `insecure_link = true` runs plain TCP instead, which every process says at start.
//!
//! The bridge is not on any hard-timed path: it may allocate and lock; the plant and the dyno
//! never wait for it except where they would wait for a unit or a plant anyway.

#![warn(missing_docs)]

mod link;
mod plant_side;
mod refusals;
mod unit_side;

use anyhow::{Result, anyhow, bail};
use hilrig_config::Rig;
use hilrig_results::BridgeReport;
use hilrig_runtime::{clock, exit, shutdown};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;
use zenoh::Wait;

pub use link::zenoh_config;

/// How `hilrig bridge` was asked to run.
#[derive(Clone, Debug)]
pub struct BridgeOptions {
    /// The `[[host]]` this bridge runs on.
    pub host: String,
    /// Give up when nothing was relayed for this long after start, s.
    pub start_timeout_s: f64,
}

/// State both relay threads share with the main thread.
pub(crate) struct Shared {
    /// Set once the bridge should end (both threads then return).
    pub(crate) stop: AtomicBool,
    /// Counters for the outcome.
    pub(crate) down: AtomicU64,
    pub(crate) up: AtomicU64,
    pub(crate) refused: AtomicU64,
    /// The first reason the bridge must end with a fault, if any.
    pub(crate) fault: Mutex<Option<String>>,
    /// Units whose hello arrived since the plant side last sent them the rig description
    /// (bit = index in the rig): a unit that (re)starts gets it again.
    pub(crate) resend_description: AtomicU64,
    /// `CLOCK_MONOTONIC` of the first relayed message, ns (0 before).
    pub(crate) first_relay_ns: AtomicU64,
    /// Unit side: bit = unit index, set once the plant's first command for it arrived (its
    /// hello got through and need not be sent again).
    pub(crate) commanded: AtomicU64,
}

impl Shared {
    fn new() -> Self {
        Self {
            stop: AtomicBool::new(false),
            down: AtomicU64::new(0),
            up: AtomicU64::new(0),
            refused: AtomicU64::new(0),
            fault: Mutex::new(None),
            resend_description: AtomicU64::new(0),
            first_relay_ns: AtomicU64::new(0),
            commanded: AtomicU64::new(0),
        }
    }

    pub(crate) fn stopping(&self) -> bool {
        self.stop.load(Ordering::Acquire)
    }

    pub(crate) fn request_stop(&self) {
        self.stop.store(true, Ordering::Release);
    }

    /// Ends the bridge with a fault (the first reason wins).
    pub(crate) fn fail(&self, reason: String) {
        let mut fault = self.fault.lock().unwrap_or_else(|e| e.into_inner());
        if fault.is_none() {
            eprintln!("bridge: {reason}");
            *fault = Some(reason);
        }
        drop(fault);
        self.request_stop();
    }

    /// A message that is not relayed: counted; one from another schema ends the bridge (the
    /// hosts run different hilrig versions), anything else is logged and ignored.
    pub(crate) fn refuse(
        &self,
        from: &str,
        what: Result<hilrig_ipc_schema::wire::Message, hilrig_ipc_schema::wire::WireError>,
    ) {
        self.refused.fetch_add(1, Ordering::Relaxed);
        match what {
            Err(e @ hilrig_ipc_schema::wire::WireError::Schema { .. }) => {
                self.fail(format!("refused {from}: {e}"))
            }
            Err(e) => eprintln!("bridge: a message from {from} was refused: {e}"),
            Ok(m) => {
                eprintln!("bridge: {from} sent a message of the other direction ({m:?}); ignored")
            }
        }
    }

    pub(crate) fn relayed(&self, counter: &AtomicU64) {
        counter.fetch_add(1, Ordering::Relaxed);
        let _ = self.first_relay_ns.compare_exchange(
            0,
            clock::now_ns(),
            Ordering::Relaxed,
            Ordering::Relaxed,
        );
    }
}

/// Which side of the link this host is, and the units it relays (indices into `rig.units`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Role {
    /// The plant's host: it stands in for these remote units.
    Plant(Vec<usize>),
    /// A unit's host: it stands in for the plant, for these local units.
    Units(Vec<usize>),
}

/// The role of host `host` in `rig`, or why it has none.
pub fn role(rig: &Rig, host: &str) -> Result<Role> {
    if rig.host(host).is_none() {
        let names: Vec<&str> = rig.hosts.iter().map(|h| h.name.as_str()).collect();
        bail!(
            "{}: no [[host]] named '{host}' (hosts: {})",
            rig.source.label,
            if names.is_empty() {
                "none: this rig runs on one machine and needs no bridge".to_string()
            } else {
                names.join(", ")
            }
        );
    }
    if rig.plant_host.as_deref() == Some(host) {
        let remote: Vec<usize> = (0..rig.units.len())
            .filter(|&i| rig.is_remote(&rig.units[i]))
            .collect();
        if remote.is_empty() {
            bail!(
                "{}: host '{host}' runs the plant, and every unit runs there too: no bridge needed",
                rig.source.label
            );
        }
        Ok(Role::Plant(remote))
    } else {
        let local: Vec<usize> = (0..rig.units.len())
            .filter(|&i| rig.units[i].host.as_deref() == Some(host))
            .collect();
        if local.is_empty() {
            bail!(
                "{}: no [[unit]] runs on host '{host}' (`host = \"{host}\"`), and the plant runs \
                 on '{}': nothing to bridge here",
                rig.source.label,
                rig.plant_host.as_deref().unwrap_or("?")
            );
        }
        Ok(Role::Units(local))
    }
}

/// Runs the bridge of `options.host` until the rig ends, its units end, or a signal. It installs
/// the process's global `tracing` subscriber (the counter of refused peers): call it once per
/// process.
pub fn run(rig: &Rig, options: &BridgeOptions) -> Result<BridgeReport> {
    let role = role(rig, &options.host)?;
    let config = zenoh_config(rig, &options.host)?;
    refusals::install()?;
    let refused_before = refusals::count();
    let session = link::open(config, rig, &options.host)?;
    let shared = Arc::new(Shared::new());
    let started_ns = clock::now_ns();
    let names = |units: &[usize]| {
        units
            .iter()
            .map(|&u| format!("'{}'", rig.units[u].id))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let threads: Vec<std::thread::JoinHandle<Result<()>>> = match &role {
        Role::Plant(units) => {
            eprintln!(
                "bridge[{}]: host '{}' (the plant's): standing in for remote unit(s) {}",
                rig.name,
                options.host,
                names(units)
            );
            start_relays(
                rig,
                units,
                &session,
                &shared,
                [
                    ("bridge-up", plant_side::up),
                    ("bridge-down", plant_side::down),
                ],
            )?
        }
        Role::Units(units) => {
            eprintln!(
                "bridge[{}]: host '{}': standing in for the plant (host '{}') for unit(s) {}",
                rig.name,
                options.host,
                rig.plant_host.as_deref().unwrap_or("?"),
                names(units)
            );
            start_relays(
                rig,
                units,
                &session,
                &shared,
                [
                    ("bridge-down", unit_side::down),
                    ("bridge-up", unit_side::up),
                ],
            )?
        }
    };
    // Installed after the ports exist (iceoryx2 replaces handlers when it creates them).
    shutdown::install();
    let mut peers = link::Peers::watch(&session, rig, &options.host)?;
    let mut signal = None;
    while !shared.stopping() {
        peers.poll(Duration::from_millis(20), &shared, &role);
        if let Some(s) = shutdown::requested() {
            signal = Some(s);
            shared.request_stop();
        }
        if shared.first_relay_ns.load(Ordering::Relaxed) == 0
            && clock::now_ns().saturating_sub(started_ns) as f64 * 1e-9 > options.start_timeout_s
        {
            shared.fail(format!(
                "nothing to relay within {} s: are the plant, the units and the other hosts' \
                 bridges running, and can this host reach {}?",
                options.start_timeout_s,
                peers.describe_endpoints()
            ));
        }
    }
    let mut thread_error = None;
    for t in threads {
        match t.join() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => thread_error = thread_error.or(Some(format!("{e:#}"))),
            Err(_) => thread_error = thread_error.or(Some("a relay thread panicked".to_string())),
        }
    }
    drop(peers);
    link::close(session);
    let fault = shared
        .fault
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .take();
    let (exit_code, message) = match (thread_error, fault, signal) {
        (Some(e), _, _) => (exit::INTERNAL, e),
        (None, Some(f), _) => (exit::FAULT, f),
        (None, None, Some(s)) => (exit::ABORTED, format!("stopped by signal {s}")),
        (None, None, None) => (exit::OK, "the rig ended; every message relayed".to_string()),
    };
    Ok(BridgeReport {
        exit_code,
        message,
        down: shared.down.load(Ordering::Relaxed),
        up: shared.up.load(Ordering::Relaxed),
        refused: shared.refused.load(Ordering::Relaxed),
        refused_peers: refusals::count() - refused_before,
    })
}

/// `hilrig/<rig>/unit/<id>/<direction>`.
pub(crate) fn unit_key(rig: &Rig, unit: usize, direction: &str) -> String {
    format!(
        "hilrig/{}/unit/{}/{direction}",
        rig.name, rig.units[unit].id
    )
}

/// The unit a key `hilrig/<rig>/unit/<id>/<direction>` names, among `units`: its position in
/// `units` and its index in the rig.
pub(crate) fn unit_of_key(rig: &Rig, units: &[usize], key: &str) -> Option<(usize, usize)> {
    let id = key
        .strip_prefix(&format!("hilrig/{}/unit/", rig.name))?
        .split('/')
        .next()?;
    units
        .iter()
        .copied()
        .enumerate()
        .find(|&(_, u)| rig.units[u].id == id)
}

/// One relay thread's body: `ready` gets `Ok` once its services exist (or the error).
pub(crate) type Relay = fn(
    &Rig,
    &[usize],
    &zenoh::Session,
    &Shared,
    &std::sync::mpsc::Sender<Result<()>>,
) -> Result<()>;

/// Starts a side's two relay threads. The first creates the single-writer services that make
/// this bridge the only one for its units (a second bridge, or a process of the wrong role,
/// is refused there); the second starts once it is ready. Either ending ends the bridge.
pub(crate) fn start_relays(
    rig: &Rig,
    units: &[usize],
    session: &zenoh::Session,
    shared: &Arc<Shared>,
    relays: [(&str, Relay); 2],
) -> Result<Vec<std::thread::JoinHandle<Result<()>>>> {
    let mut threads = Vec::new();
    for (name, relay) in relays {
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<()>>();
        let (rig, units, session, shared) =
            (rig.clone(), units.to_vec(), session.clone(), shared.clone());
        threads.push(
            std::thread::Builder::new()
                .name(name.into())
                .spawn(move || {
                    let result = relay(&rig, &units, &session, &shared, &ready_tx);
                    if let Err(e) = &result {
                        let _ = ready_tx.send(Err(anyhow!("{e:#}")));
                    }
                    shared.request_stop();
                    result
                })?,
        );
        ready_rx
            .recv()
            .map_err(|_| anyhow!("the {name} thread ended before it was ready"))??;
    }
    Ok(threads)
}

/// The publisher of unit `unit`'s `direction` key: reliable, blocking (lockstep needs every
/// message), express (no batching delay), real-time priority.
pub(crate) fn relay_publisher(
    session: &zenoh::Session,
    rig: &Rig,
    unit: usize,
    direction: &str,
) -> Result<zenoh::pubsub::Publisher<'static>> {
    session
        .declare_publisher(unit_key(rig, unit, direction))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .priority(zenoh::qos::Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| anyhow!("cannot publish for unit '{}': {e}", rig.units[unit].id))
}

/// How often a side checks that the processes it stands in for still run.
pub(crate) const ALIVE_CHECK: Duration = Duration::from_millis(100);

/// How long a side keeps relaying after the rig's end, so the last answers get through.
pub(crate) const LINGER: Duration = Duration::from_millis(300);

/// A blackboard another process writes (the plant's setpoint, a dyno's answer), kept open, and
/// its one entry.
pub(crate) struct Board<T: Copy + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static> {
    _service: hilrig_ipc_schema::Blackboard,
    pub(crate) entry: iceoryx2::port::reader::EntryHandle<hilrig_ipc_schema::Ipc, u64, T>,
}

impl<T: Copy + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static> Board<T> {
    /// Opens `slot`'s blackboard once its writer has created it (`open` is the `RigServices`
    /// opener); until then `slot` stays `None`. Any other failure is an error.
    pub(crate) fn open_into(
        slot: &mut Option<Board<T>>,
        open: impl FnOnce() -> Result<hilrig_ipc_schema::Blackboard, hilrig_ipc_schema::OpenError>,
    ) -> Result<()> {
        if slot.is_some() {
            return Ok(());
        }
        match open() {
            Ok(service) => {
                let entry = service
                    .reader_builder()
                    .create()
                    .map_err(ipc("cannot read a blackboard"))?
                    .entry::<T>(&hilrig_ipc_schema::ENTRY_KEY)
                    .map_err(ipc("blackboard entry"))?;
                *slot = Some(Board {
                    _service: service,
                    entry,
                });
                Ok(())
            }
            Err(e) if e.kind == hilrig_ipc_schema::OpenErrorKind::Missing => Ok(()),
            Err(e) => Err(anyhow!(e)),
        }
    }
}

/// Sends one encoded message for unit `unit` (Zenoh copies it; the bridge is off the hard-timed
/// path).
pub(crate) fn put(
    publisher: &zenoh::pubsub::Publisher<'_>,
    bytes: &[u8],
    unit: &str,
) -> Result<()> {
    publisher
        .put(bytes.to_vec())
        .wait()
        .map_err(|e| anyhow!("cannot send for unit '{unit}': {e}"))
}

/// An iceoryx2 error as text.
pub(crate) fn ipc<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> anyhow::Error + '_ {
    move |e| anyhow!("{what}: {e:?}")
}
