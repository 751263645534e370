//! The dashboard and the terminal tools, end to end: rates measured at the source, and the page
//! in a real headless Chromium against a running simulation.

mod support;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use support::{Tree, FLOTILLA};

/// A ticker every 50 ms: it declares 20 Hz.
const TICKER: &str = r#"
[root]
strategy = "one_for_one"
max_restarts = 10
within_s = 30

[[child]]
name = "ticker"
actor = "ticker"
args = ["--period-ms", "50"]

[[child]]
name = "listener"
actor = "listener"
args = ["--log-every", "1000"]
"#;
const DECLARED_HZ: f64 = 20.0;

/// One test of processes at a time: a simulation beside the ticker skews its timer on 2 cores.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn within_five_percent(measured: f64) -> bool {
    (measured - DECLARED_HZ).abs() <= 0.05 * DECLARED_HZ
}

#[test]
fn top_once_json_and_topic_hz_give_the_rate_the_publisher_declared_within_five_percent() {
    let _alone = one_at_a_time();
    let tree = Tree::up("dashrate", TICKER);
    // The source's rate is over its last five reports: let it fill the window.
    std::thread::sleep(Duration::from_secs(7));

    let (ok, stdout, stderr) = tree.cli(&[
        "topic",
        "hz",
        "flotilla/demo/tick",
        "--json",
        "--count",
        "1",
    ]);
    assert!(ok, "topic hz failed: {stderr}");
    let hz: Value = serde_json::from_str(stdout.trim()).expect("topic hz --json prints JSON");
    let rate = hz["rate_hz"].as_f64().expect("rate_hz");
    assert!(
        within_five_percent(rate),
        "topic hz says {rate} Hz, declared {DECLARED_HZ}"
    );
    assert_eq!(hz["publishers"], 1);

    let (ok, stdout, stderr) = tree.cli(&["top", "--once", "--json"]);
    assert!(ok, "top failed: {stderr}");
    let top: Value = serde_json::from_str(stdout.trim()).expect("top --json prints JSON");
    let ticker = top["hosts"][0]["actors"]
        .as_array()
        .and_then(|actors| actors.iter().find(|a| a["name"] == "ticker"))
        .cloned()
        .unwrap_or_else(|| panic!("no ticker in {top}"));
    assert_eq!(ticker["state"], "running");
    let rate = ticker["publishes"]
        .as_array()
        .and_then(|p| p.iter().find(|t| t["topic"] == "flotilla/demo/tick"))
        .and_then(|t| t["rate_hz"].as_f64())
        .unwrap_or_else(|| panic!("no tick rate in {ticker}"));
    assert!(
        within_five_percent(rate),
        "top says {rate} Hz, declared {DECLARED_HZ}"
    );

    let (ok, stdout, _) = tree.cli(&["topic", "list", "--json"]);
    assert!(ok);
    let list: Value = serde_json::from_str(stdout.trim()).expect("topic list --json prints JSON");
    let tick = list["topics"]
        .as_array()
        .and_then(|t| t.iter().find(|t| t["name"] == "flotilla/demo/tick"))
        .cloned()
        .unwrap_or_else(|| panic!("no tick topic in {list}"));
    assert_eq!(tick["subscribers"], serde_json::json!(["listener"]));
}

#[test]
fn a_bad_listen_address_is_refused_with_a_clear_error() {
    let out = Command::new(FLOTILLA)
        .args(["dashboard", "--listen", "not-an-address"])
        .output()
        .expect("flotilla runs");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("HOST:PORT"), "{stderr}");
}

/// A `flotilla sim` child, stopped (SIGTERM, then SIGKILL) on drop.
struct Sim {
    child: Child,
}

