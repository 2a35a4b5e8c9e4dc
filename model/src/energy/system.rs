//! The energy equipment as one plant component, and its power-flow controller.
//!
//! See the [module documentation](crate::energy) for the circuit, the controller's equations and
//! the order of one tick.

use crate::energy::MAX_UNITS;
use crate::energy::brake_resistor::{BrakeResistor, BrakeResistorParams};
use crate::energy::dc_link::{DcLink, DcLinkParams, LinkStats};
use crate::energy::genset::{Genset, GensetParams};
use crate::energy::is_step;
use crate::energy::ledger::EnergyLedger;
use crate::energy::storage::{Storage, StorageParams};
use crate::error::check;
use crate::{ModelError, Parameter};

/// How the DC circuit is dispatched.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DispatchMode {
    /// The power-flow controller ([module documentation](crate::energy)): holds the link
    /// voltage, shares power between the genset and the storage, limits the units.
    #[default]
    PowerFlow,
    /// No controller, for comparison: the genset is commanded the units' net demand (clamped to
    /// its range), the storage stays idle, the units are never limited; only the brake chopper
    /// acts (it is hardware). What a transmission without power-flow management does.
    OpenLoop,
}

/// The power-flow controller's tuning.
#[derive(Clone, Debug, PartialEq)]
pub struct PowerFlowParams {
    /// Controller or open-loop dispatch.
    pub mode: DispatchMode,
    /// Time constant with which the link's stored energy is steered back to its nominal value,
    /// s (> 0): `P_reg = (E_nom − E)·(1 − e^(−h/τ_v))/h`.
    pub voltage_time_constant_s: f64,
    /// Time constant with which the storage is recharged (or discharged) towards its target by
    /// biasing the genset's command, s (> 0): `P_soc = e·(q* − q)/τ_soc`.
    pub storage_recharge_time_constant_s: f64,
}

impl PowerFlowParams {
    /// The controller with `τ_v` = 20 ms (tens of times the plant tick, hundreds of times
    /// faster than a diesel responds, so the storage holds the link while the genset follows)
    /// and `τ_soc` = 30 s (the storage buffers a whole acceleration or braking before the genset
    /// tops it up or relieves it).
    pub fn default_tuning() -> PowerFlowParams {
        PowerFlowParams {
            mode: DispatchMode::PowerFlow,
            voltage_time_constant_s: 0.02,
            storage_recharge_time_constant_s: 30.0,
        }
    }
}

/// Everything that defines the energy equipment.
#[derive(Clone, Debug, PartialEq)]
pub struct EnergyParams {
    /// The diesel-generator set.
    pub genset: GensetParams,
    /// The DC link.
    pub dc_link: DcLinkParams,
    /// Optional battery or supercapacitor bank.
    pub storage: Option<StorageParams>,
    /// Optional brake resistor with its chopper.
    pub brake_resistor: Option<BrakeResistorParams>,
    /// The power-flow controller.
    pub power_flow: PowerFlowParams,
}

impl EnergyParams {
    /// Check every parameter; the error names it (`genset.max_power_w`, `dc_link.…`,
    /// `storage.…`, `brake_resistor.…`, `power_flow.…`), its value, unit and the reason.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.genset.validate("genset")?;
        self.dc_link.validate("dc_link")?;
        if let Some(s) = &self.storage {
            s.validate("storage")?;
        }
        if let Some(b) = &self.brake_resistor {
            b.validate(
                "brake_resistor",
                self.dc_link.nominal_voltage_v,
                self.dc_link.max_voltage_v,
            )?;
        }
        let c = &self.power_flow;
        check(
            &|| Parameter::top("power_flow.voltage_time_constant_s"),
            c.voltage_time_constant_s,
            "s",
            c.voltage_time_constant_s > 0.0 && c.voltage_time_constant_s <= 10.0,
            "must be in (0, 10]",
        )?;
        check(
            &|| Parameter::top("power_flow.storage_recharge_time_constant_s"),
            c.storage_recharge_time_constant_s,
            "s",
            c.storage_recharge_time_constant_s > 0.0,
            "must be > 0",
        )
    }
}

