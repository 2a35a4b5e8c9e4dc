//! The logger process: attaches to a running rig at any time and records every sample to MCAP.
//!
//! It learns the rig from the plant itself: the rig description (history 1) lists the axles and
//! units, so nothing is guessed from a config. Then it subscribes to the vehicle state, each
//! axle's command and feedback, the rig status and events, the live timing counters and the DC
//! circuit (`/plant/energy`, which only a rig with `[energy]` equipment publishes). History 1 on
//! each service gives a late logger the latest value at once.
//!
//! Two threads, joined by a crossbeam channel: the receive thread (this process's main thread,
//! which owns the iceoryx2 ports) only copies fixed-size samples into the channel; the writer
//! thread encodes JSON, compresses and writes. The plant never waits for a logger (its
//! publishers overflow safely), so a slow or stopped logger loses samples instead — and since
//! every sample carries its tick, the logger counts exactly how many it lost per topic, writes
//! the counts into the file and prints them on exit.
//!
//! A logger that the plant was told to wait for (`hilrig run` in lockstep) also reports its
//! progress, so the plant never runs further ahead than the logger's buffers hold.
//!
//! With a live view ([`LiveOptions`], `--live`) a third thread serves the same messages over the
//! Foxglove WebSocket protocol; the receive thread only offers it decimated samples without ever
//! waiting (see the `live` module).

#![warn(missing_docs)]

mod live;
mod writer;

pub use live::{
    DEFAULT_ADDR as DEFAULT_LIVE_ADDR, DEFAULT_RATE_HZ as DEFAULT_LIVE_RATE_HZ, LiveBindError,
    LiveOptions, LiveReport, check_addr as check_live_addr,
};

use anyhow::{Result, anyhow, bail};
use hilrig_ipc_schema::recording::{meta, topic};
use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, Ipc, LoggerProgress, MAX_AXLES, PlantEnergy, PlantState,
    PlantTiming, RigDescription, RigEvent, RigServices, RigState, RigStatus, SUBSCRIBER_BUFFER,
    WAKE_EVENT_LOGGER,
};
use hilrig_results::LoggerReport;
use hilrig_runtime::{clock, exit, shutdown};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::path::PathBuf;
use std::time::Duration;
use writer::{Sample, Topics};

/// How the logger is started (from the CLI).
#[derive(Clone, Debug)]
pub struct LoggerOptions {
    /// Rig name.
    pub rig: String,
    /// Output MCAP file.
    pub out: PathBuf,
    /// How long to wait for the rig's plant to appear, s.
    pub attach_timeout_s: f64,
    /// Stop when no sample arrived for this long after the first, s.
    pub idle_timeout_s: f64,
    /// Metadata written into the file (config text, hash, versions, host, start time).
    pub metadata: Vec<(String, String)>,
    /// Samples per topic the logger may fall behind before the oldest are lost (at most
    /// [`SUBSCRIBER_BUFFER`]).
    pub buffer_samples: usize,
    /// Also serve a live view (Foxglove WebSocket) while recording.
    pub live: Option<LiveOptions>,
}

/// How a logger run ended: what it recorded and lost per topic, and what its live view did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoggerOutcome {
    /// Messages written per topic, in the recording's topic order.
    pub written: Vec<(String, u64)>,
    /// Samples lost per topic (ticks missing between received samples).
    pub dropped: Vec<(String, u64)>,
    /// Why recording ended.
    pub end_reason: String,
    /// What the live view did, when there was one.
    pub live: Option<LiveReport>,
    /// The signal that ended recording, when one did (`hilrig log` then exits 3).
    pub stopped_by_signal: Option<i32>,
}

impl LoggerOutcome {
    /// The run's result file as `hilrig log --result` writes it (`logger.json`): `written`
    /// and `dropped` per topic, `end_reason`.
    pub fn result_file(&self) -> LoggerReport {
        let per_topic = |counts: &[(String, u64)]| counts.iter().cloned().collect();
        LoggerReport {
            dropped: per_topic(&self.dropped),
            end_reason: self.end_reason.clone(),
            written: per_topic(&self.written),
        }
    }
}

struct Subscriptions {
    state: Subscriber<Ipc, PlantState, ()>,
    timing: Subscriber<Ipc, PlantTiming, ()>,
    /// The DC circuit, every tick; only a rig with `[energy]` equipment publishes it, so on
    /// other rigs this subscriber simply never receives (and `/plant/energy` stays empty).
    energy: Subscriber<Ipc, PlantEnergy, ()>,
    status: Subscriber<Ipc, RigStatus, ()>,
    events: Subscriber<Ipc, RigEvent, ()>,
    commands: Vec<Subscriber<Ipc, AxleCommand, ()>>,
    feedback: Vec<(usize, Subscriber<Ipc, AxleFeedback, ()>)>,
}

