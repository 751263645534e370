//! The `flotilla up` side of the control plane.

use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::sync::Arc;

use flotilla_supervisor::{NodeKind, SupervisorHandle};
use flotilla_transports::remote::RemoteSession;
use zenoh::Wait;

use super::protocol::{Reply, Request};

/// The host a control server answers for.
#[derive(Debug, Clone)]
pub struct HostIdentity {
    pub host: String,
    pub prefix: String,
}

/// Answers one request against the tree.
pub fn answer(request: &Request, tree: &SupervisorHandle, identity: &HostIdentity) -> Reply {
    let host = &identity.host;
    let failed = |e: &dyn std::fmt::Display| Reply::Error { message: e.to_string() };
    match request {
        Request::Status => Reply::Status { host: host.to_owned(), status: status_json(tree) },
        Request::Logs { actor, lines } => match tree.log_tail(actor, *lines) {
            Ok(lines) => Reply::Lines { lines },
            Err(e) => failed(&e),
        },
        Request::Follow { .. } => Reply::Error { message: "follow is served on the local socket only".into() },
        Request::Kill { actor } => match tree.kill(actor) {
            Ok(pid) => Reply::Killed { actor: actor.clone(), pid },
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
        Request::Clock => match flotilla_clock::FleetClock::open(&identity.prefix).map_err(|e| e.to_string()).and_then(|clock| clock.status().map_err(|e| e.to_string())) {
            Ok(status) => Reply::Clock { host: host.clone(), clock: crate::commands::clock::json_entry(&identity.prefix, &status) },
            Err(e) => Reply::Error { message: format!("no fleet clock model on {host}: {e}") },
        },
    }
}

/// `{"actors": [...], "nodes": [...]}`: the workers for scripts, and every node of the tree
/// (supervisors too) in start order for displays.
fn status_json(tree: &SupervisorHandle) -> serde_json::Value {
    let status = tree.status();
    let actors: Vec<_> = status.nodes.iter().filter(|n| n.kind == NodeKind::Worker).collect();
    serde_json::json!({ "actors": actors, "nodes": status.nodes })
}

/// Serves the host's Unix control socket, a thread per connection; removes the socket on drop.
pub struct LocalControl {
    path: PathBuf,
}

impl LocalControl {
    pub fn serve(path: PathBuf, tree: SupervisorHandle, identity: HostIdentity) -> std::io::Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        if UnixStream::connect(&path).is_ok() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::AddrInUse,
                format!("a tree for this host is already running (control socket {})", path.display()),
            ));
        }
        // A socket file left by a killed `up` answers nobody; replace it.
        let _ = std::fs::remove_file(&path);
        let listener = UnixListener::bind(&path)?;
        let identity = Arc::new(identity);
        std::thread::Builder::new().name("control".into()).spawn(move || {
            for stream in listener.incoming().flatten() {
                let (tree, identity) = (tree.clone(), identity.clone());
                let _ = std::thread::Builder::new().name("control-conn".into()).spawn(move || serve_connection(stream, &tree, &identity));
            }
        })?;
        Ok(Self { path })
    }
}

impl Drop for LocalControl {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

fn serve_connection(stream: UnixStream, tree: &SupervisorHandle, identity: &HostIdentity) {
    let mut line = String::new();
    let Ok(read_half) = stream.try_clone() else { return };
    if BufReader::new(read_half).read_line(&mut line).is_err() {
        return;
    }
    let mut out = stream;
    let request: Request = match serde_json::from_str(line.trim()) {
        Ok(request) => request,
        Err(e) => {
            let _ = write_reply(&mut out, &Reply::Error { message: format!("malformed request: {e}") });
            return;
        }
    };
    if let Request::Follow { actor, lines } = &request {
        match tree.follow_logs(actor, *lines) {
            Ok(lines) => {
                for line in lines {
                    if write_reply(&mut out, &Reply::Lines { lines: vec![line] }).is_err() {
                        return;
                    }
                }
            }
            Err(e) => {
                let _ = write_reply(&mut out, &Reply::Error { message: e.to_string() });
            }
        }
        return;
    }
    let _ = write_reply(&mut out, &answer(&request, tree, identity));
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
                .and_then(|p| serde_json::from_slice::<Request>(&p.to_bytes()).map_err(|e| format!("malformed request: {e}")));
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
