//! `hilrig bridge --host NAME`: relays a rig's unit services between hosts (`hilrig-bridge`).

use super::{config_errors, load};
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
    if let Err(errors) = hilrig_config::check_credential_files(&rig, Some(&host)) {
        return Ok(config_errors(&errors));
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
        "bridge[{}]: host '{host}': {} ({} messages down, {} up, {} refused; {} connections \
         refused at the transport)",
        rig.name, outcome.message, outcome.down, outcome.up, outcome.refused, outcome.refused_peers
    );
    Ok(outcome.exit_code)
}
