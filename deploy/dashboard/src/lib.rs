//! `flotilla dashboard` and `flotilla sim --dashboard ADDR`: a live web page of the fleet and its
//! JSON API, fed from every host's telemetry (the supervisor's tree reports, the actors' own topic
//! statistics and logs) over the host's iceoryx2 deployment or, for hosts elsewhere, over zenoh.

#![warn(missing_docs)]

pub mod chrome_trace;
mod collect;
pub mod discover;
pub mod model;
mod remote;
mod server;
pub mod stats_watch;
pub mod top;
pub mod topic;

use std::io::Write;
use std::net::SocketAddr;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::Context as _;
use flotilla_supervisor::SupervisorHandle;

pub use collect::{CollectError, Collector, Role};
use flotilla_control_plane::server::{HostIdentity, LocalControl};
use model::Fleet;
pub use server::{Server, ServerError};

/// Where the dashboard listens unless told otherwise.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";

/// How often `flotilla dashboard` looks for trees started since.
const DISCOVER_EVERY: Duration = Duration::from_secs(3);

/// `flotilla dashboard`'s options.
#[derive(clap::Args)]
pub struct Args {
    /// The address to serve the page and its API on (`HOST:PORT`; port 0 picks a free one).
    #[arg(long, default_value = DEFAULT_ADDR, value_parser = parse_addr)]
    pub listen: SocketAddr,
    /// A zenoh endpoint (the central computer's router) to read the telemetry of hosts that
    /// are not on this computer, as their gateways bridge it out.
    #[arg(long)]
    pub connect: Option<String>,
    /// The certificates to dial a secured fleet's router with.
    #[command(flatten)]
    pub tls: flotilla_control_plane::certs::Identity,
}

/// A listen address, with a clear error for anything else.
pub fn parse_addr(text: &str) -> Result<SocketAddr, String> {
    text.parse().map_err(|_| {
        format!("{text:?} is not an address to listen on: give HOST:PORT, e.g. 127.0.0.1:8080")
    })
}

/// Runs `flotilla dashboard` until Ctrl-C or SIGTERM; the address it serves on goes to `out`.
pub fn run(args: Args, out: &mut dyn Write) -> anyhow::Result<ExitCode> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, stop.clone()).context("cannot handle signals")?;
    }
    let fleet = Arc::new(Mutex::new(Fleet::new()));
    let server = Server::start(args.listen, fleet.clone())?;
    writeln!(out, "dashboard on http://{}/", server.addr())?;
    out.flush()?;
    let _remote = match &args.connect {
        Some(endpoint) => Some(remote::RemoteCollector::start(
            fleet.clone(),
            endpoint,
            args.tls.link_tls(),
        )?),
        None => None,
    };
    let mut collectors: std::collections::BTreeMap<String, Collector> = Default::default();
    while !stop.load(Ordering::Relaxed) {
        for (host, prefix) in discover::local_trees() {
            if collectors.contains_key(&host) {
                continue;
            }
            match Collector::start(fleet.clone(), &host, &prefix, Role::Central) {
                Ok(collector) => {
                    tracing::info!(host, prefix, "reading the host's telemetry");
                    collectors.insert(host, collector);
                }
                Err(e) => {
                    let error = flotilla_runtime::error_chain(&e);
                    tracing::warn!(host, %error, "cannot read the host's telemetry")
                }
            }
        }
        let mut waited = Duration::ZERO;
        while waited < DISCOVER_EVERY && !stop.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(100));
            waited += Duration::from_millis(100);
        }
    }
    drop(collectors);
    drop(server);
    Ok(ExitCode::SUCCESS)
}

/// Why a simulation's dashboard did not start.
#[derive(Debug, thiserror::Error)]
pub enum SimDashboardError {
    /// A host's telemetry cannot be read.
    #[error("cannot read the telemetry of host {host}")]
    Collector {
        /// The host.
        host: String,
        /// Why.
        #[source]
        source: CollectError,
    },
    /// The page's server did not start.
    #[error(transparent)]
    Server(#[from] ServerError),
}

/// One simulated host, as the launcher hands it to the dashboard.
pub struct SimHost {
    /// The host's name.
    pub host: String,
    /// Its iceoryx2 prefix.
    pub prefix: String,
    /// Its tree, for the control socket `flotilla kill --host` reaches.
    pub tree: SupervisorHandle,
}

/// The dashboard of a `flotilla sim` run: the server, a collector per host and a control socket
/// per host (so `flotilla kill --host H ACTOR` works on the run). Everything stops on drop.
pub struct SimDashboard {
    _controls: Vec<LocalControl>,
    _collectors: Vec<Collector>,
    server: Server,
}

impl SimDashboard {
    /// Serves the run on `addr`: `central` is the host whose pool truth and poses the map shows,
    /// `pool` the walls `[min_x, min_y, max_x, max_y]`, `sites` the structure's dock sites.
    pub fn start(
        addr: SocketAddr,
        hosts: Vec<SimHost>,
        central: &str,
        pool: [f64; 4],
        sites: Vec<(f64, f64)>,
    ) -> Result<Self, SimDashboardError> {
        let fleet = Arc::new(Mutex::new(Fleet::new()));
        if let Ok(mut fleet) = fleet.lock() {
            fleet.set_map(pool, sites);
        }
        let mut collectors = Vec::with_capacity(hosts.len());
        let mut controls = Vec::new();
        let run_dir = flotilla_control_plane::run_dir();
        let run_dir_ok = match flotilla_control_plane::run_dir::ensure(&run_dir) {
            Ok(()) => true,
            Err(e) => {
                tracing::warn!(error = %e, "no control sockets for the run's hosts");
                false
            }
        };
        for host in hosts {
            let role = if host.host == central {
                Role::Central
            } else {
                Role::Host
            };
            let collector = Collector::start(fleet.clone(), &host.host, &host.prefix, role)
                .map_err(|source| SimDashboardError::Collector {
                    host: host.host.clone(),
                    source,
                })?;
            collectors.push(collector);
            if run_dir_ok {
                let identity = HostIdentity {
                    host: host.host.clone(),
                    prefix: host.prefix.clone(),
                    stiffness: Some(flotilla_stiffness::send::send_command),
                };
                match LocalControl::serve(
                    flotilla_control_plane::socket_path(&host.host),
                    host.tree,
                    identity,
                ) {
                    Ok(control) => controls.push(control),
                    Err(e) => tracing::warn!(host = host.host, error = %e, "no control socket"),
                }
            }
        }
        let server = Server::start(addr, fleet)?;
        Ok(Self {
            _controls: controls,
            _collectors: collectors,
            server,
        })
    }

    /// The address the page is served on.
    pub fn addr(&self) -> SocketAddr {
        self.server.addr()
    }
}
