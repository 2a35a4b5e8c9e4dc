//! How each wire type is recorded: a JSON object per sample and a JSON Schema per topic.
//!
//! JSON with a JSON Schema is an MCAP encoding the Foxglove app plots and every `mcap` reader
//! decodes without extra packages. One macro lists each type's fields once, with their units,
//! and yields both the encoder and the schema, so the two cannot drift apart. Floats print in
//! Rust's shortest round-trip form (deterministic: equal bits, equal text); non-finite values,
//! which JSON cannot carry, are written as `null`.

use hilrig_ipc_schema::{
    AxleCommand, AxleFeedback, FixedStr, PlantEnergy, PlantState, PlantTiming, RigEvent, RigStatus,
};
use std::fmt::Write;

/// A value that can be written as a JSON field.
pub trait JsonField {
    /// JSON Schema type word.
    const JSON_TYPE: &'static str;
    /// Appends the value.
    fn write_json(&self, out: &mut String);
}

impl JsonField for f64 {
    const JSON_TYPE: &'static str = "[\"number\", \"null\"]";
    fn write_json(&self, out: &mut String) {
        if self.is_finite() {
            // The shortest text that reads back to the same bits (like `{}`, 2–3× faster).
            out.push_str(ryu::Buffer::new().format_finite(*self));
        } else {
            out.push_str("null");
        }
    }
}

impl JsonField for u64 {
    const JSON_TYPE: &'static str = "\"integer\"";
    fn write_json(&self, out: &mut String) {
        out.push_str(itoa::Buffer::new().format(*self));
    }
}

impl JsonField for u32 {
    const JSON_TYPE: &'static str = "\"integer\"";
    fn write_json(&self, out: &mut String) {
        out.push_str(itoa::Buffer::new().format(*self));
    }
}

impl<const N: usize> JsonField for [u64; N] {
    const JSON_TYPE: &'static str = "\"array\"";
    fn write_json(&self, out: &mut String) {
        out.push('[');
        for (i, v) in self.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            out.push_str(itoa::Buffer::new().format(*v));
        }
        out.push(']');
    }
}

/// A fixed array of floats (per-unit powers of [`PlantEnergy`]): a JSON array of every element,
/// index = position, each written as a single `f64` is (shortest round-trip text, `null` for a
/// non-finite value, so the array keeps its length and every element its index).
impl<const N: usize> JsonField for [f64; N] {
    const JSON_TYPE: &'static str = "\"array\"";
    fn write_json(&self, out: &mut String) {
        out.push('[');
        for (i, v) in self.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            v.write_json(out);
        }
        out.push(']');
    }
}

impl<const N: usize> JsonField for FixedStr<N> {
    const JSON_TYPE: &'static str = "\"string\"";
    fn write_json(&self, out: &mut String) {
        out.push('"');
        for c in self.as_str().chars() {
            match c {
                '"' => out.push_str("\\\""),
                '\\' => out.push_str("\\\\"),
                c if (c as u32) < 0x20 => {
                    let _ = write!(out, "\\u{:04x}", c as u32);
                }
                c => out.push(c),
            }
        }
        out.push('"');
    }
}

/// A recorded type: its schema name, JSON Schema and JSON encoding.
pub trait Record {
    /// Schema name in the MCAP file.
    const SCHEMA_NAME: &'static str;
    /// JSON Schema text.
    fn json_schema() -> String;
    /// Appends the sample as one JSON object.
    fn write_json(&self, out: &mut String);
    /// Column names with units, for CSV headers.
    fn columns() -> Vec<(&'static str, &'static str)>;
}

