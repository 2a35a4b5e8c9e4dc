//! Property tests: arbitrary frames into the decoder never panic, and the decoder either
//! returns in-range values or exactly the error the frame deserves, counted by kind.

use crate::common;

use std::time::Instant;

use common::{stand, stand_db};
use hilrig_can::{
    CanFrame, CanId, CommandFrames, Database, DriveMode, DynoMode, FrameError, StandCommand,
};
use proptest::prelude::*;

fn db() -> &'static Database {
    static DB: std::sync::OnceLock<Database> = std::sync::OnceLock::new();
    DB.get_or_init(stand_db)
}

/// Ids: mostly the DBC's own (so DLC and range checks are reached), some arbitrary.
fn any_id() -> impl Strategy<Value = CanId> {
    prop_oneof![
        4 => prop::sample::select(vec![
            CanId::Standard(0x100), CanId::Standard(0x101), CanId::Standard(0x120),
            CanId::Standard(0x121), CanId::Standard(0x200), CanId::Extended(0x18FF_1020),
        ]),
        1 => (0u16..=0x7FF).prop_map(CanId::Standard),
        1 => (0u32..=0x1FFF_FFFF).prop_map(CanId::Extended),
    ]
}

fn any_frame() -> impl Strategy<Value = CanFrame> {
    (
        any_id(),
        prop::collection::vec(any::<u8>(), 0..=8),
        any::<u8>(),
    )
        .prop_map(|(id, data, k)| {
            if k < 8 {
                CanFrame::new_remote(id, data.len() as u8).unwrap()
            } else {
                CanFrame::new(id, &data).unwrap()
            }
        })
}

/// What the decoder must say, worked out independently of its control flow.
fn expected(db: &Database, frame: &CanFrame) -> Result<usize, &'static str> {
    let Some(i) = db.messages().iter().position(|m| m.id() == frame.id()) else {
        return Err("unknown");
    };
    let m = &db.messages()[i];
    if frame.is_remote() {
        return Err("remote");
    }
    if frame.len() != m.size_bytes() {
        return Err("dlc");
    }
    let mut data = [0u8; 8];
    data[..frame.data().len()].copy_from_slice(frame.data());
    let bad = m.signals().iter().any(|s| {
        let v = s.raw_value(&data) * s.factor() + s.offset();
        v < s.min() - 1e-9 || v > s.max() + 1e-9
    });
    if bad { Err("range") } else { Ok(i) }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 20_000,
        // Failures print their minimal input; no regression files are written into the tree.
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn decoder_never_panics_and_returns_the_right_verdict(frame in any_frame()) {
        let db = db();
        let mut values = [f64::NAN; 64];
        let got = db.decode(&frame, &mut values);
        match (expected(db, &frame), &got) {
            (Ok(i), Ok(j)) => {
                prop_assert_eq!(i, *j);
                for (s, v) in db.messages()[i].signals().iter().zip(values) {
                    prop_assert!(s.in_range(v), "{} = {} outside [{}, {}]", s.name(), v, s.min(), s.max());
                }
            }
            (Err("unknown"), Err(FrameError::UnknownId { id })) => prop_assert_eq!(*id, frame.id()),
            (Err("remote"), Err(FrameError::RemoteFrame { .. })) => {}
            (Err("dlc"), Err(FrameError::WrongDlc { expected, actual, .. })) => {
                prop_assert_eq!(*actual, frame.len());
                prop_assert_ne!(*expected, frame.len());
            }
            (Err("range"), Err(FrameError::OutOfRange { value, min, max, .. })) => {
                prop_assert!(*value < *min || *value > *max);
                prop_assert!(values.iter().all(|v| v.is_nan()), "values written on error");
            }
            (want, got) => prop_assert!(false, "frame {}: expected {:?}, got {:?}", frame, want, got),
        }
    }

    #[test]
    fn stand_interface_counts_every_rejection_by_kind(frames in prop::collection::vec(any_frame(), 1..64)) {
        let db = db();
        let mut stand = stand();
        let now = Instant::now();
        let (mut unknown, mut dlc, mut remote, mut range) = (0u64, 0u64, 0u64, 0u64);
        for f in &frames {
            let before = *stand.readings();
            let r = stand.on_frame(f, now);
            match expected(db, f) {
                Ok(_) => prop_assert!(r.is_ok()),
                Err(kind) => {
                    prop_assert!(r.is_err());
                    prop_assert_eq!(*stand.readings(), before);
                    match kind {
                        "unknown" => unknown += 1,
                        "dlc" => dlc += 1,
                        "remote" => remote += 1,
                        _ => range += 1,
                    }
                }
            }
        }
        let c = stand.bad_frames();
        prop_assert_eq!((c.unknown_id, c.wrong_dlc, c.remote, c.out_of_range, c.other), (unknown, dlc, remote, range, 0));
    }

    #[test]
    fn command_encoding_never_panics(
        speed in prop_oneof![any::<f64>(), -2000.0..2000.0f64],
        torque in prop_oneof![any::<f64>(), -3000.0..3000.0f64],
        pu in prop_oneof![any::<f64>(), -1000.0..1000.0f64],
        mode in 0u8..3,
    ) {
        let mut stand = stand();
        let mut out = CommandFrames::default();
        let cmd = StandCommand {
            dyno_mode: [DriveMode::Control(DynoMode::Speed), DriveMode::Control(DynoMode::Torque), DriveMode::Standby][mode as usize],
            dyno_speed_setpoint_radps: speed,
            dyno_accel_setpoint_radps2: 0.0,
            dyno_torque_setpoint_nm: torque,
            pu_torque_request_nm: pu,
        };
        match stand.encode_commands(&cmd, &mut out) {
            Ok(()) => {
                // What was sent decodes, in range, to what was asked (within half a step).
                let db = db();
                let mut v = [0f64; 64];
                db.decode(&out.as_slice()[0], &mut v).unwrap();
                prop_assert!((v[2] * std::f64::consts::PI / 30.0 - speed).abs() <= 0.25 * std::f64::consts::PI / 30.0 + 1e-9);
                db.decode(&out.as_slice()[1], &mut v).unwrap();
                prop_assert!((v[0] - pu).abs() <= 0.05 + 1e-9);
            }
            Err(FrameError::OutOfRange { .. } | FrameError::NotFinite { .. }) => {
                prop_assert!(!(speed.abs() <= 1600.0 && torque.abs() <= 3000.0 && pu.abs() <= 1000.0));
            }
            Err(e) => prop_assert!(false, "unexpected {}", e),
        }
    }
}

#[test]
fn frames_longer_than_eight_bytes_cannot_be_built() {
    assert!(CanFrame::new(CanId::Standard(1), &[0; 9]).is_none());
    assert!(CanFrame::new_remote(CanId::Standard(1), 9).is_none());
    assert!(CanId::standard(0x800).is_none());
    assert!(CanId::extended(0x2000_0000).is_none());
}
