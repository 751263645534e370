//! The command side of the control plane: find the tree, send a request, read replies.

use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::UnixStream;
use std::path::PathBuf;
use std::time::Duration;

use flotilla_transports::remote::{LinkConfig, OpenSessionError, RemoteSession};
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
    /// The certificates to dial a secured fleet with.
    #[command(flatten)]
    pub tls: crate::certs::Identity,
}

/// Why a request did not reach its tree, or its replies did not come back.
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// Nothing listens on the host's control socket.
    #[error("no tree answers on {} (is `flotilla up` running?)", path.display())]
    NoSocket {
        /// The socket.
        path: PathBuf,
        /// Why the connection failed.
        #[source]
        source: std::io::Error,
    },
    /// The process behind the socket could not be identified.
    #[error("cannot identify the process behind {}", path.display())]
    UnknownPeer {
        /// The socket.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The socket is served by another user: it may not pose as the tree.
    #[error("{} is served by uid {server}, neither this user (uid {me}) nor root; not trusting it", path.display())]
    Untrusted {
        /// The socket.
        path: PathBuf,
        /// The serving process's user.
        server: u32,
        /// This process's user.
        me: u32,
    },
    /// Writing the request or reading a reply on the local socket failed.
    #[error("control socket: {0}")]
    Io(#[from] std::io::Error),
    /// The request could not be encoded, or a reply decoded.
    #[error("malformed reply")]
    Malformed(#[from] serde_json::Error),
    /// No tree runs on this computer and no host was named.
    #[error("no tree is running on this computer (start one with `flotilla up MANIFEST`, or name a remote one with --host)")]
    NoTree,
    /// Several trees run here and none was named.
    #[error("several trees are running here ({0}); choose one with --host")]
    SeveralTrees(String),
    /// The host is not local and the zenoh endpoint does not answer.
    #[error("host {host} has no control socket here and {connect} does not answer")]
    Unreachable {
        /// The host asked for.
        host: String,
        /// The endpoint dialled.
        connect: String,
        /// Why the session did not open.
        #[source]
        source: OpenSessionError,
    },
    /// The zenoh query could not be sent.
    #[error("control query to {host} failed: {reason}")]
    Query {
        /// The host asked.
        host: String,
        /// What zenoh said.
        reason: String,
    },
    /// The host's control queryable answered with an error.
    #[error("host {host} answered with an error: {payload}")]
    Refused {
        /// The host asked.
        host: String,
        /// The error payload, as bytes.
        payload: String,
    },
    /// No answer came back through the endpoint.
    #[error("host {host} did not answer through {connect} (is its tree up and linked?)")]
    NoAnswer {
        /// The host asked.
        host: String,
        /// The endpoint dialled.
        connect: String,
    },
}

/// Sends `request` and hands every reply to `each` until the server closes; `each`'s error ends
/// the exchange and is returned.
pub fn request<E: From<RequestError>>(
    target: &Target,
    request: &Request,
    mut each: impl FnMut(Reply) -> Result<(), E>,
) -> Result<(), E> {
    match local_host(target)? {
        Some(host) => {
            let path = super::socket_path(&host);
            let stream = UnixStream::connect(&path).map_err(|source| RequestError::NoSocket {
                path: path.clone(),
                source,
            })?;
            // Whoever could plant a socket here must not pose as the tree: it is run by this
            // user or by root.
            let server = rustix::net::sockopt::socket_peercred(&stream)
                .map_err(|errno| RequestError::UnknownPeer {
                    path: path.clone(),
                    source: errno.into(),
                })?
                .uid
                .as_raw();
            let me = rustix::process::geteuid().as_raw();
            if !super::server::caller_allowed(server, me) && me != 0 {
                return Err(RequestError::Untrusted { path, server, me }.into());
            }
            let mut line = serde_json::to_string(request).map_err(RequestError::from)?;
            line.push('\n');
            (&stream)
                .write_all(line.as_bytes())
                .map_err(RequestError::from)?;
            for line in BufReader::new(stream).lines() {
                let line = line.map_err(RequestError::from)?;
                each(serde_json::from_str(&line).map_err(RequestError::from)?)?;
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
fn local_host(target: &Target) -> Result<Option<String>, RequestError> {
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
        0 => Err(RequestError::NoTree),
        1 => Ok(hosts.pop()),
        _ => Err(RequestError::SeveralTrees(hosts.join(", "))),
    }
}

fn remote_request(target: &Target, host: &str, request: &Request) -> Result<Reply, RequestError> {
    let connect = &target.connect;
    let link = LinkConfig::client(vec![connect.to_owned()], target.tls.link_tls());
    let session = RemoteSession::open_within(&link, Duration::from_secs(3)).map_err(|source| {
        RequestError::Unreachable {
            host: host.to_owned(),
            connect: connect.clone(),
            source,
        }
    })?;
    let replies = session
        .zenoh()
        .get(super::control_key(host))
        .payload(serde_json::to_vec(request)?)
        .timeout(Duration::from_secs(5))
        .wait()
        .map_err(|e| RequestError::Query {
            host: host.to_owned(),
            reason: e.to_string(),
        })?;
    match replies.recv() {
        Ok(reply) => match reply.result() {
            Ok(sample) => Ok(serde_json::from_slice(&sample.payload().to_bytes())?),
            Err(e) => Err(RequestError::Refused {
                host: host.to_owned(),
                payload: format!("{:?}", e.payload().to_bytes()),
            }),
        },
        Err(_) => Err(RequestError::NoAnswer {
            host: host.to_owned(),
            connect: connect.clone(),
        }),
    }
}
