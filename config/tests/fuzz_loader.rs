//! Property tests: whatever text the loader is given, it returns a rig or errors, never panics.
//! Three sources: (a) arbitrary bytes and unicode, (b) the built-in rigs with lines deleted,
//! duplicated, cut or given extreme numbers, (c) tables assembled from the known keys with
//! values of random types. Errors must name the file; a rig must be consistent.

use hilrig_config::{BUILTIN_RIGS, Channel, Rig, parse};
use proptest::prelude::*;

const LABEL: &str = "fuzz.toml";

/// Parses `text`; checks what every answer must satisfy.
fn check(text: &str) -> Result<(), TestCaseError> {
    match parse(text, LABEL, None) {
        Ok(rig) => consistent(&rig),
        Err(errors) => {
            prop_assert!(!errors.0.is_empty());
            for e in &errors.0 {
                prop_assert_eq!(&e.file, LABEL);
                prop_assert!(!e.reason.is_empty(), "an error says why: {:?}", e);
                prop_assert!(e.to_string().starts_with(LABEL));
            }
            Ok(())
        }
    }
}

/// A resolved rig: every index points at something, every limit is finite and positive.
fn consistent(rig: &Rig) -> Result<(), TestCaseError> {
    prop_assert_eq!(rig.axles.len(), rig.vehicle.axles.len());
    for unit in &rig.units {
        prop_assert!(unit.axle < rig.axles.len());
        prop_assert!(unit.torque_limit_nm.is_finite() && unit.torque_limit_nm > 0.0);
        prop_assert!(unit.speed_limit_radps.is_finite() && unit.speed_limit_radps > 0.0);
    }
    for axle in &rig.axles {
        prop_assert!(axle.unit.is_none_or(|u| u < rig.units.len()));
    }
    prop_assert!(rig.safety.stop_decel_mps2 > 0.0 && rig.safety.stop_decel_mps2 <= 15.0);
    // The energy equipment is what the plant can build: the model's own validation passes.
    if let Some(energy) = &rig.energy {
        prop_assert!(energy.validate().is_ok(), "{:?}", energy);
    }
    for unit in rig.units.iter().filter(|u| u.is_virtual()) {
        prop_assert!(unit.host.is_none() && unit.latency_budget_ticks == 0);
    }
    for limit in &rig.limits {
        match limit.channel {
            Channel::Vehicle(_) => {}
            Channel::Axle { axle, .. } => prop_assert!(axle < rig.axles.len()),
            Channel::Unit { unit, .. } => prop_assert!(unit < rig.units.len()),
        }
        let levels = [
            limit.warn_low,
            limit.warn_high,
            limit.shutdown_low,
            limit.shutdown_high,
        ];
        prop_assert!(levels.iter().any(Option::is_some));
        prop_assert!(levels.iter().flatten().all(|v| v.is_finite()));
        prop_assert!((0.0..=60.0).contains(&limit.delay_s));
    }
    Ok(())
}

// (b) -------------------------------------------------------------------------------------

/// Numbers that break naive code: NaN, infinities, extremes, zero, negatives, overflow.
const NASTY_NUMBERS: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "0",
    "0.0",
    "-0.0",
    "-1",
    "-1e-300",
    "1e-300",
    "5e-324",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e400",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "0x7fffffff",
    "1_000_000",
    "4294967296",
];

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => prop::sample::select(NASTY_NUMBERS).prop_map(str::to_string),
        1 => any::<i64>().prop_map(|i| i.to_string()),
        1 => any::<f64>()
            .prop_filter("TOML spells these nan and inf", |f| f.is_finite())
            .prop_map(|f| format!("{f:e}")),
        1 => (-1e4f64..1e4).prop_map(|f| format!("{f:?}")),
    ]
}

#[derive(Clone, Debug)]
enum Mutation {
    Delete(usize),
    Duplicate(usize),
    /// Replace the line's first number by this text.
    Number(usize, String),
    /// Cut the line after this many characters.
    Cut(usize, usize),
    Swap(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        2 => any::<usize>().prop_map(Mutation::Delete),
        2 => any::<usize>().prop_map(Mutation::Duplicate),
        5 => (any::<usize>(), number()).prop_map(|(l, n)| Mutation::Number(l, n)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(l, c)| Mutation::Cut(l, c)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::Swap(a, b)),
    ]
}

