//! The `flotilla up` side of the control plane.

use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

use flotilla_supervisor::{NodeKind, SupervisorHandle};
use flotilla_transports::remote::RemoteSession;
use rustix::fs::Mode;
use rustix::net::RecvFlags;
use zenoh::Wait;

use super::protocol::{parse_request, Reply, Request, MAX_REQUEST_BYTES};

/// The host a control server answers for.
#[derive(Debug, Clone)]
pub struct HostIdentity {
    /// The host's name, as its manifest gives it.
    pub host: String,
    /// The host's iceoryx2 deployment prefix.
    pub prefix: String,
    /// What takes the stiffness maps sent to this host (`flotilla stiffness set`); the stiffness
    /// actor lives above the runtime, so its publisher is handed in. `None` refuses them.
    pub stiffness: Option<StiffnessSink>,
}

/// Checks a stiffness map and puts it on the stiffness actor's command topic of the host with
/// this prefix; the error says what failed.
pub type StiffnessSink = fn(
    prefix: &str,
    command: &flotilla_messages::stiffness::StiffnessCommand,
) -> Result<(), String>;

/// Answers one request against the tree.
pub fn answer(request: &Request, tree: &SupervisorHandle, identity: &HostIdentity) -> Reply {
    let host = &identity.host;
    let failed = |e: &dyn std::fmt::Display| Reply::Error {
        message: e.to_string(),
    };
    match request {
        Request::Status => Reply::Status {
            host: host.to_owned(),
            status: {
                // The prefix lets a local viewer (dashboard, top) find the host's telemetry.
                let mut status = status_json(tree);
                status["prefix"] = serde_json::Value::String(identity.prefix.clone());
                status
            },
        },
        Request::Logs { actor, lines } => match tree.log_tail(actor, *lines) {
            Ok(lines) => Reply::Lines { lines },
            Err(e) => failed(&e),
        },
        Request::Follow { .. } => Reply::Error {
            message: "follow is served on the local socket only".into(),
        },
        Request::Kill { actor } => match tree.kill(actor) {
            Ok(pid) => Reply::Killed {
                actor: actor.clone(),
                pid,
            },
            Err(e) => failed(&e),
        },
        Request::Restart { actor } => match tree.restart(actor) {
            Ok(()) => Reply::Done,
            Err(e) => failed(&e),
        },
        Request::Down => {
            tree.shutdown();
            Reply::Done
        }
        Request::Stiffness { command } => match identity.stiffness {
            Some(sink) => match sink(&identity.prefix, command) {
                Ok(()) => Reply::Done,
                Err(message) => Reply::Error { message },
            },
            None => Reply::Error {
                message: format!("host {host} takes no stiffness maps"),
            },
        },
        Request::Clock => match flotilla_clock::FleetClock::open(&identity.prefix)
            .map_err(|e| e.to_string())
            .and_then(|clock| clock.status().map_err(|e| e.to_string()))
        {
            Ok(status) => Reply::Clock {
                host: host.clone(),
                clock: crate::clock_entry::clock_entry(&identity.prefix, &status),
            },
            Err(e) => Reply::Error {
                message: format!("no fleet clock model on {host}: {e}"),
            },
        },
    }
}

/// `{"actors": [...], "nodes": [...]}`: the workers for scripts, and every node of the tree
/// (supervisors too) in start order for displays.
fn status_json(tree: &SupervisorHandle) -> serde_json::Value {
    let status = tree.status();
    let actors: Vec<_> = status
        .nodes
        .iter()
        .filter(|n| n.kind == NodeKind::Worker)
        .collect();
    serde_json::json!({ "actors": actors, "nodes": status.nodes })
}

/// Connections served at once; more are refused with an error reply, not queued or threaded.
pub const MAX_CONNECTIONS: usize = 32;
/// A client has this long to send its request line.
pub const REQUEST_TIMEOUT: Duration = Duration::from_secs(5);
/// A reply (or a followed line) that the client does not take within this long ends the
/// connection.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(5);
/// How often a follower with nothing to send checks that its client is still there.
const FOLLOW_POLL: Duration = Duration::from_secs(1);

/// Whether a process of user `caller` may control a tree run by `owner`: the same user or root.
pub fn caller_allowed(caller: u32, owner: u32) -> bool {
    caller == owner || caller == 0
}

/// Serves the host's Unix control socket, a thread per connection up to [`MAX_CONNECTIONS`];
/// removes the socket on drop. The socket is mode 0600 whatever the umask, and every caller's
/// uid is checked ([`caller_allowed`]) with `SO_PEERCRED`.
pub struct LocalControl {
    path: PathBuf,
}

