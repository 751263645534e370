//! Two hosts on one machine (two iceoryx2 prefixes) linked through their gateways over zenoh on
//! loopback: a boat tree dials a central tree.

mod support;

use std::time::Duration;

use flotilla_transports::remote::{LinkConfig, LinkRole, RemoteSession};
use support::{free_port, Tree};

const SECS: fn(u64) -> Duration = Duration::from_secs;

struct Link {
    central: Tree,
    boat: Tree,
    port: u16,
    topic: String,
}

/// Central: a router gateway and a listener for the boat's reports. Boat: a client gateway and a
/// ticker that reports on a bridged topic.
fn link() -> Link {
    let port = free_port();
    let topic = format!("flotilla/test/{}/report", support::unique("t"));
    let central = Tree::up(
        "central",
        &format!(
            "[link]\nrole = \"router\"\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
             [[child]]\nname = \"gateway\"\nactor = \"gateway\"\n\
             [[child]]\nname = \"listener\"\nactor = \"listener\"\nargs = [\"--report-topic\", \"{topic}\"]\n\
             [[bridge]]\ntopic = \"{topic}\"\ndirection = \"in\"\n"
        ),
    );
    let boat = Tree::up(
        "boat",
        &format!(
            "[link]\nrole = \"client\"\nconnect = [\"tcp/127.0.0.1:{port}\"]\n\
             [[child]]\nname = \"gateway\"\nactor = \"gateway\"\n\
             [[child]]\nname = \"ticker\"\nactor = \"ticker\"\nargs = [\"--period-ms\", \"50\", \"--report-topic\", \"{topic}\"]\n\
             [[bridge]]\ntopic = \"{topic}\"\ndirection = \"out\"\n"
        ),
    );
    Link {
        central,
        boat,
        port,
        topic,
    }
}

fn reports_from(tree: &Tree, host: &str) -> usize {
    tree.log("listener")
        .matches(&format!("report host={host}"))
        .count()
}

#[test]
fn two_hosts_exchange_a_topic_through_their_gateways() {
    let link = link();
    let boat_host = link.boat.host.clone();
    link.central
        .wait_for(SECS(30), "reports from the boat", |t| {
            reports_from(t, &boat_host) >= 5
        });
}

#[test]
fn killed_gateway_is_restarted_and_traffic_resumes() {
    let link = link();
    let boat_host = link.boat.host.clone();
    link.central.wait_for(SECS(30), "first reports", |t| {
        reports_from(t, &boat_host) >= 3
    });
    for tree in [&link.boat, &link.central] {
        tree.kill("gateway");
        tree.wait_for(SECS(20), "gateway restarted", |t| {
            t.restarts("gateway") >= 1 && t.actor("gateway")["state"] == "running"
        });
        let before = reports_from(&link.central, &boat_host);
        link.central.wait_for(SECS(40), "reports flow again", |t| {
            reports_from(t, &boat_host) >= before + 5
        });
    }
}

