//! Plans are checked against their rig before anything runs: a good plan compiles to the steps
//! it says, and each bad one is refused naming the file, the step's line, the key and why.

use hilrig_config::{ConfigErrors, Rig, load};
use hilrig_plan::{End, Profile, Severity, Stat, Target, compile};

fn car() -> Rig {
    load("builtin:awd-car").expect("the built-in car loads")
}

const GOOD: &str = r#"
[plan]
name = "steady-50"
rig = "builtin:awd-car"

[[step]]
name = "accelerate"
kind = "ramp"
speed_kmh = [0.0, 50.0]
duration_s = 10.0

[[step]]
name = "hold"
kind = "hold"
speed_kmh = 50.0
grade = 0.04
duration_s = 20.0
  [[step.measure]]
  name = "speed"
  channel = "plant.speed_mps"
  stat = "mean"
  from_s = 5.0
  [[step.measure]]
  name = "rear torque"
  channel = "unit.rear.shaft_torque_nm"
  stat = "max"
  [[step.check]]
  result = "speed"
  target = 13.889
  tolerance_pct = 1.0
  [[step.check]]
  name = "rear stays in range"
  result = "rear torque"
  high = 400.0
  severity = "warn"

[[step]]
name = "coast"
kind = "hold"
pedal = { brake = 0.0 }
until = { channel = "plant.speed_mps", below = 1.0 }
timeout_s = 120.0
"#;

#[test]
fn a_good_plan_compiles_to_what_it_says() {
    let plan = compile(GOOD, "plan.toml", &car()).expect("the plan compiles");
    assert_eq!(plan.name, "steady-50");
    assert_eq!(plan.rig.as_deref(), Some("builtin:awd-car"));
    assert_eq!(plan.steps.len(), 3);

    let ramp = &plan.steps[0];
    assert_eq!(
        ramp.target,
        Target::Speed(Profile::Ramp {
            from: 0.0,
            to: 50.0 / 3.6,
            over_s: 10.0
        })
    );
    assert_eq!(ramp.end, End::After(10.0));

    let hold = &plan.steps[1];
    assert_eq!(hold.grade, Profile::Hold(0.04));
    assert_eq!(hold.measures[0].stat, Stat::Mean);
    assert_eq!(hold.measures[0].from_s, 5.0);
    let speed = &hold.checks[0];
    assert_eq!(speed.result, 0);
    let (low, high) = speed.limits(&[]);
    assert!((low - 13.889 * 0.99).abs() < 1e-12);
    assert!((high - 13.889 * 1.01).abs() < 1e-12);
    assert_eq!(speed.severity, Severity::Fail);
    let torque = &hold.checks[1];
    assert_eq!(torque.name, "rear stays in range");
    assert_eq!(torque.limits(&[]), (f64::NEG_INFINITY, 400.0));
    assert_eq!(torque.severity, Severity::Warn);

    let coast = &plan.steps[2];
    assert_eq!(
        coast.target,
        Target::Pedals {
            accel: 0.0,
            brake: 0.0
        }
    );
    let End::Until {
        condition,
        timeout_s,
    } = coast.end
    else {
        panic!("coast ends on a condition: {:?}", coast.end)
    };
    assert!(!condition.above && condition.level == 1.0 && timeout_s == 120.0);
}

/// `plan` is refused with a problem at `key` on line `line` (0: no line) whose reason has every
/// `words`.
fn refused(plan: &str, key: &str, line: usize, words: &[&str]) {
    let errors: ConfigErrors = compile(plan, "bad.toml", &car()).expect_err("refused");
    let found = errors.0.iter().find(|e| e.key == key).unwrap_or_else(|| {
        panic!("no problem at `{key}`: {errors:?}");
    });
    assert_eq!(found.file, "bad.toml");
    assert_eq!(
        found.position.map(|p| p.0),
        (line > 0).then_some(line),
        "{found:?}"
    );
    for w in words {
        assert!(
            found.reason.contains(w),
            "`{key}`: {:?} lacks {w:?}",
            found.reason
        );
    }
}

