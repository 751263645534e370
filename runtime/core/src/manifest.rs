//! Launch manifests: one host's supervision tree, its iceoryx2 prefix, its zenoh link and the
//! topics that cross hosts, in TOML.
//!
//! ```toml
//! host = "boat-7"
//! prefix = "boat7"                    # iceoryx2 file prefix; defaults to the host name
//!
//! [link]                               # zenoh; omit for a host that talks to nobody
//! role = "client"                      # router (central) | client (boat, camera) | peer
//! connect = ["tcp/127.0.0.1:7447"]
//! listen = []
//! # Mutual TLS (then every endpoint is "tls/..."); paths are relative to this file:
//! # tls = { ca = "certs/ca.crt", cert = "certs/boat-7.crt", key = "certs/boat-7.key" }
//! # The other hosts' manifests: a router derives its access control from their bridges, and
//! # every gateway accepts a frame only from a host these manifests let publish its topic.
//! # fleet = ["central.toml", "boat-8.toml"]
//!
//! [root]                               # the root supervisor
//! strategy = "one_for_one"             # one_for_one | one_for_all | rest_for_one
//! max_restarts = 10                    # more restarts than this ...
//! within_s = 30                        # ... within this many seconds: give up
//!
//! [[child]]                            # children start in file order
//! name = "sensors"
//! supervisor = { strategy = "rest_for_one", max_restarts = 3, within_s = 10 }
//!
//! [[child]]
//! name = "ticker"
//! parent = "sensors"                   # defaults to "root"
//! actor = "ticker"                     # the actor kind: `flotilla actor ticker ...`
//! args = ["--period-ms", "100"]
//! restart = "permanent"                # permanent | transient | temporary
//! heartbeat_ms = 1000                  # killed and restarted when silent this long; 0 = off
//! shutdown_ms = 2000                   # SIGTERM, then SIGKILL after this
//! backoff = { initial_ms = 100, max_ms = 5000, reset_after_ms = 5000 }
//!
//! [[bridge]]                           # forwarded by this host's gateway actor
//! topic = "flotilla/boat/7/pose"
//! direction = "in"                     # in: zenoh -> local; out: local -> zenoh
//! limits = "state"                     # state (default) | commands | fan_in: as declared
//! ```
//!
//! A bridged topic that a topic registry declares (`Manifest::check_bridges`) must name the
//! limits it is declared with; the gateway opens each bridged topic with its bridge's limits.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use flotilla_transports::remote::{LinkConfig, LinkRole, LinkTls, TLS_SCHEME};
use flotilla_transports::{declaration_of, LinkClass, TopicDeclaration, TopicLimits};
use serde::Deserialize;
use toml::Spanned;

/// What is wrong with a manifest, and where.
#[derive(Debug, thiserror::Error)]
#[error("{}:{line}: {field}: {message}", file.display())]
pub struct ManifestError {
    /// The manifest file.
    pub file: PathBuf,
    /// The line of the offending field, from 1 (0 when the file could not be read at all).
    pub line: usize,
    /// The field at fault, as the manifest spells it.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

pub use flotilla_supervisor::{RestartType as Restart, Strategy};

/// Which way a bridged topic crosses the host's gateway.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// From zenoh to the local topic.
    In,
    /// From the local topic to zenoh.
    Out,
}

/// A supervisor's settings (`[root]` or a child's `supervisor = { ... }`).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorSettings {
    /// Which children it restarts when one fails.
    #[serde(default = "default_strategy")]
    pub strategy: Strategy,
    /// More restarts than this within `within_s` and the supervisor gives up.
    #[serde(default = "default_max_restarts")]
    pub max_restarts: u32,
    /// The window the restarts are counted in (s).
    #[serde(default = "default_within_s")]
    pub within_s: f64,
}

impl Default for SupervisorSettings {
    fn default() -> Self {
        Self {
            strategy: default_strategy(),
            max_restarts: default_max_restarts(),
            within_s: default_within_s(),
        }
    }
}

fn default_strategy() -> Strategy {
    Strategy::OneForOne
}
fn default_max_restarts() -> u32 {
    10
}
fn default_within_s() -> f64 {
    30.0
}

/// An actor's restart backoff (`backoff = { ... }`): see `flotilla_supervisor::Backoff`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackoffSettings {
    /// Delay of the first delayed restart, doubled at each further early failure (ms).
    #[serde(default = "default_backoff_initial_ms")]
    pub initial_ms: u64,
    /// The longest delay between restarts (ms).
    #[serde(default = "default_backoff_max_ms")]
    pub max_ms: u64,
    /// Run time after which the actor counts as healthy and the backoff starts over (ms).
    #[serde(default = "default_backoff_reset_after_ms")]
    pub reset_after_ms: u64,
}

