//! `hilrig log --rig NAME`: attaches a logger to a running rig and records it to MCAP
//! (`hilrig-logger`), with what the recording's metadata says about where it was made.

use crate::args::LogArgs;
use anyhow::Result;
use hilrig_ipc_schema::recording::meta;
use hilrig_results::ResultFile;
use hilrig_runtime::exit;

/// Records until the rig ends, prints what was written and lost; the exit code.
pub fn run(args: LogArgs) -> Result<i32> {
    let rig = args.rig;
    let report = match hilrig_logger::run(&hilrig_logger::LoggerOptions {
        rig: rig.clone(),
        out: args.out.clone(),
        attach_timeout_s: args.attach_timeout,
        idle_timeout_s: 10.0,
        metadata: metadata(args.config.as_deref(), args.plan.as_deref()),
        buffer_samples: args.buffer_samples as usize,
        live: args.live.options(),
    }) {
        Ok(report) => report,
        Err(e) if e.is::<hilrig_logger::LiveBindError>() => {
            eprintln!("logger[{rig}]: {e}");
            return Ok(exit::CONFIG);
        }
        Err(e) => return Err(e),
    };
    let written: u64 = report.written.iter().map(|(_, n)| n).sum();
    let dropped: u64 = report.dropped.iter().map(|(_, n)| n).sum();
    eprintln!(
        "logger[{rig}]: {written} messages written to {} ({}); {dropped} samples lost",
        args.out.display(),
        report.end_reason
    );
    for (topic, n) in report.dropped.iter().filter(|(_, n)| *n > 0) {
        eprintln!("logger[{rig}]:   {topic}: {n} samples lost");
    }
    if let Some(path) = args.result {
        report.result_file().write(&path)?;
    }
    if let Some(l) = &report.live {
        eprintln!(
            "logger[{rig}]: live view {}: {} samples forwarded, {} sent to clients, {} dropped by the live view only (queue full)",
            l.url, l.forwarded, l.served, l.dropped
        );
    }
    Ok(match report.stopped_by_signal {
        Some(_) => exit::ABORTED,
        None => exit::OK,
    })
}

/// The recording's metadata: software, schema, host, start time and, when `config` loads, the
/// rig config's label and text (a config that does not load is said and left out); the test
/// plan's path and text when the rig runs one.
fn metadata(config: Option<&str>, plan: Option<&std::path::Path>) -> Vec<(String, String)> {
    let mut metadata = vec![
        (
            meta::SOFTWARE_VERSION.to_string(),
            format!("hilrig {}", env!("CARGO_PKG_VERSION")),
        ),
        (
            meta::SCHEMA_VERSION.to_string(),
            hilrig_ipc_schema::SCHEMA_VERSION.to_string(),
        ),
        (meta::HOST.to_string(), hostname()),
        (meta::START_TIME_UNIX_S.to_string(), unix_time_s()),
    ];
    if let Some(spec) = config {
        match hilrig_config::load(spec) {
            Ok(r) => {
                metadata.push((meta::CONFIG.to_string(), r.source.label.clone()));
                metadata.push((meta::CONFIG_TEXT.to_string(), r.source.text.clone()));
            }
            Err(e) => eprintln!(
                "logger: config '{}' not stored: {e}",
                hilrig_config::quote::cut(spec)
            ),
        }
    }
    if let Some(path) = plan {
        let label = path.display().to_string();
        match hilrig_plan::read(path) {
            Ok(text) => {
                metadata.push((meta::PLAN.to_string(), label));
                metadata.push((meta::PLAN_TEXT.to_string(), text));
            }
            Err(e) => eprintln!(
                "logger: test plan '{}' not stored: {e}",
                hilrig_config::quote::cut(&label)
            ),
        }
    }
    metadata
}

/// This machine's name (empty when the kernel does not say).
fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// Now, s since the Unix epoch, to the ms.
fn unix_time_s() -> String {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| format!("{:.3}", d.as_secs_f64()))
        .unwrap_or_default()
}
