//! A plan run tick by tick against signals whose statistics are known in closed form: the
//! targets follow the steps, the measures give the mean, extremes, rms and integral of what
//! they saw, steps end by duration or condition, and the verdict follows the checks.

use hilrig_config::{Channel, Rig, VehicleChannel, load};
use hilrig_plan::{Drive, Sequencer, StepOutcome, Verdict, compile};

const DT_S: f64 = 1e-3;

fn car() -> Rig {
    load("builtin:awd-car").expect("the built-in car loads")
}

/// Runs `plan` at 1 kHz with `plant.speed_mps` = `speed(t)` (and every other channel 0) until
/// it ends or `max_s` passes; returns the sequencer and the speed targets it gave.
fn run(plan: &str, speed: impl Fn(f64) -> f64, max_s: f64) -> (Sequencer, Vec<(f64, Drive)>) {
    let mut seq = Sequencer::new(compile(plan, "plan.toml", &car()).expect("compiles"));
    let mut targets = Vec::new();
    let mut k = 0u64;
    while !seq.finished() && (k as f64) * DT_S < max_s {
        let t = k as f64 * DT_S;
        let d = seq.target(t).expect("a step is on");
        targets.push((t, d.drive));
        let t_after = (k + 1) as f64 * DT_S;
        let v = speed(t_after);
        seq.observe(t_after, |c| match c {
            Channel::Vehicle(VehicleChannel::SpeedMps) => Some(v),
            _ => Some(0.0),
        });
        k += 1;
    }
    (seq, targets)
}

#[test]
fn a_ramp_moves_the_target_linearly_then_holds_its_end() {
    let plan = r#"
[plan]
name = "ramp"
[[step]]
kind = "ramp"
speed_kmh = [36.0, 72.0]
grade = [0.0, 0.1]
duration_s = 2.0
[[step]]
kind = "hold"
speed_kmh = 72.0
duration_s = 1.0
"#;
    let mut seq = Sequencer::new(compile(plan, "plan.toml", &car()).unwrap());
    let d = seq.target(0.0).unwrap();
    assert_eq!(
        d.drive,
        Drive::Speed {
            speed_mps: 10.0,
            accel_mps2: 5.0
        }
    );
    let mid = seq.target(1.0).unwrap();
    let Drive::Speed {
        speed_mps,
        accel_mps2,
    } = mid.drive
    else {
        panic!("{mid:?}")
    };
    // Halfway: the mean of the ends, at the ramp's slope (10 → 20 m/s over 2 s).
    assert!((speed_mps - 15.0).abs() < 1e-12 && (accel_mps2 - 5.0).abs() < 1e-12);
    assert!((mid.grade - 0.05).abs() < 1e-12);
    // The step ends after its 2 s; the next begins where it left off.
    assert_eq!(seq.observe(2.0, |_| Some(0.0)), Some(0));
    let next = seq.target(2.0).unwrap();
    assert_eq!(next.step, 1);
    assert_eq!(
        next.drive,
        Drive::Speed {
            speed_mps: 20.0,
            accel_mps2: 0.0
        }
    );
    assert_eq!(next.grade, 0.0);
    assert_eq!(seq.results()[0].outcome, StepOutcome::Completed);
    assert_eq!(
        (seq.results()[0].start_s, seq.results()[0].end_s),
        (0.0, 2.0)
    );
}

