//! `hilrig bridge --host NAME`: relays a rig's unit services between hosts (`hilrig-bridge`).

use super::load;
use crate::args::BridgeArgs;
use anyhow::Result;
use hilrig_results::ResultFile;
use hilrig_runtime::exit;

/// Relays until the rig ends, writes the bridge's outcome; its exit code.
pub fn run(args: BridgeArgs) -> Result<i32> {
    let rig = match load(&args.config) {
        Ok(r) => r,
        Err(code) => return Ok(code),
    };
    let host = args.host;
    if let Err(e) = hilrig_bridge::role(&rig, &host) {
        eprintln!("hilrig: {e:#}");
        return Ok(exit::CONFIG);
    }
    let outcome = hilrig_bridge::run(
        &rig,
        &hilrig_bridge::BridgeOptions {
            host: host.clone(),
            start_timeout_s: args.start_timeout,
        },
    )?;
    if let Some(path) = args.result {
        outcome.write(&path)?;
    }
    eprintln!(
        "bridge[{}]: host '{host}': {} ({} messages down, {} up, {} refused)",
        rig.name, outcome.message, outcome.down, outcome.up, outcome.refused
    );
    Ok(outcome.exit_code)
}
