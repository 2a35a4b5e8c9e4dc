//! `hilrig replay`: a recording re-run through the plant without dyno processes
//! (`hilrig-replay`), compared bit for bit.
//!
//! Exit codes: 0 identical (for a truncated recording, or one salvaged with `--salvage`: as far
//! as it is whole, which is said), 1 a difference (the first one is printed), 2 bad input (a
//! corrupt recording without `--salvage`).

use crate::args::ReplayArgs;
use hilrig_replay::{Cut, ReplayReport};
use hilrig_report::recording::FileEnd;
use hilrig_runtime::exit;

/// Replays and prints the verdict; the exit code.
pub fn run(args: ReplayArgs) -> i32 {
    let recording = &args.recording;
    let shown = recording.display();
    match hilrig_replay::replay_with(recording, args.config.as_deref(), args.salvage.mode()) {
        Ok(r) => match &r.first_difference {
            None => {
                match &r.cut {
                    None => println!(
                        "hilrig: {shown}: replayed {} ticks: all {} values identical, bit for bit",
                        r.ticks, r.values_compared
                    ),
                    Some(cut) => println!("hilrig: {shown}: {}", cut_verdict(cut, &r)),
                }
                exit::OK
            }
            Some(d) => {
                println!(
                    "hilrig: {shown}: first difference at tick {}: {} {}: recorded {:?}, replayed {:?} ({} values matched before it)",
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

/// The verdict on a recording compared up to its cut.
fn cut_verdict(cut: &Cut, r: &ReplayReport) -> String {
    let last = cut.last_whole_tick;
    let compared = format!(
        "replayed ticks 0 to {last} ({} ticks), all {} values identical, bit for bit",
        r.ticks, r.values_compared
    );
    match &cut.end {
        FileEnd::Corrupt(d) => format!(
            "corrupt from byte {} ({}); salvaged: identical up to tick {last}: {compared}; not \
             compared: {} plant states read after it; skipped {} damaged region(s) of {} bytes",
            d.at_byte, d.reason, cut.states_not_compared, cut.skipped.regions, cut.skipped.bytes
        ),
        FileEnd::Truncated { at_byte, reason } => format!(
            "truncated at tick {} (the file ends at byte {at_byte}: {reason}); identical up to \
             it: {compared}{}",
            last + 1,
            match cut.states_not_compared {
                0 => String::new(),
                n => format!(
                    "; {n} later plant states lack their commands or answers and were not \
                     compared"
                ),
            }
        ),
        FileEnd::Complete => compared,
    }
}
