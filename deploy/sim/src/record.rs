//! `flotilla sim --record FILE`, `--foxglove ADDR` and `--blackbox S`: the recorder, the live
//! Foxglove server and (on every host) the black box as supervised actors; the first two on the
//! central host, where the pool, cameras, localizer, coordinator and
//! distributor publish and every boat's actuation arrives, so they read those topics from shared
//! memory like any other actor.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use super::scenario::ActorLine;

/// `p`, absolute: actors run in run directories of their own.
fn absolute(p: &Path) -> anyhow::Result<PathBuf> {
    Ok(if p.is_absolute() {
        p.to_owned()
    } else {
        std::env::current_dir()
            .context("cannot find the working directory")?
            .join(p)
    })
}

/// The central child that records the run into `file`, with the run's manifests in `out`.
pub fn recorder_line(file: &Path, out: &Path) -> anyhow::Result<ActorLine> {
    let absolute = |p: &Path| absolute(p).map(|p| p.display().to_string());
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    Ok(ActorLine {
        name: "recorder".into(),
        kind: "recorder".into(),
        args: vec![
            "--out".into(),
            absolute(file)?,
            "--manifests-dir".into(),
            absolute(&out.join("manifests"))?,
        ],
    })
}

/// The folder black boxes write into, `OUT/blackbox`, made and absolute.
pub fn blackbox_dir(out: &Path) -> anyhow::Result<PathBuf> {
    let dir = absolute(&out.join("blackbox"))?;
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    Ok(dir)
}

/// The arguments of host `host`'s `blackbox` recorder: its last `seconds`, written into `dir`
/// (an absolute folder) as `HOST.mcap`, then numbered beside it.
pub fn blackbox_args(seconds: f64, dir: &Path, host: &str) -> Vec<String> {
    vec![
        "--blackbox".into(),
        seconds.to_string(),
        "--out".into(),
        dir.join(format!("{host}.mcap")).display().to_string(),
    ]
}

/// The central child that serves the run to Foxglove on `addr`.
pub fn foxglove_line(addr: std::net::SocketAddr) -> anyhow::Result<ActorLine> {
    // The sim says where to connect before the actor binds, so the port must be known.
    anyhow::ensure!(
        addr.port() != 0,
        "--foxglove {addr}: name a port (Foxglove's default is 8765)"
    );
    Ok(ActorLine {
        name: "foxglove".into(),
        kind: "foxglove".into(),
        args: vec!["--listen".into(), addr.to_string()],
    })
}
