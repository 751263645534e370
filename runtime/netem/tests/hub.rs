//! The emulator on real packets: two namespaces, UDP datagrams through the TUN hub, the delay,
//! loss and partitions measured at the receiver. Needs root (namespaces and TUN devices), as CI
//! runs; without it the test fails, saying so.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use flotilla_netem::{is_root, HostSpec, LinkProfile, Network, Way};

const PORT: u16 = 9100;
const DATAGRAMS: usize = 2000;

fn require_root() {
    assert!(
        is_root(),
        "this test creates network namespaces and TUN devices: run it as root (CI does)"
    );
}

/// Host 0 ideal (the access point's wired side), host 1 on `profile`.
fn network(profile: LinkProfile) -> Network {
    let hosts = [
        HostSpec {
            label: "c".into(),
            profile: LinkProfile::ideal(),
        },
        HostSpec {
            label: "b".into(),
            profile,
        },
    ];
    // What a SIGKILLed run of these tests left behind.
    flotilla_netem::sweep_stale("flnetemtest");
    Network::create("flnetemtest", &hosts, 11).expect("an emulated network")
}

/// A UDP socket bound in host `index`'s namespace.
fn socket(network: &Network, index: usize, port: u16) -> UdpSocket {
    let addr = network.addr(index).expect("the host");
    let socket = network
        .namespace(index)
        .expect("the host")
        .run(|| UdpSocket::bind((addr, port)))
        .expect("entering the namespace")
        .expect("binding");
    socket
        .set_read_timeout(Some(Duration::from_millis(50)))
        .expect("timeout");
    socket
}

/// Sends `n` stamped datagrams from `from` to `to`, one every millisecond, and returns the one-way
/// delays of those that arrived (the namespaces share the kernel's monotonic clock).
fn delays(network: &Network, from: usize, to: usize, n: usize) -> Vec<Duration> {
    let sender = socket(network, from, 0);
    let receiver = socket(network, to, PORT);
    let target = SocketAddr::from((network.addr(to).expect("the host"), PORT));
    let epoch = Instant::now();
    let receiving = std::thread::scope(|scope| {
        let receiving = scope.spawn(|| {
            let mut delays = Vec::new();
            let mut buf = [0u8; 64];
            let mut quiet_since = Instant::now();
            while quiet_since.elapsed() < Duration::from_millis(800) {
                if let Ok(len) = receiver.recv(&mut buf) {
                    let arrived = epoch.elapsed();
                    if len >= 16 {
                        let sent = u128::from_le_bytes(buf[..16].try_into().expect("16 bytes"));
                        delays.push(arrived - Duration::from_nanos(sent as u64));
                    }
                    quiet_since = Instant::now();
                }
            }
            delays
        });
        for _ in 0..n {
            let stamp = epoch.elapsed().as_nanos().to_le_bytes();
            let _ = sender.send_to(&stamp, target);
            std::thread::sleep(Duration::from_millis(1));
        }
        receiving.join().expect("the receiver")
    });
    receiving
}

#[test]
fn wifi_delays_loses_and_partitions_real_packets_as_its_profile_says() {
    require_root();
    let network = network(LinkProfile::wifi());

    // Up from the WiFi host: 5 ms +/- 2 ms, 5 % lost.
    let up = delays(&network, 1, 0, DATAGRAMS);
    let loss = 1.0 - up.len() as f64 / DATAGRAMS as f64;
    assert!((0.03..0.07).contains(&loss), "loss {loss}");
    let mean = up.iter().sum::<Duration>().as_secs_f64() / up.len() as f64;
    assert!((0.0048..0.0062).contains(&mean), "mean delay {mean}");
    let mut sorted = up.clone();
    sorted.sort();
    let (min, max) = (sorted[0], sorted[sorted.len() - 1]);
    let p90 = sorted[sorted.len() * 9 / 10];
    eprintln!("wifi up: {DATAGRAMS} sent, loss {loss:.4}, delay mean {mean:.6} s, min {min:?}, p90 {p90:?}, max {max:?}");
    assert!(min >= Duration::from_millis(3), "min {min:?}");
    // Within the jitter, but for the receiver's (or the hub's) wake-ups on a loaded machine,
    // which can add tens of milliseconds to a few.
    assert!(p90 < Duration::from_millis(8), "p90 {p90:?}");
    assert!(max < Duration::from_millis(200), "max {max:?}");
    let stats = network.stats();
    let lost = stats[1].up.lost as f64 / (stats[1].up.lost + stats[1].up.packets) as f64;
    assert!((0.03..0.07).contains(&lost), "hub counted loss {lost}");

    // One way: the WiFi host's packets are dropped, the other direction still flows.
    network.set_cut(1, Way::Up, true);
    assert!(
        delays(&network, 1, 0, 200).is_empty(),
        "nothing from a cut host"
    );
    let down = delays(&network, 0, 1, 200);
    assert!(
        down.len() > 170,
        "the other way still flows: {}",
        down.len()
    );
    // Both ways, then healed.
    network.set_cut(1, Way::Down, true);
    assert!(
        delays(&network, 0, 1, 200).is_empty(),
        "nothing to a partitioned host"
    );
    network.set_cut(1, Way::Up, false);
    network.set_cut(1, Way::Down, false);
    assert!(delays(&network, 1, 0, 200).len() > 170, "healed");
    assert!(network.stats()[1].up.cut >= 200, "{:?}", network.stats()[1]);
}

#[test]
fn bursty_loss_and_stalls_of_the_bad_profile_reach_real_packets() {
    require_root();
    let network = network(LinkProfile::bad());
    let up = delays(&network, 1, 0, 5000);
    let loss = 1.0 - up.len() as f64 / 5000.0;
    let stalled = up
        .iter()
        .filter(|d| **d > Duration::from_millis(100))
        .count();
    eprintln!("bad up: 5000 sent, loss {loss:.4}, {stalled} delayed by a stall");
    assert!((0.15..0.25).contains(&loss), "loss {loss}");
    // One second of sending at a mean of one stall in 5 s: not always a stall, so only check
    // the delays stay those of the profile or a stall (10 ms +/- 5 ms, up to 200 ms more).
    assert!(up.iter().all(|d| *d >= Duration::from_millis(5)), "min");
    assert!(up.iter().all(|d| *d < Duration::from_millis(260)), "max");
}

#[test]
fn a_network_leaves_no_namespace_behind() {
    require_root();
    let names: Vec<String> = {
        let network = network(LinkProfile::lan());
        (0..network.len())
            .map(|i| network.namespace(i).unwrap().name().to_owned())
            .collect()
    };
    for name in names {
        assert!(
            !std::path::Path::new("/run/netns").join(&name).exists(),
            "{name} deleted"
        );
    }
}
