//! `[safety]`, `[[limit]]` and the units' plausibility limits (`torque_limit_nm`,
//! `speed_limit_rpm`): their defaults, what each key resolves to, and that every error names
//! its key and says what is allowed.

use hilrig_config::{
    AxleChannel, BUILTIN_RIGS, Channel, ConfigErrors, InvalidFeedback, Limit, Reaction, Rig,
    Safety, UnitChannel, VehicleChannel, parse, parse_channel,
};
use std::f64::consts::PI;

fn builtin(name: &str) -> String {
    BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| t.to_string())
        .unwrap()
}

fn car() -> String {
    builtin("awd-car")
}

/// The car with `extra` (TOML tables) appended.
fn car_with(extra: &str) -> String {
    format!("{}\n{extra}\n", car())
}

/// The car with one `[[limit]]` table of `body`.
fn car_with_limit(body: &str) -> String {
    car_with(&format!("[[limit]]\n{body}"))
}

fn ok(text: &str) -> Rig {
    parse(text, "test.toml", None).unwrap_or_else(|e| panic!("{e}"))
}

fn err(text: &str) -> ConfigErrors {
    parse(text, "test.toml", None).expect_err("must be refused")
}

/// Asserts one of the errors has `key` and mentions every word of `words`.
fn assert_key(errors: &ConfigErrors, key: &str, words: &[&str]) {
    let hit = errors
        .0
        .iter()
        .find(|e| e.key == key && words.iter().all(|w| e.reason.contains(w)));
    match hit {
        Some(e) => println!("{e}"),
        None => panic!("no error at {key} mentioning {words:?}: {errors}"),
    }
    assert!(errors.to_string().contains("test.toml"), "names the file");
}

#[test]
fn defaults_when_absent() {
    let rig = ok(&car());
    assert_eq!(rig.safety, Safety::default());
    assert_eq!(rig.safety.stop_decel_mps2, 3.0);
    assert_eq!(rig.safety.stop_timeout_s, 10.0);
    assert_eq!(rig.safety.invalid_feedback, InvalidFeedback::Fault);
    assert_eq!(rig.safety.on_unit_lost, Reaction::ControlledStop);
    assert!(rig.limits.is_empty());
    // 1.5 × peak torque, 1.2 × max speed, for every backend.
    for name in ["awd-car", "awd-car-can", "awd-car-induction", "truck-6x6"] {
        let rig = ok(&builtin(name));
        for unit in &rig.units {
            let pu = unit.power_unit();
            assert_eq!(unit.torque_limit_nm, 1.5 * pu.peak_torque_nm, "{name}");
            assert_eq!(unit.speed_limit_radps, 1.2 * pu.max_speed_radps, "{name}");
        }
    }
    let rig = ok(&car());
    assert_eq!(rig.units[1].torque_limit_nm, 525.0);
    assert!((rig.units[1].speed_limit_radps - 1.2 * 13_000.0 * PI / 30.0).abs() < 1e-9);
    // An empty [safety] is the default too.
    assert_eq!(ok(&car_with("[safety]")).safety, Safety::default());
}

#[test]
fn safety_keys_resolve() {
    let rig = ok(&car_with(
        "[safety]\nstop_decel_mps2 = 6.5\nstop_timeout_s = 30\ninvalid_feedback = \"reject\"\n\
         on_unit_lost = \"torque_off\"",
    ));
    assert_eq!(
        rig.safety,
        Safety {
            stop_decel_mps2: 6.5,
            stop_timeout_s: 30.0,
            invalid_feedback: InvalidFeedback::Reject,
            on_unit_lost: Reaction::TorqueOff,
        }
    );
    // The range ends are allowed.
    let rig = ok(&car_with(
        "[safety]\nstop_decel_mps2 = 15\nstop_timeout_s = 0.1\ninvalid_feedback = \"fault\"\n\
         on_unit_lost = \"controlled_stop\"",
    ));
    assert_eq!(rig.safety.stop_decel_mps2, 15.0);
    assert_eq!(rig.safety.stop_timeout_s, 0.1);
    assert_eq!(rig.safety.on_unit_lost, Reaction::ControlledStop);
    assert_eq!(
        ok(&car_with("[safety]\nstop_timeout_s = 600"))
            .safety
            .stop_timeout_s,
        600.0
    );
}

