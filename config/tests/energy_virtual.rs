//! `[energy]` and `backend = "virtual"`: a rig whose plant runs its units and their energy
//! equipment itself. The good files load into the model's own parameters (presets, overrides in
//! the keys' units, explicit sections); each broken one is refused with the file, the exact key
//! and a reason.

mod common;

use common::{named, refused};
use hilrig_config::{Backend, ConfigError, ConfigErrors, ENERGY_PRESETS, Rig, parse};
use hilrig_model::energy::{
    BatteryParams, BrakeResistorParams, DcLinkParams, DispatchMode, EnergyParams, GensetParams,
    PowerFlowParams, StorageParams,
};
use hilrig_stand::PowerUnitParams;

/// A two-axle rig, the rear axle driven by a virtual induction unit, with `energy` appended.
fn rig_text(unit_extra: &str, energy: &str) -> String {
    format!(
        r#"[rig]
name = "virtual-truck"

[vehicle]
mass_kg = 24000.0

[[axle]]
id = "front"
wheel_radius_m = 0.53
inertia_kgm2 = 35.0

[[axle]]
id = "rear"
unit = "rear"
wheel_radius_m = 0.53
inertia_kgm2 = 35.0
gear_ratio = 5.0

[[unit]]
id = "rear"
backend = "virtual"
model = "induction"
{unit_extra}

{energy}
"#
    )
}

fn load(label: &str, text: &str) -> Rig {
    parse(text, label, None).unwrap_or_else(|e| panic!("{label} was refused:\n{e}"))
}

/// `named`, and it is the only error: nothing else is reported for the same mistake.
fn only<'a>(errors: &'a ConfigErrors, label: &str, key: &str, words: &[&str]) -> &'a ConfigError {
    assert_eq!(errors.0.len(), 1, "{label}: one error expected:\n{errors}");
    named(errors, label, key, words)
}

#[test]
fn preset_and_virtual_unit_load() {
    let rig = load(
        "virtual.toml",
        &rig_text("", "[energy]\npreset = \"truck_6x6\""),
    );
    assert_eq!(rig.energy, Some(EnergyParams::truck_6x6()));
    let unit = &rig.units[0];
    assert!(unit.is_virtual());
    assert_eq!(unit.host, None);
    assert!(!rig.is_remote(unit));
    let Backend::Virtual(v) = &unit.backend else {
        panic!("{:?}", unit.backend)
    };
    assert!(v.induction().is_some(), "model = \"induction\" is kept");
    assert_eq!(v.power_unit, PowerUnitParams::thesis_170kw());
    v.validate().unwrap();
    // The axle's inertia compensation uses the virtual unit's rotor as any other.
    assert_eq!(
        rig.vehicle.axles[1].unit_inertia_kgm2,
        v.power_unit.inertia_kgm2
    );

    // The envelope model, with the sim keys.
    let text = rig_text("", "").replace(
        "model = \"induction\"",
        "peak_torque_nm = 1900.0\nmax_power_kw = 170.0\nmax_speed_rpm = 2600.0\n\
         torque_time_constant_s = 0.01\ninertia_kgm2 = 1.5\nregen_torque_max_nm = 1500.0\n\
         torque_limit_nm = 2500.0",
    );
    let rig = load("virtual-envelope.toml", &text);
    assert_eq!(rig.energy, None, "no [energy]: an ideal supply");
    let Backend::Virtual(v) = &rig.units[0].backend else {
        panic!()
    };
    assert!(v.induction().is_none());
    assert_eq!(v.power_unit.max_power_w, 170e3);
    assert_eq!(v.power_unit.inertia_kgm2, 1.5);
    assert_eq!(rig.units[0].torque_limit_nm, 2500.0);

    // Every preset, by name.
    for (name, make) in ENERGY_PRESETS {
        let rig = load(
            name,
            &rig_text("", &format!("[energy]\npreset = \"{name}\"")),
        );
        assert_eq!(rig.energy, Some(make()));
    }

    // [energy] on a rig of stands is fine too.
    let car = hilrig_config::BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == "awd-car")
        .unwrap()
        .1;
    let rig = load(
        "car-energy.toml",
        &format!("{car}\n[energy]\npreset = \"truck_6x6_hybrid\"\n"),
    );
    assert_eq!(rig.energy, Some(EnergyParams::truck_6x6_hybrid()));
    assert!(rig.units.iter().all(|u| !u.is_virtual()));
}

