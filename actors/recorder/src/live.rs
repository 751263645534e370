//! A live Foxglove WebSocket server of a host's topics: the same channels as a recording (each
//! topic as JSON with its JSON schema, and the derived Foxglove channels), served by Foxglove's
//! SDK so Foxglove connects to `ws://ADDR` and draws the pool as it moves.
//!
//! The SDK keeps a bounded queue per client and drops its oldest messages when a client is slow,
//! so a stalled viewer never backs up the recorder's loop, let alone the actors.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use foxglove::websocket::Capability;
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use crate::output::Output;
use crate::recorder::{pump, PumpStats, RecordError, Source};
use crate::sink::{ChannelSpec, SinkError};

/// The port Foxglove's app connects to by default.
pub const DEFAULT_PORT: u16 = 8765;
/// How often the server tells its clients the recording's time.
const TIME_PERIOD: Duration = Duration::from_millis(100);
/// Messages a client's queue holds before its oldest are dropped.
const CLIENT_BACKLOG: usize = 4096;

/// What to serve and where.
#[derive(Debug, Clone)]
pub struct LiveConfig {
    /// The host and topics served.
    pub source: Source,
    /// The address to listen on (port 0: any free port).
    pub listen: SocketAddr,
}

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The server's own tokio runtime could not be made.
    #[error("cannot start the server's runtime")]
    Runtime(#[source] std::io::Error),
    /// The server could not listen on its address.
    #[error("cannot serve Foxglove's protocol on {addr}")]
    Listen {
        /// The address.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// Reading the host's topics failed.
    #[error(transparent)]
    Read(#[from] RecordError),
}

/// A running Foxglove server; messages written to it go to every subscribed client.
pub struct LiveServer {
    context: Arc<Context>,
    handle: Option<foxglove::WebSocketServerHandle>,
    /// Channels by the recorder's channel index; `None` where the SDK refused one.
    channels: Vec<Option<Arc<RawChannel>>>,
    messages: u64,
    last_time: Option<Instant>,
    latest_log_time: u64,
    // Dropped last: the server's tasks run on it.
    runtime: tokio::runtime::Runtime,
}

impl LiveServer {
    /// Starts serving on `listen`, named after `host` in the server's info.
    pub fn start(listen: SocketAddr, host: &str) -> Result<Self, LiveError> {
        // One worker thread: the server only fans messages out to a few clients.
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("foxglove-ws")
            .enable_all()
            .build()
            .map_err(LiveError::Runtime)?;
        let context = Context::new();
        let server = WebSocketServer::new()
            .context(&context)
            .name(format!("flotilla {host}"))
            .bind(listen.ip().to_string(), listen.port())
            .capabilities([Capability::Time])
            .message_backlog_size(CLIENT_BACKLOG)
            .server_info(HashMap::from([
                ("flotilla.host".to_owned(), host.to_owned()),
                (
                    "flotilla.version".to_owned(),
                    env!("CARGO_PKG_VERSION").to_owned(),
                ),
            ]))
            .tokio_runtime(runtime.handle());
        let handle = runtime
            .block_on(server.start())
            .map_err(|source| LiveError::Listen {
                addr: listen,
                source,
            })?;
        Ok(Self {
            context,
            handle: Some(handle),
            channels: Vec::new(),
            messages: 0,
            last_time: None,
            latest_log_time: 0,
            runtime,
        })
    }

    /// The address clients connect to (the bound port, when 0 was asked for).
    pub fn local_addr(&self, asked: SocketAddr) -> SocketAddr {
        let port = self.handle.as_ref().map_or(asked.port(), |h| h.port());
        SocketAddr::new(asked.ip(), port)
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }
}

impl Output for LiveServer {
    fn add_channel(&mut self, spec: ChannelSpec) -> usize {
        let built = ChannelBuilder::new(spec.topic.clone())
            .context(&self.context)
            .message_encoding("json")
            .schema(Schema::new(spec.schema_name, "jsonschema", spec.schema))
            .metadata(spec.metadata)
            .build_raw();
        let channel = match built {
            Ok(channel) => Some(channel),
            Err(e) => {
                tracing::warn!(target: "flotilla::foxglove", topic = %spec.topic, error = %e, "channel not served");
                None
            }
        };
        self.channels.push(channel);
        self.channels.len() - 1
    }

    fn write(
        &mut self,
        channel: usize,
        log_time: u64,
        // The protocol's message data carries one time, the log time.
        _publish_time: u64,
        data: &[u8],
    ) -> Result<(), SinkError> {
        let Some(Some(channel)) = self.channels.get(channel) else {
            return Ok(());
        };
        channel.log_with_meta(data, PartialMetadata::with_log_time(log_time));
        self.latest_log_time = self.latest_log_time.max(log_time);
        self.messages += 1;
        Ok(())
    }

    fn tick(&mut self) -> Result<(), SinkError> {
        // Clients that follow the server's clock (the Time capability) see the fleet's time.
        if self.latest_log_time > 0 && self.last_time.is_none_or(|t| t.elapsed() >= TIME_PERIOD) {
            self.last_time = Some(Instant::now());
            if let Some(handle) = &self.handle {
                handle.broadcast_time(self.latest_log_time);
            }
        }
        Ok(())
    }

    fn messages(&self) -> u64 {
        self.messages
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if let Some(handle) = self.handle.take() {
            let shutdown = handle.stop();
            // Closes every client's connection before the runtime goes.
            self.runtime.block_on(shutdown.wait());
        }
    }
}

/// Serves `config.source` on `config.listen` until `stop` is set; `on_listening` is told the
/// address clients connect to once the server listens.
pub fn serve(
    config: &LiveConfig,
    stop: &AtomicBool,
    on_listening: impl FnOnce(SocketAddr),
) -> Result<PumpStats, LiveError> {
    let mut server = LiveServer::start(config.listen, &config.source.host)?;
    on_listening(server.local_addr(config.listen));
    let stats = pump(&config.source, &mut server, stop)?;
    tracing::info!(target: "flotilla::foxglove", messages = stats.messages, clients = server.clients(), "server closed");
    Ok(stats)
}
