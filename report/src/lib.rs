//! A hilrig recording as data products: `hilrig export` (one CSV per topic) and `hilrig report`
//! (one self-contained HTML page with the run's metrics and SVG plots).
//!
//! Both start from [`recording::Recording`], which reads the logger's MCAP file linearly — a
//! truncated file (logger killed) still yields every complete chunk, a corrupt one is refused
//! unless salvaged ([`recording::FileEnd`]) — into typed per-topic tables; replay and
//! identification start there too. [`metrics`] computes
//! the figures `summary.json` also gives (speed error, shaft energy, missed periods, faults)
//! from the recording alone, and [`energy`] the DC circuit's balance of a rig with `[energy]`
//! equipment; [`svg`] draws decimated line plots; [`html`] lays out the page;
//! [`csv`] writes the tables.
//!
//! The `hilrig` command calls [`export_command`] and [`report_command`]: they print what they
//! did and return a [`Failure`] that says which exit code applies.

#![warn(missing_docs)]

pub mod csv;
pub mod energy;
pub mod html;
pub mod metrics;
pub mod recording;
pub mod steps;
pub mod svg;
#[doc(hidden)]
pub mod testing;

#[cfg(test)]
mod tests;

use recording::{ReadMode, Recording};
use std::path::{Path, PathBuf};

/// Why a command failed, and so its exit code.
#[derive(Debug)]
pub enum Failure {
    /// Bad usage: the input is missing or not a hilrig recording, or the output folder cannot be
    /// made (exit 2). The message names the file and the reason.
    Usage(String),
    /// Writing failed midway (exit 4).
    Internal(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Usage(m) | Failure::Internal(m) => f.write_str(m),
        }
    }
}

/// Reads the recording (a corrupt one only in `mode` salvage) and warns how it ended.
fn open(input: &Path, mode: ReadMode) -> Result<Recording, Failure> {
    let rec = Recording::open_with(input, mode).map_err(|e| Failure::Usage(e.to_string()))?;
    if let Some(summary) = rec.end_summary() {
        eprintln!("hilrig: warning: {summary}");
    }
    for note in &rec.notes {
        eprintln!("hilrig: note: '{}': {note}", input.display());
    }
    Ok(rec)
}

/// What the summary line adds for a recording that did not end properly.
fn end_word(rec: &Recording) -> &'static str {
    match rec.end {
        recording::FileEnd::Complete => "",
        recording::FileEnd::Truncated { .. } => " (truncated recording)",
        recording::FileEnd::Corrupt(_) => " (salvaged from a corrupt recording)",
    }
}

fn make_dir(dir: &Path, flag: &str) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| {
        Failure::Usage(format!(
            "cannot create the {flag} folder '{}': {e}",
            dir.display()
        ))
    })
}

/// `hilrig export FILE --csv DIR`: writes one CSV per topic into `dir`; prints each file. A
/// corrupt recording is refused unless `mode` is [`ReadMode::Salvage`].
pub fn export_command(
    input: &Path,
    dir: &Path,
    mode: ReadMode,
) -> Result<Vec<csv::Exported>, Failure> {
    let started = std::time::Instant::now();
    let rec = open(input, mode)?;
    make_dir(dir, "--csv")?;
    let files = csv::export(&rec, dir).map_err(|e| Failure::Internal(e.to_string()))?;
    for f in &files {
        println!(
            "  {:<32} {:>8} rows  {:>3} columns  ({})",
            f.path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            f.rows,
            f.columns,
            f.topic
        );
    }
    println!(
        "export: {} topics of '{}' → {} ({:.2} s){}",
        files.len(),
        input.display(),
        dir.display(),
        started.elapsed().as_secs_f64(),
        end_word(&rec)
    );
    Ok(files)
}

/// What [`report_command`] wrote.
#[derive(Clone, Debug)]
pub struct ReportOutput {
    /// `DIR/report.html`.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: usize,
    /// Ids of its plots, in page order.
    pub plots: Vec<String>,
}

/// `hilrig report FILE --out DIR`: writes `DIR/report.html`; prints its path and the metrics.
/// A corrupt recording is refused unless `mode` is [`ReadMode::Salvage`].
pub fn report_command(input: &Path, dir: &Path, mode: ReadMode) -> Result<ReportOutput, Failure> {
    let started = std::time::Instant::now();
    let rec = open(input, mode)?;
    make_dir(dir, "--out")?;
    let m = metrics::compute(&rec);
    let page = html::render(&rec, &m);
    let path = dir.join("report.html");
    std::fs::write(&path, &page)
        .map_err(|e| Failure::Internal(format!("cannot write '{}': {e}", path.display())))?;
    if let Some(e) = &m.speed_error {
        println!(
            "  speed error vs cycle: mean {:.4} km/h, rms {:.4} km/h, max {:.4} km/h",
            e.mean_abs_kmh, e.rms_kmh, e.max_abs_kmh
        );
    }
    for a in &m.axles {
        if let (Some(p), Some(n)) = (a.driving_kwh, a.braking_kwh) {
            println!(
                "  axle {}: shaft {p:.4} kWh driving, {n:.4} kWh braking",
                a.axle
            );
        }
    }
    if let Some(e) = &m.energy {
        let kwh = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.4}"));
        println!(
            "  DC circuit: fuel {} kWh ({} kg), delivered {} kWh, recuperated {} kWh, \
             balance residual {} % of delivered",
            kwh(e.fuel_kwh),
            e.fuel_kg.map_or("—".to_string(), |v| format!("{v:.4}")),
            kwh(e.delivered_kwh),
            kwh(e.recuperated_kwh),
            e.residual_percent_of_delivered
                .map_or("—".to_string(), |v| format!("{v:.3e}"))
        );
    }
    println!(
        "  missed periods {}, faults {}",
        m.timing
            .missed_periods
            .map_or("unknown".to_string(), |v| v.to_string()),
        m.faults.len()
    );
    let plots = html::plot_ids(&rec);
    println!(
        "report: {} ({:.0} KB, {} plots) from '{}' ({:.2} s){}",
        path.display(),
        page.len() as f64 / 1024.0,
        plots.len(),
        input.display(),
        started.elapsed().as_secs_f64(),
        end_word(&rec)
    );
    Ok(ReportOutput {
        path,
        bytes: page.len(),
        plots,
    })
}