#[test]
fn safety_errors_name_the_key() {
    for bad in ["0", "-1", "15.5", "nan", "inf"] {
        let e = err(&car_with(&format!("[safety]\nstop_decel_mps2 = {bad}")));
        assert_key(&e, "safety.stop_decel_mps2", &["> 0 and at most 15 m/s²"]);
    }
    for bad in ["0.05", "601", "-inf"] {
        let e = err(&car_with(&format!("[safety]\nstop_timeout_s = {bad}")));
        assert_key(&e, "safety.stop_timeout_s", &["between 0.1 and 600 s"]);
    }
    let e = err(&car_with("[safety]\ninvalid_feedback = \"ignore\""));
    assert_key(
        &e,
        "safety.invalid_feedback",
        &["'ignore'", "\"fault\"", "\"reject\""],
    );
    let e = err(&car_with("[safety]\non_unit_lost = \"warn\""));
    assert_key(
        &e,
        "safety.on_unit_lost",
        &["cannot be ignored", "\"controlled_stop\"", "\"torque_off\""],
    );
    let e = err(&car_with("[safety]\non_unit_lost = \"estop\""));
    assert_key(&e, "safety.on_unit_lost", &["'estop'", "\"torque_off\""]);
    let e = err(&car_with("[safety]\nstop_decel_g = 0.3"));
    assert_key(
        &e,
        "safety.stop_decel_g",
        &["unknown field", "`stop_decel_mps2`"],
    );
}

#[test]
fn every_channel_resolves() {
    let axles = ["front", "rear"];
    let units = ["front", "rear"];
    let vehicle = [
        ("plant.speed_mps", VehicleChannel::SpeedMps),
        ("plant.accel_mps2", VehicleChannel::AccelMps2),
    ];
    for (name, field) in vehicle {
        assert_eq!(
            parse_channel(name, &axles, &units),
            Ok(Channel::Vehicle(field))
        );
    }
    let axle = [
        ("slip", AxleChannel::Slip),
        ("fz_n", AxleChannel::FzN),
        ("omega_radps", AxleChannel::OmegaRadps),
        (
            "shaft_speed_setpoint_radps",
            AxleChannel::ShaftSpeedSetpointRadps,
        ),
    ];
    for (i, id) in axles.iter().enumerate() {
        for (name, field) in axle {
            assert_eq!(
                parse_channel(&format!("axle.{id}.{name}"), &axles, &units),
                Ok(Channel::Axle { axle: i, field })
            );
        }
    }
    let unit = [
        ("shaft_torque_nm", UnitChannel::ShaftTorqueNm),
        ("shaft_speed_radps", UnitChannel::ShaftSpeedRadps),
        ("shaft_accel_radps2", UnitChannel::ShaftAccelRadps2),
        ("dyno_torque_nm", UnitChannel::DynoTorqueNm),
        ("pu_torque_nm", UnitChannel::PuTorqueNm),
        ("speed_error_radps", UnitChannel::SpeedErrorRadps),
        ("electrical_power_w", UnitChannel::ElectricalPowerW),
        ("shaft_power_w", UnitChannel::ShaftPowerW),
        ("efficiency", UnitChannel::Efficiency),
    ];
    for (i, id) in units.iter().enumerate() {
        for (name, field) in unit {
            assert_eq!(
                parse_channel(&format!("unit.{id}.{name}"), &axles, &units),
                Ok(Channel::Unit { unit: i, field })
            );
        }
    }
    // The lists are complete.
    assert_eq!(VehicleChannel::ALL.len(), vehicle.len());
    assert_eq!(AxleChannel::ALL.len(), axle.len());
    assert_eq!(UnitChannel::ALL.len(), unit.len());
}

