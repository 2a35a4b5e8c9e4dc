//! The live view: the logger serves what it records over the Foxglove WebSocket protocol, so the
//! Foxglove app plots a running rig (`hilrig log --live`, `hilrig run --live`).
//!
//! Why here: the logger already subscribes to every topic of the rig and owns the one encoding
//! of each sample ([`crate::writer::encode`]). Serving from it adds no subscriber to the plant and
//! guarantees that a live message is, byte for byte, the JSON the MCAP file holds for the same
//! sample: same topics, same schema names and JSON Schemas, encoding `json`, and the same log
//! time (simulated time), so a Foxglove layout made on the live view works on the recording.
//!
//! What it guarantees:
//! - **The plant never waits for it**: the plant does not know it exists (it only feeds the
//!   logger's subscribers, which never block the plant either).
//! - **It never slows or stalls the recording**: it is a third thread. The receive thread hands
//!   it samples with `try_send` on its own bounded channel ([`QUEUE`] samples); when that is full
//!   the sample is dropped for the live view only and counted. The receive thread never blocks,
//!   never encodes and never touches a socket for it; encoding and serving happen on the live
//!   thread, and the Foxglove server queues per client and drops the oldest for a slow client.
//! - **Decimation by a maximum rate per topic, in wall-clock time** (`--live-rate-hz`, default
//!   [`DEFAULT_RATE_HZ`]; 0 = every sample). Each topic forwards a sample only when its next slot
//!   is due; slots are `1/rate` apart and kept on a fixed grid (no slow drift below the rate when
//!   the receive loop polls late), and after a gap the grid restarts instead of bursting. The rate
//!   is per second of wall time, not simulated time, because it exists to bound what a viewer and
//!   the socket cost: in realtime the forwarded samples are `1/rate` apart in simulated time too;
//!   in lockstep (tens of times faster than real time) they are spaced by wall time. Decimation
//!   happens in the receive thread before the channel, so a skipped sample costs one comparison.
//! - **The newest rig status always goes through**: `/rig/status` is never decimated. A status
//!   that finds the channel full is kept and retried on every pass of the receive loop (a newer
//!   one replaces it), and the latest status is sent again whenever a client subscribes to
//!   `/rig/status`, so a viewer that connects mid-run sees the rig's state at once.
//! - **Loopback by default** ([`DEFAULT_ADDR`]); another address must be asked for, and the
//!   logger then says that other machines can watch. Port 0 binds a free port. The server is
//!   bound before the logger touches shared memory or creates its file, so an address that
//!   cannot be bound stops the logger with [`LiveBindError`] (exit 2) with nothing started.

use crate::writer::{self, Sample, Topics};
use anyhow::{Context as _, Result, anyhow};
use crossbeam::channel::{Receiver, RecvTimeoutError, Sender, TrySendError};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServerHandle};
use hilrig_ipc_schema::RigStatus;
use hilrig_ipc_schema::recording::{json, topic};
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// Where the live view listens unless told otherwise: this machine only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// Highest rate per topic the live view forwards unless told otherwise, Hz.
pub const DEFAULT_RATE_HZ: f64 = 50.0;
/// Samples the receive thread may have queued for the live thread before it drops.
pub const QUEUE: usize = 4096;

/// How the live view is served.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveOptions {
    /// Address to listen on (port 0: any free port).
    pub addr: SocketAddr,
    /// Highest rate per topic, Hz of wall time; 0 forwards every sample.
    pub rate_hz: f64,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            addr: DEFAULT_ADDR.parse().expect("valid default address"),
            rate_hz: DEFAULT_RATE_HZ,
        }
    }
}

/// What the live view did in a logger run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LiveReport {
    /// The URL it served (`ws://IP:PORT`).
    pub url: String,
    /// Samples the receive thread handed to the live thread (after decimation).
    pub forwarded: u64,
    /// Samples lost to the live view because its queue was full (the recording has them).
    pub dropped: u64,
    /// Messages sent to subscribed clients.
    pub served: u64,
}

/// The live view's address could not be bound: bad usage, nothing was started.
#[derive(Debug)]
pub struct LiveBindError {
    /// The address asked for.
    pub addr: SocketAddr,
    /// Why it cannot be bound.
    pub reason: String,
}

impl std::fmt::Display for LiveBindError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "cannot serve the live view on {}: {} (choose another with --live-addr IP:PORT; port 0 takes any free port)",
            self.addr, self.reason
        )
    }
}

