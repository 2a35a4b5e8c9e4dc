//! Replay of synthetic recordings: a rig run through the plant's core with made-up answers, its
//! commands, states and DC circuit written as the logger writes them (JSON in a minimal MCAP
//! file, shortest round-trip floats, `null` for non-finite), then replayed as is or altered.

use super::*;
use hilrig_ipc_schema::recording::{Value, meta};
use hilrig_report::testing::TestRecording;

/// Two driven axles: a stand and a virtual unit (replay treats both alike).
fn rig_text(energy: &str) -> String {
    format!(
        r#"[rig]
name = "replay-energy"
mode = "lockstep"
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
backend = "sim"
peak_torque_nm = 1900.0
max_power_kw = 170.0
max_speed_rpm = 2600.0
inertia_kgm2 = 1.5
[unit.dyno]
inertia_kgm2 = 3.0
torque_max_nm = 4000.0
power_max_kw = 260.0

[[unit]]
id = "rear"
backend = "virtual"
peak_torque_nm = 1900.0
max_power_kw = 170.0
max_speed_rpm = 2600.0
inertia_kgm2 = 1.5

[driver]
initial_speed_kmh = 40.0
regen_share = 0.6
pedal_profile = [[0, 0, 0], [0.1, 1, 0], [0.2, 1, 0], [0.25, 0, 1], [0.3, 0, 1]]

{energy}
"#
    )
}

const ENERGY: &str = "[energy]\npreset = \"truck_6x6\"";
const TICKS: u64 = 300;

/// A JSON field value.
#[derive(Clone, Debug)]
enum Json {
    Num(f64),
    Arr(Vec<f64>),
}

fn write_num(x: f64, out: &mut String) {
    if x.is_finite() {
        out.push_str(&format!("{x}"));
    } else {
        out.push_str("null");
    }
}

/// One message: its topic and fields in order.
#[derive(Clone, Debug)]
struct Msg {
    topic: String,
    fields: Vec<(String, Json)>,
}

impl Msg {
    /// The logger's message of `sample` on `topic`: every recorded field by its own name.
    fn of<T: Recorded>(topic: &str, sample: &T) -> Msg {
        let fields = T::FIELDS
            .iter()
            .filter_map(|f| {
                let value = match (f.get)(sample) {
                    Value::Float(x) => Json::Num(x),
                    Value::Integer(n) => Json::Num(n as f64),
                    Value::Floats(v) => Json::Arr(v.to_vec()),
                    Value::Integers(v) => Json::Arr(v.iter().map(|&n| n as f64).collect()),
                    Value::Text(_) => return None,
                };
                Some((f.name.to_string(), value))
            })
            .collect();
        Msg {
            topic: topic.to_string(),
            fields,
        }
    }

    fn get(&self, name: &str) -> Option<&Json> {
        self.fields.iter().find(|(k, _)| k == name).map(|(_, v)| v)
    }

    fn get_mut(&mut self, name: &str) -> &mut Json {
        self.fields
            .iter_mut()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v)
            .unwrap_or_else(|| panic!("{}: no field {name}", self.topic))
    }

    fn is(&self, topic: &str, tick: u64) -> bool {
        let key = if topic::is_feedback(topic) {
            fields::AXLE_FEEDBACK.consumed_tick.name
        } else {
            fields::PLANT_STATE.tick.name
        };
        self.topic == topic && matches!(self.get(key), Some(Json::Num(t)) if *t == tick as f64)
    }

    fn json(&self) -> String {
        let mut out = String::from("{");
        for (i, (k, v)) in self.fields.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            out.push_str(&format!("\"{k}\":"));
            match v {
                Json::Num(x) => write_num(*x, &mut out),
                Json::Arr(items) => {
                    out.push('[');
                    for (j, x) in items.iter().enumerate() {
                        if j > 0 {
                            out.push(',');
                        }
                        write_num(*x, &mut out);
                    }
                    out.push(']');
                }
            }
        }
        out.push('}');
        out
    }
}

