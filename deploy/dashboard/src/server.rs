//! The dashboard's web server: axum on a small tokio runtime of its own thread. The page is one
//! static file compiled into the binary; live updates go out as server-sent events from a
//! `watch` channel that holds only the latest snapshot, so a slow or stalled tab skips to the
//! newest state instead of queueing old ones (and never slows the collectors).

use std::convert::Infallible;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use axum::extract::{Query, State};
use axum::http::header;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use tokio::sync::{oneshot, watch};

use super::model::{Fleet, LogFilter};

/// The page, with its script and styles inline (the pool's network is offline: no CDN).
const PAGE: &str = include_str!("page.html");
/// How often a new snapshot is made for the live stream (the page's update rate at most).
const SNAPSHOT_EVERY: Duration = Duration::from_millis(100);

#[derive(Clone)]
struct AppState {
    fleet: Arc<Mutex<Fleet>>,
    latest: watch::Receiver<Arc<String>>,
}

/// A running server; stops on drop.
pub struct Server {
    addr: SocketAddr,
    shutdown: Option<oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

/// Why the dashboard's server did not start.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The async runtime or the serving thread could not be started.
    #[error("cannot start the dashboard's runtime")]
    Runtime(#[source] std::io::Error),
    /// The address could not be bound.
    #[error("cannot listen on {addr}")]
    Listen {
        /// The address asked for.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

impl Server {
    /// Binds `addr` and serves `fleet`. Fails at once (with the address) when it cannot bind.
    pub fn start(addr: SocketAddr, fleet: Arc<Mutex<Fleet>>) -> Result<Self, ServerError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("dashboard")
            .enable_all()
            .build()
            .map_err(ServerError::Runtime)?;
        let listener = runtime
            .block_on(tokio::net::TcpListener::bind(addr))
            .map_err(|source| ServerError::Listen { addr, source })?;
        let addr = listener
            .local_addr()
            .map_err(|source| ServerError::Listen { addr, source })?;
        let (shutdown, stopped) = oneshot::channel::<()>();
        let (publish, latest) = watch::channel(Arc::new(snapshot_text(&fleet)));
        let state = AppState {
            fleet: fleet.clone(),
            latest,
        };
        let app = Router::new()
            .route("/", get(page))
            .route("/api/snapshot", get(api_snapshot))
            .route("/api/hosts", get(api_hosts))
            .route("/api/topics", get(api_topics))
            .route("/api/logs", get(api_logs))
            .route("/api/events", get(events))
            .with_state(state);
        let thread = std::thread::Builder::new()
            .name("dashboard".into())
            .spawn(move || {
                runtime.block_on(async move {
                    let ticker = tokio::spawn(async move {
                        let mut every = tokio::time::interval(SNAPSHOT_EVERY);
                        loop {
                            every.tick().await;
                            let text = Arc::new(snapshot_text(&fleet));
                            publish.send_replace(text);
                        }
                    });
                    let served = axum::serve(listener, app)
                        .with_graceful_shutdown(async {
                            let _ = stopped.await;
                        })
                        .await;
                    ticker.abort();
                    if let Err(e) = served {
                        tracing::warn!(error = %e, "dashboard server failed");
                    }
                });
                // Open event streams never end by themselves: do not wait for them.
                runtime.shutdown_timeout(Duration::from_millis(200));
            })
            .map_err(ServerError::Runtime)?;
        Ok(Self {
            addr,
            shutdown: Some(shutdown),
            thread: Some(thread),
        })
    }

    /// The address it listens on (the port is the real one when 0 was asked).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(shutdown) = self.shutdown.take() {
            let _ = shutdown.send(());
        }
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn snapshot_text(fleet: &Mutex<Fleet>) -> String {
    match fleet.lock() {
        Ok(fleet) => fleet.snapshot().to_string(),
        Err(_) => "{}".to_owned(),
    }
}

fn json_response(text: String) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], text).into_response()
}

async fn page() -> Html<&'static str> {
    Html(PAGE)
}

async fn api_snapshot(State(state): State<AppState>) -> Response {
    json_response(snapshot_text(&state.fleet))
}

async fn api_hosts(State(state): State<AppState>) -> Response {
    let hosts = match state.fleet.lock() {
        Ok(fleet) => fleet.hosts_json(),
        Err(_) => serde_json::Value::Null,
    };
    json_response(hosts.to_string())
}

async fn api_logs(State(state): State<AppState>, Query(filter): Query<LogFilter>) -> Response {
    let logs = match state.fleet.lock() {
        Ok(fleet) => fleet.logs_json(&filter),
        Err(_) => serde_json::Value::Null,
    };
    json_response(logs.to_string())
}

async fn api_topics(State(state): State<AppState>) -> Response {
    let topics = match state.fleet.lock() {
        Ok(fleet) => fleet.topics_json(),
        Err(_) => serde_json::Value::Null,
    };
    json_response(topics.to_string())
}

/// The live stream: the newest snapshot whenever there is one, never a backlog.
async fn events(State(state): State<AppState>) -> impl IntoResponse {
    let mut latest = state.latest.clone();
    latest.mark_changed();
    let stream = futures::stream::unfold(latest, |mut latest| async move {
        latest.changed().await.ok()?;
        let text = latest.borrow_and_update().clone();
        Some((
            Ok::<_, Infallible>(Event::default().event("snapshot").data(text.as_str())),
            latest,
        ))
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}
