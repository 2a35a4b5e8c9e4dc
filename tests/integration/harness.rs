//! Test sandbox: own iceoryx2 prefix, own folder, the `hilrig` binary, rich failure output.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

static NEXT: AtomicUsize = AtomicUsize::new(0);

/// The `hilrig` binary cargo built for these tests.
pub fn hilrig_exe() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_hilrig"))
}

/// One test's private world.
pub struct Sandbox {
    pub dir: PathBuf,
    pub prefix: String,
    /// Network namespace its processes run in (a "host" of a multi-host test), if any.
    pub netns: Option<String>,
}

impl Sandbox {
    pub fn new(name: &str) -> Sandbox {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let prefix = format!("ht{}x{n}_", std::process::id());
        let dir =
            std::env::temp_dir().join(format!("hilrig-test-{}-{n}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Sandbox {
            dir,
            prefix,
            netns: None,
        }
    }

    /// The same sandbox, its processes running in network namespace `netns` (`ip netns exec`).
    pub fn in_netns(mut self, netns: &str) -> Sandbox {
        self.netns = Some(netns.to_string());
        self
    }

    /// Writes a file into the sandbox and returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    /// A `hilrig` command with this sandbox's prefix, run in its folder.
    pub fn command(&self, args: &[&str]) -> Command {
        let mut c = match &self.netns {
            None => Command::new(hilrig_exe()),
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(hilrig_exe());
                c
            }
        };
        c.args(args)
            .current_dir(&self.dir)
            .env("HILRIG_IPC_PREFIX", &self.prefix)
            .stdin(Stdio::null());
        c
    }