/// The first number of `line` (after its `=`), as a byte range.
fn first_number(line: &str) -> Option<std::ops::Range<usize>> {
    let after = line.find('=')? + 1;
    let bytes = line.as_bytes();
    let start = (after..bytes.len()).find(|&i| {
        bytes[i].is_ascii_digit()
            || (matches!(bytes[i], b'-' | b'+') && bytes.get(i + 1).is_some_and(u8::is_ascii_digit))
    })?;
    let end = (start + 1..bytes.len())
        .find(|&i| {
            !(bytes[i].is_ascii_alphanumeric() || matches!(bytes[i], b'.' | b'_' | b'+' | b'-'))
        })
        .unwrap_or(bytes.len());
    Some(start..end)
}

fn mutate(text: &str, mutations: &[Mutation]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for m in mutations {
        if lines.is_empty() {
            break;
        }
        let n = lines.len();
        match m {
            Mutation::Delete(l) => {
                lines.remove(l % n);
            }
            Mutation::Duplicate(l) => {
                let line = lines[l % n].clone();
                lines.insert(l % n, line);
            }
            Mutation::Number(l, number) => {
                // The l-th line holding a number, so most mutations change one.
                let with_numbers: Vec<usize> = (0..n)
                    .filter(|&i| first_number(&lines[i]).is_some())
                    .collect();
                if let Some(&i) = with_numbers.get(l % with_numbers.len().max(1)) {
                    let range = first_number(&lines[i]).expect("has a number");
                    lines[i].replace_range(range, number);
                }
            }
            Mutation::Cut(l, c) => {
                let line = &mut lines[l % n];
                let chars = line.chars().count();
                if chars > 0 {
                    *line = line.chars().take(c % chars).collect();
                }
            }
            Mutation::Swap(a, b) => lines.swap(a % n, b % n),
        }
    }
    lines.join("\n")
}

/// A rig with virtual units and every `[energy]` table, so that mutations reach that code too.
const VIRTUAL_HYBRID: &str = r#"
[rig]
name = "virtual-hybrid"
rate_hz = 1000

[vehicle]
mass_kg = 24000.0

[[axle]]
id = "front"
unit = "front"
wheel_radius_m = 0.53
inertia_kgm2 = 35.0
gear_ratio = 5.0

[[axle]]
id = "rear"
unit = "rear"
wheel_radius_m = 0.53
inertia_kgm2 = 35.0
gear_ratio = 5.0

[[unit]]
id = "front"
backend = "virtual"
model = "induction"

[[unit]]
id = "rear"
backend = "virtual"
peak_torque_nm = 1900.0
max_power_kw = 170.0
max_speed_rpm = 2600.0
inertia_kgm2 = 1.5

[energy]
preset = "truck_6x6_hybrid"
dispatch = "power_flow"

[energy.genset]
max_power_kw = 370.0
time_constant_s = 0.8
bsfc_g_per_kwh = 200.0
generator_efficiency = 0.95

[energy.dc_link]
capacitance_mf = 6.0
nominal_voltage_v = 750.0
min_voltage_v = 600.0
max_voltage_v = 900.0

[energy.storage]
kind = "supercap"
capacitance_f = 15.75
esr_ohm = 0.072
min_voltage_v = 250.0
max_voltage_v = 500.0
initial_voltage_v = 400.0
target_voltage_v = 400.0
max_current_a = 500.0
max_power_kw = 200.0

[energy.brake_resistor]
resistance_ohm = 1.3
max_power_kw = 510.0
threshold_voltage_v = 820.0

[energy.power_flow]
voltage_time_constant_s = 0.02
storage_recharge_time_constant_s = 30.0
"#;

fn builtin_text() -> impl Strategy<Value = &'static str> {
    prop_oneof![
        3 => Just(BUILTIN_RIGS[0].1),
        1 => prop::sample::select(BUILTIN_RIGS).prop_map(|(_, text)| text),
        1 => Just(VIRTUAL_HYBRID),
    ]
}

// (c) -------------------------------------------------------------------------------------

