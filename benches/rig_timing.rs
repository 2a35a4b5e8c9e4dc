//! Whole-rig timing, multi-process (real `hilrig run`):
//! 0. the machine's floor: a bare absolute-deadline loop, no IPC, at 1 and 10 kHz;
//! 1. realtime loop quality at 1, 5 and 10 kHz with 2 and 4 simulated units and a logger:
//!    missed periods, wake lateness and loop round-trip percentiles;
//! 2. lockstep throughput: simulated seconds per wall second for the 2-axle car and the 3-axle
//!    truck on a long cycle, the hand-off by polling and by sleeping side by side, with the
//!    logger and without.
//!
//! `cargo bench --bench rig_timing` prints the README's tables. `HILRIG_BENCH_SECONDS` sets the
//! realtime run length (default 60 s), `HILRIG_BENCH_LOCKSTEP_S` the lockstep cycle length
//! (default 1800 s), `HILRIG_BENCH_ONLY=realtime|lockstep` runs one part,
//! `HILRIG_BENCH_UNITS=2,4` and `HILRIG_BENCH_RATES=1000,5000,10000` pick realtime rows. Under
//! `cargo test --benches` it runs a short smoke pass.

use hilrig_runtime::clock;
use std::path::{Path, PathBuf};
use std::process::Command;

const CAR: &str = include_str!("../config/rigs/awd-car.toml");
const TRUCK: &str = include_str!("../config/rigs/truck-6x6.toml");

fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A 4-axle, 4-unit rig: the truck with a fourth driven axle.
fn four_axle() -> String {
    TRUCK
        .replace("name = \"truck-6x6\"", "name = \"truck-8x8\"")
        .replace("x_m = 2.6", "x_m = 3.0")
        + r#"
[[axle]]
id = "second"
unit = "second"
x_m = 1.6
wheel_radius_m = 0.53
inertia_kgm2 = 35.0
gear_ratio = 5.0
brake_torque_max_nm = 18000.0

[[unit]]
id = "second"
backend = "sim"
peak_torque_nm = 1900.0
max_power_kw = 170.0
max_speed_rpm = 2600.0
inertia_kgm2 = 1.5
[unit.dyno]
inertia_kgm2 = 3.0
torque_max_nm = 4000.0
power_max_kw = 260.0
"#
}

/// `base` in `mode` at `rate_hz` on `cycle` for `duration_s`. Realtime runs ask for what a
/// rig would: SCHED_FIFO for the plant (80) and every unit (70), locked memory (granted here,
/// as root; the summary's `timing.realtime` line says what was granted).
fn with(base: &str, mode: &str, rate_hz: u32, cycle: &str, duration_s: f64) -> String {
    let base = if mode == "realtime" {
        base.replace("backend = \"sim\"", "backend = \"sim\"\nfifo_priority = 70")
            + "\n[timing]\nplant_fifo_priority = 80\nlock_memory = true\n"
    } else {
        base.to_string()
    };
    base.replace("mode = \"lockstep\"", &format!("mode = \"{mode}\""))
        .replace("rate_hz = 1000", &format!("rate_hz = {rate_hz}"))
        .replace(
            "cycle = \"builtin:hilrig-default\"",
            &format!("cycle = \"{cycle}\""),
        )
        .replace("[run]\n", &format!("[run]\nduration_s = {duration_s}\n"))
}

/// A cycle of `length_s` seconds: the default cycle's speed trace repeated (flat road).
fn long_cycle_csv(length_s: f64) -> String {
    let mut cycle = hilrig_model::Cycle::builtin("hilrig-default").expect("built-in cycle");
    let period_s = cycle.duration_s();
    let mut out = String::from("time_s,speed_mps\n");
    let mut t: f64 = 0.0;
    while t <= length_s {
        let s = cycle.sample(t % period_s);
        out.push_str(&format!("{t},{}\n", s.speed_mps));
        t += 0.5;
    }
    out
}

fn run_rig(dir: &Path, name: &str, config: &str, extra: &[&str]) -> serde_json::Value {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, config).unwrap();
    let out = dir.join(name);
    let status = Command::new(env!("CARGO_BIN_EXE_hilrig"))
        .args([
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .env("HILRIG_IPC_PREFIX", format!("hbr{}_", std::process::id()))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    if !status.success() {
        eprintln!("{name}: {} {}", summary["outcome"], summary["faults"]);
    }
    summary
}

/// The logger's samples lost, its CPU time as a share of one core over the run's wall time
/// (%), and the recording's size per simulated minute (MB).
fn logger_figures(s: &serde_json::Value) -> (u64, f64, f64) {
    let lost = s["logger"]["samples_lost"].as_u64().unwrap_or(0);
    let bytes = s["logger"]["mcap_bytes"].as_f64().unwrap_or(0.0);
    let wall_s = s["wall_time_s"].as_f64().unwrap_or(f64::NAN);
    let sim_min = s["sim_time_s"].as_f64().unwrap_or(f64::NAN) / 60.0;
    let cpu_s = s["processes"]
        .as_array()
        .and_then(|ps| ps.iter().find(|p| p["role"] == "logger"))
        .and_then(|p| p["cpu_s"].as_f64())
        .unwrap_or(f64::NAN);
    (lost, 100.0 * cpu_s / wall_s, bytes / 1e6 / sim_min)
}

fn stolen_ms() -> u64 {
    hilrig_runtime::realtime::cpu_stolen_ms().unwrap_or(0)
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .unwrap_or_default()
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split(':').nth(1))
        .unwrap_or("unknown CPU")
        .trim()
        .to_string();
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
    format!(
        "{} × {cpu}, Linux {}",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        kernel.trim()
    )
}

