//! The steps with a procedure of their own — `set`, `drive`, `coastdown` — compiled and run
//! against signals whose outcome is known in closed form: a set step's parameters take effect
//! at its tick and stay; a drive follows its cycle and counts the trace's excursions; a
//! coastdown of a vehicle whose road load is given recovers it.

use hilrig_config::{Channel, ConfigErrors, Rig, VehicleChannel, load};
use hilrig_model::GRAVITY_MPS2;
use hilrig_plan::{Drive, Sequencer, StepOutcome, Verdict, compile};

const DT_S: f64 = 1e-3;

fn car() -> Rig {
    load("builtin:awd-car").expect("the built-in car loads")
}

fn plan(steps: &str) -> String {
    format!("[plan]\nname = \"kinds\"\n\n{steps}")
}

fn refused(steps: &str, key: &str, words: &[&str]) {
    let errors: ConfigErrors = compile(&plan(steps), "bad.toml", &car()).expect_err("refused");
    let found = errors
        .0
        .iter()
        .find(|e| e.key == key)
        .unwrap_or_else(|| panic!("no problem at `{key}`: {errors:?}"));
    for w in words {
        assert!(
            found.reason.contains(w),
            "`{key}`: {:?} lacks {w:?}",
            found.reason
        );
    }
}

#[test]
fn bad_set_drive_and_coastdown_steps_are_refused_with_the_reason() {
    let set = "[[step]]\nkind = \"set\"\n";
    refused(
        &format!("{set}set = {{ mass_kg = 2000.0 }}"),
        "step[0].set.mass_kg",
        &["cannot change while the rig runs", "sub-step"],
    );
    refused(
        &format!("{set}set = {{ friction_scale = 1.5 }}"),
        "step[0].set.friction_scale",
        &["1.5", "0..=1"],
    );
    refused(
        &format!("{set}set = {{ colour = 1.0 }}"),
        "step[0].set.colour",
        &["no run-time parameter", "wind_mps"],
    );
    refused(set, "step[0].set", &["friction_scale"]);
    let drive = "[[step]]\nkind = \"drive\"\n";
    refused(
        &format!("{drive}cycle = \"builtin:nedc\""),
        "step[0].cycle",
        &["no cycle", "hilrig-default"],
    );
    refused(
        &format!("{drive}cycle = \"rig\"\ncompliance = \"nedc\""),
        "step[0].compliance",
        &["no trace rule", "wltp"],
    );
    refused(
        &format!("{drive}cycle = \"rig\"\nspeed_kmh = 50.0"),
        "step[0].speed_kmh",
        &["follows its cycle"],
    );
    refused(
        "[[step]]\nkind = \"hold\"\nspeed_kmh = 5.0\nduration_s = 1.0\ncycle = \"rig\"",
        "step[0].cycle",
        &["belongs to a drive step"],
    );
    refused(
        "[[step]]\nkind = \"efficiency_map\"\nspeeds_rpm = [3000.0, 1000.0]",
        "step[0].speeds_rpm",
        &["strictly increasing"],
    );
    refused(
        "[[step]]\nkind = \"dyno_step\"\nspeed_rpm = [1000.0, 1500.0]\nunits = [\"middle\"]",
        "step[0].units",
        &["no unit 'middle'"],
    );
    refused(
        "[[step]]\nname = \"a\"\nkind = \"hold\"\nspeed_kmh = 10.0\nduration_s = 1.0\n\
         on_fault = { goto = \"nowhere\" }",
        "step[0].on_fault.goto",
        &["a goto to no step", "'nowhere'", "a"],
    );
    refused(
        "[[step]]\nkind = \"hold\"\nspeed_kmh = 10.0\nduration_s = 1.0\non_fault = \"retry\"",
        "step[0].on_fault",
        &["'retry'", "abort"],
    );
    let hold = "[[step]]\nkind = \"hold\"\nduration_s = 1.0\n";
    refused(
        &format!("{hold}unit_torque = {{ unit = \"middle\", torque_nm = 10.0 }}"),
        "step[0].unit_torque.unit",
        &["no unit 'middle'"],
    );
    refused(
        &format!("{hold}unit_torque = {{ unit = \"rear\", torque_nm = 400.0 }}"),
        "step[0].unit_torque.torque_nm",
        &["400", "peak"],
    );
    refused(
        &format!("{hold}speed_kmh = 5.0\nunit_torque = {{ unit = \"rear\", torque_nm = 10.0 }}"),
        "step[0].unit_torque",
        &["one of them"],
    );
    let mining = load("builtin:mining-dump-truck").unwrap();
    let errors = compile(
        &plan("[[step]]\nkind = \"efficiency_map\"\n"),
        "bad.toml",
        &mining,
    )
    .expect_err("a virtual unit has no stand to map it on");
    assert!(
        errors.0[0].reason.contains("no stand to step"),
        "{errors:?}"
    );
    refused(
        "[[step]]\nkind = \"coastdown\"\nspeed_kmh = [15.0, 115.0]",
        "step[0].speed_kmh",
        &["FROM above TO"],
    );
    refused(
        "[[step]]\nkind = \"coastdown\"\nspeed_kmh = [115.0, 15.0]\n[[step.check]]\n\
         result = \"a_n\"\ntarget = \"target_x\"\ntolerance_pct = 1.0",
        "step[0].check[0].target",
        &["'target_x'", "target_a_n"],
    );
}

