//! The `can` backend in-process, against its simulated stand: it tracks like the `sim`
//! backend within the DBC's quantisation, bad frames are counted and change nothing, stale
//! readings and fault bits fault the unit at the tick the budget says, the safe state runs
//! over CAN in real time, and a real interface on a kernel without SocketCAN is refused.

use hilrig_config::{BUILTIN_RIGS, Backend, CanInterface, Rig};
use hilrig_dyno::backend::{Answer, StandBackend};
use hilrig_runtime::exit;
use hilrig_stand::StandCommand;
use std::time::Instant;

fn builtin(name: &str) -> String {
    BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| t.to_string())
        .unwrap()
}

fn rig(text: &str) -> Rig {
    hilrig_config::parse(text, "test.toml", None).unwrap_or_else(|e| panic!("{e}"))
}

fn can_rig() -> Rig {
    rig(&builtin("awd-car-can"))
}

/// With a malformed frame every `every` stand steps.
fn injecting_rig(every: u64) -> Rig {
    rig(&builtin("awd-car-can").replace(
        "reading_timeout_s = 0.02   #",
        &format!("inject_bad_frames_every = {every}\nreading_timeout_s = 0.02   #"),
    ))
}

/// A plant-like command for tick `k` at 1 kHz: the shaft accelerates at 80 rad/s² from
/// 50 rad/s with a pedal that rises and falls, then brakes with regen.
fn command(k: u64) -> StandCommand {
    let t = k as f64 * 1e-3;
    let (speed, accel, pedal, regen) = if t < 2.0 {
        (
            50.0 + 80.0 * t,
            80.0,
            0.2 + 0.3 * (t * 3.0).sin().abs(),
            0.0,
        )
    } else {
        let t2 = t - 2.0;
        (210.0 - 60.0 * t2, -60.0, 0.0, 0.4)
    };
    StandCommand {
        shaft_speed_setpoint_radps: speed,
        shaft_accel_setpoint_radps2: accel,
        pedal,
        regen,
        ..StandCommand::default()
    }
}

fn open(rig: &Rig, unit: usize) -> StandBackend {
    StandBackend::open(rig, &rig.units[unit]).unwrap_or_else(|r| panic!("{}", r.message))
}

fn run(backend: &mut StandBackend, ticks: u64) -> Vec<Answer> {
    (0..ticks)
        .map(|k| {
            backend
                .step(1e-3, &command(k), f64::INFINITY)
                .unwrap_or_else(|f| panic!("tick {k}: {}", f.reason))
        })
        .collect()
}

#[test]
fn the_can_sim_stand_is_the_sim_units_stand() {
    let sim = rig(&builtin("awd-car"));
    let can = can_rig();
    for (s, c) in sim.units.iter().zip(&can.units) {
        let (Backend::Sim(sim_stand), Backend::Can(unit)) = (&s.backend, &c.backend) else {
            panic!("awd-car has sim units, awd-car-can CAN units");
        };
        let CanInterface::Sim { stand, .. } = &unit.interface else {
            panic!("awd-car-can's units are on interface \"sim\"");
        };
        assert_eq!(stand, sim_stand, "unit {}", c.id);
        assert_eq!(c.rotor_inertia_kgm2(), s.rotor_inertia_kgm2());
        assert_eq!(c.peak_torque_nm(), s.peak_torque_nm());
    }
}

