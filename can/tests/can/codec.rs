//! Signal codec against the example DBC: exact bit placement (Intel and Motorola), round trips
//! over every signal's whole range, and rejection of bad frames.

use crate::common;

use common::{neutral_values, stand_db};
use hilrig_can::{BitOrder, CanFrame, CanId, Database, FrameError};

fn msg(db: &Database, name: &str) -> usize {
    db.message_index(name).expect(name)
}

fn encode_one(db: &Database, message: &str, signal: &str, value: f64) -> CanFrame {
    let m = msg(db, message);
    let mut values = neutral_values(db, m);
    let s = db.messages()[m].signal_index(signal).expect(signal);
    values[s] = value;
    db.encode(m, &values).expect("encodes")
}

#[test]
fn example_dbc_has_every_kind_of_signal() {
    let db = stand_db();
    assert_eq!(db.messages().len(), 6);
    let all: Vec<_> = db.messages().iter().flat_map(|m| m.signals()).collect();
    assert!(
        all.iter()
            .any(|s| s.bit_order() == BitOrder::Intel && s.is_signed())
    );
    assert!(
        all.iter()
            .any(|s| s.bit_order() == BitOrder::Motorola && s.is_signed())
    );
    assert!(
        all.iter()
            .any(|s| s.bit_order() == BitOrder::Motorola && !s.is_signed())
    );
    assert!(all.iter().any(|s| s.offset() != 0.0));
    assert!(db.messages().iter().any(|m| m.id().is_extended()));
    let diag = &db.messages()[msg(&db, "FLANGE_DIAG")];
    assert_eq!(diag.id(), CanId::Extended(0x18FF_1020));
    assert_eq!(diag.size_bytes(), 3);
}

/// Byte patterns worked out by hand from the DBC, independent of the codec's own arithmetic.
#[test]
fn bit_placement_matches_hand_computed_bytes() {
    let db = stand_db();
    // Intel signed 16 bit at bit 16, 0.5 rpm/bit: 1000 rpm → raw 2000 = 0x07D0.
    let f = encode_one(&db, "DYNO_CMD", "DynoSpeedSetpoint", 1000.0);
    assert_eq!(&f.data()[2..4], &[0xD0, 0x07]);
    let f = encode_one(&db, "DYNO_CMD", "DynoSpeedSetpoint", -1.0);
    assert_eq!(&f.data()[2..4], &[0xFE, 0xFF]);
    // Motorola signed 16 bit from bit 7: 100 Nm → raw 1000 = 0x03E8, MSB first.
    let f = encode_one(&db, "INV_CMD", "InvTorqueRequest", 100.0);
    assert_eq!(f.data(), &[0x03, 0xE8, 0x00, 0x00]);
    let f = encode_one(&db, "INV_CMD", "InvTorqueRequest", -0.1);
    assert_eq!(&f.data()[..2], &[0xFF, 0xFF]);
    // Motorola 4 bit from bit 19 = byte 2, bits 3..0; 1 bit at 31 = byte 3 bit 7.
    let f = encode_one(&db, "INV_CMD", "InvCmdCounter", 5.0);
    assert_eq!(f.data()[2], 0x05);
    let f = encode_one(&db, "INV_CMD", "InvEnable", 1.0);
    assert_eq!(f.data()[3], 0x80);
    // Motorola 12 bit across bytes 4–5: 400.75 V → raw 1603 = 0x643.
    let f = encode_one(&db, "INV_STATUS", "InvDcVoltage", 400.75);
    assert_eq!(&f.data()[4..6], &[0x64, 0x30]);
    // Motorola 8 bit from bit 43: byte 5 low nibble, byte 6 high nibble.
    let f = encode_one(&db, "INV_STATUS", "InvFaultBits", f64::from(0xA5));
    assert_eq!(f.data()[5] & 0x0F, 0x0A);
    assert_eq!(f.data()[6] & 0xF0, 0x50);
    // Intel signed 24 bit: −1 Nm at 0.001 → raw −1000 = 0xFFFC18.
    let f = encode_one(&db, "FLANGE_DATA", "FlangeTorque", -1.0);
    assert_eq!(&f.data()[..3], &[0x18, 0xFC, 0xFF]);
    // Intel unsigned with offset −8000 rpm at 0.25: 0 rpm → raw 32000 = 0x7D00.
    assert_eq!(&f.data()[3..5], &[0x00, 0x7D]);
    assert_eq!(f.len(), 6);
}

