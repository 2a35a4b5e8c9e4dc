//! A corpus of broken rig files, each made from the built-in `awd-car` by one edit: every one is
//! refused, and the message names the file, the exact key and why (and, for TOML errors, the
//! line and column).

mod common;

use common::{named, refused};
use hilrig_config::{BUILTIN_RIGS, parse};

fn car() -> String {
    BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == "awd-car")
        .map(|(_, t)| t.to_string())
        .unwrap()
}

/// The car with the first `from` replaced by `to` (which must be there: a test whose edit
/// misses would pass for the wrong reason).
fn edit(from: &str, to: &str) -> String {
    let text = car();
    assert!(text.contains(from), "the awd-car text has no {from:?}");
    text.replacen(from, to, 1)
}

/// The car with `extra` appended.
fn append(extra: &str) -> String {
    format!("{}\n{extra}\n", car())
}

#[test]
fn toml_syntax_error_has_line_and_column() {
    let label = "broken/syntax.toml";
    let e = refused(label, &edit("[vehicle]", "[vehicle"));
    assert_eq!(e.0.len(), 1, "{e}");
    let e = &e.0[0];
    assert_eq!(e.position, Some((9, 9)), "{e}");
    assert!(
        e.reason.contains("expected `]`") && e.reason.contains("`[vehicle`"),
        "{e}"
    );
    // Not TOML: no key can be trusted, the line and column say where.
    assert_eq!(e.key, "");
    assert!(e.to_string().starts_with("broken/syntax.toml:9:9: "), "{e}");

    let label = "broken/syntax-value.toml";
    let e = refused(label, &edit("rate_hz = 1000", "rate_hz = 10 00"));
    assert_eq!(e.0[0].position.map(|(line, _)| line), Some(7), "{e}");
    assert!(
        e.to_string().contains("rate_hz = 10 00"),
        "quotes the line: {e}"
    );

    let label = "broken/duplicate-key.toml";
    let e = refused(
        label,
        &edit("rate_hz = 1000", "rate_hz = 1000\nrate_hz = 500"),
    );
    assert_eq!(e.0[0].position, Some((8, 1)), "{e}");
    assert!(
        e.0[0].reason.contains("duplicate key, in `rate_hz = 500`"),
        "{e}"
    );
}

#[test]
fn wrong_type() {
    let label = "broken/wrong-type.toml";
    let e = refused(label, &edit("mass_kg = 1850.0", "mass_kg = \"1850 kg\""));
    let e = named(
        &e,
        label,
        "vehicle.mass_kg",
        &["invalid type", "string", "expected a number"],
    );
    assert_eq!(e.position, Some((10, 11)));

    let label = "broken/negative-count.toml";
    let e = refused(
        label,
        &edit(
            "rate_hz = 1000",
            "rate_hz = 1000\nstale_feedback_ticks = -1",
        ),
    );
    named(
        &e,
        label,
        "rig.stale_feedback_ticks",
        &["-1", "expected a whole number ≥ 0"],
    );

    let label = "broken/tyre.toml";
    let e = refused(label, &edit("tyre = \"dry_asphalt\"", "tyre = 0.9"));
    named(
        &e,
        label,
        "axle[0].tyre",
        &["preset name", "{ mu_max, slip_at_peak }"],
    );
}

#[test]
fn misspelt_key() {
    let label = "broken/misspelt.toml";
    let e = refused(
        label,
        &edit("rolling_coeff = 0.009", "rolling_coef = 0.009"),
    );
    let e = named(
        &e,
        label,
        "vehicle.rolling_coef",
        &["unknown field", "did you mean `rolling_coeff`?"],
    );
    assert_eq!(e.position, Some((14, 1)));

    // In an array of tables, the index is the table's.
    let label = "broken/misspelt-axle.toml";
    let e = refused(label, &edit("x_m = -1.55", "xm = -1.55"));
    named(
        &e,
        label,
        "axle[1].xm",
        &["unknown field", "did you mean `x_m`?"],
    );

    let label = "broken/misspelt-section.toml";
    let e = refused(label, &append("[safty]\nstop_decel_mps2 = 4"));
    named(
        &e,
        label,
        "safty",
        &["unknown field", "did you mean `safety`?"],
    );
}

