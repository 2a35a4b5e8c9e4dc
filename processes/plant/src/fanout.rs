//! The fan-out thread: everything loggers read, published off the hard-timed path.
//!
//! An iceoryx2 0.10 publisher allocates a small shared state on the heap for every sample it
//! loans, and a logger attaching changes connections that publishers then set up — neither may
//! happen inside a tick. So the tick only pushes plain copies into a preallocated lock-free
//! queue ([`crossbeam::queue::ArrayQueue`], no allocation, no lock), and this thread, at normal
//! priority, publishes them: the rig description and status changes, the plant state and
//! timing, and every axle command and unit answer the tick consumed.
//!
//! Nothing is lost silently. In lockstep the tick waits for room (lockstep is paced by its
//! slowest participant anyway); in realtime a full queue drops the item and counts it
//! ([`Fanout::dropped`]): loggers then see the gap in the ticks and count it as well.
//!
//! iceoryx2 ports of `ipc::Service` belong to the thread that made them, so this thread opens
//! its own node and ports and reports whether that worked before the plant goes on.

use anyhow::{Result, anyhow};
use crossbeam::queue::ArrayQueue;
use hilrig_config::Rig;
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, Ipc, PlantState, PlantTiming, RigDescription, RigServices, RigStatus,
};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Items queued per tick at most: state, timing, and one command and one answer per axle.
const QUEUE_CAPACITY: usize = 32 * 1024;
/// How long the thread sleeps when the queue is empty. Loggers do not need low latency; a
/// millisecond batches 1–10 ticks per wake-up.
const IDLE_SLEEP: Duration = Duration::from_millis(1);
/// How often late-joining loggers get the description and status history.
const REFRESH_EVERY: Duration = Duration::from_millis(100);
/// How long the ports stay after the last item, so loggers read it before they disappear.
const FINAL_LINGER: Duration = Duration::from_millis(100);

/// One thing for loggers.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Out {
    /// The vehicle after a tick.
    State(PlantState),
    /// Live timing counters (realtime only).
    Timing(PlantTiming),
    /// The command sent to axle `.0` this tick.
    Command(u8, AxleCommand),
    /// The answer of unit `.0` the tick consumed (with `consumed_tick` set).
    Feedback(u8, AxleFeedback),
    /// A rig state change.
    Status(RigStatus),
}

/// The plant's side of the fan-out thread.
pub(crate) struct Fanout {
    queue: Arc<ArrayQueue<Out>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    /// Items dropped because the queue was full (realtime only).
    pub(crate) dropped: u64,
}

struct Publishers {
    description: Publisher<Ipc, RigDescription, ()>,
    status: Publisher<Ipc, RigStatus, ()>,
    state: Publisher<Ipc, PlantState, ()>,
    timing: Publisher<Ipc, PlantTiming, ()>,
    commands: Vec<Publisher<Ipc, AxleCommand, ()>>,
    feedback: Vec<Publisher<Ipc, AxleFeedback, ()>>,
}

/// Maps a publisher creation failure to a message; a second plant is the usual cause.
pub(crate) fn publisher_error(rig: &str, service: &str, e: impl std::fmt::Debug) -> anyhow::Error {
    let text = format!("{e:?}");
    if text.contains("ExceedsMaxSupportedPublishers") {
        anyhow!(
            "another plant is already running for rig '{rig}' (it owns '{service}'); stop it \
             first or give this rig another name"
        )
    } else {
        anyhow!("cannot publish on '{service}': {text}")
    }
}

impl Publishers {
    fn open(services: &RigServices<'_>, rig: &Rig) -> Result<Publishers> {
        let name = |tail: &str| services.service_name(tail);
        let err = |tail: &str, e: &dyn std::fmt::Debug| publisher_error(&rig.name, &name(tail), e);
        let mut commands = Vec::with_capacity(rig.axles.len());
        for axle in &rig.axles {
            let tail = format!("axle/{}/command", axle.id);
            commands.push(
                services
                    .axle_command(&axle.id)?
                    .publisher_builder()
                    .create()
                    .map_err(|e| err(&tail, &e))?,
            );
        }
        let mut feedback = Vec::with_capacity(rig.units.len());
        for unit in &rig.units {
            let axle_id = &rig.axles[unit.axle].id;
            let tail = format!("axle/{axle_id}/feedback");
            feedback.push(
                services
                    .axle_feedback(axle_id)?
                    .publisher_builder()
                    .create()
                    .map_err(|e| err(&tail, &e))?,
            );
        }
        Ok(Publishers {
            description: services
                .rig_description()?
                .publisher_builder()
                .create()
                .map_err(|e| err("rig", &e))?,
            status: services
                .status()?
                .publisher_builder()
                .create()
                .map_err(|e| err("status", &e))?,
            state: services
                .plant_state()?
                .publisher_builder()
                .create()
                .map_err(|e| err("plant/state", &e))?,
            timing: services
                .plant_timing()?
                .publisher_builder()
                .create()
                .map_err(|e| err("plant/timing", &e))?,
            commands,
            feedback,
        })
    }