/// The limits the power-flow controller puts on the units for one tick.
///
/// Primary output: the two **scale factors** (0..1), one for every unit that motors and one for
/// every unit that regenerates. The plant turns them into each unit's symmetric torque limit
/// `T_lim,i = scale·|T_request,i|` ([`UnitLimits::torque_limit_nm`]), which reaches a stand
/// through its command and a virtual unit through its own. (For an envelope unit the electrical
/// power is proportional to the torque at a given speed, so the power scale is the torque scale
/// exactly; for an induction unit to within its efficiency's variation.) The same limits as
/// electrical power per unit are given too.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitLimits {
    /// Units the plan was made for (the demand slice's length, at most [`MAX_UNITS`]).
    pub unit_count: usize,
    /// Share of their demand the motoring units may draw (0..1; 1 = not limited).
    pub motoring_scale: f64,
    /// Share of their demand the regenerating units may return (0..1; 1 = not limited).
    pub generating_scale: f64,
    /// Electrical power each unit may draw, W (≥ 0): `motoring_scale·max(0, demand)` while
    /// motoring is limited, +∞ otherwise.
    pub motoring_power_w: [f64; MAX_UNITS],
    /// Electrical power each unit may return, W (≥ 0): `generating_scale·max(0, −demand)` while
    /// regeneration is limited, +∞ otherwise.
    pub generating_power_w: [f64; MAX_UNITS],
    /// Net electrical power the sources can supply to the units this tick, W (≥ 0): the
    /// genset's most, the storage's most, less what the link needs to return to nominal.
    pub supply_available_w: f64,
    /// Net electrical power the link can take back from the units this tick, W (≥ 0).
    pub absorb_available_w: f64,
}

impl UnitLimits {
    /// No limit for `unit_count` units.
    pub fn unlimited(unit_count: usize) -> UnitLimits {
        UnitLimits {
            unit_count: unit_count.min(MAX_UNITS),
            motoring_scale: 1.0,
            generating_scale: 1.0,
            motoring_power_w: [f64::INFINITY; MAX_UNITS],
            generating_power_w: [f64::INFINITY; MAX_UNITS],
            supply_available_w: f64::INFINITY,
            absorb_available_w: f64::INFINITY,
        }
    }

    /// Whether any unit is limited this tick.
    pub fn is_limiting(&self) -> bool {
        self.motoring_scale < 1.0 || self.generating_scale < 1.0
    }

    /// The scale for a unit with electrical demand `demand_w` (motoring if > 0, regenerating if
    /// < 0; a unit that asks nothing gets the smaller of the two).
    pub fn scale_for(&self, demand_w: f64) -> f64 {
        if demand_w > 0.0 {
            self.motoring_scale
        } else if demand_w < 0.0 {
            self.generating_scale
        } else {
            self.motoring_scale.min(self.generating_scale)
        }
    }

    /// The symmetric torque limit for a unit whose request is `torque_request_nm` at electrical
    /// demand `demand_w`, N·m: `Some(scale·|T_request|)` while its direction is limited, `None`
    /// otherwise.
    pub fn torque_limit_nm(&self, demand_w: f64, torque_request_nm: f64) -> Option<f64> {
        let scale = self.scale_for(demand_w);
        (scale < 1.0).then(|| scale * torque_request_nm.abs())
    }
}

