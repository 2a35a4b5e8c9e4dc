//! The device end of a mapping: it decodes what the unit encodes, and the unit decodes what it
//! encodes — through the loopback, in SI, with the DBC's sign flips, ranges and counters; its
//! malformed frames are rejected by the unit with the kind they claim to be.

use crate::common;

use std::f64::consts::PI;
use std::time::{Duration, Instant};

use common::stand;
use hilrig_can::{
    BadFrameCounts, BadFrameKind, CommandFrames, DeviceReadings, DriveMode, DynoMode, FrameError,
    Loopback, ReadingFrames, StandCommand, Transport,
};

const RPM: f64 = PI / 30.0;

#[test]
fn commands_and_readings_round_trip_between_unit_and_device() {
    let mut unit = stand();
    let mut device = unit.device().unwrap();
    let (mut unit_end, mut device_end) = Loopback::pair(16);
    let mut out = CommandFrames::default();
    let t0 = Instant::now();
    for tick in 0..20u32 {
        let cmd = StandCommand {
            dyno_mode: if tick == 19 {
                DriveMode::Standby
            } else {
                DriveMode::Control(DynoMode::Speed)
            },
            dyno_speed_setpoint_radps: 1500.0 * RPM + f64::from(tick),
            dyno_accel_setpoint_radps2: 0.0,
            dyno_torque_setpoint_nm: 12.5,
            pu_torque_request_nm: -80.0 + f64::from(tick),
        };
        unit.encode_commands(&cmd, &mut out).unwrap();
        for f in out.as_slice() {
            unit_end.send(f).unwrap();
        }
        while let Ok(f) = device_end.recv_timeout(Duration::ZERO) {
            assert!(device.on_frame(&f, t0).unwrap(), "a command frame");
        }
        let got = device.command();
        assert_eq!(got.dyno_mode, cmd.dyno_mode);
        // 0.5 rpm steps on the speed, 0.1 N·m on the torques.
        assert!(
            (got.dyno_speed_setpoint_radps - cmd.dyno_speed_setpoint_radps).abs() <= 0.25 * RPM
        );
        assert!((got.pu_torque_request_nm - cmd.pu_torque_request_nm).abs() <= 0.05 + 1e-9);
        assert!((got.dyno_torque_setpoint_nm - 12.5).abs() < 1e-9);
    }
    assert_eq!(
        device.alive_counter_errors(),
        0,
        "the counters advance by one"
    );
    assert_eq!(device.command_received_at(), Some(t0));

    // A lost command frame is an alive-counter gap.
    unit.encode_commands(&StandCommand::default(), &mut out)
        .unwrap();
    unit.encode_commands(&StandCommand::default(), &mut out)
        .unwrap();
    for f in out.as_slice() {
        device.on_frame(f, t0).unwrap();
    }
    assert_eq!(
        device.alive_counter_errors(),
        2,
        "one gap per command message"
    );

    let mut frames = ReadingFrames::default();
    let readings = DeviceReadings {
        torque_sensor_nm: -42.125,
        shaft_speed_radps: 2500.0 * RPM,
        dyno_torque_nm: 55.5,
        dyno_status_bits: 3,
        dyno_fault_bits: 0,
        pu_fault_bits: 0x21,
    };
    device.encode_readings(&readings, &mut frames).unwrap();
    assert_eq!(
        frames.as_slice().len(),
        3,
        "flange, dyno status, inverter status"
    );
    assert_eq!(
        frames.as_slice()[0].id(),
        unit.reading_ids()[2],
        "flange first"
    );
    for f in frames.as_slice() {
        device_end.send(f).unwrap();
    }
    let t1 = t0 + Duration::from_millis(1);
    while let Ok(f) = unit_end.recv_timeout(Duration::ZERO) {
        unit.on_frame(&f, t1).unwrap();
    }
    let r = unit.readings();
    assert!((r.torque_sensor_nm.unwrap().value - -42.125).abs() < 1e-9);
    assert!((r.shaft_speed_radps.unwrap().value - 2500.0 * RPM).abs() < 1e-9);
    assert!((r.dyno_torque_nm.unwrap().value - 55.5).abs() < 1e-9);
    assert_eq!(r.dyno_status_bits.unwrap().value, 3);
    assert_eq!(r.pu_fault_bits.unwrap().value, 0x21);
    assert!(r.any_fault());

    // Like a sensor at full scale, readings beyond the DBC range saturate; NaN is refused.
    let big = DeviceReadings {
        torque_sensor_nm: 1e6,
        ..readings
    };
    device.encode_readings(&big, &mut frames).unwrap();
    unit.on_frame(&frames.as_slice()[0], t1).unwrap();
    assert!((unit.readings().torque_sensor_nm.unwrap().value - 5000.0).abs() < 1e-9);
    let nan = DeviceReadings {
        shaft_speed_radps: f64::NAN,
        ..readings
    };
    assert!(matches!(
        device.encode_readings(&nan, &mut frames),
        Err(FrameError::NotFinite { .. })
    ));
}

#[test]
fn malformed_frames_are_rejected_as_the_kind_they_are() {
    let mut unit = stand();
    let device = unit.device().unwrap();
    let mut frames = ReadingFrames::default();
    device
        .encode_readings(
            &DeviceReadings {
                torque_sensor_nm: 10.0,
                shaft_speed_radps: 100.0,
                ..DeviceReadings::default()
            },
            &mut frames,
        )
        .unwrap();
    let good = frames.as_slice()[0];
    let t = Instant::now();
    unit.on_frame(&good, t).unwrap();
    let before = *unit.readings();
    for kind in [
        BadFrameKind::WrongDlc,
        BadFrameKind::UnknownId,
        BadFrameKind::OutOfRange,
        BadFrameKind::Remote,
    ] {
        let bad = device
            .malformed(kind, &good)
            .expect("possible with this DBC");
        let e = unit.on_frame(&bad, t).expect_err("rejected");
        assert_eq!(e.kind(), kind, "{e}");
    }
    assert!(device.malformed(BadFrameKind::Other, &good).is_none());
    assert_eq!(*unit.readings(), before, "no reading changed");
    assert_eq!(
        *unit.bad_frames(),
        BadFrameCounts {
            unknown_id: 1,
            wrong_dlc: 1,
            remote: 1,
            out_of_range: 1,
            other: 0
        }
    );
    // The out-of-range frame is the torque sensor's message with the torque out of range.
    match unit.on_frame(
        &device.malformed(BadFrameKind::OutOfRange, &good).unwrap(),
        t,
    ) {
        Err(FrameError::OutOfRange { signal, .. }) => assert_eq!(&*signal, "FlangeTorque"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn command_limits_are_the_dbc_ranges_in_si() {
    let unit = stand();
    let l = unit.command_limits();
    let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9;
    assert!(close(
        l.dyno_speed_setpoint_radps,
        (-16000.0 * RPM, 16000.0 * RPM)
    ));
    assert!(close(l.pu_torque_request_nm, (-1000.0, 1000.0)));
    assert!(close(l.dyno_torque_setpoint_nm.unwrap(), (-3000.0, 3000.0)));
    assert_eq!(l.dyno_accel_setpoint_radps2, None);
    assert!(unit.has_standby());
}
