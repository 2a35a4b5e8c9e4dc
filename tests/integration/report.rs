//! The data products of a real run: `hilrig export` writes one CSV per topic that matches the
//! recording message for message, and `hilrig report` writes a page whose plots a real browser
//! (headless Chromium) draws. Bad inputs are refused with exit 2 and the file's name; a
//! truncated recording (a killed logger) is still exported.

use crate::harness::*;
use hilrig_ipc_schema::recording::topic;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

const CHROMIUM: &str = "/usr/bin/chromium";

/// Splits CSV text into rows of cells (RFC 4180: quoted cells, doubled quotes, newlines inside
/// quotes).
fn parse_csv(text: &str) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    let mut row = Vec::new();
    let mut cell = String::new();
    let mut quoted = false;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                cell.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (true, c) => cell.push(c),
            (false, '"') if cell.is_empty() => quoted = true,
            (false, ',') => row.push(std::mem::take(&mut cell)),
            (false, '\n') => {
                row.push(std::mem::take(&mut cell));
                rows.push(std::mem::take(&mut row));
            }
            (false, c) => cell.push(c),
        }
    }
    assert!(!quoted, "CSV ends inside a quoted cell");
    if !cell.is_empty() || !row.is_empty() {
        row.push(cell);
        rows.push(row);
    }
    rows
}

fn csv_name(topic: &str) -> String {
    format!("{}.csv", topic.trim_start_matches('/').replace('/', "_"))
}

fn relative_close(a: f64, b: f64, tolerance: f64) -> bool {
    (a - b).abs() <= tolerance * a.abs().max(b.abs()).max(1e-9)
}

