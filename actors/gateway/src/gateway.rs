//! The gateway actor.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use flotilla_runtime::manifest::{Direction, Manifest};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::encoded::{BytesPublisher, BytesSubscriber};
use flotilla_transports::remote::{RemotePublisher, RemoteSession};
use flotilla_transports::{Deployment, TopicLimits};

use crate::frame::{wire_key, Frame, FRAME_VERSION};
use crate::liveliness::Liveliness;

/// Largest bridged message the local publishers size their first segment for.
const INITIAL_MAX_LEN: usize = 4096;
/// How long an in-bound thread blocks before it checks whether the process is stopping.
const RECEIVE_POLL: Duration = Duration::from_millis(200);

#[derive(Debug, Clone, clap::Args)]
pub struct GatewayArgs {
    /// The host's manifest (link and bridges); the supervisor passes it in FLOTILLA_MANIFEST.
    #[arg(long, env = "FLOTILLA_MANIFEST")]
    pub manifest: PathBuf,
}

/// Counters shared with the in-bound threads.
#[derive(Debug, Default)]
pub struct GatewayStats {
    pub forwarded_out: AtomicU64,
    pub forwarded_in: AtomicU64,
    pub malformed: AtomicU64,
}

pub struct Gateway {
    host: String,
    session: RemoteSession,
    deployment: Deployment,
    outbound: Vec<(BytesSubscriber, RemotePublisher)>,
    seq: u64,
    liveliness: Liveliness,
    stats: Arc<GatewayStats>,
    stopping: Arc<AtomicBool>,
    reported: (u64, u64, u64),
}

impl Gateway {
    pub fn build(setup: &mut Setup<'_>, args: &GatewayArgs) -> Result<Self, ActorError> {
        let manifest = Manifest::load(&args.manifest).map_err(ActorError::failed)?;
        let link = manifest
            .link
            .as_ref()
            .ok_or_else(|| ActorError::failed(format!("{}: a gateway needs a [link] section", manifest.path.display())))?;
        let session = RemoteSession::open(link).map_err(ActorError::failed)?;
        let deployment = setup.node().deployment().clone();
        let host = manifest.host.clone();
        let stats = Arc::new(GatewayStats::default());
        let stopping = Arc::new(AtomicBool::new(false));

        let mut outbound = Vec::new();
        for bridge in manifest.bridges.iter().filter(|b| b.direction == Direction::Out) {
            let subscriber = BytesSubscriber::open(setup.node(), &bridge.topic, TopicLimits::STATE)?;
            setup.wake_on(subscriber.wakeup());
            let publisher = session.publisher(&wire_key(&bridge.topic)).map_err(ActorError::failed)?;
            outbound.push((subscriber, publisher));
        }
        for bridge in manifest.bridges.iter().filter(|b| b.direction == Direction::In) {
            spawn_inbound(&session, &deployment, &host, &bridge.topic, stats.clone(), stopping.clone())?;
        }
        let mut liveliness = Liveliness::declare(&session, &host).map_err(ActorError::failed)?;
        liveliness.refresh(&session, &deployment);
        setup.every(Duration::from_secs(1));
        tracing::info!(
            target: "flotilla::gateway",
            host = %host,
            out = outbound.len(),
            r#in = manifest.bridges.len() - outbound.len(),
            "bridging"
        );
        Ok(Self { host, session, deployment, outbound, seq: 0, liveliness, stats, stopping, reported: (0, 0, 0) })
    }

    fn forward_outbound(&mut self) {
        for (subscriber, publisher) in &self.outbound {
            loop {
                let payload = match subscriber.try_recv_with(|bytes| bytes.to_vec()) {
                    Ok(Some(payload)) => payload,
                    Ok(None) => break,
                    Err(e) => {
                        tracing::warn!(target: "flotilla::gateway", error = %e, "local receive failed");
                        break;
                    }
                };
                self.seq += 1;
                let frame = Frame { version: FRAME_VERSION, origin_host: self.host.clone(), seq: self.seq, payload };
                let sent = frame.encode().map_err(|e| e.to_string()).and_then(|bytes| publisher.put(&bytes).map_err(|e| e.to_string()));
                match sent {
                    Ok(()) => {
                        self.stats.forwarded_out.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) => tracing::warn!(target: "flotilla::gateway", key = publisher.key(), error = %e, "not forwarded"),
                }
            }
        }
    }

    fn report(&mut self) {
        let now = (
            self.stats.forwarded_out.load(Ordering::Relaxed),
            self.stats.forwarded_in.load(Ordering::Relaxed),
            self.stats.malformed.load(Ordering::Relaxed),
        );
        if now != self.reported {
            tracing::info!(target: "flotilla::gateway", out = now.0, r#in = now.1, malformed = now.2, "forwarded");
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
    host: &str,
    topic: &str,
    stats: Arc<GatewayStats>,
    stopping: Arc<AtomicBool>,
) -> Result<(), ActorError> {
    let subscriber = session.subscriber(&wire_key(topic)).map_err(ActorError::failed)?;
    let thread_name = format!("gateway-in {topic}");
    let (deployment, host, topic) = (deployment.clone(), host.to_owned(), topic.to_owned());
    std::thread::Builder::new()
        .name(thread_name.clone())
        .spawn(move || {
            let opened = deployment
                .node("gateway-in")
                .map_err(|e| e.to_string())
                .and_then(|node| {
                    let publisher = BytesPublisher::open(&node, &topic, TopicLimits::STATE, INITIAL_MAX_LEN).map_err(|e| e.to_string())?;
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
                let bytes = match subscriber.recv_timeout(RECEIVE_POLL) {
                    Ok(Some((_key, bytes))) => bytes,
                    Ok(None) => continue,
                    Err(e) => {
                        tracing::warn!(target: "flotilla::gateway", error = %e, "zenoh receive failed");
                        std::thread::sleep(RECEIVE_POLL);
                        continue;
                    }
                };
                match Frame::decode(&bytes) {
                    Ok(frame) if frame.origin_host == host => {}
                    Ok(frame) => match publisher.send(&frame.payload) {
                        Ok(()) => {
                            stats.forwarded_in.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(e) => tracing::warn!(target: "flotilla::gateway", error = %e, "not delivered locally"),
                    },
                    Err(e) => {
                        let malformed = stats.malformed.fetch_add(1, Ordering::Relaxed) + 1;
                        tracing::warn!(target: "flotilla::gateway", topic = %topic, malformed, error = %e, "dropped a malformed frame");
                    }
                }
            }
        })
        .map_err(|e| ActorError::failed(format!("cannot start {thread_name}: {e}")))?;
    Ok(())
}
