//! A recording that does not end properly gets the verdict that is true of it: a torn tail (a
//! killed logger, half a file) is read up to the cut and says so — for `replay` "truncated at
//! tick N; identical up to it", exit 0 —, damage before the end is refused with exit 2 naming
//! the file and the byte, and `--salvage` reads what is intact and says how much. Then a
//! property test feeds cuts, flips and noise to the readers behind the four commands.

use crate::harness::*;
use hilrig_report::recording::{FileEnd, OpenError, ReadMode, Recording};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Duration;

const T: Duration = Duration::from_secs(120);

/// The four commands on `file`, with `extra` flags: (command, output).
fn four(sb: &Sandbox, config: &Path, file: &Path, extra: &[&str]) -> Vec<(&'static str, Output)> {
    let f = file.to_str().unwrap();
    let out = |name: &str| {
        sb.dir
            .join(format!("{}-{name}", file.file_stem().unwrap().display()))
    };
    let (csv, report, id) = (out("csv"), out("report"), out("id"));
    let runs: [(&'static str, Vec<&str>); 4] = [
        ("replay", vec!["replay", f]),
        ("export", vec!["export", f, "--csv", csv.to_str().unwrap()]),
        (
            "report",
            vec!["report", f, "--out", report.to_str().unwrap()],
        ),
        (
            "identify",
            vec![
                "identify",
                config.to_str().unwrap(),
                "--record",
                f,
                "--out",
                id.to_str().unwrap(),
            ],
        ),
    ];
    runs.into_iter()
        .map(|(name, mut args)| {
            args.extend_from_slice(extra);
            (name, sb.run(&args, T))
        })
        .collect()
}

/// stderr (where the warnings go), then stdout.
fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    )
}

/// The number after `word` in `text`.
fn number_after(text: &str, word: &str) -> u64 {
    let rest = &text[text
        .find(word)
        .unwrap_or_else(|| panic!("no '{word}' in {text}"))
        + word.len()..];
    rest.chars()
        .take_while(char::is_ascii_digit)
        .collect::<String>()
        .parse()
        .unwrap_or_else(|_| panic!("no number after '{word}' in {text}"))
}

fn recorded(sb: &Sandbox, duration_s: f64) -> (PathBuf, PathBuf, Vec<u8>) {
    let summary = sb.run_ok(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", duration_s),
        T,
    );
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    let run = sb.dir.join("out/run.mcap");
    let bytes = std::fs::read(&run).unwrap();
    (sb.dir.join("car.toml"), run, bytes)
}

#[test]
fn a_torn_tail_is_truncated_and_mid_file_damage_is_refused_or_salvaged() {
    let sb = Sandbox::new("recording-ends");
    let (config, run, bytes) = recorded(&sb, 6.0);
    let ticks = 6000;

    // Half a file, as a killed logger or an interrupted copy leaves it.
    let half = sb.dir.join("half.mcap");
    std::fs::write(&half, &bytes[..bytes.len() / 2]).unwrap();
    for (name, out) in four(&sb, &config, &half, &[]) {
        let said = text(&out);
        assert_eq!(out.status.code(), Some(0), "{name}: {}", describe(&out));
        assert!(!said.contains("difference"), "{name}: {said}");
        if name == "replay" {
            let at = number_after(&said, "truncated at tick ");
            assert!(at > 100 && at < ticks, "{said}");
            assert!(said.contains("identical up to it"), "{said}");
            assert_eq!(
                number_after(&said, "replayed ticks 0 to "),
                at - 1,
                "{said}"
            );
        } else {
            let at = number_after(&said, "is truncated at byte ");
            assert!(at <= bytes.len() as u64 / 2, "{name}: {said}");
        }
    }

    // 200 bytes flipped in the middle of the file.
    let mut flipped_bytes = bytes.clone();
    let middle = bytes.len() / 2;
    for b in &mut flipped_bytes[middle..middle + 200] {
        *b ^= 0xa5;
    }
    let flipped = sb.dir.join("flipped.mcap");
    std::fs::write(&flipped, &flipped_bytes).unwrap();
    for (name, out) in four(&sb, &config, &flipped, &[]) {
        let said = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {}", describe(&out));
        let at = number_after(&said, "flipped.mcap' is corrupt at byte ");
        if said.contains("data section's CRC") {
            // The flip hit a record no CRC of its own covers (a message index between chunks):
            // the data section's CRC finds it, and names the section's end, after the damage.
            assert!(at as usize > middle, "{name}: {said}");
        } else {
            // The damaged record (a chunk holding a flipped byte, or one whose header was
            // flipped) starts at most one chunk (64 KiB) before the flips, or among them.
            assert!(
                (at as usize) < middle + 200 && at as usize + (80 << 10) > middle,
                "{name}: {said}"
            );
        }
        assert!(said.contains("--salvage"), "{name}: {said}");
    }
    assert!(!sb.dir.join("flipped-csv").exists() && !sb.dir.join("flipped-report").exists());

    // Salvaged: most of the file read, and what was skipped said.
    for (name, out) in four(&sb, &config, &flipped, &["--salvage"]) {
        let said = text(&out);
        assert_eq!(out.status.code(), Some(0), "{name}: {}", describe(&out));
        if name == "replay" {
            let up_to = number_after(&said, "salvaged: identical up to tick ");
            // Up to the end when the damage hit an index, not a message.
            assert!(up_to > 100 && up_to <= ticks, "{said}");
            assert!(said.contains("damaged region"), "{said}");
        } else {
            let messages = number_after(&said, "salvaged ");
            let whole = Recording::open(&run).unwrap().message_count() as u64;
            assert!(
                messages > whole * 9 / 10 && messages <= whole,
                "{name}: {said}"
            );
            assert!(said.contains("ticks missing"), "{name}: {said}");
        }
    }
    sb.assert_no_ipc_leftovers();
}

