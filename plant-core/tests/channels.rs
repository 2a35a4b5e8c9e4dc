//! The derived unit channels from an answer, against their definitions: shaft power is the
//! measured torque times speed; efficiency is the unit's own mechanical power over its DC power
//! motoring and the inverse generating, and has no value near zero power.

use hilrig_config::{Channel, UnitChannel, load};
use hilrig_ipc_schema::AxleFeedback;
use hilrig_model::Vehicle;
use hilrig_plant_core::channels::channel_value;

fn value(field: UnitChannel, answer: AxleFeedback) -> f64 {
    let rig = load("builtin:awd-car").unwrap();
    let vehicle = Vehicle::new(rig.vehicle.clone(), 0.0).unwrap();
    channel_value(Channel::Unit { unit: 0, field }, vehicle.state(), |_| {
        Some(answer)
    })
    .unwrap()
}

fn answer(shaft_nm: f64, pu_nm: f64, speed_radps: f64, dc_w: f64) -> AxleFeedback {
    AxleFeedback {
        shaft_torque_nm: shaft_nm,
        pu_torque_nm: pu_nm,
        shaft_speed_radps: speed_radps,
        pu_electrical_power_w: dc_w,
        ..AxleFeedback::default()
    }
}

#[test]
fn derived_unit_channels_follow_their_definitions() {
    let motoring = answer(99.25, 100.0, 400.0, 40_000.0 / 0.9);
    assert_eq!(value(UnitChannel::ShaftPowerW, motoring), 99.25 * 400.0);
    assert_eq!(
        value(UnitChannel::ElectricalPowerW, motoring),
        40_000.0 / 0.9
    );
    assert!((value(UnitChannel::Efficiency, motoring) - 0.9).abs() < 1e-15);
    // Generating: 40 kW converted, 36 kW returned.
    let generating = answer(-100.0, -100.0, 400.0, -36_000.0);
    assert!((value(UnitChannel::Efficiency, generating) - 0.9).abs() < 1e-15);
    // No power, no efficiency; no DC measurement, none either.
    assert!(value(UnitChannel::Efficiency, answer(0.0, 0.001, 400.0, 5.0)).is_nan());
    assert!(
        value(
            UnitChannel::Efficiency,
            answer(100.0, 100.0, 400.0, f64::NAN)
        )
        .is_nan()
    );
}