/// What the energy equipment did over one tick. Powers are means over the tick; positive
/// storage power discharges into the link.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyStep {
    /// DC link voltage at the end of the tick, V.
    pub dc_link_voltage_v: f64,
    /// The genset's power command over the tick, W.
    pub genset_command_w: f64,
    /// Electrical power the genset delivered, W.
    pub genset_power_w: f64,
    /// Fuel power burnt, W.
    pub fuel_power_w: f64,
    /// Storage power at its terminals, W (positive = into the link; 0 without storage).
    pub storage_power_w: f64,
    /// Storage state of charge at the end of the tick (`q/q_rated`; `None` without storage).
    pub storage_soc: Option<f64>,
    /// Power the brake resistor dissipated, W.
    pub brake_resistor_power_w: f64,
    /// Net electrical power of all units, W (positive = drawn from the link).
    pub units_power_w: f64,
    /// Power the units drew from an empty link, W (0 unless it collapsed).
    pub unserved_power_w: f64,
}

/// The diesel-generator set, DC link, optional storage and brake resistor, with their
/// power-flow controller and energy ledger. Create with [`EnergySystem::new`]; each tick call
/// [`EnergySystem::plan`] before the units step and [`EnergySystem::step`] after.
#[derive(Clone, Debug)]
pub struct EnergySystem {
    params: EnergyParams,
    genset: Genset,
    link: DcLink,
    storage: Option<Storage>,
    resistor: Option<BrakeResistor>,
    /// ½·C·U_nom², J.
    nominal_energy_j: f64,
    /// ½·C·U_th², J (+∞ without a resistor).
    chopper_energy_j: f64,
    genset_command_w: f64,
    limits: UnitLimits,
    ledger: EnergyLedger,
    time_s: f64,
    last: EnergyStep,
}

impl EnergySystem {
    /// The equipment at rest: link at its nominal voltage, genset delivering nothing, storage at
    /// its initial charge. Fails if the parameters do not validate.
    pub fn new(params: EnergyParams) -> Result<EnergySystem, ModelError> {
        params.validate()?;
        let genset = Genset::new(params.genset.clone(), 0.0)?;
        let link = DcLink::new(params.dc_link.clone(), params.dc_link.nominal_voltage_v)?;
        let storage = params.storage.clone().map(Storage::new).transpose()?;
        let resistor = params.brake_resistor.clone().map(BrakeResistor::new);
        let chopper_energy_j = params.brake_resistor.as_ref().map_or(f64::INFINITY, |b| {
            params.dc_link.energy_at_j(b.threshold_voltage_v)
        });
        let last = EnergyStep {
            dc_link_voltage_v: link.voltage_v(),
            storage_soc: storage.as_ref().map(Storage::soc),
            ..Default::default()
        };
        Ok(EnergySystem {
            nominal_energy_j: params.dc_link.energy_at_j(params.dc_link.nominal_voltage_v),
            chopper_energy_j,
            genset,
            link,
            storage,
            resistor,
            genset_command_w: 0.0,
            limits: UnitLimits::unlimited(0),
            ledger: EnergyLedger::default(),
            time_s: 0.0,
            last,
            params,
        })
    }

