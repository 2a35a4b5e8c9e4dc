//! Another user on the same computer: can open no file of a running rig, cannot keep a rig from
//! starting nor block its e-stop; the e-stop falls back to a signal; `hilrig stop` on a plant
//! still waiting for its units stops it; a bad prefix or run directory exits 2.
//!
//! The other user is a uid no account has ([`OTHER_UID`]), taken by a forked child of the test
//! (`setgid`/`setuid`, root only: elsewhere the cases that need it are skipped through
//! [`crate::skipped`]). The child does only what is safe after `fork` in a threaded process:
//! `open`, `write`, `close`, `_exit` on paths prepared before the fork.

use crate::harness::*;
use crate::skipped::skipped;
use std::ffi::CString;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A uid (and gid) no account has: the other user of these tests.
const OTHER_UID: u32 = 64_123;

/// Whether this test may act as another user (it runs as root); says so when not.
fn can_act_as_other_user() -> bool {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    if !root {
        skipped("acting as another user needs root (setuid to a spare uid)");
    }
    root
}

/// Runs `act` in a forked child as [`OTHER_UID`]; its exit status (200: could not switch).
fn as_other_user(act: impl FnOnce() -> i32) -> i32 {
    // SAFETY: the child calls only async-signal-safe functions (setgroups, setgid, setuid,
    // open, write, close, _exit) on memory prepared before the fork, then exits.
    unsafe {
        let pid = libc::fork();
        assert!(pid >= 0, "fork failed");
        if pid == 0 {
            if libc::setgroups(0, std::ptr::null()) != 0
                || libc::setgid(OTHER_UID) != 0
                || libc::setuid(OTHER_UID) != 0
            {
                libc::_exit(200);
            }
            libc::_exit(act());
        }
        let mut status = 0;
        libc::waitpid(pid, &mut status, 0);
        assert!(
            libc::WIFEXITED(status),
            "the other user's child died: {status}"
        );
        libc::WEXITSTATUS(status)
    }
}

fn c_paths(paths: &[PathBuf]) -> Vec<CString> {
    paths
        .iter()
        .map(|p| CString::new(p.to_str().unwrap()).unwrap())
        .collect()
}

/// As the other user, opens each of `paths` for reading and for writing: the index + 1 of the
/// first that opened (capped at 254), 0 when none did.
fn other_user_opens_any(paths: &[PathBuf]) -> Option<PathBuf> {
    let c = c_paths(paths);
    let code = as_other_user(|| {
        for (i, p) in c.iter().enumerate() {
            for flags in [libc::O_RDONLY, libc::O_WRONLY, libc::O_RDWR] {
                // SAFETY: a NUL-terminated path; the descriptor is closed at once.
                let fd = unsafe { libc::open(p.as_ptr(), flags | libc::O_NONBLOCK) };
                if fd >= 0 {
                    unsafe { libc::close(fd) };
                    return (i + 1).min(254) as i32;
                }
            }
        }
        0
    });
    assert_ne!(code, 200, "could not become uid {OTHER_UID}");
    (code != 0).then(|| paths[code as usize - 1].clone())
}

/// As the other user, creates each of `paths` (mode 0666, 64 bytes of garbage); how many.
fn other_user_creates(paths: &[PathBuf]) -> usize {
    let c = c_paths(paths);
    let code = as_other_user(|| {
        let mut made = 0;
        for p in &c {
            // SAFETY: a NUL-terminated path; the descriptor is closed at once.
            unsafe {
                let fd = libc::open(
                    p.as_ptr(),
                    libc::O_CREAT | libc::O_EXCL | libc::O_WRONLY,
                    0o666,
                );
                if fd >= 0 {
                    libc::fchmod(fd, 0o666);
                    libc::write(fd, [0xab_u8; 64].as_ptr().cast(), 64);
                    libc::close(fd);
                    made += 1;
                }
            }
        }
        made.min(199)
    });
    assert_ne!(code, 200, "could not become uid {OTHER_UID}");
    code as usize
}

/// Every file in `/dev/shm` of this sandbox's prefix, with its owner.
fn shm_files(sb: &Sandbox) -> Vec<(PathBuf, u32)> {
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&sb.prefix))
        .filter_map(|e| Some((e.path(), e.metadata().ok()?.uid())))
        .collect()
}

/// Every file and directory under `dir`, `dir` included.
fn tree(dir: &Path) -> Vec<PathBuf> {
    let mut all = vec![dir.to_path_buf()];
    if let Ok(entries) = std::fs::read_dir(dir) {
        for entry in entries.flatten() {
            let path = entry.path();
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                all.extend(tree(&path));
            } else {
                all.push(path);
            }
        }
    }
    all
}

