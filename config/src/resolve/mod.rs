//! Validation of a [`RawRig`] and its resolution into a [`Rig`]: one resolver per section, each
//! a file here, all reporting into one [`Check`] so the user sees every problem at once.
//!
//! The sections are resolved in the order they depend on each other, which is also the order
//! their problems are listed in: `[rig]` (the tick, which the units' defaults need), `[vehicle]`,
//! `[[unit]]` (whose rotor inertias the axles carry), `[[axle]]`, `[[bogie]]`, the vehicle as a
//! whole, `[driver]`, `[road]` (which refuses a cycle with its own grade), `[run]` (whose
//! defaults follow the cycle), `[timing]`, `[safety]` and `[[limit]]` (whose channels name axles
//! and units), the hosts and `[energy]`. Which axle each unit drives is read off the file before
//! any of them is resolved, so a unit is built complete or not at all.

mod axles;
mod can;
mod check;
mod driver;
mod energy;
mod files;
mod hosts;
mod plausible;
mod rig;
mod road;
mod run;
mod safety;
mod stand;
mod timing;
mod units;
mod vehicle;

pub(crate) use check::Check;
pub use hosts::{HostAddresses, check_credential_files, listen_addresses};

use crate::defaults;
use crate::error::ConfigErrors;
use crate::raw::RawRig;
use crate::rig::{Rig, Source};
use std::path::Path;

/// The rig `raw` describes; `text` is the file's text, `file` its label in errors, `dir` the
/// folder its relative paths resolve from.
pub(crate) fn resolve(
    raw: RawRig,
    text: &str,
    file: &str,
    dir: Option<&Path>,
) -> Result<Rig, ConfigErrors> {
    let mut c = Check::new(file);
    let section = rig::resolve_rig(&mut c, &raw.rig);
    let body = vehicle::resolve_body(&mut c, &raw.vehicle);

    let axle_of_unit = axles::axle_of_each_unit(&raw.axle, &raw.unit);
    let context = units::UnitContext {
        lock_memory: raw.timing.lock_memory.unwrap_or(defaults::LOCK_MEMORY),
        mode: section.mode,
        period_s: section.period_s(),
        dir,
        stale_feedback_ticks: section.stale_feedback_ticks,
    };
    let units = units::resolve_units(&mut c, &raw.unit, &axle_of_unit, &context);
    let (axles, axle_params) = axles::resolve_axles(&mut c, &raw.axle, &raw.unit, &units);
    units::report_idle_units(&mut c, &raw.unit, &axle_of_unit);
    let bogies = axles::resolve_bogies(&mut c, &raw.bogie, &raw.axle);
    let vehicle = vehicle::vehicle(&mut c, &body, axle_params, bogies);

    let driver_keys = driver::resolve_driver(&mut c, &raw.driver, dir);
    let forces = driver::wheel_forces(&mut c, &axles, &units, &vehicle);
    let route = road::resolve_route(&mut c, &raw.road, &driver_keys.cycle, dir);
    let driver = driver::driver(&c, driver_keys, forces, &vehicle);
    let run = run::resolve_run(
        &mut c,
        &raw.run,
        &driver.cycle,
        driver.pedal_profile.as_ref(),
    );
    let timing = timing::resolve_timing(&mut c, &raw.timing);

    let safety = safety::resolve_safety(&mut c, &raw.safety);
    let axle_ids: Vec<&str> = raw.axle.iter().map(|a| a.id.as_str()).collect();
    let unit_ids: Vec<&str> = raw.unit.iter().map(|u| u.id.as_str()).collect();
    let limits = safety::resolve_limits(&mut c, &raw.limit, &axle_ids, &unit_ids);

    let hosts = hosts::resolve_hosts(&mut c, &raw.host, dir);
    // A virtual unit has no process to place (its `host` is refused with the unit).
    let unit_hosts: Vec<Option<&str>> = raw
        .unit
        .iter()
        .map(|u| u.host.as_deref().filter(|_| u.backend != "virtual"))
        .collect();
    let plant_host =
        hosts::resolve_plant_host(&mut c, raw.rig.plant_host.as_deref(), &hosts, &unit_hosts);
    let remote = unit_hosts
        .iter()
        .any(|h| h.is_some() && *h != plant_host.as_deref());
    let insecure_link = hosts::resolve_insecure_link(&mut c, raw.rig.insecure_link, &hosts, remote);
    let energy = energy::resolve_energy(&mut c, raw.energy.as_ref());

    c.finish(|| Rig {
        name: section.name,
        mode: section.mode,
        rate_hz: section.rate_hz,
        stale_feedback_ticks: section.stale_feedback_ticks,
        lockstep_timeout_s: section.lockstep_timeout_s,
        vehicle,
        route,
        axles,
        units: units.into_iter().flatten().collect(),
        driver,
        run,
        timing,
        safety,
        limits,
        hosts,
        plant_host,
        insecure_link,
        energy,
        source: Source {
            label: file.to_string(),
            text: text.to_string(),
            hash: crate::config_hash(text),
        },
    })
}
