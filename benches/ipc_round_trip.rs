//! Round trip plant → dyno → plant, side by side: iceoryx2 as the rig uses it (blackboards for
//! setpoint and answer, event-driven and busy-poll), iceoryx2 publish-subscribe (the alternative
//! data path, which allocates per sample in 0.10), UDP on loopback (blocking, and busy-polling a
//! non-blocking socket, like against like with iceoryx2's busy-poll) and a Unix domain socket —
//! same payloads (the real `AxleCommand` out, `AxleFeedback`
//! back), same process layout (this process is the plant; a child process, this same binary,
//! is the dyno), same pacing (one round trip per 1 ms tick, as the plant does at 1 kHz).
//!
//! Beside them, a remote unit: the same iceoryx2 blackboards on each side, but the dyno in
//! another iceoryx2 domain (prefix), reached through two `hilrig bridge` processes over Zenoh
//! on loopback — what a unit on another host costs, without the wire between the hosts. Twice:
//! over the secured link (QUIC: TLS 1.3 with mutual authentication, credentials made by
//! `hilrig credentials`) and over an insecure one (plain TCP), in the same run, so that what security
//! costs is read off two neighbouring rows.
//!
//! `cargo bench --bench ipc_round_trip` prints p50/p99/p99.9/max per transport.
//! `HILRIG_BENCH_SAMPLES` sets the round trips per transport (default 5000);
//! `HILRIG_BENCH_TRANSPORTS=remote,udp` measures only those.

use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, ENTRY_KEY, FixedStr, Ipc, RigDescription, RigServices,
    SCHEMA_VERSION, UnitHello,
};
use hilrig_runtime::clock;
use hilrig_runtime::histogram::{LatencyHistogram, Percentiles};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::reader::EntryHandle;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::writer::EntryHandleMut;
use std::net::UdpSocket;
use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::process::{Child, Command};
use std::time::Duration;

const ROLE_ENV: &str = "HILRIG_BENCH_ECHO";
/// Each transport gets its own services, so one run's leftovers cannot meet the next.
fn rig_name(transport: Transport) -> String {
    format!("bench-{}", transport.key())
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Transport {
    IceoryxEvent,
    IceoryxBusyPoll,
    IceoryxPubSubEvent,
    Udp,
    UdpBusyPoll,
    UnixSocket,
    RemoteBridge,
    RemoteBridgeQuic,
}

impl Transport {
    const ALL: [Transport; 8] = [
        Transport::IceoryxEvent,
        Transport::IceoryxBusyPoll,
        Transport::IceoryxPubSubEvent,
        Transport::Udp,
        Transport::UdpBusyPoll,
        Transport::UnixSocket,
        Transport::RemoteBridgeQuic,
        Transport::RemoteBridge,
    ];
    fn name(self) -> &'static str {
        match self {
            Transport::IceoryxEvent => "iceoryx2 blackboard, event-driven (the rig's default)",
            Transport::IceoryxBusyPoll => "iceoryx2 blackboard, busy-poll",
            Transport::IceoryxPubSubEvent => "iceoryx2 publish-subscribe, event-driven",
            Transport::Udp => "UDP loopback",
            Transport::UdpBusyPoll => "UDP loopback, busy-poll (non-blocking receive in a loop)",
            Transport::UnixSocket => "Unix domain socket",
            Transport::RemoteBridge => {
                "remote unit, insecure link: iceoryx2 ⇄ hilrig bridge ⇄ Zenoh TCP loopback ⇄ hilrig bridge ⇄ iceoryx2"
            }
            Transport::RemoteBridgeQuic => {
                "remote unit, QUIC with mutual TLS 1.3 (the default): iceoryx2 ⇄ hilrig bridge ⇄ Zenoh QUIC loopback ⇄ hilrig bridge ⇄ iceoryx2"
            }
        }
    }
    fn key(self) -> &'static str {
        match self {
            Transport::IceoryxEvent => "iox-event",
            Transport::IceoryxBusyPoll => "iox-poll",
            Transport::IceoryxPubSubEvent => "iox-pubsub",
            Transport::Udp => "udp",
            Transport::UdpBusyPoll => "udp-poll",
            Transport::UnixSocket => "uds",
            Transport::RemoteBridge => "remote",
            Transport::RemoteBridgeQuic => "remote-quic",
        }
    }
    fn is_event_driven(self) -> bool {
        matches!(
            self,
            Transport::IceoryxEvent
                | Transport::IceoryxPubSubEvent
                | Transport::RemoteBridge
                | Transport::RemoteBridgeQuic
        )
    }
    fn from_key(key: &str) -> Option<Transport> {
        Transport::ALL.into_iter().find(|t| t.key() == key)
    }
}