impl std::error::Error for LiveBindError {}

/// Checks that `addr` can be bound now (binds and releases it), for `hilrig run --live`, which
/// must refuse a taken port before it starts any process.
pub fn check_addr(addr: SocketAddr) -> Result<(), LiveBindError> {
    std::net::TcpListener::bind(addr)
        .map(drop)
        .map_err(|e| LiveBindError {
            addr,
            reason: e.to_string(),
        })
}

/// Sets a flag when a client subscribes to `/rig/status`, so the live thread sends the latest
/// status again (the server keeps no history for a client that joins late).
struct StatusOnSubscribe {
    wanted: Arc<AtomicBool>,
}

impl ServerListener for StatusOnSubscribe {
    fn on_subscribe(&self, _client: Client, channel: ChannelView) {
        if channel.topic() == topic::RIG_STATUS {
            self.wanted.store(true, Ordering::Release);
        }
    }
}

/// A bound, running Foxglove WebSocket server, before the rig's topics are known.
pub(crate) struct LiveServer {
    context: Arc<Context>,
    handle: WebSocketServerHandle,
    addr: SocketAddr,
    rate_hz: f64,
    status_wanted: Arc<AtomicBool>,
}

impl LiveServer {
    /// Binds and starts the server (its own Foxglove context: only this logger's channels).
    pub(crate) fn start(options: &LiveOptions, rig: &str) -> Result<LiveServer, LiveBindError> {
        let bind_error = |reason: String| LiveBindError {
            addr: options.addr,
            reason,
        };
        if !(options.rate_hz.is_finite() && options.rate_hz >= 0.0) {
            return Err(bind_error(format!(
                "the rate {} Hz is not a rate (use 0 for every sample)",
                options.rate_hz
            )));
        }
        let context = Context::new();
        let status_wanted = Arc::new(AtomicBool::new(false));
        let host = match options.addr {
            SocketAddr::V4(a) => a.ip().to_string(),
            SocketAddr::V6(a) => format!("[{}]", a.ip()),
        };
        let handle = context
            .websocket_server()
            .name(format!("hilrig {rig}"))
            .bind(host, options.addr.port())
            .listener(Arc::new(StatusOnSubscribe {
                wanted: status_wanted.clone(),
            }))
            .start_blocking()
            .map_err(|e| match e {
                foxglove::FoxgloveError::Bind(io) => bind_error(io.to_string()),
                other => bind_error(other.to_string()),
            })?;
        let addr = SocketAddr::new(options.addr.ip(), handle.port());
        Ok(LiveServer {
            context,
            handle,
            addr,
            rate_hz: options.rate_hz,
            status_wanted,
        })
    }

    /// The address actually bound (the real port when 0 was asked for).
    pub(crate) fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `ws://IP:PORT`.
    pub(crate) fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Advertises the rig's topics and starts the live thread; returns the receive thread's end.
    pub(crate) fn attach(self, topics: &Topics, plant_rate_hz: f64) -> Result<LiveFeed> {
        let mut channels = Vec::with_capacity(topics.len());
        for (name, kind) in topics.entries() {
            let schema = Schema::new(
                writer::schema_name(*kind),
                json::SCHEMA_ENCODING,
                writer::json_schema(*kind).into_bytes(),
            );
            let channel = self
                .context
                .channel_builder(name.as_str())
                .schema(schema)
                .message_encoding(json::MESSAGE_ENCODING)
                .build_raw()
                .map_err(|e| anyhow!("cannot advertise {name} on the live view: {e}"))?;
            channels.push(channel);
        }
        let (tx, rx) = crossbeam::channel::bounded(QUEUE);
        let url = self.url();
        let decimator = Decimator::new(period_ns_of(self.rate_hz), topics.len());
        let tick_ns = 1e9 / plant_rate_hz;
        let thread = std::thread::Builder::new()
            .name("live-view".into())
            .spawn(move || serve(self, channels, rx, tick_ns))
            .context("cannot start the live view thread")?;
        Ok(LiveFeed {
            tx: Some(tx),
            decimator,
            pending_status: None,
            forwarded: 0,
            dropped: 0,
            url,
            thread,
        })
    }
}

/// Nanoseconds between forwarded samples of one topic; 0 = every sample.
fn period_ns_of(rate_hz: f64) -> u64 {
    if rate_hz > 0.0 {
        (1e9 / rate_hz).round().max(1.0) as u64
    } else {
        0
    }
}

