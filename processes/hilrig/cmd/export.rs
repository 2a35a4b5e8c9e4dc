//! `hilrig export`: a recording as CSV files, one per topic (`hilrig-report`).

use super::beside;
use crate::args::ExportArgs;
use hilrig_runtime::exit;

/// Writes the CSV files (default: `csv/` beside the recording); the exit code.
pub fn run(args: ExportArgs) -> i32 {
    let dir = args.csv.unwrap_or_else(|| beside(&args.recording, "csv"));
    data_product(hilrig_report::export_command(
        &args.recording,
        &dir,
        args.salvage.mode(),
    ))
}

/// Exit code of `hilrig export` / `hilrig report`, printing the failure if any.
pub(super) fn data_product<T>(result: Result<T, hilrig_report::Failure>) -> i32 {
    match result {
        Ok(_) => exit::OK,
        Err(e) => {
            eprintln!("hilrig: {e}");
            match e {
                hilrig_report::Failure::Usage(_) => exit::CONFIG,
                hilrig_report::Failure::Internal(_) => exit::INTERNAL,
            }
        }
    }
}