#[test]
fn overrides_apply_in_the_keys_units() {
    let text = rig_text(
        "",
        "[energy]\npreset = \"truck_6x6\"\ndispatch = \"open_loop\"\n\
         [energy.genset]\nmax_power_kw = 100\n\
         [energy.dc_link]\ncapacitance_mf = 10\n\
         [energy.brake_resistor]\nmax_power_kw = 400.0\n\
         [energy.power_flow]\nvoltage_time_constant_s = 0.05\n",
    );
    let energy = load("overrides.toml", &text).energy.unwrap();
    let preset = EnergyParams::truck_6x6();
    assert_eq!(energy.genset.max_power_w, 100e3);
    assert_eq!(energy.genset.time_constant_s, preset.genset.time_constant_s);
    assert_eq!(energy.dc_link.capacitance_f, 10e-3);
    assert_eq!(
        energy.dc_link.nominal_voltage_v,
        preset.dc_link.nominal_voltage_v
    );
    let resistor = energy.brake_resistor.unwrap();
    assert_eq!(resistor.max_power_w, 400e3);
    assert_eq!(resistor.resistance_ohm, 1.3);
    assert_eq!(energy.power_flow.mode, DispatchMode::OpenLoop);
    assert_eq!(energy.power_flow.voltage_time_constant_s, 0.05);
    assert_eq!(
        energy.power_flow.storage_recharge_time_constant_s,
        PowerFlowParams::default_tuning().storage_recharge_time_constant_s
    );
    assert_eq!(energy.storage, None);

    // A preset's storage adjusted without repeating its kind; its resistor removed.
    let text = rig_text(
        "",
        "[energy]\npreset = \"truck_6x6_hybrid\"\n\
         [energy.storage]\ntarget_voltage_v = 420\nmax_power_kw = 150\n\
         [energy.brake_resistor]\nkind = \"none\"\n",
    );
    let energy = load("hybrid.toml", &text).energy.unwrap();
    let Some(StorageParams::Supercap(cap)) = &energy.storage else {
        panic!("{:?}", energy.storage)
    };
    assert_eq!(cap.target_voltage_v, 420.0);
    assert_eq!(cap.initial_voltage_v, 400.0, "the preset's");
    assert_eq!(cap.max_power_w, 150e3);
    assert_eq!(cap.capacitance_f, 15.75);
    assert_eq!(energy.brake_resistor, None);
    assert_eq!(energy.power_flow.mode, DispatchMode::PowerFlow);

    // kind = "none" removes the preset's storage.
    let text = rig_text(
        "",
        "[energy]\npreset = \"truck_6x6_hybrid\"\n[energy.storage]\nkind = \"none\"\n",
    );
    let energy = load("no-storage.toml", &text).energy.unwrap();
    assert_eq!(energy, EnergyParams::truck_6x6());
}

#[test]
fn explicit_section_without_preset_loads() {
    let text = rig_text(
        "",
        "[energy]\n\
         [energy.genset]\nmax_power_kw = 250\ntime_constant_s = 0.6\nbsfc_g_per_kwh = 210\n\
         generator_efficiency = 0.94\n\
         [energy.dc_link]\ncapacitance_mf = 4.5\nnominal_voltage_v = 650\nmin_voltage_v = 500\n\
         max_voltage_v = 800\n\
         [energy.storage]\nkind = \"battery\"\ncapacity_ah = 60\nocv_empty_v = 560\n\
         ocv_full_v = 700\ninternal_resistance_ohm = 0.08\nsoc_min = 0.2\nsoc_max = 0.9\n\
         target_soc = 0.6\nmax_current_a = 300\nmax_discharge_power_kw = 150\n\
         max_charge_power_kw = 100\n\
         [energy.brake_resistor]\nresistance_ohm = 1.5\nmax_power_kw = 300\n\
         threshold_voltage_v = 720\n",
    );
    let energy = load("explicit.toml", &text).energy.unwrap();
    assert_eq!(
        energy,
        EnergyParams {
            genset: GensetParams {
                max_power_w: 250e3,
                time_constant_s: 0.6,
                bsfc_g_per_kwh: 210.0,
                generator_efficiency: 0.94,
            },
            dc_link: DcLinkParams {
                capacitance_f: 4.5e-3,
                nominal_voltage_v: 650.0,
                min_voltage_v: 500.0,
                max_voltage_v: 800.0,
            },
            storage: Some(StorageParams::Battery(BatteryParams {
                capacity_ah: 60.0,
                ocv_empty_v: 560.0,
                ocv_full_v: 700.0,
                internal_resistance_ohm: 0.08,
                soc_min: 0.2,
                soc_max: 0.9,
                initial_soc: 0.6,
                target_soc: 0.6,
                max_current_a: 300.0,
                max_discharge_power_w: 150e3,
                max_charge_power_w: 100e3,
            })),
            brake_resistor: Some(BrakeResistorParams {
                resistance_ohm: 1.5,
                max_power_w: 300e3,
                threshold_voltage_v: 720.0,
            }),
            power_flow: PowerFlowParams::default_tuning(),
        }
    );
    energy.validate().unwrap();

    // The default initial charge is the target's: a target outside the window is reported at
    // target_soc, not at the initial_soc the file never wrote.
    let label = "broken/energy-target-soc.toml";
    let e = refused(
        label,
        &text.replace("target_soc = 0.6", "target_soc = 0.95"),
    );
    only(
        &e,
        label,
        "energy.storage.target_soc",
        &[
            "must be in [soc_min, soc_max]",
            "storage.soc_min = 0.2, storage.soc_max = 0.9",
            "got 0.95",
        ],
    );
}

