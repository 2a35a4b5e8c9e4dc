//! Answers bound to the run that shook hands: a same-uid process that writes an earlier run's
//! answer into a unit's answer blackboard during a new run is told apart by the session id —
//! counted as `rejected.foreign`, never integrated, never taken for the unit's own fault.
//!
//! The stale writer is this test itself: it maps the blackboard's payload file in `/dev/shm`
//! (same user, so the file's mode lets it) and writes as a second blackboard writer would:
//! into the cell not being read, then a step of the cell counter, so the plant reads whole
//! answers, never a torn mix. It writes right after each of the unit's own answers (the unit
//! writes again only a period later), displacing it until the plant's next read.

use crate::harness::*;
use hilrig_ipc_schema::recording::topic;
use hilrig_ipc_schema::{AxleFeedback, unit_status};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The torque the stale writer forges, N·m: within the unit's plausibility limit, so only the
/// session id can refuse it.
const FORGED_TORQUE_NM: f64 = 77.77;

/// An entry of a blackboard's payload segment, as iceoryx2 0.10 lays it out: the write-cell
/// counter, then two cells of the value; readers take cell `(counter − 1) mod 2`.
const CELLS_AT: usize = 16;
const FEEDBACK_LEN: usize = size_of::<AxleFeedback>();

fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid out pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// One answer blackboard entry of a live rig, mapped read-write.
struct MappedEntry {
    base: *mut u8,
    len: usize,
    at: usize,
}

// SAFETY: the mapping is process-wide; access is through atomics and whole-cell copies.
unsafe impl Send for MappedEntry {}

impl MappedEntry {
    /// The entry holding unit `unit_index`'s answers among this sandbox's blackboard payload
    /// files: the one whose published value looks like a fresh answer of that unit.
    fn find(sb: &Sandbox, unit_index: u32, timeout: Duration) -> MappedEntry {
        let start = Instant::now();
        while start.elapsed() < timeout {
            for path in sb.ipc_leftovers() {
                if !path.to_string_lossy().ends_with(".blackboard_data") {
                    continue;
                }
                if let Some(entry) = MappedEntry::map(&path, unit_index) {
                    return entry;
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!(
            "no answer blackboard of unit index {unit_index} under {}",
            sb.prefix
        );
    }

    fn map(path: &std::path::Path, unit_index: u32) -> Option<MappedEntry> {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .ok()?;
        let len = file.metadata().ok()?.len() as usize;
        if len < CELLS_AT + 2 * FEEDBACK_LEN {
            return None;
        }
        // SAFETY: a shared mapping of a file this user may write; unmapped on drop.
        let base = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                std::os::fd::AsRawFd::as_raw_fd(&file),
                0,
            )
        };
        if base == libc::MAP_FAILED {
            return None;
        }
        let mut entry = MappedEntry {
            base: base.cast(),
            len,
            at: 0,
        };
        let now = monotonic_ns();
        for at in (0..=len - CELLS_AT - 2 * FEEDBACK_LEN).step_by(8) {
            entry.at = at;
            let a = entry.published();
            let recent = a.answered_ns <= now && now - a.answered_ns < 5_000_000_000;
            if recent
                && a.unit_index == unit_index
                && a.status == unit_status::TRACKING
                && a.consumed_tick == 0
                && a.session_id != 0
            {
                return Some(entry);
            }
        }
        None
    }

    fn counter(&self) -> &AtomicU64 {
        // SAFETY: 8-aligned (page-aligned mapping, 8-step offsets), inside the mapping.
        unsafe { &*(self.base.add(self.at) as *const AtomicU64) }
    }

    fn cell(&self, counter: u64) -> *mut AxleFeedback {
        let offset = self.at + CELLS_AT + (counter % 2) as usize * FEEDBACK_LEN;
        // SAFETY: inside the mapping (checked in `map`).
        unsafe { self.base.add(offset).cast() }
    }

    /// The value readers take now.
    fn published(&self) -> AxleFeedback {
        let counter = self.counter().load(Ordering::Acquire);
        // SAFETY: a cell of the mapping; AxleFeedback is plain data.
        unsafe { self.cell(counter.wrapping_sub(1)).read_volatile() }
    }

    /// Writes `answer` as a blackboard writer does: into the cell readers do not take, then
    /// publishes it.
    fn write(&self, answer: &AxleFeedback) {
        let counter = self.counter().load(Ordering::Acquire);
        // SAFETY: the unpublished cell of the mapping.
        unsafe { self.cell(counter).write_volatile(*answer) };
        self.counter().fetch_add(1, Ordering::Release);
    }
}

impl Drop for MappedEntry {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `map`.
        unsafe { libc::munmap(self.base.cast(), self.len) };
    }
}