#[test]
fn measures_give_the_closed_form_statistics_of_what_they_saw() {
    // v(t) = 2 + sin(2π t) over whole periods after the window opens at 1 s, for 4 s:
    // mean 2, min 1, max 3, rms √(4 + 1/2), ∫ v dt = 8 over the 4 s window.
    let plan = r#"
[plan]
name = "stats"
[[step]]
kind = "hold"
speed_kmh = 7.2
duration_s = 5.0
  [[step.measure]]
  name = "mean"
  channel = "plant.speed_mps"
  stat = "mean"
  from_s = 1.0
  [[step.measure]]
  name = "min"
  channel = "plant.speed_mps"
  stat = "min"
  from_s = 1.0
  [[step.measure]]
  name = "max"
  channel = "plant.speed_mps"
  stat = "max"
  from_s = 1.0
  [[step.measure]]
  name = "rms"
  channel = "plant.speed_mps"
  stat = "rms"
  from_s = 1.0
  [[step.measure]]
  name = "integral"
  channel = "plant.speed_mps"
  stat = "integral"
  from_s = 1.0
  [[step.measure]]
  name = "final"
  channel = "plant.speed_mps"
  stat = "final"
"#;
    let v = |t: f64| 2.0 + (2.0 * std::f64::consts::PI * t).sin();
    let (seq, _) = run(plan, v, 10.0);
    assert!(seq.finished());
    let r = &seq.results()[0];
    let [mean, min, max, rms, integral, fin] = r.values[..] else {
        panic!("{r:?}")
    };
    // 4001 samples over 4 whole periods (both ends included): the sample mean is off by at
    // most one sample's share.
    assert!((mean - 2.0).abs() < 2.0 / 4000.0, "mean {mean}");
    assert!(
        (min - 1.0).abs() < 1e-6 && (max - 3.0).abs() < 1e-6,
        "{min} {max}"
    );
    assert!((rms - 4.5f64.sqrt()).abs() < 1e-3, "rms {rms}");
    // Trapezoids of 1 ms on a sine: error O(dt²).
    assert!((integral - 8.0).abs() < 1e-5, "integral {integral}");
    assert!((fin - v(5.0)).abs() < 1e-12, "final {fin}");
}

#[test]
fn until_ends_at_the_condition_and_a_timeout_fails_the_plan() {
    let plan = |timeout_s: f64| {
        format!(
            r#"
[plan]
name = "until"
[[step]]
kind = "hold"
pedal = {{ accel = 0.5 }}
until = {{ channel = "plant.speed_mps", above = 3.0 }}
timeout_s = {timeout_s}
"#
        )
    };
    // v = 2 t: above 3 m/s from the first tick after 1.5 s.
    let (seq, targets) = run(&plan(10.0), |t| 2.0 * t, 20.0);
    let r = &seq.results()[0];
    assert_eq!(r.outcome, StepOutcome::Completed);
    assert!((r.end_s - 1.501).abs() < 1e-9, "ended at {}", r.end_s);
    assert!(targets.iter().all(|(_, d)| *d
        == Drive::Pedals {
            accel: 0.5,
            brake: 0.0
        }));
    assert_eq!(seq.verdict(), Verdict::Passed);

    let (seq, _) = run(&plan(1.0), |t| 2.0 * t, 20.0);
    let r = &seq.results()[0];
    assert_eq!(r.outcome, StepOutcome::TimedOut);
    assert!((r.end_s - 1.0).abs() < 1e-9, "timed out at {}", r.end_s);
    assert_eq!(seq.verdict(), Verdict::Failed);
}

#[test]
fn the_verdict_follows_the_fail_checks_and_only_those() {
    let plan = |low: f64, severity: &str| {
        format!(
            r#"
[plan]
name = "checks"
[[step]]
kind = "hold"
speed_kmh = 36.0
duration_s = 1.0
  [[step.measure]]
  name = "speed"
  channel = "plant.speed_mps"
  stat = "mean"
  [[step.check]]
  result = "speed"
  low = {low}
  severity = "{severity}"
"#
        )
    };
    // The speed is 10 m/s throughout.
    for (low, severity, passed, verdict) in [
        (9.0, "fail", true, Verdict::Passed),
        (11.0, "fail", false, Verdict::Failed),
        (11.0, "warn", false, Verdict::Passed),
    ] {
        let (seq, _) = run(&plan(low, severity), |_| 10.0, 5.0);
        assert_eq!(
            seq.results()[0].passed,
            [Some(passed)],
            "low {low} {severity}"
        );
        assert_eq!(seq.verdict(), verdict, "low {low} {severity}");
    }
}

#[test]
fn a_window_that_saw_no_tick_fails_its_check() {
    let plan = r#"
[plan]
name = "late window"
[[step]]
kind = "hold"
speed_kmh = 36.0
duration_s = 1.0
  [[step.measure]]
  name = "speed"
  channel = "plant.speed_mps"
  stat = "mean"
  from_s = 2.0
  [[step.check]]
  result = "speed"
  low = 0.0
"#;
    let (seq, _) = run(plan, |_| 10.0, 5.0);
    assert!(seq.results()[0].values[0].is_nan());
    assert_eq!(seq.results()[0].passed, [Some(false)]);
    assert_eq!(seq.verdict(), Verdict::Failed);
}