    /// Plan the coming tick of `dt_s` from the units' electrical demand (`demand_w[i]`, W,
    /// positive = the unit would draw, negative = it would return; what each unit's request
    /// needs before any limit; non-finite counts as 0; units beyond [`MAX_UNITS`] are ignored):
    /// set the genset's command and return the units' limits for this tick. A `dt_s` that is not
    /// finite and positive changes nothing and returns the last limits.
    pub fn plan(&mut self, dt_s: f64, demand_w: &[f64]) -> UnitLimits {
        if !is_step(dt_s) {
            return self.limits;
        }
        let h = dt_s;
        let n = demand_w.len().min(MAX_UNITS);
        let (mut motoring_w, mut generating_w) = (0.0, 0.0);
        for &d in &demand_w[..n] {
            let d = finite_or_zero(d);
            motoring_w += d.max(0.0);
            generating_w += (-d).max(0.0);
        }
        let net_w = motoring_w - generating_w;
        let genset_max_w = self.params.genset.max_power_w;

        if self.params.power_flow.mode == DispatchMode::OpenLoop {
            self.genset_command_w = net_w.clamp(0.0, genset_max_w);
            self.limits = UnitLimits::unlimited(n);
            return self.limits;
        }

        // What the link needs to return to nominal, and what the storage asks to return to its
        // target.
        let regulation_w = self.regulation_power_w(h);
        let recharge_w = self.storage.as_ref().map_or(0.0, |s| {
            s.recharge_power_w(self.params.power_flow.storage_recharge_time_constant_s)
        });
        let (discharge_max_w, charge_max_w) = self.storage.as_ref().map_or((0.0, 0.0), |s| {
            (s.max_discharge_power_w(h), s.max_charge_power_w(h))
        });
        let chopper_max_w = self
            .params
            .brake_resistor
            .as_ref()
            .map_or(0.0, BrakeResistorParams::max_dissipation_w);

        // S = P̄_g(P_max) + P_s,dis − P_reg;  Q = P_s,ch + P_br − P̄_g(0) + P_reg.
        let supply_w =
            (self.genset.mean_power_w(h, genset_max_w) + discharge_max_w - regulation_w).max(0.0);
        let absorb_w = (charge_max_w + chopper_max_w - self.genset.mean_power_w(h, 0.0)
            + regulation_w)
            .max(0.0);

        // At most one direction can bind (S, Q ≥ 0): units feeding each other count first.
        let (motoring_scale, generating_scale) = if net_w > supply_w {
            (
                ((supply_w + generating_w) / motoring_w).clamp(0.0, 1.0),
                1.0,
            )
        } else if -net_w > absorb_w {
            (
                1.0,
                ((absorb_w + motoring_w) / generating_w).clamp(0.0, 1.0),
            )
        } else {
            (1.0, 1.0)
        };

        // Genset: the units' net demand, the link's regulation and the storage's recharge; all
        // it has while the units are short of power.
        self.genset_command_w = if motoring_scale < 1.0 {
            genset_max_w
        } else {
            (net_w + regulation_w + recharge_w).clamp(0.0, genset_max_w)
        };

        let mut limits = UnitLimits::unlimited(n);
        limits.motoring_scale = motoring_scale;
        limits.generating_scale = generating_scale;
        limits.supply_available_w = supply_w;
        limits.absorb_available_w = absorb_w;
        for (i, &d) in demand_w[..n].iter().enumerate() {
            let d = finite_or_zero(d);
            if motoring_scale < 1.0 {
                limits.motoring_power_w[i] = motoring_scale * d.max(0.0);
            }
            if generating_scale < 1.0 {
                limits.generating_power_w[i] = generating_scale * (-d).max(0.0);
            }
        }
        self.limits = limits;
        limits
    }