#[test]
fn missing_required_key() {
    let label = "broken/missing.toml";
    let text = car();
    let rear = text.find("id = \"rear\"").unwrap();
    let text = format!(
        "{}{}",
        &text[..rear],
        text[rear..].replacen("wheel_radius_m = 0.33\n", "", 1)
    );
    let e = refused(label, &text);
    let e = named(
        &e,
        label,
        "axle[1].wheel_radius_m",
        &["missing field `wheel_radius_m`"],
    );
    assert_eq!(e.position, Some((27, 1)), "at the table's header");

    let label = "broken/missing-name.toml";
    let e = refused(label, &edit("name = \"awd-car\"", ""));
    named(&e, label, "rig.name", &["missing field `name`"]);

    let label = "broken/missing-section.toml";
    let text = car();
    let (head, tail) = text.split_at(text.find("[vehicle]").unwrap());
    let tail = &tail[tail.find("[[axle]]").unwrap()..];
    let e = refused(label, &format!("{head}{tail}"));
    named(&e, label, "vehicle", &["missing field `vehicle`"]);

    // Inside an inline table: the key path goes through it.
    let label = "broken/missing-inline.toml";
    let e = refused(
        label,
        &edit(
            "cd_a_m2 = 0.62           # drag coefficient × frontal area\nair_density_kgpm3 = 1.2\nrolling_coeff = 0.009",
            "road_load = { a_n = 150, b_n_per_mps = 2 }",
        ),
    );
    named(
        &e,
        label,
        "vehicle.road_load.c_n_per_mps2",
        &["missing field `c_n_per_mps2`"],
    );
}

#[test]
fn wrong_units_in_the_key_name() {
    let label = "broken/mass-lb.toml";
    let e = refused(label, &edit("mass_kg = 1850.0", "mass_lb = 4079.0"));
    named(
        &e,
        label,
        "vehicle.mass_lb",
        &[
            "unknown field",
            "did you mean `mass_kg`?",
            "give the value in kg",
        ],
    );

    let label = "broken/max-speed-kmh.toml";
    let e = refused(
        label,
        &edit("max_speed_rpm = 13000.0", "max_speed_kmh = 250"),
    );
    named(
        &e,
        label,
        "unit[0].max_speed_kmh",
        &["unknown field", "did you mean `max_speed_rpm`?", "in rpm"],
    );

    let label = "broken/no-unit.toml";
    let e = refused(label, &edit("cg_height_m = 0.55", "cg_height = 0.55"));
    named(
        &e,
        label,
        "vehicle.cg_height",
        &["did you mean `cg_height_m`?", "in m"],
    );
}

#[test]
fn negative_mass() {
    let label = "broken/negative-mass.toml";
    let e = refused(label, &edit("mass_kg = 1850.0", "mass_kg = -1850.0"));
    named(
        &e,
        label,
        "vehicle.mass_kg",
        &["must be between 1 and 1000000 kg (the plausible range), got -1850 kg"],
    );
    let label = "broken/nan-mass.toml";
    let e = refused(label, &edit("mass_kg = 1850.0", "mass_kg = nan"));
    named(
        &e,
        label,
        "vehicle.mass_kg",
        &["1000000 kg (the plausible range), got NaN"],
    );
    // Positive but implausible: a tick would take 25 ms.
    let label = "broken/tiny-mass.toml";
    let e = refused(label, &edit("mass_kg = 1850.0", "mass_kg = 1e-300"));
    named(
        &e,
        label,
        "vehicle.mass_kg",
        &["between 1 and 1000000 kg", "got 1e-300 kg"],
    );
}

#[test]
fn rate_out_of_range() {
    for (rate, shown) in [
        ("50", "50"),
        ("20000.5", "20000.5"),
        ("inf", "inf"),
        ("0", "0"),
    ] {
        let label = format!("broken/rate-{rate}.toml");
        let e = refused(
            &label,
            &edit("rate_hz = 1000", &format!("rate_hz = {rate}")),
        );
        named(
            &e,
            &label,
            "rig.rate_hz",
            &["between 100 and 10000 Hz", &format!("got {shown} Hz")],
        );
    }
}

