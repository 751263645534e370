//! Across hosts: a zenoh session with multicast scouting off and endpoints given explicitly, so a
//! boat dials the central computer and nothing else.
//!
//! With [`LinkTls`] every link is zenoh's TLS transport with mutual authentication: the router
//! demands a certificate from the fleet's CA of every peer, peers verify the router against the
//! same CA (and its name against the endpoint's address), and no other link protocol is enabled.
//! A router may also enforce an [`AccessPolicy`](crate::access::AccessPolicy) keyed by the
//! certificates' common names.

use std::path::PathBuf;
use std::time::Duration;

use zenoh::handlers::FifoChannelHandler;
pub use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher as ZenohPublisher, Subscriber as ZenohSubscriber};
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

use crate::access::AccessPolicy;
use crate::link_class::{LinkClass, BLOCK_BEFORE_CLOSE_US};

/// How a host takes part in the zenoh network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LinkRole {
    /// The central computer: listens and routes between the hosts that dial it.
    Router,
    /// A boat or camera laptop: dials the central computer only.
    Client,
    /// A host that only talks to the peers it lists (tests, tools).
    Peer,
}

impl LinkRole {
    fn zenoh_mode(self) -> &'static str {
        match self {
            LinkRole::Router => "router",
            LinkRole::Client => "client",
            LinkRole::Peer => "peer",
        }
    }
}

/// How a host reaches the others: its role and endpoints (`tcp/<ip>:<port>`, `tls/...`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkConfig {
    /// How the host takes part in the zenoh network.
    pub role: LinkRole,
    /// Endpoints the host listens on.
    pub listen: Vec<String>,
    /// Endpoints the host dials.
    pub connect: Vec<String>,
    /// Mutual TLS: when set, every endpoint must be `tls/...`.
    pub tls: Option<LinkTls>,
}

impl LinkConfig {
    /// A client that dials `connect`, with the given certificates if any.
    pub fn client(connect: Vec<String>, tls: Option<LinkTls>) -> Self {
        Self {
            role: LinkRole::Client,
            listen: Vec::new(),
            connect,
            tls,
        }
    }
}

/// The PEM files of a host's TLS identity.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkTls {
    /// The fleet CA's certificate: the only issuer accepted for the other side.
    pub ca: PathBuf,
    /// This host's certificate (its common name is the host's name) ...
    pub cert: PathBuf,
    /// ... and its private key.
    pub key: PathBuf,
}

/// The link protocol that carries TLS, as an endpoint prefix.
pub const TLS_SCHEME: &str = "tls/";

/// Why a zenoh session cannot be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenSessionError {
    /// A setting could not be put into zenoh's configuration.
    #[error("invalid zenoh setting {key}: {reason}")]
    Config {
        /// The configuration key.
        key: &'static str,
        /// Why it was refused.
        reason: String,
    },
    /// zenoh could not open the session.
    #[error("cannot open zenoh session (listen {listen:?}, connect {connect:?}): {reason}")]
    Open {
        /// Endpoints the host was to listen on.
        listen: Vec<String>,
        /// Endpoints the host was to dial.
        connect: Vec<String>,
        /// What zenoh said.
        reason: String,
    },
}

/// A zenoh operation on a key failed.
#[derive(Debug, thiserror::Error)]
#[error("zenoh {what} on {key:?} failed: {reason}")]
pub struct RemoteError {
    /// The operation (publisher, subscriber, put, receive, liveliness token or query).
    pub what: &'static str,
    /// The key it was on.
    pub key: String,
    /// What zenoh said.
    pub reason: String,
}

impl RemoteError {
    fn new(what: &'static str, key: &str, reason: impl std::fmt::Display) -> Self {
        Self {
            what,
            key: key.to_owned(),
            reason: reason.to_string(),
        }
    }
}

/// One host's zenoh session.
#[derive(Clone)]
pub struct RemoteSession {
    session: Session,
}

impl RemoteSession {
    /// A host's long-lived session: a client keeps dialling until its router is there.
    pub fn open(link: &LinkConfig) -> Result<Self, OpenSessionError> {
        Self::open_with(link, None, None)
    }

    /// A short-lived session (a CLI command): fails when the endpoints do not answer in `timeout`.
    pub fn open_within(link: &LinkConfig, timeout: Duration) -> Result<Self, OpenSessionError> {
        Self::open_with(link, Some(timeout), None)
    }