macro_rules! record {
    ($ty:ty, $name:literal, [$($field:ident : $unit:literal),* $(,)?]) => {
        impl Record for $ty {
            const SCHEMA_NAME: &'static str = $name;
            fn json_schema() -> String {
                let mut s = String::from("{\"type\":\"object\",\"title\":\"");
                s.push_str($name);
                s.push_str("\",\"properties\":{");
                let mut first = true;
                $(
                    if !first { s.push(','); }
                    first = false;
                    let _ = write!(
                        s,
                        "\"{}\":{{\"type\":{},\"description\":\"{}\"}}",
                        stringify!($field),
                        json_type_of(&<$ty>::default().$field),
                        $unit
                    );
                )*
                let _ = first;
                s.push_str("}}");
                s
            }
            fn write_json(&self, out: &mut String) {
                out.push('{');
                let mut first = true;
                $(
                    if !first { out.push(','); }
                    first = false;
                    out.push('"');
                    out.push_str(stringify!($field));
                    out.push_str("\":");
                    JsonField::write_json(&self.$field, out);
                )*
                let _ = first;
                out.push('}');
            }
            fn columns() -> Vec<(&'static str, &'static str)> {
                vec![$((stringify!($field), $unit)),*]
            }
        }
    };
}

/// The JSON Schema type of a field, from a value of it (lets the macro name field types).
fn json_type_of<T: JsonField>(_: &T) -> &'static str {
    T::JSON_TYPE
}

record!(PlantState, "hilrig.PlantState", [
    tick: "plant tick",
    time_s: "s",
    rig_state: "0 idle, 1 armed, 2 running, 3 stopping, 4 stopped, 5 fault",
    axle_count: "",
    speed_mps: "m/s",
    distance_m: "m",
    accel_mps2: "m/s²",
    grade: "rise/run, positive uphill",
    pedal: "0..1",
    brake: "0..1",
    target_speed_mps: "m/s, from the cycle",
    deadline_misses: "periods",
    late_feedback: "unit answers",
]);

record!(AxleCommand, "hilrig.AxleCommand", [
    tick: "plant tick",
    time_s: "s",
    rig_state: "0 idle, 1 armed, 2 running, 3 stopping, 4 stopped, 5 fault",
    axle_index: "",
    shaft_speed_setpoint_radps: "rad/s",
    shaft_accel_setpoint_radps2: "rad/s²",
    pedal: "0..1",
    regen: "0..1",
    brake: "0..1",
    omega_radps: "rad/s, wheel",
    slip: "transient longitudinal slip",
    fx_n: "N, tyre force on the body, whole axle",
    fz_n: "N, normal load, whole axle",
    brake_torque_nm: "N·m",
    shaft_torque_used_nm: "N·m, torque the plant integrated",
    dyno_torque_setpoint_nm: "N·m, torque mode: load on the shaft, positive absorbing",
    dyno_mode: "0 speed, 1 torque",
    pu_torque_limit_nm: "N·m, symmetric limit on the unit's torque from the DC link's power flow (motoring and regenerating); null = not limited",
]);

record!(AxleFeedback, "hilrig.AxleFeedback", [
    tick_echo: "plant tick answered",
    status: "bits: 1 tracking, 2 watchdog, 4 safe state, 8 fault",
    unit_index: "",
    shaft_speed_radps: "rad/s",
    shaft_torque_nm: "N·m, positive driving",
    shaft_accel_radps2: "rad/s², measured over the tick",
    shaft_speed_setpoint_radps: "rad/s",
    pu_torque_request_nm: "N·m",
    pu_torque_nm: "N·m",
    dyno_torque_nm: "N·m, positive absorbing",
    dyno_energy_absorbed_j: "J",
    dyno_energy_motoring_j: "J",
    pu_electrical_power_w: "W, drawn from the supply over the tick, positive drawn, negative returned; null = the unit does not know it",
    consumed_tick: "plant tick whose step used this answer (> tick_echo + 1: reused late)",
]);

record!(PlantTiming, "hilrig.PlantTiming", [
    tick: "plant tick",
    time_s: "s",
    deadline_misses: "periods missed so far",
    late_feedback: "late answers so far, per unit index",
    wake_lateness_max_ns: "ns",
    compute_max_ns: "ns",
    round_trip_max_ns: "ns",
]);

