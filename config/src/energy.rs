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

use crate::error::closest;
use crate::raw::{RawBrakeResistor, RawEnergy, RawStorage};
use crate::resolve::Check;
use hilrig_model::ModelError;
use hilrig_model::energy::{
    BatteryParams, BrakeResistorParams, DcLinkParams, DispatchMode, EnergyParams, GensetParams,
    PowerFlowParams, StorageParams, SupercapParams,
};

/// Builds a preset's parameters.
pub type EnergyPreset = fn() -> EnergyParams;

/// The presets `[energy] preset` names, by name, as in [`hilrig_model::energy::presets`].
pub const ENERGY_PRESETS: &[(&str, EnergyPreset)] = &[
    ("truck_6x6", EnergyParams::truck_6x6),
    ("truck_6x6_hybrid", EnergyParams::truck_6x6_hybrid),
    ("mining_dump_truck", EnergyParams::mining_dump_truck),
];

/// The words `[energy] dispatch` takes.
const DISPATCH_WORDS: &[&str] = &["power_flow", "open_loop"];
/// The words `[energy.storage] kind` takes.
const STORAGE_KINDS: &[&str] = &["battery", "supercap", "none"];
/// The words `[energy.brake_resistor] kind` takes.
const RESISTOR_KINDS: &[&str] = &["resistor", "none"];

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
    let mut f = Fields {
        c,
        fields: Vec::new(),
        preset: preset.map(|(n, _)| n),
        quiet: false,
    };

    let mode = match raw.dispatch.as_deref() {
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
    };

    // [energy.genset]
    let g = raw.genset.as_ref();
    let bg = base.map(|b| &b.genset);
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

    // [energy.dc_link]
    let d = raw.dc_link.as_ref();
    let bd = base.map(|b| &b.dc_link);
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

    // [energy.power_flow]
    let p = raw.power_flow.as_ref();
    let bp = base.map_or_else(PowerFlowParams::default_tuning, |b| b.power_flow.clone());
    let power_flow = PowerFlowParams {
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
    };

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