/// Runs `seq` at 1 kHz, the vehicle given by `vehicle(directive, v) -> a` (m/s²) integrated by
/// explicit Euler, until the plan ends or `max_s`; the observed channels are speed and
/// acceleration. Returns the directives given.
fn run(
    seq: &mut Sequencer,
    max_s: f64,
    vehicle: impl Fn(&hilrig_plan::Directive, f64) -> f64,
) -> Vec<hilrig_plan::Directive> {
    let (mut v, mut k, mut out) = (0.0_f64, 0u64, Vec::new());
    while !seq.finished() && (k as f64) * DT_S < max_s {
        let d = seq.target(k as f64 * DT_S).expect("a step is on");
        let a = vehicle(&d, v);
        v += a * DT_S;
        out.push(d);
        k += 1;
        seq.observe(k as f64 * DT_S, |c| match c {
            Channel::Vehicle(VehicleChannel::SpeedMps) => Some(v),
            Channel::Vehicle(VehicleChannel::AccelMps2) => Some(a),
            _ => Some(0.0),
        });
    }
    out
}

/// A driver that follows a speed target exactly (its acceleration is the target's error over
/// one tick), pedals nothing.
fn exact_driver(d: &hilrig_plan::Directive, v: f64) -> f64 {
    match d.drive {
        Drive::Speed { speed_mps, .. } => (speed_mps - v) / DT_S,
        Drive::Pedals { .. } => 0.0,
    }
}

#[test]
fn a_set_step_takes_effect_at_its_tick_holds_the_last_target_and_its_values_stay() {
    let text = plan(
        "[[step]]\nkind = \"ramp\"\nspeed_kmh = [0.0, 36.0]\nduration_s = 1.0\n\n\
         [[step]]\nkind = \"set\"\nset = { friction_scale = 0.5, wind_mps = -3.0 }\n\n\
         [[step]]\nkind = \"hold\"\nspeed_kmh = 36.0\nduration_s = 1.0\n",
    );
    let plan = compile(&text, "plan.toml", &car()).unwrap();
    let configured = plan.initial_conditions;
    assert_eq!((configured.friction_scale, configured.wind_mps), (1.0, 0.0));
    let mut seq = Sequencer::new(plan);
    let ds = run(&mut seq, 10.0, exact_driver);
    let set_ticks: Vec<_> = ds.iter().filter(|d| d.step == 1).collect();
    assert_eq!(set_ticks.len(), 1, "a set step lasts one tick");
    let set = set_ticks[0];
    // It holds the ramp's last target (one tick before its end, 10 m/s), without its slope.
    let Drive::Speed {
        speed_mps,
        accel_mps2,
    } = set.drive
    else {
        panic!("{:?}", set.drive)
    };
    assert!(
        (speed_mps - 10.0).abs() <= 10.0 * DT_S + 1e-12,
        "{speed_mps}"
    );
    assert_eq!(accel_mps2, 0.0);
    assert_eq!(set.conditions.friction_scale, 0.5);
    assert_eq!(set.conditions.wind_mps, -3.0);
    assert_eq!(set.conditions.road_load_scale, 1.0);
    assert!(
        ds.iter()
            .filter(|d| d.step == 0)
            .all(|d| d.conditions == configured)
    );
    assert!(
        ds.iter()
            .filter(|d| d.step == 2)
            .all(|d| d.conditions == set.conditions)
    );
    assert_eq!(seq.verdict(), Verdict::Passed);
}

