//! The stand interface: mapping validation, SI conversion, commands and readings through the
//! in-memory loopback, bad-frame counting.

use crate::common;

use std::f64::consts::PI;
use std::time::{Duration, Instant};

use common::{data_dir, mapping, neutral_values, stand, stand_db};
use hilrig_can::{
    BadFrameCounts, CanFrame, CanId, CanMapping, CommandFrames, DriveMode, DynoMode, FrameError,
    FrameUse, Loopback, SetupError, SignalName, StandCommand, StandInterface, Transport,
    TransportError,
};

const RPM: f64 = PI / 30.0;

#[test]
fn commands_encode_in_dbc_units() {
    let mut stand = stand();
    let mut out = CommandFrames::default();
    let cmd = StandCommand {
        dyno_mode: DriveMode::Control(DynoMode::Speed),
        dyno_speed_setpoint_radps: 3000.0 * RPM,
        dyno_accel_setpoint_radps2: 0.0,
        dyno_torque_setpoint_nm: 0.0,
        pu_torque_request_nm: 150.0,
    };
    stand.encode_commands(&cmd, &mut out).unwrap();
    let frames = out.as_slice();
    assert_eq!(frames.len(), 2);
    assert_eq!(
        stand.command_ids(),
        vec![CanId::Standard(0x100), CanId::Standard(0x120)]
    );
    // DYNO_CMD: mode 1, counter 0, 3000 rpm → raw 6000 = 0x1770.
    assert_eq!(frames[0].id(), CanId::Standard(0x100));
    assert_eq!(frames[0].data(), &[0x01, 0x00, 0x70, 0x17, 0, 0, 0, 0]);
    // INV_CMD: 150 Nm → raw 1500 = 0x05DC (Motorola), counter 0, enable constant 1.
    assert_eq!(frames[1].data(), &[0x05, 0xDC, 0x00, 0x80]);
    // Counters advance once per tick and wrap at 16.
    for tick in 1..=17u8 {
        stand.encode_commands(&cmd, &mut out).unwrap();
        assert_eq!(out.as_slice()[0].data()[0] >> 4, tick % 16);
        assert_eq!(out.as_slice()[1].data()[2], tick % 16);
    }
    // Torque mode: mode 2 and −250.5 Nm → raw −2505.
    let cmd = StandCommand {
        dyno_mode: DriveMode::Control(DynoMode::Torque),
        dyno_torque_setpoint_nm: -250.5,
        ..cmd
    };
    stand.encode_commands(&cmd, &mut out).unwrap();
    let d = out.as_slice()[0].data();
    assert_eq!(d[0] & 0x03, 2);
    assert_eq!(i16::from_le_bytes([d[4], d[5]]), -2505);
    stand
        .encode_commands(
            &StandCommand {
                dyno_mode: DriveMode::Standby,
                ..cmd
            },
            &mut out,
        )
        .unwrap();
    assert_eq!(out.as_slice()[0].data()[0] & 0x03, 0);
}

#[test]
fn out_of_range_commands_are_refused_not_clamped() {
    let mut stand = stand();
    let mut out = CommandFrames::default();
    let cmd = StandCommand {
        dyno_speed_setpoint_radps: 16_001.0 * RPM,
        ..StandCommand::default()
    };
    match stand.encode_commands(&cmd, &mut out) {
        Err(FrameError::OutOfRange {
            signal, unit, max, ..
        }) => {
            assert_eq!(&*signal, "DynoSpeedSetpoint");
            assert_eq!(&*unit, "rpm");
            assert_eq!(max, 16000.0);
        }
        other => panic!("{other:?}"),
    }
    let cmd = StandCommand {
        pu_torque_request_nm: f64::INFINITY,
        ..StandCommand::default()
    };
    assert!(matches!(
        stand.encode_commands(&cmd, &mut out),
        Err(FrameError::NotFinite { .. })
    ));
    // Without a torque setpoint signal, torque mode is refused.
    let mut m = mapping();
    m.dyno_torque_setpoint = None;
    let mut s = StandInterface::load(&m, &data_dir()).unwrap();
    let cmd = StandCommand {
        dyno_mode: DriveMode::Control(DynoMode::Torque),
        ..StandCommand::default()
    };
    assert_eq!(
        s.encode_commands(&cmd, &mut out),
        Err(FrameError::TorqueModeUnmapped)
    );
}

