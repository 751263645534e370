//! The gateway actor.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use flotilla_messages::topics;
use flotilla_runtime::manifest::{Direction, Manifest};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::encoded::{BytesPublisher, BytesSubscriber};
use flotilla_transports::remote::{LinkRole, RemotePublisher, RemoteSession};
use flotilla_transports::{Deployment, TopicLimits};

use crate::access::FleetAccess;
use crate::frame::{origin_of, wire_key, wire_pattern, Frame, FRAME_VERSION};
use crate::liveliness::Liveliness;

/// Largest bridged message the local publishers size their first segment for.
const INITIAL_MAX_LEN: usize = 4096;
/// How long an in-bound thread blocks before it checks whether the process is stopping.
const RECEIVE_POLL: Duration = Duration::from_millis(200);

/// Command-line arguments of the gateway actor.
#[derive(Debug, Clone, clap::Args)]
pub struct GatewayArgs {
    /// The host's manifest (link and bridges); the supervisor passes it in FLOTILLA_MANIFEST.
    #[arg(long, env = "FLOTILLA_MANIFEST")]
    pub manifest: PathBuf,
    /// Larger frames off the wire are refused unread (and counted as `oversized`).
    #[arg(long, default_value_t = 1 << 20, value_parser = clap::value_parser!(u64).range(1..=(1 << 30)))]
    pub max_frame_bytes: u64,
}

/// Counters shared with the in-bound threads.
#[derive(Debug, Default)]
pub struct GatewayStats {
    /// Frames sent from local topics to zenoh.
    pub forwarded_out: AtomicU64,
    /// Frames received from zenoh and published on local topics.
    pub forwarded_in: AtomicU64,
    /// Frames that did not decode or were of another version.
    pub malformed: AtomicU64,
    /// Frames whose origin is not the publisher their key names, or not a host that may
    /// publish the topic.
    pub forged: AtomicU64,
    /// Frames over the size limit.
    pub oversized: AtomicU64,
}

impl GatewayStats {
    fn snapshot(&self) -> [u64; 5] {
        [
            &self.forwarded_out,
            &self.forwarded_in,
            &self.malformed,
            &self.forged,
            &self.oversized,
        ]
        .map(|c| c.load(Ordering::Relaxed))
    }
}

/// What an in-bound thread checks a frame against.
struct Inbound {
    host: String,
    topic: String,
    /// The limits the local topic is declared with.
    limits: TopicLimits,
    max_frame_bytes: usize,
    access: Option<Arc<FleetAccess>>,
}

/// The gateway actor: bridges the manifest's out-bound topics from iceoryx2 to zenoh and its
/// in-bound ones back, and keeps the host's liveliness tokens.
pub struct Gateway {
    host: String,
    session: RemoteSession,
    deployment: Deployment,
    outbound: Vec<(BytesSubscriber, RemotePublisher)>,
    seq: u64,
    liveliness: Liveliness,
    stats: Arc<GatewayStats>,
    stopping: Arc<AtomicBool>,
    reported: [u64; 5],
}