#[test]
fn a_drive_follows_its_cycle_and_counts_the_traces_excursions() {
    let text = plan(
        "[[step]]\nkind = \"drive\"\ncycle = \"builtin:accel-brake\"\ncompliance = \"wltp\"\n",
    );
    let cycle = hilrig_model::Cycle::builtin("accel-brake").unwrap();
    // Exactly on the schedule: no excursion.
    let mut seq = Sequencer::new(compile(&text, "plan.toml", &car()).unwrap());
    run(&mut seq, 100.0, exact_driver);
    let r = &seq.results()[0];
    assert_eq!(r.outcome, StepOutcome::Completed);
    assert!(
        (r.end_s - cycle.duration_s()).abs() < 2.0 * DT_S,
        "{}",
        r.end_s
    );
    assert_eq!(&r.values[..5], &[0.0, 0.0, 0.0, 0.0, 1.0]);
    assert_eq!(seq.verdict(), Verdict::Passed);
    // 10 km/h slow between 5 and 7 s, on the climb to 50 km/h at 6.25 km/h per s, where the
    // band reaches down to the schedule 1 s earlier less 2 km/h (8.25 km/h below): one
    // excursion of about 2 s, longer than WLTP's 1 s.
    let mut seq = Sequencer::new(compile(&text, "plan.toml", &car()).unwrap());
    let t = std::cell::Cell::new(0.0);
    run(&mut seq, 100.0, |d, v| {
        t.set(t.get() + DT_S);
        let lag = if (5.0..7.0).contains(&t.get()) {
            10.0 / 3.6
        } else {
            0.0
        };
        match d.drive {
            Drive::Speed { speed_mps, .. } => (speed_mps - lag - v) / DT_S,
            Drive::Pedals { .. } => 0.0,
        }
    });
    let r = &seq.results()[0];
    assert_eq!(r.values[0], 1.0, "one excursion");
    assert_eq!(r.values[1], 1.0, "and it is a violation");
    let longest = r.values[3];
    assert!(longest > 1.0 && longest <= 2.0 + 2.0 * DT_S, "{longest}");
    let x = seq.compliance(0).unwrap().excursions()[0];
    assert!(
        !x.above && x.start_s >= 5.0 - DT_S && x.end_s <= 7.0 + 2.0 * DT_S,
        "{x:?}"
    );
    // The farthest it was outside: 10 − 6.25 − 2 km/h (within a tick's change).
    assert!((x.worst_mps * 3.6 - 1.75).abs() < 0.02, "{x:?}");
    assert_eq!(seq.verdict(), Verdict::Failed);
}

#[test]
fn a_coastdown_of_a_known_road_load_recovers_it_in_both_directions() {
    let text = plan(
        "[[step]]\nkind = \"coastdown\"\nspeed_kmh = [100.0, 20.0]\ngrade = 0.01\n\
         [[step.check]]\nresult = \"a_n\"\ntarget = \"target_a_n\"\ntolerance_pct = 1.0\n",
    );
    let compiled = compile(&text, "plan.toml", &car()).unwrap();
    let spec = compiled.steps[0].coastdown.unwrap();
    let rig = car();
    let m_kg = rig.vehicle.mass_kg;
    // The vehicle coasts on the road load the plan compares with; the grade's force acts on
    // the mass, the deceleration on the effective mass.
    let t = spec.target;
    let mut seq = Sequencer::new(compiled);
    run(&mut seq, 3000.0, |d, v| match d.drive {
        Drive::Speed { .. } => 2.0,
        Drive::Pedals { .. } => {
            let grade_n = m_kg * GRAVITY_MPS2 * d.grade / (1.0 + d.grade * d.grade).sqrt();
            -(t.force_n(v) + grade_n) / spec.effective_mass_kg
        }
    });
    let r = &seq.results()[0];
    assert_eq!(r.outcome, StepOutcome::Completed);
    let step = &seq.plan().steps[0];
    let value = |name: &str| {
        let i = (0..step.result_count())
            .find(|&i| step.result_name(i) == name)
            .unwrap();
        r.values[i]
    };
    assert!(
        (value("a_n") / t.a_n - 1.0).abs() < 1e-3,
        "{}",
        value("a_n")
    );
    assert!(
        value("b_n_per_mps").abs() < 1e-2,
        "{}",
        value("b_n_per_mps")
    );
    assert!((value("c_n_per_mps2") / t.c_n_per_mps2 - 1.0).abs() < 1e-3);
    assert!(value("a_error_pct").abs() < 0.1 && value("c_error_pct").abs() < 0.1);
    assert!((value("from_kmh") - 100.0).abs() < 1e-9);
    assert!(value("residual_n") < 1.0);
    assert_eq!(r.passed, [Some(true)]);
    assert_eq!(seq.verdict(), Verdict::Passed);
}

