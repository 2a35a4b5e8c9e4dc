//! The energy equipment that feeds the units: diesel-generator set, DC link, optional battery or
//! supercapacitor, brake resistor, and the power-flow controller of the DC circuit.
//!
//! # Why
//!
//! The thesis's subject is *combined energy equipment*: a diesel engine driving a generator that
//! feeds a DC link, inverters and traction induction motors on the axles, brake resistors for
//! electric braking, optionally a storage — and the organisation of the power flows between them,
//! one of its results being a control algorithm in the transmission's DC circuit that keeps the
//! energy balance between source and consumers stable. A rig rarely has that equipment (and the
//! units' stands are fed from the grid), so the plant runs it: each unit's electrical power —
//! a virtual unit's from its model, a physical one's from its measured torque and speed and an
//! efficiency — is drawn from or returned to this DC link, and the controller limits the units
//! when the source cannot supply them. Everything here is pure, allocation-free and deterministic
//! like the rest of the crate, so it steps inside the plant's hard-timed tick.
//!
//! # The circuit
//!
//! ```text
//! fuel ─▶ diesel ─▶ generator ──▶┐                 ┌──▶ unit 0: inverter + motor ─▶ axle
//!                                │    DC link      ├──▶ unit 1 …          (◀── regeneration)
//!       storage (DC/DC) ◀───────▶┤  C, U, ½·C·U²   │
//!       chopper + brake R ◀──────┘                 └──▶ unit n−1
//! ```
//!
//! `d(½·C·U²)/dt = P_g + P_s − Σ P_u,i − P_br`: genset [`genset`], storage [`storage`] (positive
//! when discharging into the link), units (positive when drawing), chopper [`brake_resistor`]
//! (≥ 0). Every power is held over the tick and every device books `P·h`, so the [`ledger`]
//! balances to round-off.
//!
//! # One plant tick
//!
//! 1. The units' **demand**: each unit's electrical power at its request, before any limit
//!    (`VirtualPowerUnit::electrical_demand_w` in `hilrig-stand`, or
//!    `PowerUnitParams::electrical_power_w` of a stand's request at its measured speed).
//! 2. [`EnergySystem::plan`]`(dt, &demand)`: the genset's command and the units' [`UnitLimits`]
//!    for this tick.
//! 3. The units step with their limit: a stand through its command, a virtual unit through
//!    `VirtualUnitCommand::torque_limit_nm` (`T_lim,i = scale·|T_request,i|`,
//!    [`UnitLimits::torque_limit_nm`]).
//! 4. [`EnergySystem::step`]`(dt, &power)` with the units' actual mean electrical power over the
//!    tick: the genset follows its command, the storage and the chopper (fast converters)
//!    respond to what the units really drew.
//!
//! # The power-flow controller ([`DispatchMode::PowerFlow`])
//!
//! With the tick `h`, the link energy `E = ½·C·U²`, `E_nom` at the nominal voltage, the units'
//! demand `D = M − G` (`M` = Σ motoring demands, `G` = Σ regenerating ones, both ≥ 0):
//!
//! - **hold the link voltage**: the net power the link needs to return to nominal within `τ_v`,
//!   `P_reg = (E_nom − E)·(1 − e^(−h/τ_v))/h` (with a storage that can supply it,
//!   `E − E_nom` decays exactly as `e^(−t/τ_v)`);
//! - **share between source and storage** (the thesis's hybrid transmission): the genset is
//!   commanded `P_g* = clamp(D + P_reg + P_soc, 0, P_g,max)` and, being a diesel, follows with
//!   its time constant; the storage supplies at once what the genset does not yet,
//!   `P_s = clamp(Σ P_u + P_reg − P̄_g, −P_ch,max, P_dis,max)`. The diesel carries the mean, the
//!   storage the transients; the bias `P_soc = e·(q* − q)/τ_soc` returns the storage to its
//!   target charge over `τ_soc`;
//! - **brake chopper**: autonomous, it burns what would take the link above its threshold;
//! - **limit the units** when the sources cannot supply them this tick:
//!   supply `S = P̄_g(P_g,max) + P_dis,max − P_reg`, absorption
//!   `Q = P_ch,max + P_br,max − P̄_g(0) + P_reg` (`P̄_g(x)`: the genset's mean over the tick if
//!   commanded `x`, i.e. what its lag allows). If `D > S` the motoring units get the scale
//!   `(S + G)/M` and the genset its full command; if `−D > Q` the regenerating units get
//!   `(Q + M)/G` (at most one binds, since `S, Q ≥ 0`). A diesel-electric transmission without
//!   storage can therefore raise its traction power only as fast as its engine takes up load,
//!   and that is what the limit enforces: the link stays at its nominal voltage up to the units'
//!   deviations from their plan (torque lags, a physical stand's one-tick feedback delay),
//!   which the regulation term then returns (measured: +2.7 % on a full-pedal start of the
//!   truck without storage, where the units' 10 ms torque lag trails the rising limit; 0.00 %
//!   with its supercapacitor, which takes up the difference).
//!
//! [`DispatchMode::OpenLoop`] is the same equipment without the controller (genset commanded
//! the demand, storage idle, no limits), for comparison: with a source too weak for the demand
//! the link collapses.
//!
//! # Sign conventions
//!
//! Units' electrical power: positive drawn from the link (motoring), negative returned
//! (regenerating). Sources: genset power ≥ 0 into the link; storage power positive when
//! discharging into the link. Chopper power ≥ 0, dissipated. All SI, the unit in every name.
//!
//! # What is left out
//!
//! The link voltage does not act back on the units (the induction model uses its configured
//! `U_dc`); fuel consumption is a constant BSFC (part-load fuel is underestimated); converters
//! are ideal (their losses can go into the storage's resistance and the units' efficiency);
//! the genset cannot absorb power; auxiliaries (fans, compressors, cooling) are not drawn.

pub mod brake_resistor;
pub mod dc_link;
pub mod genset;
pub mod ledger;
pub mod presets;
pub mod storage;
pub mod system;

pub use brake_resistor::{BrakeResistor, BrakeResistorParams};
pub use dc_link::{DcLink, DcLinkParams, LinkStats};
pub use genset::{DIESEL_LOWER_HEATING_VALUE_J_PER_KG, Genset, GensetParams, GensetStep};
pub use ledger::EnergyLedger;
pub use storage::{BatteryParams, Storage, StorageParams, StorageStep, SupercapParams};
pub use system::{
    DispatchMode, EnergyParams, EnergyStep, EnergySystem, PowerFlowParams, UnitLimits,
};

/// Largest number of units on one DC link: one per axle, [`crate::MAX_AXLES`]. Fixes the size of
/// every per-unit array, so that nothing here allocates.
pub const MAX_UNITS: usize = crate::MAX_AXLES;

/// Whether `x` is a usable positive quantity (a step length, an excess energy): finite and > 0.
pub(crate) fn is_step(x: f64) -> bool {
    x.is_finite() && x > 0.0
}
