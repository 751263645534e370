//! Remote control of a running tree (`status`, `logs`, `kill`, `restart`, `down`).
//!
//! The `flotilla up` process serves requests on a Unix socket per host in the run directory
//! (`$FLOTILLA_RUN_DIR`, default `/tmp/flotilla`), and, when its manifest has a zenoh link, on the
//! zenoh queryable `flotilla/control/<host>`, so the same commands work from another host. The
//! control plane speaks JSON (one request, then reply lines): it is for people and scripts, not
//! the data plane.

#![warn(missing_docs)]

pub mod certs;
pub mod client;
pub mod clock_entry;
pub mod lock;
pub mod protocol;
pub mod run_dir;
pub mod server;
pub mod tree;

use std::path::PathBuf;

/// Where the per-host control sockets, lock files and default log directories live (checked by
/// [`run_dir::ensure`] before `up` uses it).
pub fn run_dir() -> PathBuf {
    std::env::var_os("FLOTILLA_RUN_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/tmp/flotilla"))
}

/// The control socket of `host`'s tree.
pub fn socket_path(host: &str) -> PathBuf {
    run_dir().join(format!("{host}.sock"))
}

/// The zenoh key a host's control queryable answers on.
pub fn control_key(host: &str) -> String {
    format!("flotilla/control/{host}")
}