    /// A router's long-lived session that refuses whatever `access` does not grant. Access is
    /// keyed by certificate names, so it needs `link.tls`.
    pub fn open_guarded(
        link: &LinkConfig,
        access: &AccessPolicy,
    ) -> Result<Self, OpenSessionError> {
        if link.tls.is_none() {
            return Err(OpenSessionError::Config {
                key: "access_control",
                reason: "access control names peers by their certificates: the link needs tls"
                    .into(),
            });
        }
        Self::open_with(link, None, Some(access))
    }

    fn open_with(
        link: &LinkConfig,
        timeout: Option<Duration>,
        access: Option<&AccessPolicy>,
    ) -> Result<Self, OpenSessionError> {
        let mut config = zenoh::Config::default();
        let json = |v: &[String]| serde_json_array(v);
        let settings: [(&'static str, String); 7] = [
            ("mode", format!("\"{}\"", link.role.zenoh_mode())),
            ("scouting/multicast/enabled", "false".into()),
            // Gossip would let clients learn of and dial each other; boats dial the centre only.
            ("scouting/gossip/enabled", "false".into()),
            ("listen/endpoints", json(&link.listen)),
            ("connect/endpoints", json(&link.connect)),
            // A boat that starts before the central computer keeps dialling instead of failing.
            (
                "connect/timeout_ms",
                match timeout {
                    Some(timeout) => timeout.as_millis().to_string(),
                    None if link.role == LinkRole::Client => "-1".into(),
                    None => "0".into(),
                },
            ),
            (
                "transport/link/tx/queue/congestion_control/block/wait_before_close",
                BLOCK_BEFORE_CLOSE_US.to_string(),
            ),
        ];
        for (key, value) in settings {
            config
                .insert_json5(key, &value)
                .map_err(|e| OpenSessionError::Config {
                    key,
                    reason: e.to_string(),
                })?;
        }
        if link.role == LinkRole::Client {
            let exit_on_failure = if timeout.is_some() { "true" } else { "false" };
            config
                .insert_json5("connect/exit_on_failure", exit_on_failure)
                .map_err(|e| OpenSessionError::Config {
                    key: "connect/exit_on_failure",
                    reason: e.to_string(),
                })?;
        }
        if let Some(tls) = &link.tls {
            for (key, value) in tls_settings(link, tls)? {
                config
                    .insert_json5(key, &value)
                    .map_err(|e| OpenSessionError::Config {
                        key,
                        reason: e.to_string(),
                    })?;
            }
        } else if let Some(endpoint) = link
            .listen
            .iter()
            .chain(&link.connect)
            .find(|e| e.starts_with(TLS_SCHEME))
        {
            return Err(OpenSessionError::Config {
                key: "endpoints",
                reason: format!("{endpoint} is a TLS endpoint but the link has no certificates"),
            });
        }
        if let Some(access) = access {
            config
                .insert_json5("access_control", &access.to_zenoh_json())
                .map_err(|e| OpenSessionError::Config {
                    key: "access_control",
                    reason: e.to_string(),
                })?;
        }
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| OpenSessionError::Open {
                listen: link.listen.clone(),
                connect: link.connect.clone(),
                reason: e.to_string(),
            })?;
        Ok(Self { session })
    }

    /// Declares a publisher on `key` for state (dropped when the link is congested).
    pub fn publisher(&self, key: &str) -> Result<RemotePublisher, RemoteError> {
        self.publisher_for(key, LinkClass::State)
    }

    /// Declares a publisher on `key` with the congestion control and priority of `class`.
    pub fn publisher_for(
        &self,
        key: &str,
        class: LinkClass,
    ) -> Result<RemotePublisher, RemoteError> {
        let publisher = self
            .session
            .declare_publisher(key.to_owned())
            .congestion_control(class.congestion_control())
            .priority(class.priority())
            .express(class.express())
            .wait()
            .map_err(|e| RemoteError::new("publisher", key, e))?;
        Ok(RemotePublisher {
            key: key.to_owned(),
            publisher,
            port: crate::stats::publisher_id(),
            seq: std::cell::Cell::new(0),
        })
    }

    /// Declares a subscriber to `key` (a key expression; wildcards match many keys).
    pub fn subscriber(&self, key: &str) -> Result<RemoteSubscriber, RemoteError> {
        let subscriber = self
            .session
            .declare_subscriber(key.to_owned())
            .wait()
            .map_err(|e| RemoteError::new("subscriber", key, e))?;
        Ok(RemoteSubscriber {
            key: key.to_owned(),
            subscriber,
        })
    }

    /// Announces that `key` (a host or an actor) is alive for as long as the token is held.
    pub fn liveliness_token(&self, key: &str) -> Result<LivelinessToken, RemoteError> {
        self.session
            .liveliness()
            .declare_token(key.to_owned())
            .wait()
            .map_err(|e| RemoteError::new("liveliness token", key, e))
    }

