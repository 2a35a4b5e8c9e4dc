//! Where the energy went: the run's books for the energy equipment, and their balance.
//!
//! Every term is booked from the same powers over the same step the devices were integrated
//! with, and the stored terms are read from the devices' *states* (`½·C·V²` of the link, the
//! storage's `W(q)`), not summed; so the balance
//!
//! `fuel + recuperated + unserved = delivered + stored + dissipated`
//!
//! closes to round-off when the integration is consistent, and any inconsistency — a power used
//! for one book and not for another, a state updated with another step — shows as a residual.

use crate::energy::MAX_UNITS;

/// The energy books since construction, J (and kg of fuel). All terms ≥ 0 except the stored
/// ones, which are changes and may be negative.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyLedger {
    /// Fuel energy burnt, at the lower heating value, J.
    pub fuel_j: f64,
    /// Fuel burnt, kg.
    pub fuel_kg: f64,
    /// Electrical energy the generator delivered to the DC link, J.
    pub genset_output_j: f64,
    /// Engine and generator losses, fuel − output, J.
    pub genset_loss_j: f64,
    /// Energy each unit drew from the DC link (its positive electrical power), J, by unit index.
    pub unit_delivered_j: [f64; MAX_UNITS],
    /// Energy each unit returned to the DC link (its negative electrical power), J.
    pub unit_recuperated_j: [f64; MAX_UNITS],
    /// Energy the storage delivered to the link at its terminals, J.
    pub storage_discharged_j: f64,
    /// Energy the storage took from the link at its terminals, J.
    pub storage_charged_j: f64,
    /// Resistive losses inside the storage, J.
    pub storage_loss_j: f64,
    /// Energy the brake resistor dissipated, J.
    pub brake_resistor_j: f64,
    /// Energy the units drew from an empty link (0 V), J: what no source supplied (on a real
    /// rig the inverters would have tripped). 0 unless the link collapsed.
    pub unserved_j: f64,
    /// Change of the DC link's stored energy `½·C·V²` since construction, J.
    pub link_stored_j: f64,
    /// Change of the storage's stored energy since construction, J (0 without storage).
    pub storage_stored_j: f64,
}

impl EnergyLedger {
    /// Energy delivered to all units, J.
    pub fn delivered_j(&self) -> f64 {
        self.unit_delivered_j.iter().sum()
    }

    /// Energy recuperated from all units, J.
    pub fn recuperated_j(&self) -> f64 {
        self.unit_recuperated_j.iter().sum()
    }

    /// Energy stored: Δ(link) + Δ(storage), J.
    pub fn stored_j(&self) -> f64 {
        self.link_stored_j + self.storage_stored_j
    }

    /// Energy dissipated: brake resistor + genset losses + storage losses, J.
    pub fn dissipated_j(&self) -> f64 {
        self.brake_resistor_j + self.genset_loss_j + self.storage_loss_j
    }

    /// Balance residual, J: `fuel + recuperated + unserved − (delivered + stored + dissipated)`.
    /// 0 (to round-off) when the books are consistent.
    pub fn residual_j(&self) -> f64 {
        (self.fuel_j + self.recuperated_j() + self.unserved_j)
            - (self.delivered_j() + self.stored_j() + self.dissipated_j())
    }

    /// The residual relative to the energy delivered to the units (the measure: the
    /// balance must close within 0.5 % of it); before anything was delivered, relative to the
    /// largest input (fuel or recuperated), or 1 J.
    pub fn relative_residual(&self) -> f64 {
        let delivered_j = self.delivered_j();
        let scale_j = if delivered_j > 0.0 {
            delivered_j
        } else {
            self.fuel_j.max(self.recuperated_j()).max(1.0)
        };
        self.residual_j() / scale_j
    }
}