/// `[energy.storage]` over the preset's storage (`base`). `None` when it has errors (in `f`);
/// `Some(None)`: no storage.
fn resolve_storage(
    f: &mut Fields,
    raw: Option<&RawStorage>,
    base: Option<&StorageParams>,
) -> Option<Option<StorageParams>> {
    let Some(s) = raw else {
        return Some(base.cloned());
    };
    let base_kind = base.map(|b| match b {
        StorageParams::Battery(_) => "battery",
        StorageParams::Supercap(_) => "supercap",
    });
    let kind = match s.kind.as_deref() {
        Some(k) if STORAGE_KINDS.contains(&k) => k,
        Some(other) => {
            f.c.fail(
                "energy.storage.kind",
                format!(
                    "'{other}' is not a storage kind{}: use \"battery\", \"supercap\" or \"none\" \
                     (no storage)",
                    did_you_mean(other, STORAGE_KINDS)
                ),
            );
            return None;
        }
        None => match base_kind {
            Some(k) => k,
            None => {
                f.c.fail(
                    "energy.storage.kind",
                    format!(
                        "required: \"battery\" or \"supercap\" ({} has no storage whose values \
                         the other keys could adjust)",
                        f.preset
                            .map_or("the rig has no preset, so it".to_string(), |p| format!(
                                "preset '{p}'"
                            ))
                    ),
                );
                return None;
            }
        },
    };
    let battery_keys = [
        ("capacity_ah", s.capacity_ah.is_some()),
        ("ocv_empty_v", s.ocv_empty_v.is_some()),
        ("ocv_full_v", s.ocv_full_v.is_some()),
        (
            "internal_resistance_ohm",
            s.internal_resistance_ohm.is_some(),
        ),
        ("soc_min", s.soc_min.is_some()),
        ("soc_max", s.soc_max.is_some()),
        ("initial_soc", s.initial_soc.is_some()),
        ("target_soc", s.target_soc.is_some()),
        ("max_discharge_power_kw", s.max_discharge_power_kw.is_some()),
        ("max_charge_power_kw", s.max_charge_power_kw.is_some()),
    ];
    let supercap_keys = [
        ("capacitance_f", s.capacitance_f.is_some()),
        ("esr_ohm", s.esr_ohm.is_some()),
        ("min_voltage_v", s.min_voltage_v.is_some()),
        ("max_voltage_v", s.max_voltage_v.is_some()),
        ("initial_voltage_v", s.initial_voltage_v.is_some()),
        ("target_voltage_v", s.target_voltage_v.is_some()),
        ("max_power_kw", s.max_power_kw.is_some()),
    ];
    let errors_before = f.c.errors.len();
    let (misplaced, why): (Vec<&str>, &str) = match kind {
        "none" => (
            battery_keys
                .iter()
                .chain(&supercap_keys)
                .chain(&[("max_current_a", s.max_current_a.is_some())])
                .filter(|(_, given)| *given)
                .map(|(k, _)| *k)
                .collect(),
            "kind = \"none\" means no storage: remove this key, or give the storage's kind",
        ),
        "battery" => (
            supercap_keys
                .iter()
                .filter(|(_, given)| *given)
                .map(|(k, _)| *k)
                .collect(),
            "belongs to kind = \"supercap\": a battery is described by capacity_ah, ocv_empty_v, \
             ocv_full_v, internal_resistance_ohm, soc_min, soc_max, initial_soc, target_soc, \
             max_current_a, max_discharge_power_kw and max_charge_power_kw",
        ),
        _ => (
            battery_keys
                .iter()
                .filter(|(_, given)| *given)
                .map(|(k, _)| *k)
                .collect(),
            "belongs to kind = \"battery\": a supercapacitor bank is described by \
             capacitance_f, esr_ohm, min_voltage_v, max_voltage_v, initial_voltage_v, \
             target_voltage_v, max_current_a and max_power_kw",
        ),
    };
    for key in misplaced {
        f.c.fail(&format!("energy.storage.{key}"), why);
    }
    let missing = match (f.preset, base_kind) {
        (Some(p), Some(b)) if b != kind => {
            format!("required: a {kind} replaces the {b} of preset '{p}', so give every {kind} key")
        }
        _ => format!(
            "required: there is no preset storage whose values this table could adjust, so \
             give every {kind} key"
        ),
    };
    let storage = match kind {
        "battery" => {
            let b = match base {
                Some(StorageParams::Battery(b)) => Some(b),
                _ => None,
            };
            let target_soc = f.take(
                "storage.target_soc",
                "energy.storage.target_soc",
                s.target_soc,
                RATIO,
                b.map(|b| b.target_soc),
                &missing,
            );
            Some(StorageParams::Battery(BatteryParams {
                capacity_ah: f.take(
                    "storage.capacity_ah",
                    "energy.storage.capacity_ah",
                    s.capacity_ah,
                    KeyUnit(1.0, 1.0, "A·h"),
                    b.map(|b| b.capacity_ah),
                    &missing,
                ),
                ocv_empty_v: f.take(
                    "storage.ocv_empty_v",
                    "energy.storage.ocv_empty_v",
                    s.ocv_empty_v,
                    VOLT,
                    b.map(|b| b.ocv_empty_v),
                    &missing,
                ),
                ocv_full_v: f.take(
                    "storage.ocv_full_v",
                    "energy.storage.ocv_full_v",
                    s.ocv_full_v,
                    VOLT,
                    b.map(|b| b.ocv_full_v),
                    &missing,
                ),
                internal_resistance_ohm: f.take(
                    "storage.internal_resistance_ohm",
                    "energy.storage.internal_resistance_ohm",
                    s.internal_resistance_ohm,
                    OHM,
                    b.map(|b| b.internal_resistance_ohm),
                    &missing,
                ),
                soc_min: f.take(
                    "storage.soc_min",
                    "energy.storage.soc_min",
                    s.soc_min,
                    RATIO,
                    b.map(|b| b.soc_min),
                    &missing,
                ),
                soc_max: f.take(
                    "storage.soc_max",
                    "energy.storage.soc_max",
                    s.soc_max,
                    RATIO,
                    b.map(|b| b.soc_max),
                    &missing,
                ),
                initial_soc: if s.initial_soc.is_none() && b.is_none() {
                    // Default: the storage starts at its target (so a problem is the target's).
                    f.alias("storage.initial_soc", "storage.target_soc");
                    target_soc
                } else {
                    f.take(
                        "storage.initial_soc",
                        "energy.storage.initial_soc",
                        s.initial_soc,
                        RATIO,
                        b.map(|b| b.initial_soc),
                        &missing,
                    )
                },
                target_soc,
                max_current_a: f.take(
                    "storage.max_current_a",
                    "energy.storage.max_current_a",
                    s.max_current_a,
                    KeyUnit(1.0, 1.0, "A"),
                    b.map(|b| b.max_current_a),
                    &missing,
                ),
                max_discharge_power_w: f.take(
                    "storage.max_discharge_power_w",
                    "energy.storage.max_discharge_power_kw",
                    s.max_discharge_power_kw,
                    KW,
                    b.map(|b| b.max_discharge_power_w),
                    &missing,
                ),
                max_charge_power_w: f.take(
                    "storage.max_charge_power_w",
                    "energy.storage.max_charge_power_kw",
                    s.max_charge_power_kw,
                    KW,
                    b.map(|b| b.max_charge_power_w),
                    &missing,
                ),
            }))
        }
        "supercap" => {
            let b = match base {
                Some(StorageParams::Supercap(b)) => Some(b),
                _ => None,
            };
            let target_voltage_v = f.take(
                "storage.target_voltage_v",
                "energy.storage.target_voltage_v",
                s.target_voltage_v,
                VOLT,
                b.map(|b| b.target_voltage_v),
                &missing,
            );
            Some(StorageParams::Supercap(SupercapParams {
                capacitance_f: f.take(
                    "storage.capacitance_f",
                    "energy.storage.capacitance_f",
                    s.capacitance_f,
                    KeyUnit(1.0, 1.0, "F"),
                    b.map(|b| b.capacitance_f),
                    &missing,
                ),
                esr_ohm: f.take(
                    "storage.esr_ohm",
                    "energy.storage.esr_ohm",
                    s.esr_ohm,
                    OHM,
                    b.map(|b| b.esr_ohm),
                    &missing,
                ),
                min_voltage_v: f.take(
                    "storage.min_voltage_v",
                    "energy.storage.min_voltage_v",
                    s.min_voltage_v,
                    VOLT,
                    b.map(|b| b.min_voltage_v),
                    &missing,
                ),
                max_voltage_v: f.take(
                    "storage.max_voltage_v",
                    "energy.storage.max_voltage_v",
                    s.max_voltage_v,
                    VOLT,
                    b.map(|b| b.max_voltage_v),
                    &missing,
                ),
                initial_voltage_v: if s.initial_voltage_v.is_none() && b.is_none() {
                    // Default: the storage starts at its target (so a problem is the target's).
                    f.alias("storage.initial_voltage_v", "storage.target_voltage_v");
                    target_voltage_v
                } else {
                    f.take(
                        "storage.initial_voltage_v",
                        "energy.storage.initial_voltage_v",
                        s.initial_voltage_v,
                        VOLT,
                        b.map(|b| b.initial_voltage_v),
                        &missing,
                    )
                },
                target_voltage_v,
                max_current_a: f.take(
                    "storage.max_current_a",
                    "energy.storage.max_current_a",
                    s.max_current_a,
                    KeyUnit(1.0, 1.0, "A"),
                    b.map(|b| b.max_current_a),
                    &missing,
                ),
                max_power_w: f.take(
                    "storage.max_power_w",
                    "energy.storage.max_power_kw",
                    s.max_power_kw,
                    KW,
                    b.map(|b| b.max_power_w),
                    &missing,
                ),
            }))
        }
        _ => None,
    };
    (f.c.errors.len() == errors_before).then_some(storage)
}

