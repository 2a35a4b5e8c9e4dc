//! `hilrig test`: a plan run on the whole built-in car (plant, two stand processes, logger),
//! its verdict in `summary.json` and in the exit code; a bad plan refused before anything
//! starts; a lockstep plan run repeated bit for bit, and replayed from its recording.

use crate::harness::*;
use std::time::Duration;

/// Accelerate to 36 km/h in 3 s, hold it 3 s, measure the mean speed after 1 s of settling and
/// check it against `low`..`high` m/s.
fn plan(low: f64, high: f64) -> String {
    format!(
        r#"
[plan]
name = "hold 36"
rig = "builtin:awd-car"

[[step]]
name = "accelerate"
kind = "ramp"
speed_kmh = [0.0, 36.0]
duration_s = 3.0

[[step]]
name = "hold"
kind = "hold"
speed_kmh = 36.0
duration_s = 3.0
  [[step.measure]]
  name = "speed"
  channel = "plant.speed_mps"
  stat = "mean"
  from_s = 1.0
  [[step.measure]]
  name = "rear torque"
  channel = "unit.rear.shaft_torque_nm"
  stat = "mean"
  from_s = 1.0
  [[step.check]]
  result = "speed"
  low = {low}
  high = {high}
"#
    )
}

fn test_run(sb: &Sandbox, plan_text: &str, out: &str) -> (Option<i32>, serde_json::Value) {
    test_run_with(sb, plan_text, out, &[])
}

