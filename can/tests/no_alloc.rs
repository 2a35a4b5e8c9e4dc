//! The per-tick calls allocate nothing: counted with a wrapping global allocator.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use common::{stand, stand_db};
use hilrig_can::{
    CanFrame, CanId, CommandFrames, DriveMode, DynoMode, Loopback, StandCommand, Transport,
};

struct Counting;
static ALLOCS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn encode_decode_and_loopback_do_not_allocate_per_tick() {
    let db = stand_db();
    let mut stand = stand();
    let (mut unit_end, mut stand_end) = Loopback::pair(64);
    let mut out = CommandFrames::default();
    let flange = db.message_index("FLANGE_DATA").unwrap();
    let bad = [
        CanFrame::new(CanId::Standard(0x333), &[0; 8]).unwrap(),
        CanFrame::new(CanId::Standard(0x200), &[0; 3]).unwrap(),
        CanFrame::new(CanId::Standard(0x200), &[0xFF, 0xFF, 0x7F, 0, 0x7D, 0]).unwrap(),
    ];
    let mut values = [0f64; 64];
    // Warm-up outside the count (the channel and lazy statics may set up on first use).
    unit_end.send(&bad[0]).unwrap();
    let _ = stand_end.recv_timeout(Duration::ZERO);
    let _ = stand_end.recv_timeout(Duration::from_micros(10));

    let before = ALLOCS.load(Ordering::Relaxed);
    let t0 = Instant::now();
    for k in 0..10_000u32 {
        let cmd = StandCommand {
            dyno_mode: if k % 2 == 0 {
                DriveMode::Control(DynoMode::Speed)
            } else {
                DriveMode::Control(DynoMode::Torque)
            },
            dyno_speed_setpoint_radps: f64::from(k % 1000) * 0.1,
            dyno_accel_setpoint_radps2: 0.0,
            dyno_torque_setpoint_nm: -f64::from(k % 500),
            pu_torque_request_nm: f64::from(k % 300),
        };
        stand.encode_commands(&cmd, &mut out).unwrap();
        for f in out.as_slice() {
            unit_end.send(f).unwrap();
        }
        while let Ok(f) = stand_end.recv_timeout(Duration::ZERO) {
            let _ = db.decode(&f, &mut values);
        }
        let reply = db
            .encode(flange, &[f64::from(k % 100), 1000.0, 0.0])
            .unwrap();
        stand_end.send(&reply).unwrap();
        stand_end.send(&bad[(k % 3) as usize]).unwrap();
        loop {
            match unit_end.recv_timeout(Duration::ZERO) {
                Ok(f) => {
                    let _ = stand.on_frame(&f, t0);
                }
                Err(e) => {
                    assert!(e.is_timeout());
                    break;
                }
            }
        }
    }
    let allocs = ALLOCS.load(Ordering::Relaxed) - before;
    let elapsed = t0.elapsed();
    println!(
        "10000 ticks (2 commands out, 2 frames in, 1 bad): {allocs} allocations, {:.2} µs/tick",
        elapsed.as_secs_f64() * 1e6 / 10_000.0
    );
    assert_eq!(allocs, 0);
    assert_eq!(stand.bad_frames().total(), 10_000);
}