impl Gateway {
    /// Loads the host's manifest and the fleet's access rules, opens the zenoh session and every
    /// bridged topic, and starts the in-bound threads; fails if the manifest has no `[link]`
    /// section.
    pub fn build(setup: &mut Setup<'_>, args: &GatewayArgs) -> Result<Self, ActorError> {
        let mut manifest = Manifest::load(&args.manifest)
            .map_err(|e| ActorError::caused("cannot load the host's manifest", e))?;
        manifest
            .resolve_bridges(topics::DECLARATIONS)
            .map_err(|e| ActorError::caused("cannot resolve the bridged topics", e))?;
        let link = manifest.link.as_ref().ok_or_else(|| {
            ActorError::failed(format!(
                "{}: a gateway needs a [link] section",
                manifest.path.display()
            ))
        })?;
        let access = FleetAccess::load(&manifest)
            .map_err(|e| ActorError::caused("cannot load the fleet's access rules", e))?
            .map(Arc::new);
        let session = match &access {
            Some(access) if link.role == LinkRole::Router => {
                tracing::info!(target: "flotilla::gateway", hosts = access.hosts(), "access control from the fleet's manifests");
                RemoteSession::open_guarded(link, &access.policy())
            }
            _ => RemoteSession::open(link),
        }
        .map_err(|e| ActorError::caused("cannot open the zenoh session", e))?;
        let deployment = setup.node().deployment().clone();
        let host = manifest.host.clone();
        let stats = Arc::new(GatewayStats::default());
        let stopping = Arc::new(AtomicBool::new(false));

        let mut outbound = Vec::new();
        for bridge in manifest
            .bridges
            .iter()
            .filter(|b| b.direction == Direction::Out)
        {
            let subscriber = BytesSubscriber::open(setup.node(), &bridge.topic, bridge.limits)?;
            setup.wake_on(subscriber.wakeup());
            let publisher = session
                .publisher_for(&wire_key(&host, &bridge.topic), bridge.link)
                .map_err(|e| {
                    ActorError::caused(format!("cannot bridge {} out", bridge.topic), e)
                })?;
            outbound.push((subscriber, publisher));
        }
        for bridge in manifest
            .bridges
            .iter()
            .filter(|b| b.direction == Direction::In)
        {
            let inbound = Inbound {
                host: host.clone(),
                topic: bridge.topic.clone(),
                limits: bridge.limits,
                max_frame_bytes: usize::try_from(args.max_frame_bytes).unwrap_or(usize::MAX),
                access: access.clone(),
            };
            spawn_inbound(
                &session,
                &deployment,
                inbound,
                stats.clone(),
                stopping.clone(),
            )?;
        }
        let mut liveliness = Liveliness::declare(&session, &host)
            .map_err(|e| ActorError::caused("cannot declare the host's liveliness", e))?;
        liveliness.refresh(&session, &deployment);
        setup.every(Duration::from_secs(1));
        tracing::info!(
            target: "flotilla::gateway",
            host = %host,
            out = outbound.len(),
            r#in = manifest.bridges.len() - outbound.len(),
            "bridging"
        );
        Ok(Self {
            host,
            session,
            deployment,
            outbound,
            seq: 0,
            liveliness,
            stats,
            stopping,
            reported: [0; 5],
        })
    }

    fn forward_outbound(&mut self) {
        for (subscriber, publisher) in &self.outbound {
            loop {
                // Each message forwarded carries its own trace, not one read before it.
                flotilla_transports::trace::clear();
                let payload = match subscriber.try_recv_with(|bytes| bytes.to_vec()) {
                    Ok(Some(payload)) => payload,
                    Ok(None) => break,
                    Err(e) => {
                        tracing::warn!(target: "flotilla::gateway", error = %e, "local receive failed");
                        break;
                    }
                };
                self.seq += 1;
                let frame = Frame {
                    version: FRAME_VERSION,
                    origin_host: self.host.clone(),
                    seq: self.seq,
                    payload,
                };
                let sent = frame
                    .encode()
                    .map_err(|e| e.to_string())
                    .and_then(|bytes| publisher.put(&bytes).map_err(|e| e.to_string()));
                match sent {
                    Ok(()) => {
                        self.stats.forwarded_out.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) => {
                        tracing::warn!(target: "flotilla::gateway", key = publisher.key(), error = %e, "not forwarded")
                    }
                }
            }
        }
    }

    fn report(&mut self) {
        let now = self.stats.snapshot();
        if now != self.reported {
            let [out, inbound, malformed, forged, oversized] = now;
            tracing::info!(target: "flotilla::gateway", out, r#in = inbound, malformed, forged, oversized, "forwarded");
            self.reported = now;
        }
    }
}

impl Actor for Gateway {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, wake: Wake) -> Result<Flow, ActorError> {
        match wake {
            Wake::Messages => self.forward_outbound(),
            Wake::Timer(_) => {
                self.liveliness.refresh(&self.session, &self.deployment);
                self.report();
            }
        }
        Ok(Flow::Continue)
    }