#[test]
fn status_and_kill_work_from_another_host_over_zenoh() {
    let link = link();
    let elsewhere = std::env::temp_dir().join(support::unique("elsewhere"));
    let endpoint = format!("tcp/127.0.0.1:{}", link.port);
    let remote = |args: &[&str]| {
        let out = std::process::Command::new(support::FLOTILLA)
            .args(args)
            .args(["--host", &link.boat.host, "--connect", &endpoint])
            // No local control socket here: the command must go over zenoh.
            .env("FLOTILLA_RUN_DIR", &elsewhere)
            .output()
            .expect("flotilla runs");
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let mut status = None;
    for _ in 0..40 {
        let (ok, stdout, _) = remote(&["status", "--json"]);
        if ok {
            status = serde_json::from_str::<serde_json::Value>(stdout.trim()).ok();
            break;
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    let status = status.expect("remote status answers");
    assert_eq!(status["host"], link.boat.host.as_str());
    assert!(status["actors"]
        .as_array()
        .unwrap()
        .iter()
        .any(|a| a["name"] == "ticker"));
    let (ok, stdout, stderr) = remote(&["kill", "ticker"]);
    assert!(ok, "remote kill: {stderr}");
    assert!(stdout.contains("SIGKILL"));
    link.boat
        .wait_for(SECS(20), "ticker restarted", |t| t.restarts("ticker") >= 1);
}

#[test]
fn malformed_frames_off_the_wire_are_counted_and_dropped() {
    let link = link();
    let boat_host = link.boat.host.clone();
    link.central.wait_for(SECS(30), "first reports", |t| {
        reports_from(t, &boat_host) >= 2
    });
    let session = RemoteSession::open(&LinkConfig {
        role: LinkRole::Client,
        listen: vec![],
        connect: vec![format!("tcp/127.0.0.1:{}", link.port)],
        tls: None,
    })
    .expect("test session");
    let key = flotilla_gateway::frame::wire_key("rogue", &link.topic);
    let publisher = session.publisher(&key).expect("publisher");
    std::thread::sleep(Duration::from_millis(500));
    for garbage in [&[0xffu8; 3][..], &[1, 200, 200, 200, 200, 200][..], &[]] {
        publisher.put(garbage).expect("put");
    }
    link.central
        .wait_for(SECS(20), "malformed frames counted", |t| {
            t.log("gateway").contains("malformed=3")
        });
    let pid = link.central.pid("gateway");
    let before = reports_from(&link.central, &boat_host);
    link.central.wait_for(SECS(20), "reports still flow", |t| {
        reports_from(t, &boat_host) >= before + 3
    });
    assert_eq!(
        link.central.pid("gateway"),
        pid,
        "the gateway did not crash"
    );
    assert_eq!(link.central.restarts("gateway"), 0);
}

#[test]
fn clock_status_of_another_host_comes_over_zenoh_once_synced() {
    let port = free_port();
    let clock_port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let _central = Tree::up(
        "clockc",
        &format!(
            "[link]\nrole = \"router\"\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
             [[child]]\nname = \"gateway\"\nactor = \"gateway\"\n\
             [[child]]\nname = \"clock-server\"\nactor = \"clock-server\"\nargs = [\"--bind\", \"127.0.0.1:{clock_port}\"]\n"
        ),
    );
    let boat = Tree::up(
        "clockb",
        &format!(
            "[link]\nrole = \"client\"\nconnect = [\"tcp/127.0.0.1:{port}\"]\n\
             [[child]]\nname = \"gateway\"\nactor = \"gateway\"\n\
             [[child]]\nname = \"clock-client\"\nactor = \"clock-client\"\nargs = [\"--server\", \"127.0.0.1:{clock_port}\", \"--rate-hz\", \"20\"]\n"
        ),
    );
    let elsewhere = std::env::temp_dir().join(support::unique("elsewhere"));
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut last = String::new();
    let synced = (0..60).any(|_| {
        let out = std::process::Command::new(support::FLOTILLA)
            .args([
                "clock",
                "status",
                "--json",
                "--host",
                &boat.host,
                "--connect",
                &endpoint,
            ])
            .env("FLOTILLA_RUN_DIR", &elsewhere)
            .output()
            .expect("flotilla runs");
        last = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let parsed: Option<serde_json::Value> = serde_json::from_slice(&out.stdout).ok();
        let ok = parsed.is_some_and(|v| {
            v["clocks"][0]["synced"] == true && v["clocks"][0]["bound_ns"].as_u64().is_some()
        });
        if !ok {
            std::thread::sleep(Duration::from_millis(250));
        }
        ok
    });
    assert!(
        synced,
        "boat's clock never reported synced over zenoh; last answer: {last}"
    );
    let _ = flotilla_clock::ClockPublisher::remove(&boat.host);
}
