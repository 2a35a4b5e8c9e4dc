//! `Stand::step` must not allocate: it runs inside the dyno process's hard-timed loop.
//!
//! A counting global allocator wraps the system one; this file holds a single test so no other
//! test thread allocates while it counts.

use hilrig_stand::{DynoMode, ShaftParams, Stand, StandCommand, StandParams};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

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
    let before = ALLOCATIONS.load(Ordering::SeqCst);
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
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "step allocated {} times", after - before);
}