#[test]
fn a_sweep_unrolls_every_point_of_its_grid_and_a_repeat_its_count() {
    let text = plan(
        "[[step]]\nkind = \"sweep\"\npoints = { speed_kmh = [30.0, 60.0, 90.0], grade = [0.0, 0.04] }\n\
         [[step.step]]\nname = \"hold\"\nkind = \"hold\"\nduration_s = 2.0\n\
         [[step.step]]\nname = \"wet\"\nkind = \"set\"\nset = { friction_scale = 0.5 }\n\n\
         [[step]]\nkind = \"repeat\"\ntimes = 3\n[[step.step]]\nname = \"brake\"\nkind = \"hold\"\n\
         pedal = { brake = 0.2 }\nduration_s = 1.0\n",
    );
    let p = compile(&text, "plan.toml", &car()).unwrap();
    assert_eq!(p.steps.len(), 2 * 3 * 2 + 3);
    // Grid keys in alphabetical order, the first outermost: grade, then speed.
    let holds: Vec<(f64, f64)> = p
        .steps
        .iter()
        .filter(|s| s.name.starts_with("hold"))
        .map(|s| match (s.target, s.grade) {
            (
                hilrig_plan::Target::Speed(hilrig_plan::Profile::Hold(v)),
                hilrig_plan::Profile::Hold(g),
            ) => (g, v * 3.6),
            other => panic!("{other:?}"),
        })
        .collect();
    let expected = [
        (0.0, 30.0),
        (0.0, 60.0),
        (0.0, 90.0),
        (0.04, 30.0),
        (0.04, 60.0),
        (0.04, 90.0),
    ];
    for ((g, v), (eg, ev)) in holds.iter().zip(expected) {
        assert!((g - eg).abs() < 1e-12 && (v - ev).abs() < 1e-9, "{holds:?}");
    }
    assert_eq!(p.steps[0].name, "hold [grade=0, speed_kmh=30]");
    assert_eq!(
        p.steps[0].point,
        [("grade".to_string(), 0.0), ("speed_kmh".to_string(), 30.0)]
    );
    assert_eq!(p.steps[12].name, "brake [repeat=1]");
    assert_eq!(p.steps[14].point, [("repeat".to_string(), 3.0)]);
}

#[test]
fn bad_sweeps_are_refused_with_the_reason() {
    let hold = "[[step.step]]\nkind = \"hold\"\nspeed_kmh = 10.0\nduration_s = 1.0\n";
    refused(
        &format!("[[step]]\nkind = \"sweep\"\npoints = {{ colour = [1.0] }}\n{hold}"),
        "step[0].step[0].points",
        &["'colour'", "speed_kmh"],
    );
    refused(
        &format!("[[step]]\nkind = \"sweep\"\n{hold}"),
        "step[0].points",
        &["needs its points"],
    );
    refused(
        &format!(
            "[[step]]\nkind = \"sweep\"\npoints = {{ speed_kmh = [{}] }}\n{hold}",
            vec!["1.0"; 300].join(", ")
        ),
        "step[0]",
        &["300 steps", "at most 256"],
    );
    refused(
        "[[step]]\nkind = \"repeat\"\ntimes = 2\n[[step.step]]\nkind = \"repeat\"\ntimes = 2\n",
        "step[0].step[0].kind",
        &["inside another"],
    );
    refused(
        "[[step]]\nkind = \"repeat\"\ntimes = 0\n[[step.step]]\nkind = \"hold\"\nspeed_kmh = 1.0\nduration_s = 1.0\n",
        "step[0].times",
        &["times = 1..256"],
    );
}

