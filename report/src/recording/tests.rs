//! Reading recordings back: tables, units, truncated and damaged files.

use super::*;
use hilrig_ipc_schema::recording::{fields, meta, topic};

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

/// A recording of `n` plant states in chunks of `chunk_bytes`, and the offsets of its chunks.
fn chunked(n: usize, chunk_bytes: u64) -> (Vec<u8>, Vec<usize>) {
    use crate::testing::{TestRecording, ns};
    use hilrig_ipc_schema::PlantState;
    let mut w = TestRecording::new(chunk_bytes);
    let f = fields::PLANT_STATE;
    w.metadata(meta::RUN, &[(meta::RIG, "chunks"), (meta::RATE_HZ, "1000")]);
    w.channel(topic::PLANT_STATE, &[f.tick, f.speed_mps]);
    for k in 0..n {
        let state = PlantState {
            tick: k as u64,
            speed_mps: (k as f64).sqrt(),
            ..Default::default()
        };
        let at = ns((k + 1) as f64 * 1e-3);
        w.sample(topic::PLANT_STATE, at, &state, &[f.tick, f.speed_mps]);
    }
    let bytes = w.finish();
    let chunks = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .scan(mcap::MAGIC.len(), |pos, r| {
            let at = *pos;
            let r = r.unwrap();
            *pos += 9 + record_length(&bytes, at);
            Some((at, r))
        })
        .filter(|(_, r)| matches!(r, mcap::records::Record::Chunk { .. }))
        .map(|(at, _)| at)
        .collect();
    (bytes, chunks)
}

fn record_length(bytes: &[u8], at: usize) -> usize {
    u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize
}

fn strict(bytes: &[u8]) -> Result<Recording, OpenError> {
    Recording::from_bytes(Path::new("d.mcap"), bytes)
}

fn salvage(bytes: &[u8]) -> Recording {
    Recording::from_bytes_with(Path::new("d.mcap"), bytes, ReadMode::Salvage).unwrap()
}

fn corrupt_at(bytes: &[u8]) -> (u64, String) {
    match strict(bytes) {
        Err(OpenError::Corrupt {
            at_byte, reason, ..
        }) => (at_byte, reason),
        other => panic!("not refused as corrupt: {:?}", other.map(|r| r.end)),
    }
}

#[test]
fn a_whole_file_is_complete_and_every_cut_of_it_truncated() {
    let (bytes, chunks) = chunked(3000, 4096);
    assert!(chunks.len() > 5, "{} chunks", chunks.len());
    assert_eq!(strict(&bytes).unwrap().end, FileEnd::Complete);
    let mut truncated = 0;
    for len in (0..bytes.len()).step_by(97).chain([bytes.len() - 1]) {
        match strict(&bytes[..len]) {
            Ok(rec) => {
                let FileEnd::Truncated { at_byte, .. } = rec.end else {
                    panic!("cut at {len}: {:?}", rec.end)
                };
                assert!(at_byte <= len as u64);
                if let Some(ticks) = rec
                    .table(topic::PLANT_STATE)
                    .and_then(|t| t.numbers("tick"))
                {
                    assert!(ticks.iter().enumerate().all(|(i, &t)| t == i as f64));
                }
                truncated += 1;
            }
            Err(e @ OpenError::Corrupt { .. }) => panic!("cut at {len}: {e}"),
            Err(_) => assert!(len < chunks[0] + 64, "cut at {len} refused"),
        }
    }
    assert!(truncated > 100, "{truncated}");
}

#[test]
fn a_damaged_chunk_is_refused_at_its_offset_and_skipped_by_salvage() {
    let (mut bytes, chunks) = chunked(3000, 4096);
    let whole = strict(&bytes).unwrap();
    let at = chunks[chunks.len() / 2];
    // A byte of the compressed data (past the chunk's header) flipped.
    bytes[at + 9 + 60] ^= 0x5a;
    let (offset, reason) = corrupt_at(&bytes);
    assert_eq!(offset, at as u64, "{reason}");
    assert!(reason.starts_with("a chunk"), "{reason}");
    let rec = salvage(&bytes);
    assert!(matches!(&rec.end, FileEnd::Corrupt(d) if d.at_byte == at as u64));
    assert_eq!(rec.skipped.regions, 1);
    assert_eq!(rec.skipped.bytes, 9 + record_length(&bytes, at) as u64);
    let (all, read) = (whole.message_count(), rec.message_count());
    assert!(read < all && read > all * 3 / 4, "{read} of {all}");
    // The intact prefix ends before the skipped chunk; the rest follows after it.
    let state = rec.table(topic::PLANT_STATE).unwrap();
    let ticks = state.numbers("tick").unwrap();
    let intact = state.intact_len();
    assert!(
        ticks[..intact]
            .iter()
            .enumerate()
            .all(|(i, &t)| t == i as f64)
    );
    assert!(ticks[intact] > intact as f64);
    let prefix = rec.clone().into_intact_prefix();
    assert_eq!(prefix.table(topic::PLANT_STATE).unwrap().len(), intact);
    let summary = rec.end_summary().unwrap();
    assert!(
        summary.contains(&format!("corrupt from byte {at}")) && summary.contains("ticks missing"),
        "{summary}"
    );
}

#[test]
fn damaged_framing_is_corrupt_not_truncated_and_salvage_resyncs() {
    let (bytes, chunks) = chunked(3000, 4096);
    let at = chunks[2];
    // The chunk's record length made huge: not a torn tail, the file goes on and has its end.
    let mut long = bytes.clone();
    long[at + 8] ^= 0x40;
    assert_eq!(corrupt_at(&long).0, at as u64);
    // An impossible opcode.
    let mut opcode = bytes.clone();
    opcode[at] = 0x33;
    let (offset, reason) = corrupt_at(&opcode);
    assert_eq!(offset, at as u64);
    assert!(reason.contains("opcode 0x33"), "{reason}");
    let rec = salvage(&opcode);
    assert_eq!(rec.skipped.regions, 1);
    let next = chunks[3];
    assert_eq!(rec.skipped.bytes, (next - at) as u64);
    // Without its end, the same huge length reads as a torn tail only if the chunk's header
    // agrees with it: here it does not.
    let cut = &long[..bytes.len() - 200];
    assert_eq!(corrupt_at(cut).0, at as u64);
}

#[test]
fn damage_outside_chunks_is_caught_by_the_section_crcs() {
    let (bytes, chunks) = chunked(500, 4096);
    // The metadata record (before the first chunk) is covered by the data section's CRC only.
    let needle = b"chunks";
    let meta_at = bytes
        .windows(needle.len())
        .position(|w| w == needle)
        .unwrap();
    assert!(meta_at < chunks[0]);
    let mut renamed = bytes.clone();
    renamed[meta_at] = b'C';
    let (_, reason) = corrupt_at(&renamed);
    assert!(reason.contains("data section's CRC"), "{reason}");
    // The summary section, and the end magic.
    let mut summary = bytes.clone();
    let n = summary.len();
    summary[n - 8 - 29 - 10] ^= 1;
    assert!(corrupt_at(&summary).1.contains("summary CRC"));
    let mut magic = bytes.clone();
    magic[n - 1] ^= 1;
    assert!(corrupt_at(&magic).1.contains("end magic"));
    // The file cut inside its end magic: truncated, with every message.
    let rec = strict(&bytes[..n - 3]).unwrap();
    assert!(
        matches!(rec.end, FileEnd::Truncated { .. }),
        "{:?}",
        rec.end
    );
    assert_eq!(rec.message_count(), 500);
}
