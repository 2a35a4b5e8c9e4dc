//! Options: the split, the forced tracking mode, and refusals that name the option or signal.

use crate::common;

use common::*;
use hilrig_identify::{IdentifyOptions, Record, Tracking, identify, inverse_dynamics};

/// A given split replaces the peak-torque one: all of the demand on the front axle. The speed
/// is tracked as well as before (the vehicle does not care which axle pushes, within
/// adhesion), and the front's torque is then the total's, referred through its own gear.
#[test]
fn a_given_split_moves_the_torque() {
    let rig = awd_car();
    let truth = speed_only(&simulate(&rig, 10.0, 8.0, peak_split));
    let options = IdentifyOptions {
        torque_split: Some(vec![1.0, 0.0]),
        ..IdentifyOptions::default()
    };
    let id = identify(&rig, &truth, &options).unwrap();
    assert_eq!(id.axles[0].torque_share, 1.0);
    assert!(id.axles[1].unit_torque_nm.iter().all(|t| *t == 0.0));
    assert!(
        id.speed_tracking.rms_error_pct < 0.05,
        "{:?}",
        id.speed_tracking
    );
    // The front carries the sum of what both carried with the peak split (within the rotor
    // inertia and slip differences, 1 % of the peak torque RMS).
    let both = identify(&rig, &truth, &IdentifyOptions::default()).unwrap();
    let sum: Vec<f64> = (0..id.time_s.len())
        .map(|k| both.axles[0].unit_torque_nm[k] + both.axles[1].unit_torque_nm[k])
        .collect();
    let diff: Vec<f64> = sum
        .iter()
        .zip(&id.axles[0].unit_torque_nm)
        .map(|(a, b)| a - b)
        .collect();
    println!("front-only vs sum: {:.3} N·m RMS", rms(&diff));
    assert!(rms(&diff) < 3.0);
    // Inverse dynamics alone agrees with the identification's inverse column.
    let inv = inverse_dynamics(&rig, &truth, &options).unwrap();
    assert_eq!(inv[0], id.axles[0].inverse_shaft_torque_nm);
}

#[test]
fn refusals_name_the_option_or_signal() {
    let rig = awd_car();
    let truth = simulate(&rig, 1.0, 8.0, peak_split);
    let speed = speed_only(&truth);
    let run = |options: IdentifyOptions, record: &Record| {
        identify(&rig, record, &options).unwrap_err().to_string()
    };
    let e = run(
        IdentifyOptions {
            tracking: Tracking::ShaftSpeeds,
            ..IdentifyOptions::default()
        },
        &speed,
    );
    assert!(
        e.contains("shaft_speed_front") && e.contains("every driven axle"),
        "{e}"
    );
    let e = run(
        IdentifyOptions {
            torque_split: Some(vec![1.0]),
            ..IdentifyOptions::default()
        },
        &speed,
    );
    assert!(e.contains("torque_split") && e.contains("2 axles"), "{e}");
    let e = run(
        IdentifyOptions {
            torque_split: Some(vec![1.0, -1.0]),
            ..IdentifyOptions::default()
        },
        &speed,
    );
    assert!(e.contains("torque_split[1] (axle rear)"), "{e}");
    let e = run(
        IdentifyOptions {
            torque_split: Some(vec![0.0, 0.0]),
            ..IdentifyOptions::default()
        },
        &speed,
    );
    assert!(e.contains("no axle takes any torque"), "{e}");
    let e = run(
        IdentifyOptions {
            speed_kp_per_s: f64::NAN,
            ..IdentifyOptions::default()
        },
        &speed,
    );
    assert!(e.contains("speed_kp_per_s"), "{e}");
    let e = run(
        IdentifyOptions {
            step_s: Some(2.0),
            ..IdentifyOptions::default()
        },
        &speed,
    );
    assert!(e.contains("step_s"), "{e}");
    let short = Record::from_speed("short.csv", vec![0.0, 0.0005], vec![1.0, 1.0]);
    let e = run(IdentifyOptions::default(), &short);
    assert!(
        e.contains("short.csv") && e.contains("shorter than one model step"),
        "{e}"
    );
    // Speed tracking can be forced with shaft speeds present; they are then only compared.
    let id = identify(
        &rig,
        &truth,
        &IdentifyOptions {
            tracking: Tracking::Speed,
            ..IdentifyOptions::default()
        },
    )
    .unwrap();
    assert_eq!(id.tracking, Tracking::Speed);
    assert!(id.axles[0].shaft_speed_tracking.is_some());
}