/// A simulated stand on the far end of a loopback: it answers each command with flange and
/// status frames; the unit reads them back in SI.
#[test]
fn readings_round_trip_through_the_loopback() {
    let db = stand_db();
    let mut stand = stand();
    let (mut unit_end, mut stand_end) = Loopback::pair(16);
    let mut out = CommandFrames::default();
    stand
        .encode_commands(
            &StandCommand {
                dyno_speed_setpoint_radps: 100.0,
                pu_torque_request_nm: 50.0,
                ..StandCommand::default()
            },
            &mut out,
        )
        .unwrap();
    for f in out.as_slice() {
        unit_end.send(f).unwrap();
    }
    // The "device" decodes the command with the plain codec.
    let mut v = [0f64; 64];
    let cmd = stand_end.recv_timeout(Duration::from_millis(100)).unwrap();
    db.decode(&cmd, &mut v).unwrap();
    assert!(
        (v[2] * RPM - 100.0).abs() <= 0.25 * RPM,
        "speed setpoint {} rpm",
        v[2]
    );
    let cmd = stand_end.recv_timeout(Duration::from_millis(100)).unwrap();
    db.decode(&cmd, &mut v).unwrap();
    assert_eq!(v[0], 50.0);

    let flange = db.message_index("FLANGE_DATA").unwrap();
    let status = db.message_index("DYNO_STATUS").unwrap();
    let inv = db.message_index("INV_STATUS").unwrap();
    stand_end
        .send(&db.encode(flange, &[-123.456, 2500.25, 0.0]).unwrap())
        .unwrap();
    stand_end
        .send(&db.encode(status, &[2500.0, 80.5, 3.0, 0.0, 1.0]).unwrap())
        .unwrap();
    let mut inv_values = neutral_values(&db, inv);
    inv_values[3] = 4.0;
    stand_end
        .send(&db.encode(inv, &inv_values).unwrap())
        .unwrap();
    stand_end
        .send(
            &db.encode(db.message_index("FLANGE_DIAG").unwrap(), &[25.0, 1.0])
                .unwrap(),
        )
        .unwrap();

    let t0 = Instant::now();
    let mut uses = Vec::new();
    loop {
        match unit_end.recv_timeout(Duration::ZERO) {
            Ok(f) => uses.push(stand.on_frame(&f, t0).unwrap()),
            Err(e) => {
                assert!(e.is_timeout(), "{e}");
                break;
            }
        }
    }
    assert_eq!(uses.len(), 4);
    assert!(matches!(uses[3], FrameUse::Ignored(_)));
    let r = stand.readings();
    assert!((r.torque_sensor_nm.unwrap().value - -123.456).abs() < 1e-9);
    assert!((r.shaft_speed_radps.unwrap().value - 2500.25 * RPM).abs() < 1e-9);
    assert!((r.dyno_torque_nm.unwrap().value - 80.5).abs() < 1e-9);
    assert_eq!(r.dyno_status_bits.unwrap().value, 3);
    assert_eq!(r.dyno_fault_bits.unwrap().value, 0);
    assert_eq!(r.pu_fault_bits.unwrap().value, 4);
    assert!(r.any_fault());
    assert!(r.is_fresh(t0 + Duration::from_millis(5), Duration::from_millis(10)));
    assert!(!r.is_fresh(t0 + Duration::from_millis(11), Duration::from_millis(10)));
    assert_eq!(
        stand.reading_ids(),
        vec![
            CanId::Standard(0x101),
            CanId::Standard(0x121),
            CanId::Standard(0x200)
        ]
    );
    assert_eq!(*stand.bad_frames(), BadFrameCounts::default());
}

#[test]
fn bad_frames_are_rejected_counted_and_never_applied() {
    let db = stand_db();
    let mut stand = stand();
    let t0 = Instant::now();
    let flange = db.message_index("FLANGE_DATA").unwrap();
    let good = db.encode(flange, &[10.0, 1000.0, 0.0]).unwrap();
    stand.on_frame(&good, t0).unwrap();
    let before = *stand.readings();

    let later = t0 + Duration::from_millis(1);
    let unknown = CanFrame::new(CanId::Standard(0x333), &[1, 2]).unwrap();
    let short = CanFrame::new(CanId::Standard(0x200), &good.data()[..5]).unwrap();
    let long = CanFrame::new(CanId::Standard(0x200), &[0; 8]).unwrap();
    let remote = CanFrame::new_remote(CanId::Standard(0x200), 6).unwrap();
    // FlangeTorque raw 0x7FFFFF = 8388.607 Nm > 5000.
    let range = CanFrame::new(CanId::Standard(0x200), &[0xFF, 0xFF, 0x7F, 0x00, 0x7D, 0]).unwrap();
    assert!(matches!(
        stand.on_frame(&unknown, later),
        Err(FrameError::UnknownId { .. })
    ));
    assert!(matches!(
        stand.on_frame(&short, later),
        Err(FrameError::WrongDlc { actual: 5, .. })
    ));
    assert!(matches!(
        stand.on_frame(&long, later),
        Err(FrameError::WrongDlc { actual: 8, .. })
    ));
    assert!(matches!(
        stand.on_frame(&remote, later),
        Err(FrameError::RemoteFrame { .. })
    ));
    assert!(matches!(
        stand.on_frame(&range, later),
        Err(FrameError::OutOfRange { .. })
    ));
    assert_eq!(
        *stand.bad_frames(),
        BadFrameCounts {
            unknown_id: 1,
            wrong_dlc: 2,
            remote: 1,
            out_of_range: 1,
            other: 0
        }
    );
    assert_eq!(stand.bad_frames().total(), 5);
    assert_eq!(*stand.readings(), before, "no reading changed");
}