/// The live thread: encodes each forwarded sample as the file does and logs it to the server.
fn serve(
    server: LiveServer,
    channels: Vec<Arc<RawChannel>>,
    rx: Receiver<Sample>,
    tick_ns: f64,
) -> u64 {
    let mut text = String::with_capacity(1024);
    let mut served = 0u64;
    let mut last_status: Option<RigStatus> = None;
    let mut publish = |sample: &Sample, text: &mut String| {
        text.clear();
        if let Some((topic, time)) = writer::encode(sample, text, tick_ns)
            && let Some(channel) = channels.get(topic)
            && channel.has_sinks()
        {
            channel.log_with_meta(
                text.as_bytes(),
                PartialMetadata {
                    log_time: Some(time),
                },
            );
            served += 1;
        }
    };
    loop {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(sample) => {
                if let Sample::Status(s) = &sample {
                    last_status = Some(*s);
                }
                publish(&sample, &mut text);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if server.status_wanted.swap(false, Ordering::AcqRel)
            && let Some(s) = last_status
        {
            publish(&Sample::Status(s), &mut text);
        }
    }
    // A graceful close (clients get a Close frame), bounded: a client that stopped reading
    // must not hold the logger's exit.
    let shutdown = server.handle.stop();
    let (done_tx, done_rx) = crossbeam::channel::bounded::<()>(1);
    let _ = std::thread::Builder::new()
        .name("live-view-stop".into())
        .spawn(move || {
            shutdown.wait_blocking();
            let _ = done_tx.send(());
        });
    let _ = done_rx.recv_timeout(Duration::from_millis(500));
    drop(channels);
    drop(server.context);
    served
}

/// Per-topic maximum rate, on a fixed wall-clock grid.
#[derive(Debug)]
pub(crate) struct Decimator {
    period_ns: u64,
    next_due_ns: Vec<u64>,
}

impl Decimator {
    pub(crate) fn new(period_ns: u64, topics: usize) -> Decimator {
        Decimator {
            period_ns,
            next_due_ns: vec![0; topics],
        }
    }

    /// Whether a sample of `topic` arriving at `now_ns` is forwarded.
    #[inline]
    pub(crate) fn due(&mut self, topic: usize, now_ns: u64) -> bool {
        if self.period_ns == 0 {
            return true;
        }
        let Some(next) = self.next_due_ns.get_mut(topic) else {
            return false;
        };
        if now_ns < *next {
            return false;
        }
        // On the grid while samples keep coming; a new grid after a gap (no burst to catch up).
        *next = if now_ns - *next >= self.period_ns {
            now_ns + self.period_ns
        } else {
            *next + self.period_ns
        };
        true
    }
}

/// The receive thread's end of the live view: decimates, then `try_send`s; never blocks.
pub(crate) struct LiveFeed {
    tx: Option<Sender<Sample>>,
    decimator: Decimator,
    pending_status: Option<RigStatus>,
    forwarded: u64,
    dropped: u64,
    url: String,
    thread: JoinHandle<u64>,
}

impl LiveFeed {
    /// Offers a sample of `topic` received at `now_ns`; `make` builds it only when it is due.
    #[inline]
    pub(crate) fn offer(&mut self, topic: usize, now_ns: u64, make: impl FnOnce() -> Sample) {
        if self.tx.is_none() || !self.decimator.due(topic, now_ns) {
            return;
        }
        self.push(make());
    }

    /// Offers a rig status: never decimated; kept and retried while the queue is full.
    pub(crate) fn offer_status(&mut self, status: RigStatus) {
        if self.pending_status.replace(status).is_some() {
            // An older status that never got a place: superseded by this one.
            self.dropped += 1;
        }
        self.poll();
    }

    /// Retries a status that found the queue full (call on every pass of the receive loop).
    #[inline]
    pub(crate) fn poll(&mut self) {
        if let Some(status) = self.pending_status.take()
            && let Some(tx) = &self.tx
        {
            match tx.try_send(Sample::Status(status)) {
                Ok(()) => self.forwarded += 1,
                Err(TrySendError::Full(_)) => self.pending_status = Some(status),
                Err(TrySendError::Disconnected(_)) => self.tx = None,
            }
        }
    }

    fn push(&mut self, sample: Sample) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(sample) {
            Ok(()) => self.forwarded += 1,
            Err(TrySendError::Full(_)) => self.dropped += 1,
            // The live thread is gone (it panicked): the recording goes on without it.
            Err(TrySendError::Disconnected(_)) => self.tx = None,
        }
    }

    /// Ends the live view: the live thread serves what it has queued, closes the server, and
    /// reports.
    pub(crate) fn finish(mut self) -> LiveReport {
        self.poll();
        drop(self.tx.take());
        let served = self.thread.join().unwrap_or(0);
        LiveReport {
            url: self.url,
            forwarded: self.forwarded,
            dropped: self.dropped + u64::from(self.pending_status.is_some()),
            served,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn decimation_keeps_the_rate_on_a_grid() {
        // 1 kHz samples, polled in bursts every 0.5 ms; 50 Hz asked: exactly 50 per second.
        let mut d = Decimator::new(period_ns_of(50.0), 2);
        let forwarded = (0..10_000u64).filter(|i| d.due(0, i * MS / 2)).count();
        assert_eq!(forwarded, 250, "5 s at 50 Hz");
        // Another topic has its own slots.
        assert!(d.due(1, 10_000 * MS / 2));
    }

    #[test]
    fn decimation_restarts_after_a_gap_without_a_burst() {
        let mut d = Decimator::new(period_ns_of(10.0), 1);
        assert!(d.due(0, 0));
        assert!(!d.due(0, 50 * MS));
        assert!(d.due(0, 100 * MS));
        // Nothing for 1 s, then samples every ms: one now, the next 100 ms later.
        assert!(d.due(0, 1100 * MS));
        let burst = (1..100u64).filter(|i| d.due(0, (1100 + i) * MS)).count();
        assert_eq!(burst, 0);
        assert!(d.due(0, 1200 * MS));
    }

    #[test]
    fn rate_zero_forwards_every_sample() {
        let mut d = Decimator::new(period_ns_of(0.0), 1);
        assert!((0..1000u64).all(|i| d.due(0, i)));
    }

    #[test]
    fn a_taken_port_is_refused_with_its_address() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = taken.local_addr().unwrap();
        let options = LiveOptions {
            addr,
            rate_hz: 50.0,
        };
        let err = match LiveServer::start(&options, "test") {
            Ok(_) => panic!("bound a taken port"),
            Err(e) => e,
        };
        let text = err.to_string();
        assert!(text.contains(&addr.to_string()), "{text}");
        assert!(check_addr(addr).is_err());
        drop(taken);
    }

    #[test]
    fn port_zero_binds_a_free_port_on_loopback() {
        let options = LiveOptions {
            addr: "127.0.0.1:0".parse().unwrap(),
            rate_hz: 50.0,
        };
        let server = LiveServer::start(&options, "test").expect("bind");
        assert_ne!(server.addr().port(), 0);
        assert!(server.url().starts_with("ws://127.0.0.1:"));
        // The port really is in use now.
        assert!(check_addr(server.addr()).is_err());
    }

    #[test]
    fn a_full_queue_drops_and_counts_but_keeps_the_newest_status() {
        let mut topics = Topics::default();
        topics.add(topic::PLANT_STATE, writer::Kind::State);
        topics.add(topic::RIG_STATUS, writer::Kind::Status);
        let (tx, rx) = crossbeam::channel::bounded(1);
        let mut feed = LiveFeed {
            tx: Some(tx),
            decimator: Decimator::new(0, topics.len()),
            pending_status: None,
            forwarded: 0,
            dropped: 0,
            url: String::new(),
            thread: std::thread::spawn(|| 0),
        };
        let state = hilrig_ipc_schema::PlantState::default();
        feed.offer(0, 0, || Sample::State(state));
        feed.offer(0, 1, || Sample::State(state));
        assert_eq!((feed.forwarded, feed.dropped), (1, 1));
        let status = |tick| RigStatus {
            tick,
            ..Default::default()
        };
        feed.offer_status(status(1));
        feed.offer_status(status(2));
        assert_eq!(feed.dropped, 2, "status 1 superseded by 2");
        // The live thread takes the state; the pending status goes on the next pass.
        assert!(matches!(rx.try_recv(), Ok(Sample::State(_))));
        feed.poll();
        match rx.try_recv() {
            Ok(Sample::Status(s)) => assert_eq!(s.tick, 2),
            _ => panic!("the newest status was not forwarded"),
        }
    }
}
