//! The live view: `hilrig run --live` serves the rig over the Foxglove WebSocket protocol while
//! the logger records, and the recording loses nothing for it.
//!
//! A real rig in realtime mode; a WebSocket client (as the Foxglove app) reads the address the
//! logger printed, checks the server's advertisements, subscribes to `/plant/state` and decodes
//! the MessageData frames. Rates are behaviour checks with loose bounds, not timing tests.

use crate::harness::*;
use hilrig_ipc_schema::recording::{Recorded, json, topic};
use hilrig_ipc_schema::{AxleFeedback, PlantState};
use std::net::TcpStream;
use std::path::Path;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// The rate asked for, per topic, Hz.
const LIVE_RATE_HZ: f64 = 25.0;
/// How long the client listens to `/plant/state`.
const LISTEN: Duration = Duration::from_millis(2000);

/// Waits for the logger's `live view on ws://…` line in its log and returns the URL.
fn live_url(log: &Path, timeout: Duration) -> String {
    let start = Instant::now();
    loop {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        if let Some(at) = text.find("live view on ws://") {
            let rest = &text[at + "live view on ".len()..];
            return rest.split_whitespace().next().unwrap().to_string();
        }
        assert!(
            start.elapsed() < timeout,
            "no live view address in {} within {timeout:?}:\n{text}",
            log.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn connect(url: &str) -> WebSocket<TcpStream> {
    let host = url.trim_start_matches("ws://");
    let stream = TcpStream::connect(host).expect("connect to the live view");
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let mut request = url.into_client_request().unwrap();
    // The Foxglove SDK's name for the v1 protocol (the same messages as foxglove.websocket.v1).
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (socket, response) = tungstenite::client(request, stream).expect("WebSocket handshake");
    assert_eq!(
        response.headers()["sec-websocket-protocol"],
        "foxglove.sdk.v1"
    );
    socket
}

fn next_json(socket: &mut WebSocket<TcpStream>) -> serde_json::Value {
    loop {
        match socket.read().expect("read from the live view") {
            Message::Text(text) => return serde_json::from_str(text.as_str()).unwrap(),
            Message::Ping(_) | Message::Pong(_) => continue,
            other => panic!("expected a JSON message, got {other:?}"),
        }
    }
}

#[test]
fn live_view_serves_the_rig_without_costing_the_recording() {
    let sb = Sandbox::new("live-view");
    let config = sb.write(
        "car.toml",
        &car_config("realtime", "builtin:accel-brake", 4.0),
    );
    let rate = LIVE_RATE_HZ.to_string();
    let child = sb.spawn(&[
        "run",
        config.to_str().unwrap(),
        "--out",
        "out",
        "--live",
        "--live-addr",
        "127.0.0.1:0",
        "--live-rate-hz",
        &rate,
    ]);
    let url = live_url(&sb.dir.join("out/logger.log"), Duration::from_secs(30));
    assert!(url.starts_with("ws://127.0.0.1:"), "{url}");
    assert!(!url.ends_with(":0"), "the real port is printed: {url}");

    let mut socket = connect(&url);
    let info = next_json(&mut socket);
    assert_eq!(info["op"], "serverInfo", "{info}");
    assert_eq!(info["name"], "hilrig awd-car", "{info}");

    // Channels are advertised once the logger knows the rig (from the plant's description).
    let wanted = [
        topic::PLANT_STATE,
        topic::RIG_STATUS,
        &topic::axle_command("front"),
        &topic::axle_command("rear"),
        &topic::axle_feedback("front"),
        &topic::axle_feedback("rear"),
    ];
    let mut channels = std::collections::BTreeMap::new();
    while !wanted.iter().all(|t| channels.contains_key(*t)) {
        let msg = next_json(&mut socket);
        if msg["op"] != "advertise" {
            continue;
        }
        for c in msg["channels"].as_array().unwrap() {
            channels.insert(c["topic"].as_str().unwrap().to_string(), c.clone());
        }
    }
    let state = &channels[topic::PLANT_STATE];
    assert_eq!(state["encoding"], json::MESSAGE_ENCODING, "{state}");
    assert_eq!(state["schemaName"], PlantState::SCHEMA_NAME, "{state}");
    assert_eq!(state["schemaEncoding"], json::SCHEMA_ENCODING, "{state}");
    let schema: serde_json::Value =
        serde_json::from_str(state["schema"].as_str().unwrap()).unwrap();
    assert!(schema["properties"]["speed_mps"].is_object(), "{schema}");
    assert_eq!(
        channels[&topic::axle_feedback("front")]["schemaName"],
        AxleFeedback::SCHEMA_NAME
    );

    socket
        .send(Message::text(
            serde_json::json!({
                "op": "subscribe",
                "subscriptions": [{ "id": 7, "channelId": state["id"] }],
            })
            .to_string(),
        ))
        .unwrap();

    // MessageData: opcode 0x01, subscription id u32 LE, log time u64 LE, payload.
    let mut received: Vec<(Instant, u64, serde_json::Value, Vec<u8>)> = Vec::new();
    let mut first_at: Option<Instant> = None;
    while first_at.is_none_or(|t| t.elapsed() < LISTEN) {
        let frame = match socket.read() {
            Ok(Message::Binary(b)) => b,
            Ok(_) => continue,
            Err(e) => panic!("live view ended early: {e} ({} frames)", received.len()),
        };
        assert_eq!(frame[0], 0x01, "MessageData opcode");
        assert_eq!(u32::from_le_bytes(frame[1..5].try_into().unwrap()), 7);
        let log_time = u64::from_le_bytes(frame[5..13].try_into().unwrap());
        let payload = frame[13..].to_vec();
        let json: serde_json::Value = serde_json::from_slice(&payload).expect("JSON payload");
        // Skip the ticks before the plant runs (history from a late subscription is not served).
        if json["rig_state"] != 2 {
            continue;
        }
        first_at.get_or_insert_with(Instant::now);
        received.push((Instant::now(), log_time, json, payload));
    }
    let _ = socket.close(None);

    let n = received.len();
    assert!(n >= 10, "only {n} plant states in {LISTEN:?}");
    let ticks: Vec<u64> = received
        .iter()
        .map(|(_, _, j, _)| j["tick"].as_u64().unwrap())
        .collect();
    assert!(
        ticks.windows(2).all(|w| w[0] < w[1]),
        "ticks increase: {ticks:?}"
    );
    for (_, log_time, json, _) in &received {
        let time_s = json["time_s"].as_f64().unwrap();
        assert_eq!(
            *log_time,
            (time_s * 1e9).round() as u64,
            "simulated log time"
        );
        assert!(json["speed_mps"].is_number(), "{json}");
    }
    let span_s = received[n - 1]
        .0
        .duration_since(received[0].0)
        .as_secs_f64();
    let rate_hz = (n - 1) as f64 / span_s;
    // Ticks between forwarded samples: 1 kHz plant / 25 Hz = 40.
    let mean_step = (ticks[n - 1] - ticks[0]) as f64 / (n - 1) as f64;
    eprintln!(
        "live view: {n} plant states in {span_s:.2} s = {rate_hz:.1} Hz (asked {LIVE_RATE_HZ} Hz), mean tick step {mean_step:.1}"
    );
    assert!(
        (0.5 * LIVE_RATE_HZ..=1.5 * LIVE_RATE_HZ).contains(&rate_hz),
        "received {rate_hz:.1} Hz, asked {LIVE_RATE_HZ} Hz"
    );
    assert!(
        (20.0..=80.0).contains(&mean_step),
        "decimated to about every 40th tick: mean step {mean_step}"
    );

    let out = wait_output(child, Duration::from_secs(60), "hilrig run --live");
    assert!(out.status.success(), "{}", describe(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!("hilrig: live view on {url}")),
        "hilrig run repeats the address: {stderr}"
    );

    // The recording is complete: every tick, nothing lost, and what the live view sent is
    // byte for byte what the file holds.
    let summary = read_json(&sb.dir.join("out/summary.json"));
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    let ticks_run = summary["ticks"].as_u64().unwrap();
    let logger_log = std::fs::read_to_string(sb.dir.join("out/logger.log")).unwrap();
    assert!(
        logger_log.contains("; 0 samples lost"),
        "the logger lost samples:\n{logger_log}"
    );
    assert!(
        logger_log.contains("0 dropped by the live view only"),
        "{logger_log}"
    );
    let messages = mcap_messages(&sb.dir.join("out/run.mcap"));
    let topics = by_topic(&messages);
    let states = &topics[topic::PLANT_STATE];
    assert_eq!(states.len() as u64, ticks_run, "every tick recorded");
    let by_tick: std::collections::HashMap<u64, &Vec<u8>> = states
        .iter()
        .map(|m| {
            let json: serde_json::Value = serde_json::from_slice(m).unwrap();
            (json["tick"].as_u64().unwrap(), m)
        })
        .collect();
    for (_, _, json, payload) in &received {
        let tick = json["tick"].as_u64().unwrap();
        let recorded = by_tick.get(&tick).expect("the live tick is in the file");
        assert_eq!(*recorded, payload, "tick {tick}: live and recorded differ");
    }
    sb.assert_no_ipc_leftovers();
}
