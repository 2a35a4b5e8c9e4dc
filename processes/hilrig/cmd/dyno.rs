//! `hilrig dyno --unit ID`: the dyno process of one unit (`hilrig-dyno`), one per stand.
//!
//! A dyno started by hand or from a script runs on when its parent ends (a stand's process
//! outlives the shell that started it); only `hilrig run` ties its children to itself (SIGTERM
//! when it dies, set as it starts them).

use super::load;
use crate::args::DynoArgs;
use anyhow::Result;
use hilrig_config::quote::cut;
use hilrig_results::ResultFile;
use hilrig_runtime::exit;

/// Runs the unit's dyno until the rig ends, writes its report; the dyno's exit code.
pub fn run(args: DynoArgs) -> Result<i32> {
    let rig = match load(&args.config) {
        Ok(r) => r,
        Err(code) => return Ok(code),
    };
    if args.inject.is_some()
        && let Some(why) = rig.injection_refusal()
    {
        eprintln!("hilrig: --inject refused: {why}");
        return Ok(exit::CONFIG);
    }
    let unit = args.unit;
    let Some((_, unit_config)) = rig.unit(&unit) else {
        let ids: Vec<&str> = rig.units.iter().map(|u| u.id.as_str()).collect();
        eprintln!(
            "hilrig: {}: no unit '{}' (units: {})",
            rig.source.label,
            cut(&unit),
            if ids.is_empty() {
                "none".to_string()
            } else {
                ids.join(", ")
            }
        );
        return Ok(exit::CONFIG);
    };
    let outcome = hilrig_dyno::run(
        &rig,
        &hilrig_dyno::DynoOptions {
            unit: unit.clone(),
            start_timeout_s: args.start_timeout,
            wake: args.wake.unwrap_or(unit_config.wake),
            realtime: args.realtime.request(&unit_config.realtime),
            inject: args.inject,
        },
    )?;
    if let Some(path) = args.result {
        outcome.write(&path)?;
    }
    eprintln!("dyno[{}]: unit '{unit}': {}", rig.name, outcome.message);
    Ok(outcome.exit_code)
}