/// Highest tick seen per topic, to count gaps.
#[derive(Clone, Copy, Default)]
struct GapCounter {
    last: Option<u64>,
    dropped: u64,
}

impl GapCounter {
    fn see(&mut self, tick: u64) {
        if let Some(last) = self.last {
            if tick > last + 1 {
                self.dropped += tick - last - 1;
            }
            if tick <= last {
                return;
            }
        }
        self.last = Some(tick);
    }
}

/// Waits for the rig's description, subscribes, and records until the rig stops, a signal,
/// or the idle timeout.
///
/// With a live view, its address is bound first, before any shared memory or file is touched:
/// an address that cannot be bound returns a [`LiveBindError`] with nothing started.
pub fn run(options: &LoggerOptions) -> Result<LoggerOutcome> {
    let live_server = match &options.live {
        Some(live) => {
            let server = live::LiveServer::start(live, &options.rig)?;
            if !server.addr().ip().is_loopback() {
                eprintln!(
                    "logger[{}]: the live view listens on {}, not on loopback: every machine that reaches this one can watch the rig",
                    options.rig,
                    server.addr()
                );
            }
            eprintln!(
                "logger[{}]: live view on {} (Foxglove: Open connection → Foxglove WebSocket → this URL)",
                options.rig,
                server.url()
            );
            Some(server)
        }
        None => None,
    };
    let node = hilrig_runtime::node::create(&format!("logger-{}", std::process::id()))?;
    let services = RigServices::new(&node, &options.rig);
    let description_sub = services
        .rig_description()?
        .subscriber_builder()
        .buffer_size(2)
        .create()
        .map_err(|e| anyhow!("cannot subscribe to the rig description: {e:?}"))?;
    let progress = services
        .logger_progress()?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("cannot publish logger progress: {e:?}"))?;
    let wake = services
        .plant_wake_event()?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("cannot notify the plant: {e:?}"))?;
    shutdown::install();

    // 1. the rig, from the plant
    let description = await_rig(&description_sub, options)?;
    let axle_count = (description.axle_count as usize).min(MAX_AXLES);
    let buffer = options.buffer_samples.clamp(1, SUBSCRIBER_BUFFER);
    let lockstep = description.is_lockstep();

    // 2. subscribe to everything the rig publishes
    let subscribe_err =
        |what: &str, e: &dyn std::fmt::Debug| anyhow!("cannot subscribe to {what}: {e:?}");
    let mut subs = Subscriptions {
        state: services
            .plant_state()?
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| subscribe_err("plant/state", &e))?,
        timing: services
            .plant_timing()?
            .subscriber_builder()
            .buffer_size(256)
            .create()
            .map_err(|e| subscribe_err("plant/timing", &e))?,
        // Every tick, like the state: the same buffer, so a lockstep plant held within the
        // logger's reach (by the state's progress) cannot overrun it either.
        energy: services
            .plant_energy()?
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| subscribe_err("plant/energy", &e))?,
        status: services
            .status()?
            .subscriber_builder()
            .buffer_size(64)
            .create()
            .map_err(|e| subscribe_err("status", &e))?,
        events: services
            .events()?
            .subscriber_builder()
            .buffer_size(256)
            .create()
            .map_err(|e| subscribe_err("events", &e))?,
        commands: Vec::new(),
        feedback: Vec::new(),
    };
    let mut topics = Topics::default();
    let state_topic = topics.add(topic::PLANT_STATE, writer::Kind::State);
    let status_topic = topics.add(topic::RIG_STATUS, writer::Kind::Status);
    debug_assert_eq!(
        (state_topic, status_topic),
        (writer::STATE_TOPIC, writer::STATUS_TOPIC)
    );
    let timing_topic = topics.add(topic::PLANT_TIMING, writer::Kind::Timing);
    // Always a channel, as `/plant/timing` (which a lockstep plant never publishes): a rig
    // without `[energy]` leaves it without messages, which every reader takes as "no data".
    let energy_topic = topics.add(topic::PLANT_ENERGY, writer::Kind::Energy);
    let events_topic = topics.add(topic::RIG_EVENTS, writer::Kind::Event);
    let mut command_topics = Vec::new();
    let mut feedback_topics = Vec::new();
    for info in &description.axles[..axle_count] {
        let axle = info.axle_id.as_str();
        subs.commands.push(
            services
                .axle_command(axle)?
                .subscriber_builder()
                .buffer_size(buffer)
                .create()
                .map_err(|e| subscribe_err(&format!("axle/{axle}/command"), &e))?,
        );
        command_topics.push(topics.add(&topic::axle_command(axle), writer::Kind::Command));
    }
    for (ai, info) in description.axles[..axle_count].iter().enumerate() {
        if info.unit_id.is_empty() {
            continue;
        }
        let axle = info.axle_id.as_str();
        subs.feedback.push((
            ai,
            services
                .axle_feedback(axle)?
                .subscriber_builder()
                .buffer_size(buffer)
                .create()
                .map_err(|e| subscribe_err(&format!("axle/{axle}/feedback"), &e))?,
        ));
        feedback_topics.push(topics.add(&topic::axle_feedback(axle), writer::Kind::Feedback));
    }

    // 3. the writer thread
    let mut metadata = options.metadata.clone();
    metadata.push((meta::RIG.into(), description.rig_name.as_str().to_string()));
    metadata.push((
        meta::CONFIG_HASH.into(),
        format!("{:016x}", description.config_hash),
    ));
    metadata.push((
        meta::PLANT_SCHEMA_VERSION.into(),
        description.schema_version.to_string(),
    ));
    metadata.push((
        meta::SESSION_ID.into(),
        format!("{:016x}", description.session_id),
    ));
    metadata.push((
        meta::MODE.into(),
        if lockstep { "lockstep" } else { "realtime" }.into(),
    ));
    metadata.push((meta::RATE_HZ.into(), description.rate_hz.to_string()));
    let axles = description.axles[..axle_count]
        .iter()
        .map(|a| (a.axle_id.as_str(), a.unit_id.as_str()));
    metadata.push((meta::AXLES.into(), meta::axles_text(axles)));
    let (tx, rx) = crossbeam::channel::bounded::<Sample>(1 << 16);
    let writer = writer::spawn(
        options.out.clone(),
        topics.clone(),
        metadata,
        description.rate_hz,
        rx,
    )?;
    let mut live = match live_server {
        Some(server) => Some(server.attach(&topics, description.rate_hz)?),
        None => None,
    };

    // Tell a waiting plant we are here.
    let _ = progress.send_copy(LoggerProgress {
        last_tick: u64::MAX,
        pid: std::process::id(),
        reserved: 0,
    });
    let logger_event = EventId::new(WAKE_EVENT_LOGGER);
    let _ = wake.notify_with_custom_event_id(logger_event);

    // 4. receive
    let mut gaps = vec![GapCounter::default(); topics.len()];
    let mut last_state_tick = u64::MAX;
    let mut last_sample_ns = clock::now_ns();
    let mut any_sample = false;
    let mut ended_at: Option<u64> = None;
    let mut stopped_by_signal = None;
    let end_reason = loop {
        let mut got = false;
        // The live view's clock for decimation: one read per pass (0 without a live view).
        let pass_ns = if live.is_some() { clock::now_ns() } else { 0 };
        if let Some(l) = &mut live {
            l.poll();
        }
        while let Ok(Some(s)) = subs.state.receive() {
            gaps[state_topic].see(s.tick);
            last_state_tick = s.tick;
            got = true;
            send(&tx, Sample::State(*s))?;
            if let Some(l) = &mut live {
                l.offer(state_topic, pass_ns, || Sample::State(*s));
            }
        }
        for (i, sub) in subs.commands.iter().enumerate() {
            while let Ok(Some(s)) = sub.receive() {
                gaps[command_topics[i]].see(s.tick);
                got = true;
                send(&tx, Sample::Command(command_topics[i], *s))?;
                if let Some(l) = &mut live {
                    l.offer(command_topics[i], pass_ns, || {
                        Sample::Command(command_topics[i], *s)
                    });
                }
            }
        }
        for (i, (_, sub)) in subs.feedback.iter().enumerate() {
            while let Ok(Some(s)) = sub.receive() {
                gaps[feedback_topics[i]].see(s.consumed_tick);
                got = true;
                send(&tx, Sample::Feedback(feedback_topics[i], *s))?;
                if let Some(l) = &mut live {
                    l.offer(feedback_topics[i], pass_ns, || {
                        Sample::Feedback(feedback_topics[i], *s)
                    });
                }
            }
        }
        while let Ok(Some(s)) = subs.timing.receive() {
            got = true;
            send(&tx, Sample::Timing(timing_topic, *s))?;
            if let Some(l) = &mut live {
                l.offer(timing_topic, pass_ns, || Sample::Timing(timing_topic, *s));
            }
        }
        while let Ok(Some(s)) = subs.energy.receive() {
            gaps[energy_topic].see(s.tick);
            got = true;
            send(&tx, Sample::Energy(energy_topic, *s))?;
            if let Some(l) = &mut live {
                l.offer(energy_topic, pass_ns, || Sample::Energy(energy_topic, *s));
            }
        }
        // Events before the status: the status that ends the run comes after its cause.
        while let Ok(Some(e)) = subs.events.receive() {
            got = true;
            send(&tx, Sample::Event(events_topic, *e))?;
            if let Some(l) = &mut live {
                l.offer(events_topic, pass_ns, || Sample::Event(events_topic, *e));
            }
        }
        while let Ok(Some(s)) = subs.status.receive() {
            got = true;
            let state = RigState::from_wire(s.state);
            send(&tx, Sample::Status(*s))?;
            if let Some(l) = &mut live {
                l.offer_status(*s);
            }
            if state.is_terminal() && ended_at.is_none() {
                ended_at = Some(clock::now_ns());
            }
        }
        let now = clock::now_ns();
        if got {
            any_sample = true;
            last_sample_ns = now;
            if last_state_tick != u64::MAX {
                let _ = progress.send_copy(LoggerProgress {
                    last_tick: last_state_tick,
                    pid: std::process::id(),
                    reserved: 0,
                });
                if lockstep {
                    let _ = wake.notify_with_custom_event_id(logger_event);
                }
            }
        }
        // After the rig's terminal status, keep draining briefly for the units' last answers.
        if let Some(at) = ended_at
            && !got
            && now.saturating_sub(at) > 200_000_000
        {
            break "rig stopped".to_string();
        }
        if let Some(signal) = shutdown::requested() {
            stopped_by_signal = Some(signal);
            break format!("stopped by signal {signal}");
        }
        if any_sample && now.saturating_sub(last_sample_ns) as f64 * 1e-9 > options.idle_timeout_s {
            break format!(
                "no sample for {} s: the plant is gone",
                options.idle_timeout_s
            );
        }
        if !got {
            std::thread::sleep(Duration::from_micros(if lockstep { 100 } else { 500 }));
        }
    };

    let dropped: Vec<(String, u64)> = topics
        .names()
        .iter()
        .zip(&gaps)
        .map(|(name, g)| (name.clone(), g.dropped))
        .collect();
    send(&tx, Sample::End(dropped.clone()))?;
    drop(tx);
    let live = live.map(live::LiveFeed::finish);
    let written = writer
        .join()
        .map_err(|_| anyhow!("the MCAP writer thread panicked"))??;
    Ok(LoggerOutcome {
        written,
        dropped,
        end_reason,
        live,
        stopped_by_signal,
    })
}

