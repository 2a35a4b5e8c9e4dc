//! The CAN backend's tick allocates nothing: counted per thread by the runtime's counting
//! allocator (the one the `hilrig` binary installs), over ticks with injected bad frames.

use hilrig_config::BUILTIN_RIGS;
use hilrig_dyno::backend::StandBackend;
use hilrig_runtime::alloc;
use hilrig_stand::StandCommand;

#[global_allocator]
static ALLOCATOR: alloc::Counting = alloc::Counting;

#[test]
fn a_can_tick_allocates_nothing() {
    let text = BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == "awd-car-can")
        .map(|(_, t)| {
            t.replace(
                "reading_timeout_s = 0.02   #",
                "inject_bad_frames_every = 3\nreading_timeout_s = 0.02   #",
            )
        })
        .unwrap();
    let rig = hilrig_config::parse(&text, "test.toml", None).unwrap();
    let mut backend =
        StandBackend::open(&rig, &rig.units[0]).unwrap_or_else(|r| panic!("{}", r.message));
    let command = |k: u64| StandCommand {
        shaft_speed_setpoint_radps: 100.0 + 0.05 * k as f64,
        shaft_accel_setpoint_radps2: 50.0,
        pedal: 0.4,
        regen: 0.0,
        ..StandCommand::default()
    };
    // Warm-up outside the count: the first tick builds the simulated stand.
    for k in 0..10 {
        backend.step(1e-3, &command(k), f64::INFINITY).unwrap();
    }
    let before = alloc::allocations();
    for k in 10..5010 {
        backend.step(1e-3, &command(k), f64::INFINITY).unwrap();
    }
    let allocations = alloc::allocations() - before;
    let report = backend.report().unwrap();
    println!(
        "5000 CAN ticks (2 frames out, 3 in, a bad one every 3rd): {allocations} allocations; \
         {} bad frames rejected",
        report.bad_frames.total
    );
    assert!(report.bad_frames.total > 1600);
    assert_eq!(allocations, 0);
}