/// Every table and its keys, as `raw` declares them.
const SECTIONS: &[(&str, &[&str])] = &[
    (
        "[rig]",
        &[
            "name",
            "mode",
            "rate_hz",
            "stale_feedback_ticks",
            "lockstep_timeout_s",
        ],
    ),
    (
        "[vehicle]",
        &[
            "mass_kg",
            "cg_height_m",
            "cd_a_m2",
            "air_density_kgpm3",
            "rolling_coeff",
            "wind_mps",
            "road_load",
            "road_load_epa",
            "road_load_wltp",
        ],
    ),
    (
        "[[axle]]",
        &[
            "id",
            "unit",
            "x_m",
            "wheel_radius_m",
            "inertia_kgm2",
            "gear_ratio",
            "gear_efficiency",
            "gear_efficiency_drive",
            "gear_efficiency_overrun",
            "brake_torque_max_nm",
            "tyre",
            "relaxation_length_m",
            "stiffness_rel",
        ],
    ),
    (
        "[[unit]]",
        &[
            "id",
            "backend",
            "model",
            "sensorless",
            "magnetising_inductance_h",
            "wake",
            "cpu",
            "fifo_priority",
            "peak_torque_nm",
            "max_power_kw",
            "max_speed_rpm",
            "torque_time_constant_s",
            "efficiency",
            "inertia_kgm2",
            "rotor_inertia_kgm2",
            "regen_torque_max_nm",
            "watchdog_s",
            "safe_ramp_radps2",
            "torque_limit_nm",
            "speed_limit_rpm",
            "host",
            "latency_budget_ticks",
            "stale_feedback_ticks",
        ],
    ),
    (
        "[unit.dyno]",
        &[
            "mode",
            "inertia_kgm2",
            "torque_max_nm",
            "power_max_kw",
            "torque_time_constant_s",
            "speed_bandwidth_radps",
        ],
    ),
    (
        "[unit.can]",
        &[
            "interface",
            "reading_timeout_s",
            "inject_bad_frames_every",
            "dbc",
            "dyno_speed_setpoint",
            "dyno_accel_setpoint",
            "dyno_mode",
            "dyno_mode_speed_value",
            "dyno_mode_torque_value",
            "dyno_mode_standby_value",
            "pu_torque_request",
            "alive_counters",
            "command_constants",
            "torque_sensor",
            "shaft_speed",
            "dyno_torque",
            "dyno_fault",
            "pu_fault",
        ],
    ),
    ("[[bogie]]", &["axles"]),
    ("[road]", &["grade_profile"]),
    ("[[road.friction]]", &["from_m", "to_m", "scale", "surface"]),
    (
        "[driver]",
        &[
            "cycle",
            "pedal_profile",
            "initial_speed_kmh",
            "kp_per_mps",
            "ki_per_m",
            "regen_share",
        ],
    ),
    ("[run]", &["duration_s", "stop_below_kmh"]),
    (
        "[timing]",
        &[
            "overrun_policy",
            "overrun_limit",
            "spin_us",
            "lockstep_yield_us",
            "plant_cpu",
            "plant_fifo_priority",
            "lock_memory",
        ],
    ),
    (
        "[safety]",
        &[
            "stop_decel_mps2",
            "stop_timeout_s",
            "invalid_feedback",
            "on_unit_lost",
        ],
    ),
    ("[energy]", &["preset", "dispatch"]),
    (
        "[energy.genset]",
        &[
            "max_power_kw",
            "time_constant_s",
            "bsfc_g_per_kwh",
            "generator_efficiency",
        ],
    ),
    (
        "[energy.dc_link]",
        &[
            "capacitance_mf",
            "nominal_voltage_v",
            "min_voltage_v",
            "max_voltage_v",
        ],
    ),
    (
        "[energy.storage]",
        &[
            "kind",
            "capacity_ah",
            "ocv_empty_v",
            "ocv_full_v",
            "internal_resistance_ohm",
            "soc_min",
            "soc_max",
            "initial_soc",
            "target_soc",
            "max_discharge_power_kw",
            "max_charge_power_kw",
            "capacitance_f",
            "esr_ohm",
            "min_voltage_v",
            "max_voltage_v",
            "initial_voltage_v",
            "target_voltage_v",
            "max_power_kw",
            "max_current_a",
        ],
    ),
    (
        "[energy.brake_resistor]",
        &[
            "kind",
            "resistance_ohm",
            "max_power_kw",
            "threshold_voltage_v",
        ],
    ),
    (
        "[energy.power_flow]",
        &[
            "voltage_time_constant_s",
            "storage_recharge_time_constant_s",
        ],
    ),
    (
        "[[limit]]",
        &[
            "channel",
            "warn_low",
            "warn_high",
            "shutdown_low",
            "shutdown_high",
            "delay_s",
            "reaction",
        ],
    ),
];