#[test]
fn export_and_report_of_a_real_run() {
    let sb = Sandbox::new("report");
    let summary = sb.run_ok(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 3.0),
        Duration::from_secs(120),
    );
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    let mcap = PathBuf::from(summary["mcap"].as_str().unwrap());
    let topics = by_topic(&mcap_messages(&mcap));

    // --- export: one CSV per topic, a row per message, headers with units, numbers parse
    let started = std::time::Instant::now();
    let out = sb.run(
        &["export", mcap.to_str().unwrap(), "--csv", "csv"],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", describe(&out));
    eprintln!(
        "export of {} messages: {:.2} s",
        topics.values().map(Vec::len).sum::<usize>(),
        started.elapsed().as_secs_f64()
    );
    let csv_dir = sb.dir.join("csv");
    let mut all_topics: Vec<&str> = topics.keys().map(String::as_str).collect();
    all_topics.push(topic::PLANT_TIMING); // in lockstep: a channel without messages
    for topic in all_topics {
        let path = csv_dir.join(csv_name(topic));
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e}\n{}", path.display(), describe(&out)));
        let rows = parse_csv(&text);
        let header = &rows[0];
        let expected = topics.get(topic).map_or(0, Vec::len);
        assert_eq!(rows.len() - 1, expected, "{topic}: rows vs messages");
        assert_eq!(header[0], "time [s]", "{topic}");
        for row in &rows[1..] {
            assert_eq!(row.len(), header.len(), "{topic}: {row:?}");
            for (cell, name) in row.iter().zip(header) {
                if name == "reason" || cell.is_empty() {
                    continue;
                }
                assert!(
                    cell.parse::<f64>().is_ok_and(f64::is_finite),
                    "{topic}: {name} = {cell:?}"
                );
            }
        }
        let has = |h: &str| header.iter().any(|c| c == h);
        match topic {
            topic::PLANT_STATE => {
                for h in [
                    "tick",
                    "speed [m/s]",
                    "target_speed [m/s]",
                    "accel [m/s²]",
                    "pedal",
                ] {
                    assert!(has(h), "{topic} lacks {h}: {header:?}");
                }
                // The first data column is the log time; every speed is the message's own,
                // to the bit.
                let speed_col = header.iter().position(|c| c == "speed [m/s]").unwrap();
                for (row, message) in rows[1..].iter().zip(&topics[topic]) {
                    let text = String::from_utf8_lossy(message);
                    let raw = text
                        .split("\"speed_mps\":")
                        .nth(1)
                        .and_then(|r| r.split([',', '}']).next())
                        .unwrap();
                    let cell: f64 = row[speed_col].parse().unwrap();
                    assert_eq!(cell, raw.parse::<f64>().unwrap(), "{text}");
                }
                let end_s: f64 = rows.last().unwrap()[0].parse().unwrap();
                assert!((end_s - 3.0).abs() < 1e-6, "last time {end_s}");
            }
            t if topic::is_feedback(t) => {
                for h in ["shaft_torque [N·m]", "shaft_speed [rad/s]", "consumed_tick"] {
                    assert!(has(h), "{topic} lacks {h}: {header:?}");
                }
            }
            t if topic::command_axle(t).is_some() => {
                for h in [
                    "shaft_speed_setpoint [rad/s]",
                    "slip",
                    "fz [N]",
                    "omega [rad/s]",
                ] {
                    assert!(has(h), "{topic} lacks {h}: {header:?}");
                }
            }
            topic::RIG_STATUS => assert!(has("reason") && has("state"), "{header:?}"),
            _ => {}
        }
    }

    // --- the metrics agree with the plant's own summary
    let rec = hilrig_report::recording::Recording::open(&mcap).unwrap();
    assert!(!rec.truncated());
    let m = hilrig_report::metrics::compute(&rec);
    let e = m.speed_error.as_ref().expect("a speed error");
    for (ours, key) in [
        (e.mean_abs_kmh, "mean_abs"),
        (e.rms_kmh, "rms"),
        (e.max_abs_kmh, "max_abs"),
    ] {
        let theirs = summary["speed_error_kmh"][key].as_f64().unwrap();
        assert!(
            relative_close(ours, theirs, 1e-9),
            "{key}: {ours} vs {theirs}"
        );
    }
    for unit in summary["units"].as_array().unwrap() {
        let axle = m
            .axles
            .iter()
            .find(|a| a.axle == unit["axle"].as_str().unwrap())
            .unwrap();
        for (ours, key) in [
            (axle.driving_kwh.unwrap(), "energy_kwh_positive"),
            (axle.braking_kwh.unwrap(), "energy_kwh_negative"),
        ] {
            let theirs = unit[key].as_f64().unwrap();
            assert!(
                relative_close(ours, theirs, 1e-9),
                "{key}: {ours} vs {theirs}"
            );
        }
    }
    assert_eq!(m.timing.missed_periods, Some(0));
    assert!(m.faults.is_empty());

    // --- report: a page with every plot, drawn by a real browser
    let out = sb.run(
        &["report", mcap.to_str().unwrap(), "--out", "report"],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", describe(&out));
    let page_path = sb.dir.join("report/report.html");
    let page = std::fs::read_to_string(&page_path).unwrap();
    eprintln!("report.html: {:.0} KB", page.len() as f64 / 1024.0);
    let expected_plots = hilrig_report::html::plot_ids(&rec);
    for id in [
        "speed",
        "shaft-speed-front",
        "shaft-speed-rear",
        "shaft-torque",
        "wheel-slip",
        "normal-load",
        "pedals",
        "loop-timing",
    ] {
        assert!(
            expected_plots.iter().any(|p| p == id),
            "{id}: {expected_plots:?}"
        );
    }
    check_in_browser(&sb, &page_path, &expected_plots);

    // --- bad inputs: exit 2, the file named, no panic
    let text_file = sb.write("notes.txt", "not a recording\n");
    for (args, needle) in [
        (
            vec!["report".to_string(), "missing.mcap".into()],
            "missing.mcap",
        ),
        (
            vec![
                "export".to_string(),
                text_file.display().to_string(),
                "--csv".into(),
                "x".into(),
            ],
            "not an MCAP file",
        ),
    ] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = sb.run(&args, Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(needle), "{}", describe(&out));
        assert!(!stderr.contains("panicked"), "{}", describe(&out));
    }

    // --- a recording cut as a killed logger leaves it: still exported, said to be truncated
    let bytes = std::fs::read(&mcap).unwrap();
    let cut = sb.dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = sb.run(
        &["export", cut.to_str().unwrap(), "--csv", "cut-csv"],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", describe(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("truncated"),
        "{}",
        describe(&out)
    );
    let cut_rows =
        parse_csv(&std::fs::read_to_string(sb.dir.join("cut-csv/plant_state.csv")).unwrap()).len()
            - 1;
    let all_rows = topics[topic::PLANT_STATE].len();
    assert!(
        cut_rows > 0 && cut_rows < all_rows,
        "{cut_rows} of {all_rows}"
    );
    let out = sb.run(
        &["report", cut.to_str().unwrap(), "--out", "cut-report"],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", describe(&out));
    let cut_page = std::fs::read_to_string(sb.dir.join("cut-report/report.html")).unwrap();
    assert!(cut_page.contains("Truncated recording"));

    sb.assert_no_ipc_leftovers();
}