#[test]
fn limit_keys_resolve() {
    let rig = ok(&car_with(
        "[[limit]]\nchannel = \"unit.rear.shaft_torque_nm\"\nwarn_high = 400\nshutdown_high = 500\n\
         warn_low = -200\nshutdown_low = -260.5\ndelay_s = 0.05\nreaction = \"torque_off\"\n\
         [[limit]]\nchannel = \"plant.speed_mps\"\nshutdown_high = 45\n\
         [[limit]]\nchannel = \"axle.front.slip\"\nwarn_low = -0.3\nwarn_high = 0.3\n\
         shutdown_high = 0.6\nreaction = \"warn\"",
    ));
    assert_eq!(
        rig.limits,
        vec![
            Limit {
                name: "unit.rear.shaft_torque_nm".into(),
                channel: Channel::Unit {
                    unit: 1,
                    field: UnitChannel::ShaftTorqueNm
                },
                warn_low: Some(-200.0),
                warn_high: Some(400.0),
                shutdown_low: Some(-260.5),
                shutdown_high: Some(500.0),
                delay_s: 0.05,
                reaction: Reaction::TorqueOff,
            },
            Limit {
                name: "plant.speed_mps".into(),
                channel: Channel::Vehicle(VehicleChannel::SpeedMps),
                warn_low: None,
                warn_high: None,
                shutdown_low: None,
                shutdown_high: Some(45.0),
                delay_s: 0.0,
                reaction: Reaction::ControlledStop,
            },
            Limit {
                name: "axle.front.slip".into(),
                channel: Channel::Axle {
                    axle: 0,
                    field: AxleChannel::Slip
                },
                warn_low: Some(-0.3),
                warn_high: Some(0.3),
                shutdown_low: None,
                shutdown_high: Some(0.6),
                delay_s: 0.0,
                reaction: Reaction::Warn,
            },
        ]
    );
    // Indices follow config order even when ids do not: the truck's axles and units.
    let rig = ok(&format!(
        "{}\n[[limit]]\nchannel = \"axle.rear.fz_n\"\nshutdown_low = 0\n\
         [[limit]]\nchannel = \"unit.rear.speed_error_radps\"\nwarn_low = -5\nwarn_high = 5\n",
        builtin("truck-6x6")
    ));
    let rear_axle = rig.axles.iter().position(|a| a.id == "rear").unwrap();
    let rear_unit = rig.unit("rear").unwrap().0;
    assert_eq!(
        rig.limits[0].channel,
        Channel::Axle {
            axle: rear_axle,
            field: AxleChannel::FzN
        }
    );
    assert_eq!(
        rig.limits[1].channel,
        Channel::Unit {
            unit: rear_unit,
            field: UnitChannel::SpeedErrorRadps
        }
    );
    // Equal warn and shutdown levels, and warn-only limits with a reaction, are fine.
    ok(&car_with_limit(
        "channel = \"plant.accel_mps2\"\nwarn_high = 8\nshutdown_high = 8\nreaction = \"warn\"",
    ));
    ok(&car_with_limit(
        "channel = \"plant.accel_mps2\"\nwarn_low = -9\ndelay_s = 60",
    ));
}