/// Words the keys accept (and some they do not). No path that exists on disk.
const WORDS: &[&str] = &[
    "front",
    "rear",
    "middle",
    "awd-car",
    "sim",
    "can",
    "virtual",
    "truck_6x6",
    "truck_6x6_hybrid",
    "mining_dump_truck",
    "power_flow",
    "open_loop",
    "battery",
    "supercap",
    "resistor",
    "none",
    "stand-b",
    "lockstep",
    "realtime",
    "warn",
    "controlled_stop",
    "torque_off",
    "fault",
    "reject",
    "speed",
    "torque",
    "envelope",
    "induction",
    "event",
    "busy_poll",
    "count",
    "fault_after_consecutive",
    "fault_after_budget",
    "builtin:hilrig-default",
    "builtin:accel-brake",
    "builtin:hill-18",
    "builtin:nope",
    "coast",
    "dry_asphalt",
    "ice",
    "mf_wet",
    "builtin:hilrig-stand",
    "vcan0",
    "",
    "plant.speed_mps",
    "plant.accel_mps2",
    "axle.front.slip",
    "axle.rear.fz_n",
    "axle.front.shaft_speed_setpoint_radps",
    "unit.rear.shaft_torque_nm",
    "unit.front.speed_error_radps",
    "axle.rear.nope",
    "unit..",
    "a.b.c.d",
    "ünïcödé ✓",
    "no-such-file.csv",
    "no-such.dbc",
    "xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx",
];

fn toml_string(s: &str) -> String {
    format!("{s:?}")
}

/// A TOML value of a random type.
fn value() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        4 => number(),
        3 => prop::sample::select(WORDS).prop_map(toml_string),
        1 => any::<bool>().prop_map(|b| b.to_string()),
        1 => "[a-z_ .]{0,12}".prop_map(|s| toml_string(&s)),
        1 => Just("1979-05-27T07:32:00Z".to_string()),
    ];
    leaf.prop_recursive(2, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec(
                (
                    prop::sample::select(
                        &[
                            "message",
                            "signal",
                            "negate",
                            "value",
                            "a_n",
                            "b_n_per_mps",
                            "c_n_per_mps2",
                            "mu_max",
                            "slip_at_peak",
                            "b",
                            "c",
                            "d",
                            "e",
                            "c1",
                            "f0_n",
                            "x",
                        ][..]
                    ),
                    inner
                ),
                0..4
            )
            .prop_map(|kv| {
                let mut seen = Vec::new();
                let pairs: Vec<String> = kv
                    .into_iter()
                    .filter(|(k, _)| {
                        let new = !seen.contains(k);
                        seen.push(*k);
                        new
                    })
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect();
                format!("{{ {} }}", pairs.join(", "))
            }),
        ]
    })
}

