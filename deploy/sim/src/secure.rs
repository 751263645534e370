//! `flotilla sim --secure`: the simulated fleet with mutual TLS on every zenoh link and the
//! router's default-deny access control, as a real fleet would run it.
//!
//! Fresh certificates go to the results folder's `certs` (a CA, one certificate per host whose
//! common name is the host, and an `operator` one); the manifests name them relative to
//! themselves, so `flotilla up` runs the same files. Central's manifest lists every boat's
//! (`[link] fleet`), from whose bridges its gateway derives the access control; each boat's lists
//! central's, so it accepts frames on its topics only from central.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use flotilla_gateway::access::OPERATOR;
use flotilla_runtime::manifest_file::TlsFiles;

use super::hosts::Fleet;
use flotilla_control_plane::certs;

/// Days the simulation's certificates are valid for: a run, with margin.
const DAYS: u32 = 7;
/// Where the certificates go in the results folder, and how a manifest there reaches them.
const CERTS: &str = "certs";
const FROM_MANIFESTS: &str = "../certs";

/// The file stem of boat host `host`'s manifest (central's is `central`).
pub fn boat_manifest_name(host: usize) -> String {
    format!("boat-{host}")
}

/// A fresh CA and the certificates of central (also valid for its loopback address), every boat
/// host and the operator, in `out/certs`.
pub fn issue_certificates(out: &Path, fleet: &Fleet) -> anyhow::Result<()> {
    let dir = out.join(CERTS);
    if dir.exists() {
        std::fs::remove_dir_all(&dir)
            .with_context(|| format!("cannot remove the old {}", dir.display()))?;
    }
    certs::init(&dir, DAYS)?;
    certs::issue(
        &dir,
        &fleet.central_host(),
        &[fleet.central_ip().to_string()],
        DAYS,
    )?;
    for host in 0..fleet.boat_hosts() {
        certs::issue(&dir, &fleet.boat_host(host), &[], DAYS)?;
    }
    certs::issue(&dir, OPERATOR, &[], DAYS)?;
    Ok(())
}

/// The TLS files and fleet manifests of central's `[link]`: every boat host's manifest.
pub fn central_link(fleet: &Fleet, host: &str) -> Option<(TlsFiles, Vec<PathBuf>)> {
    let boats: Vec<PathBuf> = (0..fleet.boat_hosts())
        .map(|h| format!("{}.toml", boat_manifest_name(h)).into())
        .collect();
    link(fleet, host, boats)
}

/// The TLS files and fleet manifests of a boat host's `[link]`: central's manifest.
pub fn boat_link(fleet: &Fleet, host: &str) -> Option<(TlsFiles, Vec<PathBuf>)> {
    link(fleet, host, vec!["central.toml".into()])
}

fn link(fleet: &Fleet, host: &str, others: Vec<PathBuf>) -> Option<(TlsFiles, Vec<PathBuf>)> {
    if !fleet.secure {
        return None;
    }
    let file = |name: &str| Path::new(FROM_MANIFESTS).join(name);
    let tls = TlsFiles {
        ca: file("ca.crt"),
        cert: file(&format!("{host}.crt")),
        key: file(&format!("{host}.key")),
    };
    Some((tls, others))
}