/// `[energy.brake_resistor]` over the preset's resistor (`base`). `None` when it has errors
/// (in `f`); `Some(None)`: no resistor.
fn resolve_brake_resistor(
    f: &mut Fields,
    raw: Option<&RawBrakeResistor>,
    base: Option<&BrakeResistorParams>,
) -> Option<Option<BrakeResistorParams>> {
    let Some(r) = raw else {
        return Some(base.cloned());
    };
    let errors_before = f.c.errors.len();
    match r.kind.as_deref() {
        None | Some("resistor") => {}
        Some("none") => {
            for (key, given) in [
                ("resistance_ohm", r.resistance_ohm.is_some()),
                ("max_power_kw", r.max_power_kw.is_some()),
                ("threshold_voltage_v", r.threshold_voltage_v.is_some()),
            ] {
                if given {
                    f.c.fail(
                        &format!("energy.brake_resistor.{key}"),
                        "kind = \"none\" means no brake resistor: remove this key, or remove \
                         the kind",
                    );
                }
            }
            return (f.c.errors.len() == errors_before).then_some(None);
        }
        Some(other) => {
            f.c.fail(
                "energy.brake_resistor.kind",
                format!(
                    "'{other}' is not a brake-resistor kind{}: use \"resistor\" (the default) or \
                     \"none\" (no brake resistor)",
                    did_you_mean(other, RESISTOR_KINDS)
                ),
            );
            return None;
        }
    }
    let missing = "required: there is no preset brake resistor whose values this table could \
                   adjust, so give every key";
    let resistor = BrakeResistorParams {
        resistance_ohm: f.take(
            "brake_resistor.resistance_ohm",
            "energy.brake_resistor.resistance_ohm",
            r.resistance_ohm,
            OHM,
            base.map(|b| b.resistance_ohm),
            missing,
        ),
        max_power_w: f.take(
            "brake_resistor.max_power_w",
            "energy.brake_resistor.max_power_kw",
            r.max_power_kw,
            KW,
            base.map(|b| b.max_power_w),
            missing,
        ),
        threshold_voltage_v: f.take(
            "brake_resistor.threshold_voltage_v",
            "energy.brake_resistor.threshold_voltage_v",
            r.threshold_voltage_v,
            VOLT,
            base.map(|b| b.threshold_voltage_v),
            missing,
        ),
    };
    (f.c.errors.len() == errors_before).then_some(Some(resistor))
}

