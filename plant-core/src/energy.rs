//! The DC circuit inside the tick: the energy equipment booked with the units' actual powers
//! and planned from their demand at the new commands.

use crate::tick::UnitSlot;
use hilrig_ipc_schema::{AxleCommand, MAX_AXLES, MAX_UNITS, PlantEnergy};
use hilrig_model::energy::EnergySystem;

/// The energy equipment and what it counted.
pub(crate) struct EnergyCircuit {
    pub(crate) system: EnergySystem,
    /// The plant's period Δ, s.
    pub(crate) period_s: f64,
    /// Ticks on which the controller limited any unit.
    pub(crate) limited_ticks: u64,
}

impl EnergyCircuit {
    /// One tick of the DC circuit: book the interval just stepped with the units' actual
    /// powers, then plan the next one from their demand at `commands` (no demand unless the
    /// rig runs: units produce torque only then) and write each unit's limit into its command.
    /// `units` gives each unit's axle and the power unit its demand is estimated with.
    pub(crate) fn step(
        &mut self,
        units: &[UnitSlot],
        tick: u64,
        time_s: f64,
        unit_power_w: &[f64; MAX_UNITS],
        running: bool,
        commands: &mut [AxleCommand; MAX_AXLES],
    ) -> PlantEnergy {
        let n = units.len();
        let period_s = self.period_s;
        let done = self.system.step(period_s, &unit_power_w[..n]);
        let mut demand_w = [0.0; MAX_UNITS];
        let mut request_nm = [0.0; MAX_UNITS];
        if running {
            for (
                ui,
                UnitSlot {
                    axle,
                    power_unit: pu,
                },
            ) in units.iter().enumerate()
            {
                let c = &commands[*axle];
                let speed_radps = c.shaft_speed_setpoint_radps;
                request_nm[ui] = pu.torque_request_nm(c.pedal, c.regen, speed_radps);
                demand_w[ui] = pu.electrical_power_w(request_nm[ui], speed_radps);
            }
        }
        let limits = self.system.plan(period_s, &demand_w[..n]);
        if limits.is_limiting() {
            self.limited_ticks += 1;
        }
        for (ui, UnitSlot { axle, .. }) in units.iter().enumerate() {
            if let Some(limit_nm) = limits.torque_limit_nm(demand_w[ui], request_nm[ui]) {
                commands[*axle].pu_torque_limit_nm = limit_nm;
            }
        }
        let books = self.system.ledger();
        let mut unit_w = [0.0; MAX_AXLES];
        unit_w[..n].copy_from_slice(&unit_power_w[..n]);
        PlantEnergy {
            tick,
            time_s,
            dc_link_voltage_v: done.dc_link_voltage_v,
            genset_command_w: done.genset_command_w,
            genset_power_w: done.genset_power_w,
            fuel_power_w: done.fuel_power_w,
            storage_power_w: done.storage_power_w,
            storage_soc: done.storage_soc.unwrap_or(f64::NAN),
            brake_resistor_power_w: done.brake_resistor_power_w,
            units_power_w: done.units_power_w,
            unit_power_w: unit_w,
            motoring_scale: limits.motoring_scale,
            generating_scale: limits.generating_scale,
            fuel_j: books.fuel_j,
            delivered_j: books.delivered_j(),
            recuperated_j: books.recuperated_j(),
            stored_j: books.stored_j(),
            dissipated_j: books.dissipated_j(),
            unserved_j: books.unserved_j,
        }
    }
}