/// Every signal of the example DBC: each raw step inside the range (all of them for signals up
/// to 16 bits, 4097 evenly spread ones above) encodes and decodes back exactly, and in-between
/// values come back within half a step.
#[test]
fn every_signal_round_trips_across_its_range() {
    let db = stand_db();
    let mut checked = 0u64;
    for (mi, m) in db.messages().iter().enumerate() {
        for (si, s) in m.signals().iter().enumerate() {
            let raw_lo = ((s.min() - s.offset()) / s.factor()).ceil();
            let raw_hi = ((s.max() - s.offset()) / s.factor()).floor();
            let span = raw_hi - raw_lo;
            let steps = if s.size_bits() <= 16 {
                span as u64
            } else {
                4096
            };
            let mut values = neutral_values(&db, mi);
            for k in 0..=steps {
                let raw = (raw_lo + (span * k as f64 / steps.max(1) as f64)).round();
                let v = raw * s.factor() + s.offset();
                values[si] = v;
                let frame = db
                    .encode(mi, &values)
                    .unwrap_or_else(|e| panic!("{}: {e}", s.name()));
                assert_eq!(s.raw_value(frame.data_padded()), raw, "{} raw", s.name());
                let mut out = [0f64; 64];
                let idx = db
                    .decode(&frame, &mut out)
                    .unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(idx, mi);
                assert_eq!(out[si], v, "{} value", s.name());
                // Other signals untouched by this one.
                for (j, o) in m.signals().iter().enumerate() {
                    if j != si {
                        assert!((out[j] - values[j]).abs() <= o.factor() / 2.0 + 1e-9);
                    }
                }
                // Between steps: within half a step.
                let mid = (v + s.factor() * 0.37).min(s.max());
                values[si] = mid;
                let frame = db.encode(mi, &values).expect("mid encodes");
                db.decode(&frame, &mut out).expect("mid decodes");
                assert!((out[si] - mid).abs() <= s.factor().abs() / 2.0 + 1e-9);
                checked += 1;
            }
        }
    }
    println!("round-tripped {checked} raw steps over every signal of stand.dbc");
    assert!(checked > 200_000);
}