/// A key's unit: TOML value × `.0` / `.1` = the model's SI value (two factors, so that mF → F
/// divides by 1000 and `4.5` mF is exactly the nearest double to 4.5e-3 F); `.2` is how the
/// unit is written.
#[derive(Clone, Copy)]
struct KeyUnit(f64, f64, &'static str);

impl KeyUnit {
    fn to_si(self, value: f64) -> f64 {
        value * self.0 / self.1
    }

    fn of_si(self, si: f64) -> f64 {
        si * self.1 / self.0
    }
}

const KW: KeyUnit = KeyUnit(1e3, 1.0, "kW");
const MF: KeyUnit = KeyUnit(1.0, 1e3, "mF");
const VOLT: KeyUnit = KeyUnit(1.0, 1.0, "V");
const OHM: KeyUnit = KeyUnit(1.0, 1.0, "Ω");
const SECONDS: KeyUnit = KeyUnit(1.0, 1.0, "s");
const RATIO: KeyUnit = KeyUnit(1.0, 1.0, "");

/// Why a key without a preset value is required, in the two plain tables.
const MISSING_TABLE_KEY: &str =
    "required: without a preset, give every key of the table (or start from a preset)";

/// One resolved value, remembered so a model error can be reported at its TOML key.
#[derive(Clone)]
struct Field {
    /// The model's parameter path (`dc_link.capacitance_f`).
    model: &'static str,
    /// The TOML key (`energy.dc_link.capacitance_mf`).
    key: &'static str,
    /// The value as the file gave it, in the key's unit; `None`: the preset's.
    given: Option<f64>,
    /// The value used, in the key's unit.
    value: f64,
    unit: &'static str,
}

/// Resolves the section's values and keeps, for each, where it came from.
struct Fields<'c, 'a> {
    c: &'c mut Check<'a>,
    fields: Vec<Field>,
    /// The preset's name, if any.
    preset: Option<&'static str>,
    /// A missing value is not reported (its whole table's absence is).
    quiet: bool,
}

impl Fields<'_, '_> {
    /// The SI value of `key`: the given value (in `unit`) converted, or `base` (SI); neither:
    /// an error saying `missing`, and NaN (never validated: resolution stops at errors).
    fn take(
        &mut self,
        model: &'static str,
        key: &'static str,
        given: Option<f64>,
        unit: KeyUnit,
        base: Option<f64>,
        missing: &str,
    ) -> f64 {
        let si = match (given, base) {
            (Some(v), _) => unit.to_si(v),
            (None, Some(b)) => b,
            (None, None) => {
                if !self.quiet {
                    self.c.fail(key, missing);
                }
                f64::NAN
            }
        };
        self.fields.push(Field {
            model,
            key,
            given,
            value: given.unwrap_or(unit.of_si(si)),
            unit: unit.2,
        });
        si
    }

    /// The model's `model` parameter took the value of `of` (a default): a problem with it is
    /// reported at `of`'s key.
    fn alias(&mut self, model: &'static str, of: &str) {
        if let Some(field) = self.field(of) {
            let field = Field {
                model,
                ..field.clone()
            };
            self.fields.push(field);
        }
    }

    fn field(&self, model: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.model == model)
    }

    /// The model's validation error, at the TOML key with the value in the key's unit.
    fn report(&mut self, e: &ModelError) {
        let ModelError::InvalidParameter {
            parameter, reason, ..
        } = e
        else {
            self.c.fail("energy", e.to_string());
            return;
        };
        let Some(field) = self.field(parameter) else {
            // A parameter this file does not spell (none today): the model's words.
            self.c.fail("energy", e.to_string());
            return;
        };
        let shown = |f: &Field| format!("{} {}", f.value, f.unit).trim_end().to_string();
        let reason = in_key_units(parameter, reason);
        let partners: Vec<&Field> = related(parameter)
            .iter()
            .filter_map(|p| self.field(p))
            .collect();
        let given_partners: Vec<&Field> = partners
            .iter()
            .copied()
            .filter(|p| p.given.is_some())
            .collect();
        // The value at fault came from the preset, but a value the file gave makes it wrong:
        // report there, saying both.
        if field.given.is_none() && !given_partners.is_empty() && reason != "must be finite" {
            let got: Vec<String> = given_partners
                .iter()
                .map(|p| format!("{} = {}", short(p.key), shown(p)))
                .collect();
            let message = format!(
                "{} = {}{} {reason}, got {}",
                short(field.key),
                shown(field),
                self.preset
                    .map_or(String::new(), |p| format!(" (preset '{p}')")),
                got.join(", ")
            );
            let key = given_partners[0].key;
            self.c.fail(key, message);
            return;
        }
        let context = if partners.is_empty() {
            String::new()
        } else {
            let list: Vec<String> = partners
                .iter()
                .map(|p| format!("{} = {}", short(p.key), shown(p)))
                .collect();
            format!(" ({})", list.join(", "))
        };
        self.c.fail(
            field.key,
            format!("{reason}{context}, got {}", shown(field)),
        );
    }
}