#[test]
fn a_percentile_is_exact_between_the_order_statistics() {
    // The speed climbs 1 m/s per s: the window's ticks from t = 1 s are 1.000, 1.001, … 3.000
    // (2001 of them), so the p-th percentile is 1.000 + h·0.001 with h = 2000·p/100.
    let text = plan(
        "[[step]]\nkind = \"hold\"\nspeed_kmh = 3.6\nduration_s = 3.0\n\
         [[step.measure]]\nname = \"p95\"\nchannel = \"plant.speed_mps\"\nstat = \"p95\"\nfrom_s = 1.0\n\
         [[step.measure]]\nname = \"median\"\nchannel = \"plant.speed_mps\"\nstat = \"median\"\nfrom_s = 1.0\n\
         [[step.measure]]\nname = \"p0\"\nchannel = \"plant.speed_mps\"\nstat = \"p0\"\nfrom_s = 1.0\n",
    );
    let mut seq = Sequencer::new(compile(&text, "plan.toml", &car()).unwrap());
    run(&mut seq, 10.0, |_, _| 1.0);
    let v = &seq.results()[0].values;
    let expected = |p: f64| 1.0 + 2000.0 * p / 100.0 * 0.001;
    assert!((v[0] - expected(95.0)).abs() < 1e-9, "{v:?}");
    assert!((v[1] - expected(50.0)).abs() < 1e-9, "{v:?}");
    assert!((v[2] - 1.0).abs() < 1e-9, "{v:?}");
    refused(
        "[[step]]\nkind = \"hold\"\nspeed_kmh = 3.6\nduration_s = 3.0\n[[step.measure]]\n\
         name = \"x\"\nchannel = \"plant.speed_mps\"\nstat = \"p101\"",
        "step[0].measure[0].stat",
        &["'p101'", "pNN"],
    );
    refused(
        "[[step]]\nkind = \"hold\"\nspeed_kmh = 3.6\nduration_s = 9000.0\n[[step.measure]]\n\
         name = \"x\"\nchannel = \"plant.speed_mps\"\nstat = \"p50\"",
        "step[0].measure[0].stat",
        &["keeps every tick"],
    );
}

#[test]
fn a_fault_with_on_fault_stops_then_goes_on_at_its_step_and_a_spent_one_does_not() {
    let text = plan(
        "[[step]]\nname = \"a\"\nkind = \"hold\"\nspeed_kmh = 36.0\nduration_s = 5.0\n\
         on_fault = { goto = \"b\" }\n\n[[step]]\nname = \"b\"\nkind = \"hold\"\n\
         speed_kmh = 18.0\nduration_s = 1.0\n",
    );
    let mut seq = Sequencer::new(compile(&text, "plan.toml", &car()).unwrap());
    let d = seq.target(0.0).unwrap();
    assert!(d.stop.is_none());
    assert!(seq.fault(1.0, 10.0), "step a has an on_fault");
    assert_eq!(seq.results()[0].outcome, StepOutcome::Faulted);
    // The recovery: a controlled stop from 10 m/s at the rig's deceleration.
    let d = seq.target(1.001).unwrap();
    let stop = d.stop.expect("a stop ramp");
    assert_eq!((stop.started_time_s, stop.from_speed_mps), (1.0, 10.0));
    assert_eq!(stop.decel_mps2, car().safety.stop_decel_mps2);
    assert!(
        !seq.fault(1.002, 9.0),
        "no second recovery while one is under way"
    );
    seq.observe(1.001, |_| Some(5.0));
    assert!(seq.recovering());
    seq.observe(5.0, |_| Some(0.0));
    assert!(!seq.recovering());
    let d = seq.target(5.001).unwrap();
    assert_eq!(d.step, 1, "it goes on at b");
    assert!(d.stop.is_none());
    // b has no on_fault: the plant's own reaction.
    assert!(!seq.fault(5.5, 5.0));
    assert_eq!(
        seq.verdict(),
        Verdict::Failed,
        "a faulted step fails the plan"
    );
}
