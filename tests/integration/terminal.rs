//! What `hilrig run` shows while it runs: a progress bar (lockstep) or a status line
//! (realtime) on a terminal, and nothing of the kind when its output is a pipe or a file.
//!
//! A terminal comes from `script(1)` (util-linux), which runs the command on a pseudo-terminal.

use crate::harness::{Sandbox, car_config, describe, hilrig_exe, wait_output};
use std::process::{Command, Stdio};
use std::time::Duration;

/// Runs `hilrig ARGS` on a pseudo-terminal; returns what the terminal showed.
fn on_terminal(sb: &Sandbox, args: &[&str]) -> Option<String> {
    if Command::new("script").arg("--version").output().is_err() {
        crate::skipped::skipped("script(1) (util-linux) is not installed");
        return None;
    }
    let line = std::iter::once(hilrig_exe().display().to_string())
        .chain(args.iter().map(|a| a.to_string()))
        .collect::<Vec<_>>()
        .join(" ");
    let child = Command::new("script")
        .args(["-qfec", &line, "/dev/null"])
        .current_dir(&sb.dir)
        .env("HILRIG_IPC_PREFIX", &sb.prefix)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = wait_output(child, Duration::from_secs(60), &line);
    assert!(out.status.success(), "{}", describe(&out));
    Some(String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn lockstep_run_shows_a_progress_bar_on_a_terminal_only() {
    let sb = Sandbox::new("term-lockstep");
    let config = sb.write(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 4.0),
    );
    let Some(shown) = on_terminal(&sb, &["run", config.to_str().unwrap(), "--out", "out"]) else {
        return;
    };
    assert!(
        shown.contains("/4.0 s simulated") && shown.contains("real time") && shown.contains('%'),
        "a progress bar over simulated time:\n{shown}"
    );
    assert!(shown.contains("summary:"), "then the summary:\n{shown}");

    let piped = sb.run(
        &["run", config.to_str().unwrap(), "--out", "out2"],
        Duration::from_secs(60),
    );
    assert!(piped.status.success(), "{}", describe(&piped));
    let text = String::from_utf8_lossy(&piped.stderr).into_owned()
        + &String::from_utf8_lossy(&piped.stdout);
    assert!(
        !text.contains("s simulated ·") && !text.contains('\u{1b}'),
        "no bar and no escape codes in piped output:\n{text}"
    );
    sb.assert_no_ipc_leftovers();
}

#[test]
fn realtime_run_shows_a_status_line_on_a_terminal() {
    let sb = Sandbox::new("term-realtime");
    let mut config = car_config("realtime", "builtin:accel-brake", 1.5);
    config.push_str("\n[timing]\noverrun_policy = \"count\"\n");
    let config = sb.write("car.toml", &config);
    let Some(shown) = on_terminal(&sb, &["run", config.to_str().unwrap(), "--out", "out"]) else {
        return;
    };
    assert!(
        shown.contains("km/h (cycle") && shown.contains("missed periods"),
        "a status line with speed and missed periods:\n{shown}"
    );
    sb.assert_no_ipc_leftovers();
}
