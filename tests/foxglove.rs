//! The live Foxglove server, checked by a real client of its protocol: `tests/foxglove/client.mjs`
//! (`@foxglove/ws-protocol` over `ws`, under node) subscribes to every advertised channel and
//! validates each decoded message against its channel's schema and Foxglove's published ones.

mod support;

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use support::{Tree, FLOTILLA};

fn client_dir() -> PathBuf {
    support::deploy_dir().join("../tests/foxglove")
}

/// The client's packages, installed on first use (CI installs them in `.ci/run`).
fn client_installed() -> bool {
    let dir = client_dir();
    dir.join("node_modules/@foxglove/ws-protocol").is_dir()
        || Command::new("npm")
            .args(["ci", "--no-audit", "--no-fund"])
            .current_dir(&dir)
            .status()
            .is_ok_and(|s| s.success())
}

/// Runs the client against `url` until every topic has `messages` messages; its JSON report.
fn client(url: &str, messages: u32, timeout_s: u32, topics: &[&str]) -> Value {
    assert!(
        client_installed(),
        "cannot install the client's packages in {} (npm ci)",
        client_dir().display()
    );
    let out = Command::new("node")
        .arg(client_dir().join("client.mjs"))
        .arg(url)
        .arg(support::deploy_dir().join("../tests/record/foxglove"))
        .arg(messages.to_string())
        .arg(timeout_s.to_string())
        .args(topics)
        .stdin(Stdio::null())
        .output()
        .expect("node runs (the tests need nodejs and npm, see .ci/run)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "the client failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_str(stdout.lines().last().unwrap_or_default())
        .unwrap_or_else(|e| panic!("{e}: the client printed no report: {stdout}"));
    eprintln!("client: {}", summary(&report));
    report
}

/// The report without its samples, for assertion messages.
fn summary(report: &Value) -> Value {
    let mut brief = report.clone();
    if let Some(object) = brief.as_object_mut() {
        object.remove("samples");
    }
    brief
}

/// Every topic reached its count, every message matched its schemas, nothing went wrong.
fn assert_clean(report: &Value, topics: &[&str], messages: u64) {
    let brief = summary(report);
    assert_eq!(report["errors"], serde_json::json!([]), "{brief}");
    assert_eq!(report["invalid"], serde_json::json!({}), "{brief}");
    for topic in topics {
        let got = report["received"][topic].as_u64().unwrap_or(0);
        assert!(got >= messages, "{topic}: {got} messages: {brief}");
        assert_eq!(report["channels"][topic]["encoding"], "json", "{brief}");
        assert_eq!(
            report["channels"][topic]["schemaEncoding"], "jsonschema",
            "{brief}"
        );
    }
}

/// A client that upgrades to the protocol, subscribes to every channel id it may be given and
/// never reads again: the server must drop what it cannot send, not stall.
fn stalled_client(addr: &str) -> Option<TcpStream> {
    let mut stream = TcpStream::connect(addr).ok()?;
    let request = format!(
        "GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
         Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
    );
    stream.write_all(request.as_bytes()).ok()?;
    let subscriptions: Vec<Value> = (1..=64)
        .map(|id| serde_json::json!({"id": id, "channelId": id}))
        .collect();
    let text = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions}).to_string();
    stream.write_all(&masked_text_frame(text.as_bytes())).ok()?;
    Some(stream)
}