    fn publish(&self, out: &Out) {
        let _ = match *out {
            Out::State(s) => self.state.send_copy(s),
            Out::Timing(t) => self.timing.send_copy(t),
            Out::Command(i, c) => self.commands[i as usize].send_copy(c),
            Out::Feedback(i, f) => self.feedback[i as usize].send_copy(f),
            Out::Status(s) => self.status.send_copy(s),
        };
    }

    fn refresh(&self) {
        let _ = self.description.update_connections();
        let _ = self.status.update_connections();
        let _ = self.state.update_connections();
        let _ = self.timing.update_connections();
        for p in &self.commands {
            let _ = p.update_connections();
        }
        for p in &self.feedback {
            let _ = p.update_connections();
        }
    }
}

impl Fanout {
    /// Starts the thread, which opens its ports and publishes `description`; returns once that
    /// worked (or with why not, e.g. another plant owns the services).
    pub(crate) fn start(rig: &Rig, description: RigDescription) -> Result<Fanout> {
        let queue = Arc::new(ArrayQueue::new(QUEUE_CAPACITY));
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel::<Result<()>>();
        let (q, s, rig) = (queue.clone(), stop.clone(), rig.clone());
        let thread = std::thread::Builder::new()
            .name("plant-fanout".into())
            .spawn(move || {
                let opened = hilrig_runtime::node::create("plant-fanout").and_then(|node| {
                    let services = RigServices::new(&node, &rig.name);
                    let publishers = Publishers::open(&services, &rig)?;
                    publishers
                        .description
                        .send_copy(description)
                        .map_err(|e| anyhow!("cannot publish the rig description: {e:?}"))?;
                    Ok((node, publishers))
                });
                let (_node, publishers) = match opened {
                    Ok(p) => {
                        let _ = ready_tx.send(Ok(()));
                        p
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                run(&q, &s, &publishers);
            })
            .map_err(|e| anyhow!("cannot start the plant's fan-out thread: {e}"))?;
        let started = ready_rx
            .recv()
            .map_err(|_| anyhow!("the plant's fan-out thread ended before it was ready"));
        let fanout = Fanout {
            queue,
            stop,
            thread: Some(thread),
            dropped: 0,
        };
        started??;
        Ok(fanout)
    }

    /// Queues `out`. `wait` (lockstep) yields until there is room; otherwise a full queue drops
    /// the item and counts it. No allocation, no lock.
    pub(crate) fn push(&mut self, out: Out, wait: bool) {
        let mut item = out;
        loop {
            match self.queue.push(item) {
                Ok(()) => return,
                Err(back) if wait => {
                    item = back;
                    std::thread::yield_now();
                }
                Err(_) => {
                    self.dropped += 1;
                    return;
                }
            }
        }
    }

    /// Publishes what is queued, keeps the ports a moment for loggers, and ends the thread.
    pub(crate) fn finish(mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Fanout {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(queue: &ArrayQueue<Out>, stop: &AtomicBool, publishers: &Publishers) {
    let mut refreshed = Instant::now();
    loop {
        // Read the flag before draining: whatever was queued before it was set goes out.
        let stopping = stop.load(Ordering::Acquire);
        while let Some(out) = queue.pop() {
            publishers.publish(&out);
        }
        if refreshed.elapsed() >= REFRESH_EVERY {
            publishers.refresh();
            refreshed = Instant::now();
        }
        if stopping {
            break;
        }
        std::thread::sleep(IDLE_SLEEP);
    }
    publishers.refresh();
    std::thread::sleep(FINAL_LINGER);
}