/// What the property test does to a real recording.
#[derive(Clone, Debug)]
enum Mutation {
    /// The first N bytes only.
    Cut(usize),
    /// Bytes XORed with a non-zero value at positions.
    Flip(Vec<(usize, u8)>),
    /// Random bytes (after the MCAP magic when `magic`).
    Noise { magic: bool, bytes: Vec<u8> },
}

fn mutations(len: usize) -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0..len).prop_map(Mutation::Cut),
        prop::collection::vec((0..len, 1u8..=255), 1..6).prop_map(Mutation::Flip),
        (any::<bool>(), prop::collection::vec(any::<u8>(), 0..2048))
            .prop_map(|(magic, bytes)| Mutation::Noise { magic, bytes }),
    ]
}

fn apply(m: &Mutation, whole: &[u8]) -> Vec<u8> {
    match m {
        Mutation::Cut(n) => whole[..*n].to_vec(),
        Mutation::Flip(flips) => {
            let mut b = whole.to_vec();
            for &(at, x) in flips {
                b[at] ^= x;
            }
            b
        }
        Mutation::Noise { magic, bytes } => {
            let mut b = if *magic {
                mcap::MAGIC.to_vec()
            } else {
                Vec::new()
            };
            b.extend_from_slice(bytes);
            b
        }
    }
}

#[test]
fn cut_flipped_and_random_recordings_never_panic_or_pass_as_whole() {
    let sb = Sandbox::new("recording-property");
    let (_, _, whole) = recorded(&sb, 1.0);
    let file = sb.dir.join("case.mcap");
    let out = sb.dir.join("case-out");
    let mut runner = TestRunner::new(Config {
        cases: 96,
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&mutations(whole.len()), |m| {
        let bytes = apply(&m, &whole);
        if bytes == whole {
            return Ok(());
        }
        std::fs::write(&file, &bytes).unwrap();
        let strict = Recording::from_bytes(&file, &bytes);
        let replayed = hilrig_replay::replay_with(&file, None, ReadMode::Strict);
        let exported = hilrig_report::export_command(&file, &out, ReadMode::Strict);
        let reported = hilrig_report::report_command(&file, &out, ReadMode::Strict);
        if let Ok(rec) = &strict {
            let _ = hilrig_identify::Record::from_recording(rec);
        }
        match &m {
            Mutation::Cut(_) => {
                // A cut is never corruption, and never a difference.
                if let Err(e @ OpenError::Corrupt { .. }) = &strict {
                    prop_assert!(false, "a cut read as corrupt: {e}");
                }
                if let Ok(rec) = &strict {
                    prop_assert!(
                        matches!(rec.end, FileEnd::Truncated { .. }),
                        "{:?}",
                        rec.end
                    );
                }
                if let Ok(r) = &replayed {
                    prop_assert!(r.first_difference.is_none(), "{r:?}");
                    prop_assert!(r.cut.is_some());
                }
            }
            Mutation::Flip(_) | Mutation::Noise { .. } => {
                prop_assert!(
                    strict.is_err(),
                    "damage read as {:?}",
                    strict.map(|r| r.end)
                );
                prop_assert!(replayed.is_err() && exported.is_err() && reported.is_err());
            }
        }
        // Salvage reads what it can, without panicking.
        if let Ok(rec) = Recording::from_bytes_with(&file, &bytes, ReadMode::Salvage) {
            let _ = hilrig_identify::Record::from_recording(&rec.into_intact_prefix());
        }
        let _ = hilrig_replay::replay_with(&file, None, ReadMode::Salvage);
        let _ = hilrig_report::export_command(&file, &out, ReadMode::Salvage);
        let _ = hilrig_report::report_command(&file, &out, ReadMode::Salvage);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    sb.assert_no_ipc_leftovers();
}