    /// The keys of the live tokens matching `pattern`.
    pub fn alive(&self, pattern: &str, timeout: Duration) -> Result<Vec<String>, RemoteError> {
        let replies = self
            .session
            .liveliness()
            .get(pattern.to_owned())
            .timeout(timeout)
            .wait()
            .map_err(|e| RemoteError::new("liveliness query", pattern, e))?;
        let mut keys = Vec::new();
        while let Ok(reply) = replies.recv() {
            if let Ok(sample) = reply.result() {
                keys.push(sample.key_expr().as_str().to_owned());
            }
        }
        keys.sort();
        Ok(keys)
    }

    /// The session itself, for request-reply (queryables) that the control plane builds on.
    pub fn zenoh(&self) -> &Session {
        &self.session
    }
}

/// zenoh's TLS settings for `link`: TLS the only protocol, client certificates required by a
/// listener, the server's name checked by a dialler.
fn tls_settings(
    link: &LinkConfig,
    tls: &LinkTls,
) -> Result<Vec<(&'static str, String)>, OpenSessionError> {
    if let Some(endpoint) = link
        .listen
        .iter()
        .chain(&link.connect)
        .find(|e| !e.starts_with(TLS_SCHEME))
    {
        return Err(OpenSessionError::Config {
            key: "endpoints",
            reason: format!("{endpoint} is not a TLS endpoint (`{TLS_SCHEME}<ip>:<port>`), and a link with certificates accepts no other"),
        });
    }
    for (what, path) in [
        ("CA certificate", &tls.ca),
        ("certificate", &tls.cert),
        ("key", &tls.key),
    ] {
        if !path.is_file() {
            return Err(OpenSessionError::Config {
                key: "transport/link/tls",
                reason: format!("{what} {} is not a readable file", path.display()),
            });
        }
    }
    let path = |p: &PathBuf| serde_json::Value::String(p.display().to_string()).to_string();
    Ok(vec![
        ("transport/link/protocols", "[\"tls\"]".into()),
        ("transport/link/tls/root_ca_certificate", path(&tls.ca)),
        ("transport/link/tls/enable_mtls", "true".into()),
        ("transport/link/tls/verify_name_on_connect", "true".into()),
        // A certificate that expires while connected ends the link rather than outliving itself.
        ("transport/link/tls/close_link_on_expiration", "true".into()),
        ("transport/link/tls/listen_certificate", path(&tls.cert)),
        ("transport/link/tls/listen_private_key", path(&tls.key)),
        ("transport/link/tls/connect_certificate", path(&tls.cert)),
        ("transport/link/tls/connect_private_key", path(&tls.key)),
    ])
}

fn serde_json_array(values: &[String]) -> String {
    let quoted: Vec<String> = values.iter().map(|v| format!("{v:?}")).collect();
    format!("[{}]", quoted.join(","))
}

/// Puts byte messages on one zenoh key.
pub struct RemotePublisher {
    key: String,
    publisher: ZenohPublisher<'static>,
    /// This publisher's id and count of traced puts, for the trace events either side.
    port: u64,
    seq: std::cell::Cell<u64>,
}

impl RemotePublisher {
    /// Puts `bytes` on the key. Under a current trace (see [`crate::trace`]) the put carries it
    /// in a zenoh attachment, so the trace crosses hosts; an untraced put has no attachment.
    pub fn put(&self, bytes: &[u8]) -> Result<(), RemoteError> {
        let (trace, hops) = crate::trace::outgoing();
        let put = self.publisher.put(bytes.to_vec());
        if trace == 0 {
            return put
                .wait()
                .map_err(|e| RemoteError::new("put", &self.key, e));
        }
        let seq = self.seq.get() + 1;
        self.seq.set(seq);
        let sent_ns = crate::trace::unix_ns();
        let attachment = TraceAttachment {
            trace,
            hops,
            port: self.port,
            seq,
        };
        put.attachment(attachment.encode().to_vec())
            .wait()
            .map_err(|e| RemoteError::new("put", &self.key, e))?;
        crate::trace::sent(&self.key, trace, self.port, seq, sent_ns);
        Ok(())
    }

    /// The key it puts on.
    pub fn key(&self) -> &str {
        &self.key
    }
}

/// The trace a put carries across hosts, in its zenoh attachment: trace id, hops, the putting
/// port's id and its count of traced puts (little-endian, 28 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct TraceAttachment {
    trace: u64,
    hops: u32,
    port: u64,
    seq: u64,
}

impl TraceAttachment {
    const LEN: usize = 28;

