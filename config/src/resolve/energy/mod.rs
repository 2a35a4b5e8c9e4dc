//! `[energy]`: the energy equipment the units draw from — diesel-generator set, DC link,
//! optional battery or supercapacitor, optional brake resistor, and the power-flow controller
//! (the model is [`hilrig_model::energy`]; its module documentation has the circuit and the
//! controller's equations).
//!
//! Why a section of its own: a rig rarely has that equipment (the stands are fed from the
//! grid), so the plant runs it, and every unit — a virtual one from its model, a physical one
//! from its measured torque and speed — draws from and returns to its DC link. Without an
//! `[energy]` section the units have an ideal supply and are never limited ([`Rig::energy`] is
//! `None`).
//!
//! How it is written:
//!
//! ```toml
//! [energy]
//! preset = "truck_6x6"          # optional: start from a preset …
//! dispatch = "power_flow"       # or "open_loop" (no controller, for comparison)
//!
//! [energy.genset]               # … and override any of its values, key by key
//! max_power_kw = 300
//!
//! [energy.storage]
//! kind = "supercap"             # "battery", "supercap", or "none" (removes the preset's)
//! capacitance_f = 15.75
//! # …
//! ```
//!
//! - With a `preset` every key given replaces the preset's value; a missing table or key keeps
//!   it. Without one, `[energy.genset]` and `[energy.dc_link]` are required with every key, and
//!   a storage or brake resistor exists only when its table is given (with every key of its
//!   kind; `initial_soc` / `initial_voltage_v` default to the target).
//! - Keys name their unit, the one an engineer reads off a datasheet: kW for powers, mF for the
//!   link's capacitance, F for a supercapacitor bank's, A·h for a battery's capacity. They are
//!   converted to the model's SI here.
//! - Validation is the model's own ([`EnergyParams::validate`]), so the config accepts exactly
//!   what the plant can run. Its error names the model's field (`dc_link.capacitance_f`, in F);
//!   it is reported at the TOML key (`energy.dc_link.capacitance_mf`) with the value in the
//!   key's unit. When the model blames a value the file did not give (a preset's) because of one
//!   it did give (`min_voltage_v` raised above the preset's nominal voltage), the error is
//!   reported at the key that was given. The model stops at its first problem, so of a section
//!   with several bad values one is reported per pass (every missing or misplaced key is).
//!
//! [`Rig::energy`]: crate::Rig::energy

mod fields;
mod storage;

use crate::builtin::ENERGY_PRESETS;
use crate::raw::{RawDcLink, RawEnergy, RawGenset, RawPowerFlow};
use crate::resolve::check::Check;
use fields::{Fields, KW, KeyUnit, MF, MISSING_TABLE_KEY, RATIO, SECONDS, VOLT, did_you_mean};
use hilrig_model::energy::{
    DcLinkParams, DispatchMode, EnergyParams, GensetParams, PowerFlowParams,
};
use storage::{resolve_brake_resistor, resolve_storage};

/// The words `[energy] dispatch` takes.
const DISPATCH_WORDS: &[&str] = &["power_flow", "open_loop"];

/// The energy equipment `raw` describes (`None` without an `[energy]` section, or when it has
/// errors, which are in `c`).
pub(crate) fn resolve_energy(c: &mut Check, raw: Option<&RawEnergy>) -> Option<EnergyParams> {
    let raw = raw?;
    let preset = match raw.preset.as_deref() {
        None => None,
        Some(name) => match ENERGY_PRESETS.iter().find(|(n, _)| *n == name) {
            Some((n, make)) => Some((*n, make())),
            None => {
                let names: Vec<&str> = ENERGY_PRESETS.iter().map(|(n, _)| *n).collect();
                c.fail(
                    "energy.preset",
                    format!(
                        "no energy preset '{name}'{} (presets: {})",
                        did_you_mean(name, &names),
                        names.join(", ")
                    ),
                );
                // The rest of the section adjusts a preset: without it, it cannot be checked.
                return None;
            }
        },
    };
    resolve_sections(c, raw, preset.as_ref().map(|(n, p)| (*n, p)))
}