/// Removes the other user's files of this sandbox's prefix (root may, in sticky `/dev/shm`).
fn remove_other_users_files(sb: &Sandbox) {
    for (path, uid) in shm_files(sb) {
        if uid == OTHER_UID {
            std::fs::remove_file(&path).unwrap();
        }
    }
}

/// A realtime car that runs for a minute unless stopped.
fn long_car(sb: &Sandbox) -> PathBuf {
    sb.write(
        "car.toml",
        &car_config("realtime", "builtin:hilrig-default", 60.0),
    )
}

/// The bare prefix's iceoryx2 node counter: the file whose pre-creation by another user
/// stopped every run of the prefix before hilrig named its domains.
fn bare_counter(sb: &Sandbox) -> PathBuf {
    PathBuf::from(format!("/dev/shm/{}node.0_10_0.global_mgmt", sb.prefix))
}

/// Another user can open no file of a running rig (`/dev/shm` and the run directory), every
/// file is the rig user's with no group or other bits; files the other user creates under the
/// rig's prefix before and between runs (the node counter of the bare prefix, every name the
/// last run had) keep no run from starting, and the e-stop works while they are there.
#[test]
fn another_user_can_neither_open_nor_block_a_rig() {
    if !can_act_as_other_user() {
        return;
    }
    let sb = Sandbox::new("other-user");
    assert_eq!(other_user_creates(&[bare_counter(&sb)]), 1);
    let config = long_car(&sb);
    let child = sb.spawn(&["run", config.to_str().unwrap(), "--out", "a"]);
    wait_for_line(
        &sb.dir.join("a/plant.log"),
        "running",
        Duration::from_secs(30),
    );

    let ours: Vec<PathBuf> = shm_files(&sb)
        .into_iter()
        .filter(|(_, uid)| *uid != OTHER_UID)
        .map(|(p, _)| p)
        .collect();
    assert!(ours.len() > 10, "a running rig's files: {ours:#?}");
    for path in &ours {
        let meta = std::fs::metadata(path).unwrap();
        assert_eq!(meta.uid(), 0, "{} is the rig user's", path.display());
        assert_eq!(
            meta.mode() & 0o077,
            0,
            "{} mode {:o}",
            path.display(),
            meta.mode()
        );
    }
    let run_dir = run_dir();
    let private = tree(&run_dir);
    assert!(private.len() > 5, "the run directory: {private:#?}");
    let dir_mode = std::fs::metadata(&run_dir).unwrap().mode() & 0o777;
    assert_eq!(dir_mode, 0o700, "{}", run_dir.display());
    let every: Vec<PathBuf> = ours.iter().chain(&private).cloned().collect();
    let opened = other_user_opens_any(&every);
    assert!(opened.is_none(), "the other user opened {opened:?}");
    eprintln!(
        "another user opened none of {} files in /dev/shm and {} entries of {}",
        ours.len(),
        private.len(),
        run_dir.display()
    );

    let estop = sb.run(
        &["stop", "--rig", "awd-car", "--estop"],
        Duration::from_secs(20),
    );
    assert_eq!(estop.status.code(), Some(0), "{}", describe(&estop));
    assert!(
        String::from_utf8_lossy(&estop.stdout).contains("e-stop (immediate torque-off) requested")
    );
    let a = wait_output(child, Duration::from_secs(30), "hilrig run a");
    assert_eq!(a.status.code(), Some(3), "{}", describe(&a));

    // Between runs, the other user takes every name the last run had.
    let taken = other_user_creates(&ours);
    assert_eq!(
        taken,
        ours.len(),
        "the other user could create every old name"
    );
    let b = sb.run_ok(
        "short.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
        Duration::from_secs(60),
    );
    assert_eq!(b["outcome"], "completed", "{b:#}");
    remove_other_users_files(&sb);
    sb.assert_no_ipc_leftovers();
}