impl LocalControl {
    /// Binds `path` (in a run directory that `run_dir::ensure` checked) and serves it.
    pub fn serve(
        path: PathBuf,
        tree: SupervisorHandle,
        identity: HostIdentity,
    ) -> std::io::Result<Self> {
        if UnixStream::connect(&path).is_ok() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::AddrInUse,
                format!(
                    "a tree for this host is already running (control socket {})",
                    path.display()
                ),
            ));
        }
        // A socket file left by a killed `up` answers nobody; replace it.
        let _ = std::fs::remove_file(&path);
        let listener = bind_private(&path)?;
        let identity = Arc::new(identity);
        let owner = rustix::process::geteuid().as_raw();
        let active = Arc::new(AtomicUsize::new(0));
        std::thread::Builder::new()
            .name("control".into())
            .spawn(move || {
                for stream in listener.incoming() {
                    match stream {
                        Ok(stream) => admit(stream, owner, &active, &tree, &identity),
                        Err(e) => {
                            // Out of descriptors, say: wait rather than spin on the error.
                            tracing::warn!(error = %e, "cannot accept a control connection");
                            std::thread::sleep(Duration::from_millis(100));
                        }
                    }
                }
            })?;
        Ok(Self { path })
    }
}

/// Binds a listener at `path` with mode 0600: bound under a temporary name, made private, then
/// renamed into place, so the umask never decides who may connect and no thread-unsafe
/// `umask` call is needed.
fn bind_private(path: &Path) -> std::io::Result<UnixListener> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let staging = path.with_file_name(format!(".{name}.{}", std::process::id()));
    let _ = std::fs::remove_file(&staging);
    let listener = UnixListener::bind(&staging)?;
    let placed = rustix::fs::chmod(&staging, Mode::from_raw_mode(0o600))
        .map_err(std::io::Error::from)
        .and_then(|()| std::fs::rename(&staging, path));
    if let Err(e) = placed {
        let _ = std::fs::remove_file(&staging);
        return Err(e);
    }
    Ok(listener)
}

/// Checks a new connection's caller and the connection cap, then serves it on its own thread.
fn admit(
    stream: UnixStream,
    owner: u32,
    active: &Arc<AtomicUsize>,
    tree: &SupervisorHandle,
    identity: &Arc<HostIdentity>,
) {
    // A client that does not read its refusal must not stall the accept loop.
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    let caller = match rustix::net::sockopt::socket_peercred(&stream) {
        Ok(credentials) => credentials.uid.as_raw(),
        Err(e) => return refuse(stream, &format!("cannot identify the caller: {e}")),
    };
    if !caller_allowed(caller, owner) {
        tracing::warn!(
            caller,
            owner,
            "refused a control connection from another user"
        );
        return refuse(
            stream,
            &format!(
                "permission denied: uid {caller} may not control this tree (run by uid {owner})"
            ),
        );
    }
    if active.fetch_add(1, Ordering::AcqRel) >= MAX_CONNECTIONS {
        active.fetch_sub(1, Ordering::AcqRel);
        return refuse(
            stream,
            &format!("too many control connections (at most {MAX_CONNECTIONS}); try again"),
        );
    }
    let slot = Slot(active.clone());
    let (tree, identity) = (tree.clone(), identity.clone());
    let spawned = std::thread::Builder::new()
        .name("control-conn".into())
        .spawn(move || {
            let _slot = slot;
            serve_connection(stream, &tree, &identity);
        });
    if let Err(e) = spawned {
        // The closure, its slot and its stream are gone with the error.
        tracing::warn!(error = %e, "cannot start a control connection thread");
    }
}

/// One of the [`MAX_CONNECTIONS`] places, given back when the connection ends.
struct Slot(Arc<AtomicUsize>);

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::AcqRel);
    }
}

fn refuse(mut stream: UnixStream, message: &str) {
    let _ = write_reply(
        &mut stream,
        &Reply::Error {
            message: message.to_owned(),
        },
    );
}

impl Drop for LocalControl {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Reads one request line of at most [`MAX_REQUEST_BYTES`] within [`REQUEST_TIMEOUT`].
fn read_request(stream: &UnixStream) -> Result<Request, String> {
    stream
        .set_read_timeout(Some(REQUEST_TIMEOUT))
        .map_err(|e| e.to_string())?;
    let mut line = Vec::new();
    let limit = MAX_REQUEST_BYTES as u64 + 1;
    match BufReader::new(stream)
        .take(limit)
        .read_until(b'\n', &mut line)
    {
        Ok(_) if line.len() > MAX_REQUEST_BYTES => {
            Err(format!("request longer than {MAX_REQUEST_BYTES} bytes"))
        }
        Ok(_) => parse_request(&line),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
            ) =>
        {
            Err(format!(
                "no complete request within {} s",
                REQUEST_TIMEOUT.as_secs()
            ))
        }
        Err(e) => Err(format!("cannot read the request: {e}")),
    }
}

