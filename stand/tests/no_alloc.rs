//! `Stand::step` must not allocate: it runs inside the dyno process's hard-timed loop.
//!
//! The runtime's counting global allocator counts this thread's allocations only.

use hilrig_stand::{
    DynoMode, ShaftParams, Stand, StandCommand, StandParams, VirtualPowerUnit, VirtualUnitCommand,
    VirtualUnitParams,
};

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

#[test]
fn virtual_unit_step_does_not_allocate() {
    // The plant steps virtual units inside its hard-timed tick: envelope and induction.
    let mut envelope = VirtualPowerUnit::new(
        VirtualUnitParams::from_stand(&StandParams::car_default()),
        0.0,
    )
    .unwrap();
    let mut induction = VirtualPowerUnit::new(
        VirtualUnitParams::from_stand(&StandParams::thesis_induction()),
        10.0,
    )
    .unwrap();
    let before = hilrig_runtime::alloc::allocations();
    let mut sum = 0.0;
    for k in 0..2000 {
        let cmd = VirtualUnitCommand {
            shaft_speed_radps: (k % 150) as f64,
            shaft_accel_radps2: 20.0,
            pedal: if k % 800 < 400 { 0.8 } else { 0.0 },
            regen: 0.5,
            torque_limit_nm: (k % 3 == 0).then_some(400.0),
        };
        sum += envelope.step(1e-3, &cmd).electrical_power_w;
        sum += induction.step(1e-3, &cmd).electrical_power_w;
        sum += envelope.electrical_demand_w(cmd.pedal, cmd.regen, cmd.shaft_speed_radps);
    }
    let after = hilrig_runtime::alloc::allocations();
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "step allocated {} times", after - before);
}
