//! Rogue peers against a secured fleet: a router tree with mutual TLS and the access control
//! derived from the fleet's manifests, two boat trees, and zenoh sessions that try what a hostile
//! peer would. zenoh only logs a refused handshake, so every test asserts what does not arrive
//! (and what is not killed) beside what the legitimate hosts still get.

mod support;

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use flotilla_gateway::frame::{wire_key, Frame, FRAME_VERSION};
use flotilla_messages::demo::TickReport;
use support::{free_port, unique, Tree, FLOTILLA};
use zenoh::Wait;

const SECS: fn(u64) -> Duration = Duration::from_secs;

/// One secured fleet at a time: three trees each already load two shared cores.
static ONE_FLEET: Mutex<()> = Mutex::new(());

/// A folder removed when the test ends.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// central (router) hears boat A's reports and commands boat B; the certificates of all three
/// and of the operator are in `certs`.
struct SecureFleet {
    central: Tree,
    a: Tree,
    b: Tree,
    port: u16,
    /// A -> central.
    report: String,
    /// central -> B: B's commands.
    plan_b: String,
    certs: PathBuf,
    _scratch: Scratch,
}

fn flotilla(args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(FLOTILLA)
        .args(args)
        .output()
        .expect("flotilla runs");
    (
        out.status.success(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

fn tls_table(certs: &Path, host: &str) -> String {
    format!(
        "tls = {{ ca = {:?}, cert = {:?}, key = {:?} }}\n",
        certs.join("ca.crt"),
        certs.join(format!("{host}.crt")),
        certs.join(format!("{host}.key"))
    )
}

fn secure_fleet() -> SecureFleet {
    let scratch = Scratch(std::env::temp_dir().join(unique("flotilla-secure")));
    let certs = scratch.0.join("certs");
    let (central_host, a_host, b_host) = (unique("sc"), unique("sa"), unique("sb"));
    let dir = certs.to_str().unwrap();
    assert!(flotilla(&["certs", "init", dir]).0);
    assert!(flotilla(&["certs", "issue", dir, &central_host, "--san", "127.0.0.1"]).0);
    for host in [&a_host, &b_host, "operator"] {
        let (ok, out) = flotilla(&["certs", "issue", dir, host]);
        assert!(ok, "{out}");
    }
    let port = free_port();
    let topics = unique("sec");
    let report = format!("flotilla/test/{topics}/report");
    let plan_a = format!("flotilla/boat/{topics}a/plan");
    let plan_b = format!("flotilla/boat/{topics}b/plan");
    let client = |host: &str| {
        format!(
            "[link]\nrole = \"client\"\nconnect = [\"tls/127.0.0.1:{port}\"]\n{}",
            tls_table(&certs, host)
        )
    };
    // A gateway beats only once it has linked up, and a TLS handshake between debug builds on a
    // busy 2-core machine can outlast the default 2 s deadline (as in `flotilla sim`).
    let gateway = "[[child]]\nname = \"gateway\"\nactor = \"gateway\"\nheartbeat_ms = 10000\n";
    let a_body = format!(
        "{}{gateway}[[child]]\nname = \"ticker\"\nactor = \"ticker\"\nargs = [\"--period-ms\", \"100\", \"--report-topic\", \"{report}\"]\n\
         [[bridge]]\ntopic = \"{report}\"\ndirection = \"out\"\n[[bridge]]\ntopic = \"{plan_a}\"\ndirection = \"in\"\n",
        client(&a_host)
    );
    let b_body = format!(
        "{}{gateway}[[child]]\nname = \"listener\"\nactor = \"listener\"\nargs = [\"--report-topic\", \"{plan_b}\", \"--log-every\", \"1\"]\n\
         [[bridge]]\ntopic = \"{plan_b}\"\ndirection = \"in\"\n",
        client(&b_host)
    );
    // The router's copies of the boats' manifests, as central would hold them.
    let mut fleet = Vec::new();
    for (host, body) in [(&a_host, &a_body), (&b_host, &b_body)] {
        let path = scratch.0.join(format!("{host}.toml"));
        std::fs::write(
            &path,
            format!("host = \"{host}\"\nprefix = \"{host}\"\n{body}"),
        )
        .unwrap();
        fleet.push(path);
    }
    let central = Tree::up_as(
        central_host.clone(),
        &format!(
            "[link]\nrole = \"router\"\nlisten = [\"tls/127.0.0.1:{port}\"]\n{}fleet = {fleet:?}\n{gateway}\
             [[child]]\nname = \"listener\"\nactor = \"listener\"\nargs = [\"--report-topic\", \"{report}\", \"--log-every\", \"1\"]\n\
             [[child]]\nname = \"commander\"\nactor = \"ticker\"\nargs = [\"--period-ms\", \"100\", \"--report-topic\", \"{plan_b}\"]\n\
             [[bridge]]\ntopic = \"{report}\"\ndirection = \"in\"\n\
             [[bridge]]\ntopic = \"{plan_b}\"\ndirection = \"out\"\n[[bridge]]\ntopic = \"{plan_a}\"\ndirection = \"out\"\n",
            tls_table(&certs, &central_host)
        ),
    );
    let a = Tree::up_as(a_host, &a_body);
    let b = Tree::up_as(b_host, &b_body);
    let fleet = SecureFleet {
        central,
        a,
        b,
        port,
        report,
        plan_b,
        certs,
        _scratch: scratch,
    };
    let a_host = fleet.a.host.clone();
    let central_host = fleet.central.host.clone();
    let started = Instant::now();
    while reports_from(&fleet.central, "listener", &a_host) < 3
        || reports_from(&fleet.b, "listener", &central_host) < 3
    {
        assert!(
            started.elapsed() < SECS(90),
            "the secured fleet did not link up in 90 s\ncentral gateway:\n{}\nA gateway:\n{}\nB gateway:\n{}",
            fleet.central.log("gateway"),
            fleet.a.log("gateway"),
            fleet.b.log("gateway")
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    fleet
}

/// Whether the gateway log of `tree` counts at least one `field` (`forged=`, ...).
fn counted(tree: &Tree, field: &str) -> bool {
    tree.log("gateway")
        .split_whitespace()
        .filter_map(|w| w.strip_prefix(field))
        .any(|n| n.parse::<u64>().is_ok_and(|n| n > 0))
}

fn reports_from(tree: &Tree, listener: &str, host: &str) -> usize {
    tree.log(listener)
        .matches(&format!("report host={host} "))
        .count()
}

/// A client session's zenoh configuration, dialling `endpoint`, with `tls` settings (JSON5) if any.
fn client_config(endpoint: &str, tls: Option<String>) -> zenoh::Config {
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"client\"".to_owned()),
        ("scouting/multicast/enabled", "false".to_owned()),
        ("connect/endpoints", format!("[{endpoint:?}]")),
        ("connect/timeout_ms", "3000".to_owned()),
        ("connect/exit_on_failure", "true".to_owned()),
    ] {
        config.insert_json5(key, &value).unwrap();
    }
    if let Some(tls) = tls {
        config.insert_json5("transport/link/tls", &tls).unwrap();
    }
    config
}

fn tls_json(ca: &Path, identity: Option<(&Path, &Path)>) -> String {
    match identity {
        Some((cert, key)) => format!(
            "{{ root_ca_certificate: {ca:?}, enable_mtls: true, connect_certificate: {cert:?}, connect_private_key: {key:?} }}"
        ),
        None => format!("{{ root_ca_certificate: {ca:?}, enable_mtls: false }}"),
    }
}

impl SecureFleet {
    fn endpoint(&self) -> String {
        format!("tls/127.0.0.1:{}", self.port)
    }

    /// A session with `host`'s certificate from the fleet's CA.
    fn session_as(&self, host: &str) -> zenoh::Session {
        let tls = tls_json(
            &self.certs.join("ca.crt"),
            Some((
                &self.certs.join(format!("{host}.crt")),
                &self.certs.join(format!("{host}.key")),
            )),
        );
        zenoh::open(client_config(&self.endpoint(), Some(tls)))
            .wait()
            .expect("a session with a fleet certificate opens")
    }

    /// `flotilla ARGS --host HOST` over zenoh with `name`'s certificate, from no local socket.
    fn remote_cli(&self, args: &[&str], host: &str, name: &str) -> (bool, String) {
        let elsewhere = self._scratch.0.join("elsewhere");
        let out = std::process::Command::new(FLOTILLA)
            .args(args)
            .args(["--host", host, "--connect", &self.endpoint()])
            .args([
                "--tls-dir",
                self.certs.to_str().unwrap(),
                "--tls-name",
                name,
            ])
            .env("FLOTILLA_RUN_DIR", &elsewhere)
            .output()
            .expect("flotilla runs");
        (
            out.status.success(),
            format!(
                "{}{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            ),
        )
    }
}

/// A well-formed frame carrying a tick report that names `marker` as its host.
fn forged_frame(origin: &str, marker: &str) -> Vec<u8> {
    let report = TickReport {
        host: marker.to_owned(),
        seq: 1,
        publisher_pid: 1,
    };
    let payload = postcard::to_stdvec(&report).unwrap();
    Frame {
        version: FRAME_VERSION,
        origin_host: origin.to_owned(),
        seq: 1,
        payload,
    }
    .encode()
    .unwrap()
}

/// A certificate for `host` signed by the CA in `certs`, expired yesterday.
fn expired_certificate(certs: &Path, out: &Path, host: &str) -> (PathBuf, PathBuf) {
    let ca_key =
        rcgen::KeyPair::from_pem(&std::fs::read_to_string(certs.join("ca.key")).unwrap()).unwrap();
    let issuer = rcgen::Issuer::from_ca_cert_pem(
        &std::fs::read_to_string(certs.join("ca.crt")).unwrap(),
        ca_key,
    )
    .unwrap();
    let mut params = rcgen::CertificateParams::new(vec![host.to_owned()]).unwrap();
    params
        .distinguished_name
        .push(rcgen::DnType::CommonName, host);
    params.extended_key_usages = vec![rcgen::ExtendedKeyUsagePurpose::ClientAuth];
    let now = time::OffsetDateTime::now_utc();
    params.not_before = now - time::Duration::days(30);
    params.not_after = now - time::Duration::days(1);
    let key = rcgen::KeyPair::generate().unwrap();
    let cert = params.signed_by(&key, &issuer).unwrap();
    let (cert_path, key_path) = (out.join("expired.crt"), out.join("expired.key"));
    std::fs::write(&cert_path, cert.pem()).unwrap();
    std::fs::write(&key_path, key.serialize_pem()).unwrap();
    (cert_path, key_path)
}

#[test]
fn links_without_a_current_certificate_from_the_fleet_ca_are_refused_while_the_fleet_works() {
    let _one = ONE_FLEET
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let fleet = secure_fleet();
    let a_host = fleet.a.host.clone();
    let ca = fleet.certs.join("ca.crt");
    let other = fleet._scratch.0.join("other-ca");
    assert!(flotilla(&["certs", "init", other.to_str().unwrap()]).0);
    // The impostor certificates bear boat A's name: only their issuer or dates are wrong.
    assert!(flotilla(&["certs", "issue", other.to_str().unwrap(), &a_host]).0);
    let (expired_cert, expired_key) = expired_certificate(&fleet.certs, &fleet._scratch.0, &a_host);
    let other_cert = other.join(format!("{a_host}.crt"));
    let other_key = other.join(format!("{a_host}.key"));
    let tcp = format!("tcp/127.0.0.1:{}", fleet.port);
    let rogues: [(&str, zenoh::Config); 4] = [
        (
            "no certificate",
            client_config(&fleet.endpoint(), Some(tls_json(&ca, None))),
        ),
        (
            "a certificate from another CA",
            client_config(
                &fleet.endpoint(),
                Some(tls_json(&ca, Some((&other_cert, &other_key)))),
            ),
        ),
        (
            "an expired certificate",
            client_config(
                &fleet.endpoint(),
                Some(tls_json(&ca, Some((&expired_cert, &expired_key)))),
            ),
        ),
        ("plain TCP", client_config(&tcp, None)),
    ];
    for (what, config) in rogues {
        match zenoh::open(config).wait() {
            Err(_) => {}
            Ok(session) => {
                // Had the link been admitted, this is what it would have done.
                let marker = format!("FORGED-{}", what.replace(' ', "-"));
                let key = wire_key(&a_host, &fleet.report);
                for _ in 0..5 {
                    let _ = session.put(&key, forged_frame(&a_host, &marker)).wait();
                    std::thread::sleep(Duration::from_millis(100));
                }
                std::thread::sleep(SECS(2));
                assert!(
                    !fleet.central.log("listener").contains(&marker),
                    "a rogue with {what} reached central"
                );
                panic!("the router admitted a link with {what}");
            }
        }
    }
    // The positive control: the legitimate boat is still heard, and commands still reach boat B.
    let before = reports_from(&fleet.central, "listener", &a_host);
    fleet
        .central
        .wait_for(SECS(30), "boat A's reports keep arriving", |t| {
            reports_from(t, "listener", &a_host) >= before + 3
        });
    let central_host = fleet.central.host.clone();
    let before = reports_from(&fleet.b, "listener", &central_host);
    fleet
        .b
        .wait_for(SECS(30), "central's commands keep reaching B", |t| {
            reports_from(t, "listener", &central_host) >= before + 3
        });
}

#[test]
fn a_boat_certificate_cannot_command_another_boat_use_its_control_hear_everything_or_claim_its_liveliness(
) {
    let _one = ONE_FLEET
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let fleet = secure_fleet();
    let (a_host, b_host, central_host) = (
        fleet.a.host.clone(),
        fleet.b.host.clone(),
        fleet.central.host.clone(),
    );
    let rogue = fleet.session_as(&a_host);
    let listener_pid = fleet.b.pid("listener");

    // Everything under flotilla/: refused as a subscription, so nothing arrives. (A session of
    // its own, or it would hear the rogue's own puts locally.)
    let eavesdropper = fleet.session_as(&a_host);
    let everything = eavesdropper
        .declare_subscriber("flotilla/**")
        .wait()
        .unwrap();
    // Commands to boat B under A's name, central's and a host the fleet does not have.
    let ghost = "boat-99".to_owned();
    let forged_commands =
        [&a_host, &central_host, &ghost].map(|origin| (wire_key(origin, &fleet.plan_b), origin));
    // Another host's liveliness, and an actor of another host that does not exist.
    let _tokens: Vec<_> = [
        format!("flotilla/alive/{central_host}/actor/impostor"),
        format!("flotilla/alive/{b_host}/actor/impostor"),
        format!("flotilla/alive/{ghost}"),
    ]
    .into_iter()
    .map(|key| rogue.liveliness().declare_token(key).wait().unwrap())
    .collect();
    let started = Instant::now();
    while started.elapsed() < SECS(3) {
        for (key, origin) in &forged_commands {
            rogue
                .put(key, forged_frame(origin, "FORGED-COMMAND"))
                .wait()
                .unwrap();
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    // Control of another host (and of one's own: only central and the operator command).
    let kill = serde_json::json!({"request": "kill", "actor": "listener"}).to_string();
    for key in [
        format!("flotilla/control/{b_host}"),
        "flotilla/control/*".to_owned(),
        format!("flotilla/control/{a_host}"),
    ] {
        let replies = rogue
            .get(key.as_str())
            .payload(kill.clone())
            .timeout(SECS(2))
            .wait()
            .unwrap();
        let answered: Vec<_> = std::iter::from_fn(|| replies.recv().ok())
            .filter(|r| r.result().is_ok())
            .collect();
        assert!(answered.is_empty(), "a boat's query on {key} was answered");
    }
    let (ok, out) = fleet.remote_cli(&["kill", "listener"], &b_host, &a_host);
    assert!(
        !ok,
        "boat A's certificate killed through B's control: {out}"
    );

    let heard: Vec<String> = std::iter::from_fn(|| everything.try_recv().ok().flatten())
        .map(|s| s.key_expr().to_string())
        .collect();
    assert!(
        heard.is_empty(),
        "a boat subscribed to flotilla/** heard {} samples, e.g. {:?}",
        heard.len(),
        heard.first()
    );
    assert!(
        !fleet.b.log("listener").contains("host=FORGED-COMMAND"),
        "a forged command reached boat B"
    );
    assert_eq!(
        fleet.b.pid("listener"),
        listener_pid,
        "boat B's listener was killed"
    );
    assert_eq!(fleet.b.restarts("listener"), 0);

    // The operator sees the hosts' real liveliness and none of the claimed tokens.
    let operator = fleet.session_as("operator");
    let replies = operator
        .liveliness()
        .get("flotilla/alive/**")
        .timeout(SECS(3))
        .wait()
        .unwrap();
    let alive: Vec<String> = std::iter::from_fn(|| replies.recv().ok())
        .filter_map(|r| r.result().ok().map(|s| s.key_expr().to_string()))
        .collect();
    assert!(
        alive.contains(&format!("flotilla/alive/{a_host}")),
        "{alive:?}"
    );
    assert!(
        alive.contains(&format!("flotilla/alive/{b_host}")),
        "{alive:?}"
    );
    assert!(
        !alive
            .iter()
            .any(|k| k.ends_with("/impostor") || k.contains(&ghost)),
        "a claimed token is visible: {alive:?}"
    );

    // A frame on A's own key that claims another origin, and one over the size limit, reach
    // central's gateway and are refused there, counted.
    let own_key = wire_key(&a_host, &fleet.report);
    // Sent again each second until counted: a busy machine may drop a sample.
    let started = Instant::now();
    while !(counted(&fleet.central, "forged=") && counted(&fleet.central, "oversized=")) {
        assert!(
            started.elapsed() < SECS(30),
            "the forged and the oversized frame were not counted; central gateway:\n{}",
            fleet.central.log("gateway")
        );
        rogue
            .put(&own_key, forged_frame(&b_host, "FORGED-ORIGIN"))
            .wait()
            .unwrap();
        rogue
            .put(&own_key, vec![0u8; (1 << 20) + 1])
            .wait()
            .unwrap();
        std::thread::sleep(SECS(1));
    }
    assert!(!fleet.central.log("listener").contains("host=FORGED-ORIGIN"));

    // The positive controls: central still commands B, the operator may kill through B's control.
    let before = reports_from(&fleet.b, "listener", &central_host);
    fleet
        .b
        .wait_for(SECS(30), "central's commands keep reaching B", |t| {
            reports_from(t, "listener", &central_host) >= before + 3
        });
    let (ok, out) = fleet.remote_cli(&["kill", "listener"], &b_host, "operator");
    assert!(ok, "the operator's kill: {out}");
    fleet.b.wait_for(SECS(30), "B's listener restarted", |t| {
        t.restarts("listener") >= 1
    });
    let (ok, out) = fleet.remote_cli(&["status", "--json"], &b_host, &central_host);
    assert!(ok && out.contains(&b_host), "central's status of B: {out}");
    drop(everything);
}

#[test]
fn a_secure_simulation_links_every_host_over_tls_with_fresh_certificates() {
    let _one = ONE_FLEET
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let out = std::env::temp_dir().join(unique("secure-sim-"));
    let _scratch = Scratch(out.clone());
    let args = [
        "--scenario",
        "free10",
        "--boats",
        "2",
        "--secure",
        "--sim-seconds",
        "10",
        "--timeout",
        "120",
    ];
    let run = support::sim(&args, &out);
    assert!(run.summary["boats"] == 2, "{}\n{}", run.summary, run.stderr);
    let central = std::fs::read_to_string(out.join("manifests/central.toml")).unwrap();
    assert!(central.contains("listen = [\"tls/127.0.0.1:"), "{central}");
    assert!(
        central.contains("fleet = [\"boat-0.toml\", \"boat-1.toml\"]"),
        "{central}"
    );
    let keys: Vec<_> = std::fs::read_dir(out.join("certs"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "key"))
        .collect();
    assert_eq!(keys.len(), 5, "the CA, central, two boats and the operator");
    for key in keys {
        use std::os::unix::fs::PermissionsExt as _;
        assert_eq!(
            key.metadata().unwrap().permissions().mode() & 0o777,
            0o600,
            "{:?}",
            key.path()
        );
    }
    // Every gateway forwarded in both directions: the boats' actuation reached central and
    // central's poses and plans reached the boats, all over TLS, none refused.
    let hosts: Vec<_> = std::fs::read_dir(out.join("logs"))
        .unwrap()
        .flatten()
        .collect();
    assert_eq!(hosts.len(), 3, "central and two boat hosts");
    for host in hosts {
        let log = std::fs::read_to_string(host.path().join("gateway.log")).unwrap_or_default();
        let last = log
            .lines()
            .rfind(|l| l.contains(" forwarded "))
            .unwrap_or_default()
            .to_owned();
        let count = |field: &str| {
            last.split_whitespace()
                .find_map(|w| w.strip_prefix(field))
                .and_then(|n| n.parse::<u64>().ok())
                .unwrap_or(0)
        };
        assert!(
            count("out=") > 0 && count("in=") > 0,
            "{:?}: {last}\ngateway log:\n{log}\nsim stderr:\n{}",
            host.path(),
            run.stderr
        );
        assert_eq!(
            count("forged=") + count("malformed=") + count("oversized="),
            0,
            "{last}"
        );
    }
}