fn as_bytes<T: Copy>(value: &T) -> &[u8] {
    // SAFETY: T is a plain #[repr(C)] Copy struct of numbers; reading its bytes is defined.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), size_of::<T>()) }
}

fn from_bytes<T: Copy + Default>(bytes: &[u8]) -> T {
    let mut value = T::default();
    let n = bytes.len().min(size_of::<T>());
    // SAFETY: T is a plain #[repr(C)] struct of numbers; any byte pattern is a valid value.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), (&mut value as *mut T).cast::<u8>(), n)
    };
    value
}

fn answer(command: &AxleCommand) -> AxleFeedback {
    AxleFeedback {
        tick_echo: command.tick,
        shaft_speed_radps: command.shaft_speed_setpoint_radps,
        answered_ns: clock::now_ns(),
        ..Default::default()
    }
}

/// The sending half of an iceoryx2 data path: a blackboard entry or a publisher.
enum IoxTx<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static> {
    Board(EntryHandleMut<Ipc, u64, T>),
    Pub(Publisher<Ipc, T, ()>),
}

impl<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static> IoxTx<T> {
    fn send(&self, value: T) {
        match self {
            IoxTx::Board(e) => e.update_with_copy(value),
            IoxTx::Pub(p) => {
                let _ = p.send_copy(value);
            }
        }
    }
}

/// The receiving half: the newest value of a blackboard entry, or every sample of a subscriber.
enum IoxRx<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static> {
    Board(EntryHandle<Ipc, u64, T>),
    Sub(Subscriber<Ipc, T, ()>),
}

impl<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static> IoxRx<T> {
    /// The newest value, if any arrived (blackboard: always the current value).
    fn newest(&self) -> Option<T> {
        match self {
            IoxRx::Board(e) => Some(*e.get()),
            IoxRx::Sub(s) => {
                let mut last = None;
                while let Ok(Some(v)) = s.receive() {
                    last = Some(*v);
                }
                last
            }
        }
    }
}

fn socket_dir() -> PathBuf {
    std::env::temp_dir().join(format!("hilrig-bench-{}", std::process::id()))
}

// ---- the dyno side (child process) ----