impl Default for BackoffSettings {
    fn default() -> Self {
        Self {
            initial_ms: default_backoff_initial_ms(),
            max_ms: default_backoff_max_ms(),
            reset_after_ms: default_backoff_reset_after_ms(),
        }
    }
}

fn default_backoff_initial_ms() -> u64 {
    100
}
fn default_backoff_max_ms() -> u64 {
    5_000
}
fn default_backoff_reset_after_ms() -> u64 {
    5_000
}
fn default_restart() -> Restart {
    Restart::Permanent
}
fn default_heartbeat_ms() -> u64 {
    2_000
}
fn default_shutdown_ms() -> u64 {
    2_000
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawChild {
    name: Spanned<String>,
    parent: Option<Spanned<String>>,
    actor: Option<Spanned<String>>,
    supervisor: Option<Spanned<SupervisorSettings>>,
    #[serde(default)]
    args: Vec<String>,
    #[serde(default = "default_restart")]
    restart: Restart,
    #[serde(default = "default_heartbeat_ms")]
    heartbeat_ms: u64,
    #[serde(default = "default_shutdown_ms")]
    shutdown_ms: u64,
    #[serde(default)]
    backoff: BackoffSettings,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLink {
    role: LinkRole,
    #[serde(default)]
    listen: Vec<String>,
    #[serde(default)]
    connect: Vec<String>,
    tls: Option<Spanned<RawTls>>,
    fleet: Option<Spanned<Vec<PathBuf>>>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTls {
    ca: PathBuf,
    cert: PathBuf,
    key: PathBuf,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBridge {
    topic: Spanned<String>,
    direction: Direction,
    limits: Option<Spanned<String>>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    host: Spanned<String>,
    prefix: Option<Spanned<String>>,
    link: Option<RawLink>,
    #[serde(default)]
    root: SupervisorSettings,
    #[serde(default)]
    child: Vec<RawChild>,
    #[serde(default)]
    bridge: Vec<RawBridge>,
}

/// A worker: one actor process.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorChild {
    /// The actor kind, as in `flotilla actor <kind>`.
    pub kind: String,
    /// Arguments after the kind.
    pub args: Vec<String>,
    /// When it is started again after it stopped on its own.
    pub restart: Restart,
    /// `None` when heartbeats are off (`heartbeat_ms = 0`).
    pub heartbeat_ms: Option<u64>,
    /// Time between SIGTERM and SIGKILL at shutdown (ms).
    pub shutdown_ms: u64,
    /// How its restarts after repeated failures are delayed.
    pub backoff: BackoffSettings,
}

/// What a child of the tree is.
#[derive(Debug, Clone, PartialEq)]
pub enum ChildKind {
    /// An actor process.
    Actor(ActorChild),
    /// A supervisor of further children.
    Supervisor(SupervisorSettings),
}

/// One `[[child]]` of the manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Child {
    /// Its name, unique in the manifest.
    pub name: String,
    /// `"root"` or the name of a supervisor child.
    pub parent: String,
    /// An actor or a supervisor.
    pub kind: ChildKind,
}

/// One `[[bridge]]` of the manifest: a topic the host's gateway forwards.
#[derive(Debug, Clone, PartialEq)]
pub struct Bridge {
    /// The local topic's name; on the wire it travels under a key naming its publisher.
    pub topic: String,
    /// Which way it is forwarded.
    pub direction: Direction,
    /// The limits the gateway opens the local topic with: its declaration's, else the ones the
    /// bridge names, else `state`.
    pub limits: TopicLimits,
    /// Whether the bridge names its limits (`limits = ...`).
    pub limits_named: bool,
    /// How it crosses the link: its declaration's class, else the one its limits give.
    pub link: LinkClass,
    /// The line of its `[[bridge]]` entry, for errors found after parsing.
    pub line: usize,
}

/// A validated manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Manifest {
    /// The file the manifest was read from.
    pub path: PathBuf,
    /// The host's name.
    pub host: String,
    /// The host's iceoryx2 file prefix (the host name when not given).
    pub prefix: String,
    /// The zenoh link; `None` for a host that talks to nobody.
    pub link: Option<LinkConfig>,
    /// `[link] fleet`: the other hosts' manifests (resolved against this file's folder), whose
    /// bridges say who may publish and subscribe what. `None` when not given.
    pub fleet: Option<Vec<PathBuf>>,
    /// The root supervisor's settings.
    pub root: SupervisorSettings,
    /// In start order.
    pub children: Vec<Child>,
    /// The topics the host's gateway forwards.
    pub bridges: Vec<Bridge>,
}

/// The runtime's own topics that a gateway may bridge (telemetry).
const RUNTIME_TOPICS: [TopicDeclaration; 4] = [
    crate::telemetry::LOG_DECLARATION,
    crate::topic_stats::STATS_DECLARATION,
    crate::tree_telemetry::TREE_DECLARATION,
    crate::trace_telemetry::TRACE_DECLARATION,
];

fn limit_names() -> String {
    TopicLimits::NAMED.map(|(n, _)| n).join(", ")
}

/// The name of the root supervisor, which `parent` may name.
pub const ROOT: &str = "root";

impl Manifest {
    /// Reads (at most [`MAX_INPUT_BYTES`](crate::bounded_read::MAX_INPUT_BYTES)) and parses
    /// the manifest at `path`.
    pub fn load(path: &Path) -> Result<Self, ManifestError> {
        use crate::bounded_read::{read_to_string_bounded, MAX_INPUT_BYTES};
        let text = read_to_string_bounded(path, MAX_INPUT_BYTES).map_err(|e| ManifestError {
            file: path.to_owned(),
            line: 0,
            field: "file".into(),
            message: e.to_string(),
        })?;
        Self::parse(path, &text)
    }

    /// Parses and validates `text`; `path` only names the file in errors. `known_kinds`, when
    /// given, is checked against every `actor`.
    pub fn parse(path: &Path, text: &str) -> Result<Self, ManifestError> {
        let at = |span: std::ops::Range<usize>, field: &str, message: String| ManifestError {
            file: path.to_owned(),
            line: line_of(text, span.start),
            field: field.to_owned(),
            message,
        };
        let raw: RawManifest = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(0);
            ManifestError {
                file: path.to_owned(),
                line,
                field: "toml".into(),
                message: e.message().to_owned(),
            }
        })?;

        let host = raw.host.get_ref().clone();
        if host.is_empty()
            || !host
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(at(
                raw.host.span(),
                "host",
                format!("{host:?} must be letters, digits, '-' or '_'"),
            ));
        }
        let (prefix, prefix_span) = match &raw.prefix {
            Some(p) => (p.get_ref().clone(), p.span()),
            None => (host.replace('-', "_"), raw.host.span()),
        };
        flotilla_transports::Deployment::new(&prefix)
            .map_err(|e| at(prefix_span, "prefix", e.to_string()))?;

        let root_line = text
            .find("[root]")
            .map_or(0, |offset| line_of(text, offset));
        check_supervisor(&raw.root).map_err(|(field, message)| ManifestError {
            file: path.to_owned(),
            line: root_line,
            field: format!("root.{field}"),
            message,
        })?;

        let mut names: HashSet<String> = HashSet::from([ROOT.to_owned()]);
        // Each supervisor's nesting depth (the root is 1), bounded so a deep chain is an error
        // here, not a stack overflow where the tree is built.
        let mut supervisors: HashMap<String, usize> = HashMap::from([(ROOT.to_owned(), 1)]);
        let mut children = Vec::with_capacity(raw.child.len());
        for child in &raw.child {
            let name = child.name.get_ref();
            if name.is_empty()
                || !name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            {
                return Err(at(
                    child.name.span(),
                    "child.name",
                    format!("{name:?} must be letters, digits, '-', '_' or '.'"),
                ));
            }
            if !names.insert(name.clone()) {
                return Err(at(
                    child.name.span(),
                    "child.name",
                    format!("{name:?} is used twice (names are unique in a host's tree)"),
                ));
            }
            let parent = match &child.parent {
                Some(parent) if !supervisors.contains_key(parent.get_ref()) => {
                    return Err(at(
                        parent.span(),
                        "child.parent",
                        format!(
                            "{:?} is not \"root\" or a supervisor defined above this child",
                            parent.get_ref()
                        ),
                    ))
                }
                Some(parent) => parent.get_ref().clone(),
                None => ROOT.to_owned(),
            };
            let kind = match (&child.actor, &child.supervisor) {
                (Some(kind), None) => {
                    check_actor(child).map_err(|(field, message)| {
                        at(child.name.span(), &format!("child.{field}"), message)
                    })?;
                    ChildKind::Actor(ActorChild {
                        kind: kind.get_ref().clone(),
                        args: child.args.clone(),
                        restart: child.restart,
                        heartbeat_ms: (child.heartbeat_ms > 0).then_some(child.heartbeat_ms),
                        shutdown_ms: child.shutdown_ms,
                        backoff: child.backoff,
                    })
                }
                (None, Some(settings)) => {
                    let depth = supervisors.get(&parent).map_or(1, |d| d + 1);
                    if depth > MAX_DEPTH {
                        return Err(at(
                            settings.span(),
                            "child.supervisor",
                            format!("supervisor {name:?} is nested {depth} deep; at most {MAX_DEPTH} levels are allowed"),
                        ));
                    }
                    check_supervisor(settings.get_ref()).map_err(|(field, message)| {
                        at(
                            settings.span(),
                            &format!("child.supervisor.{field}"),
                            message,
                        )
                    })?;
                    supervisors.insert(name.clone(), depth);
                    ChildKind::Supervisor(settings.get_ref().clone())
                }
                (Some(kind), Some(_)) => {
                    return Err(at(
                        kind.span(),
                        "child.actor",
                        format!("child {name:?} sets both `actor` and `supervisor`"),
                    ))
                }
                (None, None) => {
                    return Err(at(
                        child.name.span(),
                        "child",
                        format!(
                            "child {name:?} needs `actor = \"<kind>\"` or `supervisor = {{ ... }}`"
                        ),
                    ))
                }
            };
            children.push(Child {
                name: name.clone(),
                parent,
                kind,
            });
        }
        let mut bridged = HashSet::new();
        let mut bridges = Vec::with_capacity(raw.bridge.len());
        for bridge in &raw.bridge {
            let topic = bridge.topic.get_ref();
            if !bridged.insert(topic.clone()) {
                // One direction per topic and host, or the gateway would echo its own messages.
                return Err(at(
                    bridge.topic.span(),
                    "bridge.topic",
                    format!("{topic:?} is bridged twice"),
                ));
            }
            let named = match &bridge.limits {
                None => None,
                Some(name) => Some(TopicLimits::named(name.get_ref()).ok_or_else(|| {
                    at(
                        name.span(),
                        "bridge.limits",
                        format!(
                            "{:?} is not a limit set: one of {}",
                            name.get_ref(),
                            limit_names()
                        ),
                    )
                })?),
            };
            let limits = named.unwrap_or(TopicLimits::STATE);
            bridges.push(Bridge {
                topic: topic.clone(),
                direction: bridge.direction,
                limits,
                limits_named: named.is_some(),
                link: LinkClass::of(limits),
                line: line_of(text, bridge.topic.span().start),
            });
        }
        let (link, fleet) = match raw.link {
            Some(link) => {
                let (link, fleet) = Self::link(path, text, link)?;
                (Some(link), fleet)
            }
            None => (None, None),
        };
        let mut manifest = Self {
            path: path.to_owned(),
            host,
            prefix,
            link,
            fleet,
            root: raw.root,
            children,
            bridges,
        };
        manifest.resolve_bridges(&RUNTIME_TOPICS)?;
        Ok(manifest)
    }

    /// Gives every bridge of a topic declared in `declarations` its declared limits, and refuses
    /// a bridge that names other ones: the gateway would open the topic with other limits than
    /// its publishers and subscribers, which iceoryx2 refuses at run time. The runtime's own
    /// telemetry topics are resolved when the manifest is parsed; an application passes its own.
    pub fn resolve_bridges(
        &mut self,
        declarations: &[TopicDeclaration],
    ) -> Result<(), ManifestError> {
        for bridge in &mut self.bridges {
            let Some(declared) = declaration_of(declarations, &bridge.topic) else {
                continue;
            };
            if bridge.limits_named && declared.limits != bridge.limits {
                let name = |l: TopicLimits| l.name().unwrap_or("unnamed limits");
                return Err(ManifestError {
                    file: self.path.clone(),
                    line: bridge.line,
                    field: "bridge.limits".into(),
                    message: format!(
                        "{:?} is declared with {:?} limits ({}), the bridge names {:?}",
                        bridge.topic,
                        name(declared.limits),
                        declared.pattern,
                        name(bridge.limits)
                    ),
                });
            }
            bridge.limits = declared.limits;
            bridge.link = declared.link;
        }
        Ok(())
    }

    /// The `[link]` section, its TLS files and fleet manifests resolved against the manifest's
    /// folder.
    fn link(
        path: &Path,
        text: &str,
        raw: RawLink,
    ) -> Result<(LinkConfig, Option<Vec<PathBuf>>), ManifestError> {
        let at = |span: std::ops::Range<usize>, field: &str, message: String| ManifestError {
            file: path.to_owned(),
            line: line_of(text, span.start),
            field: field.to_owned(),
            message,
        };
        let folder = path.parent().unwrap_or(Path::new(""));
        let endpoints = || raw.listen.iter().chain(&raw.connect);
        let tls = match &raw.tls {
            Some(tls) => {
                if let Some(endpoint) = endpoints().find(|e| !e.starts_with(TLS_SCHEME)) {
                    return Err(at(
                        tls.span(),
                        "link.tls",
                        format!("endpoint {endpoint:?} is not TLS: with certificates every endpoint is \"{TLS_SCHEME}<ip>:<port>\""),
                    ));
                }
                let files = tls.get_ref();
                Some(LinkTls {
                    ca: folder.join(&files.ca),
                    cert: folder.join(&files.cert),
                    key: folder.join(&files.key),
                })
            }
            None => {
                if let Some(endpoint) = endpoints().find(|e| e.starts_with(TLS_SCHEME)) {
                    return Err(ManifestError {
                        file: path.to_owned(),
                        line: 0,
                        field: "link".into(),
                        message: format!("endpoint {endpoint:?} is TLS: name the certificates with `tls = {{ ca = ..., cert = ..., key = ... }}`"),
                    });
                }
                None
            }
        };
        let fleet = match &raw.fleet {
            Some(fleet) if tls.is_none() => {
                return Err(at(fleet.span(), "link.fleet", "access by host needs certificates that name the hosts: add `tls = { ... }`".into()))
            }
            Some(fleet) => Some(fleet.get_ref().iter().map(|p| folder.join(p)).collect()),
            None if tls.is_some() && raw.role == LinkRole::Router => {
                return Err(at(
                    raw.tls.as_ref().map_or(0..0, |t| t.span()),
                    "link.fleet",
                    "a router with tls admits only the hosts whose manifests it lists: add `fleet = [\"boat.toml\", ...]`".into(),
                ))
            }
            None => None,
        };
        Ok((
            LinkConfig {
                role: raw.role,
                listen: raw.listen,
                connect: raw.connect,
                tls,
            },
            fleet,
        ))
    }

    /// Checks every actor kind against those the binary carries.
    pub fn check_kinds(&self, known: &[&str]) -> Result<(), ManifestError> {
        for child in &self.children {
            if let ChildKind::Actor(actor) = &child.kind {
                if !known.contains(&actor.kind.as_str()) {
                    return Err(ManifestError {
                        file: self.path.clone(),
                        line: 0,
                        field: format!("child {:?}: actor", child.name),
                        message: format!(
                            "unknown actor kind {:?}; known kinds: {}",
                            actor.kind,
                            known.join(", ")
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

/// The ranges every number of a manifest must fall in; each error names its range.
pub mod limits {
    /// `within_s`: the restart-intensity window, seconds (finite; zero or less would turn
    /// intensity off, and the top is the supervisor's longest duration).
    pub const WITHIN_S: (f64, f64) = (0.001, 2_592_000.0);
    /// `max_restarts`.
    pub const MAX_RESTARTS: (u32, u32) = (0, 1_000_000);
    /// `heartbeat_ms` when not 0 (off).
    pub const HEARTBEAT_MS: (u64, u64) = (10, 86_400_000);
    /// `shutdown_ms`.
    pub const SHUTDOWN_MS: (u64, u64) = (1, 3_600_000);
    /// `backoff.initial_ms` and `backoff.max_ms` (which must also be at least `initial_ms`).
    pub const BACKOFF_MS: (u64, u64) = (0, 3_600_000);
    /// `backoff.reset_after_ms`.
    pub const RESET_AFTER_MS: (u64, u64) = (0, 86_400_000);
}

pub use flotilla_supervisor::MAX_DEPTH;

/// A field name and what is wrong with it.
type FieldError = (&'static str, String);

fn check_supervisor(settings: &SupervisorSettings) -> Result<(), FieldError> {
    let (min, max) = limits::WITHIN_S;
    let within = settings.within_s;
    if !(within.is_finite() && (min..=max).contains(&within)) {
        return Err((
            "within_s",
            format!("{within} is out of range: a finite number of seconds in [{min}, {max}]"),
        ));
    }
    in_range("max_restarts", settings.max_restarts, limits::MAX_RESTARTS)
}

fn check_actor(child: &RawChild) -> Result<(), FieldError> {
    if child.heartbeat_ms != 0 {
        in_range("heartbeat_ms", child.heartbeat_ms, limits::HEARTBEAT_MS)
            .map_err(|(field, message)| (field, format!("{message} (or 0 for no heartbeat)")))?;
    }
    in_range("shutdown_ms", child.shutdown_ms, limits::SHUTDOWN_MS)?;
    let backoff = &child.backoff;
    in_range("backoff.initial_ms", backoff.initial_ms, limits::BACKOFF_MS)?;
    in_range(
        "backoff.max_ms",
        backoff.max_ms,
        (backoff.initial_ms, limits::BACKOFF_MS.1),
    )?;
    in_range(
        "backoff.reset_after_ms",
        backoff.reset_after_ms,
        limits::RESET_AFTER_MS,
    )
}

fn in_range<T: PartialOrd + std::fmt::Display>(
    field: &'static str,
    value: T,
    (min, max): (T, T),
) -> Result<(), FieldError> {
    if value < min || value > max {
        return Err((field, format!("{value} is out of range [{min}, {max}]")));
    }
    Ok(())
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Manifest, ManifestError> {
        Manifest::parse(Path::new("test.toml"), text)
    }

    #[test]
    fn children_keep_file_order_and_default_to_root() {
        let m = parse(
            "host = \"demo\"\n[[child]]\nname = \"a\"\nactor = \"ticker\"\n[[child]]\nname = \"s\"\nsupervisor = { strategy = \"rest_for_one\" }\n[[child]]\nname = \"b\"\nparent = \"s\"\nactor = \"listener\"\n",
        )
        .unwrap();
        let names: Vec<_> = m
            .children
            .iter()
            .map(|c| (c.name.as_str(), c.parent.as_str()))
            .collect();
        assert_eq!(names, [("a", "root"), ("s", "root"), ("b", "s")]);
        assert_eq!(m.prefix, "demo");
    }

    #[test]
    fn duplicate_name_error_names_file_line_and_field() {
        let e = parse("host = \"h\"\n[[child]]\nname = \"a\"\nactor = \"x\"\n[[child]]\nname = \"a\"\nactor = \"y\"\n").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (6, "child.name"));
        assert!(e.to_string().starts_with("test.toml:6: child.name:"), "{e}");
    }

    #[test]
    fn unknown_field_is_reported_with_its_line() {
        let e = parse(
            "host = \"h\"\n[[child]]\nname = \"a\"\nactor = \"x\"\nrestrat = \"permanent\"\n",
        )
        .unwrap_err();
        assert_eq!(e.line, 5);
        assert!(e.message.contains("restrat"), "{e}");
    }

    #[test]
    fn parent_must_be_a_supervisor_defined_earlier() {
        let e = parse("host = \"h\"\n[[child]]\nname = \"a\"\nparent = \"later\"\nactor = \"x\"\n")
            .unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (4, "child.parent"));
    }

    #[test]
    fn bad_restart_type_is_rejected() {
        let e = parse(
            "host = \"h\"\n[[child]]\nname = \"a\"\nactor = \"x\"\nrestart = \"sometimes\"\n",
        )
        .unwrap_err();
        assert_eq!(e.line, 5);
    }

    #[test]
    fn unknown_kind_is_rejected_by_check_kinds() {
        let m = parse("host = \"h\"\n[[child]]\nname = \"a\"\nactor = \"warp-drive\"\n").unwrap();
        assert!(m
            .check_kinds(&["ticker"])
            .unwrap_err()
            .message
            .contains("warp-drive"));
    }

    fn field_error(body: &str) -> ManifestError {
        parse(&format!("host = \"h\"\n{body}")).expect_err("out of range")
    }

    #[test]
    fn within_s_that_is_infinite_nan_negative_or_zero_is_rejected_with_its_range() {
        for within in ["inf", "nan", "-10", "0", "1e300"] {
            let e = field_error(&format!("[root]\nwithin_s = {within}\n"));
            assert_eq!(
                (e.line, e.field.as_str()),
                (2, "root.within_s"),
                "{within}: {e}"
            );
            assert!(e.message.contains("[0.001, 2592000]"), "{e}");
        }
        let e = field_error("[[child]]\nname = \"s\"\nsupervisor = { within_s = -inf }\n");
        assert_eq!(e.field, "child.supervisor.within_s", "{e}");
    }

    #[test]
    fn worker_numbers_out_of_range_are_rejected_with_their_range() {
        let child = |setting: &str| {
            field_error(&format!(
                "[[child]]\nname = \"a\"\nactor = \"x\"\n{setting}\n"
            ))
        };
        for (setting, field) in [
            ("heartbeat_ms = 1", "child.heartbeat_ms"),
            ("heartbeat_ms = 9223372036854775807", "child.heartbeat_ms"),
            ("shutdown_ms = 0", "child.shutdown_ms"),
            (
                "backoff = { initial_ms = 9223372036854775807 }",
                "child.backoff.initial_ms",
            ),
            (
                "backoff = { initial_ms = 500, max_ms = 100 }",
                "child.backoff.max_ms",
            ),
            (
                "backoff = { reset_after_ms = 100000000000 }",
                "child.backoff.reset_after_ms",
            ),
        ] {
            let e = child(setting);
            assert_eq!(e.field, field, "{setting}: {e}");
            assert!(e.message.contains("out of range ["), "{e}");
        }
        assert!(field_error("[root]\nmax_restarts = 4000000000\n")
            .message
            .contains("[0, 1000000]"));
    }

    #[test]
    fn heartbeat_zero_still_means_off() {
        let m = parse("host = \"h\"\n[[child]]\nname = \"a\"\nactor = \"x\"\nheartbeat_ms = 0\n")
            .unwrap();
        assert!(matches!(&m.children[0].kind, ChildKind::Actor(a) if a.heartbeat_ms.is_none()));
    }

    fn nested(depth: usize) -> String {
        let mut text = String::from("host = \"h\"\n");
        for level in 1..depth {
            let parent = if level == 1 {
                "root".to_owned()
            } else {
                format!("s{}", level - 1)
            };
            text.push_str(&format!(
                "[[child]]\nname = \"s{level}\"\nparent = \"{parent}\"\nsupervisor = {{}}\n"
            ));
        }
        text
    }

    #[test]
    fn thousands_of_nested_supervisors_are_an_error_naming_the_limit_not_a_stack_overflow() {
        let e = parse(&nested(5_000)).expect_err("too deep");
        assert_eq!(e.field, "child.supervisor");
        assert!(
            e.message.contains(&format!("at most {MAX_DEPTH} levels")),
            "{e}"
        );
        assert!(
            parse(&nested(MAX_DEPTH)).is_ok(),
            "exactly the limit is accepted"
        );
        assert!(parse(&nested(MAX_DEPTH + 1)).is_err());
    }

    #[test]
    fn loading_an_endless_file_is_bounded() {
        let e = Manifest::load(Path::new("/dev/zero")).expect_err("endless");
        assert!(e.message.contains("larger than"), "{e}");
    }

    /// Every file of the fuzz corpus `manifest` (run-time checkout, not build-time).
    fn corpus() -> Vec<Vec<u8>> {
        let root = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        );
        let dir = root.join("../../fuzz/corpus/manifest");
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
            .filter(|bytes| std::str::from_utf8(bytes).is_ok_and(|text| parse(text).is_ok()))
            .count();
        assert!(parsed > 0, "the corpus holds valid manifests too");
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_the_manifest_parser(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..512)) {
            let _ = parse(&String::from_utf8_lossy(&bytes));
        }

        #[test]
        fn arbitrary_numbers_in_a_manifest_give_a_manifest_or_an_error(
            within in proptest::num::f64::ANY,
            restarts in proptest::num::u32::ANY,
            heartbeat in proptest::num::u64::ANY,
            initial in proptest::num::u64::ANY,
        ) {
            let text = format!(
                "host = \"h\"\n[root]\nwithin_s = {within:?}\nmax_restarts = {restarts}\n[[child]]\nname = \"a\"\nactor = \"x\"\nheartbeat_ms = {heartbeat}\nbackoff = {{ initial_ms = {initial} }}\n"
            );
            if let Ok(m) = parse(&text) {
                // What passes must be safe to turn into durations and deadlines.
                proptest::prop_assert!(m.root.within_s.is_finite() && m.root.within_s > 0.0);
                let spec = crate::launch::supervisor_spec(&m, Path::new("/bin/true"));
                proptest::prop_assert!(spec.intensity.within <= flotilla_supervisor::MAX_DURATION);
            }
        }
    }

    #[test]
    fn tls_paths_and_fleet_manifests_are_relative_to_the_manifest() {
        let m = Manifest::parse(
            Path::new("/etc/fleet/central.toml"),
            "host = \"c\"\n[link]\nrole = \"router\"\nlisten = [\"tls/127.0.0.1:7447\"]\n\
             tls = { ca = \"certs/ca.crt\", cert = \"certs/c.crt\", key = \"/keys/c.key\" }\nfleet = [\"boat.toml\"]\n",
        )
        .unwrap();
        let tls = m.link.unwrap().tls.unwrap();
        assert_eq!(tls.ca, Path::new("/etc/fleet/certs/ca.crt"));
        assert_eq!(tls.cert, Path::new("/etc/fleet/certs/c.crt"));
        assert_eq!(tls.key, Path::new("/keys/c.key"));
        assert_eq!(m.fleet.unwrap(), [Path::new("/etc/fleet/boat.toml")]);
    }

    #[test]
    fn a_link_with_certificates_accepts_only_tls_endpoints() {
        let e = parse(
            "host = \"b\"\n[link]\nrole = \"client\"\nconnect = [\"tcp/127.0.0.1:7447\"]\n\
             tls = { ca = \"ca.crt\", cert = \"b.crt\", key = \"b.key\" }\n",
        )
        .unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (5, "link.tls"));
        assert!(e.message.contains("tcp/127.0.0.1:7447"), "{e}");
        let e =
            parse("host = \"b\"\n[link]\nrole = \"client\"\nconnect = [\"tls/127.0.0.1:7447\"]\n")
                .unwrap_err();
        assert!(e.message.contains("name the certificates"), "{e}");
    }

    #[test]
    fn a_tls_router_must_list_its_fleet_and_a_fleet_needs_tls() {
        let e = parse(
            "host = \"c\"\n[link]\nrole = \"router\"\nlisten = [\"tls/127.0.0.1:7447\"]\n\
             tls = { ca = \"ca.crt\", cert = \"c.crt\", key = \"c.key\" }\n",
        )
        .unwrap_err();
        assert_eq!(e.field, "link.fleet");
        let e = parse("host = \"c\"\n[link]\nrole = \"router\"\nlisten = [\"tcp/127.0.0.1:7447\"]\nfleet = []\n").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (5, "link.fleet"));
    }

    const DECLARED: [TopicDeclaration; 3] = [
        TopicDeclaration::new("fleet/plans", TopicLimits::COMMANDS, 64),
        TopicDeclaration::new("boat/{}/pose", TopicLimits::STATE, 64),
        TopicDeclaration::new("boat/{}/plan", TopicLimits::STATE, 64)
            .crossing_as(LinkClass::Commands),
    ];

    #[test]
    fn a_bridge_naming_other_limits_than_its_topics_declaration_is_refused_at_its_line() {
        let mut m = parse("host = \"h\"\n[[bridge]]\ntopic = \"boat/1/pose\"\ndirection = \"in\"\n[[bridge]]\ntopic = \"fleet/plans\"\ndirection = \"out\"\nlimits = \"state\"\n").unwrap();
        let e = m.resolve_bridges(&DECLARED).unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (6, "bridge.limits"));
        assert!(e.message.contains("\"commands\""), "{e}");
    }

    #[test]
    fn bridges_take_their_topics_declared_limits_and_undeclared_topics_keep_the_named_ones() {
        let mut m = parse("host = \"h\"\n[[bridge]]\ntopic = \"fleet/plans\"\ndirection = \"out\"\n[[bridge]]\ntopic = \"boat/2/pose\"\ndirection = \"in\"\nlimits = \"state\"\n[[bridge]]\ntopic = \"user/log\"\ndirection = \"in\"\nlimits = \"fan_in\"\n[[bridge]]\ntopic = \"flotilla/telemetry/tree\"\ndirection = \"out\"\n").unwrap();
        m.resolve_bridges(&DECLARED).unwrap();
        let limits: Vec<TopicLimits> = m.bridges.iter().map(|b| b.limits).collect();
        let expected = [
            TopicLimits::COMMANDS,
            TopicLimits::STATE,
            TopicLimits::FAN_IN,
            TopicLimits::FAN_IN,
        ];
        assert_eq!(limits, expected);
    }

    #[test]
    fn bridges_cross_the_link_in_their_declarations_class_else_their_limits_class() {
        let mut m = parse("host = \"h\"\n[[bridge]]\ntopic = \"boat/3/plan\"\ndirection = \"in\"\n[[bridge]]\ntopic = \"boat/3/pose\"\ndirection = \"in\"\n[[bridge]]\ntopic = \"user/log\"\ndirection = \"out\"\nlimits = \"fan_in\"\n[[bridge]]\ntopic = \"user/orders\"\ndirection = \"out\"\nlimits = \"commands\"\n").unwrap();
        m.resolve_bridges(&DECLARED).unwrap();
        let classes: Vec<LinkClass> = m.bridges.iter().map(|b| b.link).collect();
        assert_eq!(
            classes,
            [
                LinkClass::Commands,
                LinkClass::State,
                LinkClass::Background,
                LinkClass::Commands,
            ]
        );
    }

    #[test]
    fn unknown_bridge_limits_are_refused_with_the_names_allowed() {
        let e = parse(
            "host = \"h\"\n[[bridge]]\ntopic = \"t\"\ndirection = \"in\"\nlimits = \"huge\"\n",
        )
        .unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (5, "bridge.limits"));
        assert!(e.message.contains("state, commands, fan_in"), "{e}");
    }

    #[test]
    fn same_topic_bridged_twice_is_rejected() {
        let e = parse("host = \"h\"\n[[bridge]]\ntopic = \"t\"\ndirection = \"in\"\n[[bridge]]\ntopic = \"t\"\ndirection = \"out\"\n").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (6, "bridge.topic"));
    }
}
