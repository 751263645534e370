//! `--network netns`: every simulated host in a network namespace of its own, linked through the
//! userspace WiFi emulator of `flotilla-netem` (a TUN hub in this process). The central host's
//! leg is the access point's wired side and stays ideal; every other host's leg has the
//! `--link` profile both ways, so a boat's packet to central crosses one emulated WiFi hop.

use anyhow::Context as _;
use flotilla_netem::{HostSpec, LinkProfile, NetNs, Network, Way};
use serde_json::{json, Value};

use super::faults::{Action, HostRef};

/// Namespaces of sim runs are named `flsim<pid>x<n><host>`; a run deletes those of dead runs.
const STEM: &str = "flsim";

/// Where the hosts' traffic goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NetworkMode {
    /// Every host on this machine's loopback, no impairment.
    Loopback,
    /// Every host in its own network namespace behind the link emulator (needs root).
    Netns,
}

impl NetworkMode {
    pub fn name(self) -> &'static str {
        match self {
            NetworkMode::Loopback => "loopback",
            NetworkMode::Netns => "netns",
        }
    }
}

/// A `--link` profile name, checked when parsed.
pub fn parse_profile(name: &str) -> Result<String, String> {
    match LinkProfile::named(name) {
        Some(_) => Ok(name.to_owned()),
        None => Err(format!(
            "unknown link profile {name:?} (known: {})",
            flotilla_netem::PROFILE_NAMES.join(", ")
        )),
    }
}

/// The emulated network of a run: host 0 is central, host i the (i-1)-th boat host.
pub struct SimNetwork {
    network: Network,
    hosts: Vec<String>,
    boats_per_host: usize,
}

impl SimNetwork {
    /// One namespace per host of `hosts` (central first), the boat hosts on `profile`.
    pub fn create(
        hosts: &[String],
        profile: &str,
        boats_per_host: usize,
        seed: u64,
    ) -> anyhow::Result<Self> {
        anyhow::ensure!(
            flotilla_netem::is_root(),
            "--network netns needs root: it creates network namespaces and TUN devices"
        );
        let link = LinkProfile::named(profile)
            .with_context(|| format!("unknown link profile {profile:?}"))?;
        for stale in flotilla_netem::sweep_stale(STEM) {
            tracing::info!(namespace = stale, "deleted a dead run's network namespace");
        }
        let specs: Vec<HostSpec> = hosts
            .iter()
            .enumerate()
            .map(|(i, _)| HostSpec {
                label: if i == 0 {
                    "c".to_owned()
                } else {
                    format!("b{}", i - 1)
                },
                profile: if i == 0 { LinkProfile::ideal() } else { link },
            })
            .collect();
        let network = Network::create(STEM, &specs, seed)
            .context("cannot create the emulated network (is /dev/net/tun there?)")?;
        for index in 0..network.len() {
            if let (Some(namespace), Some(addr)) = (network.namespace(index), network.addr(index)) {
                tune_tcp(namespace, addr)?;
            }
        }
        Ok(Self {
            network,
            hosts: hosts.to_vec(),
            boats_per_host: boats_per_host.max(1),
        })
    }

    /// Host `index`'s namespace (central is 0).
    pub fn namespace(&self, index: usize) -> Option<&NetNs> {
        self.network.namespace(index)
    }

    fn leg(&self, host: HostRef) -> usize {
        match host {
            HostRef::Central => 0,
            HostRef::Boat(boat) => 1 + boat / self.boats_per_host,
        }
    }

    /// Performs a fault's cut or repair.
    pub fn apply(&self, action: Action) {
        if let Action::Cut {
            host,
            both_ways,
            cut,
        } = action
        {
            let leg = self.leg(host);
            self.network.set_cut(leg, Way::Up, cut);
            if both_ways {
                self.network.set_cut(leg, Way::Down, cut);
            }
            tracing::info!(%host, both_ways, cut, "network fault");
        }
    }

    /// What crossed each host's link: the summary's `link_stats`.
    pub fn summary(&self) -> Value {
        Value::Array(
            self.network
                .stats()
                .iter()
                .zip(&self.hosts)
                .map(|(stats, host)| json!({"host": host, "up": stats.up, "down": stats.down}))
                .collect(),
        )
    }
}

/// TCP tuned for a link of milliseconds, as a fleet's computers would be: a lost segment is sent
/// again after 20 ms rather than Linux's default minimum of 200 ms (which a lone lost segment of a
/// sparse stream always waits for), and every segment is acknowledged at once.
fn tune_tcp(namespace: &NetNs, addr: std::net::Ipv4Addr) -> anyhow::Result<()> {
    let addr = addr.to_string();
    namespace
        .ip(&[
            "route",
            "replace",
            "10.77.0.0/24",
            "dev",
            flotilla_netem::INTERFACE,
            "src",
            &addr,
            "rto_min",
            RTO_MIN,
            "quickack",
            "1",
        ])
        .with_context(|| format!("cannot tune TCP in {}", namespace.name()))
}

/// The hosts' minimum retransmission timeout.
const RTO_MIN: &str = "20ms";