/// A unit's answer to `c`: it follows the speed setpoint with a torque from the pedal; the
/// first unit knows its electrical power, the second does not (`null`: replay estimates it).
fn answer(ui: usize, c: &AxleCommand) -> AxleFeedback {
    let torque_nm = (1500.0 * c.pedal - 900.0 * c.regen).min(c.pu_torque_limit_nm);
    AxleFeedback {
        tick_echo: c.tick,
        shaft_torque_nm: torque_nm,
        shaft_speed_radps: c.shaft_speed_setpoint_radps,
        shaft_accel_radps2: c.shaft_accel_setpoint_radps2,
        pu_electrical_power_w: if ui == 0 {
            torque_nm * c.shaft_speed_setpoint_radps / 0.93 + 250.0
        } else {
            f64::NAN
        },
        ..AxleFeedback::default()
    }
}

/// What the plant would record for `TICKS` ticks of the rig `text` describes, every answer on
/// time.
fn run(text: &str) -> Vec<Msg> {
    let rig = hilrig_config::parse(text, "synthetic.toml", None).unwrap();
    let mut core = PlantCore::new(&rig).unwrap();
    let mut pending: Vec<Option<AxleFeedback>> = vec![None; rig.units.len()];
    let mut msgs = Vec::new();
    for tick in 0..TICKS {
        for (ui, unit) in rig.units.iter().enumerate() {
            let a = pending[ui].take().map(|a| AxleFeedback {
                consumed_tick: tick,
                ..a
            });
            core.accept(ui, a.as_ref(), true);
            if let Some(a) = a {
                msgs.push(Msg::of(&topic::axle_feedback(&rig.axles[unit.axle].id), &a));
            }
        }
        let out = core.step(&TickContext {
            tick,
            rig_state: RigState::Running,
            stop: None,
            deadline_misses: 0,
            late_feedback: 0,
            plan: None,
            conditions: None,
        });
        for (ai, axle) in rig.axles.iter().enumerate() {
            msgs.push(Msg::of(&topic::axle_command(&axle.id), &out.commands[ai]));
        }
        msgs.push(Msg::of(topic::PLANT_STATE, &out.state));
        if let Some(e) = &out.energy {
            msgs.push(Msg::of(topic::PLANT_ENERGY, e));
        }
        for (ui, unit) in rig.units.iter().enumerate() {
            pending[ui] = Some(answer(ui, &out.commands[unit.axle]));
        }
    }
    msgs
}

/// A recording as the logger writes it: the config text as run metadata, one channel per topic
/// of `topics` (in that order, even without messages), then `msgs`.
fn mcap(config_text: &str, topics: &[String], msgs: &[Msg]) -> Vec<u8> {
    let mut w = TestRecording::new(1 << 20);
    for t in topics {
        match t.as_str() {
            topic::PLANT_STATE => w.channel(t, PlantState::FIELDS),
            topic::PLANT_ENERGY => w.channel(t, PlantEnergy::FIELDS),
            t if topic::is_feedback(t) => w.channel(t, AxleFeedback::FIELDS),
            t => w.channel(t, AxleCommand::FIELDS),
        }
    }
    for (seq, m) in msgs.iter().enumerate() {
        w.message(&m.topic, seq as u64, &m.json());
    }
    w.metadata(meta::RUN, &[(meta::CONFIG_TEXT, config_text)]);
    w.finish()
}

/// Every topic the plant records for these rigs (the logger's channels exist on every rig).
fn topics() -> Vec<String> {
    let mut t: Vec<String> = ["front", "rear"]
        .iter()
        .flat_map(|a| [topic::axle_command(a), topic::axle_feedback(a)])
        .collect();
    t.push(topic::PLANT_STATE.into());
    t.push(topic::PLANT_ENERGY.into());
    t
}