#[test]
fn unknown_preset_names_the_known_ones() {
    let label = "broken/energy-preset.toml";
    let e = refused(label, &rig_text("", "[energy]\npreset = \"truck_6x8\""));
    only(
        &e,
        label,
        "energy.preset",
        &[
            "no energy preset 'truck_6x8'",
            "did you mean 'truck_6x6'?",
            "truck_6x6, truck_6x6_hybrid, mining_dump_truck",
        ],
    );
}

#[test]
fn without_a_preset_genset_and_dc_link_are_required() {
    let label = "broken/energy-no-genset.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\n[energy.dc_link]\ncapacitance_mf = 6\nnominal_voltage_v = 750\n\
             min_voltage_v = 600\nmax_voltage_v = 900\n",
        ),
    );
    only(
        &e,
        label,
        "energy.genset",
        &[
            "required without a preset",
            "[energy.genset]",
            "max_power_kw",
        ],
    );

    let label = "broken/energy-empty.toml";
    let e = refused(label, &rig_text("", "[energy]\ndispatch = \"power_flow\""));
    assert_eq!(e.0.len(), 2, "one error per missing table:\n{e}");
    named(&e, label, "energy.genset", &["required without a preset"]);
    named(&e, label, "energy.dc_link", &["required without a preset"]);

    // A table without a preset gives every key.
    let label = "broken/energy-genset-key.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\n[energy.genset]\nmax_power_kw = 250\ntime_constant_s = 0.6\n\
             generator_efficiency = 0.94\n\
             [energy.dc_link]\ncapacitance_mf = 6\nnominal_voltage_v = 750\n\
             min_voltage_v = 600\nmax_voltage_v = 900\n",
        ),
    );
    only(
        &e,
        label,
        "energy.genset.bsfc_g_per_kwh",
        &["required", "without a preset"],
    );
}

#[test]
fn min_voltage_at_or_above_nominal() {
    // Over a preset: reported at the key the file gave, with the preset's value it contradicts.
    let label = "broken/energy-min-voltage.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"truck_6x6\"\n[energy.dc_link]\nmin_voltage_v = 800\n",
        ),
    );
    only(
        &e,
        label,
        "energy.dc_link.min_voltage_v",
        &[
            "dc_link.nominal_voltage_v = 750 V (preset 'truck_6x6')",
            "must be above min_voltage_v",
            "got dc_link.min_voltage_v = 800 V",
        ],
    );

    // Both given: at the one the model's rule is about, with the other's value.
    let label = "broken/energy-min-nominal.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"truck_6x6\"\n[energy.dc_link]\nmin_voltage_v = 750\n\
             nominal_voltage_v = 750\n",
        ),
    );
    only(
        &e,
        label,
        "energy.dc_link.nominal_voltage_v",
        &[
            "must be above min_voltage_v (dc_link.min_voltage_v = 750 V)",
            "got 750 V",
        ],
    );
}

