//! The SocketCAN path. Runs only where the kernel has AF_CAN and a vcan interface is up;
//! otherwise prints why it is skipped. It never reports a socket exchange it did not do.
//!
//! Interface: `HILRIG_TEST_CAN_IF` (default `vcan0`). To run it on a kernel with vcan:
//! `ip link add dev vcan0 type vcan && ip link set up vcan0`.

use crate::common;

use std::time::{Duration, Instant};

use common::{stand, stand_db};
use hilrig_can::{
    CanFrame, CanId, CommandFrames, SocketCanTransport, StandCommand, Transport, TransportError,
    probe_kernel_support,
};

fn interface() -> String {
    std::env::var("HILRIG_TEST_CAN_IF").unwrap_or_else(|_| "vcan0".into())
}

#[test]
fn socket_path_over_vcan() {
    let ifname = interface();
    match probe_kernel_support() {
        Err(TransportError::NoKernelSupport { .. }) => {
            // The clear error a unit gets on such a kernel is itself checked here.
            let e = SocketCanTransport::open(&ifname).expect_err("cannot open without AF_CAN");
            assert!(matches!(e, TransportError::NoKernelSupport { .. }), "{e:?}");
            assert!(e.to_string().contains("EAFNOSUPPORT"), "{e}");
            crate::skipped::skipped("no AF_CAN in this kernel (EAFNOSUPPORT)");
            return;
        }
        Err(e) => panic!("probing SocketCAN failed unexpectedly: {e}"),
        Ok(()) => {}
    }
    let mut unit = match SocketCanTransport::open(&ifname) {
        Ok(t) => t,
        Err(TransportError::NoSuchInterface { .. }) => {
            crate::skipped::skipped(format!(
                "AF_CAN present but no interface {ifname} (create a vcan interface to run this test)"
            ));
            return;
        }
        Err(e) => panic!("opening {ifname}: {e}"),
    };
    let mut device = SocketCanTransport::open(&ifname).expect("second socket");

    // Commands from the unit reach the device, bit-exact.
    let mut stand = stand();
    let mut out = CommandFrames::default();
    let cmd = StandCommand {
        dyno_speed_setpoint_radps: 200.0,
        pu_torque_request_nm: 42.0,
        ..StandCommand::default()
    };
    stand.encode_commands(&cmd, &mut out).unwrap();
    for f in out.as_slice() {
        unit.send(f).unwrap();
    }
    for f in out.as_slice() {
        let got = recv_id(&mut device, f.id());
        assert_eq!(&got, f);
    }

    // Readings (and a bad frame, and an extended id) from the device reach the unit.
    let db = stand_db();
    let flange = db
        .encode(
            db.message_index("FLANGE_DATA").unwrap(),
            &[12.5, 3000.0, 1.0],
        )
        .unwrap();
    let diag = db
        .encode(db.message_index("FLANGE_DIAG").unwrap(), &[30.0, 1.0])
        .unwrap();
    let bad = CanFrame::new(CanId::Standard(0x200), &[0; 2]).unwrap();
    for f in [&flange, &diag, &bad] {
        device.send(f).unwrap();
    }
    let now = Instant::now();
    for want in [flange, diag, bad] {
        let got = recv_id(&mut unit, want.id());
        assert_eq!(got, want);
        let _ = stand.on_frame(&got, now);
    }
    assert!((stand.readings().torque_sensor_nm.unwrap().value - 12.5).abs() < 1e-9);
    assert_eq!(stand.bad_frames().wrong_dlc, 1);

    // Timeouts are reported as such.
    let mut quiet = SocketCanTransport::open(&ifname).unwrap();
    quiet
        .set_receive_filter(&[CanId::Extended(0x1FFF_FFFE)])
        .unwrap();
    let e = quiet.recv_timeout(Duration::from_millis(20)).unwrap_err();
    assert!(e.is_timeout(), "{e}");
    println!("socket path exchanged frames over {ifname}");
}

/// Next frame with `id`, skipping other traffic on the interface, within 1 s.
fn recv_id(t: &mut SocketCanTransport, id: CanId) -> CanFrame {
    let deadline = Instant::now() + Duration::from_secs(1);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match t.recv_timeout(left) {
            Ok(f) if f.id() == id => return f,
            Ok(_) => {}
            Err(e) => panic!("waiting for {id}: {e}"),
        }
    }
}
