//! A test plan driving the real vehicle model: the built-in car with both units run inside the
//! plant (`backend = "virtual"`), its driver taking the plan's targets through
//! [`TickContext::plan`], the plan measuring what the model does. Checked against physics: the
//! speed held is the one asked, and on a steady grade the units' shaft torques carry exactly
//! the climbing force, the rolling resistance and the drag of the closed form.

use hilrig_config::{BUILTIN_RIGS, Channel, Rig, UnitChannel, VehicleChannel, parse};
use hilrig_ipc_schema::{AxleFeedback, RigState};
use hilrig_plan::{Sequencer, StepOutcome, Verdict, compile};
use hilrig_plant_core::{PlantCore, TickContext, VirtualUnits};

const G_MPS2: f64 = 9.80665;

fn virtual_car() -> Rig {
    let (_, text) = BUILTIN_RIGS
        .iter()
        .find(|(name, _)| *name == "awd-car")
        .unwrap();
    parse(
        &text.replace("backend = \"sim\"", "backend = \"virtual\""),
        "virtual-car.toml",
        None,
    )
    .expect("the car with virtual units parses")
}

const PLAN: &str = r#"
[plan]
name = "steady 50 km/h on 6 %"

[[step]]
name = "accelerate"
kind = "ramp"
speed_kmh = [0.0, 50.0]
duration_s = 8.0

[[step]]
name = "climb"
kind = "ramp"
speed_kmh = 50.0
grade = [0.0, 0.06]
duration_s = 4.0

[[step]]
name = "steady"
kind = "hold"
speed_kmh = 50.0
grade = 0.06
duration_s = 12.0
  [[step.measure]]
  name = "speed"
  channel = "plant.speed_mps"
  stat = "mean"
  from_s = 6.0
  [[step.measure]]
  name = "front torque"
  channel = "unit.front.shaft_torque_nm"
  stat = "mean"
  from_s = 6.0
  [[step.measure]]
  name = "rear torque"
  channel = "unit.rear.shaft_torque_nm"
  stat = "mean"
  from_s = 6.0
  [[step.check]]
  result = "speed"
  target = 13.8889
  tolerance_pct = 0.5
"#;

/// Runs `plan` on `rig` in lockstep with every answer on time, as the plant's loop does:
/// accept the answers, step with the plan's directive, the virtual units answer the commands,
/// the plan observes the tick.
fn run(rig: &Rig, plan: &str) -> Sequencer {
    let mut core = PlantCore::new(rig).unwrap();
    let mut units = VirtualUnits::new(rig, core.state()).unwrap();
    let mut seq = Sequencer::new(compile(plan, "plan.toml", rig).unwrap());
    let mut answers = vec![AxleFeedback::default(); rig.units.len()];
    let mut answered = vec![false; rig.units.len()];
    let mut tick = 0u64;
    while !seq.finished() && tick < 100_000 {
        for ui in 0..rig.units.len() {
            let fresh = units.take(ui, &mut answers[ui]);
            answered[ui] |= fresh;
            core.accept(ui, fresh.then_some(&answers[ui]), true);
        }
        let directive = seq.target(core.state().time_s);
        let out = core.step(&TickContext {
            tick,
            rig_state: RigState::Running,
            stop: None,
            deadline_misses: 0,
            late_feedback: 0,
            plan: directive,
            conditions: None,
        });
        for (ui, unit) in rig.units.iter().enumerate() {
            units.answer(ui, ui as u32, &out.commands[unit.axle]);
        }
        let state = core.state();
        seq.observe(state.time_s, |c| match c {
            Channel::Vehicle(VehicleChannel::SpeedMps) => Some(state.speed_mps),
            Channel::Unit {
                unit,
                field: UnitChannel::ShaftTorqueNm,
            } => answered[unit].then_some(answers[unit].shaft_torque_nm),
            _ => None,
        });
        tick += 1;
    }
    seq
}

#[test]
fn a_plan_holds_the_speed_and_the_torques_carry_the_closed_form_road_load() {
    let rig = virtual_car();
    let seq = run(&rig, PLAN);
    assert!(seq.finished(), "the plan ends");
    let results = seq.results();
    assert!(
        results.iter().all(|r| r.outcome == StepOutcome::Completed),
        "{results:?}"
    );
    // Steps follow each other without a gap, on the model's clock.
    assert!((results[1].start_s - 8.0).abs() < 2e-3 && (results[2].end_s - 24.0).abs() < 2e-3);
    assert_eq!(seq.verdict(), Verdict::Passed, "{:?}", results[2]);

    let steady = &results[2];
    let [speed, front_nm, rear_nm] = steady.values[..] else {
        panic!("{steady:?}")
    };
    // F = m·g·(sin θ + c_rr·cos θ) + ½·ρ·c_d·A·v² at the wheels, carried by both axles through
    // their gears: Σ T·i·η / r.
    let m = rig.vehicle.mass_kg;
    let theta = 0.06f64.atan();
    let drag_n = 0.5 * 1.2 * 0.62 * speed * speed;
    let force_n = m * G_MPS2 * (theta.sin() + 0.009 * theta.cos()) + drag_n;
    let a = &rig.vehicle.axles[0];
    let wheel_n = (front_nm + rear_nm) * a.gear_ratio * a.gear_efficiency_drive / a.wheel_radius_m;
    let error = (wheel_n - force_n) / force_n;
    eprintln!(
        "steady 50 km/h on 6 %: speed {speed:.4} m/s, shaft torques {front_nm:.2} + {rear_nm:.2} \
         N·m → {wheel_n:.1} N at the wheels against {force_n:.1} N ({:+.3} %)",
        100.0 * error
    );
    assert!(error.abs() < 0.01, "{:+.3} %", 100.0 * error);
}