    /// Runs `hilrig ARGS` to completion (with a watchdog) and returns its output.
    pub fn run(&self, args: &[&str], timeout: Duration) -> Output {
        let child = self
            .command(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start hilrig");
        wait_output(child, timeout, &format!("hilrig {}", args.join(" ")))
    }

    /// Writes `config` as `name`, runs `hilrig run` on it into `out/`, requires success, and
    /// returns its summary.json.
    pub fn run_ok(&self, name: &str, config: &str, timeout: Duration) -> serde_json::Value {
        let path = self.write(name, config);
        let out = self.run(&["run", path.to_str().unwrap(), "--out", "out"], timeout);
        assert!(out.status.success(), "{}", describe(&out));
        read_json(&self.dir.join("out/summary.json"))
    }

    /// Starts `hilrig ARGS` in the background.
    pub fn spawn(&self, args: &[&str]) -> Child {
        self.command(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start hilrig")
    }

    /// Starts `hilrig ARGS` in the background with stdout and stderr going to `log` in the
    /// sandbox (read it with [`wait_for_line`]).
    pub fn spawn_logged(&self, args: &[&str], log: &str) -> Child {
        let file = std::fs::File::create(self.dir.join(log)).unwrap();
        self.command(args)
            .stdout(file.try_clone().unwrap())
            .stderr(file)
            .spawn()
            .expect("start hilrig")
    }

    /// Every iceoryx2 file of this sandbox's prefix still on disk (in `/dev/shm` and in the
    /// user's run directory: iceoryx2's records, the prefix's domain token, pid records).
    pub fn ipc_leftovers(&self) -> Vec<PathBuf> {
        let mut found = Vec::new();
        let run_dir = run_dir();
        for root in [Path::new("/dev/shm"), Path::new("/tmp/iceoryx2"), &run_dir] {
            collect_with_prefix(root, &self.prefix, &mut found);
        }
        found
    }

    /// Asserts that the prefix left nothing behind (waits briefly for exiting processes).
    pub fn assert_no_ipc_leftovers(&self) {
        let start = Instant::now();
        loop {
            let left = self.ipc_leftovers();
            if left.is_empty() {
                return;
            }
            if start.elapsed() > Duration::from_secs(3) {
                panic!(
                    "shared-memory files left behind by prefix {}: {left:#?}",
                    self.prefix
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Sandbox {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// The hilrig run directory of this user (as `hilrig-runtime`'s `rundir::path` finds it).
pub fn run_dir() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR") {
        Some(dir) if Path::new(&dir).is_absolute() => Path::new(&dir).join("hilrig"),
        // SAFETY: geteuid has no preconditions.
        _ => PathBuf::from(format!("/tmp/hilrig-{}", unsafe { libc::geteuid() })),
    }
}

fn collect_with_prefix(dir: &Path, prefix: &str, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if entry.file_name().to_string_lossy().starts_with(prefix) {
            out.push(path.clone());
        }
        if path.is_dir() {
            collect_with_prefix(&path, prefix, out);
        }
    }
}

/// Waits for a child with a watchdog (a hung rig fails the test instead of hanging CI).
pub fn wait_output(mut child: Child, timeout: Duration, what: &str) -> Output {
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "{what} did not finish within {timeout:?}\n{}",
                describe(&out)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Status, stdout and stderr, for failure messages.
pub fn describe(out: &Output) -> String {
    format!(
        "status: {}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("parse {}: {e}", path.display()))
}

/// Every message of an MCAP file as (topic, log_time, payload), in file order.
pub fn mcap_messages(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    mcap::MessageStream::new(&bytes)
        .expect("valid MCAP")
        .map(|m| {
            let m = m.expect("readable message");
            (m.channel.topic.clone(), m.log_time, m.data.into_owned())
        })
        .collect()
}

/// Copies the recording `src` to `dst`, every record as it was except the messages for which
/// `edit(topic, payload)` returns a new payload (to alter a recording deliberately).
pub fn rewrite_mcap(src: &Path, dst: &Path, mut edit: impl FnMut(&str, &[u8]) -> Option<Vec<u8>>) {
    let bytes = std::fs::read(src).unwrap();
    let mut out =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(dst).unwrap())).unwrap();
    for record in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let mcap::records::Record::Metadata(m) = record.unwrap() {
            out.write_metadata(&m).unwrap();
        }
    }
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let mut message = message.unwrap();
        if let Some(data) = edit(&message.channel.topic, &message.data) {
            message.data = std::borrow::Cow::Owned(data);
        }
        out.write(&message).unwrap();
    }
    out.finish().unwrap();
}

/// Messages grouped by topic, each topic's in order.
pub fn by_topic(
    messages: &[(String, u64, Vec<u8>)],
) -> std::collections::BTreeMap<String, Vec<Vec<u8>>> {
    let mut map: std::collections::BTreeMap<String, Vec<Vec<u8>>> = Default::default();
    for (topic, _, data) in messages {
        map.entry(topic.clone()).or_default().push(data.clone());
    }
    map
}

/// Staleness budget of the tests' realtime rigs, ticks (0.5 s at 1 kHz). The default, 50 ms,
/// suits a rig's own computer; on a shared 2-core CI machine running several rigs at once a
/// healthy unit can stall longer than that, and a test that is not about staleness must not
/// fault on it. The fault-injection suite sets its own.
pub const TEST_STALE_TICKS: u64 = 500;

/// A short variant of the built-in AWD car: same vehicle, `cycle`, `duration_s`, `mode`
/// (realtime with [`TEST_STALE_TICKS`]).
pub fn car_config(mode: &str, cycle: &str, duration_s: f64) -> String {
    let base = include_str!("../../config/rigs/awd-car.toml");
    let base = if mode == "realtime" {
        base.replace(
            "rate_hz = 1000",
            &format!("rate_hz = 1000\nstale_feedback_ticks = {TEST_STALE_TICKS}"),
        )
    } else {
        base.to_string()
    };
    base.replace("mode = \"lockstep\"", &format!("mode = \"{mode}\""))
        .replace(
            "cycle = \"builtin:hilrig-default\"",
            &format!("cycle = \"{cycle}\""),
        )
        .replace("[run]\n", &format!("[run]\nduration_s = {duration_s}\n"))
}

/// A short variant of the built-in 6x6 truck.
pub fn truck_config(mode: &str, cycle: &str, duration_s: f64) -> String {
    let base = include_str!("../../config/rigs/truck-6x6.toml");
    base.replace("mode = \"lockstep\"", &format!("mode = \"{mode}\""))
        .replace(
            "cycle = \"builtin:hilrig-default\"",
            &format!("cycle = \"{cycle}\""),
        )
        .replace("[run]\n", &format!("[run]\nduration_s = {duration_s}\n"))
}

/// Waits until `path` contains `needle` (a process's log line), or fails with the file.
pub fn wait_for_line(path: &Path, needle: &str, timeout: Duration) {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if std::fs::read_to_string(path).is_ok_and(|t| t.contains(needle)) {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!(
        "'{needle}' never appeared in {}:\n{}",
        path.display(),
        std::fs::read_to_string(path).unwrap_or_default()
    );
}

/// Pid of the live `hilrig ROLE` process of this sandbox (for a dyno: of unit `unit`).
pub fn role_pid(sb: &Sandbox, role: &str, unit: Option<&str>) -> u32 {
    live_pids_with(sb.dir.to_str().unwrap())
        .into_iter()
        .find(|pid| {
            let Ok(c) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
                return false;
            };
            let args: Vec<String> = String::from_utf8_lossy(&c)
                .split('\0')
                .map(str::to_string)
                .collect();
            args.get(1).map(String::as_str) == Some(role)
                && unit.is_none_or(|u| args.windows(2).any(|w| w[0] == "--unit" && w[1] == u))
        })
        .unwrap_or_else(|| panic!("no live {role} {unit:?} process"))
}

/// The JSON messages of `topic` in a recording, in order.
pub fn topic_json(messages: &[(String, u64, Vec<u8>)], topic: &str) -> Vec<serde_json::Value> {
    messages
        .iter()
        .filter(|(t, _, _)| t == topic)
        .map(|(_, _, d)| serde_json::from_slice(d).expect("JSON message"))
        .collect()
}

/// Pids of live processes whose command line mentions `needle`.
pub fn live_pids_with(needle: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        let stat = std::fs::read_to_string(entry.path().join("stat")).unwrap_or_default();
        let zombie = stat.split(") ").nth(1).is_some_and(|s| s.starts_with('Z'));
        if cmd.contains(needle) && !zombie {
            pids.push(pid);
        }
    }
    pids
}

/// `summary.json` without what may differ between two runs of the same rig: process ids,
/// wall-clock timing, paths, the recording's size in bytes, and the wall-clock duration of each
/// CAN unit's safe state.
pub fn repeatable_summary(mut s: serde_json::Value) -> serde_json::Value {
    for key in [
        "processes",
        "wall_time_s",
        "mcap",
        "realtime_factor",
        "timing",
    ] {
        s.as_object_mut().unwrap().remove(key);
    }
    // Chunks close by size or after a second of wall time, so the file's size may differ.
    if let Some(logger) = s["logger"].as_object_mut() {
        logger.remove("mcap_bytes");
    }
    if let Some(units) = s["units"].as_array_mut() {
        for u in units {
            if let Some(safe) = u["can"]["safe_state"].as_object_mut() {
                safe.remove("duration_s");
            }
        }
    }
    s
}

/// Whether python3 has `module`; when not, a skip is recorded, or (with the environment
/// variable `require` set, as CI sets it) the test fails.
pub fn python_module_available(module: &str, require: &str, test: &str) -> bool {
    let have = Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .status()
        .is_ok_and(|s| s.success());
    if !have {
        if std::env::var_os(require).is_some() {
            panic!("python3 with the `{module}` package is required here (pip install {module})");
        }
        crate::skipped::skipped(format!(
            "{test}: python3 -c 'import {module}' failed (pip install {module})"
        ));
    }
    have
}

/// Whether `python3` with the `mcap` package is here for `test` to use. Where CI requires it
/// (`HILRIG_REQUIRE_PYTHON_MCAP` set) its absence fails the test; elsewhere the test skips, saying
/// so.
pub fn python_mcap_available(test: &str) -> bool {
    python_module_available("mcap", "HILRIG_REQUIRE_PYTHON_MCAP", test)
}