#[test]
fn loopback_reports_timeouts_full_queues_and_closed_peers() {
    let (mut a, mut b) = Loopback::pair(2);
    let f = CanFrame::new(CanId::Standard(1), &[1]).unwrap();
    let t = Instant::now();
    match b.recv_timeout(Duration::from_millis(20)) {
        Err(TransportError::Timeout { waited }) => assert_eq!(waited, Duration::from_millis(20)),
        other => panic!("{other:?}"),
    }
    assert!(t.elapsed() >= Duration::from_millis(20));
    a.send(&f).unwrap();
    a.send(&f).unwrap();
    assert!(matches!(
        a.send(&f),
        Err(TransportError::QueueFull { capacity: 2 })
    ));
    assert_eq!(b.recv_timeout(Duration::ZERO).unwrap(), f);
    drop(b);
    assert!(matches!(a.send(&f), Err(TransportError::Closed)));
    assert!(matches!(
        a.recv_timeout(Duration::ZERO),
        Err(TransportError::Closed)
    ));
}

fn expect_err(m: &CanMapping) -> SetupError {
    StandInterface::load(m, &data_dir()).expect_err("mapping must be refused")
}

fn name(message: &str, signal: &str) -> SignalName {
    SignalName {
        message: message.into(),
        signal: signal.into(),
        negate: false,
    }
}

#[test]
fn mapping_errors_name_the_dbc_message_and_signal() {
    let mut m = mapping();
    m.torque_sensor = name("FLANGE", "FlangeTorque");
    let e = expect_err(&m).to_string();
    assert!(
        e.contains("stand.dbc")
            && e.contains("no message named \"FLANGE\"")
            && e.contains("torque_sensor"),
        "{e}"
    );

    let mut m = mapping();
    m.shaft_speed = name("FLANGE_DATA", "Speed");
    let e = expect_err(&m).to_string();
    assert!(
        e.contains("stand.dbc")
            && e.contains("has no signal \"Speed\"")
            && e.contains("shaft_speed"),
        "{e}"
    );

    let mut m = mapping();
    m.shaft_speed = name("INV_STATUS", "InvDcVoltage");
    assert!(matches!(expect_err(&m), SetupError::WrongUnit { .. }));
    let mut m = mapping();
    m.pu_torque_request = name("DYNO_CMD", "DynoSpeedSetpoint");
    let e = expect_err(&m).to_string();
    assert!(e.contains("already mapped as dyno_speed_setpoint"), "{e}");
    let mut m = mapping();
    m.dyno_fault = Some(name("INV_STATUS", "InvMotorTemp"));
    assert!(expect_err(&m).to_string().contains("factor 1 and offset 0"));
    let mut m = mapping();
    m.dyno_mode_torque_value = 3.0;
    assert!(expect_err(&m).to_string().contains("mode value 3"));
    let mut m = mapping();
    m.dyno_mode_torque_value = 1.0;
    assert!(expect_err(&m).to_string().contains("must differ"));
    let mut m = mapping();
    m.dyno_torque = Some(name("DYNO_CMD", "DynoTorqueSetpoint"));
    assert!(expect_err(&m).to_string().contains("already mapped"));
    let mut m = mapping();
    m.dyno_torque_setpoint = None;
    m.dyno_torque = Some(name("DYNO_CMD", "DynoTorqueSetpoint"));
    assert!(expect_err(&m).to_string().contains("also carries commands"));
    let mut m = mapping();
    m.dbc = "missing.dbc".into();
    assert!(matches!(expect_err(&m), SetupError::ReadDbc { .. }));
}

#[test]
fn mapping_rejects_unknown_keys_and_supports_negation() {
    let bad = format!("{}\nspeed_setpoint = 3\n", common::MAPPING_TOML);
    let e = toml::from_str::<CanMapping>(&bad).unwrap_err();
    assert!(e.to_string().contains("unknown field"), "{e}");

    let mut m = mapping();
    m.torque_sensor.negate = true;
    let mut s = StandInterface::load(&m, &data_dir()).unwrap();
    let db = stand_db();
    let f = db
        .encode(db.message_index("FLANGE_DATA").unwrap(), &[7.5, 0.0, 0.0])
        .unwrap();
    s.on_frame(&f, Instant::now()).unwrap();
    assert_eq!(s.readings().torque_sensor_nm.unwrap().value, -7.5);
}
