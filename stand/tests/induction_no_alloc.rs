//! `Stand::step` with the induction model must not allocate either (same counting-allocator
//! approach as `no_alloc.rs`; one test per file so no other test thread allocates meanwhile).

use hilrig_stand::induction::MrasParams;
use hilrig_stand::{PowerUnitModel, SpeedFeedback, Stand, StandCommand, StandParams};

// The runtime's counting allocator counts per thread, so the test harness's own threads
// cannot make this test fail.
#[global_allocator]
static GLOBAL: hilrig_runtime::alloc::Counting = hilrig_runtime::alloc::Counting;

#[test]
fn induction_step_does_not_allocate() {
    let mut encoder = Stand::new(StandParams::thesis_induction(), 0.0).unwrap();
    let mut p = StandParams::thesis_induction();
    if let PowerUnitModel::Induction(ind) = &mut p.power_unit_model {
        ind.speed_feedback = SpeedFeedback::Mras(MrasParams::default_tuning());
    }
    let mut sensorless = Stand::new(p, 30.0).unwrap();
    let before = hilrig_runtime::alloc::allocations();
    let mut sum = 0.0;
    for k in 0..2000 {
        let cmd = StandCommand {
            shaft_speed_setpoint_radps: (k % 150) as f64,
            shaft_accel_setpoint_radps2: 20.0,
            pedal: if k % 800 < 400 { 0.8 } else { 0.0 },
            regen: 0.5,
            ..Default::default()
        };
        sum += encoder.step(1e-3, &cmd).shaft_torque_nm;
        sum += sensorless.step(1e-3, &cmd).shaft_torque_nm;
        sum += sensorless.induction_diagnostics().unwrap().rotor_flux_wb;
    }
    let after = hilrig_runtime::alloc::allocations();
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "step allocated {} times", after - before);
}