/// Tolerances from the reference DBC's resolution: the torque request travels in 0.1 N·m
/// steps, so the power unit's torque may be 0.05 N·m off; the dyno's speed PI (kp = 25 and 26
/// N·m per rad/s here) answers such a disturbance with a speed deviation of about
/// 0.05 / 25 = 2 mrad/s. The speed setpoint travels in 0.1 mrad/s steps, the flange torque
/// reading in 1 mN·m and the speed reading in 0.1 mrad/s steps (so the shaft acceleration from
/// two readings is within 0.1 rad/s² at 1 kHz, plus the speed deviation's own change). Bounds:
/// torque 0.1 N·m, speed 5 mrad/s, acceleration 0.5 rad/s² (measured: ≤ 0.05 N·m,
/// ≤ 1.3 mrad/s, ≤ 0.19 rad/s²; `--nocapture` prints them).
#[test]
fn can_sim_tracks_like_the_sim_backend_within_the_dbc_resolution() {
    let sim_rig = rig(&builtin("awd-car"));
    let can_rig = can_rig();
    let ticks = 3000;
    for unit in 0..2 {
        let a = run(&mut open(&sim_rig, unit), ticks);
        let b = run(&mut open(&can_rig, unit), ticks);
        let (mut torque_max, mut speed_max, mut accel_max) = (0f64, 0f64, 0f64);
        // Tick 0 has no previous speed reading on CAN (acceleration 0): compare from tick 1.
        for (x, y) in a.iter().zip(&b).skip(1) {
            torque_max = torque_max
                .max((x.measurement.shaft_torque_nm - y.measurement.shaft_torque_nm).abs());
            speed_max = speed_max
                .max((x.measurement.shaft_speed_radps - y.measurement.shaft_speed_radps).abs());
            accel_max = accel_max.max((x.shaft_accel_radps2 - y.shaft_accel_radps2).abs());
        }
        println!(
            "unit {unit}: CAN vs sim over {ticks} ticks: torque {torque_max:.4} N·m, speed \
             {speed_max:.6} rad/s, acceleration {accel_max:.4} rad/s²"
        );
        assert!(torque_max < 0.1, "torque differs by {torque_max} N·m");
        assert!(speed_max < 5e-3, "speed differs by {speed_max} rad/s");
        assert!(
            accel_max < 0.5,
            "acceleration differs by {accel_max} rad/s²"
        );
        // The torques are real: the unit drives, then regenerates.
        assert!(b.iter().any(|x| x.measurement.shaft_torque_nm > 50.0));
        assert!(b.iter().any(|x| x.measurement.shaft_torque_nm < -20.0));
    }
}

#[test]
fn bad_frames_are_counted_per_kind_and_change_nothing() {
    let ticks = 1000;
    let every = 7;
    let clean = run(&mut open(&can_rig(), 0), ticks);
    let mut injected = open(&injecting_rig(every), 0);
    let dirty = run(&mut injected, ticks);
    // Bit for bit (Debug prints every f64 exactly; NaN marks what CAN does not measure).
    assert_eq!(
        format!("{clean:?}"),
        format!("{dirty:?}"),
        "a bad frame changed an answer"
    );
    let report = injected.report().unwrap();
    let sim = report.sim_stand.unwrap();
    assert_eq!(sim.steps, ticks);
    let n = ticks / every;
    assert_eq!(sim.injected.total, n);
    assert_eq!(report.bad_frames.wrong_dlc, n.div_ceil(3));
    assert_eq!(report.bad_frames.unknown_id, (n + 1) / 3);
    assert_eq!(report.bad_frames.out_of_range, n / 3);
    assert_eq!(report.bad_frames.remote + report.bad_frames.other, 0);
    assert_eq!(report.bad_frames.total, n);
    assert_eq!(sim.alive_counter_errors, 0);
    assert_eq!(
        sim.bad_frames.total, 0,
        "the unit's own frames are all valid"
    );
    // Commands: 2 frames a tick; readings: 3 frames a tick, plus the injected ones.
    assert_eq!(report.frames_sent, 2 * ticks);
    assert_eq!(report.frames_received, 3 * ticks + n);
    assert_eq!(report.fault, None);
}