/// What a key takes, so most values have the right type and reach validation.
fn typed_value(key: &'static str) -> BoxedStrategy<String> {
    const INTEGERS: &[&str] = &[
        "stale_feedback_ticks",
        "latency_budget_ticks",
        "overrun_limit",
        "spin_us",
        "lockstep_yield_us",
        "plant_cpu",
        "plant_fifo_priority",
        "cpu",
        "fifo_priority",
        "inject_bad_frames_every",
    ];
    const WORD_KEYS: &[&str] = &[
        "name",
        "id",
        "unit",
        "backend",
        "model",
        "wake",
        "mode",
        "channel",
        "reaction",
        "invalid_feedback",
        "on_unit_lost",
        "overrun_policy",
        "cycle",
        "surface",
        "interface",
        "dbc",
        "tyre",
        "host",
        "preset",
        "dispatch",
        "kind",
    ];
    let right = if INTEGERS.contains(&key) {
        prop_oneof![
            3 => (0i64..200).prop_map(|i| i.to_string()),
            1 => any::<i64>().prop_map(|i| i.to_string()),
        ]
        .boxed()
    } else if ["sensorless", "lock_memory"].contains(&key) {
        any::<bool>().prop_map(|b| b.to_string()).boxed()
    } else if WORD_KEYS.contains(&key) {
        prop::sample::select(WORDS).prop_map(toml_string).boxed()
    } else if key == "axles" {
        prop::collection::vec(prop::sample::select(WORDS).prop_map(toml_string), 0..4)
            .prop_map(|v| format!("[{}]", v.join(", ")))
            .boxed()
    } else if ["grade_profile", "pedal_profile"].contains(&key) {
        prop::collection::vec(prop::collection::vec(number(), 1..4), 0..5)
            .prop_map(|rows| {
                let rows: Vec<String> =
                    rows.iter().map(|r| format!("[{}]", r.join(", "))).collect();
                format!("[{}]", rows.join(", "))
            })
            .boxed()
    } else {
        prop_oneof![
            3 => number(),
            3 => (-1e3f64..1e3).prop_map(|f| format!("{f:?}")),
        ]
        .boxed()
    };
    prop_oneof![40 => right, 1 => value()].boxed()
}

/// Values for `keys`, in order.
fn values_for(keys: Vec<&'static str>) -> impl Strategy<Value = Vec<(&'static str, String)>> {
    let values: Vec<BoxedStrategy<String>> = keys.iter().map(|k| typed_value(k)).collect();
    values.prop_map(move |values| keys.iter().copied().zip(values).collect())
}

/// The keys a section's table cannot do without.
fn required(header: &str) -> &'static [&'static str] {
    match header {
        "[rig]" => &["name"],
        "[vehicle]" => &["mass_kg"],
        "[[axle]]" => &["id", "wheel_radius_m", "inertia_kgm2"],
        "[[unit]]" => &["id", "backend"],
        "[unit.can]" => &[
            "interface",
            "dbc",
            "dyno_speed_setpoint",
            "dyno_mode",
            "dyno_mode_speed_value",
            "dyno_mode_torque_value",
            "pu_torque_request",
            "torque_sensor",
            "shaft_speed",
        ],
        "[[bogie]]" => &["axles"],
        "[[road.friction]]" => &["from_m", "to_m"],
        "[[limit]]" => &["channel"],
        _ => &[],
    }
}

/// One table of section `s`: its header and values for its required keys (mostly) and a
/// subset of the others.
fn section(s: usize) -> impl Strategy<Value = String> {
    let (header, keys) = SECTIONS[s];
    let needed = required(header);
    let optional: Vec<&'static str> = keys
        .iter()
        .copied()
        .filter(|k| !needed.contains(k))
        .collect();
    let max = optional.len();
    (
        prop::sample::subsequence(optional, 0..=max),
        prop::bool::weighted(0.9),
    )
        .prop_flat_map(move |(mut keys, with_required)| {
            if with_required {
                keys.splice(0..0, needed.iter().copied());
            }
            values_for(keys)
        })
        .prop_map(move |pairs| {
            let mut text = format!("{header}\n");
            for (key, value) in pairs {
                text.push_str(&format!("{key} = {value}\n"));
            }
            text
        })
}

/// One table of any section.
fn table() -> impl Strategy<Value = String> {
    (0..SECTIONS.len()).prop_flat_map(section)
}

/// Tables that extend the car without clashing with its own (new array elements and
/// sections it lacks), so most of them reach validation.
fn car_extension() -> impl Strategy<Value = String> {
    let appendable: Vec<usize> = SECTIONS
        .iter()
        .enumerate()
        .filter(|(_, (h, _))| {
            h.starts_with("[[")
                || h.starts_with("[energy")
                || ["[timing]", "[safety]", "[road]"].contains(h)
        })
        .map(|(i, _)| i)
        .collect();
    prop::collection::vec(prop::sample::select(appendable), 1..5)
        .prop_flat_map(|mut sections| {
            // A plain table once; arrays of tables any number of times.
            let mut seen = Vec::new();
            sections.retain(|s| {
                let keep = SECTIONS[*s].0.starts_with("[[") || !seen.contains(s);
                seen.push(*s);
                keep
            });
            sections.into_iter().map(section).collect::<Vec<_>>()
        })
        .prop_map(|tables| tables.join("\n"))
}

