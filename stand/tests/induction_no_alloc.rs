//! `Stand::step` with the induction model must not allocate either (same counting-allocator
//! approach as `no_alloc.rs`; one test per file so no other test thread allocates meanwhile).

use hilrig_stand::induction::MrasParams;
use hilrig_stand::{PowerUnitModel, SpeedFeedback, Stand, StandCommand, StandParams};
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
fn induction_step_does_not_allocate() {
    let mut encoder = Stand::new(StandParams::thesis_induction(), 0.0).unwrap();
    let mut p = StandParams::thesis_induction();
    if let PowerUnitModel::Induction(ind) = &mut p.power_unit_model {
        ind.speed_feedback = SpeedFeedback::Mras(MrasParams::default_tuning());
    }
    let mut sensorless = Stand::new(p, 30.0).unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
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
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "step allocated {} times", after - before);
}