    fn on_stop(&mut self, _ctx: &mut Context<'_>) {
        self.stopping.store(true, Ordering::Relaxed);
        self.report();
    }
}

/// One thread per in-bound topic: zenoh → local. The thread makes its own iceoryx2 node because
/// iceoryx2 ports belong to the thread that created them.
fn spawn_inbound(
    session: &RemoteSession,
    deployment: &Deployment,
    inbound: Inbound,
    stats: Arc<GatewayStats>,
    stopping: Arc<AtomicBool>,
) -> Result<(), ActorError> {
    let subscriber = session
        .subscriber(&wire_pattern(&inbound.topic))
        .map_err(|e| ActorError::caused(format!("cannot bridge {} in", inbound.topic), e))?;
    let thread_name = format!("gateway-in {}", inbound.topic);
    let deployment = deployment.clone();
    let topic = inbound.topic.clone();
    let limits = inbound.limits;
    std::thread::Builder::new()
        .name(thread_name.clone())
        .spawn(move || {
            let opened = deployment
                .node("gateway-in")
                .map_err(|e| e.to_string())
                .and_then(|node| {
                    let publisher = BytesPublisher::open(&node, &topic, limits, INITIAL_MAX_LEN).map_err(|e| e.to_string())?;
                    Ok((node, publisher))
                });
            let (_node, publisher) = match opened {
                Ok(opened) => opened,
                Err(e) => {
                    // A gateway that cannot deliver must not look alive: exit, and be restarted.
                    tracing::error!(target: "flotilla::gateway", topic = %topic, error = %e, "in-bound bridge failed");
                    std::process::exit(1);
                }
            };
            while !stopping.load(Ordering::Relaxed) {
                let (key, bytes) = match subscriber.recv_timeout(RECEIVE_POLL) {
                    Ok(Some(sample)) => sample,
                    Ok(None) => continue,
                    Err(e) => {
                        tracing::warn!(target: "flotilla::gateway", error = %e, "zenoh receive failed");
                        std::thread::sleep(RECEIVE_POLL);
                        continue;
                    }
                };
                let frame = match inbound.check(&key, &bytes) {
                    Ok(Some(frame)) => frame,
                    Ok(None) => continue,
                    Err(refusal) => {
                        let (counter, what) = match &refusal {
                            Refusal::Oversized(_) => (&stats.oversized, "oversized"),
                            Refusal::Malformed(_) => (&stats.malformed, "malformed"),
                            Refusal::Forged { .. } => (&stats.forged, "forged"),
                        };
                        let count = counter.fetch_add(1, Ordering::Relaxed) + 1;
                        tracing::warn!(target: "flotilla::gateway", topic = %topic, key = %key, refused = what, count, reason = %refusal, "dropped a frame");
                        continue;
                    }
                };
                match publisher.send(&frame.payload) {
                    Ok(()) => {
                        stats.forwarded_in.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) => tracing::warn!(target: "flotilla::gateway", error = %e, "not delivered locally"),
                }
            }
        })
        .map_err(|e| ActorError::caused(format!("cannot start {thread_name}"), e))?;
    Ok(())
}

