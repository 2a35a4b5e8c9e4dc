//! The plant's report ([`PlantReport`], its `plant.json`), as a run starts it and as its energy
//! section is filled from the model's ledger. The report's type is the contract in
//! `hilrig-results`, shared with the launcher that reads it.

use hilrig_config::{Mode, Rig};
use hilrig_results::{ENERGY_BALANCE_TOLERANCE, EnergyReport, PlantReport, UnitElectrical};

/// The report of a run about to start: rig, mode and config hash known, outcome `completed`
/// until a fault or a signal says otherwise.
pub(crate) fn new_report(rig: &Rig, mode: Mode) -> PlantReport {
    PlantReport {
        rig: rig.name.clone(),
        mode: mode.name().to_string(),
        outcome: hilrig_results::Outcome::Completed,
        config_hash: format!("{:016x}", rig.source.hash),
        ..PlantReport::default()
    }
}

/// Where the energy of `system` went over the run, kWh; `limited_ticks` is the number of ticks
/// on which the power-flow controller limited the units' torque.
pub(crate) fn energy_report(
    rig: &Rig,
    system: &hilrig_model::energy::EnergySystem,
    limited_ticks: u64,
) -> EnergyReport {
    const J_PER_KWH: f64 = 3.6e6;
    let l = system.ledger();
    let link = system.link_stats();
    let p = system.params();
    let relative_residual = l.relative_residual();
    EnergyReport {
        dispatch: match p.power_flow.mode {
            hilrig_model::energy::DispatchMode::PowerFlow => "power_flow",
            hilrig_model::energy::DispatchMode::OpenLoop => "open_loop",
        }
        .to_string(),
        fuel_kwh: l.fuel_j / J_PER_KWH,
        fuel_kg: l.fuel_kg,
        genset_output_kwh: l.genset_output_j / J_PER_KWH,
        delivered_kwh: l.delivered_j() / J_PER_KWH,
        recuperated_kwh: l.recuperated_j() / J_PER_KWH,
        stored_kwh: l.stored_j() / J_PER_KWH,
        storage_stored_kwh: l.storage_stored_j / J_PER_KWH,
        dissipated_kwh: l.dissipated_j() / J_PER_KWH,
        brake_resistor_kwh: l.brake_resistor_j / J_PER_KWH,
        genset_loss_kwh: l.genset_loss_j / J_PER_KWH,
        storage_loss_kwh: l.storage_loss_j / J_PER_KWH,
        unserved_kwh: l.unserved_j / J_PER_KWH,
        residual_kwh: l.residual_j() / J_PER_KWH,
        relative_residual,
        tolerance: ENERGY_BALANCE_TOLERANCE,
        balance_closes: relative_residual.abs() <= ENERGY_BALANCE_TOLERANCE,
        dc_link_min_voltage_v: link.min_voltage_v,
        dc_link_max_voltage_v: link.max_voltage_v,
        dc_link_limits_v: [
            p.dc_link.min_voltage_v,
            p.dc_link.nominal_voltage_v,
            p.dc_link.max_voltage_v,
        ],
        time_outside_limits_s: link.time_below_min_s + link.time_above_max_s,
        limited_ticks,
        units: rig
            .units
            .iter()
            .enumerate()
            .map(|(ui, u)| UnitElectrical {
                id: u.id.clone(),
                delivered_kwh: l.unit_delivered_j[ui] / J_PER_KWH,
                recuperated_kwh: l.unit_recuperated_j[ui] / J_PER_KWH,
            })
            .collect(),
    }
}
