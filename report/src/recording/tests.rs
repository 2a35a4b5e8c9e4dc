//! Reading recordings back: tables, units, truncated and damaged files.

use super::*;

#[test]
fn units_come_from_the_suffix() {
    assert_eq!(unit_of("speed_mps"), Some(("speed", "m/s")));
    assert_eq!(unit_of("accel_mps2"), Some(("accel", "m/s²")));
    assert_eq!(
        unit_of("shaft_speed_setpoint_radps"),
        Some(("shaft_speed_setpoint", "rad/s"))
    );
    assert_eq!(unit_of("shaft_torque_nm"), Some(("shaft_torque", "N·m")));
    assert_eq!(unit_of("fz_n"), Some(("fz", "N")));
    assert_eq!(unit_of("time_s"), Some(("time", "s")));
    assert_eq!(unit_of("compute_max_ns"), Some(("compute_max", "ns")));
    assert_eq!(
        unit_of("dyno_energy_absorbed_j"),
        Some(("dyno_energy_absorbed", "J"))
    );
    assert_eq!(unit_of("distance_m"), Some(("distance", "m")));
    assert_eq!(unit_of("pedal"), None);
    assert_eq!(unit_of("deadline_misses"), None);
    assert_eq!(unit_of("_s"), None);
    assert_eq!(unit_of("dc_link_voltage_v"), Some(("dc_link_voltage", "V")));
    assert_eq!(unit_of("storage_soc"), None);
}

#[test]
fn array_elements_have_the_array_unit() {
    let unit = |c: &str| column_unit(c).map(|(stem, u)| (stem.into_owned(), u));
    assert_eq!(unit("unit_power_w_3"), Some(("unit_power_3".into(), "W")));
    assert_eq!(unit("unit_power_w_12"), Some(("unit_power_12".into(), "W")));
    assert_eq!(unit("speed_mps"), Some(("speed".into(), "m/s")));
    assert_eq!(unit("area_m2"), Some(("area".into(), "m²")));
    assert_eq!(unit("late_feedback_3"), None);
    assert_eq!(unit("unit_power_w_"), None);
    assert_eq!(unit("w_3"), None);
    assert_eq!(unit("motoring_scale"), None);
}

#[test]
fn floats_read_back_bit_for_bit() {
    // The logger prints shortest round-trip floats; each must parse to the very same f64.
    let mut x = 0.1234567890123_f64;
    for i in 0..20_000 {
        x = x * 1.000_123_456_7 + (i as f64) * 1e-7 - 0.5e-3;
        let text = format!("{{\"v\":{x}}}");
        let mut fields = Vec::new();
        let mut de = serde_json::Deserializer::from_str(&text);
        ObjectSeed { out: &mut fields }
            .deserialize(&mut de)
            .unwrap();
        assert_eq!(fields[0].1, Field::Number(x), "{text}");
    }
}

#[test]
fn schema_order_is_kept() {
    let schema = br#"{"type":"object","properties":{"tick":{"type":"integer","description":"plant tick"},"b_m":{"type":["number","null"],"description":"m"},"a":{"type":"array"},"reason":{"type":"string","description":""}}}"#;
    let fields = schema_fields(schema);
    assert_eq!(
        fields,
        vec![
            ("tick".to_string(), "plant tick".to_string(), false),
            ("b_m".to_string(), "m".to_string(), false),
            ("reason".to_string(), String::new(), true),
        ]
    );
    assert!(schema_fields(b"not json").is_empty());
    assert!(schema_fields(b"[1,2]").is_empty());
}

#[test]
fn rows_keep_order_nulls_arrays_and_missing_fields() {
    let mut t = Table::new("/x", "");
    for (time, text) in [
        (1u64, r#"{"b":1,"a_s":null,"arr":[1,2],"why":"x,y"}"#),
        (2, r#"{"a_s":2.5,"new":7}"#),
    ] {
        let mut fields = Vec::new();
        let mut de = serde_json::Deserializer::from_str(text);
        ObjectSeed { out: &mut fields }
            .deserialize(&mut de)
            .unwrap();
        t.push_row(time, &fields);
    }
    let names: Vec<&str> = t.columns.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["b", "a_s", "arr_0", "arr_1", "why", "new"]);
    assert_eq!(t.numbers("b").unwrap()[0], 1.0);
    assert!(t.numbers("b").unwrap()[1].is_nan());
    assert!(t.numbers("a_s").unwrap()[0].is_nan());
    assert_eq!(t.numbers("a_s").unwrap()[1], 2.5);
    assert_eq!(t.numbers("arr_1").unwrap()[0], 2.0);
    assert!(t.numbers("new").unwrap()[0].is_nan());
    assert_eq!(t.column("a_s").unwrap().unit, Some("s"));
    match &t.column("why").unwrap().values {
        Values::Text(v) => assert_eq!(v, &["x,y".to_string(), String::new()]),
        other => panic!("{other:?}"),
    }
    assert_eq!(t.log_time_ns, [1, 2]);
}

#[test]
fn foreign_and_broken_files_are_refused_with_the_reason() {
    let p = Path::new("x.mcap");
    let e = Recording::from_bytes(p, b"").unwrap_err().to_string();
    assert!(e.contains("'x.mcap'") && e.contains("empty"), "{e}");
    let e = Recording::from_bytes(p, b"hello world, not mcap")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not an MCAP file"), "{e}");
    // Just the magic: MCAP, but nothing in it.
    let e = Recording::from_bytes(p, mcap::MAGIC)
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.mcap"), "{e}");
}
