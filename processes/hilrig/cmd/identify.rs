//! `hilrig identify`: drives `hilrig-identify` over a record — reads it (a hilrig recording or a
//! CSV), runs the virtual duplicate, writes identified.csv and identify.json, and prints how
//! well it tracked.
//!
//! A truncated recording is identified up to its cut, and says so; a corrupt one is refused
//! (exit 2) unless `--salvage`, which identifies from the part before the first damage.
//!
//! Exit codes: 0 done, 1 the duplicate could not follow the record, 2 bad input, 4 cannot write
//! the output.

use super::beside;
use crate::args::IdentifyArgs;
use hilrig_identify::{Identification, IdentifyError, IdentifyOptions, Record};
use hilrig_report::recording::{FileEnd, Recording};
use hilrig_runtime::exit;
use std::path::PathBuf;

/// Identifies and prints the tracking and (when the record had them) torque errors; the exit
/// code.
pub fn run(args: IdentifyArgs) -> i32 {
    match identify(args) {
        Ok((id, csv)) => {
            print_summary(&id, &csv);
            exit::OK
        }
        Err(e) => {
            eprintln!("hilrig: {e}");
            match e {
                IdentifyError::Diverged { .. } => exit::FAULT,
                IdentifyError::Write { .. } => exit::INTERNAL,
                _ => exit::CONFIG,
            }
        }
    }
}

/// Reads the record, runs the duplicate and writes both outputs; the identification and the
/// CSV's path.
fn identify(args: IdentifyArgs) -> Result<(Identification, PathBuf), IdentifyError> {
    let rig = hilrig_identify::load_rig(&args.config)?;
    let path = &args.record;
    let record = if path.extension().is_some_and(|e| e == "mcap") {
        let rec = Recording::open_with(path, args.salvage.mode())?;
        if let Some(summary) = rec.end_summary() {
            eprintln!("hilrig: warning: {summary}");
        }
        if let FileEnd::Corrupt(d) = &rec.end {
            eprintln!(
                "hilrig: identifying from the part before byte {} (a record without gaps)",
                d.at_byte
            );
        }
        Record::from_recording_with(&rec.into_intact_prefix(), args.shaft_speeds)?
    } else {
        Record::from_csv_file(path)?
    };
    let options = IdentifyOptions {
        tracking: args.tracking,
        torque_split: args.split,
        ..IdentifyOptions::default()
    };
    let id = hilrig_identify::identify(&rig, &record, &options)?;
    let dir = args.out.unwrap_or_else(|| beside(path, ""));
    let csv = id.write_csv(&dir)?;
    let json = dir.join("identify.json");
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&id.summary_json()).unwrap_or_default() + "\n",
    )
    .map_err(|e| IdentifyError::Write {
        path: json.clone(),
        error: e,
    })?;
    Ok((id, csv))
}

/// How well the duplicate tracked, per axle what it found, and what was written.
fn print_summary(id: &Identification, csv: &std::path::Path) {
    let s = id.summary();
    println!(
        "hilrig: identified {} ({} tracking, {:.1} s): speed tracked to {:.3} % rms",
        s.origin, s.tracking, s.duration_s, s.speed_tracking.rms_error_pct
    );
    if s.brakes == hilrig_identify::BRAKES_UNKNOWN {
        println!(
            "  warning: the record has no brake pedal: the identified torque includes the \
             friction braking (give a `brake` column, 0..1)"
        );
    } else {
        println!(
            "  brakes: {} (the duplicate braked as the record did)",
            s.brakes
        );
    }
    for a in &s.axles {
        let error = a
            .torque_error
            .as_ref()
            .and_then(|e| e.rms_error_pct_of_peak)
            .map_or(String::new(), |pct| {
                format!("; vs the recorded torque: {pct:.2} % of peak rms")
            });
        println!(
            "  axle {:<8} max |shaft torque| {:.1} N·m, shaft energy {:.1} kJ{error}",
            a.id,
            a.max_abs_shaft_torque_nm,
            a.shaft_energy_j / 1e3
        );
    }
    println!("  wrote {} and identify.json", csv.display());
}
