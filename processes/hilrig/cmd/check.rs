//! `hilrig check`: loads a rig config and prints what it describes — the rig, where each axle's
//! unit runs, and the energy equipment — starting nothing. It also reads the link's credential
//! files (every host's, or `--host`'s only), which loading alone does not.
//!
//! The text is for people; its words are also what the integration tests look for.

use super::{config_errors, load};
use crate::args::CheckArgs;
use hilrig_config::{Backend, Rig, Unit};
use hilrig_model::energy::{DispatchMode, EnergyParams, StorageParams};
use hilrig_runtime::exit;

/// Prints the rig when it is valid (its errors when not); the exit code.
pub fn run(args: CheckArgs) -> i32 {
    let rig = match load(&args.config) {
        Ok(r) => r,
        Err(code) => return code,
    };
    if let Some(host) = &args.host
        && rig.host(host).is_none()
    {
        eprintln!("hilrig: {}: no [[host]] named '{host}'", rig.source.label);
        return exit::CONFIG;
    }
    if let Err(errors) = hilrig_config::check_credential_files(&rig, args.host.as_deref()) {
        if args.host.is_none() {
            eprintln!(
                "hilrig: (each machine needs only its own host's key: `hilrig check CONFIG \
                 --host NAME` checks one host's files)"
            );
        }
        return config_errors(&errors);
    }
    println!(
        "{}: rig '{}' is valid: {} mode at {} Hz, {} kg, {} axle(s), {} unit(s), config hash {:016x}",
        rig.source.label,
        rig.name,
        rig.mode.name(),
        rig.rate_hz,
        rig.vehicle.mass_kg,
        rig.axles.len(),
        rig.units.len(),
        rig.source.hash
    );
    for axle in &rig.axles {
        let unit = axle.unit.map(|u| &rig.units[u]);
        println!(
            "  axle {:<8} unit {}",
            axle.id,
            unit.map_or("(undriven)".to_string(), |u| format!(
                "{:<8} ({})",
                u.id,
                place(&rig, u)
            ))
        );
    }
    if let Some(e) = &rig.energy {
        println!("  energy: {}", energy(e));
    }
    exit::OK
}

/// Where `unit` runs.
fn place(rig: &Rig, unit: &Unit) -> String {
    match (&unit.backend, &unit.host) {
        (Backend::Virtual(_), _) => "virtual: the plant runs it".to_string(),
        (Backend::Can(c), _) => format!("CAN, interface {}", c.interface_name()),
        (_, Some(host)) if rig.is_remote(unit) => format!("simulated stand on host {host}"),
        _ => "simulated stand".to_string(),
    }
}

/// The energy equipment in one line.
fn energy(e: &EnergyParams) -> String {
    let storage = match &e.storage {
        None => "no storage".to_string(),
        Some(StorageParams::Battery(_)) => "a battery".to_string(),
        Some(StorageParams::Supercap(c)) => {
            format!("a {:.2} F supercapacitor bank", c.capacitance_f)
        }
    };
    let resistor = e
        .brake_resistor
        .as_ref()
        .map_or("no brake resistor".to_string(), |b| {
            format!("brake resistor {:.0} kW", b.max_power_w / 1e3)
        });
    let dispatch = match e.power_flow.mode {
        DispatchMode::PowerFlow => "power-flow controller",
        DispatchMode::OpenLoop => "open loop (no controller)",
    };
    format!(
        "genset {:.0} kW, DC link {:.0} V ({:.0}–{:.0} V, {:.1} mF), {storage}, {resistor}, {dispatch}",
        e.genset.max_power_w / 1e3,
        e.dc_link.nominal_voltage_v,
        e.dc_link.min_voltage_v,
        e.dc_link.max_voltage_v,
        e.dc_link.capacitance_f * 1e3,
    )
}
