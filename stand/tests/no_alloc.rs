//! `Stand::step` must not allocate: it runs inside the dyno process's hard-timed loop.
//!
//! The runtime's counting global allocator counts this thread's allocations only.

use hilrig_stand::{DynoMode, ShaftParams, Stand, StandCommand, StandParams};

// The runtime's counting allocator counts per thread, so the test harness's own threads
// cannot make this test fail.
#[global_allocator]
static GLOBAL: hilrig_runtime::alloc::Counting = hilrig_runtime::alloc::Counting;

#[test]
fn step_does_not_allocate() {
    let mut rigid = Stand::new(StandParams::car_default(), 0.0).unwrap();
    let mut p = StandParams::car_default();
    p.shaft = ShaftParams {
        stiffness_nm_per_rad: 2e4,
        damping_nm_s_per_rad: 2.0,
        friction_nm: 1.5,
    };
    let mut compliant = Stand::new(p, 0.0).unwrap();
    let before = hilrig_runtime::alloc::allocations();
    let mut sum = 0.0;
    for k in 0..5000 {
        let cmd = StandCommand {
            shaft_speed_setpoint_radps: (k % 700) as f64,
            shaft_accel_setpoint_radps2: 50.0,
            pedal: if k % 2000 < 1000 { 0.8 } else { 0.0 },
            regen: 0.5,
            // Every third tick in torque mode, so both dyno modes and the switches are counted.
            dyno_mode: if k % 3 == 0 {
                DynoMode::Torque
            } else {
                DynoMode::Speed
            },
            dyno_torque_setpoint_nm: 100.0,
        };
        sum += rigid.step(1e-3, &cmd).shaft_torque_nm;
        sum += compliant.step(1e-3, &cmd).shaft_torque_nm;
        sum += rigid.measurement().dyno_torque_nm;
    }
    let after = hilrig_runtime::alloc::allocations();
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "step allocated {} times", after - before);
}