/// Opens the page in headless Chromium and checks, in the DOM it dumps after running the
/// page's own check script, that every expected plot has drawn data paths of non-zero extent.
/// Skips (with a message) when Chromium is not installed, unless HILRIG_REQUIRE_CHROMIUM=1.
fn check_in_browser(sb: &Sandbox, page: &Path, expected: &[String]) {
    if !Path::new(CHROMIUM).exists() {
        if std::env::var("HILRIG_REQUIRE_CHROMIUM").as_deref() == Ok("1") {
            panic!("{CHROMIUM} is missing and HILRIG_REQUIRE_CHROMIUM=1");
        }
        crate::skipped::skipped(format!(
            "browser check of report.html: {CHROMIUM} is not installed"
        ));
        return;
    }
    let profile = sb.dir.join("chromium-profile");
    let dom_path = sb.dir.join("report-dom.html");
    let log_path = sb.dir.join("chromium.log");
    std::fs::create_dir_all(&profile).unwrap();
    let child = std::process::Command::new(CHROMIUM)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1200,900",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(format!("file://{}", page.canonicalize().unwrap().display()))
        .env("HOME", &sb.dir)
        .stdin(Stdio::null())
        // Files, not pipes: the DOM is larger than a pipe's buffer, and nobody reads the pipe
        // until the browser has exited.
        .stdout(std::fs::File::create(&dom_path).unwrap())
        .stderr(std::fs::File::create(&log_path).unwrap())
        .spawn()
        .expect("start chromium");
    let out = wait_output(child, Duration::from_secs(120), "chromium --dump-dom");
    let log = std::fs::read_to_string(&log_path).unwrap_or_default();
    assert!(out.status.success(), "chromium: {}\n{log}", out.status);
    let dom = std::fs::read_to_string(&dom_path).unwrap();
    let start = dom
        .find("id=\"render-check\"")
        .unwrap_or_else(|| panic!("no render check in the DOM:\n{dom}\n{log}"));
    let open_end = start + dom[start..].find('>').unwrap() + 1;
    let close = open_end + dom[open_end..].find("</pre>").unwrap();
    let tag = &dom[start..open_end];
    assert!(tag.contains("data-state=\"rendered\""), "{tag}");
    let json = dom[open_end..close]
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    let check: serde_json::Value =
        serde_json::from_str(&json).unwrap_or_else(|e| panic!("render check {json}: {e}"));
    assert_eq!(check["ok"], true, "{check:#}");
    let plots = check["plots"].as_array().unwrap();
    for id in expected {
        let p = plots
            .iter()
            .find(|p| p["plot"] == id.as_str())
            .unwrap_or_else(|| panic!("plot {id} not rendered: {check:#}"));
        for key in ["series", "length", "width", "screen_width", "screen_height"] {
            assert!(
                p[key].as_f64().unwrap() > 0.0,
                "plot {id}: {key} = {}",
                p[key]
            );
        }
    }
    assert_eq!(
        dom.matches("data-rendered=\"yes\"").count(),
        expected.len(),
        "every plot's svg says it rendered"
    );
    eprintln!(
        "chromium drew {} plots: {}",
        plots.len(),
        plots
            .iter()
            .map(|p| format!(
                "{} ({} px of path)",
                p["plot"].as_str().unwrap(),
                p["length"]
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

#[test]
fn the_report_of_a_rig_with_energy_equipment_draws_its_dc_circuit() {
    // The mining dump truck: a virtual unit on a diesel-electric transmission (plant only).
    let sb = Sandbox::new("report-energy");
    let summary = sb.run_ok(
        "mining.toml",
        &include_str!("../../config/rigs/mining-dump-truck.toml")
            .replace("[run]\n", "[run]\nduration_s = 20.0\n"),
        Duration::from_secs(120),
    );
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    let mcap = PathBuf::from(summary["mcap"].as_str().unwrap());
    let rec = hilrig_report::recording::Recording::open(&mcap).unwrap();
    let m = hilrig_report::metrics::compute(&rec);
    let e = m.energy.as_ref().expect("energy metrics");
    // The report's books are the summary's, from the last recorded sample.
    let delivered = summary["energy"]["delivered_kwh"].as_f64().unwrap();
    let report_delivered = e.delivered_kwh.unwrap();
    assert!(
        relative_close(report_delivered, delivered, 1e-9),
        "report {report_delivered} kWh, summary {delivered} kWh"
    );
    assert!(e.residual_percent_of_delivered.unwrap().abs() < 0.5);
    let voltage_min = e.voltage_min_v.unwrap();
    assert!((1200.0..=1800.0).contains(&voltage_min), "{voltage_min} V");

    let out = sb.run(
        &["report", mcap.to_str().unwrap(), "--out", "report"],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", describe(&out));
    let expected_plots = hilrig_report::html::plot_ids(&rec);
    for id in [
        "dc-link-voltage",
        "dc-power",
        "unit-electrical-power",
        "power-flow-scale",
    ] {
        assert!(
            expected_plots.iter().any(|p| p == id),
            "{id}: {expected_plots:?}"
        );
    }
    let page = std::fs::read_to_string(sb.dir.join("report/report.html")).unwrap();
    assert!(page.contains("Energy: DC circuit"));
    check_in_browser(&sb, &sb.dir.join("report/report.html"), &expected_plots);
    sb.assert_no_ipc_leftovers();
}