#[test]
fn a_silent_stand_faults_the_unit_when_its_readings_pass_the_timeout() {
    let rig = can_rig();
    let mut backend = open(&rig, 0);
    run(&mut backend, 100);
    backend
        .can_mut()
        .unwrap()
        .simulated_stand_mut()
        .unwrap()
        .set_silent(true);
    // The last readings arrived at tick 99; at 1 kHz they are older than 20 ms at tick 120.
    let mut faulted_at = None;
    for k in 100..200 {
        if let Err(f) = backend.step(1e-3, &command(k), f64::INFINITY) {
            assert!(
                f.reason.contains("no valid shaft torque reading")
                    && f.reason.contains("interface 'sim'")
                    && f.reason.contains("reading_timeout_s 0.020"),
                "{}",
                f.reason
            );
            faulted_at = Some(k);
            break;
        }
    }
    assert_eq!(faulted_at, Some(120));
    assert!(backend.report().unwrap().fault.is_some());
}

#[test]
fn fault_bits_fault_the_unit_and_the_safe_state_runs_over_can_in_real_time() {
    let rig = can_rig();
    let mut backend = open(&rig, 1);
    let answers = run(&mut backend, 1500);
    let speed = answers.last().unwrap().measurement.shaft_speed_radps;
    backend
        .can_mut()
        .unwrap()
        .simulated_stand_mut()
        .unwrap()
        .set_fault_bits(0, 0x4);
    let f = backend
        .step(1e-3, &command(1500), f64::INFINITY)
        .expect_err("inverter fault bits fault the unit");
    assert!(f.reason.contains("inverter fault bits 0x4"), "{}", f.reason);
    let ramp_radps2 = rig.units[1].safe_ramp_radps2;
    let wall = Instant::now();
    let safe = backend.safe_state(ramp_radps2);
    let wall_s = wall.elapsed().as_secs_f64();
    let expected_s = speed / ramp_radps2;
    println!(
        "safe state from {speed:.1} rad/s at {ramp_radps2} rad/s²: {:.3} s real time \
         (ideal {expected_s:.3} s), {} steps, reached {}, standby {}",
        safe.duration_s, safe.steps, safe.reached, safe.standby
    );
    assert!(!safe.simulated && safe.reached && safe.standby);
    assert!(
        wall_s >= expected_s * 0.95 && safe.duration_s >= expected_s * 0.95,
        "the ramp ran faster than real time: {wall_s} s"
    );
    assert!(wall_s < expected_s + 1.0, "the ramp took {wall_s} s");
    let stand = backend
        .can_mut()
        .unwrap()
        .simulated_stand_mut()
        .unwrap()
        .stand()
        .unwrap();
    assert!(stand.measurement().shaft_speed_radps.abs() < 0.5);
    let report = backend.report().unwrap();
    assert!(report.fault.unwrap().contains("0x4"));
    assert_eq!(report.safe_state.unwrap().steps, safe.steps);
}

#[test]
fn a_real_interface_is_refused_where_the_kernel_has_no_socketcan() {
    let text = builtin("awd-car-can")
        .replace("mode = \"lockstep\"", "mode = \"realtime\"")
        .replacen("\ninterface = \"sim\"", "\ninterface = \"vcan0\"", 1);
    let rig = rig(&text);
    let Backend::Can(can) = &rig.units[0].backend else {
        panic!("awd-car-can's units are CAN units");
    };
    assert_eq!(can.interface_name(), "vcan0");
    match StandBackend::open(&rig, &rig.units[0]) {
        Err(refusal) => {
            println!("refused: {}", refusal.message);
            assert_eq!(refusal.exit_code, exit::CONFIG);
            for word in ["'vcan0'", "nothing was started", "interface = \"sim\""] {
                assert!(refusal.message.contains(word), "{}", refusal.message);
            }
            if hilrig_dyno::hilrig_can::probe_kernel_support().is_err() {
                assert!(
                    refusal.message.contains("modprobe can can_raw"),
                    "{}",
                    refusal.message
                );
            }
        }
        Ok(_) => println!("vcan0 exists on this machine: the unit opened it"),
    }
}