#[test]
fn limit_channel_errors_list_what_exists() {
    let e = err(&car_with_limit(
        "channel = \"axle.middle.slip\"\nwarn_high = 0.2",
    ));
    assert_key(
        &e,
        "limit[0].channel",
        &["'axle.middle.slip'", "axle 'middle'", "front, rear"],
    );
    let e = err(&car_with_limit(
        "channel = \"unit.rear.torque_nm\"\nwarn_high = 1",
    ));
    assert_key(
        &e,
        "limit[0].channel",
        &[
            "no channel 'torque_nm'",
            "shaft_torque_nm",
            "speed_error_radps",
        ],
    );
    let e = err(&car_with_limit("channel = \"unit.rear\"\nwarn_high = 1"));
    assert_key(
        &e,
        "limit[0].channel",
        &["unit.<unit id>.<field>", "shaft_speed_radps"],
    );
    let e = err(&car_with_limit(
        "channel = \"plant.speed_kmh\"\nwarn_high = 1",
    ));
    assert_key(
        &e,
        "limit[0].channel",
        &["plant.speed_mps or plant.accel_mps2"],
    );
    let e = err(&car_with_limit(
        "channel = \"wheel.front.slip\"\nwarn_high = 1",
    ));
    assert_key(
        &e,
        "limit[0].channel",
        &[
            "not a channel",
            "plant.<field>",
            "axle.<axle id>.<field>",
            "unit.<unit id>.<field>",
        ],
    );
    let e = err(&car_with_limit("channel = \"\"\nwarn_high = 1"));
    assert_key(&e, "limit[0].channel", &["not a channel"]);
    let e = err(&car_with_limit("warn_high = 1"));
    assert_key(&e, "limit[0].channel", &["missing field `channel`"]);
    let e = err(&car_with_limit("channel = \"plant.speed\"\nwarn_high = 1"));
    assert_key(&e, "limit[0].channel", &["did you mean 'plant.speed_mps'?"]);
    // Suggestions for a near miss.
    let e = err(&car_with_limit(
        "channel = \"unit.raer.shaft_torque_nm\"\nwarn_high = 1",
    ));
    assert_key(
        &e,
        "limit[0].channel",
        &["did you mean 'unit.rear.shaft_torque_nm'?"],
    );
}

#[test]
fn limit_level_errors_name_the_key() {
    let limit = |levels: &str| car_with_limit(&format!("channel = \"plant.speed_mps\"\n{levels}"));
    let e = err(&limit(""));
    assert_key(
        &e,
        "limit[0]",
        &[
            "no level",
            "warn_low, warn_high, shutdown_low, shutdown_high",
        ],
    );
    let e = err(&limit("warn_low = 5\nwarn_high = 5"));
    assert_key(&e, "limit[0].warn_high", &["above warn_low (5), got 5"]);
    let e = err(&limit("shutdown_low = 10\nshutdown_high = -10"));
    assert_key(
        &e,
        "limit[0].shutdown_high",
        &["above shutdown_low (10), got -10"],
    );
    // Across the kinds too: nothing could be free of a warning or a shutdown.
    let e = err(&limit("shutdown_low = 10\nwarn_high = 5"));
    assert_key(&e, "limit[0].warn_high", &["above shutdown_low (10)"]);
    let e = err(&limit("warn_high = 50\nshutdown_high = 40"));
    assert_key(
        &e,
        "limit[0].warn_high",
        &["not be above shutdown_high (40), got 50"],
    );
    let e = err(&limit("warn_low = -50\nshutdown_low = -40"));
    assert_key(
        &e,
        "limit[0].warn_low",
        &["not be below shutdown_low (-40), got -50"],
    );
    for level in ["warn_low", "warn_high", "shutdown_low", "shutdown_high"] {
        let e = err(&limit(&format!("{level} = nan")));
        assert_key(&e, &format!("limit[0].{level}"), &["finite", "NaN"]);
        let e = err(&limit(&format!("{level} = -inf")));
        assert_key(&e, &format!("limit[0].{level}"), &["finite", "-inf"]);
        let e = err(&limit(&format!("{level} = \"high\"")));
        assert_key(&e, &format!("limit[0].{level}"), &["expected a number"]);
    }
    for bad in ["-0.1", "60.5", "nan"] {
        let e = err(&limit(&format!("shutdown_high = 40\ndelay_s = {bad}")));
        assert_key(&e, "limit[0].delay_s", &["between 0 and 60 s"]);
    }
    let e = err(&limit("shutdown_high = 40\nreaction = \"stop\""));
    assert_key(
        &e,
        "limit[0].reaction",
        &["'stop'", "\"warn\", \"controlled_stop\" or \"torque_off\""],
    );
    let e = err(&limit("shutdown_high = 40\nshutdown_hi = 4"));
    assert_key(
        &e,
        "limit[0].shutdown_hi",
        &["unknown field", "`shutdown_high`"],
    );
    // The index is the table's: errors in the second limit name limit[1].
    let e = err(&car_with(
        "[[limit]]\nchannel = \"plant.speed_mps\"\nshutdown_high = 45\n\
         [[limit]]\nchannel = \"plant.speed_mps\"\nwarn_high = 50\nshutdown_high = 45",
    ));
    assert_key(&e, "limit[1].warn_high", &["shutdown_high (45)"]);
    assert_eq!(e.0.len(), 1, "{e}");
}

