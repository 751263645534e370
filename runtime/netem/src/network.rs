//! An emulated network of hosts: one network namespace per host, each with a TUN device and an
//! address in 10.77.0.0/24, all joined by a [`Hub`]. Everything it made is removed on drop.

use std::net::Ipv4Addr;
use std::sync::atomic::{AtomicU32, Ordering};

use crate::hub::{Hub, Leg, LegStats, Way};
use crate::impairment::LinkProfile;
use crate::netns::{NetNs, NetNsError};
use crate::tun::Tun;

/// The interface every host reaches the others through (names are per namespace).
pub const INTERFACE: &str = "flnet0";
/// At most this many hosts: one /24, less the network and broadcast addresses.
pub const MAX_HOSTS: usize = 253;

static NEXT_NETWORK: AtomicU32 = AtomicU32::new(0);

/// Why a network could not be made.
#[derive(Debug, thiserror::Error)]
pub enum NetworkError {
    /// A namespace or address could not be made.
    #[error(transparent)]
    Namespace(#[from] NetNsError),
    /// A TUN device or the hub's thread could not be made.
    #[error("{what}: {source}")]
    Io {
        /// What was being made.
        what: String,
        /// Why it failed.
        source: std::io::Error,
    },
    /// More hosts than addresses.
    #[error("{0} hosts: an emulated network holds at most {MAX_HOSTS}")]
    TooManyHosts(usize),
}

/// One host of a network, as the caller describes it.
#[derive(Clone, Debug)]
pub struct HostSpec {
    /// A short label, part of the namespace's name (ASCII letters and digits).
    pub label: String,
    /// What its link to the hub does to packets.
    pub profile: LinkProfile,
}

/// A running emulated network.
pub struct Network {
    // The hub first: it holds the TUN devices, which must close before their namespaces go.
    hub: Hub,
    hosts: Vec<(NetNs, Ipv4Addr)>,
}

/// The address of host `index` (0-based): 10.77.0.(index + 1).
pub fn address(index: usize) -> Ipv4Addr {
    Ipv4Addr::new(10, 77, 0, (index + 1).min(254) as u8)
}

impl Network {
    /// Creates one namespace per host, named `<stem><pid>x<n><label>` (so [`crate::sweep_stale`]
    /// with the same stem finds those of a process that died), and starts the hub.
    pub fn create(stem: &str, hosts: &[HostSpec], seed: u64) -> Result<Self, NetworkError> {
        if hosts.len() > MAX_HOSTS {
            return Err(NetworkError::TooManyHosts(hosts.len()));
        }
        let run = format!(
            "{stem}{}x{}",
            std::process::id(),
            NEXT_NETWORK.fetch_add(1, Ordering::Relaxed)
        );
        // Namespaces made so far are deleted by their drop if a later step fails.
        let mut made: Vec<(NetNs, Ipv4Addr)> = Vec::with_capacity(hosts.len());
        let mut legs = Vec::with_capacity(hosts.len());
        for (index, host) in hosts.iter().enumerate() {
            let namespace = NetNs::create(&format!("{run}{}", host.label))?;
            let tun = namespace
                .run(|| Tun::create(INTERFACE))?
                .map_err(|source| NetworkError::Io {
                    what: format!("creating {INTERFACE} in {}", namespace.name()),
                    source,
                })?;
            let addr = address(index);
            namespace.ip(&["addr", "add", &format!("{addr}/24"), "dev", INTERFACE])?;
            namespace.ip(&["link", "set", INTERFACE, "up"])?;
            legs.push(Leg {
                tun,
                addr,
                profile: host.profile,
            });
            made.push((namespace, addr));
        }
        let hub = Hub::start(legs, seed).map_err(|source| NetworkError::Io {
            what: "starting the network hub".into(),
            source,
        })?;
        Ok(Self { hub, hosts: made })
    }

    /// Host `index`'s namespace.
    pub fn namespace(&self, index: usize) -> Option<&NetNs> {
        self.hosts.get(index).map(|(namespace, _)| namespace)
    }

    /// Host `index`'s address.
    pub fn addr(&self, index: usize) -> Option<Ipv4Addr> {
        self.hosts.get(index).map(|(_, addr)| *addr)
    }

    /// How many hosts.
    pub fn len(&self) -> usize {
        self.hosts.len()
    }

    /// Whether it has no hosts.
    pub fn is_empty(&self) -> bool {
        self.hosts.is_empty()
    }

    /// Cuts or restores one direction of host `index`'s link.
    pub fn set_cut(&self, index: usize, way: Way, cut: bool) {
        self.hub.set_cut(index, way, cut);
    }

    /// Every host's link counters.
    pub fn stats(&self) -> Vec<LegStats> {
        self.hub.stats()
    }
}
