//! `hilrig report`: a self-contained HTML page of a recording (`hilrig-report`).

use super::beside;
use super::export::data_product;
use crate::args::ReportArgs;

/// Writes report.html (default: the recording's folder); the exit code.
pub fn run(args: ReportArgs) -> i32 {
    let dir = args.out.unwrap_or_else(|| beside(&args.recording, ""));
    data_product(hilrig_report::report_command(
        &args.recording,
        &dir,
        args.salvage.mode(),
    ))
}
