use super::*;
use crate::{AxleCommand, AxleFeedback, MAX_AXLES, PlantEnergy, PlantState};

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

/// Every field of `T`'s table is in its schema and in an encoded sample.
fn assert_complete<T: Recorded>(sample: &T) -> String {
    let mut out = String::new();
    json::write(sample, &mut out);
    serde_json::from_str::<serde_json::Value>(&out).expect("valid JSON");
    let schema = json::schema::<T>();
    serde_json::from_str::<serde_json::Value>(&schema).expect("valid JSON Schema");
    for field in T::FIELDS {
        let name = field.name;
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

/// Every field of [`PlantEnergy`] is recorded, in declaration order: the table says so at
/// compile time (`fields.rs`: each field listed or skipped, offsets increasing), and it skips
/// none of this type's.
#[test]
fn energy_is_recorded_with_every_field_and_null_for_non_finite() {
    let mut unit_power_w = [0.0; MAX_AXLES];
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
    let schema: serde_json::Value = serde_json::from_str(&json::schema::<PlantEnergy>()).unwrap();
    assert_eq!(schema["properties"]["unit_power_w"]["type"], "array");
    assert_eq!(
        schema["properties"]["dc_link_voltage_v"]["type"],
        serde_json::json!(["number", "null"])
    );
    let properties = schema["properties"].as_object().unwrap();
    assert_eq!(properties.len(), PlantEnergy::FIELDS.len());
}

#[test]
fn torque_limit_and_electrical_power_record_their_defaults_as_null() {
    // Not limited (+∞) and not known (NaN): both `null`, the recording's non-finite.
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
    let names_and_units = AxleCommand::FIELDS
        .iter()
        .map(|f| (f.name, f.description))
        .chain(AxleFeedback::FIELDS.iter().map(|f| (f.name, f.description)));
    for (name, unit) in names_and_units {
        if name.starts_with("pu_") {
            assert!(!unit.is_empty(), "{name} has no unit");
        }
    }
}

#[test]
fn strings_are_escaped() {
    let mut out = String::new();
    json::write_text(
        FixedStr::<16>::new_truncated("a\"b\\c\n").as_str(),
        &mut out,
    );
    assert_eq!(out, "\"a\\\"b\\\\c\\u000a\"");
}

#[test]
fn a_partial_message_and_its_schema_list_the_same_fields() {
    let f = fields::PLANT_STATE;
    let state = PlantState {
        tick: 3,
        speed_mps: 2.0,
        ..Default::default()
    };
    let mut out = String::new();
    json::write_fields(&state, &[f.tick, f.speed_mps], &mut out);
    assert_eq!(out, "{\"tick\":3,\"speed_mps\":2.0}");
    assert_eq!(
        json::schema_of(&[f.tick, f.speed_mps]),
        "{\"type\":\"object\",\"title\":\"hilrig.PlantState\",\"properties\":{\
         \"tick\":{\"type\":\"integer\",\"description\":\"plant tick\"},\
         \"speed_mps\":{\"type\":[\"number\", \"null\"],\"description\":\"m/s\"}}}"
    );
    assert_eq!(f.speed_mps.number(&state), Some(2.0));
    assert_eq!(f.tick.number(&state), Some(3.0));
}

#[test]
fn topics_and_axles_read_back() {
    assert_eq!(
        topic::command_axle(&topic::axle_command("front")),
        Some("front")
    );
    assert_eq!(topic::command_axle(&topic::axle_feedback("front")), None);
    assert!(topic::is_feedback(&topic::axle_feedback("rear")));
    assert!(!topic::is_feedback(topic::PLANT_STATE));
    let text = meta::axles_text([("front", "fu"), ("rear", "")]);
    assert_eq!(text, "front:fu,rear:");
    assert_eq!(
        meta::parse_axles(&text),
        [("front", Some("fu")), ("rear", None)]
    );
    assert_eq!(
        meta::parse_axles(" a : b ,, c"),
        [("a", Some("b")), ("c", None)]
    );
}

#[test]
fn the_session_id_is_never_in_a_sample() {
    // Two runs differ in their session id only: their samples must be the same bytes.
    let sample = |session_id: u64| {
        let mut out = String::new();
        json::write(
            &AxleCommand {
                session_id,
                ..Default::default()
            },
            &mut out,
        );
        json::write(
            &AxleFeedback {
                session_id,
                ..Default::default()
            },
            &mut out,
        );
        out
    };
    assert_eq!(sample(1), sample(u64::MAX));
    assert!(!sample(7).contains("session"));
}
