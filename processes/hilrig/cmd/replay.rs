//! `hilrig replay`: a recording re-run through the plant without dyno processes
//! (`hilrig-replay`), compared bit for bit.
//!
//! Exit codes: 0 identical, 1 a difference (the first one is printed), 2 bad input.

use crate::args::ReplayArgs;
use hilrig_runtime::exit;

/// Replays and prints the verdict; the exit code.
pub fn run(args: ReplayArgs) -> i32 {
    let recording = &args.recording;
    match hilrig_replay::replay(recording, args.config.as_deref()) {
        Ok(r) => match r.first_difference {
            None => {
                println!(
                    "hilrig: {}: replayed {} ticks: all {} values identical, bit for bit",
                    recording.display(),
                    r.ticks,
                    r.values_compared
                );
                exit::OK
            }
            Some(d) => {
                println!(
                    "hilrig: {}: first difference at tick {}: {} {}: recorded {:?}, replayed {:?} ({} values matched before it)",
                    recording.display(),
                    d.tick,
                    d.topic,
                    d.field,
                    d.recorded,
                    d.replayed,
                    r.values_compared - 1
                );
                exit::FAULT
            }
        },
        Err(e) => {
            eprintln!("hilrig: {e}");
            exit::CONFIG
        }
    }
}