/// Runs the car in realtime in the background; returns the child.
fn start_run(sb: &Sandbox, config: &std::path::Path, out: &str) -> std::process::Child {
    sb.spawn(&["run", config.to_str().unwrap(), "--out", out])
}

/// What the stale writer did.
#[derive(Default, Debug)]
struct Attack {
    written: u64,
    own_seen: u64,
}

/// Until `stop`: after every `every`-th answer the unit writes, writes `captured` (an earlier
/// run's) over it with the forged torque, the unit's tick echo and a new time.
fn attack(entry: MappedEntry, captured: AxleFeedback, every: u64, stop: Arc<AtomicBool>) -> Attack {
    let mut done = Attack::default();
    let mut last_counter = entry.counter().load(Ordering::Acquire);
    while !stop.load(Ordering::Relaxed) {
        let counter = entry.counter().load(Ordering::Acquire);
        if counter == last_counter {
            std::thread::yield_now();
            continue;
        }
        last_counter = counter;
        let own = entry.published();
        if own.session_id == captured.session_id {
            continue;
        }
        done.own_seen += 1;
        if done.own_seen % every != 0 {
            continue;
        }
        let forged = AxleFeedback {
            tick_echo: own.tick_echo,
            shaft_torque_nm: FORGED_TORQUE_NM,
            answered_ns: monotonic_ns(),
            ..captured
        };
        entry.write(&forged);
        last_counter = entry.counter().load(Ordering::Acquire);
        done.written += 1;
    }
    done
}

/// One run of the car with the stale writer on unit 'front''s blackboard.
fn attacked_run(
    sb: &Sandbox,
    config: &std::path::Path,
    out: &str,
    captured: AxleFeedback,
    every: u64,
) -> (std::process::Output, Attack) {
    let child = start_run(sb, config, out);
    let entry = MappedEntry::find(sb, 0, Duration::from_secs(30));
    let stop = Arc::new(AtomicBool::new(false));
    let attacker = {
        let stop = stop.clone();
        std::thread::spawn(move || attack(entry, captured, every, stop))
    };
    let result = wait_output(child, Duration::from_secs(60), "hilrig run");
    stop.store(true, Ordering::Relaxed);
    (result, attacker.join().unwrap())
}

/// No recorded tick integrated the forged torque on axle 'front'.
fn assert_never_integrated(sb: &Sandbox, out: &str) {
    let messages = mcap_messages(&sb.dir.join(out).join("run.mcap"));
    let commands = topic_json(&messages, &topic::axle_command("front"));
    assert!(!commands.is_empty());
    let forged = commands
        .iter()
        .filter(|c| c["shaft_torque_used_nm"].as_f64() == Some(FORGED_TORQUE_NM))
        .count();
    assert_eq!(
        forged, 0,
        "the forged torque was integrated on {forged} ticks"
    );
    let feedback = topic_json(&messages, &topic::axle_feedback("front"));
    assert!(
        feedback
            .iter()
            .all(|f| f["shaft_torque_nm"].as_f64() != Some(FORGED_TORQUE_NM)),
        "a forged answer was consumed"
    );
}

