//! A unit on another host (issue 9): the plant's host and a stand's host as two network
//! namespaces joined by a veth pair, each with its own iceoryx2 prefix, so nothing but the
//! bridges' Zenoh link over the veth connects them.
//!
//! Host A ("control") runs `hilrig run` (logger, plant, the local unit 'front', and the bridge
//! it starts for the remote unit). Host B ("stand-b") runs `hilrig bridge --host stand-b` and
//! `hilrig dyno --unit rear`, as a stand PC would.
//!
//! The link is secured as a real rig's is: credentials made by `hilrig credentials` in the
//! test, TLS with mutual authentication between the bridges. Rogue Zenoh clients
//! ([`rogue_peer`], this test binary run again inside a namespace) knock on both bridges' ports
//! during the lockstep run, without credentials, with another CA's and without TLS.
//!
//! Network namespaces need root (CAP_NET_ADMIN). Where CI requires them
//! (`HILRIG_REQUIRE_NETNS` set) their absence fails the tests; elsewhere they skip, saying so.

use crate::harness::{
    Sandbox, by_topic, car_config, describe, mcap_messages, read_json, repeatable_summary,
    wait_for_line, wait_output,
};
use hilrig_ipc_schema::recording::topic;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

static NEXT: AtomicUsize = AtomicUsize::new(0);

const ADDR_A: &str = "10.77.0.1";
const ADDR_B: &str = "10.77.0.2";

/// Two "hosts": network namespaces joined by a veth pair, removed on drop.
struct Hosts {
    a: String,
    b: String,
    veth_a: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl Hosts {
    /// Two namespaces with 10.77.0.1/24 and 10.77.0.2/24 on the veth ends; `None` (skipped)
    /// where this machine does not allow them and CI does not require them.
    fn new(test: &str) -> Option<Hosts> {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let tag = format!("{}x{n}", std::process::id());
        let hosts = Hosts {
            a: format!("hra{tag}"),
            b: format!("hrb{tag}"),
            veth_a: format!("hva{tag}"),
        };
        let veth_b = format!("hvb{tag}");
        let setup = || -> Result<(), String> {
            ip(&["netns", "add", &hosts.a])?;
            ip(&["netns", "add", &hosts.b])?;
            ip(&[
                "link",
                "add",
                &hosts.veth_a,
                "netns",
                &hosts.a,
                "type",
                "veth",
                "peer",
                "name",
                &veth_b,
                "netns",
                &hosts.b,
            ])?;
            for (ns, dev, addr) in [
                (&hosts.a, &hosts.veth_a, ADDR_A),
                (&hosts.b, &veth_b, ADDR_B),
            ] {
                ip(&["-n", ns, "addr", "add", &format!("{addr}/24"), "dev", dev])?;
                ip(&["-n", ns, "link", "set", dev, "up"])?;
                ip(&["-n", ns, "link", "set", "lo", "up"])?;
            }
            Ok(())
        };
        match setup() {
            Ok(()) => Some(hosts),
            Err(e) => {
                drop(hosts);
                if std::env::var_os("HILRIG_REQUIRE_NETNS").is_some() {
                    panic!("{test}: network namespaces are required here: {e}");
                }
                crate::skipped::skipped(format!("{test}: cannot create network namespaces ({e})"));
                None
            }
        }
    }

    /// Cuts the link: the plant's end of the veth goes down.
    fn cut(&self) {
        ip(&["-n", &self.a, "link", "set", &self.veth_a, "down"]).unwrap();
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        // Deleting a namespace deletes its end of the veth, and with it the pair.
        let _ = ip(&["netns", "del", &self.a]);
        let _ = ip(&["netns", "del", &self.b]);
    }
}

/// The car with its rear unit on host "stand-b": `[[host]]` tables with their credentials
/// (`creds/`, made by [`credentials`]), `plant_host`, and the remote unit's own budgets.
fn remote_car(mode: &str, duration_s: f64) -> String {
    let creds = |host: &str| {
        format!(
            "ca_certificate = \"creds/rig-ca.pem\"\ncertificate = \"creds/{host}.pem\"\n\
             private_key = \"creds/{host}.key\"\n"
        )
    };
    two_hosts(mode, duration_s, "", "quic")
        .replace(
            "\n[[host]]\nname = \"control\"\n",
            &format!("\n[[host]]\nname = \"control\"\n{}", creds("control")),
        )
        .replace(
            "\n[[host]]\nname = \"stand-b\"\n",
            &format!("\n[[host]]\nname = \"stand-b\"\n{}", creds("stand-b")),
        )
}

/// The two-host car without credentials; `rig_extra` goes into `[rig]`, `scheme` is the
/// endpoints' transport.
fn two_hosts(mode: &str, duration_s: f64, rig_extra: &str, scheme: &str) -> String {
    car_config(mode, "builtin:hilrig-default", duration_s)
        .replace(
            "rate_hz = 1000",
            &format!("rate_hz = 1000\nplant_host = \"control\"\n{rig_extra}"),
        )
        .replace(
            "inertia_kgm2 = 0.06\n",
            "inertia_kgm2 = 0.06\nhost = \"stand-b\"\nlatency_budget_ticks = 2\n",
        )
        + &format!(
            "\n[[host]]\nname = \"control\"\nlisten = [\"{scheme}/{ADDR_A}:7447\"]\n\
             \n[[host]]\nname = \"stand-b\"\nlisten = [\"{scheme}/{ADDR_B}:7447\"]\n"
        )
}

/// Writes `config` as `rig.toml` into both hosts' folders, makes its credentials with `hilrig
/// credentials` into `a`'s `creds/` and hands them to `b` (each host would get only its own key;
/// here both folders are on one disk).
/// The certificates are made for one more host, "spare", that the rig does not have: the rig's
/// CA signed its certificate, but it is no bridge's peer (the rogue "stranger" shows it).
fn credentials(a: &Sandbox, b: &Sandbox, config: &str) {
    a.write("rig.toml", config);
    b.write("rig.toml", config);
    let with_spare = a.write(
        "rig-with-spare.toml",
        &format!("{config}\n[[host]]\nname = \"spare\"\nlisten = [\"quic/10.77.0.3:7447\"]\n"),
    );
    let out = a.run(
        &[
            "credentials",
            with_spare.to_str().unwrap(),
            "--out",
            "creds",
        ],
        Duration::from_secs(30),
    );
    assert!(out.status.success(), "{}", describe(&out));
    copy_dir(&a.dir.join("creds"), &b.dir.join("creds"));
}

/// Copies a folder's files, modes included.
fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
    }
}