/// How long the logger waits for its rig before it says so (a plant starting with it appears
/// within this).
const QUIET_WAIT: Duration = Duration::from_millis(500);

/// The rig's description from its plant: waits up to `options.attach_timeout_s`, saying which
/// rig it waits for (and how long) once the plant is not there at once. A signal meanwhile is an
/// [`exit::Failure`] that exits 3; the timeout an error.
fn await_rig(
    description: &Subscriber<Ipc, RigDescription, ()>,
    options: &LoggerOptions,
) -> Result<RigDescription> {
    let started = clock::now_ns();
    let mut said = false;
    loop {
        if let Ok(Some(d)) = description.receive() {
            return Ok(*d);
        }
        if let Some(signal) = shutdown::requested() {
            return Err(anyhow!(exit::Failure::aborted(format!(
                "stopped by signal {signal} while waiting for rig '{}'",
                options.rig
            ))));
        }
        let waited_s = clock::now_ns().saturating_sub(started) as f64 * 1e-9;
        if waited_s > options.attach_timeout_s {
            bail!(
                "no plant of rig '{}' found within {} s (is it running, with the same {}?)",
                options.rig,
                options.attach_timeout_s,
                hilrig_runtime::node::PREFIX_ENV
            );
        }
        if !said && waited_s > QUIET_WAIT.as_secs_f64() {
            eprintln!(
                "logger[{}]: waiting up to {} s for rig '{}' to start (no plant of it runs with \
                 this {} yet)",
                options.rig,
                options.attach_timeout_s,
                options.rig,
                hilrig_runtime::node::PREFIX_ENV
            );
            said = true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn send(tx: &crossbeam::channel::Sender<Sample>, sample: Sample) -> Result<()> {
    tx.send(sample)
        .map_err(|_| anyhow!("the MCAP writer stopped (see its error above)"))
}
