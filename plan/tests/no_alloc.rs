//! Running a plan allocates nothing: every table is sized when the sequencer is made, so the
//! plant's hard-timed path stays free of allocation with a plan on it. Counted with a global
//! allocator of this test binary's own (`tests/common`).

use hilrig_config::load;
use hilrig_plan::{Sequencer, compile};
mod common;

const PLAN: &str = r#"
[plan]
name = "busy"
[[step]]
kind = "ramp"
speed_kmh = [0.0, 50.0]
grade = [0.0, 0.05]
duration_s = 2.0
  [[step.measure]]
  name = "torque"
  channel = "unit.rear.shaft_torque_nm"
  stat = "rms"
[[step]]
kind = "hold"
speed_kmh = 50.0
duration_s = 2.0
  [[step.measure]]
  name = "speed"
  channel = "plant.speed_mps"
  stat = "mean"
  from_s = 0.5
  [[step.measure]]
  name = "slip"
  channel = "axle.front.slip"
  stat = "max"
  [[step.measure]]
  name = "speed p95"
  channel = "plant.speed_mps"
  stat = "p95"
  [[step.check]]
  result = "speed"
  low = 0.0
[[step]]
kind = "hold"
pedal = { brake = 0.3 }
until = { channel = "plant.speed_mps", below = 0.5 }
timeout_s = 3.0

[[step]]
kind = "set"
set = { friction_scale = 0.6, road_load_scale = 1.2, wind_mps = 2.0 }

[[step]]
kind = "drive"
cycle = "builtin:accel-brake"
compliance = "wltp"
"#;

#[test]
fn a_whole_plan_runs_without_one_allocation() {
    let rig = load("builtin:awd-car").unwrap();
    let mut seq = Sequencer::new(compile(PLAN, "plan.toml", &rig).unwrap());
    let before = common::allocations();
    assert!(before > 0, "the counter counts (compiling allocated)");
    let mut k = 0u64;
    while !seq.finished() && k < 100_000 {
        let t = k as f64 * 1e-3;
        let _ = seq.target(t);
        let speed = (14.0 - (t - 4.0).max(0.0) * 7.0).max(0.0);
        let _ = seq.observe(t + 1e-3, |_| Some(speed));
        k += 1;
    }
    let during = common::allocations() - before;
    assert!(seq.finished(), "the plan ends");
    assert_eq!(during, 0, "{during} allocations in {k} ticks");
    // The drive's trace (the speed above, 0 by then) leaves the band: its excursions are
    // counted in place.
    assert!(seq.compliance(4).unwrap().excursion_count() > 0);
    assert_eq!(seq.verdict(), hilrig_plan::Verdict::Failed);
}