/// A one-step plan whose step is `step` (its `[[step]]` header on line 4).
fn one_step(step: &str) -> String {
    format!("[plan]\nname = \"bad\"\n\n[[step]]\n{step}\n")
}

#[test]
fn every_bad_plan_is_refused_naming_line_key_and_reason() {
    refused(
        &one_step("kind = \"wiggle\"\nduration_s = 1.0"),
        "step[0].kind",
        4,
        &["'wiggle'", "hold", "ramp"],
    );
    refused(
        &one_step("kind = \"hold\"\nspeed_kmh = 50.0"),
        "step[0].duration_s",
        4,
        &["never end"],
    );
    refused(
        &one_step(
            "kind = \"hold\"\nspeed_kmh = 50.0\nuntil = { channel = \"plant.speed_mps\", above = 1.0 }",
        ),
        "step[0].timeout_s",
        4,
        &["timeout_s"],
    );
    refused(
        &one_step(
            "kind = \"hold\"\nspeed_kmh = 50.0\nduration_s = 1.0\n[[step.measure]]\nname = \"x\"\n\
             channel = \"plant.sped_mps\"\nstat = \"mean\"",
        ),
        "step[0].measure[0].channel",
        4,
        &["plant.sped_mps"],
    );
    refused(
        &one_step(
            "kind = \"hold\"\nspeed_kmh = 50.0\nduration_s = 1.0\n[[step.measure]]\nname = \"x\"\n\
             channel = \"unit.middle.shaft_torque_nm\"\nstat = \"mean\"",
        ),
        "step[0].measure[0].channel",
        4,
        &["middle"],
    );
    refused(
        &one_step(
            "kind = \"hold\"\nspeed_kmh = 50.0\nduration_s = 1.0\n[[step.measure]]\nname = \"x\"\n\
             channel = \"plant.speed_mps\"\nstat = \"mode\"\n[[step.check]]\nresult = \"x\"",
        ),
        "step[0].measure[0].stat",
        4,
        &["'mode'", "mean", "rms"],
    );
    refused(
        &one_step(
            "kind = \"hold\"\nspeed_kmh = 50.0\nduration_s = 1.0\n[[step.measure]]\nname = \"x\"\n\
             channel = \"plant.speed_mps\"\nstat = \"mean\"\n[[step.check]]\nresult = \"x\"",
        ),
        "step[0].check[0]",
        4,
        &["give bounds"],
    );
    refused(
        &one_step(
            "kind = \"hold\"\nspeed_kmh = 50.0\nduration_s = 1.0\n[[step.check]]\nresult = \"y\"\nlow = 1.0",
        ),
        "step[0].check[0].result",
        4,
        &["'y'", "none"],
    );
    refused(
        &one_step("kind = \"ramp\"\nspeed_kmh = 50.0\nduration_s = 5.0"),
        "step[0].speed_kmh",
        4,
        &["something to ramp"],
    );
    refused(
        &one_step("kind = \"hold\"\npedal = { accel = 0.2, brake = 0.1 }\nduration_s = 1.0"),
        "step[0].pedal",
        4,
        &["one pedal"],
    );
    refused(
        &one_step("kind = \"hold\"\nspeed_kmh = 5000.0\nduration_s = 1.0"),
        "step[0].speed_kmh",
        4,
        &["5000"],
    );
    // The second step's problems name the second step's line.
    let two = format!(
        "{}\n[[step]]\nkind = \"hold\"\nspeed_kmh = 1.0\nduration_s = -1.0\n",
        one_step("kind = \"hold\"\nspeed_kmh = 1.0\nduration_s = 1.0")
    );
    refused(&two, "step[1].duration_s", 9, &["-1"]);
    // An unknown key is refused by the TOML reader with its line.
    let errors = compile(
        &one_step("kind = \"hold\"\nspeed_kmh = 1.0\nduration_s = 1.0\nsped = 2"),
        "bad.toml",
        &car(),
    )
    .expect_err("unknown key refused");
    assert!(
        errors.0[0].reason.contains("sped") && errors.0[0].position.is_some(),
        "{errors:?}"
    );
    // No steps at all.
    refused("[plan]\nname = \"empty\"\n", "step", 0, &["at least one"]);
}