fn main() {
    let benching = std::env::args().any(|a| a == "--bench");
    let realtime_s = env_f64("HILRIG_BENCH_SECONDS", if benching { 60.0 } else { 1.0 });
    let lockstep_s = env_f64(
        "HILRIG_BENCH_LOCKSTEP_S",
        if benching { 1800.0 } else { 5.0 },
    );
    let dir: PathBuf =
        std::env::temp_dir().join(format!("hilrig-rig-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!("machine: {}", machine());
    println!(
        "(`cargo bench --bench rig_timing`; realtime runs: plant SCHED_FIFO 80, units 70, mlockall, timer slack 1 ns)"
    );

    // `HILRIG_BENCH_ONLY=realtime` or `=lockstep` runs one of the two tables.
    let only = std::env::var("HILRIG_BENCH_ONLY").ok();
    let only = only.as_deref();
    if only.is_none_or(|o| o == "realtime") {
        realtime(&dir, realtime_s);
    }

    if only.is_none_or(|o| o == "lockstep") {
        lockstep(&dir, lockstep_s);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The machine's own floor: a bare loop on the plant's clock (`clock_nanosleep` to absolute
/// deadlines, SCHED_FIFO 80, mlockall, timer slack 1 ns), no IPC, no model, nothing else of
/// hilrig running. Missed periods are counted from the clock as the plant counts them. What
/// this loop misses, no rig on this machine can meet.
fn bare_loop(rate_hz: u32, duration_s: f64) -> (u64, u64, [u64; 4]) {
    let period_ns = 1_000_000_000 / u64::from(rate_hz);
    let ticks = (duration_s * f64::from(rate_hz)) as usize;
    std::thread::spawn(move || {
        let param = libc::sched_param { sched_priority: 80 };
        // SAFETY: pid 0 = this thread; a valid sched_param; mlockall and prctl have no
        // memory-safety preconditions. Refusals only make the floor worse, never better.
        unsafe {
            libc::sched_setscheduler(0, libc::SCHED_FIFO, &param);
            libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE);
            libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong);
        }
        let mut lateness_ns = Vec::with_capacity(ticks);
        let mut missed = 0u64;
        let mut deadline = clock::now_ns() + period_ns;
        while lateness_ns.len() < ticks {
            clock::sleep_until_ns(deadline);
            let late = clock::now_ns().saturating_sub(deadline);
            lateness_ns.push(late);
            let behind = late / period_ns;
            missed += behind;
            deadline += (behind + 1) * period_ns;
        }
        lateness_ns.sort_unstable();
        let at =
            |q: f64| lateness_ns[((q * lateness_ns.len() as f64) as usize).min(ticks - 1)] / 1000;
        (
            ticks as u64,
            missed,
            [at(0.5), at(0.99), at(0.999), lateness_ns[ticks - 1] / 1000],
        )
    })
    .join()
    .expect("bare loop thread")
}

/// Realtime loop quality at 1, 5 and 10 kHz with 2 and 4 units, logger attached.
fn realtime(dir: &Path, realtime_s: f64) {
    println!(
        "\nthe machine's floor: a bare absolute-deadline loop (SCHED_FIFO 80, mlockall), nothing else of hilrig running, {realtime_s} s per rate"
    );
    println!(
        "| rate | ticks | missed periods | wake lateness p50/p99/p99.9/max µs | CPU stolen by the hypervisor, ms |"
    );
    println!("|---|---|---|---|---|");
    for rate in [1000u32, 10000] {
        let stolen_before = stolen_ms();
        let (ticks, missed, [p50, p99, p999, max]) = bare_loop(rate, realtime_s);
        println!(
            "| {} kHz | {ticks} | {missed} ({:.3} %) | {p50} / {p99} / {p999} / {max} | {} |",
            rate / 1000,
            100.0 * missed as f64 / (ticks + missed).max(1) as f64,
            stolen_ms() - stolen_before
        );
    }

    println!("\nrealtime, logger attached, {realtime_s} s per run");
    println!(
        "| units | rate | outcome | ticks | missed periods | wake lateness p50/p99/p99.9/max µs | round trip p50/p99/p99.9 µs | late answers | logger: samples lost, CPU of one core, MB/min | CPU stolen by the hypervisor, ms |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    // `HILRIG_BENCH_UNITS=4` and `HILRIG_BENCH_RATES=10000` measure only those rows.
    let wanted = |var: &str, value: &str| {
        std::env::var(var)
            .map(|list| list.split(',').any(|v| v.trim() == value))
            .unwrap_or(true)
    };
    let rigs = [("2", CAR.to_string()), ("4", four_axle())];
    for (units, base) in rigs.iter().filter(|(u, _)| wanted("HILRIG_BENCH_UNITS", u)) {
        // At 1 kHz also with the deadline's final spin (`[timing] spin_us = 150`), which
        // trades 15 % of a core for the sleep's wake-up.
        for (rate, spin_us) in [(1000u32, 0u32), (1000, 150), (5000, 0), (10000, 0)] {
            if !wanted("HILRIG_BENCH_RATES", &rate.to_string()) {
                continue;
            }
            let name = format!("rt-{units}-{rate}-{spin_us}");
            let mut config = with(base, "realtime", rate, "builtin:hilrig-default", realtime_s);
            if spin_us > 0 {
                config = config.replace("[timing]\n", &format!("[timing]\nspin_us = {spin_us}\n"));
            }
            let stolen_before = stolen_ms();
            let s = run_rig(dir, &name, &config, &[]);
            let stolen = stolen_ms() - stolen_before;
            let t = &s["timing"];
            let w = &t["wake_lateness_us"];
            let r = &t["loop_round_trip_us"];
            if name == "rt-2-1000-0" {
                println!("<!-- grant: {} -->", t["realtime"]);
            }
            let ticks = s["ticks"].as_u64().unwrap_or(0);
            let missed = s["deadline_misses"].as_u64().unwrap_or(0);
            let (lost, logger_cpu, mb_per_min) = logger_figures(&s);
            println!(
                "| {units} | {} kHz{} | {} | {ticks} | {missed} ({:.3} %) | {:.0} / {:.0} / {:.0} / {:.0} | {:.0} / {:.0} / {:.0} | {} | {lost}, {logger_cpu:.0} %, {mb_per_min:.0} | {stolen} |",
                rate / 1000,
                if spin_us > 0 {
                    format!(", spin {spin_us} µs")
                } else {
                    String::new()
                },
                s["outcome"].as_str().unwrap_or("?"),
                100.0 * missed as f64 / (ticks + missed).max(1) as f64,
                w["p50"].as_f64().unwrap_or(0.0),
                w["p99"].as_f64().unwrap_or(0.0),
                w["p99_9"].as_f64().unwrap_or(0.0),
                w["max"].as_f64().unwrap_or(0.0),
                r["p50"].as_f64().unwrap_or(0.0),
                r["p99"].as_f64().unwrap_or(0.0),
                r["p99_9"].as_f64().unwrap_or(0.0),
                s["late_feedback"],
            );
        }
    }
}

/// Lockstep throughput on a long cycle, the two hand-offs side by side: polling with yields
/// (the default, `[timing] lockstep_yield_us = 1000`) and sleeping on the events (`= 0`), with
/// the logger attached and without.
fn lockstep(dir: &Path, lockstep_s: f64) {
    println!("\nlockstep throughput, {lockstep_s} s cycle (the default cycle repeated)");
    println!(
        "| rig | hand-off | logger | simulated s | wall s | × real time | waits ended awake / after sleeping | CPU s: plant, units, logger | logger MB/min |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    std::fs::write(dir.join("long.csv"), long_cycle_csv(lockstep_s)).unwrap();
    for (name, base) in [("awd-car", CAR), ("truck-6x6", TRUCK)] {
        for (handoff, yield_us, logger) in [
            ("poll, yielding (default)", 1000, true),
            ("poll, yielding (default)", 1000, false),
            ("sleep on events", 0, true),
        ] {
            let config = with(base, "lockstep", 1000, "long.csv", lockstep_s)
                + &format!("\n[timing]\nlockstep_yield_us = {yield_us}\n");
            let run = format!("ls-{name}-{yield_us}-{logger}");
            let s = run_rig(dir, &run, &config, if logger { &[] } else { &["--no-log"] });
            let sim = s["sim_time_s"].as_f64().unwrap_or(0.0);
            let wall = s["wall_time_s"].as_f64().unwrap_or(f64::NAN);
            let (_, _, mb_per_min) = logger_figures(&s);
            let cpu = |role: &str| -> f64 {
                s["processes"]
                    .as_array()
                    .map(|ps| {
                        ps.iter()
                            .filter(|p| p["role"] == role)
                            .filter_map(|p| p["cpu_s"].as_f64())
                            .sum()
                    })
                    .unwrap_or(0.0)
            };
            let t = &s["timing"];
            println!(
                "| {name} | {handoff} | {} | {sim:.0} | {wall:.1} | {:.1} | {} / {} | {:.1}, {:.1}, {} | {} |",
                if logger { "yes" } else { "no" },
                sim / wall,
                t["lockstep_waits_awake"],
                t["lockstep_waits_slept"],
                cpu("plant"),
                cpu("dyno"),
                if logger {
                    format!("{:.1}", cpu("logger"))
                } else {
                    "—".into()
                },
                if logger {
                    format!("{mb_per_min:.0}")
                } else {
                    "—".into()
                },
            );
        }
    }
}
