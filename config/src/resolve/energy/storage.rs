//! `[energy.storage]` and `[energy.brake_resistor]`: a battery, a supercapacitor bank or none,
//! and a brake resistor or none, each over the preset's.

use crate::raw::{RawBrakeResistor, RawStorage};
use crate::resolve::energy::fields::{Fields, KW, KeyUnit, OHM, RATIO, VOLT, did_you_mean};
use hilrig_model::energy::{BatteryParams, BrakeResistorParams, StorageParams, SupercapParams};

/// The words `[energy.storage] kind` takes.
const STORAGE_KINDS: &[&str] = &["battery", "supercap", "none"];
/// The words `[energy.brake_resistor] kind` takes.
const RESISTOR_KINDS: &[&str] = &["resistor", "none"];

/// `[energy.storage]` over the preset's storage (`base`). `None` when it has errors (in `f`);
/// `Some(None)`: no storage.
pub(super) fn resolve_storage(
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
    let kind = storage_kind(f, s, base_kind)?;
    let errors_before = f.c.errors.len();
    refuse_misplaced_keys(f, s, kind);
    let missing = match (f.preset, base_kind) {
        (Some(p), Some(b)) if b != kind => {
            format!("required: a {kind} replaces the {b} of preset '{p}', so give every {kind} key")
        }
        _ => format!(
            "required: there is no preset storage whose values this table could adjust, so \
             give every {kind} key"
        ),
    };
    let storage = match (kind, base) {
        ("battery", Some(StorageParams::Battery(b))) => Some(battery(f, s, Some(b), &missing)),
        ("battery", _) => Some(battery(f, s, None, &missing)),
        ("supercap", Some(StorageParams::Supercap(b))) => Some(supercap(f, s, Some(b), &missing)),
        ("supercap", _) => Some(supercap(f, s, None, &missing)),
        _ => None,
    };
    (f.c.errors.len() == errors_before).then_some(storage)
}

/// `[energy.storage] kind` (default: the preset storage's kind); `None` when it is unknown or
/// missing (reported).
fn storage_kind<'s>(
    f: &mut Fields,
    s: &'s RawStorage,
    base_kind: Option<&'static str>,
) -> Option<&'s str> {
    Some(match s.kind.as_deref() {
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
    })
}

/// Refuses, each at its key, the keys of another storage kind than `kind`.
fn refuse_misplaced_keys(f: &mut Fields, s: &RawStorage, kind: &str) {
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
}

/// A battery from `[energy.storage]` (`s`) over the preset's battery (`b`); `missing` says why
/// a key neither gives is required.
fn battery(
    f: &mut Fields,
    s: &RawStorage,
    b: Option<&BatteryParams>,
    missing: &str,
) -> StorageParams {
    let target_soc = f.take(
        "storage.target_soc",
        "energy.storage.target_soc",
        s.target_soc,
        RATIO,
        b.map(|b| b.target_soc),
        missing,
    );
    StorageParams::Battery(BatteryParams {
        capacity_ah: f.take(
            "storage.capacity_ah",
            "energy.storage.capacity_ah",
            s.capacity_ah,
            KeyUnit(1.0, 1.0, "A·h"),
            b.map(|b| b.capacity_ah),
            missing,
        ),
        ocv_empty_v: f.take(
            "storage.ocv_empty_v",
            "energy.storage.ocv_empty_v",
            s.ocv_empty_v,
            VOLT,
            b.map(|b| b.ocv_empty_v),
            missing,
        ),
        ocv_full_v: f.take(
            "storage.ocv_full_v",
            "energy.storage.ocv_full_v",
            s.ocv_full_v,
            VOLT,
            b.map(|b| b.ocv_full_v),
            missing,
        ),
        internal_resistance_ohm: f.take(
            "storage.internal_resistance_ohm",
            "energy.storage.internal_resistance_ohm",
            s.internal_resistance_ohm,
            OHM,
            b.map(|b| b.internal_resistance_ohm),
            missing,
        ),
        soc_min: f.take(
            "storage.soc_min",
            "energy.storage.soc_min",
            s.soc_min,
            RATIO,
            b.map(|b| b.soc_min),
            missing,
        ),
        soc_max: f.take(
            "storage.soc_max",
            "energy.storage.soc_max",
            s.soc_max,
            RATIO,
            b.map(|b| b.soc_max),
            missing,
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
                missing,
            )
        },
        target_soc,
        max_current_a: f.take(
            "storage.max_current_a",
            "energy.storage.max_current_a",
            s.max_current_a,
            KeyUnit(1.0, 1.0, "A"),
            b.map(|b| b.max_current_a),
            missing,
        ),
        max_discharge_power_w: f.take(
            "storage.max_discharge_power_w",
            "energy.storage.max_discharge_power_kw",
            s.max_discharge_power_kw,
            KW,
            b.map(|b| b.max_discharge_power_w),
            missing,
        ),
        max_charge_power_w: f.take(
            "storage.max_charge_power_w",
            "energy.storage.max_charge_power_kw",
            s.max_charge_power_kw,
            KW,
            b.map(|b| b.max_charge_power_w),
            missing,
        ),
    })
}

/// A supercapacitor bank from `[energy.storage]` (`s`) over the preset's bank (`b`); `missing`
/// says why a key neither gives is required.
fn supercap(
    f: &mut Fields,
    s: &RawStorage,
    b: Option<&SupercapParams>,
    missing: &str,
) -> StorageParams {
    let target_voltage_v = f.take(
        "storage.target_voltage_v",
        "energy.storage.target_voltage_v",
        s.target_voltage_v,
        VOLT,
        b.map(|b| b.target_voltage_v),
        missing,
    );
    StorageParams::Supercap(SupercapParams {
        capacitance_f: f.take(
            "storage.capacitance_f",
            "energy.storage.capacitance_f",
            s.capacitance_f,
            KeyUnit(1.0, 1.0, "F"),
            b.map(|b| b.capacitance_f),
            missing,
        ),
        esr_ohm: f.take(
            "storage.esr_ohm",
            "energy.storage.esr_ohm",
            s.esr_ohm,
            OHM,
            b.map(|b| b.esr_ohm),
            missing,
        ),
        min_voltage_v: f.take(
            "storage.min_voltage_v",
            "energy.storage.min_voltage_v",
            s.min_voltage_v,
            VOLT,
            b.map(|b| b.min_voltage_v),
            missing,
        ),
        max_voltage_v: f.take(
            "storage.max_voltage_v",
            "energy.storage.max_voltage_v",
            s.max_voltage_v,
            VOLT,
            b.map(|b| b.max_voltage_v),
            missing,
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
                missing,
            )
        },
        target_voltage_v,
        max_current_a: f.take(
            "storage.max_current_a",
            "energy.storage.max_current_a",
            s.max_current_a,
            KeyUnit(1.0, 1.0, "A"),
            b.map(|b| b.max_current_a),
            missing,
        ),
        max_power_w: f.take(
            "storage.max_power_w",
            "energy.storage.max_power_kw",
            s.max_power_kw,
            KW,
            b.map(|b| b.max_power_w),
            missing,
        ),
    })
}

/// `[energy.brake_resistor]` over the preset's resistor (`base`). `None` when it has errors
/// (in `f`); `Some(None)`: no resistor.
pub(super) fn resolve_brake_resistor(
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