/// Replays `msgs` recorded with `config_text`, from a file of its own named `name`.
fn replay_of(
    name: &str,
    config_text: &str,
    topics: &[String],
    msgs: &[Msg],
) -> Result<ReplayReport, ReplayError> {
    let dir = std::env::temp_dir().join(format!("hilrig-replay-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    std::fs::write(&path, mcap(config_text, topics, msgs)).unwrap();
    let result = replay(&path, None);
    std::fs::remove_dir_all(&dir).unwrap();
    result
}

fn energy_at(msgs: &mut [Msg], tick: u64) -> &mut Msg {
    msgs.iter_mut()
        .find(|m| m.is(topic::PLANT_ENERGY, tick))
        .unwrap()
}

/// Values compared per tick: the state, two commands, and with energy its fields and one power
/// per unit.
const PER_TICK: u64 = 8 + 2 * 15;
const PER_TICK_ENERGY: u64 = PER_TICK + 17 + 2;

#[test]
fn every_energy_field_but_the_tick_and_the_array_is_compared_by_its_own_name() {
    let e = fields::PLANT_ENERGY;
    let compared = Compared::new().energy;
    let mut msg = Msg::of(topic::PLANT_ENERGY, &PlantEnergy::default());
    let names: Vec<&str> = msg
        .fields
        .iter()
        .map(|(k, _)| k.as_str())
        .filter(|k| *k != e.tick.name && *k != e.unit_power_w.name)
        .collect();
    let compared_names: Vec<&str> = compared.iter().map(|f| f.name).collect();
    assert_eq!(names, compared_names);
    // A distinct value in each field: each name reads its own, through a recording.
    for (i, (_, v)) in msg.fields.iter_mut().enumerate() {
        if let Json::Num(x) = v {
            *x = 1000.0 + i as f64;
        }
    }
    let bytes = mcap("", &[topic::PLANT_ENERGY.to_string()], &[msg.clone()]);
    let rec = Recording::from_bytes(Path::new("distinct.mcap"), &bytes).unwrap();
    let t = rec.table(topic::PLANT_ENERGY).unwrap();
    for f in &compared {
        let Some(Json::Num(x)) = msg.get(f.name) else {
            panic!("{}", f.name)
        };
        assert_eq!(number(t, f.name, 0), *x, "{}", f.name);
    }
}

#[test]
fn an_energy_recording_replays_bit_for_bit() {
    let text = rig_text(ENERGY);
    let msgs = run(&text);
    // The synthetic run exercises the circuit: both units draw power and return it (one
    // measured, one estimated), the genset burns fuel; storage_soc is null (no storage).
    let last = msgs
        .iter()
        .rfind(|m| m.topic == topic::PLANT_ENERGY)
        .unwrap();
    let Some(Json::Arr(powers)) = last.get("unit_power_w") else {
        panic!()
    };
    assert!(powers[0] < 0.0 && powers[1] < 0.0, "{powers:?}");
    let books = |f: &str| match last.get(f) {
        Some(Json::Num(x)) => *x,
        _ => panic!("{f}"),
    };
    assert!(
        books("fuel_j") > 0.0 && books("delivered_j") > 0.0 && books("recuperated_j") > 0.0,
        "{}",
        last.json()
    );
    assert!(books("storage_soc").is_nan());
    // The full-pedal stretch asks more than the genset gives: the commands carry limits.
    let limit = fields::AXLE_COMMAND.pu_torque_limit_nm.name;
    assert!(msgs.iter().any(|m| topic::command_axle(&m.topic).is_some()
        && matches!(m.get(limit), Some(Json::Num(x)) if x.is_finite())));

    let report = replay_of("clean", &text, &topics(), &msgs).unwrap();
    assert_eq!(report.first_difference, None);
    assert_eq!(report.ticks, TICKS);
    assert_eq!(report.values_compared, TICKS * PER_TICK_ENERGY);
}

#[test]
fn an_altered_energy_value_is_caught_at_its_tick_and_field() {
    let text = rig_text(ENERGY);
    let clean = run(&text);

    // One ulp on the link voltage.
    let mut msgs = clean.clone();
    let Json::Num(v) = energy_at(&mut msgs, 123).get_mut("dc_link_voltage_v") else {
        panic!()
    };
    let original = *v;
    *v = f64::from_bits(v.to_bits() + 1);
    let altered = *v;
    let report = replay_of("voltage", &text, &topics(), &msgs).unwrap();
    assert_eq!(
        report.first_difference,
        Some(Difference {
            tick: 123,
            topic: topic::PLANT_ENERGY.into(),
            field: "dc_link_voltage_v".into(),
            recorded: altered,
            replayed: original,
        })
    );
    assert_eq!(report.ticks, 124);
    assert_eq!(report.values_compared, 123 * PER_TICK_ENERGY + 8 + 2);

    // The second unit's power (estimated from its answer): named by its array element.
    let mut msgs = clean.clone();
    let Json::Arr(p) = energy_at(&mut msgs, 200).get_mut("unit_power_w") else {
        panic!()
    };
    p[1] += 1.0;
    let d = replay_of("unit-power", &text, &topics(), &msgs)
        .unwrap()
        .first_difference
        .unwrap();
    assert_eq!((d.tick, d.field.as_str()), (200, "unit_power_w_1"));

    // A recorded null where the plant computed a number.
    let mut msgs = clean.clone();
    *energy_at(&mut msgs, 7).get_mut("unserved_j") = Json::Num(f64::NAN);
    let d = replay_of("null", &text, &topics(), &msgs)
        .unwrap()
        .first_difference
        .unwrap();
    assert_eq!((d.tick, d.field.as_str()), (7, "unserved_j"));
    assert!(d.recorded.is_nan() && d.replayed == 0.0, "{d:?}");

    // Elements past the rig's units are not the plant's computation: not compared.
    let mut msgs = clean;
    let Json::Arr(p) = energy_at(&mut msgs, 50).get_mut("unit_power_w") else {
        panic!()
    };
    p[5] = 1.0;
    let report = replay_of("spare-element", &text, &topics(), &msgs).unwrap();
    assert_eq!(report.first_difference, None);
}

#[test]
fn a_missing_energy_sample_is_an_error() {
    let text = rig_text(ENERGY);
    let mut msgs = run(&text);
    msgs.retain(|m| !m.is(topic::PLANT_ENERGY, 50));
    let e = replay_of("missing", &text, &topics(), &msgs).unwrap_err().0;
    assert!(
        e.ends_with(&format!(
            "run.mcap: {} has no sample for tick 50",
            topic::PLANT_ENERGY
        )),
        "{e}"
    );

    // No sample at all, or not even the topic: the config says there is a DC circuit.
    msgs.retain(|m| m.topic != topic::PLANT_ENERGY);
    let e = replay_of("none", &text, &topics(), &msgs).unwrap_err().0;
    assert!(
        e.contains(&format!("{} holds no samples", topic::PLANT_ENERGY))
            && e.contains("(recorded config) has [energy] equipment"),
        "{e}"
    );
    let mut no_topic = topics();
    no_topic.retain(|t| t != topic::PLANT_ENERGY);
    let e = replay_of("no-topic", &text, &no_topic, &msgs)
        .unwrap_err()
        .0;
    assert!(
        e.contains(&format!("no {} topic", topic::PLANT_ENERGY)),
        "{e}"
    );
}

#[test]
fn energy_samples_from_a_rig_without_energy_are_an_error() {
    let msgs = run(&rig_text(ENERGY));
    let e = replay_of("no-energy-config", &rig_text(""), &topics(), &msgs)
        .unwrap_err()
        .0;
    assert!(
        e.contains(&format!(
            "run.mcap: {} holds 300 samples",
            topic::PLANT_ENERGY
        )) && e.contains("run.mcap (recorded config) has no [energy] equipment"),
        "{e}"
    );
}

#[test]
fn a_rig_without_energy_replays_with_its_empty_energy_topic() {
    let text = rig_text("");
    let msgs = run(&text);
    assert!(msgs.iter().all(|m| m.topic != topic::PLANT_ENERGY));
    let report = replay_of("no-energy", &text, &topics(), &msgs).unwrap();
    assert_eq!(report.first_difference, None);
    assert_eq!(report.values_compared, TICKS * PER_TICK);
}