impl Drop for Sim {
    fn drop(&mut self) {
        // The child is ours and not reaped yet, so its pid names no stranger.
        support::terminate(&self.child);
        let start = Instant::now();
        while self.child.try_wait().ok().flatten().is_none() {
            if start.elapsed() > Duration::from_secs(30) {
                let _ = self.child.kill();
                let _ = self.child.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

fn http_get(addr: &str, path: &str) -> Option<String> {
    let mut stream = TcpStream::connect(addr).ok()?;
    stream.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .ok()?;
    let mut response = String::new();
    stream.read_to_string(&mut response).ok()?;
    response
        .split_once("\r\n\r\n")
        .map(|(_, body)| body.to_owned())
}

fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

/// The browser driver's package, installed from the npm registry when missing.
fn playwright(browser_dir: &Path) -> bool {
    if browser_dir.join("node_modules/playwright-core").is_dir() {
        return true;
    }
    Command::new("npm")
        .args(["ci", "--no-audit", "--no-fund"])
        .current_dir(browser_dir)
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn the_page_in_chromium_shows_the_true_boats_a_killed_actors_restart_within_two_seconds_and_filters_its_logs(
) {
    let _alone = one_at_a_time();
    let in_ci_as_root = std::env::var_os("CI").is_some() && rustix::process::geteuid().is_root();
    let Some(chromium) = chromium() else {
        assert!(!in_ci_as_root, "CI must install chromium (.ci/run)");
        eprintln!("\n*** SKIPPED: no chromium installed (apt-get install -y chromium chromium-driver) ***\n");
        return;
    };
    let browser_dir = support::deploy_dir().join("../tests/browser");
    assert!(
        playwright(&browser_dir),
        "cannot install playwright-core in {}",
        browser_dir.display()
    );

    let name = support::unique("dash");
    let results = support::deploy_dir()
        .join("../results")
        .join(format!("test-{name}"));
    let run_dir = std::env::temp_dir().join(format!("flotilla-test-{name}"));
    std::fs::create_dir_all(&run_dir).expect("run dir");
    let addr = format!("127.0.0.1:{}", support::free_port());
    let sim = Command::new(FLOTILLA)
        .args([
            "sim",
            "--scenario",
            "station",
            "--boats",
            "2",
            "--sim-seconds",
            "300",
            "--timeout",
            "170",
        ])
        .args(["--dashboard", &addr, "--out"])
        .arg(&results)
        .env("FLOTILLA_RUN_DIR", &run_dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(run_dir.join("sim.stderr")).expect("stderr file"))
        .spawn()
        .expect("flotilla sim starts");
    let sim = Sim { child: sim };

    // Up when the pool's truth reaches the page's data and the central host reports its tree.
    let start = Instant::now();
    let snapshot = loop {
        let snapshot: Option<Value> =
            http_get(&addr, "/api/snapshot").and_then(|b| serde_json::from_str(&b).ok());
        if let Some(s) = snapshot {
            let truth = s["boats"]
                .as_array()
                .is_some_and(|b| b.iter().any(|b| !b["truth"].is_null()));
            let central = s["hosts"].as_array().is_some_and(|h| {
                h.iter().any(|h| {
                    h["name"].as_str().is_some_and(|n| n.ends_with('c'))
                        && h["actors"].as_array().is_some_and(|a| {
                            a.iter()
                                .any(|a| a["name"] == "camera-2" && a["state"] == "running")
                        })
                })
            });
            if truth && central {
                break s;
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(90),
            "the simulation's dashboard never showed the truth; sim stderr:\n{}",
            std::fs::read_to_string(run_dir.join("sim.stderr")).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    let central = snapshot["hosts"]
        .as_array()
        .and_then(|h| {
            h.iter()
                .find_map(|h| h["name"].as_str().filter(|n| n.ends_with('c')))
        })
        .map(str::to_owned)
        .expect("a central host");
    for key in ["hosts", "topics", "clocks", "boats"] {
        assert!(
            snapshot[key].is_array(),
            "/api/snapshot has no {key}: {snapshot}"
        );
    }
    assert!(http_get(&addr, "/api/hosts").is_some_and(|b| b.starts_with('[')));
    assert!(http_get(&addr, "/api/topics").is_some_and(|b| b.starts_with('[')));

    let mut driver = Command::new("node")
        .arg(browser_dir.join("dashboard.mjs"))
        .arg(format!("http://{addr}/"))
        .arg(&results)
        .arg(FLOTILLA)
        .arg(&central)
        .arg("camera-2")
        .env("CHROMIUM", &chromium)
        .env("FLOTILLA_RUN_DIR", &run_dir)
        .stdout(Stdio::piped())
        .spawn()
        .expect("node runs");
    let deadline = Instant::now() + Duration::from_secs(100);
    while driver.try_wait().ok().flatten().is_none() {
        if Instant::now() > deadline {
            let _ = driver.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let mut stdout = String::new();
    if let Some(mut out) = driver.stdout.take() {
        let _ = out.read_to_string(&mut stdout);
    }
    let _ = driver.wait();
    drop(sim);
    let _ = std::fs::remove_dir_all(&run_dir);
    let result: Value = serde_json::from_str(stdout.lines().last().unwrap_or_default())
        .unwrap_or_else(|_| panic!("the browser driver printed no result: {stdout}"));
    eprintln!("browser: {result}");
    assert!(
        result["error"].is_null(),
        "the browser driver failed: {}",
        result["error"]
    );
    assert_eq!(
        result["console_errors"],
        serde_json::json!([]),
        "console errors"
    );
    assert!(
        result["boats_checked"].as_u64().unwrap_or(0) >= 1,
        "no boat on the map: {result}"
    );
    let offset = result["max_truth_offset_m"].as_f64().unwrap_or(f64::MAX);
    // The page and the API are read a moment apart while the boats move at ~0.1 m/s.
    assert!(
        offset < 0.1,
        "a boat is drawn {offset} m from where the truth says it is"
    );
    let restarts = |k: &str| result[k].as_u64().unwrap_or(0);
    assert!(
        restarts("restarts_after") > restarts("restarts_before"),
        "the restart never showed: {result}"
    );
    let shown = result["restart_shown_ms"].as_f64().unwrap_or(f64::MAX);
    assert!(
        shown <= 2000.0,
        "the restart took {shown} ms to show on the page"
    );
    // The log tail filtered to the host: only its records, on the page as from the API (the
    // host's actors log as they start and as the killed one comes back).
    let filter = &result["log_filter"];
    assert_eq!(filter["page_all_match"], true, "{result}");
    assert_eq!(filter["api_all_match"], true, "{result}");
    assert!(
        filter["api_count"].as_u64().unwrap_or(0) > 0,
        "no log record of the host: {result}"
    );
    let screenshot = PathBuf::from(result["screenshot"].as_str().unwrap_or_default());
    assert!(
        screenshot.is_file(),
        "no screenshot at {}",
        screenshot.display()
    );
    eprintln!("screenshot: {}", screenshot.display());
}