    fn encode(&self) -> [u8; Self::LEN] {
        let mut bytes = [0; Self::LEN];
        bytes[0..8].copy_from_slice(&self.trace.to_le_bytes());
        bytes[8..12].copy_from_slice(&self.hops.to_le_bytes());
        bytes[12..20].copy_from_slice(&self.port.to_le_bytes());
        bytes[20..28].copy_from_slice(&self.seq.to_le_bytes());
        bytes
    }

    /// The attachment in `bytes`; anything else (another sender's attachment) is none.
    fn decode(bytes: &[u8]) -> Option<Self> {
        let bytes: &[u8; Self::LEN] = bytes.try_into().ok()?;
        let u64_at = |at: usize| {
            let mut word = [0; 8];
            word.copy_from_slice(&bytes[at..at + 8]);
            u64::from_le_bytes(word)
        };
        let hops = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        Some(Self {
            trace: u64_at(0),
            hops,
            port: u64_at(12),
            seq: u64_at(20),
        })
    }
}

/// Takes on the trace a received sample carries, or clears the current one: the receivers of a
/// remote subscriber (the gateway's threads) forward one message at a time, so each message's
/// trace, or none, is what its forwarding carries.
fn take_trace(key: &str, sample: &Sample) {
    let attachment = sample
        .attachment()
        .and_then(|bytes| TraceAttachment::decode(&bytes.to_bytes()));
    crate::trace::clear();
    if let Some(a) = attachment.filter(|a| a.trace != 0) {
        crate::trace::received(key, a.trace, a.hops, a.port, a.seq);
    }
}

/// Receives byte messages on one zenoh key expression.
pub struct RemoteSubscriber {
    key: String,
    subscriber: ZenohSubscriber<FifoChannelHandler<Sample>>,
}

impl RemoteSubscriber {
    /// The next message's key and bytes, waiting at most `timeout`.
    pub fn recv_timeout(
        &self,
        timeout: Duration,
    ) -> Result<Option<(String, Vec<u8>)>, RemoteError> {
        match self.subscriber.recv_timeout(timeout) {
            Ok(Some(sample)) => {
                take_trace(sample.key_expr().as_str(), &sample);
                Ok(Some((
                    sample.key_expr().as_str().to_owned(),
                    sample.payload().to_bytes().into_owned(),
                )))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(RemoteError::new("receive", &self.key, e)),
        }
    }

    /// The next message's key and bytes, if one is waiting.
    pub fn try_recv(&self) -> Result<Option<(String, Vec<u8>)>, RemoteError> {
        match self.subscriber.try_recv() {
            Ok(Some(sample)) => {
                take_trace(sample.key_expr().as_str(), &sample);
                Ok(Some((
                    sample.key_expr().as_str().to_owned(),
                    sample.payload().to_bytes().into_owned(),
                )))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(RemoteError::new("receive", &self.key, e)),
        }
    }

    /// The key expression it subscribes to.
    pub fn key(&self) -> &str {
        &self.key
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tls() -> LinkTls {
        LinkTls {
            ca: "ca.crt".into(),
            cert: "h.crt".into(),
            key: "h.key".into(),
        }
    }

    #[test]
    fn a_link_with_certificates_refuses_a_plain_tcp_endpoint_before_dialling() {
        let link = LinkConfig::client(vec!["tcp/127.0.0.1:1".into()], Some(tls()));
        let e = RemoteSession::open_within(&link, Duration::from_millis(10))
            .err()
            .unwrap();
        assert!(
            matches!(
                &e,
                OpenSessionError::Config {
                    key: "endpoints",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn a_tls_endpoint_without_certificates_or_with_missing_files_is_a_clear_error() {
        let link = LinkConfig::client(vec!["tls/127.0.0.1:1".into()], None);
        assert!(RemoteSession::open_within(&link, Duration::from_millis(10))
            .err()
            .unwrap()
            .to_string()
            .contains("no certificates"));
        let link = LinkConfig::client(vec!["tls/127.0.0.1:1".into()], Some(tls()));
        let e = RemoteSession::open_within(&link, Duration::from_millis(10))
            .err()
            .unwrap();
        assert!(
            e.to_string().contains("ca.crt is not a readable file"),
            "{e}"
        );
    }

    #[test]
    fn access_control_needs_certificates() {
        let link = LinkConfig {
            role: LinkRole::Router,
            listen: vec!["tcp/127.0.0.1:1".into()],
            connect: vec![],
            tls: None,
        };
        let e = RemoteSession::open_guarded(&link, &AccessPolicy::default())
            .err()
            .unwrap();
        assert!(matches!(
            e,
            OpenSessionError::Config {
                key: "access_control",
                ..
            }
        ));
    }
}
