//! Three namespaces: a server host and a client host, each joined by a veth pair to a relay host
//! in the middle that runs the link emulator. Client traffic goes to the relay's address and the
//! relay forwards it to the server, so everything between them crosses the emulated link.

use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::process;
use std::sync::atomic::{AtomicU32, Ordering};

use super::link_emulator::{LinkProfile, Relay};
use flotilla_netem::{ip, NetNs, NetNsError};

/// The server's address inside its namespace.
pub(crate) const SERVER_ADDR: Ipv4Addr = Ipv4Addr::new(10, 77, 1, 2);
const RELAY_SERVER_SIDE: Ipv4Addr = Ipv4Addr::new(10, 77, 1, 1);
/// The relay's address as the client sees it: clients send here instead of to the server.
pub const CLIENT_FACING_RELAY: Ipv4Addr = Ipv4Addr::new(10, 77, 2, 1);
const CLIENT_ADDR: Ipv4Addr = Ipv4Addr::new(10, 77, 2, 2);

static NEXT_NETWORK: AtomicU32 = AtomicU32::new(0);

/// The three emulated hosts, each a network namespace: server, relay and client.
pub struct EmulatedHosts {
    /// The server's host.
    pub server: NetNs,
    /// The relay's host, between the other two.
    pub relay: NetNs,
    /// The client's host.
    pub client: NetNs,
}

impl EmulatedHosts {
    /// Creates the namespaces, named from this process's id so parallel runs never collide.
    pub fn create() -> Result<Self, NetNsError> {
        let tag = format!(
            "{}n{}",
            process::id(),
            NEXT_NETWORK.fetch_add(1, Ordering::Relaxed)
        );
        let server = NetNs::create(&format!("flclock{tag}srv"))?;
        let relay = NetNs::create(&format!("flclock{tag}rly"))?;
        let client = NetNs::create(&format!("flclock{tag}cli"))?;
        veth(
            &server,
            &format!("v{tag}s"),
            SERVER_ADDR,
            &relay,
            &format!("v{tag}rs"),
            RELAY_SERVER_SIDE,
        )?;
        veth(
            &client,
            &format!("v{tag}c"),
            CLIENT_ADDR,
            &relay,
            &format!("v{tag}rc"),
            CLIENT_FACING_RELAY,
        )?;
        Ok(Self {
            server,
            relay,
            client,
        })
    }

    /// A relay from `CLIENT_FACING_RELAY:listen_port` to `SERVER_ADDR:server_port` through `profile`.
    pub fn relay(
        &self,
        listen_port: u16,
        server_port: u16,
        profile: LinkProfile,
        seed: u64,
    ) -> Result<Relay, NetNsError> {
        let (client_side, server_side) = self.relay.run(|| {
            let client_side = UdpSocket::bind((CLIENT_FACING_RELAY, listen_port))?;
            let server_side = UdpSocket::bind((RELAY_SERVER_SIDE, 0))?;
            Ok::<_, std::io::Error>((client_side, server_side))
        })??;
        Ok(Relay::start(
            client_side,
            server_side,
            SocketAddr::from((SERVER_ADDR, server_port)),
            profile,
            seed,
        )?)
    }
}

fn veth(
    a: &NetNs,
    a_name: &str,
    a_addr: Ipv4Addr,
    b: &NetNs,
    b_name: &str,
    b_addr: Ipv4Addr,
) -> Result<(), NetNsError> {
    ip(&[
        "link",
        "add",
        a_name,
        "netns",
        a.name(),
        "type",
        "veth",
        "peer",
        "name",
        b_name,
        "netns",
        b.name(),
    ])?;
    for (namespace, name, addr) in [(a, a_name, a_addr), (b, b_name, b_addr)] {
        namespace.ip(&["addr", "add", &format!("{addr}/24"), "dev", name])?;
        namespace.ip(&["link", "set", name, "up"])?;
    }
    Ok(())
}
