//! Requests and replies of the control plane.

use serde::{Deserialize, Serialize};

/// What a client asks of a tree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "request", rename_all = "snake_case")]
pub enum Request {
    /// Every node of the tree: state, pid, restarts, uptime and last exit.
    Status,
    /// The last `lines` lines of an actor's log.
    Logs {
        /// The actor's name in the manifest.
        actor: String,
        /// How many lines from the end.
        lines: usize,
    },
    /// The last `lines` lines, then every new line until the client hangs up (local socket only).
    Follow {
        /// The actor's name in the manifest.
        actor: String,
        /// How many lines from the end to start with.
        lines: usize,
    },
    /// SIGKILL, for fault injection.
    Kill {
        /// The actor's name in the manifest.
        actor: String,
    },
    /// Stop an actor gracefully and start it again.
    Restart {
        /// The actor's name in the manifest.
        actor: String,
    },
    /// Stop the whole tree.
    Down,
    /// The host's fleet-clock model.
    Clock,
    /// A stiffness map for the stiffness actor on this host (`flotilla stiffness set`).
    Stiffness {
        /// The map, as the stiffness actor takes it.
        command: flotilla_messages::stiffness::StiffnessCommand,
    },
}

/// The longest request line the local socket reads; a longer one is answered with an error.
pub const MAX_REQUEST_BYTES: usize = 64 * 1024;

/// Decodes one request (a JSON object, surrounding whitespace allowed).
pub fn parse_request(bytes: &[u8]) -> Result<Request, String> {
    if bytes.len() > MAX_REQUEST_BYTES {
        return Err(format!("request longer than {MAX_REQUEST_BYTES} bytes"));
    }
    serde_json::from_slice(bytes.trim_ascii()).map_err(|e| format!("malformed request: {e}"))
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case")]
/// What a tree answers; `follow` answers with many `lines` replies.
pub enum Reply {
    /// The tree's status.
    Status {
        /// The host that answers.
        host: String,
        /// `{"actors": [...], "nodes": [...], "prefix": ...}`.
        status: serde_json::Value,
    },
    /// Log lines, oldest first.
    Lines {
        /// The lines, without their newlines.
        lines: Vec<String>,
    },
    /// The actor was sent SIGKILL.
    Killed {
        /// The actor's name.
        actor: String,
        /// The pid that was killed.
        pid: u32,
    },
    /// The host's fleet-clock model.
    Clock {
        /// The host that answers.
        host: String,
        /// The model, as [`crate::clock_entry::clock_entry`] writes it.
        clock: serde_json::Value,
    },
    /// The request was carried out.
    Done,
    /// The request failed; the message says why.
    Error {
        /// What failed.
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn well_formed_requests_parse_and_others_are_errors() {
        assert_eq!(
            parse_request(b"{\"request\":\"kill\",\"actor\":\"a\"}\n"),
            Ok(Request::Kill { actor: "a".into() })
        );
        assert!(parse_request(b"{\"request\":\"launch\"}").is_err());
        assert!(parse_request(&vec![b' '; MAX_REQUEST_BYTES + 1])
            .unwrap_err()
            .contains("longer than 65536"));
    }

    /// Every file of the fuzz corpus `control_request` (run-time checkout, not build-time).
    fn corpus() -> Vec<Vec<u8>> {
        let root = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        );
        let dir = root.join("../../fuzz/corpus/control_request");
        let files: Vec<Vec<u8>> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|entry| std::fs::read(entry.expect("entry").path()).expect("corpus file"))
            .collect();
        assert!(!files.is_empty(), "{} is empty", dir.display());
        files
    }

    #[test]
    fn the_fuzz_corpus_replays_without_panic() {
        let parsed = corpus()
            .iter()
            .filter(|bytes| parse_request(bytes).is_ok())
            .count();
        assert!(parsed > 0, "the corpus holds well-formed requests too");
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_the_request_parser(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..1024)) {
            let _ = parse_request(&bytes);
        }

        #[test]
        fn every_request_survives_a_round_trip(actor in "[a-z0-9._-]{0,40}", lines in proptest::num::usize::ANY) {
            for request in [Request::Logs { actor: actor.clone(), lines }, Request::Follow { actor: actor.clone(), lines }, Request::Kill { actor: actor.clone() }] {
                let text = serde_json::to_vec(&request).expect("encodes");
                proptest::prop_assert_eq!(parse_request(&text), Ok(request));
            }
        }
    }
}