fn serve_connection(stream: UnixStream, tree: &SupervisorHandle, identity: &HostIdentity) {
    let mut out = stream;
    let _ = out.set_write_timeout(Some(WRITE_TIMEOUT));
    let request = match read_request(&out) {
        Ok(request) => request,
        Err(message) => {
            let _ = write_reply(&mut out, &Reply::Error { message });
            return;
        }
    };
    if let Request::Follow { actor, lines } = &request {
        match tree.follow_logs(actor, *lines) {
            Ok(lines) => follow(&mut out, &lines),
            Err(e) => {
                let _ = write_reply(
                    &mut out,
                    &Reply::Error {
                        message: e.to_string(),
                    },
                );
            }
        }
        return;
    }
    let _ = write_reply(&mut out, &answer(&request, tree, identity));
}

/// Sends each followed line until the client hangs up, stops reading ([`WRITE_TIMEOUT`]) or the
/// supervisor drops the follower (its queue full) or the tree stops.
fn follow(out: &mut UnixStream, lines: &Receiver<String>) {
    loop {
        match lines.recv_timeout(FOLLOW_POLL) {
            Ok(line) => {
                if write_reply(out, &Reply::Lines { lines: vec![line] }).is_err() {
                    return;
                }
            }
            Err(RecvTimeoutError::Timeout) => {
                if hung_up(out) {
                    return;
                }
            }
            Err(RecvTimeoutError::Disconnected) => return,
        }
    }
}

/// True when the client closed its end (a quiet actor must not keep a departed follower's
/// connection slot forever).
fn hung_up(stream: &UnixStream) -> bool {
    let mut byte = [0u8; 1];
    match rustix::net::recv(stream, &mut byte, RecvFlags::PEEK | RecvFlags::DONTWAIT) {
        Ok((_, 0)) => true,
        Ok(_) => false,
        Err(errno) => errno != rustix::io::Errno::AGAIN,
    }
}

fn write_reply(out: &mut UnixStream, reply: &Reply) -> std::io::Result<()> {
    let mut text = serde_json::to_string(reply).map_err(std::io::Error::other)?;
    text.push('\n');
    out.write_all(text.as_bytes())
}

/// Serves the control queryable over zenoh, for `--host` from another computer.
pub fn serve_remote(
    session: &RemoteSession,
    tree: SupervisorHandle,
    identity: HostIdentity,
) -> Result<zenoh::query::Queryable<()>, zenoh::Error> {
    let key = super::control_key(&identity.host);
    let reply_key = key.clone();
    session
        .zenoh()
        .declare_queryable(key)
        .callback(move |query| {
            let request = query
                .payload()
                .ok_or_else(|| "empty request".to_owned())
                .and_then(|p| {
                    serde_json::from_slice::<Request>(&p.to_bytes())
                        .map_err(|e| format!("malformed request: {e}"))
                });
            let reply = match request {
                Ok(request) => {
                    // `down` blocks until the tree is stopped; answer first, then stop.
                    if request == Request::Down {
                        let tree = tree.clone();
                        std::thread::spawn(move || tree.shutdown());
                        Reply::Done
                    } else {
                        answer(&request, &tree, &identity)
                    }
                }
                Err(message) => Reply::Error { message },
            };
            if let Ok(bytes) = serde_json::to_vec(&reply) {
                let _ = query.reply(reply_key.clone(), bytes).wait();
            }
        })
        .wait()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_same_user_or_root_may_control_a_tree() {
        assert!(caller_allowed(1000, 1000));
        assert!(caller_allowed(0, 1000));
        assert!(caller_allowed(0, 0));
        assert!(!caller_allowed(1001, 1000));
        assert!(
            !caller_allowed(1000, 0),
            "an unprivileged user may not control root's tree"
        );
    }

    #[test]
    fn the_socket_is_private_whatever_the_umask() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("flotilla-sock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("h.sock");
        // The umask is process-wide: this binary's other tests create only files with explicit
        // private modes, which a zero umask does not widen.
        let previous = rustix::process::umask(Mode::empty());
        let listener = bind_private(&path);
        rustix::process::umask(previous);
        let _listener = listener.expect("bound");
        let mode = std::fs::symlink_metadata(&path)
            .expect("socket")
            .permissions()
            .mode()
            & 0o777;
        assert_eq!(mode, 0o600);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