fn echo(transport: Transport, samples: u64, parent_dir: PathBuf) {
    match transport {
        Transport::IceoryxEvent
        | Transport::IceoryxBusyPoll
        | Transport::IceoryxPubSubEvent
        | Transport::RemoteBridge
        | Transport::RemoteBridgeQuic => {
            // Named and saying hello as a unit does: the bridge checks that the unit runs.
            let node = hilrig_runtime::node::create("dyno-a").unwrap();
            let s = RigServices::new(&node, &rig_name(transport));
            let ready = s
                .unit_hello("a")
                .unwrap()
                .publisher_builder()
                .create()
                .unwrap();
            let (_answer, feedback) = if transport == Transport::IceoryxPubSubEvent {
                let p = s.axle_feedback("a").unwrap().publisher_builder().create();
                (None, IoxTx::Pub(p.unwrap()))
            } else {
                let b = s.create_axle_answer("a").unwrap();
                let w = b.writer_builder().create().unwrap();
                let e = w.entry::<AxleFeedback>(&ENTRY_KEY).unwrap();
                (Some(b), IoxTx::Board(e))
            };
            let tick = s.tick_event().unwrap().listener_builder().create().unwrap();
            let wake = s
                .plant_wake_event()
                .unwrap()
                .notifier_builder()
                .create()
                .unwrap();
            let command_service = s.axle_command("a").unwrap();
            let mut subscriber = if transport == Transport::IceoryxPubSubEvent {
                Some(
                    command_service
                        .subscriber_builder()
                        .buffer_size(4)
                        .create()
                        .unwrap(),
                )
            } else {
                None
            };
            let _ = ready.send_copy(UnitHello {
                unit_id: FixedStr::new_truncated("a"),
                schema_version: SCHEMA_VERSION,
                pid: std::process::id(),
                config_hash: 0,
            });
            // The plant side creates the setpoint blackboard after it saw the hello.
            let waiting = std::time::Instant::now();
            let (_setpoint, commands) = loop {
                assert!(
                    waiting.elapsed() < Duration::from_secs(30),
                    "{}: no setpoint from the plant side",
                    transport.name()
                );
                // A subscriber that connects later (a bridge) gets the hello from history, which
                // the publisher delivers when it updates its connections.
                let _ = ready.update_connections();
                if let Some(sub) = subscriber.take() {
                    break (None, IoxRx::Sub(sub));
                }
                if let Ok(b) = s.open_axle_setpoint("a") {
                    let e = b.reader_builder().create().unwrap();
                    let e = e.entry::<AxleCommand>(&ENTRY_KEY).unwrap();
                    break (Some(b), IoxRx::Board(e));
                }
                std::thread::sleep(Duration::from_millis(1));
            };
            let mut answered = 0;
            let mut last_tick = u64::MAX;
            let start = clock::now_ns();
            while answered < samples && clock::now_ns() - start < 120_000_000_000 {
                if answered == 0 {
                    let _ = ready.update_connections();
                }
                if transport.is_event_driven() {
                    let _ = tick.timed_wait(|_| {}, Duration::from_millis(100));
                }
                if let Some(c) = commands.newest()
                    && c.rig_state == 2
                    && c.tick != last_tick
                {
                    last_tick = c.tick;
                    feedback.send(answer(&c));
                    if transport.is_event_driven() {
                        let _ = wake.notify();
                    }
                    answered += 1;
                }
                if transport == Transport::IceoryxBusyPoll {
                    core::hint::spin_loop();
                }
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        Transport::Udp | Transport::UdpBusyPoll => {
            let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
            let busy = transport == Transport::UdpBusyPoll;
            socket.set_nonblocking(busy).unwrap();
            std::fs::write(
                parent_dir.join("udp-port"),
                socket.local_addr().unwrap().port().to_string(),
            )
            .unwrap();
            let mut buf = [0u8; 512];
            for _ in 0..samples {
                let (n, from) = loop {
                    match socket.recv_from(&mut buf) {
                        Ok(got) => break got,
                        Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                            core::hint::spin_loop()
                        }
                        Err(e) => panic!("udp echo: {e}"),
                    }
                };
                let c: AxleCommand = from_bytes(&buf[..n]);
                socket.send_to(as_bytes(&answer(&c)), from).unwrap();
            }
        }
        Transport::UnixSocket => {
            let path = parent_dir.join("dyno.sock");
            let socket = UnixDatagram::bind(&path).unwrap();
            let mut buf = [0u8; 512];
            for _ in 0..samples {
                let (n, from) = socket.recv_from(&mut buf).unwrap();
                let c: AxleCommand = from_bytes(&buf[..n]);
                let to = from.as_pathname().unwrap().to_path_buf();
                socket.send_to(as_bytes(&answer(&c)), to).unwrap();
            }
        }
    }
}

// ---- the plant side (this process) ----

fn spawn_echo(transport: Transport, samples: u64, dir: &std::path::Path, prefix: &str) -> Child {
    Command::new(std::env::current_exe().unwrap())
        .env(
            ROLE_ENV,
            format!("{}:{samples}:{}", transport.key(), dir.display()),
        )
        .env(hilrig_runtime::node::PREFIX_ENV, prefix)
        .spawn()
        .unwrap()
}

fn wait_for_file(path: &std::path::Path) {
    for _ in 0..2000 {
        if path.exists() {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("{} never appeared", path.display());
}

fn measure(transport: Transport, samples: u64) -> Percentiles {
    let dir = socket_dir();
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let prefix = format!("hb{}_", std::process::id());
    // SAFETY: setting our own environment before starting threads of our own.
    unsafe { std::env::set_var(hilrig_runtime::node::PREFIX_ENV, &prefix) };
    let warmup = 200;
    // A remote unit lives in its own iceoryx2 domain, joined only by the two bridges.
    let unit_prefix = format!("hb{}r_", std::process::id());
    let remote = matches!(
        transport,
        Transport::RemoteBridge | Transport::RemoteBridgeQuic
    );
    let bridges = remote.then(|| start_bridges(transport, &dir, &prefix, &unit_prefix));
    let echo_prefix = if bridges.is_some() {
        &unit_prefix
    } else {
        &prefix
    };
    let mut child = spawn_echo(transport, samples + warmup, &dir, echo_prefix);
    let mut histogram = LatencyHistogram::new();
    let period_ns = 1_000_000;
    let mut command = AxleCommand {
        shaft_speed_setpoint_radps: 100.0,
        ..Default::default()
    };
    match transport {
        Transport::IceoryxEvent
        | Transport::IceoryxBusyPoll
        | Transport::IceoryxPubSubEvent
        | Transport::RemoteBridge
        | Transport::RemoteBridgeQuic => {
            // Named and describing the rig as a plant does: the bridge relays nothing before
            // the description and checks that the plant runs.
            let node = hilrig_runtime::node::create("plant").unwrap();
            let s = RigServices::new(&node, &rig_name(transport));
            let description = s.rig_description().unwrap().publisher_builder().create();
            let description = description.unwrap();
            let _ = description.send_copy(RigDescription {
                rig_name: FixedStr::new_truncated(&rig_name(transport)),
                schema_version: SCHEMA_VERSION,
                plant_pid: std::process::id(),
                axle_count: 1,
                rate_hz: 1000.0,
                ..Default::default()
            });
            let ready = s
                .unit_hello("a")
                .unwrap()
                .subscriber_builder()
                .create()
                .unwrap();
            let tick = s.tick_event().unwrap().notifier_builder().create().unwrap();
            let wake = s
                .plant_wake_event()
                .unwrap()
                .listener_builder()
                .create()
                .unwrap();
            let waiting = std::time::Instant::now();
            while ready.receive().ok().flatten().is_none() {
                // A subscriber that connects later (a bridge) gets the description from
                // history when the publisher updates its connections.
                let _ = description.update_connections();
                assert!(
                    waiting.elapsed() < Duration::from_secs(20),
                    "{}: the echo process never said hello (logs in {})",
                    transport.name(),
                    dir.display()
                );
                std::thread::sleep(Duration::from_millis(2));
            }
            let (_services, commands, feedback) = if transport == Transport::IceoryxPubSubEvent {
                let p = s.axle_command("a").unwrap().publisher_builder().create();
                let service = s.axle_feedback("a").unwrap();
                let f = service
                    .subscriber_builder()
                    .buffer_size(4)
                    .create()
                    .unwrap();
                (None, IoxTx::Pub(p.unwrap()), IoxRx::Sub(f))
            } else {
                let b = s.create_axle_setpoint("a").unwrap();
                let w = b.writer_builder().create().unwrap();
                let e = w.entry::<AxleCommand>(&ENTRY_KEY).unwrap();
                let a = s.open_axle_answer("a").unwrap();
                let r = a.reader_builder().create().unwrap();
                let f = r.entry::<AxleFeedback>(&ENTRY_KEY).unwrap();
                (Some((b, a)), IoxTx::Board(e), IoxRx::Board(f))
            };
            // Let the other side connect before the clock starts.
            std::thread::sleep(Duration::from_millis(100));
            command.rig_state = 2;
            let mut next = clock::now_ns();
            for k in 0..samples + warmup {
                next += period_ns;
                clock::sleep_until_ns(next);
                command.tick = k;
                if k < warmup {
                    let _ = description.update_connections();
                }
                let sent = clock::now_ns();
                commands.send(command);
                if transport.is_event_driven() {
                    let _ = tick.notify();
                }
                loop {
                    assert!(
                        clock::now_ns() - sent < 10_000_000_000,
                        "{}: no answer to tick {k} within 10 s (logs in {})",
                        transport.name(),
                        dir.display()
                    );
                    if let Some(f) = feedback.newest()
                        && f.tick_echo == k
                        && f.answered_ns != 0
                    {
                        break;
                    }
                    if transport.is_event_driven() {
                        let _ = wake.timed_wait(|_| {}, Duration::from_millis(100));
                    } else {
                        core::hint::spin_loop();
                    }
                }
                if k >= warmup {
                    histogram.record_ns(clock::now_ns() - sent);
                }
            }
        }
        Transport::Udp | Transport::UdpBusyPoll => {
            wait_for_file(&dir.join("udp-port"));
            let port: u16 = std::fs::read_to_string(dir.join("udp-port"))
                .unwrap()
                .trim()
                .parse()
                .unwrap();
            let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
            socket.connect(("127.0.0.1", port)).unwrap();
            socket
                .set_nonblocking(transport == Transport::UdpBusyPoll)
                .unwrap();
            let mut buf = [0u8; 512];
            let mut next = clock::now_ns();
            for k in 0..samples + warmup {
                next += period_ns;
                clock::sleep_until_ns(next);
                command.tick = k;
                let sent = clock::now_ns();
                socket.send(as_bytes(&command)).unwrap();
                let n = loop {
                    match socket.recv(&mut buf) {
                        Ok(n) => break n,
                        Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                            core::hint::spin_loop()
                        }
                        Err(e) => panic!("udp plant: {e}"),
                    }
                };
                let f: AxleFeedback = from_bytes(&buf[..n]);
                assert_eq!(f.tick_echo, k);
                if k >= warmup {
                    histogram.record_ns(clock::now_ns() - sent);
                }
            }
        }
        Transport::UnixSocket => {
            let server = dir.join("dyno.sock");
            wait_for_file(&server);
            let socket = UnixDatagram::bind(dir.join("plant.sock")).unwrap();
            socket.connect(&server).unwrap();
            let mut buf = [0u8; 512];
            let mut next = clock::now_ns();
            for k in 0..samples + warmup {
                next += period_ns;
                clock::sleep_until_ns(next);
                command.tick = k;
                let sent = clock::now_ns();
                socket.send(as_bytes(&command)).unwrap();
                let n = socket.recv(&mut buf).unwrap();
                let f: AxleFeedback = from_bytes(&buf[..n]);
                assert_eq!(f.tick_echo, k);
                if k >= warmup {
                    histogram.record_ns(clock::now_ns() - sent);
                }
            }
        }
    }
    let _ = child.wait();
    if let Some(bridges) = bridges {
        for mut b in bridges {
            // SAFETY: kill(2) on our own child's pid.
            unsafe { libc::kill(b.id() as i32, libc::SIGTERM) };
            let _ = b.wait();
        }
        // SAFETY: as above, before any thread of ours reads the environment.
        unsafe { std::env::set_var(hilrig_runtime::node::PREFIX_ENV, &unit_prefix) };
        let _ = hilrig_runtime::node::remove_idle_domain();
        unsafe { std::env::set_var(hilrig_runtime::node::PREFIX_ENV, &prefix) };
    }
    let _ = std::fs::remove_dir_all(&dir);
    // Leave no shared memory behind: both sides are gone, remove the prefix's node counter.
    let _ = hilrig_runtime::node::remove_idle_domain();
    histogram.percentiles_us()
}

/// A free port on loopback, UDP for QUIC (`udp`) or TCP (bound and released: a moment later
/// the bridge binds it).
fn free_port(udp: bool) -> u16 {
    let addr = if udp {
        std::net::UdpSocket::bind("127.0.0.1:0").and_then(|s| s.local_addr())
    } else {
        std::net::TcpListener::bind("127.0.0.1:0").and_then(|s| s.local_addr())
    };
    addr.unwrap().port()
}

/// The two bridges of a remote transport: "control" in the plant's domain, "stand-b" in the
/// unit's, both on loopback, with the smallest rig whose one unit is remote; QUIC with
/// credentials `hilrig credentials` makes, or plain TCP with `insecure_link = true`.
fn start_bridges(
    transport: Transport,
    dir: &std::path::Path,
    plant_prefix: &str,
    unit_prefix: &str,
) -> Vec<Child> {
    let secured = transport == Transport::RemoteBridgeQuic;
    let config = dir.join("remote.toml");
    let (scheme, insecure) = if secured {
        ("quic", "")
    } else {
        ("tcp", "insecure_link = true\n")
    };
    let host = |name: &str| {
        let creds = if secured {
            format!(
                "ca_certificate = \"creds/rig-ca.pem\"\ncertificate = \"creds/{name}.pem\"\n\
                 private_key = \"creds/{name}.key\"\n"
            )
        } else {
            String::new()
        };
        format!(
            "[[host]]\nname = \"{name}\"\nlisten = [\"{scheme}/127.0.0.1:{}\"]\n{creds}\n",
            free_port(secured)
        )
    };
    std::fs::write(
        &config,
        format!(
            "[rig]\nname = \"{}\"\nplant_host = \"control\"\n{insecure}\n[vehicle]\nmass_kg = 1500.0\n\n\
             [[axle]]\nid = \"a\"\nunit = \"a\"\nwheel_radius_m = 0.33\ninertia_kgm2 = 2.5\n\n\
             [[unit]]\nid = \"a\"\nbackend = \"sim\"\nhost = \"stand-b\"\n\n{}{}",
            rig_name(transport),
            host("control"),
            host("stand-b"),
        ),
    )
    .unwrap();
    if secured {
        let made = Command::new(env!("CARGO_BIN_EXE_hilrig"))
            .args(["credentials", config.to_str().unwrap(), "--out"])
            .arg(dir.join("creds"))
            .stdout(std::process::Stdio::null())
            .status()
            .unwrap();
        assert!(made.success(), "hilrig credentials failed");
    }
    [("control", plant_prefix), ("stand-b", unit_prefix)]
        .into_iter()
        .map(|(host, prefix)| {
            Command::new(env!("CARGO_BIN_EXE_hilrig"))
                .args(["bridge", config.to_str().unwrap(), "--host", host])
                .env(hilrig_runtime::node::PREFIX_ENV, prefix)
                .stderr(std::fs::File::create(dir.join(format!("bridge-{host}.log"))).unwrap())
                .spawn()
                .unwrap()
        })
        .collect()
}

fn main() {
    if let Ok(role) = std::env::var(ROLE_ENV) {
        let mut parts = role.splitn(3, ':');
        let transport = Transport::from_key(parts.next().unwrap()).unwrap();
        let samples: u64 = parts.next().unwrap().parse().unwrap();
        echo(transport, samples, PathBuf::from(parts.next().unwrap()));
        return;
    }
    // `cargo bench` passes `--bench`; `cargo test --benches` passes nothing: run a smoke pass.
    let benching = std::env::args().any(|a| a == "--bench");
    let samples: u64 = std::env::var("HILRIG_BENCH_SAMPLES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(if benching { 5000 } else { 50 });
    println!(
        "round trip plant → dyno → plant, {samples} round trips per transport at 1 kHz, payload {} B out / {} B back",
        size_of::<AxleCommand>(),
        size_of::<AxleFeedback>()
    );
    println!("| transport | p50 µs | p99 µs | p99.9 µs | max µs |");
    println!("|---|---|---|---|---|");
    let mut results = Vec::new();
    // `HILRIG_BENCH_TRANSPORTS=remote,udp` measures only those (keys as in `Transport::key`).
    let only = std::env::var("HILRIG_BENCH_TRANSPORTS").ok();
    for t in Transport::ALL {
        if only
            .as_deref()
            .is_some_and(|o| !o.split(',').any(|k| k == t.key()))
        {
            continue;
        }
        let p = measure(t, samples);
        println!(
            "| {} | {:.1} | {:.1} | {:.1} | {:.1} |",
            t.name(),
            p.p50,
            p.p99,
            p.p999,
            p.max
        );
        results.push((t, p));
    }
    let p99 = |which: Transport| {
        results
            .iter()
            .find(|(t, _)| *t == which)
            .map(|(_, p)| p.p99)
    };
    // What securing the link costs: the two remote rows side by side.
    let row = |which: Transport| results.iter().find(|(t, _)| *t == which).map(|(_, p)| p);
    if let (Some(quic), Some(tcp)) = (
        row(Transport::RemoteBridgeQuic),
        row(Transport::RemoteBridge),
    ) {
        let pct = |a: f64, b: f64| 100.0 * (a - b) / b;
        println!(
            "QUIC with mutual TLS against plain TCP: p50 {:+.1} %, p99 {:+.1} %",
            pct(quic.p50, tcp.p50),
            pct(quic.p99, tcp.p99)
        );
    }
    // Like against like (sleeping against sleeping, spinning against spinning), and the rig's
    // busy-poll against the UDP a rig would otherwise block on.
    for (iox, udp) in [
        (Transport::IceoryxEvent, Transport::Udp),
        (Transport::IceoryxPubSubEvent, Transport::Udp),
        (Transport::IceoryxBusyPoll, Transport::UdpBusyPoll),
        (Transport::IceoryxBusyPoll, Transport::Udp),
    ] {
        if let (Some(a), Some(b)) = (p99(iox), p99(udp))
            && a > 0.0
        {
            println!(
                "{}: p99 {:.1}× lower than {}",
                iox.name(),
                b / a,
                udp.name()
            );
        }
    }
}