/// Everything below `preset`: the sub-tables over the preset's values (or on their own), then
/// the model's validation. `None` when anything was wrong.
fn resolve_sections(
    c: &mut Check,
    raw: &RawEnergy,
    preset: Option<(&'static str, &EnergyParams)>,
) -> Option<EnergyParams> {
    let errors_before = c.errors.len();
    let base = preset.map(|(_, p)| p);
    let mut f = Fields::new(c, preset.map(|(n, _)| n));
    let mode = dispatch(&mut f, raw.dispatch.as_deref(), base);
    let genset = genset(&mut f, raw.genset.as_ref(), base.map(|b| &b.genset));
    let dc_link = dc_link(&mut f, raw.dc_link.as_ref(), base.map(|b| &b.dc_link));
    let storage = resolve_storage(
        &mut f,
        raw.storage.as_ref(),
        base.and_then(|b| b.storage.as_ref()),
    );
    let brake_resistor = resolve_brake_resistor(
        &mut f,
        raw.brake_resistor.as_ref(),
        base.and_then(|b| b.brake_resistor.as_ref()),
    );
    let power_flow = power_flow(&mut f, mode, raw.power_flow.as_ref(), base);
    if f.c.errors.len() > errors_before {
        return None;
    }
    let params = EnergyParams {
        genset,
        dc_link,
        storage: storage?,
        brake_resistor: brake_resistor?,
        power_flow,
    };
    match params.validate() {
        Ok(()) => Some(params),
        Err(e) => {
            f.report(&e);
            None
        }
    }
}

/// `[energy] dispatch` (default: the preset's, else the power-flow controller).
fn dispatch(f: &mut Fields, word: Option<&str>, base: Option<&EnergyParams>) -> DispatchMode {
    match word {
        None => base.map_or(DispatchMode::PowerFlow, |b| b.power_flow.mode),
        Some("power_flow") => DispatchMode::PowerFlow,
        Some("open_loop") => DispatchMode::OpenLoop,
        Some(other) => {
            f.c.fail(
                "energy.dispatch",
                format!(
                    "'{other}' is not a dispatch mode{}: use \"power_flow\" (the power-flow \
                     controller) or \"open_loop\" (no controller, for comparison)",
                    did_you_mean(other, DISPATCH_WORDS)
                ),
            );
            DispatchMode::PowerFlow
        }
    }
}

/// `[energy.genset]` over the preset's genset (`bg`); required without a preset.
fn genset(f: &mut Fields, g: Option<&RawGenset>, bg: Option<&GensetParams>) -> GensetParams {
    if g.is_none() && bg.is_none() {
        f.c.fail(
            "energy.genset",
            "required without a preset: add [energy.genset] with max_power_kw, time_constant_s, \
             bsfc_g_per_kwh and generator_efficiency, or start from a preset (preset = \
             \"truck_6x6\", \"truck_6x6_hybrid\" or \"mining_dump_truck\")",
        );
    }
    // With neither table nor preset, that error says it; one per missing key would not.
    f.quiet = g.is_none() && bg.is_none();
    let genset = GensetParams {
        max_power_w: f.take(
            "genset.max_power_w",
            "energy.genset.max_power_kw",
            g.and_then(|g| g.max_power_kw),
            KW,
            bg.map(|b| b.max_power_w),
            MISSING_TABLE_KEY,
        ),
        time_constant_s: f.take(
            "genset.time_constant_s",
            "energy.genset.time_constant_s",
            g.and_then(|g| g.time_constant_s),
            SECONDS,
            bg.map(|b| b.time_constant_s),
            MISSING_TABLE_KEY,
        ),
        bsfc_g_per_kwh: f.take(
            "genset.bsfc_g_per_kwh",
            "energy.genset.bsfc_g_per_kwh",
            g.and_then(|g| g.bsfc_g_per_kwh),
            KeyUnit(1.0, 1.0, "g/kWh"),
            bg.map(|b| b.bsfc_g_per_kwh),
            MISSING_TABLE_KEY,
        ),
        generator_efficiency: f.take(
            "genset.generator_efficiency",
            "energy.genset.generator_efficiency",
            g.and_then(|g| g.generator_efficiency),
            RATIO,
            bg.map(|b| b.generator_efficiency),
            MISSING_TABLE_KEY,
        ),
    };
    f.quiet = false;
    genset
}

/// `[energy.dc_link]` over the preset's link (`bd`); required without a preset.
fn dc_link(f: &mut Fields, d: Option<&RawDcLink>, bd: Option<&DcLinkParams>) -> DcLinkParams {
    if d.is_none() && bd.is_none() {
        f.c.fail(
            "energy.dc_link",
            "required without a preset: add [energy.dc_link] with capacitance_mf, \
             nominal_voltage_v, min_voltage_v and max_voltage_v, or start from a preset",
        );
    }
    f.quiet = d.is_none() && bd.is_none();
    let dc_link = DcLinkParams {
        capacitance_f: f.take(
            "dc_link.capacitance_f",
            "energy.dc_link.capacitance_mf",
            d.and_then(|d| d.capacitance_mf),
            MF,
            bd.map(|b| b.capacitance_f),
            MISSING_TABLE_KEY,
        ),
        nominal_voltage_v: f.take(
            "dc_link.nominal_voltage_v",
            "energy.dc_link.nominal_voltage_v",
            d.and_then(|d| d.nominal_voltage_v),
            VOLT,
            bd.map(|b| b.nominal_voltage_v),
            MISSING_TABLE_KEY,
        ),
        min_voltage_v: f.take(
            "dc_link.min_voltage_v",
            "energy.dc_link.min_voltage_v",
            d.and_then(|d| d.min_voltage_v),
            VOLT,
            bd.map(|b| b.min_voltage_v),
            MISSING_TABLE_KEY,
        ),
        max_voltage_v: f.take(
            "dc_link.max_voltage_v",
            "energy.dc_link.max_voltage_v",
            d.and_then(|d| d.max_voltage_v),
            VOLT,
            bd.map(|b| b.max_voltage_v),
            MISSING_TABLE_KEY,
        ),
    };
    f.quiet = false;
    dc_link
}

/// `[energy.power_flow]` over the preset's tuning (`base`), else the model's default tuning.
fn power_flow(
    f: &mut Fields,
    mode: DispatchMode,
    p: Option<&RawPowerFlow>,
    base: Option<&EnergyParams>,
) -> PowerFlowParams {
    let bp = base.map_or_else(PowerFlowParams::default_tuning, |b| b.power_flow.clone());
    PowerFlowParams {
        mode,
        voltage_time_constant_s: f.take(
            "power_flow.voltage_time_constant_s",
            "energy.power_flow.voltage_time_constant_s",
            p.and_then(|p| p.voltage_time_constant_s),
            SECONDS,
            Some(bp.voltage_time_constant_s),
            MISSING_TABLE_KEY,
        ),
        storage_recharge_time_constant_s: f.take(
            "power_flow.storage_recharge_time_constant_s",
            "energy.power_flow.storage_recharge_time_constant_s",
            p.and_then(|p| p.storage_recharge_time_constant_s),
            SECONDS,
            Some(bp.storage_recharge_time_constant_s),
            MISSING_TABLE_KEY,
        ),
    }
}