    /// Integrate the tick of `dt_s` with the units' actual electrical power (`unit_power_w[i]`,
    /// W, positive = drawn from the link; the tick's mean, e.g.
    /// `VirtualUnitOutput::electrical_power_w`; non-finite counts as 0; units beyond
    /// [`MAX_UNITS`] are ignored). The genset follows the planned command; the storage (a fast
    /// converter) and the chopper respond to the actual powers. A `dt_s` that is not finite and
    /// positive changes nothing and returns the last step.
    pub fn step(&mut self, dt_s: f64, unit_power_w: &[f64]) -> EnergyStep {
        if !is_step(dt_s) {
            return self.last;
        }
        let h = dt_s;
        let n = unit_power_w.len().min(MAX_UNITS);
        let mut units_w = 0.0;
        for (i, &p) in unit_power_w[..n].iter().enumerate() {
            let p = finite_or_zero(p);
            units_w += p;
            self.ledger.unit_delivered_j[i] += p.max(0.0) * h;
            self.ledger.unit_recuperated_j[i] += (-p).max(0.0) * h;
        }

        let regulation_w = self.regulation_power_w(h);
        let g = self.genset.step(h, self.genset_command_w);

        // Storage: what the genset does not cover of the units plus the link's regulation.
        let storage_target_w = match self.params.power_flow.mode {
            DispatchMode::PowerFlow => units_w + regulation_w - g.mean_power_w,
            DispatchMode::OpenLoop => 0.0,
        };
        let s = self
            .storage
            .as_mut()
            .map(|s| s.step(h, storage_target_w))
            .unwrap_or_default();

        // Chopper: whatever would take the link above its threshold.
        let net_before_chopper_w = g.mean_power_w + s.power_w - units_w;
        let brake_w = self.resistor.as_mut().map_or(0.0, |r| {
            r.step(
                h,
                self.link.energy_j() + net_before_chopper_w * h - self.chopper_energy_j,
            )
        });
        let unserved_w = self.link.step(h, net_before_chopper_w - brake_w);

        let l = &mut self.ledger;
        l.fuel_j += g.fuel_power_w * h;
        l.fuel_kg = self.genset.fuel_mass_kg();
        l.genset_output_j += g.mean_power_w * h;
        l.genset_loss_j += (g.fuel_power_w - g.mean_power_w) * h;
        l.storage_discharged_j += s.power_w.max(0.0) * h;
        l.storage_charged_j += (-s.power_w).max(0.0) * h;
        l.storage_loss_j += s.loss_w * h;
        l.brake_resistor_j += brake_w * h;
        l.unserved_j += unserved_w * h;
        l.link_stored_j = self.link.energy_j() - self.link.initial_energy_j();
        l.storage_stored_j = self
            .storage
            .as_ref()
            .map_or(0.0, |s| s.stored_energy_j() - s.initial_energy_j());

        self.time_s += h;
        self.last = EnergyStep {
            dc_link_voltage_v: self.link.voltage_v(),
            genset_command_w: g.command_w,
            genset_power_w: g.mean_power_w,
            fuel_power_w: g.fuel_power_w,
            storage_power_w: s.power_w,
            storage_soc: self.storage.as_ref().map(Storage::soc),
            brake_resistor_power_w: brake_w,
            units_power_w: units_w,
            unserved_power_w: unserved_w,
        };
        self.last
    }

    /// `P_reg = (E_nom − E)·(1 − e^(−h/τ_v))/h`, W: the net power into the link that returns its
    /// energy to nominal with time constant `τ_v` (exactly, if supplied).
    fn regulation_power_w(&self, h: f64) -> f64 {
        let tau_s = self.params.power_flow.voltage_time_constant_s;
        (self.nominal_energy_j - self.link.energy_j()) * -(-h / tau_s).exp_m1() / h
    }

    /// The energy books since construction.
    pub fn ledger(&self) -> &EnergyLedger {
        &self.ledger
    }

    /// The limits of the last plan.
    pub fn limits(&self) -> &UnitLimits {
        &self.limits
    }

    /// The last step's figures (or the initial state).
    pub fn last_step(&self) -> &EnergyStep {
        &self.last
    }

    /// The genset's command, W (set by the last plan).
    pub fn genset_command_w(&self) -> f64 {
        self.genset_command_w
    }

    /// DC link voltage now, V.
    pub fn dc_link_voltage_v(&self) -> f64 {
        self.link.voltage_v()
    }

    /// Voltage extremes and time outside the link's limits since construction.
    pub fn link_stats(&self) -> LinkStats {
        self.link.stats()
    }

    /// The genset.
    pub fn genset(&self) -> &Genset {
        &self.genset
    }

    /// The DC link.
    pub fn dc_link(&self) -> &DcLink {
        &self.link
    }

    /// The storage, if any.
    pub fn storage(&self) -> Option<&Storage> {
        self.storage.as_ref()
    }

    /// The brake resistor, if any.
    pub fn brake_resistor(&self) -> Option<&BrakeResistor> {
        self.resistor.as_ref()
    }

    /// Simulated time since construction, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The parameters.
    pub fn params(&self) -> &EnergyParams {
        &self.params
    }
}

fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}