#[test]
fn lockstep_yield_defaults_to_a_millisecond_and_is_bounded() {
    let rig = parse(&car(), "car.toml", None).expect("the built-in car parses");
    assert_eq!(rig.timing.lockstep_yield_us, 1000);
    let off = parse(&append("[timing]\nlockstep_yield_us = 0"), "off.toml", None).unwrap();
    assert_eq!(off.timing.lockstep_yield_us, 0);
    let label = "broken/yield.toml";
    let e = refused(label, &append("[timing]\nlockstep_yield_us = 200000"));
    named(
        &e,
        label,
        "timing.lockstep_yield_us",
        &["200000 µs", "at most 100000 µs"],
    );
}

#[test]
fn unit_driving_no_axle() {
    let label = "broken/orphan-unit.toml";
    let e = refused(
        label,
        &append("[[unit]]\nid = \"spare\"\nbackend = \"sim\""),
    );
    named(&e, label, "unit[2].id", &["'spare' drives no axle"]);
}

#[test]
fn axle_naming_a_missing_unit() {
    let label = "broken/missing-unit.toml";
    let e = refused(label, &edit("unit = \"rear\"", "unit = \"reer\""));
    named(
        &e,
        label,
        "axle[1].unit",
        &["'reer'", "no [[unit]] has that id", "(units: front, rear)"],
    );
}

#[test]
fn duplicate_unit_ids() {
    let label = "broken/duplicate-unit.toml";
    let text = car();
    let second = text.rfind("id = \"rear\"").unwrap();
    let text = format!("{}id = \"front\"{}", &text[..second], &text[second + 11..]);
    let e = refused(label, &text);
    named(&e, label, "unit[1].id", &["'front' is used twice"]);
}

#[test]
fn bad_mode_word() {
    let label = "broken/mode.toml";
    let e = refused(label, &edit("mode = \"lockstep\"", "mode = \"real-time\""));
    named(
        &e,
        label,
        "rig.mode",
        &["'real-time' is not a mode", "\"lockstep\" or \"realtime\""],
    );
    let label = "broken/dyno-mode.toml";
    let e = refused(
        label,
        &edit(
            "inertia_kgm2 = 0.06",
            "inertia_kgm2 = 0.06\n[unit.dyno]\nmode = \"position\"",
        ),
    );
    named(
        &e,
        label,
        "unit[1].dyno.mode",
        &["'position' is not a dyno mode", "\"speed\" or \"torque\""],
    );
}

#[test]
fn bad_limit_channel() {
    let label = "broken/limit-channel.toml";
    let e = refused(
        label,
        &append(
            "[[limit]]\nchannel = \"plant.speed_mps\"\nshutdown_high = 45\n\
             [[limit]]\nchannel = \"plant.speed_mps\"\nwarn_high = 40\n\
             [[limit]]\nchannel = \"unit.middle.shaft_torque_nm\"\nshutdown_high = 500",
        ),
    );
    named(
        &e,
        label,
        "limit[2].channel",
        &["names unit 'middle'", "(units: front, rear)"],
    );
    let label = "broken/limit-field.toml";
    let e = refused(
        label,
        &append("[[limit]]\nchannel = \"axle.rear.sleep\"\nwarn_high = 0.2"),
    );
    named(
        &e,
        label,
        "limit[0].channel",
        &[
            "no channel 'sleep'",
            "slip, fz_n",
            "did you mean 'axle.rear.slip'?",
        ],
    );
}

#[test]
fn limit_low_not_below_high() {
    let label = "broken/limit-order.toml";
    let e = refused(
        label,
        &append("[[limit]]\nchannel = \"axle.front.slip\"\nwarn_low = 0.3\nwarn_high = -0.3"),
    );
    named(
        &e,
        label,
        "limit[0].warn_high",
        &["must be above warn_low (0.3), got -0.3"],
    );
}

#[test]
fn warn_outside_the_shutdown_band() {
    let label = "broken/limit-band.toml";
    let e = refused(
        label,
        &append(
            "[[limit]]\nchannel = \"unit.rear.shaft_speed_radps\"\nwarn_high = 1500\n\
             shutdown_high = 1400",
        ),
    );
    named(
        &e,
        label,
        "limit[0].warn_high",
        &[
            "must not be above shutdown_high (1400), got 1500",
            "before the shutdown",
        ],
    );
}

