//! The command side of the control plane: find the tree, send a request, read replies.

use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::UnixStream;
use std::time::Duration;

use anyhow::{bail, Context as _};
use flotilla_transports::remote::{LinkConfig, RemoteSession};
use zenoh::Wait;

use super::protocol::{Reply, Request};

/// Which tree a command talks to.
#[derive(Debug, Clone, clap::Args)]
pub struct Target {
    /// The host whose tree to control; without it, the one tree running on this computer.
    #[arg(long)]
    pub host: Option<String>,
    /// zenoh endpoint to reach a host that does not run on this computer.
    #[arg(long, env = "FLOTILLA_CONNECT", default_value = "tcp/127.0.0.1:7447")]
    pub connect: String,
    #[command(flatten)]
    pub tls: crate::commands::certs::Identity,
}

/// Sends `request` and hands every reply to `each` until the server closes.
pub fn request(
    target: &Target,
    request: &Request,
    mut each: impl FnMut(Reply) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    match local_host(target)? {
        Some(host) => {
            let path = super::socket_path(&host);
            let mut stream = UnixStream::connect(&path).with_context(|| {
                format!(
                    "no tree answers on {} (is `flotilla up` running?)",
                    path.display()
                )
            })?;
            // Whoever could plant a socket here must not pose as the tree: it is run by this
            // user or by root.
            let server = rustix::net::sockopt::socket_peercred(&stream)
                .with_context(|| format!("cannot identify the process behind {}", path.display()))?
                .uid
                .as_raw();
            let me = rustix::process::geteuid().as_raw();
            if !super::server::caller_allowed(server, me) && me != 0 {
                bail!("{} is served by uid {server}, neither this user (uid {me}) nor root; not trusting it", path.display());
            }
            let mut line = serde_json::to_string(request)?;
            line.push('\n');
            stream.write_all(line.as_bytes())?;
            for line in BufReader::new(stream).lines() {
                each(serde_json::from_str(&line?).context("malformed reply")?)?;
            }
            Ok(())
        }
        None => {
            let host = target.host.as_deref().unwrap_or_default();
            each(remote_request(target, host, request)?)
        }
    }
}

/// The host to reach on a local socket, or `None` to go over zenoh.
fn local_host(target: &Target) -> anyhow::Result<Option<String>> {
    if let Some(host) = &target.host {
        return Ok(super::socket_path(host).exists().then(|| host.clone()));
    }
    let mut hosts: Vec<String> = std::fs::read_dir(super::run_dir())
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".sock"))
                .map(str::to_owned)
        })
        .filter(|host| UnixStream::connect(super::socket_path(host)).is_ok())
        .collect();
    hosts.sort();
    match hosts.len() {
        0 => bail!("no tree is running on this computer (start one with `flotilla up MANIFEST`, or name a remote one with --host)"),
        1 => Ok(hosts.pop()),
        _ => bail!("several trees are running here ({}); choose one with --host", hosts.join(", ")),
    }
}

fn remote_request(target: &Target, host: &str, request: &Request) -> anyhow::Result<Reply> {
    let connect = &target.connect;
    let link = LinkConfig::client(vec![connect.to_owned()], target.tls.link_tls());
    let session = RemoteSession::open_within(&link, Duration::from_secs(3)).with_context(|| {
        format!("host {host} has no control socket here and {connect} does not answer")
    })?;
    let replies = session
        .zenoh()
        .get(super::control_key(host))
        .payload(serde_json::to_vec(request)?)
        .timeout(Duration::from_secs(5))
        .wait()
        .map_err(|e| anyhow::anyhow!("control query to {host} failed: {e}"))?;
    match replies.recv() {
        Ok(reply) => {
            match reply.result() {
                Ok(sample) => Ok(serde_json::from_slice(&sample.payload().to_bytes())
                    .context("malformed reply")?),
                Err(e) => bail!(
                    "host {host} answered with an error: {:?}",
                    e.payload().to_bytes()
                ),
            }
        }
        Err(_) => {
            bail!("host {host} did not answer through {connect} (is its tree up and linked?)")
        }
    }
}