/// The model's `reason` for `parameter`, with any bound in the key's unit where that differs
/// from the model's (the model's words otherwise, also should they change).
fn in_key_units(parameter: &str, reason: &'static str) -> &'static str {
    match (parameter, reason) {
        ("dc_link.capacitance_f", "must be in (0, 1000]") => "must be in (0, 1000000] mF",
        _ => reason,
    }
}

/// The parameters a model rule compares `parameter` with.
fn related(parameter: &str) -> &'static [&'static str] {
    match parameter {
        "dc_link.nominal_voltage_v" => &["dc_link.min_voltage_v"],
        "dc_link.max_voltage_v" => &["dc_link.nominal_voltage_v"],
        "storage.ocv_full_v" => &["storage.ocv_empty_v"],
        "storage.soc_max" => &["storage.soc_min"],
        "storage.initial_soc" | "storage.target_soc" => &["storage.soc_min", "storage.soc_max"],
        "storage.max_voltage_v" => &["storage.min_voltage_v"],
        "storage.initial_voltage_v" | "storage.target_voltage_v" => {
            &["storage.min_voltage_v", "storage.max_voltage_v"]
        }
        "brake_resistor.threshold_voltage_v" => {
            &["dc_link.nominal_voltage_v", "dc_link.max_voltage_v"]
        }
        _ => &[],
    }
}

/// `energy.dc_link.min_voltage_v` → `dc_link.min_voltage_v`: enough inside an energy error.
fn short(key: &str) -> &str {
    key.strip_prefix("energy.").unwrap_or(key)
}

/// ` (did you mean 'x'?)` when a known word is close to `word`, else nothing.
fn did_you_mean(word: &str, known: &[&str]) -> String {
    closest(word, known).map_or(String::new(), |k| format!(" (did you mean '{k}'?)"))
}