record!(PlantEnergy, "hilrig.PlantEnergy", [
    tick: "plant tick",
    time_s: "s",
    dc_link_voltage_v: "V, DC link",
    genset_command_w: "W, the genset's power command",
    genset_power_w: "W, electrical power the genset delivered to the link, mean over the tick",
    fuel_power_w: "W, fuel power burnt (lower heating value), mean over the tick",
    storage_power_w: "W, at the storage terminals, positive discharging into the link; 0 without storage",
    storage_soc: "0..1, storage state of charge; null without storage",
    brake_resistor_power_w: "W, dissipated in the brake resistor, mean over the tick",
    units_power_w: "W, net electrical power of all units, positive drawn from the link",
    unit_power_w: "W per unit index, positive drawn from the link",
    motoring_scale: "0..1, share of their demand the motoring units may draw next tick (1 = not limited)",
    generating_scale: "0..1, share of their demand the regenerating units may return next tick (1 = not limited)",
    fuel_j: "J, fuel energy burnt so far",
    delivered_j: "J, energy delivered to the units so far",
    recuperated_j: "J, energy the units returned so far",
    stored_j: "J, change of stored energy (DC link and storage) so far",
    dissipated_j: "J, genset, storage and brake-resistor losses so far",
    unserved_j: "J, energy the units drew from an empty link so far (0 unless it collapsed)",
]);

record!(RigStatus, "hilrig.RigStatus", [
    state: "0 idle, 1 armed, 2 running, 3 stopping, 4 stopped, 5 fault",
    fault_count: "",
    tick: "plant tick",
    time_s: "s",
    reason: "",
]);