/// One client-to-server WebSocket text frame (clients must mask; the mask may be anything).
fn masked_text_frame(payload: &[u8]) -> Vec<u8> {
    let mask = [0x12, 0x34, 0x56, 0x78];
    let mut frame = vec![0x81];
    match payload.len() {
        n if n < 126 => frame.push(0x80 | n as u8),
        n if n <= 0xffff => {
            frame.push(0x80 | 126);
            frame.extend_from_slice(&(n as u16).to_be_bytes());
        }
        n => {
            frame.push(0x80 | 127);
            frame.extend_from_slice(&(n as u64).to_be_bytes());
        }
    }
    frame.extend_from_slice(&mask);
    frame.extend(payload.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
    frame
}

/// A child process of ours, stopped (SIGTERM, then SIGKILL after `grace`) when dropped.
struct Running {
    child: Child,
    grace: Duration,
}

impl Running {
    /// Stops the child with SIGTERM; its exit code, or `None` if it had to be killed.
    fn stop(&mut self) -> Option<i32> {
        support::terminate(&self.child);
        let start = Instant::now();
        loop {
            if let Ok(Some(status)) = self.child.try_wait() {
                return status.code();
            }
            if start.elapsed() > self.grace {
                let _ = self.child.kill();
                let _ = self.child.wait();
                return None;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            self.stop();
        }
    }
}

#[test]
fn a_foxglove_client_of_a_simulation_decodes_every_channel_against_its_schema_beside_a_stalled_one()
{
    let _fleet = support::one_fleet_at_a_time();
    let name = support::unique("foxsim");
    let out = std::env::temp_dir().join(&name);
    let addr = format!("127.0.0.1:{}", support::free_port());
    let mut sim = Running {
        child: Command::new(FLOTILLA)
            .args([
                "sim",
                "--scenario",
                "station",
                "--boats",
                "2",
                "--sim-seconds",
                "300",
                "--timeout",
                "150",
            ])
            .args(["--foxglove", &addr, "--out"])
            .arg(&out)
            .env("FLOTILLA_RUN_DIR", out.join("run"))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("flotilla sim starts"),
        grace: Duration::from_secs(30),
    };
    // The sim says where Foxglove connects before its actors are up.
    let stderr = sim.child.stderr.take().expect("piped stderr");
    let mut lines = BufReader::new(stderr).lines();
    let announced = lines
        .by_ref()
        .map_while(Result::ok)
        .any(|line| line.contains(&format!("Foxglove on ws://{addr}")));
    assert!(announced, "the sim did not say where Foxglove connects");
    // Keep reading stderr so the sim never blocks on a full pipe.
    std::thread::spawn(move || lines.for_each(drop));

    // A stalled client first: the server must keep serving the good one.
    let start = Instant::now();
    let stalled = loop {
        if let Some(stream) = stalled_client(&addr) {
            break Some(stream);
        }
        if start.elapsed() > Duration::from_secs(60) {
            break None;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    assert!(
        stalled.is_some(),
        "the Foxglove server never listened on {addr}"
    );

    let topics = [
        "flotilla/pool/truth",
        "flotilla/fleet/poses",
        "flotilla/camera/0/frame",
        "/foxglove/scene",
        "/tf",
        "/foxglove/log",
    ];
    let report = client(&format!("ws://{addr}"), 5, 90, &topics);
    drop(stalled);
    assert_clean(&report, &topics, 5);
    let brief = summary(&report);
    assert_eq!(
        report["foxglove_mismatches"],
        serde_json::json!([]),
        "{brief}"
    );
    let checked = report["foxglove_checked"].as_array().map_or(0, Vec::len);
    assert!(checked >= 3, "Foxglove schemas checked: {brief}");
    assert!(
        report["server"]["capabilities"]
            .as_array()
            .is_some_and(|c| c.contains(&Value::from("time"))),
        "{brief}"
    );
    assert_eq!(
        report["server"]["metadata"]["flotilla.version"],
        env!("CARGO_PKG_VERSION"),
        "{brief}"
    );
    // The scene draws the boats where the truth says they are.
    let entities = report["samples"]["/foxglove/scene"]["entities"]
        .as_array()
        .map_or(0, Vec::len);
    assert!(
        entities >= 2,
        "scene entities: {}",
        report["samples"]["/foxglove/scene"]
    );
    sim.stop();
    let _ = std::fs::remove_dir_all(&out);
}

/// `flotilla foxglove --host H` in the foreground, its announced URL.
fn serve(host: &str, listen: &str) -> (Running, String) {
    let mut child = Command::new(FLOTILLA)
        .args(["foxglove", "--host", host, "--listen", listen])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("flotilla foxglove starts");
    let stdout = child.stdout.take().expect("piped stdout");
    let line = BufReader::new(stdout)
        .lines()
        .map_while(Result::ok)
        .find(|l| l.starts_with("serving Foxglove on "))
        .unwrap_or_default();
    let url = line.trim_start_matches("serving Foxglove on ").to_owned();
    (
        Running {
            child,
            grace: Duration::from_secs(10),
        },
        url,
    )
}

#[test]
fn flotilla_foxglove_serves_a_hosts_logs_to_a_client_and_stops_cleanly_on_sigterm() {
    let tree = Tree::up("foxlog", support::CHATTY);
    // Port 0: the server takes a free port and says which.
    let (mut server, url) = serve(&tree.host, "127.0.0.1:0");
    assert!(url.starts_with("ws://127.0.0.1:"), "announced {url:?}");
    let topics = ["flotilla/telemetry/logs", "/foxglove/log"];
    let report = client(&url, 10, 60, &topics);
    assert_clean(&report, &topics, 10);
    let sample = &report["samples"]["flotilla/telemetry/logs"];
    assert!(sample["actor"].is_string(), "{sample}");
    assert_eq!(
        server.stop(),
        Some(0),
        "SIGTERM must close the server cleanly"
    );
}

#[test]
fn flotilla_foxglove_on_a_port_in_use_is_a_clear_error() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("a port");
    let addr = taken.local_addr().expect("its address").to_string();
    let out = Command::new(FLOTILLA)
        .args(["foxglove", "--host", "nohost", "--listen", &addr])
        .stdin(Stdio::null())
        .output()
        .expect("flotilla foxglove runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("cannot serve Foxglove's protocol on {addr}")),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    drop(taken);
}