fn test_run_with(
    sb: &Sandbox,
    plan_text: &str,
    out: &str,
    extra: &[&str],
) -> (Option<i32>, serde_json::Value) {
    let path = sb.write("plan.toml", plan_text);
    let mut args = vec![
        "test",
        path.to_str().unwrap(),
        "--mode",
        "lockstep",
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    let run = sb.run(&args, Duration::from_secs(120));
    let summary = read_json(&sb.dir.join(out).join("summary.json"));
    eprintln!("{}", String::from_utf8_lossy(&run.stdout));
    (run.status.code(), summary)
}

#[test]
fn a_passing_plan_exits_0_and_its_verdict_and_steps_are_in_the_summary() {
    let sb = Sandbox::new("plan-pass");
    let (code, s) = test_run(&sb, &plan(9.9, 10.1), "out");
    assert_eq!(code, Some(0), "{s:#}");
    assert_eq!(s["outcome"], "completed");
    assert_eq!(s["end_reason"], "test plan completed");
    let t = &s["test"];
    assert_eq!(t["plan"], "hold 36");
    assert_eq!(t["verdict"], "passed");
    let steps = t["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 2);
    assert_eq!(steps[0]["kind"], "ramp");
    assert_eq!(steps[1]["outcome"], "completed");
    assert!((steps[1]["start_s"].as_f64().unwrap() - 3.0).abs() < 2e-3);
    assert!((steps[1]["end_s"].as_f64().unwrap() - 6.0).abs() < 2e-3);
    // The driver held the speed the plan asked, on the real stands' torque.
    let speed = steps[1]["results"]["speed"].as_f64().unwrap();
    assert!((speed - 10.0).abs() < 0.1, "{speed}");
    assert!(steps[1]["results"]["rear torque"].as_f64().unwrap() > 0.0);
    let check = &steps[1]["checks"][0];
    assert_eq!(check["passed"], true);
    assert_eq!(
        (check["low"].as_f64(), check["high"].as_f64()),
        (Some(9.9), Some(10.1))
    );
    // The run ended with the plan: 6 s simulated, not the config's cycle.
    assert!(
        (s["sim_time_s"].as_f64().unwrap() - 6.0).abs() < 2e-3,
        "{s:#}"
    );
    // The plan's stage allocates nothing in the plant's loop.
    assert_eq!(
        s["timing"]["hot_path_allocations"].as_u64(),
        Some(0),
        "{:#}",
        s["timing"]
    );
    sb.assert_no_ipc_leftovers();
}

#[test]
fn a_failing_check_exits_5_with_its_value_and_bounds() {
    let sb = Sandbox::new("plan-fail");
    let (code, s) = test_run_with(&sb, &plan(10.5, 11.0), "out", &["--junit", "junit.xml"]);
    assert_eq!(code, Some(5), "{s:#}");
    // The rig itself was healthy.
    assert_eq!(s["outcome"], "completed");
    assert_eq!(s["test"]["verdict"], "failed");
    let check = &s["test"]["steps"][1]["checks"][0];
    assert_eq!(check["passed"], false);
    assert_eq!(check["severity"], "fail");
    let value = check["value"].as_f64().unwrap();
    assert!(value < 10.5, "{check}");
    // The JUnit file, as Python's junitparser (nobody's code here) reads it: the failing case
    // with its value, bounds and step.
    if python_module_available(
        "junitparser",
        "HILRIG_REQUIRE_JUNITPARSER",
        "plan-fail junit",
    ) {
        let cases = junit_cases(&sb.dir.join("junit.xml"));
        let failed: Vec<&String> = cases.iter().filter(|c| c.starts_with("FAIL")).collect();
        assert_eq!(failed.len(), 1, "{cases:#?}");
        let f = failed[0];
        assert!(
            f.contains("hold 36 step 2 hold")
                && f.contains(&format!("speed = {value} against [10.5, 11]"))
                && f.contains("step 2 'hold'"),
            "{f}"
        );
    }
    sb.assert_no_ipc_leftovers();
}

#[test]
fn a_passing_plan_writes_junit_without_failures() {
    let sb = Sandbox::new("plan-junit-pass");
    let (code, _) = test_run_with(&sb, &plan(9.9, 10.1), "out", &["--junit", "junit.xml"]);
    assert_eq!(code, Some(0));
    if python_module_available(
        "junitparser",
        "HILRIG_REQUIRE_JUNITPARSER",
        "plan-pass junit",
    ) {
        let cases = junit_cases(&sb.dir.join("junit.xml"));
        assert_eq!(
            cases,
            ["PASS hold 36 | hold 36 step 2 hold | speed"],
            "{cases:#?}"
        );
    }
    sb.assert_no_ipc_leftovers();
}

/// Every test case of a JUnit file as junitparser reads it: `PASS suite | class | name` or
/// `FAIL suite | class | name | message`.
fn junit_cases(path: &std::path::Path) -> Vec<String> {
    let script = r#"
import sys
from junitparser import JUnitXml, Failure, Error
xml = JUnitXml.fromfile(sys.argv[1])
for suite in xml:
    for case in suite:
        bad = [r for r in case.result if isinstance(r, (Failure, Error))]
        if bad:
            print("FAIL", suite.name, "|", case.classname, "|", case.name, "|", bad[0].message)
        else:
            print("PASS", suite.name, "|", case.classname, "|", case.name)
"#;
    let out = std::process::Command::new("python3")
        .args(["-c", script])
        .arg(path)
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn a_bad_plan_exits_2_naming_file_line_and_key_and_starts_nothing() {
    let sb = Sandbox::new("plan-bad");
    let bad = plan(9.9, 10.1).replace("channel = \"plant.speed_mps\"", "channel = \"plant.sped\"");
    let path = sb.write("plan.toml", &bad);
    let out = sb.run(
        &["test", path.to_str().unwrap(), "--out", "out"],
        Duration::from_secs(30),
    );
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("plan.toml:")
            && err.contains("step[1].measure[0].channel")
            && err.contains("plant.sped"),
        "{err}"
    );
    // The second [[step]] header is on line 12 of the plan.
    assert!(err.contains("plan.toml:12:"), "{err}");
    // The check on the refused measure is not refused a second time.
    assert!(!err.contains("step[1].check[0]"), "{err}");
    assert!(!sb.dir.join("out").exists(), "nothing started");
}

/// [`plan`] with a `set` step between the ramp and the hold: a wet road, more road load and a
/// head wind from then on.
fn plan_with_set() -> String {
    plan(9.0, 11.0).replace(
        "[[step]]\nname = \"hold\"",
        "[[step]]\nname = \"wet, loaded, windy\"\nkind = \"set\"\n\
         set = { friction_scale = 0.7, road_load_scale = 1.5, wind_mps = -4.0 }\n\n\
         [[step]]\nname = \"hold\"",
    )
}

#[test]
fn a_lockstep_plan_run_with_set_steps_repeats_bit_for_bit_and_replays() {
    let sb = Sandbox::new("plan-twice");
    let text = plan_with_set();
    assert!(text.contains("kind = \"set\""));
    let (a, first) = test_run(&sb, &text, "one");
    let (b, second) = test_run(&sb, &text, "two");
    assert_eq!((a, b), (Some(0), Some(0)));
    assert_eq!(first["test"], second["test"]);
    let x = mcap_messages(&sb.dir.join("one/run.mcap"));
    let y = mcap_messages(&sb.dir.join("two/run.mcap"));
    let (x, y) = (by_topic(&x), by_topic(&y));
    for topic in ["/plant/state", "/axle/rear/command", "/axle/rear/feedback"] {
        let (p, q) = (&x[topic], &y[topic]);
        assert!(p.len() >= 6000, "{topic}: {}", p.len());
        assert_eq!(p.len(), q.len(), "{topic}");
        for (i, (m, n)) in p.iter().zip(q).enumerate() {
            assert_eq!(m, n, "{topic}: message {i} differs");
        }
    }
    // The set step changed the conditions at its tick, recorded on /rig/events.
    let sets: Vec<_> = x["/rig/events"]
        .iter()
        .map(|e| serde_json::from_slice::<serde_json::Value>(e).unwrap())
        .filter(|e| e["kind"] == 9)
        .map(|e| {
            let key = e["channel"].as_str().unwrap().to_string();
            (key, e["value"].as_f64().unwrap())
        })
        .collect();
    assert_eq!(
        sets,
        [
            ("friction_scale".to_string(), 0.7),
            ("road_load_scale".to_string(), 1.5),
            ("wind_mps".to_string(), -4.0)
        ]
    );
    // The report shades the plan's three steps on every time plot and lists them.
    let run = sb.dir.join("one/run.mcap");
    let report = sb.run(
        &["report", run.to_str().unwrap(), "--out", "report"],
        Duration::from_secs(60),
    );
    assert_eq!(report.status.code(), Some(0), "{}", describe(&report));
    let html = std::fs::read_to_string(sb.dir.join("report/report.html")).unwrap();
    assert!(html.contains("<h2 id=\"plan\">Test plan</h2><p>hold 36 — 3 steps ended"));
    assert!(html.contains("step 2/3 &#39;wet, loaded, windy&#39; completed"));
    // The checks with their values and bounds, from the summary beside the recording.
    assert!(html.contains("<h3 id=\"checks\">Checks — verdict <b>passed</b></h3>"));
    assert!(
        html.contains("<td>speed</td>"),
        "the hold's check is listed"
    );
    let plots = html.matches("<svg ").count();
    let labels = html.matches("class=\"band-label\"").count();
    assert!(
        plots >= 3 && labels >= 3 * plots - 3,
        "{plots} plots, {labels} band labels"
    );
    // The recording carries the plan: replay runs the same steps and finds every value equal.
    let same = sb.run(&["replay", run.to_str().unwrap()], Duration::from_secs(120));
    assert_eq!(same.status.code(), Some(0), "{}", describe(&same));
    sb.assert_no_ipc_leftovers();
}

/// The built-in road-load derivation on the built-in car: coastdowns both ways, the fit
/// against the configured road load (f_r·m·g with the stands' drag, 0, ½ρ·CdA).
#[test]
fn road_load_derivation_recovers_the_cars_configured_road_load() {
    let sb = Sandbox::new("plan-road-load");
    let run = sb.run(
        &[
            "test",
            "builtin:road-load-derivation",
            "--rig",
            "builtin:awd-car",
            "--out",
            "out",
            "--no-log",
        ],
        Duration::from_secs(300),
    );
    assert_eq!(run.status.code(), Some(0), "{}", describe(&run));
    let s = read_json(&sb.dir.join("out/summary.json"));
    let step = &s["test"]["steps"][0];
    assert_eq!(step["outcome"], "completed", "{step:#}");
    let r = &step["results"];
    let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    // The configured road load in closed form: A = f_r·m·g + drag, C = ½·ρ·CdA.
    let drag_n = f("target_driveline_drag_n");
    let a_n = 0.009 * 1850.0 * 9.80665 + drag_n;
    assert!((f("target_a_n") - a_n).abs() < 1e-9);
    assert!((f("target_c_n_per_mps2") - 0.5 * 1.2 * 0.62).abs() < 1e-12);
    // Two stands, 1.5 N·m bearings, half on the unit's side, G = 9, η = 0.97, r = 0.33 m.
    assert!(
        (drag_n - 2.0 * 0.75 * 9.0 / (0.97 * 0.33)).abs() < 1e-9,
        "{drag_n}"
    );
    assert!((f("a_n") - a_n).abs() / a_n < 0.01, "{r:#}");
    assert!(f("b_error_pct").abs() < 3.0, "{r:#}");
    assert!((f("c_n_per_mps2") / 0.372 - 1.0).abs() < 0.01, "{r:#}");
    assert!(f("residual_n") < 5.0, "{r:#}");
    assert!((f("a_lbf") - f("a_n") / 4.448_221_615_260_5).abs() < 1e-9);
    assert!(f("samples") > 1e5);
    sb.assert_no_ipc_leftovers();
}

/// A drive of the built-in cycle under the WLTP trace rule: the built-in car keeps to it; a
/// car whose units have a tenth of the power cannot, and the failure names the times.
#[test]
fn a_wltp_drive_passes_on_the_car_and_fails_with_the_times_on_a_weak_one() {
    let sb = Sandbox::new("plan-drive");
    let drive = |rig: &str| {
        format!(
            "[plan]\nname = \"wltp drive\"\nrig = \"{rig}\"\n\n[[step]]\nname = \"cycle\"\n\
             kind = \"drive\"\ncycle = \"builtin:accel-brake\"\ncompliance = \"wltp\"\n"
        )
    };
    let (code, s) = test_run_with(&sb, &drive("builtin:awd-car"), "strong", &["--no-log"]);
    assert_eq!(code, Some(0), "{s:#}");
    let step = &s["test"]["steps"][0];
    assert_eq!(step["results"]["excursions"], 0.0, "{step:#}");
    assert_eq!(step["checks"][0]["passed"], true);

    let weak = include_str!("../../config/rigs/awd-car.toml")
        .replace("max_power_kw = 120.0", "max_power_kw = 8.0")
        .replace("max_power_kw = 150.0", "max_power_kw = 8.0");
    sb.write("weak.toml", &weak);
    let (code, s) = test_run_with(&sb, &drive("weak.toml"), "weak", &["--no-log"]);
    assert_eq!(code, Some(5), "{s:#}");
    let step = &s["test"]["steps"][0];
    assert_eq!(step["checks"][0]["passed"], false, "{step:#}");
    assert!(step["results"]["violations"].as_f64().unwrap() >= 1.0);
    let first = &step["excursions"][0];
    let (start, end) = (
        first["start_s"].as_f64().unwrap(),
        first["end_s"].as_f64().unwrap(),
    );
    assert!(start > 0.0 && end > start, "{first:#}");
    assert_eq!(first["above"], false, "a weak car is slow: {first:#}");
    assert!(first["worst_kmh"].as_f64().unwrap() > 0.0);
    sb.assert_no_ipc_leftovers();
}

/// `hilrig set` from another process while a realtime rig runs: taken at the next tick,
/// recorded with its tick and who set it, and the run replays bit for bit; a value out of
/// range is refused (exit 1), an unknown key named (exit 2), a fixed one refused with why.
#[test]
fn hilrig_set_during_a_realtime_run_is_recorded_and_the_run_replays_bit_for_bit() {
    let sb = Sandbox::new("plan-set-live");
    sb.write(
        "rt.toml",
        &car_config("realtime", "builtin:hilrig-default", 5.0),
    );
    let run = sb.spawn_logged(&["run", "rt.toml", "--out", "out"], "run.log");
    wait_for_line(
        &sb.dir.join("out/plant.log"),
        "running at tick",
        Duration::from_secs(60),
    );
    std::thread::sleep(Duration::from_millis(1500));
    let set = sb.run(
        &[
            "set",
            "--rig",
            "awd-car",
            "friction_scale=0.6",
            "wind_mps=-7",
        ],
        Duration::from_secs(10),
    );
    assert_eq!(set.status.code(), Some(0), "{}", describe(&set));
    let high = sb.run(
        &["set", "--rig", "awd-car", "friction_scale=3"],
        Duration::from_secs(10),
    );
    assert_eq!(high.status.code(), Some(1), "{}", describe(&high));
    assert!(String::from_utf8_lossy(&high.stderr).contains("outside 0..=1"));
    let fixed = sb.run(
        &["set", "--rig", "awd-car", "mass_kg=3000"],
        Duration::from_secs(10),
    );
    assert_eq!(fixed.status.code(), Some(2), "{}", describe(&fixed));
    assert!(String::from_utf8_lossy(&fixed.stderr).contains("cannot change while the rig runs"));
    let out = wait_output(run, Duration::from_secs(60), "hilrig run");
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let summary = read_json(&sb.dir.join("out/summary.json"));
    assert_eq!(summary["timing"]["hot_path_allocations"], 0, "{summary:#}");

    let mcap = sb.dir.join("out/run.mcap");
    let events = by_topic(&mcap_messages(&mcap));
    let sets: Vec<serde_json::Value> = events["/rig/events"]
        .iter()
        .map(|e| serde_json::from_slice::<serde_json::Value>(e).unwrap())
        .filter(|e| e["kind"] == 9)
        .collect();
    assert_eq!(sets.len(), 2, "{sets:?}");
    assert_eq!(sets[0]["channel"], "friction_scale");
    assert_eq!(
        (sets[0]["value"].as_f64(), sets[0]["threshold"].as_f64()),
        (Some(0.6), Some(1.0))
    );
    assert_eq!(sets[1]["channel"], "wind_mps");
    assert!(sets[0]["tick"].as_u64().unwrap() > 500, "{sets:?}");
    assert!(
        sets[0]["reason"]
            .as_str()
            .unwrap()
            .contains("hilrig set (pid")
    );
    let replay = sb.run(
        &["replay", mcap.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(replay.status.code(), Some(0), "{}", describe(&replay));
    sb.assert_no_ipc_leftovers();
}

/// The built-in dyno response on the car's stands: every step settles within 100 ms; with the
/// rear stand's speed loop at 5 rad/s instead of 50 the plan fails (exit 5), each step's
/// check names it, the rear stand never settles in its hold and the front still does.
#[test]
fn dyno_response_passes_on_the_cars_stands_and_fails_on_a_slow_one() {
    let sb = Sandbox::new("plan-dyno");
    let dyno = |rig: &str, out: &str| {
        let args = [
            "test",
            "builtin:dyno-response",
            "--rig",
            rig,
            "--out",
            out,
            "--no-log",
        ];
        let run = sb.run(&args, Duration::from_secs(120));
        let said = String::from_utf8_lossy(&run.stderr).to_string();
        let summary = read_json(&sb.dir.join(out).join("summary.json"));
        (run.status.code(), summary, said)
    };
    let (code, s, said) = dyno("builtin:awd-car", "good");
    assert_eq!(code, Some(0), "{s:#}");
    // Each step's end is on the terminal as it comes, with its checks.
    for (i, name) in ["1000 to 1500 rpm", "1500 to 1000 rpm", "4000 to 4500 rpm"]
        .iter()
        .enumerate()
    {
        let line = format!("step {}/4 '{name}' completed: 1/1 checks passed", i + 1);
        assert!(said.contains(&line), "{line} not in:\n{said}");
    }
    for step in s["test"]["steps"].as_array().unwrap() {
        let settled = step["results"]["settling_time_s"].as_f64().unwrap();
        assert!(settled > 0.0 && settled <= 0.1, "{step:#}");
    }
    let slow = include_str!("../../config/rigs/awd-car.toml").replace(
        "inertia_kgm2 = 0.06",
        "inertia_kgm2 = 0.06\n\n[unit.dyno]\nspeed_bandwidth_radps = 5.0",
    );
    sb.write("slow.toml", &slow);
    let (code, s, _) = dyno("slow.toml", "slow");
    assert_eq!(code, Some(5), "{s:#}");
    let steps = s["test"]["steps"].as_array().unwrap();
    assert_eq!(steps[0]["name"], "1000 to 1500 rpm");
    for step in steps {
        assert_eq!(step["checks"][0]["passed"], false, "{step:#}");
        assert!(
            step["results"]["rear.settling_time_s"].is_null(),
            "{step:#}"
        );
        assert!(step["results"]["front.settling_time_s"].as_f64().unwrap() <= 0.1);
    }
    sb.assert_no_ipc_leftovers();
}

/// A configured efficiency map on the car's front unit.
const FRONT_MAP: &str = "efficiency_map = { speeds_rpm = [1000.0, 4000.0, 8000.0], torques_nm = \
                         [50.0, 150.0, 250.0], efficiency = [[0.80, 0.86, 0.84], [0.88, 0.95, \
                         0.93], [0.85, 0.92, 0.90]] }";

/// The car's config with `line` in its front unit's table.
fn car_with_front(line: &str) -> String {
    include_str!("../../config/rigs/awd-car.toml").replacen(
        "inertia_kgm2 = 0.05      # rotor, ahead of the shaft sensor",
        &format!("inertia_kgm2 = 0.05\n{line}"),
        1,
    )
}

/// The built-in efficiency map on the car with a configured map on its front unit: each
/// point run measures the configured efficiency back (bilinear at the grid points: exactly the
/// table), the constant-efficiency rear unit 0.92 everywhere, and the written map, put into a
/// rig, loads as the very numbers measured.
#[test]
fn efficiency_map_measures_the_configured_map_back_and_writes_one_that_loads_unchanged() {
    let sb = Sandbox::new("plan-map");
    sb.write("mapped.toml", &car_with_front(FRONT_MAP));
    let args = [
        "test",
        "builtin:efficiency-map",
        "--rig",
        "mapped.toml",
        "--out",
        "out",
        "--no-log",
    ];
    let run = sb.run(&args, Duration::from_secs(120));
    assert_eq!(run.status.code(), Some(0), "{}", describe(&run));
    let s = read_json(&sb.dir.join("out/summary.json"));
    let r = &s["test"]["steps"][0]["results"];
    let table = [[0.80, 0.86, 0.84], [0.88, 0.95, 0.93], [0.85, 0.92, 0.90]];
    let mut measured = 0;
    for (i, rpm) in [1000, 4000, 8000].iter().enumerate() {
        for (j, nm) in [50, 150, 250].iter().enumerate() {
            let v = &r[format!("front.eta_{rpm}rpm_{nm}nm")];
            // 8000 rpm is beyond 120 kW at 150 N·m: not run.
            if *rpm == 8000 && *nm > 50 {
                assert!(v.is_null(), "{rpm} {nm}: {v}");
                continue;
            }
            let eta = v.as_f64().unwrap();
            assert!(
                (eta / table[i][j] - 1.0).abs() < 0.01,
                "{rpm} rpm {nm} N·m: {eta}"
            );
            measured += 1;
        }
    }
    assert_eq!(measured, 7);
    assert_eq!(r["front.points"], 7.0);
    let rear: Vec<f64> = r
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| k.starts_with("rear.eta_"))
        .filter_map(|(_, v)| v.as_f64())
        .collect();
    assert!(
        rear.len() >= 8 && rear.iter().all(|e| (e - 0.92).abs() < 1e-6),
        "{rear:?}"
    );

    // The written map: the front unit's line put into a rig loads as what was measured.
    let file = std::fs::read_to_string(sb.dir.join("out/efficiency-map.toml")).unwrap();
    let written: toml::Value = toml::from_str(&file).expect("the map file is TOML");
    let front = &written["unit"][0];
    assert_eq!(front["id"].as_str(), Some("front"));
    let line = file
        .lines()
        .find(|l| l.starts_with("efficiency_map"))
        .unwrap();
    sb.write("remapped.toml", &car_with_front(line));
    let rig = hilrig_config::load(sb.dir.join("remapped.toml").to_str().unwrap()).unwrap();
    let map = rig.units[0]
        .power_unit()
        .efficiency_map
        .clone()
        .expect("a map");
    let rows = front["efficiency_map"]["efficiency"].as_array().unwrap();
    for (i, w) in map.speeds_radps().iter().enumerate() {
        for (j, t) in map.torques_nm().iter().enumerate() {
            let written = rows[i][j].as_float().unwrap();
            assert_eq!(map.at(*t, *w).to_bits(), written.to_bits(), "cell {i},{j}");
            if let Some(m) = r[format!("front.eta_{}rpm_{}nm", [1000, 4000, 8000][i], t)].as_f64() {
                assert_eq!(
                    m.to_bits(),
                    written.to_bits(),
                    "measured = written, cell {i},{j}"
                );
            }
        }
    }
    sb.assert_no_ipc_leftovers();
}

/// A plan whose rig faults during it has no verdict of its own: `error`, the run's exit code
/// (1, the fault), not 5; its JUnit file, as junitparser reads it, carries an error case.
#[test]
fn a_rig_fault_during_a_plan_is_an_error_verdict_with_the_runs_exit_code() {
    let sb = Sandbox::new("plan-error");
    let limited = car_config("lockstep", "builtin:hilrig-default", 30.0)
        + "\n[[limit]]\nchannel = \"plant.speed_mps\"\nshutdown_high = 6.0\ndelay_s = 0.05\n\
           reaction = \"controlled_stop\"\n";
    sb.write("limited.toml", &limited);
    let text = plan(9.9, 10.1).replace("rig = \"builtin:awd-car\"", "rig = \"limited.toml\"");
    let (code, s) = test_run_with(&sb, &text, "out", &["--junit", "junit.xml"]);
    assert_eq!(code, Some(1), "{s:#}");
    assert_eq!(s["test"]["verdict"], "error", "{s:#}");
    let steps = s["test"]["steps"].as_array().unwrap();
    assert_ne!(steps[1]["outcome"], "completed", "{s:#}");
    if python_module_available(
        "junitparser",
        "HILRIG_REQUIRE_JUNITPARSER",
        "plan-error junit",
    ) {
        let cases = junit_cases(&sb.dir.join("junit.xml"));
        assert!(cases.iter().any(|c| c.starts_with("FAIL")), "{cases:#?}");
    }
    sb.assert_no_ipc_leftovers();
}

/// A plan in realtime: the same steps at the wall clock's pace, a verdict, and no allocation
/// on the hard-timed path.
#[test]
fn a_plan_runs_in_realtime_with_its_verdict() {
    let sb = Sandbox::new("plan-realtime");
    sb.write(
        "rt.toml",
        &car_config("realtime", "builtin:hilrig-default", 60.0),
    );
    let text = plan(9.5, 10.5).replace("rig = \"builtin:awd-car\"", "rig = \"rt.toml\"");
    let path = sb.write("plan.toml", &text);
    let args = [
        "test",
        path.to_str().unwrap(),
        "--mode",
        "realtime",
        "--out",
        "out",
        "--no-log",
    ];
    let run = sb.run(&args, Duration::from_secs(60));
    assert_eq!(run.status.code(), Some(0), "{}", describe(&run));
    let s = read_json(&sb.dir.join("out/summary.json"));
    assert_eq!(s["test"]["verdict"], "passed", "{s:#}");
    assert_eq!(s["timing"]["hot_path_allocations"], 0, "{s:#}");
    // 6 s of steps, paced by the wall clock.
    let simulated = s["sim_time_s"].as_f64().unwrap_or(f64::NAN);
    assert!((5.9..6.1).contains(&simulated), "{s:#}");
    assert!(s["wall_time_s"].as_f64().unwrap() >= 5.9, "{s:#}");
    sb.assert_no_ipc_leftovers();
}

/// `on_fault`: a `controlled_stop` limit trips during a step that has one; the step is marked
/// faulted, the rig brought to a standstill with no torque asked, the limit re-armed and the
/// plan goes on at its `goto`: the rig completes, the verdict fails (exit 5), the run replays
/// bit for bit. With its retries spent the next trip gets the plant's own reaction.
#[test]
fn a_limit_with_on_fault_stops_the_rig_and_the_plan_goes_on_at_its_step() {
    let sb = Sandbox::new("plan-on-fault");
    let limited = car_config("lockstep", "builtin:hilrig-default", 60.0).replace(
        "[run]\n",
        "[[limit]]\nchannel = \"plant.speed_mps\"\nshutdown_high = 10.0\ndelay_s = 0.05\n\
         reaction = \"controlled_stop\"\n\n[run]\n",
    );
    sb.write("lim.toml", &limited);
    let plan = |goto: &str| {
        format!(
            "[plan]\nname = \"recover\"\nrig = \"lim.toml\"\n\n[[step]]\nname = \"too fast\"\n\
             kind = \"ramp\"\nspeed_kmh = [0.0, 60.0]\nduration_s = 10.0\n\
             on_fault = {{ goto = \"{goto}\", retries = 1 }}\n\n[[step]]\nname = \"gently\"\n\
             kind = \"ramp\"\nspeed_kmh = [0.0, 20.0]\nduration_s = 5.0\n"
        )
    };
    let (code, s) = test_run(&sb, &plan("gently"), "recovered");
    assert_eq!(code, Some(5), "{s:#}");
    assert_eq!(s["outcome"], "completed", "{s:#}");
    assert!(s["first_fault"].is_null(), "{s:#}");
    assert_eq!(s["limits"][0]["tripped"], true);
    let steps = s["test"]["steps"].as_array().unwrap();
    assert_eq!(
        (steps[0]["outcome"].as_str(), steps[1]["outcome"].as_str()),
        (Some("faulted"), Some("completed"))
    );
    assert_eq!(s["test"]["verdict"], "failed");
    // The recovery stopped the car before the next step began.
    let run = sb.dir.join("recovered/run.mcap");
    let states = topic_json(&mcap_messages(&run), "/plant/state");
    let start_s = steps[1]["start_s"].as_f64().unwrap();
    let at_start = states
        .iter()
        .find(|st| st["time_s"].as_f64().unwrap() >= start_s)
        .unwrap();
    assert!(at_start["speed_mps"].as_f64().unwrap() < 0.2, "{at_start}");
    let replay = sb.run(&["replay", run.to_str().unwrap()], Duration::from_secs(120));
    assert_eq!(replay.status.code(), Some(0), "{}", describe(&replay));

    // Back to itself with one retry: the second trip is the plant's controlled stop.
    let (code, s) = test_run(&sb, &plan("too fast"), "spent");
    assert_eq!(code, Some(1), "{s:#}");
    assert_eq!(s["test"]["verdict"], "error", "{s:#}");
    sb.assert_no_ipc_leftovers();
}

/// A hold of one unit's torque: the rear stand's unit gives what was asked (below base speed the
/// pedal is the torque over the peak), the front one nothing, and the run replays bit for bit.
#[test]
fn a_hold_of_one_units_torque_gets_it_from_that_unit_alone() {
    let sb = Sandbox::new("plan-unit-torque");
    let text = "[plan]\nname = \"rear alone\"\nrig = \"builtin:awd-car\"\n\n[[step]]\n\
                kind = \"hold\"\nunit_torque = { unit = \"rear\", torque_nm = 100.0 }\n\
                duration_s = 3.0\n  [[step.measure]]\n  name = \"rear\"\n\
                channel = \"unit.rear.pu_torque_nm\"\n  stat = \"mean\"\n  from_s = 0.5\n\
                [[step.measure]]\n  name = \"front\"\n  channel = \"unit.front.pu_torque_nm\"\n\
                stat = \"max\"\n  from_s = 0.5\n";
    let (code, s) = test_run(&sb, text, "out");
    assert_eq!(code, Some(0), "{s:#}");
    let r = &s["test"]["steps"][0]["results"];
    assert!((r["rear"].as_f64().unwrap() - 100.0).abs() < 0.1, "{r}");
    assert_eq!(r["front"].as_f64().unwrap(), 0.0, "{r}");
    let run = sb.dir.join("out/run.mcap");
    let replay = sb.run(&["replay", run.to_str().unwrap()], Duration::from_secs(60));
    assert_eq!(replay.status.code(), Some(0), "{}", describe(&replay));
    sb.assert_no_ipc_leftovers();
}