#[test]
fn unit_plausibility_limits() {
    let rig = ok(&car().replace(
        "inertia_kgm2 = 0.06",
        "inertia_kgm2 = 0.06\ntorque_limit_nm = 420\nspeed_limit_rpm = 15000",
    ));
    assert_eq!(rig.units[1].torque_limit_nm, 420.0);
    assert_eq!(rig.units[1].speed_limit_radps, 15_000.0 * PI / 30.0);
    assert!((rig.units[1].speed_limit_radps - 1_570.796_326_794_896_6).abs() < 1e-9);
    // The other unit keeps its defaults.
    assert_eq!(rig.units[0].torque_limit_nm, 450.0);
    assert_eq!(rig.units[0].speed_limit_radps, 1.2 * 13_000.0 * PI / 30.0);
    // CAN units take them too, on the simulated and on a real interface.
    let can = builtin("awd-car-can").replace(
        "rotor_inertia_kgm2 = 0.06",
        "rotor_inertia_kgm2 = 0.06\ntorque_limit_nm = 400\nspeed_limit_rpm = 14000",
    );
    let rig = ok(&can);
    assert_eq!(rig.units[1].torque_limit_nm, 400.0);
    assert_eq!(rig.units[1].speed_limit_radps, 14_000.0 * PI / 30.0);
    let real = can
        .replace("\ninterface = \"sim\"", "\ninterface = \"vcan0\"")
        .replace("mode = \"lockstep\"", "mode = \"realtime\"");
    let rig = ok(&real);
    assert_eq!(rig.units[1].torque_limit_nm, 400.0);
    assert_eq!(rig.units[1].speed_limit_radps, 14_000.0 * PI / 30.0);
    // Errors name the unit's key.
    for bad in ["0", "-5", "nan", "inf"] {
        let e = err(&car().replace(
            "inertia_kgm2 = 0.06",
            &format!("inertia_kgm2 = 0.06\ntorque_limit_nm = {bad}"),
        ));
        assert_key(
            &e,
            "unit[1].torque_limit_nm",
            &["between 0.1 and 1000000 N·m"],
        );
        let e = err(&car().replace(
            "inertia_kgm2 = 0.06",
            &format!("inertia_kgm2 = 0.06\nspeed_limit_rpm = {bad}"),
        ));
        assert_key(
            &e,
            "unit[1].speed_limit_rpm",
            &["between 10 and 100000 rpm"],
        );
    }
    let e = err(&car().replace(
        "inertia_kgm2 = 0.06",
        "inertia_kgm2 = 0.06\nspeed_limit_radps = 1500",
    ));
    assert_key(
        &e,
        "unit[1].speed_limit_radps",
        &["unknown field", "did you mean `speed_limit_rpm`?", "rpm"],
    );
}

#[test]
fn config_words_round_trip() {
    for r in [
        Reaction::Warn,
        Reaction::ControlledStop,
        Reaction::TorqueOff,
    ] {
        assert_eq!(Reaction::parse(r.name()), Some(r));
    }
    for f in [InvalidFeedback::Fault, InvalidFeedback::Reject] {
        assert_eq!(InvalidFeedback::parse(f.name()), Some(f));
    }
    for c in VehicleChannel::ALL {
        assert_eq!(VehicleChannel::parse(c.name()), Some(c));
    }
    for c in AxleChannel::ALL {
        assert_eq!(AxleChannel::parse(c.name()), Some(c));
    }
    for c in UnitChannel::ALL {
        assert_eq!(UnitChannel::parse(c.name()), Some(c));
    }
}