record!(RigEvent, "hilrig.RigEvent", [
    tick: "plant tick",
    time_s: "s",
    kind: "1 limit warn, 2 limit shutdown, 3 answer rejected, 4 unit lost, 5 unit ended, 6 stop request, 7 stop timeout, 8 overrun",
    reaction: "0 warn, 1 controlled stop, 2 torque-off",
    unit_index: "unit index, 4294967295 for none",
    value: "the channel's value, in its unit",
    threshold: "the level crossed, in the channel's unit",
    channel: "channel name",
    reason: "",
]);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_is_valid_and_has_every_field() {
        let state = PlantState {
            tick: 7,
            speed_mps: 1.5,
            accel_mps2: f64::NAN,
            ..Default::default()
        };
        let out = assert_complete(&state);
        assert!(out.starts_with("{\"tick\":7,"));
        assert!(out.contains("\"speed_mps\":1.5"));
        assert!(out.contains("\"accel_mps2\":null"));
    }

    /// Every field of `T`'s record list is in its schema and in an encoded sample.
    fn assert_complete<T: Record>(sample: &T) -> String {
        let mut out = String::new();
        sample.write_json(&mut out);
        serde_json::from_str::<serde_json::Value>(&out).expect("valid JSON");
        let schema = T::json_schema();
        serde_json::from_str::<serde_json::Value>(&schema).expect("valid JSON Schema");
        for (name, _) in T::columns() {
            assert!(
                schema.contains(&format!("\"{name}\"")),
                "{name} not in schema"
            );
            assert!(
                out.contains(&format!("\"{name}\":")),
                "{name} not in sample"
            );
        }
        out
    }

    #[test]
    fn energy_is_recorded_with_every_field_and_null_for_non_finite() {
        let mut unit_power_w = [0.0; hilrig_ipc_schema::MAX_AXLES];
        unit_power_w[0] = 1500.5;
        unit_power_w[1] = -250.0;
        unit_power_w[2] = f64::NAN;
        let energy = PlantEnergy {
            tick: 9,
            time_s: 0.01,
            dc_link_voltage_v: 650.0,
            storage_soc: f64::NAN,
            unit_power_w,
            fuel_j: 1.0e6,
            ..Default::default()
        };
        let out = assert_complete(&energy);
        assert!(out.starts_with("{\"tick\":9,\"time_s\":0.01,"), "{out}");
        assert!(out.contains("\"dc_link_voltage_v\":650.0"), "{out}");
        assert!(out.contains("\"storage_soc\":null"), "{out}");
        assert!(
            out.contains("\"unit_power_w\":[1500.5,-250.0,null,0.0,0.0,0.0,0.0,0.0]"),
            "{out}"
        );
        assert!(out.contains("\"fuel_j\":1000000.0"), "{out}");
        assert_eq!(PlantEnergy::SCHEMA_NAME, "hilrig.PlantEnergy");
        let schema: serde_json::Value = serde_json::from_str(&PlantEnergy::json_schema()).unwrap();
        assert_eq!(schema["properties"]["unit_power_w"]["type"], "array");
        assert_eq!(
            schema["properties"]["dc_link_voltage_v"]["type"],
            serde_json::json!(["number", "null"])
        );
        // Every field of the wire type is recorded, in declaration order: the pattern names
        // them all (a field added to the struct fails to compile here until it is listed).
        let PlantEnergy {
            tick: _,
            time_s: _,
            dc_link_voltage_v: _,
            genset_command_w: _,
            genset_power_w: _,
            fuel_power_w: _,
            storage_power_w: _,
            storage_soc: _,
            brake_resistor_power_w: _,
            units_power_w: _,
            unit_power_w: _,
            motoring_scale: _,
            generating_scale: _,
            fuel_j: _,
            delivered_j: _,
            recuperated_j: _,
            stored_j: _,
            dissipated_j: _,
            unserved_j: _,
        } = energy;
        let wire = [
            "tick",
            "time_s",
            "dc_link_voltage_v",
            "genset_command_w",
            "genset_power_w",
            "fuel_power_w",
            "storage_power_w",
            "storage_soc",
            "brake_resistor_power_w",
            "units_power_w",
            "unit_power_w",
            "motoring_scale",
            "generating_scale",
            "fuel_j",
            "delivered_j",
            "recuperated_j",
            "stored_j",
            "dissipated_j",
            "unserved_j",
        ];
        let recorded: Vec<&str> = PlantEnergy::columns().iter().map(|(n, _)| *n).collect();
        assert_eq!(recorded, wire);
    }

    #[test]
    fn torque_limit_and_electrical_power_record_their_defaults_as_null() {
        // Not limited (+∞) and not known (NaN): both `null`, the logger's non-finite.
        let out = assert_complete(&AxleCommand::default());
        assert!(out.ends_with(",\"pu_torque_limit_nm\":null}"), "{out}");
        let out = assert_complete(&AxleCommand {
            pu_torque_limit_nm: 812.5,
            ..Default::default()
        });
        assert!(out.contains("\"pu_torque_limit_nm\":812.5"), "{out}");
        let out = assert_complete(&AxleFeedback::default());
        assert!(out.contains("\"pu_electrical_power_w\":null,"), "{out}");
        let out = assert_complete(&AxleFeedback {
            pu_electrical_power_w: -3200.0,
            ..Default::default()
        });
        assert!(out.contains("\"pu_electrical_power_w\":-3200.0,"), "{out}");
        for (name, unit) in AxleCommand::columns()
            .into_iter()
            .chain(AxleFeedback::columns())
        {
            if name.starts_with("pu_") {
                assert!(!unit.is_empty(), "{name} has no unit");
            }
        }
    }

    #[test]
    fn strings_are_escaped() {
        let mut out = String::new();
        FixedStr::<16>::new_truncated("a\"b\\c\n").write_json(&mut out);
        assert_eq!(out, "\"a\\\"b\\\\c\\u000a\"");
    }
}