#[test]
fn negative_capacitance_in_millifarad() {
    let label = "broken/energy-capacitance.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"truck_6x6\"\n[energy.dc_link]\ncapacitance_mf = -6\n",
        ),
    );
    only(
        &e,
        label,
        "energy.dc_link.capacitance_mf",
        &["must be in (0, 1000000] mF", "got -6 mF"],
    );
    // A value the model refuses as a whole, in the key's unit too.
    let label = "broken/energy-genset-power.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"mining_dump_truck\"\n[energy.genset]\nmax_power_kw = nan\n",
        ),
    );
    only(
        &e,
        label,
        "energy.genset.max_power_kw",
        &["must be finite", "got NaN kW"],
    );
    let label = "broken/energy-threshold.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"truck_6x6\"\n[energy.brake_resistor]\nthreshold_voltage_v = 950\n",
        ),
    );
    only(
        &e,
        label,
        "energy.brake_resistor.threshold_voltage_v",
        &[
            "between the DC link's nominal and maximum voltage",
            "dc_link.nominal_voltage_v = 750 V, dc_link.max_voltage_v = 900 V",
            "got 950 V",
        ],
    );
}

#[test]
fn storage_kind_and_its_keys() {
    let label = "broken/energy-storage-kind.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"truck_6x6\"\n[energy.storage]\nkind = \"supercapacitor\"\n",
        ),
    );
    only(
        &e,
        label,
        "energy.storage.kind",
        &[
            "'supercapacitor' is not a storage kind",
            "\"battery\", \"supercap\" or \"none\"",
        ],
    );

    // The preset has no storage: the kind is needed, and then every key of it.
    let label = "broken/energy-storage-no-kind.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"truck_6x6\"\n[energy.storage]\ncapacitance_f = 20\n",
        ),
    );
    only(
        &e,
        label,
        "energy.storage.kind",
        &["required", "preset 'truck_6x6' has no storage"],
    );
    let label = "broken/energy-storage-keys.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"truck_6x6_hybrid\"\n[energy.storage]\nkind = \"battery\"\n\
             capacity_ah = 60\nesr_ohm = 0.05\n",
        ),
    );
    named(
        &e,
        label,
        "energy.storage.esr_ohm",
        &[
            "belongs to kind = \"supercap\"",
            "a battery is described by",
        ],
    );
    named(
        &e,
        label,
        "energy.storage.ocv_empty_v",
        &[
            "required",
            "a battery replaces the supercap of preset 'truck_6x6_hybrid'",
            "give every battery key",
        ],
    );

    let label = "broken/energy-storage-none.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"truck_6x6_hybrid\"\n[energy.storage]\nkind = \"none\"\n\
             max_power_kw = 100\n",
        ),
    );
    only(
        &e,
        label,
        "energy.storage.max_power_kw",
        &["kind = \"none\" means no storage"],
    );
}

#[test]
fn misspelt_energy_keys_get_a_suggestion() {
    for (label, section, key, words) in [
        (
            "broken/energy-max-power-w.toml",
            "[energy.genset]\nmax_power_w = 100000",
            "energy.genset.max_power_w",
            &[
                "unknown field",
                "did you mean `max_power_kw`?",
                "give the value in kW",
            ][..],
        ),
        (
            "broken/energy-capacitance-f.toml",
            "[energy.dc_link]\ncapacitance_f = 0.006",
            "energy.dc_link.capacitance_f",
            &["did you mean `capacitance_mf`?", "give the value in mF"][..],
        ),
        (
            "broken/energy-bsfc.toml",
            "[energy.genset]\nbsfc_g_per_kw = 200",
            "energy.genset.bsfc_g_per_kw",
            &["did you mean `bsfc_g_per_kwh`?"][..],
        ),
        (
            "broken/energy-threshold-key.toml",
            "[energy.brake_resistor]\nthreshold_voltage = 800",
            "energy.brake_resistor.threshold_voltage",
            &["did you mean `threshold_voltage_v`?", "give the value in V"][..],
        ),
        (
            "broken/energy-section.toml",
            "[energy.genset]\nmax_power_kw = 100\n[energy.dclink]\ncapacitance_mf = 6",
            "energy.dclink",
            &["did you mean `dc_link`?"][..],
        ),
        (
            "broken/energy-top-key.toml",
            "dispatch_mode = \"open_loop\"",
            "energy.dispatch_mode",
            &["unknown field", "dispatch"][..],
        ),
    ] {
        let text = rig_text(
            "",
            &format!("[energy]\npreset = \"truck_6x6\"\n{section}\n"),
        );
        let e = refused(label, &text);
        let e = named(&e, label, key, words);
        assert!(e.position.is_some(), "{e}");
    }

    let label = "broken/energy-dispatch.toml";
    let e = refused(
        label,
        &rig_text(
            "",
            "[energy]\npreset = \"truck_6x6\"\ndispatch = \"openloop\"",
        ),
    );
    only(
        &e,
        label,
        "energy.dispatch",
        &[
            "'openloop' is not a dispatch mode",
            "did you mean 'open_loop'?",
        ],
    );
}