/// When the control service cannot be reached (here: the domain's node counter overwritten, as
/// another user could do to iceoryx2's own world-writable one), `hilrig stop --estop` sends
/// the e-stop signal to the plant from its pid record; the plant turns the torque off with the
/// usual reporting, and `stop` exits 0 once the plant has exited.
#[test]
fn estop_falls_back_to_a_signal_when_the_control_service_is_unreachable() {
    let sb = Sandbox::new("estop-signal");
    let config = long_car(&sb);
    let child = sb.spawn(&["run", config.to_str().unwrap(), "--out", "out"]);
    wait_for_line(
        &sb.dir.join("out/plant.log"),
        "running",
        Duration::from_secs(30),
    );
    let counter = shm_files(&sb)
        .into_iter()
        .map(|(p, _)| p)
        .find(|p| p.to_string_lossy().ends_with(".global_mgmt"))
        .expect("the domain's node counter");
    {
        use std::io::Write;
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .open(&counter)
            .unwrap();
        file.write_all(&[0xff_u8; 16]).unwrap();
    }

    let asked = Instant::now();
    let estop = sb.run(
        &["stop", "--rig", "awd-car", "--estop"],
        Duration::from_secs(20),
    );
    let took = asked.elapsed();
    assert_eq!(estop.status.code(), Some(0), "{}", describe(&estop));
    let said = String::from_utf8_lossy(&estop.stderr);
    assert!(
        said.contains("sending the e-stop as SIGUSR1"),
        "{}",
        describe(&estop)
    );
    assert!(
        String::from_utf8_lossy(&estop.stdout).contains("exited"),
        "{}",
        describe(&estop)
    );
    eprintln!("e-stop by signal: `hilrig stop --estop` returned after {took:?}");
    let out = wait_output(child, Duration::from_secs(30), "hilrig run");
    assert_eq!(out.status.code(), Some(3), "{}", describe(&out));
    let summary = read_json(&sb.dir.join("out/summary.json"));
    assert_eq!(summary["outcome"], "aborted", "{summary:#}");
    assert_eq!(
        summary["reactions"][0]["reaction"], "torque_off",
        "{summary:#}"
    );
    let reason = summary["reactions"][0]["reason"].as_str().unwrap();
    assert!(reason.contains("e-stop by signal SIGUSR1"), "{reason}");
    for unit in ["front", "rear"] {
        let log = std::fs::read_to_string(sb.dir.join(format!("out/dyno-{unit}.log"))).unwrap();
        assert!(log.contains("safe state"), "dyno {unit} log:\n{log}");
    }
    sb.assert_no_ipc_leftovers();
}

/// `hilrig stop` on a plant still waiting for its units' hellos (`--hold`, no unit started)
/// ends that plant at once (exit 3) instead of letting it wait for its hello timeout.
#[test]
fn stop_ends_a_plant_waiting_for_its_units() {
    let sb = Sandbox::new("stop-waiting");
    let config = sb.write(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
    );
    let plant = sb.spawn_logged(
        &[
            "plant",
            config.to_str().unwrap(),
            "--hold",
            "--result",
            "plant.json",
        ],
        "plant.log",
    );
    wait_for_line(
        &sb.dir.join("plant.log"),
        "waiting for every unit's hello",
        Duration::from_secs(30),
    );
    let asked = Instant::now();
    let stop = sb.run(&["stop", "--rig", "awd-car"], Duration::from_secs(20));
    assert_eq!(stop.status.code(), Some(0), "{}", describe(&stop));
    assert!(
        String::from_utf8_lossy(&stop.stdout).contains("before the first tick"),
        "{}",
        describe(&stop)
    );
    let out = wait_output(plant, Duration::from_secs(20), "plant");
    let took = asked.elapsed();
    assert_eq!(out.status.code(), Some(3), "{}", describe(&out));
    assert!(
        took < Duration::from_secs(5),
        "the plant took {took:?} to stop"
    );
    let report = read_json(&sb.dir.join("plant.json"));
    assert_eq!(report["outcome"], "aborted", "{report:#}");
    assert!(
        report["end_reason"]
            .as_str()
            .unwrap()
            .contains("while waiting"),
        "{report:#}"
    );
    sb.assert_no_ipc_leftovers();
}

/// An invalid `HILRIG_IPC_PREFIX` exits 2 saying what a prefix may be; a run directory that
/// belongs to another user exits 2 naming it and its owner (root only).
#[test]
fn a_bad_prefix_or_a_foreign_run_directory_exits_2() {
    let sb = Sandbox::new("bad-prefix");
    let config = sb.write(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
    );
    for args in [
        vec!["stop", "--rig", "awd-car"],
        vec!["run", config.to_str().unwrap(), "--no-log"],
    ] {
        let out = sb
            .command(&args)
            .env("HILRIG_IPC_PREFIX", "no/slashes")
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(
            said.contains("'no/slashes' is not a valid prefix"),
            "{said}"
        );
        assert!(said.contains("letters, digits, '-' or '_'"), "{said}");
    }
    if !can_act_as_other_user() {
        return;
    }
    let xdg = sb.dir.join("xdg");
    std::fs::create_dir_all(xdg.join("hilrig")).unwrap();
    std::os::unix::fs::chown(xdg.join("hilrig"), Some(OTHER_UID), Some(OTHER_UID)).unwrap();
    let out = sb
        .command(&["stop", "--rig", "awd-car", "--estop"])
        .env("XDG_RUNTIME_DIR", &xdg)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains(&format!("{}/hilrig", xdg.display())),
        "{said}"
    );
    assert!(
        said.contains(&format!("belongs to uid {OTHER_UID}")),
        "{said}"
    );
    sb.assert_no_ipc_leftovers();
}
