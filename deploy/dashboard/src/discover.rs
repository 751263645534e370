//! The trees running on this computer: every live control socket in the run directory, asked for
//! its host and iceoryx2 prefix (a viewer reads the host's telemetry under that prefix).

use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::UnixStream;
use std::time::Duration;

use flotilla_control_plane::protocol::{Reply, Request};

/// How long one tree may take to answer.
const ANSWER_WITHIN: Duration = Duration::from_secs(2);

/// `(host, prefix)` of every tree that answers on this computer, sorted by host.
pub fn local_trees() -> Vec<(String, String)> {
    let mut trees: Vec<(String, String)> = std::fs::read_dir(flotilla_control_plane::run_dir())
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|entry| {
            let name = entry.file_name();
            let host = name.to_str()?.strip_suffix(".sock")?.to_owned();
            let prefix = prefix_of(&host)?;
            Some((host, prefix))
        })
        .collect();
    trees.sort();
    trees
}

/// The prefix of `host`'s tree, if it answers on its control socket.
pub fn prefix_of(host: &str) -> Option<String> {
    let mut stream = UnixStream::connect(flotilla_control_plane::socket_path(host)).ok()?;
    stream.set_read_timeout(Some(ANSWER_WITHIN)).ok()?;
    stream.set_write_timeout(Some(ANSWER_WITHIN)).ok()?;
    let mut line = serde_json::to_string(&Request::Status).ok()?;
    line.push('\n');
    stream.write_all(line.as_bytes()).ok()?;
    let mut reply = String::new();
    BufReader::new(stream).read_line(&mut reply).ok()?;
    match serde_json::from_str(&reply).ok()? {
        Reply::Status { status, .. } => status["prefix"].as_str().map(str::to_owned),
        _ => None,
    }
}