proptest! {
    #![proptest_config(ProptestConfig {
        // 256 by default (fast in a debug build); PROPTEST_CASES=20000 for a deeper run.
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|n| n.parse().ok()).unwrap_or(256),
        // Failures print their minimal input; no regression files are written into the tree.
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        check(&String::from_utf8_lossy(&bytes))?;
    }

    #[test]
    fn random_unicode_never_panics(text in any::<String>()) {
        check(&text)?;
    }

    #[test]
    fn toml_like_noise_never_panics(text in "[\\[\\]a-z_=\"'. 0-9\n#{},+-]{0,400}") {
        check(&text)?;
    }

    #[test]
    fn mutated_builtin_rigs_never_panic(
        text in builtin_text(),
        mutations in prop::collection::vec(mutation(), 1..8),
    ) {
        check(&mutate(text, &mutations))?;
    }

    #[test]
    fn one_extreme_number_never_panics(
        text in builtin_text(),
        line in any::<usize>(),
        number in number(),
    ) {
        // One number changed, nothing else: the text stays TOML, so validation sees it.
        check(&mutate(text, &[Mutation::Number(line, number)]))?;
    }

    #[test]
    fn random_tables_of_known_keys_never_panic(tables in prop::collection::vec(table(), 0..10)) {
        check(&tables.concat())?;
    }

    #[test]
    fn the_car_with_random_tables_never_panics(extra in car_extension()) {
        check(&format!("{}\n{extra}", BUILTIN_RIGS[0].1))?;
    }

    #[test]
    fn inline_profiles_of_extreme_numbers_never_panic(
        grade in prop::collection::vec((number(), number()), 0..6),
        pedals in prop::collection::vec((number(), number(), number()), 0..6),
        zones in prop::collection::vec((number(), number(), number()), 0..3),
    ) {
        // On a cycle without grade, so the grade profile is not refused for that.
        let car = BUILTIN_RIGS[0].1.replace("builtin:hilrig-default", "builtin:accel-brake");
        let rows = |rows: Vec<String>| format!("[{}]", rows.join(", "));
        let grade = rows(grade.iter().map(|(d, g)| format!("[{d}, {g}]")).collect());
        let pedals = rows(pedals.iter().map(|(t, p, b)| format!("[{t}, {p}, {b}]")).collect());
        let zones: String = zones
            .iter()
            .map(|(from, to, scale)| {
                format!("[[road.friction]]\nfrom_m = {from}\nto_m = {to}\nscale = {scale}\n")
            })
            .collect();
        check(&format!("{car}\n[road]\ngrade_profile = {grade}\n{zones}"))?;
        let pedal_car = car.replace(
            "cycle = \"builtin:accel-brake\"",
            &format!("pedal_profile = {pedals}"),
        );
        check(&pedal_car)?;
    }
}

#[test]
fn the_virtual_hybrid_loads_as_the_preset() {
    // The mutation base is a valid rig (else its mutations would only test refusals).
    let rig = parse(VIRTUAL_HYBRID, LABEL, None).unwrap();
    assert!(rig.units.iter().all(|u| u.is_virtual()));
    assert_eq!(
        rig.energy,
        Some(hilrig_model::energy::EnergyParams::truck_6x6_hybrid())
    );
}

#[test]
fn mutations_change_what_they_say() {
    assert_eq!(first_number("rate_hz = 1000   # Hz"), Some(10..14));
    assert_eq!(first_number("x_m = -1.55"), Some(6..11));
    assert_eq!(first_number("id = \"front\""), None);
    let text = "a = 1\nb = \"x\"\nc = 2.5e3";
    assert_eq!(
        mutate(text, &[Mutation::Number(1, "nan".into())]),
        "a = 1\nb = \"x\"\nc = nan"
    );
    assert_eq!(mutate(text, &[Mutation::Delete(4)]), "a = 1\nc = 2.5e3");
    // An extreme number in the car is refused at its key, not by a panic.
    let e = parse(
        &BUILTIN_RIGS[0]
            .1
            .replace("mass_kg = 1850.0", "mass_kg = 1e308"),
        LABEL,
        None,
    );
    assert!(e.is_ok() || e.unwrap_err().to_string().contains("fuzz.toml"));
}