#[test]
fn unknown_id_wrong_dlc_remote_and_out_of_range_are_rejected() {
    let db = stand_db();
    let mut out = [0f64; 64];
    let f = CanFrame::new(CanId::Standard(0x7AB), &[0; 8]).unwrap();
    assert_eq!(
        db.decode(&f, &mut out),
        Err(FrameError::UnknownId {
            id: CanId::Standard(0x7AB)
        })
    );
    // Same number as a standard id but extended: unknown.
    let f = CanFrame::new(CanId::Extended(0x100), &[0; 8]).unwrap();
    assert!(matches!(
        db.decode(&f, &mut out),
        Err(FrameError::UnknownId { .. })
    ));
    let f = CanFrame::new(CanId::Standard(0x200), &[0; 8]).unwrap();
    match db.decode(&f, &mut out) {
        Err(FrameError::WrongDlc {
            expected: 6,
            actual: 8,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    let f = CanFrame::new_remote(CanId::Standard(0x200), 6).unwrap();
    assert!(matches!(
        db.decode(&f, &mut out),
        Err(FrameError::RemoteFrame { .. })
    ));
    // FlangeSpeed raw 0xFFFF = 8383.75 rpm > 8000.
    out[1] = 12345.0;
    let f = CanFrame::new(CanId::Standard(0x200), &[0, 0, 0, 0xFF, 0xFF, 0]).unwrap();
    match db.decode(&f, &mut out) {
        Err(FrameError::OutOfRange {
            signal, value, max, ..
        }) => {
            assert_eq!(&*signal, "FlangeSpeed");
            assert_eq!(value, 8383.75);
            assert_eq!(max, 8000.0);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(out[1], 12345.0, "values untouched on error");
    // Encoding refuses out-of-range and non-finite values instead of clamping.
    let m = msg(&db, "DYNO_CMD");
    let mut values = neutral_values(&db, m);
    values[2] = 16000.5;
    assert!(matches!(
        db.encode(m, &values),
        Err(FrameError::OutOfRange { .. })
    ));
    values[2] = f64::NAN;
    assert!(matches!(
        db.encode(m, &values),
        Err(FrameError::NotFinite { .. })
    ));
    assert!(matches!(
        db.encode(m, &values[..2]),
        Err(FrameError::ValueCount { .. })
    ));
    assert!(matches!(
        db.encode(99, &values),
        Err(FrameError::NoSuchMessage { index: 99 })
    ));
}

#[test]
fn error_messages_name_message_and_signal() {
    let db = stand_db();
    let f = CanFrame::new(CanId::Standard(0x200), &[0, 0, 0, 0xFF, 0xFF, 0]).unwrap();
    let e = db.decode(&f, &mut [0.0; 64]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "signal FLANGE_DATA.FlangeSpeed: 8383.75 rpm outside [-8000, 8000]"
    );
    let f = CanFrame::new(CanId::Standard(0x200), &[0; 2]).unwrap();
    let e = db.decode(&f, &mut [0.0; 64]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "message FLANGE_DATA (0x200): DLC 2, the DBC says 6"
    );
}

#[test]
fn unsupported_dbc_content_is_refused_with_the_file_named() {
    use std::path::Path;
    let p = Path::new("bad.dbc");
    let head = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: A\n\n";
    let cases = [
        (
            "BO_ 1 FD: 16 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" A\n",
            "only classic CAN",
        ),
        (
            "BO_ 1 M: 2 A\n SG_ S : 8|16@1+ (1,0) [0|0] \"\" A\n",
            "outside the 2-byte message",
        ),
        (
            "BO_ 1 M: 2 A\n SG_ S : 7|17@0+ (1,0) [0|0] \"\" A\n",
            "runs past",
        ),
        (
            "BO_ 1 M: 2 A\n SG_ S : 0|8@1+ (0,0) [0|0] \"\" A\n",
            "factor",
        ),
        (
            "BO_ 1 M: 1 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" A\n\nBO_ 1 N: 1 A\n",
            "also used by",
        ),
        (
            "BO_ 1 M: 4 A\n SG_ S : 0|32@1- (1,0) [0|0] \"\" A\n\nSIG_VALTYPE_ 1 S : 1;\n",
            "float",
        ),
    ];
    for (body, needle) in cases {
        let e = Database::from_dbc_text(&format!("{head}{body}"), p).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("bad.dbc") && text.contains(needle), "{text}");
    }
    let e = Database::from_dbc_text("this is not a DBC", p).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("DBC file 'bad.dbc' does not parse"),
        "{e}"
    );
    // The parser's message keeps its position and loses the line it quotes.
    let secret = "root:$6$SECRET:19000:0:99999:7:::";
    let e = Database::from_dbc_text(secret, p).unwrap_err().to_string();
    assert!(e.contains("not DBC syntax at line 1, column 1"), "{e}");
    assert!(!e.contains("SECRET"), "{e}");
    let e = Database::load(Path::new("/nonexistent/x.dbc")).unwrap_err();
    assert!(
        e.to_string()
            .contains("cannot read DBC file '/nonexistent/x.dbc'"),
        "{e}"
    );
}

#[test]
fn range_zero_zero_means_whole_raw_range() {
    let text = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: A\n\nBO_ 5 M: 8 A\n SG_ S : 0|64@1- (1,0) [0|0] \"\" A\n SG_ U : 7|8@0+ (2,1) [0|0] \"\" A\n";
    // 64-bit signal at bit 0 and an 8-bit one at 7 overlap; the codec does not forbid overlap,
    // so test each alone.
    let db = Database::from_dbc_text(text, std::path::Path::new("t.dbc")).unwrap();
    let s = &db.messages()[0].signals()[0];
    assert_eq!(s.raw_limits(), (-(2f64.powi(63)), 2f64.powi(63) - 1.0));
    let u = &db.messages()[0].signals()[1];
    assert_eq!((u.min(), u.max()), (1.0, 511.0));
    let mut data = [0u8; 8];
    u.encode(&mut data, 511.0).unwrap();
    assert_eq!(data[0], 0xFF);
    assert_eq!(u.decode(&data).unwrap(), 511.0);
    let mut data = [0u8; 8];
    s.encode(&mut data, -1.0).unwrap();
    assert_eq!(data, [0xFF; 8]);
    assert_eq!(s.decode(&data).unwrap(), -1.0);
}

#[test]
fn cp1252_dbc_files_load() {
    // "Drehmoment in N·m" with a cp1252 middle dot (0xB7) in a comment, not valid UTF-8.
    let mut bytes = b"VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: A\n\nBO_ 5 M: 2 A\n SG_ T : 0|16@1- (0.1,0) [-100|100] \"Nm\" A\n\nCM_ SG_ 5 T \"Drehmoment in N".to_vec();
    bytes.push(0xB7);
    bytes.extend_from_slice(b"m\";\n");
    assert!(std::str::from_utf8(&bytes).is_err());
    let path = std::env::temp_dir().join(format!("hilrig-can-cp1252-{}.dbc", std::process::id()));
    std::fs::write(&path, &bytes).unwrap();
    let db = Database::load(&path);
    let _ = std::fs::remove_file(&path);
    let db = db.unwrap();
    assert_eq!(db.messages()[0].signals()[0].name(), "T");
}
