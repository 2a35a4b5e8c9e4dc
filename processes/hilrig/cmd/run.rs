//! `hilrig run`: a whole rig on this machine, through the launcher (`hilrig-launcher`).
//!
//! Everything the children would refuse only after they started (an `--inject` naming no unit
//! or given for a rig with a real stand, a live-view address that cannot be bound) is checked
//! here first, so a bad command line starts nothing and exits 2.

use super::load;
use crate::args::RunArgs;
use anyhow::Result;
use hilrig_config::quote::cut;
use hilrig_runtime::exit;

/// Runs the rig and prints its summary; the launcher's exit code.
pub fn run(args: RunArgs) -> Result<i32> {
    let spec = args
        .config
        .unwrap_or_else(|| hilrig_config::DEFAULT_RIG.to_string());
    let rig = match load(&spec) {
        Ok(r) => r,
        Err(code) => return Ok(code),
    };
    if !args.inject.is_empty()
        && let Some(why) = rig.injection_refusal()
    {
        eprintln!("hilrig: --inject refused: {why}");
        return Ok(exit::CONFIG);
    }
    if let Some((unit, _)) = args.inject.iter().find(|(u, _)| rig.unit(u).is_none()) {
        eprintln!(
            "hilrig: --inject names unit '{}', which the rig does not have",
            cut(unit)
        );
        return Ok(exit::CONFIG);
    }
    // A live view's address is checked before any process starts (the logger binds it).
    let live = args.live.options();
    if let Some(l) = &live
        && let Err(e) = hilrig_logger::check_live_addr(l.addr)
    {
        eprintln!("hilrig: {e}");
        return Ok(exit::CONFIG);
    }
    let options = hilrig_launcher::RunOptions {
        config: spec,
        out: args.out,
        mode: args.mode,
        log: !args.no_log,
        live: live.map(|l| hilrig_launcher::LiveView {
            addr: l.addr,
            rate_hz: l.rate_hz,
        }),
        exe: std::env::current_exe()?,
        inject: args.inject,
        plan: None,
    };
    eprintln!(
        "hilrig: running rig '{}' ({}, {}, {}) → {}",
        rig.name,
        counted(rig.axles.len(), "axle"),
        counted(rig.units.len(), "unit"),
        options.mode.unwrap_or(rig.mode).name(),
        options.out.display()
    );
    let (summary, code) = hilrig_launcher::run(&rig, &options)?;
    print!("{}", summary.human());
    println!("  summary: {}", options.out.join("summary.json").display());
    Ok(code)
}

/// `1 axle`, `2 axles`, `0 axles`.
fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}
