//! Skipped checks, where people look: a test that cannot do part of its check on this machine
//! (no Python `mcap`, no Chromium, no network namespaces, no vcan interface, …) says so through
//! [`skipped`], never with a bare `eprintln!`.
//!
//! Why not `eprintln!`: libtest captures the print macros of a passing test, so its `SKIPPED`
//! line only showed with `--nocapture` and the test looked like a plain pass. [`skipped`]
//! writes to the process's stderr directly (`std::io::Write` on `std::io::stderr()` is not
//! captured) and appends one line to [`SKIPPED_FILE`] in cargo's target tmp folder, which
//! `.ci/run` lists at the end of its output.
//!
//! Shared by the root package's integration tests and `hilrig-can`'s tests (`#[path]`), so
//! there is one way to skip.

use std::io::Write;

/// File in `CARGO_TARGET_TMPDIR` (`target/tmp`) that collects one line per skipped check.
pub const SKIPPED_FILE: &str = "hilrig-skipped.txt";

/// Reports that the calling test skipped a check, and why: `SKIPPED <test>: <why>` on stderr
/// past libtest's capture, and `<test>: <why>` appended to `target/tmp/hilrig-skipped.txt`.
/// The test is named by its thread (libtest names each test's thread after the test).
pub fn skipped(why: impl std::fmt::Display) {
    let thread = std::thread::current();
    let test = thread.name().unwrap_or("a test");
    let line = format!("{test}: {why}\n");
    let _ = std::io::stderr()
        .lock()
        .write_all(format!("SKIPPED {line}").as_bytes());
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(SKIPPED_FILE);
    // One write of one short line in append mode: lines from parallel tests do not interleave.
    let appended = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .and_then(|mut file| file.write_all(line.as_bytes()));
    if let Err(e) = appended {
        let _ = std::io::stderr()
            .lock()
            .write_all(format!("(could not note it in {}: {e})\n", path.display()).as_bytes());
    }
}
