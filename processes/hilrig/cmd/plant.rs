//! `hilrig plant`: the plant process of a rig (`hilrig-plant`), with the flags that override
//! the config's `[timing]` and real-time requests.

use super::load;
use crate::args::PlantArgs;
use anyhow::Result;
use hilrig_results::ResultFile;

/// Runs the plant until the rig ends, writes its report; the exit code of its outcome.
pub fn run(args: PlantArgs) -> Result<i32> {
    let rig = match load(&args.config) {
        Ok(r) => r,
        Err(code) => return Ok(code),
    };
    if args.inject.is_some()
        && let Some(why) = rig.injection_refusal()
    {
        eprintln!("hilrig: --inject refused: {why}");
        return Ok(hilrig_runtime::exit::CONFIG);
    }
    let plan = match &args.plan {
        None => None,
        Some(path) => match super::test::read_plan(path, &rig) {
            Ok(plan) => Some(plan),
            Err(code) => return Ok(code),
        },
    };
    let options = hilrig_plant::PlantOptions {
        mode: args.mode,
        wait_logger: args.wait_logger,
        hello_timeout_s: args.hello_timeout,
        hold: args.hold,
        timing: hilrig_plant::TimingOptions {
            policy: args.overrun_policy.unwrap_or(rig.timing.overrun_policy),
            spin_ns: args.spin_us.unwrap_or(rig.timing.spin_us) * 1000,
        },
        realtime: args.realtime.request(&rig.timing.plant),
        inject: args.inject,
        plan,
    };
    let mut report = hilrig_plant::run(&rig, &options)?;
    report.finish();
    if let Some(path) = args.result {
        report.write(&path)?;
    }
    eprintln!(
        "plant[{}]: {} after {} ticks ({:.2} s simulated, {:.2} s wall): {}",
        rig.name,
        report.outcome,
        report.ticks,
        report.sim_time_s,
        report.wall_time_s,
        report.end_reason
    );
    Ok(report.outcome.exit_code())
}