#[test]
fn virtual_unit_refuses_dyno_keys() {
    let label = "broken/virtual-dyno.toml";
    let e = refused(label, &rig_text("[unit.dyno]\ntorque_max_nm = 4000.0", ""));
    only(
        &e,
        label,
        "unit[0].dyno.torque_max_nm",
        &["no stand and no dynamometer", "remove [unit.dyno]"],
    );
    // Even one that would be wrong for a stand is reported once, as refused.
    let label = "broken/virtual-dyno-mode.toml";
    let e = refused(label, &rig_text("[unit.dyno]\nmode = \"position\"", ""));
    only(
        &e,
        label,
        "unit[0].dyno.mode",
        &["no stand and no dynamometer"],
    );
}

#[test]
fn virtual_unit_refuses_host() {
    let label = "broken/virtual-host.toml";
    let text = rig_text(
        "host = \"stand-b\"",
        "[[host]]\nname = \"stand-b\"\nlisten = [\"tcp/10.0.0.2:7447\"]",
    );
    // Only the unit's key: no "say which host the plant runs on" for a unit that runs in it.
    let e = refused(label, &text);
    only(
        &e,
        label,
        "unit[0].host",
        &[
            "runs inside the plant, on the plant's host",
            "remove `host`",
        ],
    );
}

#[test]
fn virtual_unit_refuses_watchdog() {
    let label = "broken/virtual-watchdog.toml";
    let e = refused(label, &rig_text("watchdog_s = 0.2", ""));
    only(
        &e,
        label,
        "unit[0].watchdog_s",
        &[
            "no process that could lose the plant",
            "remove `watchdog_s`",
        ],
    );
}

#[test]
fn virtual_unit_refuses_every_process_and_link_key() {
    for (line, key, words) in [
        (
            "rotor_inertia_kgm2 = 1.5",
            "rotor_inertia_kgm2",
            &["rotor inertia is `inertia_kgm2`"][..],
        ),
        (
            "wake = \"busy_poll\"",
            "wake",
            &["no process of its own"][..],
        ),
        (
            "cpu = 1",
            "cpu",
            &["no process of its own", "plant_cpu"][..],
        ),
        (
            "fifo_priority = 120",
            "fifo_priority",
            &["no process of its own"][..],
        ),
        (
            "safe_ramp_radps2 = 100",
            "safe_ramp_radps2",
            &["no dyno to ramp down"][..],
        ),
        (
            "latency_budget_ticks = 2",
            "latency_budget_ticks",
            &["never late and never stale"][..],
        ),
        (
            "stale_feedback_ticks = 0",
            "stale_feedback_ticks",
            &["never late and never stale"][..],
        ),
        (
            "[unit.can]\ninterface = \"sim\"\ndbc = \"builtin:hilrig-stand\"\n\
             dyno_speed_setpoint = { message = \"DynoCommand\", signal = \"SpeedSetpoint\" }\n\
             dyno_mode = { message = \"DynoCommand\", signal = \"Mode\" }\n\
             dyno_mode_speed_value = 1\ndyno_mode_torque_value = 2\n\
             pu_torque_request = { message = \"PuCommand\", signal = \"TorqueRequest\" }\n\
             torque_sensor = { message = \"ShaftMeasurement\", signal = \"Torque\" }\n\
             shaft_speed = { message = \"ShaftMeasurement\", signal = \"Speed\" }",
            "can",
            &["no stand to reach over CAN"][..],
        ),
    ] {
        let label = format!("broken/virtual-{key}.toml");
        let e = refused(&label, &rig_text(line, ""));
        only(&e, &label, &format!("unit[0].{key}"), words);
    }
}