/// Host B's two processes, started as a stand PC's operator would, on `b`'s `rig.toml`.
fn start_host_b(b: &Sandbox) -> (std::process::Child, std::process::Child) {
    let path = b.dir.join("rig.toml");
    let path = path.to_str().unwrap();
    let bridge = b.spawn_logged(
        &[
            "bridge",
            path,
            "--host",
            "stand-b",
            "--start-timeout",
            "60",
            "--result",
            "bridge.json",
        ],
        "bridge.log",
    );
    let dyno = b.spawn_logged(&["dyno", path, "--unit", "rear"], "dyno.log");
    (bridge, dyno)
}

fn wait_exit(mut child: std::process::Child, timeout: Duration, what: &str) -> i32 {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status.code().unwrap_or(-1);
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            panic!("{what} did not exit within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn log(sb: &Sandbox, name: &str) -> String {
    std::fs::read_to_string(sb.dir.join(name)).unwrap_or_default()
}

/// Each recorded state, command and answer topic, in order, without the wall-clock stamp a
/// bridge puts on relayed answers.
fn physics(
    messages: &[(String, u64, Vec<u8>)],
) -> std::collections::BTreeMap<String, Vec<serde_json::Value>> {
    let mut map: std::collections::BTreeMap<String, Vec<serde_json::Value>> = Default::default();
    for (topic, _, data) in messages {
        let axle_topic = topic::command_axle(topic).is_some() || topic::is_feedback(topic);
        if !(topic == topic::PLANT_STATE || axle_topic) {
            continue;
        }
        let mut v: serde_json::Value = serde_json::from_slice(data).expect("JSON message");
        if let Some(o) = v.as_object_mut() {
            o.remove("answered_ns");
        }
        map.entry(topic.clone()).or_default().push(v);
    }
    map
}

#[test]
fn a_remote_unit_runs_a_lockstep_cycle_identical_to_one_host() {
    let Some(hosts) = Hosts::new("a_remote_unit_runs_a_lockstep_cycle_identical_to_one_host")
    else {
        return;
    };
    // The same rig on one machine.
    let one = Sandbox::new("remote-reference");
    let reference = one.run_ok(
        "rig.toml",
        &car_config("lockstep", "builtin:hilrig-default", 8.0),
        Duration::from_secs(120),
    );

    let a = Sandbox::new("remote-lockstep-a").in_netns(&hosts.a);
    let b = Sandbox::new("remote-lockstep-b").in_netns(&hosts.b);
    credentials(&a, &b, &remote_car("lockstep", 8.0));
    // Another rig's credentials for the same hosts: a certificate the rig's CA did not sign.
    let wrong = Sandbox::new("remote-lockstep-wrong");
    let other = wrong.write("rig.toml", &remote_car("lockstep", 8.0));
    let made = wrong.run(
        &["credentials", other.to_str().unwrap(), "--out", "creds"],
        Duration::from_secs(30),
    );
    assert!(made.status.success(), "{}", describe(&made));

    let (bridge_b, dyno_b) = start_host_b(&b);
    let path = a.dir.join("rig.toml");
    let run = a.spawn_logged(&["run", path.to_str().unwrap(), "--out", "out"], "run.log");
    wait_for_line(&b.dir.join("bridge.log"), "is up", Duration::from_secs(60));
    // While the rig runs: rogues on host B knock on the plant's bridge, rogues on host A on
    // the stand's, each kind in turn.
    let rogues: Vec<_> = [(&hosts.b, ADDR_A), (&hosts.a, ADDR_B)]
        .into_iter()
        .flat_map(|(ns, target)| {
            ["none", "wrong", "plain", "stranger"].map(|kind| {
                Rogue::start(
                    ns,
                    kind,
                    target,
                    &a.dir.join("creds"),
                    &wrong.dir.join("creds"),
                )
            })
        })
        .collect();
    let out = wait_output(run, Duration::from_secs(180), "hilrig run");
    assert!(out.status.success(), "{}", log(&a, "run.log"));
    let tried: Vec<(String, RogueOutcome)> = rogues.into_iter().map(Rogue::finish).collect();
    assert_eq!(
        wait_exit(dyno_b, Duration::from_secs(20), "host B's dyno"),
        0
    );
    assert_eq!(
        wait_exit(bridge_b, Duration::from_secs(20), "host B's bridge"),
        0,
        "{}",
        log(&b, "bridge.log")
    );
    let summary = read_json(&a.dir.join("out/summary.json"));
    assert_eq!(summary["units"][1]["host"], "stand-b");
    check_refusals(&tried, &a, &b);

    // The summaries agree in everything repeatable, but where the remote unit's own report
    // stays on its host.
    let strip = |mut s: serde_json::Value| {
        s = repeatable_summary(s);
        // Each side's own config file: the hosts' tables are the difference.
        for key in ["config", "config_hash"] {
            s.as_object_mut().unwrap().remove(key);
        }
        let u = s["units"][1].as_object_mut().unwrap();
        for key in [
            "host",
            "dyno_energy_absorbed_kwh",
            "dyno_energy_motoring_kwh",
            "mutual_load",
        ] {
            u.remove(key);
        }
        // The rig's mutual-load total sums the stands whose reports are here.
        s.as_object_mut().unwrap().remove("mutual_load");
        s
    };
    assert_eq!(strip(summary.clone()), strip(reference.clone()));
    assert_eq!(summary["outcome"], "completed");

    // The recordings: every state, command and answer, bit for bit (JSON keeps the shortest
    // round-trip text of each f64), but the wall-clock stamp of relayed answers.
    let remote = mcap_messages(&a.dir.join("out/run.mcap"));
    let local = mcap_messages(&one.dir.join("out/run.mcap"));
    assert_eq!(
        by_topic(&remote).keys().collect::<Vec<_>>(),
        by_topic(&local).keys().collect::<Vec<_>>(),
        "same topics"
    );
    let (r, l) = (physics(&remote), physics(&local));
    assert_eq!(r.keys().collect::<Vec<_>>(), l.keys().collect::<Vec<_>>());
    for (topic, x) in &r {
        let y = &l[topic];
        assert!(x.len() >= 8000, "{topic}: {} messages", x.len());
        assert_eq!(x.len(), y.len(), "{topic}");
        for (i, (p, q)) in x.iter().zip(y).enumerate() {
            assert_eq!(p, q, "{topic}: message {i} differs");
        }
    }
    for sb in [&one, &a, &b] {
        sb.assert_no_ipc_leftovers();
    }
}

/// Every rogue was refused every time: no session, no sample; each bridge counted and logged at
/// least as many refused connections as rogues knocked on its port with QUIC (a plain TCP rogue
/// finds no listener at all: the kernel refuses it before any bridge sees it). The stranger's
/// certificate is the rig CA's, so its handshake passes, but the bridges' access control lets
/// it declare nothing and sends it nothing.
fn check_refusals(tried: &[(String, RogueOutcome)], a: &Sandbox, b: &Sandbox) {
    for (what, r) in tried {
        eprintln!("{what}: {r:?}");
        assert!(r.attempts >= 3, "{what}: {r:?}");
        if what.contains("'stranger'") {
            assert_eq!(r.received, 0, "{what}: {r:?}");
        } else {
            assert_eq!((r.sessions, r.received), (0, 0), "{what}: {r:?}");
        }
    }
    for (result, target, log_file) in [
        (
            a.dir.join("out/bridge.json"),
            ADDR_A,
            a.dir.join("out/bridge.log"),
        ),
        (b.dir.join("bridge.json"), ADDR_B, b.dir.join("bridge.log")),
    ] {
        let knocks: u64 = tried
            .iter()
            .filter(|(what, _)| {
                what.ends_with(target) && !what.contains("'plain'") && !what.contains("'stranger'")
            })
            .map(|(_, r)| r.attempts)
            .sum();
        let report = read_json(&result);
        let refused = report["refused_peers"].as_u64().unwrap();
        // No rogue's message reached a relay (the stranger's forged answers included).
        assert_eq!(report["refused"], 0, "{}: {report:#}", result.display());
        assert!(
            refused >= knocks,
            "{}: {report:#} after {knocks} knocks",
            result.display()
        );
        // Each refusal is logged with its reason.
        let text = std::fs::read_to_string(&log_file).unwrap();
        let logged = text.matches("refused a connection").count() as u64;
        assert!(logged >= knocks, "{}: {text}", log_file.display());
        eprintln!("{target}'s bridge refused {refused} connection(s) after {knocks} knocks");
    }
}

/// A line of `ss -H -lntu` for the UDP socket of a QUIC link this bridge dialled: unconnected,
/// on any address, on an ephemeral port (never the configured 7447).
fn is_dialled_quic_socket(line: &str) -> bool {
    let fields: Vec<&str> = line.split(' ').collect();
    let port = fields
        .get(4)
        .and_then(|a| a.rsplit_once(':'))
        .and_then(|(_, p)| p.parse::<u16>().ok());
    fields.first() == Some(&"udp")
        && fields.get(4).is_some_and(|a| a.starts_with("0.0.0.0:"))
        && port.is_some_and(|p| p >= 32768)
}

/// What a rogue peer saw: connection attempts, sessions it got, samples it received.
#[derive(Debug, Default)]
struct RogueOutcome {
    attempts: u64,
    sessions: u64,
    received: u64,
}

/// The certificate and key a rogue of `kind` shows: another CA's for `wrong`, the rig CA's for
/// the spare host for `stranger`.
fn cert_of(
    kind: &str,
    creds: &std::path::Path,
    wrong: &std::path::Path,
) -> (std::path::PathBuf, std::path::PathBuf) {
    if kind == "stranger" {
        (creds.join("spare.pem"), creds.join("spare.key"))
    } else {
        (wrong.join("stand-b.pem"), wrong.join("stand-b.key"))
    }
}

/// A rogue Zenoh client in a namespace: this test binary again, running [`rogue_peer`].
struct Rogue {
    what: String,
    child: std::process::Child,
}

/// How many times a rogue knocks (every 200 ms, early in the run: every knock reaches a
/// running bridge).
const ROGUE_ATTEMPTS: &str = "3";

impl Rogue {
    /// `kind`: `none` (QUIC, trusting the rig's CA, no certificate of its own), `wrong` (a
    /// certificate of another CA), `plain` (TCP, no TLS) or `stranger` (the rig CA's
    /// certificate of a host that is no bridge's peer).
    fn start(
        ns: &str,
        kind: &str,
        target: &str,
        creds: &std::path::Path,
        wrong: &std::path::Path,
    ) -> Rogue {
        let child = Command::new("ip")
            .args(["netns", "exec", ns])
            .arg(std::env::current_exe().unwrap())
            .args(["remote::rogue_peer", "--exact", "--ignored", "--nocapture"])
            .env("HILRIG_ROGUE_KIND", kind)
            .env("HILRIG_ROGUE_TARGET", target)
            .env("HILRIG_ROGUE_CA", creds.join("rig-ca.pem"))
            .env("HILRIG_ROGUE_CERT", cert_of(kind, creds, wrong).0)
            .env("HILRIG_ROGUE_KEY", cert_of(kind, creds, wrong).1)
            .env("HILRIG_ROGUE_ATTEMPTS", ROGUE_ATTEMPTS)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the rogue peer");
        Rogue {
            what: format!("rogue '{kind}' at {target}"),
            child,
        }
    }

    fn finish(self) -> (String, RogueOutcome) {
        let out = wait_output(self.child, Duration::from_secs(60), &self.what);
        let text = String::from_utf8_lossy(&out.stdout);
        let line = text
            .lines()
            .find_map(|l| l.strip_prefix("ROGUE "))
            .unwrap_or_else(|| panic!("{}: no outcome: {}", self.what, describe(&out)));
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let n = |k: &str| v[k].as_u64().unwrap();
        (
            self.what,
            RogueOutcome {
                attempts: n("attempts"),
                sessions: n("sessions"),
                received: n("received"),
            },
        )
    }
}

/// The rogue peer itself, run by [`Rogue::start`] inside a namespace (ignored in a plain test
/// run: it needs the variables that say whom to attack). It opens a Zenoh client session to the
/// target bridge again and again; whenever one opens, it subscribes to every hilrig key and
/// publishes forged answers for the remote unit. It prints what it got.
#[test]
#[ignore = "the rogue peer of the remote tests: started by them inside a namespace"]
fn rogue_peer() {
    use zenoh::Wait;
    let var = |k: &str| std::env::var(k).unwrap_or_else(|_| panic!("{k} not set"));
    let (kind, target) = (var("HILRIG_ROGUE_KIND"), var("HILRIG_ROGUE_TARGET"));
    let tries: u64 = var("HILRIG_ROGUE_ATTEMPTS").parse().unwrap();
    let scheme = if kind == "plain" { "tcp" } else { "quic" };
    let mut config = zenoh::Config::default();
    let mut settings = vec![
        ("mode", "\"client\"".to_string()),
        ("connect/endpoints", format!("[\"{scheme}/{target}:7447\"]")),
        ("scouting/multicast/enabled", "false".to_string()),
        (
            "transport/link/tls/root_ca_certificate",
            format!("{:?}", var("HILRIG_ROGUE_CA")),
        ),
    ];
    if kind == "wrong" || kind == "stranger" {
        // Zenoh's client shows its certificate only with mTLS on.
        settings.push(("transport/link/tls/enable_mtls", "true".to_string()));
        settings.push((
            "transport/link/tls/connect_certificate",
            format!("{:?}", var("HILRIG_ROGUE_CERT")),
        ));
        settings.push((
            "transport/link/tls/connect_private_key",
            format!("{:?}", var("HILRIG_ROGUE_KEY")),
        ));
    }
    for (k, v) in settings {
        config.insert_json5(k, &v).unwrap();
    }
    let received = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let (mut attempts, mut sessions) = (0u64, 0u64);
    while attempts < tries {
        attempts += 1;
        if let Ok(session) = zenoh::open(config.clone()).wait() {
            sessions += 1;
            let count = received.clone();
            let _sub = session
                .declare_subscriber("hilrig/**")
                .callback(move |sample| {
                    // Its own forged answers come back to it locally; only others' count.
                    if sample.payload().to_bytes().as_ref() != [0x77u8; 64] {
                        count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                })
                .wait();
            for _ in 0..100 {
                let _ = session
                    .put("hilrig/awd-car/unit/rear/up", vec![0x77u8; 64])
                    .wait();
                std::thread::sleep(Duration::from_millis(5));
            }
            let _ = session.close().wait();
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    println!(
        "ROGUE {{\"attempts\":{attempts},\"sessions\":{sessions},\"received\":{}}}",
        received.load(std::sync::atomic::Ordering::Relaxed)
    );
}

#[test]
fn an_insecure_link_runs_and_every_process_says_so() {
    let Some(hosts) = Hosts::new("an_insecure_link_runs_and_every_process_says_so") else {
        return;
    };
    let a = Sandbox::new("remote-insecure-a").in_netns(&hosts.a);
    let b = Sandbox::new("remote-insecure-b").in_netns(&hosts.b);
    let config = two_hosts("lockstep", 2.0, "insecure_link = true", "tcp");
    a.write("rig.toml", &config);
    b.write("rig.toml", &config);
    let (bridge_b, dyno_b) = start_host_b(&b);
    let path = a.dir.join("rig.toml");
    let out = a.run(
        &["run", path.to_str().unwrap(), "--out", "out"],
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "{}", describe(&out));
    assert_eq!(
        wait_exit(dyno_b, Duration::from_secs(20), "host B's dyno"),
        0
    );
    assert_eq!(
        wait_exit(bridge_b, Duration::from_secs(20), "host B's bridge"),
        0
    );
    let run_err = String::from_utf8_lossy(&out.stderr).into_owned();
    for (what, text) in [
        ("hilrig run", run_err),
        ("plant", log(&a, "out/plant.log")),
        ("plant's bridge", log(&a, "out/bridge.log")),
        ("dyno 'front'", log(&a, "out/dyno-front.log")),
        ("stand's bridge", log(&b, "bridge.log")),
        ("dyno 'rear'", log(&b, "dyno.log")),
    ] {
        assert!(text.contains("WARNING: INSECURE LINK"), "{what}: {text}");
    }
    let report = read_json(&a.dir.join("out/bridge.json"));
    assert_eq!(report["refused_peers"], 0, "{report:#}");
    for sb in [&a, &b] {
        sb.assert_no_ipc_leftovers();
    }
}

#[test]
fn a_remote_unit_runs_realtime_at_1_khz() {
    let Some(hosts) = Hosts::new("a_remote_unit_runs_realtime_at_1_khz") else {
        return;
    };
    let a = Sandbox::new("remote-realtime-a").in_netns(&hosts.a);
    let b = Sandbox::new("remote-realtime-b").in_netns(&hosts.b);
    credentials(&a, &b, &remote_car("realtime", 8.0));
    let (bridge_b, dyno_b) = start_host_b(&b);
    let path = a.dir.join("rig.toml");
    let out = a.run(
        &["run", path.to_str().unwrap(), "--out", "out"],
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "{}", describe(&out));
    assert_eq!(
        wait_exit(dyno_b, Duration::from_secs(20), "host B's dyno"),
        0
    );
    assert_eq!(
        wait_exit(bridge_b, Duration::from_secs(20), "host B's bridge"),
        0
    );
    let summary = read_json(&a.dir.join("out/summary.json"));
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    assert_eq!(summary["ticks"], 8000);
    assert_eq!(summary["units"][1]["lost"], false);
    // The remote unit answered: the plant integrated its torque.
    assert!(
        summary["units"][1]["energy_kwh_positive"].as_f64().unwrap() > 0.0,
        "{summary:#}"
    );
    // Round trips through both bridges were measured on the plant's clock.
    assert!(
        summary["timing"]["loop_round_trip_us"]["count"]
            .as_u64()
            .unwrap()
            > 1000
    );
    let dyno_log = log(&b, "dyno.log");
    assert!(dyno_log.contains("stand in safe state"), "{dyno_log}");
    for sb in [&a, &b] {
        sb.assert_no_ipc_leftovers();
    }
}

#[test]
fn cutting_the_link_mid_run_faults_both_sides_under_control() {
    let Some(hosts) = Hosts::new("cutting_the_link_mid_run_faults_both_sides_under_control") else {
        return;
    };
    let a = Sandbox::new("remote-cut-a").in_netns(&hosts.a);
    let b = Sandbox::new("remote-cut-b").in_netns(&hosts.b);
    credentials(&a, &b, &remote_car("realtime", 30.0));
    let (bridge_b, dyno_b) = start_host_b(&b);
    let path = a.dir.join("rig.toml");
    let run = a.spawn_logged(&["run", path.to_str().unwrap(), "--out", "out"], "run.log");
    wait_for_line(&b.dir.join("bridge.log"), "is up", Duration::from_secs(60));
    // Running, and a few seconds into the cycle (the car is moving).
    wait_for_line(
        &a.dir.join("out/plant.log"),
        "running",
        Duration::from_secs(60),
    );
    std::thread::sleep(Duration::from_secs(4));
    // Each host's bridge listens on its configured endpoint and nothing else (no scouting
    // sockets, no other ports): what `ss` lists in each namespace while the rig runs. Beside
    // the listener, a QUIC link that a bridge dialled has a UDP socket of its own on an
    // ephemeral port; it is a client endpoint that accepts no connection.
    for (ns, addr) in [(&hosts.a, ADDR_A), (&hosts.b, ADDR_B)] {
        let out = Command::new("ip")
            .args(["netns", "exec", ns, "ss", "-H", "-lntu"])
            .output()
            .expect("ss");
        let listening: Vec<String> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
            .filter(|l| !is_dialled_quic_socket(l))
            .collect();
        assert_eq!(listening.len(), 1, "{ns}: {listening:#?}");
        assert!(
            listening[0].starts_with("udp UNCONN")
                && listening[0].contains(&format!("{addr}:7447")),
            "{ns}: {listening:#?}"
        );
    }
    hosts.cut();

    let out = wait_output(run, Duration::from_secs(60), "hilrig run");
    assert_eq!(out.status.code(), Some(1), "{}", log(&a, "run.log"));
    let summary = read_json(&a.dir.join("out/summary.json"));
    assert_eq!(summary["outcome"], "fault");
    let first = summary["first_fault"]["reason"].as_str().unwrap();
    assert!(first.contains("unit 'rear' did not answer"), "{first}");
    assert_eq!(summary["units"][1]["lost"], true);
    // The plant's side: a controlled stop of the local unit to standstill.
    assert!(
        summary["final_speed_kmh"].as_f64().unwrap() < 1.0,
        "{summary:#}"
    );
    let states: Vec<&str> = summary["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["state"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["idle", "armed", "running", "stopping", "fault"]);

    // The stand's side: its watchdog brought the stand to its safe state by itself, and its
    // bridge ended with a fault naming why.
    assert_eq!(
        wait_exit(dyno_b, Duration::from_secs(20), "host B's dyno"),
        1
    );
    let dyno_log = log(&b, "dyno.log");
    assert!(dyno_log.contains("watchdog"), "{dyno_log}");
    assert!(dyno_log.contains("safe state"), "{dyno_log}");
    assert_eq!(
        wait_exit(bridge_b, Duration::from_secs(20), "host B's bridge"),
        1
    );
    let bridge_log = log(&b, "bridge.log");
    assert!(bridge_log.contains("unit 'rear' ended"), "{bridge_log}");
    eprintln!(
        "link cut: plant: {first} (tick {}); stand: {}",
        summary["first_fault"]["tick"],
        dyno_log.lines().last().unwrap_or_default()
    );

    // Nothing left behind on either host.
    for sb in [&a, &b] {
        sb.assert_no_ipc_leftovers();
        assert!(
            crate::harness::live_pids_with(sb.dir.to_str().unwrap()).is_empty(),
            "processes left on {}",
            sb.dir.display()
        );
    }
}