/// Why an in-bound frame was dropped.
#[derive(Debug, thiserror::Error)]
enum Refusal {
    #[error("{0} bytes is over the frame size limit")]
    Oversized(usize),
    #[error(transparent)]
    Malformed(#[from] crate::frame::FrameError),
    #[error("frame claims origin {claimed:?} on a key published by {keyed:?}, or a host that may not publish it")]
    Forged { claimed: String, keyed: String },
}

impl Inbound {
    /// The frame to deliver, `None` for this host's own echo, or why it is refused: over the size
    /// limit (checked before decoding), malformed, or from another host than its key names, or
    /// one the fleet's manifests do not let publish the topic.
    fn check(&self, key: &str, bytes: &[u8]) -> Result<Option<Frame>, Refusal> {
        if bytes.len() > self.max_frame_bytes {
            return Err(Refusal::Oversized(bytes.len()));
        }
        let frame = Frame::decode(bytes)?;
        let keyed = origin_of(key).unwrap_or_default();
        if frame.origin_host == self.host && keyed == self.host {
            return Ok(None);
        }
        let allowed = self
            .access
            .as_ref()
            .is_none_or(|a| a.may_publish(&frame.origin_host, &self.topic));
        if keyed != frame.origin_host || !allowed {
            return Err(Refusal::Forged {
                claimed: frame.origin_host,
                keyed: keyed.to_owned(),
            });
        }
        Ok(Some(frame))
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    fn bytes(origin: &str, len: usize) -> Vec<u8> {
        Frame {
            version: FRAME_VERSION,
            origin_host: origin.into(),
            seq: 1,
            payload: vec![7; len],
        }
        .encode()
        .unwrap()
    }

    fn inbound(access: Option<FleetAccess>) -> Inbound {
        Inbound {
            host: "central".into(),
            topic: "t/ticks".into(),
            limits: TopicLimits::STATE,
            max_frame_bytes: 64,
            access: access.map(Arc::new),
        }
    }

    #[test]
    fn a_frame_is_accepted_only_from_the_publisher_its_key_names() {
        let inbound = inbound(None);
        assert!(inbound
            .check(&wire_key("b1", "t/ticks"), &bytes("b1", 4))
            .unwrap()
            .is_some());
        assert!(matches!(
            inbound.check(&wire_key("b1", "t/ticks"), &bytes("b2", 4)),
            Err(Refusal::Forged { .. })
        ));
        assert!(
            inbound
                .check(&wire_key("central", "t/ticks"), &bytes("central", 4))
                .unwrap()
                .is_none(),
            "own echo"
        );
    }

    #[test]
    fn with_the_fleets_manifests_only_a_host_that_bridges_the_topic_out_may_publish_it() {
        let b1 = "host = \"b1\"\n[link]\nrole = \"client\"\n[[bridge]]\ntopic = \"t/ticks\"\ndirection = \"out\"\n";
        let b2 = "host = \"b2\"\n[link]\nrole = \"client\"\n[[bridge]]\ntopic = \"t/ticks\"\ndirection = \"in\"\n";
        let manifests = [b1, b2].map(|text| Manifest::parse(Path::new("m.toml"), text).unwrap());
        let inbound = inbound(Some(FleetAccess::from_manifests(&manifests).unwrap()));
        assert!(inbound
            .check(&wire_key("b1", "t/ticks"), &bytes("b1", 4))
            .unwrap()
            .is_some());
        assert!(matches!(
            inbound.check(&wire_key("b2", "t/ticks"), &bytes("b2", 4)),
            Err(Refusal::Forged { .. })
        ));
        assert!(matches!(
            inbound.check(&wire_key("boat-99", "t/ticks"), &bytes("boat-99", 4)),
            Err(Refusal::Forged { .. })
        ));
    }

    #[test]
    fn frames_over_the_limit_are_refused_before_decoding() {
        let inbound = inbound(None);
        assert!(matches!(
            inbound.check(&wire_key("b1", "t/ticks"), &bytes("b1", 100)),
            Err(Refusal::Oversized(_))
        ));
        assert!(matches!(
            inbound.check(&wire_key("b1", "t/ticks"), &[0xff; 65]),
            Err(Refusal::Oversized(65))
        ));
        assert!(matches!(
            inbound.check(&wire_key("b1", "t/ticks"), &[0xff; 3]),
            Err(Refusal::Malformed(_))
        ));
    }
}
