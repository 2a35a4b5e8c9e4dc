//! Where fault injection is allowed ([`Rig::injection_refusal`]): every unit simulated on the
//! plant's host — sim, virtual, CAN on `sim` or on a `vcan` — and nowhere else.

use hilrig_config::{BUILTIN_RIGS, Rig, parse};

fn rig(text: &str) -> Rig {
    parse(text, "test.toml", None).unwrap_or_else(|e| panic!("{e}"))
}

const CAN_CAR: &str = include_str!("../rigs/awd-car-can.toml");

/// The CAN car in realtime with its second unit on `interface`.
fn can_car_on(interface: &str) -> Rig {
    let text = CAN_CAR.replace("mode = \"lockstep\"", "mode = \"realtime\"");
    let second = text.rfind("interface = \"sim\"").unwrap();
    let text = format!(
        "{}interface = \"{interface}\"{}",
        &text[..second],
        &text[second + "interface = \"sim\"".len()..]
    );
    rig(&text)
}

#[test]
fn every_built_in_rig_allows_injection() {
    for (name, text) in BUILTIN_RIGS {
        assert_eq!(rig(text).injection_refusal(), None, "builtin:{name}");
    }
}

#[test]
fn a_vcan_is_simulated_and_a_real_interface_is_not() {
    assert_eq!(can_car_on("vcan0").injection_refusal(), None);
    assert_eq!(can_car_on("vcan12").injection_refusal(), None);
    for real in ["can0", "can1", "slcan0"] {
        let why = can_car_on(real)
            .injection_refusal()
            .unwrap_or_else(|| panic!("{real}: injection allowed"));
        assert!(
            why.contains(&format!("unit 'rear' is on the CAN interface '{real}'")),
            "{why}"
        );
    }
}

#[test]
fn a_unit_on_another_host_refuses_injection_and_one_on_the_plants_does_not() {
    let hosts = "\n[[host]]\nname = \"control\"\nlisten = [\"tcp/10.0.0.1:7447\"]\n\
                 \n[[host]]\nname = \"stand-b\"\nlisten = [\"tcp/10.0.0.2:7447\"]\n";
    let car = include_str!("../rigs/awd-car.toml").replace(
        "rate_hz = 1000",
        "rate_hz = 1000\nplant_host = \"control\"\ninsecure_link = true",
    );
    let on = |host: &str| {
        car.replace(
            "inertia_kgm2 = 0.06",
            &format!("inertia_kgm2 = 0.06\nhost = \"{host}\"\nlatency_budget_ticks = 2"),
        ) + hosts
    };
    let why = rig(&on("stand-b"))
        .injection_refusal()
        .expect("remote unit");
    assert!(why.contains("unit 'rear' runs on host 'stand-b'"), "{why}");
    assert_eq!(rig(&on("control")).injection_refusal(), None);
}