fn front(summary: &serde_json::Value) -> &serde_json::Value {
    summary["units"]
        .as_array()
        .unwrap()
        .iter()
        .find(|u| u["id"] == "front")
        .unwrap()
}

#[test]
fn a_stale_writer_with_an_old_runs_answers_is_rejected_counted_and_never_integrated() {
    let sb = Sandbox::new("stale-writer");
    let gentle = sb.write(
        "car.toml",
        &car_config("realtime", "builtin:hilrig-default", 1.5),
    );
    // 1. An earlier run: the answer its unit 'front' wrote, captured from shared memory.
    let child = start_run(&sb, &gentle, "out-old");
    let captured = MappedEntry::find(&sb, 0, Duration::from_secs(30)).published();
    let old = wait_output(child, Duration::from_secs(60), "hilrig run");
    assert!(old.status.success(), "{}", describe(&old));
    assert_ne!(captured.session_id, 0);

    // 2. A new run; every fourth answer of the unit is displaced by the old run's, forged.
    let (result, done) = attacked_run(&sb, &gentle, "out-new", captured, 4);
    assert!(
        done.written > 50,
        "the stale writer wrote {done:?}: not an attack"
    );
    // The unit's own answers are still taken: the run completes, the unit is not at fault.
    assert!(result.status.success(), "{}", describe(&result));
    let summary = read_json(&sb.dir.join("out-new/summary.json"));
    let unit = front(&summary);
    let rejected = &unit["rejected"];
    let foreign = rejected["foreign"].as_u64().unwrap();
    println!(
        "stale writer, every 4th answer: {} written, {foreign} counted foreign by the plant, \
         outcome {}",
        done.written, summary["outcome"]
    );
    assert!(foreign > 0, "{summary:#}");
    assert!(
        foreign <= done.written,
        "{foreign} > {} written",
        done.written
    );
    assert_eq!(rejected["non_finite"], 0);
    assert_eq!(rejected["beyond_limit"], 0);
    assert_eq!(rejected["echo"], 0);
    assert_eq!(unit["lost"], false);
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    assert_never_integrated(&sb, "out-new");
    // Named: in the plant's log and as one recorded warning.
    let log = std::fs::read_to_string(sb.dir.join("out-new/plant.log")).unwrap();
    assert!(log.contains("unit 'front': a foreign answer"), "{log}");
    let messages = mcap_messages(&sb.dir.join("out-new/run.mcap"));
    let events = topic_json(&messages, topic::RIG_EVENTS);
    let warnings: Vec<_> = events
        .iter()
        .filter(|e| e["reason"].as_str().unwrap().contains("foreign answer"))
        .collect();
    assert_eq!(warnings.len(), 1, "{events:#?}");
    assert_eq!(warnings[0]["reaction"], 0, "a warning, not a reaction");

    // 3. Every answer displaced: the unit looks silent, and the staleness budget ends the run
    //    as for any silent unit, the fault naming the foreign answers.
    let strict = sb.write(
        "strict.toml",
        &car_config("realtime", "builtin:hilrig-default", 1.5).replace(
            &format!("stale_feedback_ticks = {TEST_STALE_TICKS}"),
            "stale_feedback_ticks = 20",
        ),
    );
    let (result, done) = attacked_run(&sb, &strict, "out-all", captured, 1);
    assert_eq!(result.status.code(), Some(1), "{}", describe(&result));
    let summary = read_json(&sb.dir.join("out-all/summary.json"));
    let reason = summary["first_fault"]["reason"].as_str().unwrap();
    println!(
        "stale writer, every answer: {} written, {} counted foreign; fault: {reason}",
        done.written,
        front(&summary)["rejected"]["foreign"]
    );
    assert!(
        reason.contains("unit 'front' did not answer") && reason.contains("foreign answers seen"),
        "{summary:#}"
    );
    assert_never_integrated(&sb, "out-all");
    sb.assert_no_ipc_leftovers();
}
