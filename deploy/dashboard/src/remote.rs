//! Feeds the dashboard from hosts elsewhere, over zenoh: the telemetry topics a host's gateway
//! bridges out (`[[bridge]] topic = "flotilla/telemetry/tree"`, `.../stats`, `.../logs`,
//! `direction = "out"`) arrive as gateway frames under `flotilla/from/<host>/<topic>`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use flotilla_gateway::frame::{origin_of, wire_pattern, Frame};
use flotilla_runtime::telemetry::LOG_TOPIC;
use flotilla_runtime::topic_stats::STATS_TOPIC;
use flotilla_runtime::tree_telemetry::TREE_TOPIC;
use flotilla_transports::remote::{LinkConfig, LinkTls, RemoteSession, RemoteSubscriber};

use super::model::Fleet;

/// How long to wait for the router before giving up.
const OPEN_TIMEOUT: Duration = Duration::from_secs(5);

/// The zenoh side's thread; stops and joins on drop.
pub struct RemoteCollector {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// Why the remote collector did not start.
#[derive(Debug, thiserror::Error)]
pub enum RemoteCollectorError {
    /// The endpoint does not answer.
    #[error("cannot reach {endpoint}")]
    Unreachable {
        /// The endpoint dialled.
        endpoint: String,
        /// Why the session did not open.
        #[source]
        source: flotilla_transports::remote::OpenSessionError,
    },
    /// A telemetry topic could not be subscribed to.
    #[error("cannot subscribe to {topic} over zenoh")]
    Subscribe {
        /// The telemetry topic.
        topic: String,
        /// Why.
        #[source]
        source: flotilla_transports::remote::RemoteError,
    },
    /// The reading thread could not be started.
    #[error("cannot start the remote collector's thread")]
    Thread(#[source] std::io::Error),
}

impl RemoteCollector {
    /// Dials `endpoint` and reads every host's bridged telemetry into `fleet`.
    pub fn start(
        fleet: Arc<Mutex<Fleet>>,
        endpoint: &str,
        tls: Option<LinkTls>,
    ) -> Result<Self, RemoteCollectorError> {
        let link = LinkConfig::client(vec![endpoint.to_owned()], tls);
        let session = RemoteSession::open_within(&link, OPEN_TIMEOUT).map_err(|source| {
            RemoteCollectorError::Unreachable {
                endpoint: endpoint.to_owned(),
                source,
            }
        })?;
        let subscribe = |topic: &str| {
            session.subscriber(&wire_pattern(topic)).map_err(|source| {
                RemoteCollectorError::Subscribe {
                    topic: topic.to_owned(),
                    source,
                }
            })
        };
        let subscribers = [
            (Kind::Tree, subscribe(TREE_TOPIC)?),
            (Kind::Stats, subscribe(STATS_TOPIC)?),
            (Kind::Logs, subscribe(LOG_TOPIC)?),
        ];
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let stop = stop.clone();
            std::thread::Builder::new()
                .name("dash-remote".into())
                .spawn(move || {
                    // The session lives as long as its subscribers.
                    let _session = session;
                    while !stop.load(Ordering::Relaxed) {
                        let mut idle = true;
                        for (kind, subscriber) in &subscribers {
                            while let Some((key, bytes)) = next(subscriber) {
                                idle = false;
                                take(&fleet, *kind, &key, &bytes);
                            }
                        }
                        if idle {
                            std::thread::sleep(Duration::from_millis(20));
                        }
                    }
                })
                .map_err(RemoteCollectorError::Thread)?
        };
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for RemoteCollector {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    Tree,
    Stats,
    Logs,
}

fn next(subscriber: &RemoteSubscriber) -> Option<(String, Vec<u8>)> {
    match subscriber.try_recv() {
        Ok(message) => message,
        Err(e) => {
            tracing::debug!(error = %e, "remote telemetry receive failed");
            None
        }
    }
}

/// Decodes one frame into the fleet; a frame that does not decode, or claims another origin
/// than its key names, is counted as malformed and dropped.
fn take(fleet: &Mutex<Fleet>, kind: Kind, key: &str, bytes: &[u8]) {
    let Ok(mut fleet) = fleet.lock() else {
        return;
    };
    let frame = match Frame::decode(bytes) {
        Ok(frame) if origin_of(key) == Some(frame.origin_host.as_str()) => frame,
        _ => return fleet.malformed(),
    };
    let payload = &frame.payload;
    let taken = match kind {
        Kind::Tree => postcard::from_bytes(payload).map(|r| fleet.tree(r)),
        Kind::Stats => postcard::from_bytes(payload).map(|r| fleet.stats(r)),
        Kind::Logs => postcard::from_bytes(payload).map(|r| fleet.log(r)),
    };
    if taken.is_err() {
        fleet.malformed();
    }
}