#[test]
fn on_unit_lost_warn_is_refused() {
    let label = "broken/unit-lost-warn.toml";
    let e = refused(label, &append("[safety]\non_unit_lost = \"warn\""));
    named(
        &e,
        label,
        "safety.on_unit_lost",
        &[
            "a lost unit cannot be ignored",
            "\"controlled_stop\" or \"torque_off\"",
        ],
    );
}

#[test]
fn bad_reaction_word() {
    let label = "broken/reaction.toml";
    let e = refused(
        label,
        &append(
            "[[limit]]\nchannel = \"plant.accel_mps2\"\nshutdown_low = -12\nreaction = \"e-stop\"",
        ),
    );
    named(
        &e,
        label,
        "limit[0].reaction",
        &[
            "'e-stop' is not a reaction",
            "\"warn\", \"controlled_stop\" or \"torque_off\"",
        ],
    );
}

#[test]
fn every_problem_is_reported_in_one_pass() {
    let label = "broken/many.toml";
    let text = edit("mass_kg = 1850.0", "mass_kg = -1")
        .replacen("rate_hz = 1000", "rate_hz = 5", 1)
        .replacen("unit = \"rear\"", "unit = \"reer\"", 1)
        + "\n[safety]\non_unit_lost = \"warn\"\nstop_decel_mps2 = 0\n\
           [[limit]]\nchannel = \"plant.speed\"\nwarn_high = 1\n";
    let e = refused(label, &text);
    for key in [
        "vehicle.mass_kg",
        "rig.rate_hz",
        "axle[1].unit",
        "safety.on_unit_lost",
        "safety.stop_decel_mps2",
        "limit[0].channel",
    ] {
        named(&e, label, key, &[]);
    }
}

/// The car with its rear unit on host "stand-b".
fn remote_car(hosts: &str) -> String {
    let text = edit(
        "inertia_kgm2 = 0.06\n",
        "inertia_kgm2 = 0.06\nhost = \"stand-b\"\nlatency_budget_ticks = 2\n",
    );
    format!("{text}\n{hosts}\n")
}

#[test]
fn remote_units_need_known_hosts_a_plant_host_and_tcp_endpoints() {
    let hosts = "[[host]]\nname = \"control\"\nlisten = [\"tcp/10.0.0.1:7447\"]\n\n\
                 [[host]]\nname = \"stand-b\"\nlisten = [\"tcp/10.0.0.2:7447\"]\n";
    // Accepted as written, with plant_host (and an insecure link: the credentials' own test is
    // in credentials.rs).
    let good = remote_car(hosts).replacen(
        "rate_hz = 1000",
        "rate_hz = 1000\nplant_host = \"control\"\ninsecure_link = true",
        1,
    );
    let rig = parse(&good, "remote.toml", None).expect("a valid two-host rig");
    assert!(rig.is_remote(&rig.units[1]) && !rig.is_remote(&rig.units[0]));
    assert_eq!(rig.units[1].latency_budget_ticks, 2);
    assert_eq!(rig.units[1].stale_feedback_ticks, rig.stale_feedback_ticks);

    let label = "broken/no-plant-host.toml";
    let e = refused(label, &remote_car(hosts));
    named(
        &e,
        label,
        "rig.plant_host",
        &["unit[1]", "stand-b", "plant_host"],
    );

    let label = "broken/unknown-host.toml";
    let text = good.replacen("host = \"stand-b\"", "host = \"stand-c\"", 1);
    let e = refused(label, &text);
    named(&e, label, "unit[1].host", &["stand-c", "control, stand-b"]);

    let label = "broken/endpoint.toml";
    let text = good.replacen("tcp/10.0.0.2:7447", "udp/host-b:7447", 1);
    let e = refused(label, &text);
    named(
        &e,
        label,
        "host[1].listen[0]",
        &["udp/host-b:7447", "tcp/ADDRESS:PORT"],
    );

    let label = "broken/budget.toml";
    let text = good.replacen("latency_budget_ticks = 2", "latency_budget_ticks = 500", 1);
    let e = refused(label, &text);
    named(
        &e,
        label,
        "unit[1].latency_budget_ticks",
        &["staleness budget"],
    );
}
