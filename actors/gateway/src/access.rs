//! Who may publish and subscribe what, derived from the fleet's manifests: the router's
//! default-deny zenoh access control, and the origin check every gateway applies to frames.
//!
//! A host's certificate names the host, and every key names a host: a bridged topic travels under
//! `flotilla/from/<publisher>/<topic>`, liveliness under `flotilla/alive/<host>`, control queries
//! under `flotilla/control/<host>`. So a host may put only under its own name and only the topics
//! its manifest bridges `out`, subscribe only to the topics it bridges `in`, announce liveliness
//! only under its own name and answer control queries only for itself; only the router's host and
//! the operator certificate may query a host's control or list liveliness. Topics need not name a
//! host themselves (`flotilla/boat/3/plan` names a boat, not a computer): the grants list every
//! bridged topic exactly, so the key's publisher chunk is what ties a sample to a certificate.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use flotilla_runtime::manifest::{Direction, Manifest, ManifestError};
use flotilla_transports::access::{AccessPolicy, Flow, Grant, Message};
use flotilla_transports::remote::LinkRole;

use crate::frame::{wire_key, wire_pattern};
use crate::liveliness::host_key;

/// The common name of the operator's certificate (`flotilla certs issue DIR operator`): it may
/// query every host's control, as the router's host may.
pub const OPERATOR: &str = "operator";

/// Why a fleet's rule set cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum FleetAccessError {
    /// A manifest of the fleet does not load.
    #[error("fleet manifest: {0}")]
    Load(#[from] ManifestError),
    /// Two manifests name the same host.
    #[error("host {host:?} is named by both {} and {}", first.display(), second.display())]
    DuplicateHost {
        /// The host named twice.
        host: String,
        /// The first manifest that names it.
        first: PathBuf,
        /// The second manifest that names it.
        second: PathBuf,
    },
    /// A manifest names its host as the operator, whose name is reserved.
    #[error("{}: the host name {OPERATOR:?} is reserved for the operator's certificate", path.display())]
    ReservedName {
        /// The manifest that uses the name.
        path: PathBuf,
    },
    /// A manifest bridges a topic that is not a plain zenoh key.
    #[error("{}: topic {topic:?} is not a plain zenoh key (chunks must be non-empty, without '*', '$', '?' or '#')", path.display())]
    TopicNotPlain {
        /// The manifest that bridges the topic.
        path: PathBuf,
        /// The topic that is not a plain key.
        topic: String,
    },
}

#[derive(Debug, Default, Clone, PartialEq, Eq)]
struct Bridges {
    out: BTreeSet<String>,
    inbound: BTreeSet<String>,
}

/// The bridges of every host in a fleet, and which of them routes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FleetAccess {
    router: Option<String>,
    hosts: BTreeMap<String, Bridges>,
}

impl FleetAccess {
    /// The rule set of `own` and the manifests its `[link] fleet` lists; `None` when it lists none.
    pub fn load(own: &Manifest) -> Result<Option<Self>, FleetAccessError> {
        let Some(paths) = &own.fleet else {
            return Ok(None);
        };
        let mut manifests = vec![own.clone()];
        for path in paths {
            manifests.push(Manifest::load(path)?);
        }
        Self::from_manifests(&manifests).map(Some)
    }

    /// The rule set of these manifests (one per host).
    pub fn from_manifests(manifests: &[Manifest]) -> Result<Self, FleetAccessError> {
        let mut hosts = BTreeMap::new();
        let mut paths: BTreeMap<&str, &PathBuf> = BTreeMap::new();
        let mut router = None;
        for manifest in manifests {
            if manifest.host == OPERATOR {
                return Err(FleetAccessError::ReservedName {
                    path: manifest.path.clone(),
                });
            }
            if let Some(first) = paths.insert(&manifest.host, &manifest.path) {
                return Err(FleetAccessError::DuplicateHost {
                    host: manifest.host.clone(),
                    first: first.clone(),
                    second: manifest.path.clone(),
                });
            }
            if manifest
                .link
                .as_ref()
                .is_some_and(|l| l.role == LinkRole::Router)
            {
                router = Some(manifest.host.clone());
            }
            let mut bridges = Bridges::default();
            for bridge in &manifest.bridges {
                if !is_plain_key(&bridge.topic) {
                    return Err(FleetAccessError::TopicNotPlain {
                        path: manifest.path.clone(),
                        topic: bridge.topic.clone(),
                    });
                }
                let side = if bridge.direction == Direction::Out {
                    &mut bridges.out
                } else {
                    &mut bridges.inbound
                };
                side.insert(bridge.topic.trim_start_matches('/').to_owned());
            }
            hosts.insert(manifest.host.clone(), bridges);
        }
        Ok(Self { router, hosts })
    }

    /// Whether `host`'s manifest bridges `topic` out, so a frame claiming `host` may carry it.
    pub fn may_publish(&self, host: &str, topic: &str) -> bool {
        self.hosts
            .get(host)
            .is_some_and(|b| b.out.contains(topic.trim_start_matches('/')))
    }

    /// How many hosts the rule set knows.
    pub fn hosts(&self) -> usize {
        self.hosts.len()
    }

    /// The router's access control. The router host's own gateway is the router's local session,
    /// which zenoh does not filter, so its topics need no grants; its control session and its
    /// commands (as those of the operator) do.
    pub fn policy(&self) -> AccessPolicy {
        let mut grants = Vec::new();
        let mut grant = |subject: &str, flow, messages: &[Message], key_exprs: Vec<String>| {
            if !key_exprs.is_empty() {
                grants.push(Grant {
                    subject: subject.to_owned(),
                    flow,
                    messages: messages.to_vec(),
                    key_exprs,
                });
            }
        };
        for (host, bridges) in &self.hosts {
            if self.router.as_deref() != Some(host.as_str()) {
                let out = || bridges.out.iter();
                let inbound = || bridges.inbound.iter();
                grant(
                    host,
                    Flow::Ingress,
                    &[Message::Put],
                    out().map(|t| wire_key(host, t)).collect(),
                );
                // Tells a publisher that someone listens, or zenoh's write filter drops its puts.
                grant(
                    host,
                    Flow::Egress,
                    &[Message::DeclareSubscriber],
                    out().map(|t| wire_pattern(t)).collect(),
                );
                grant(
                    host,
                    Flow::Ingress,
                    &[Message::DeclareSubscriber],
                    inbound().map(|t| wire_pattern(t)).collect(),
                );
                grant(
                    host,
                    Flow::Egress,
                    &[Message::Put],
                    inbound().map(|t| wire_pattern(t)).collect(),
                );
            }
            let alive = host_key(host);
            grant(
                host,
                Flow::Ingress,
                &[Message::LivelinessToken],
                vec![alive.clone(), format!("{alive}/**")],
            );
            let control = control_key(host);
            grant(
                host,
                Flow::Ingress,
                &[Message::DeclareQueryable, Message::Reply],
                vec![control.clone()],
            );
            grant(host, Flow::Egress, &[Message::Query], vec![control]);
        }
        let commanders = self.router.iter().map(String::as_str).chain([OPERATOR]);
        for commander in commanders {
            grant(
                commander,
                Flow::Ingress,
                &[Message::Query],
                vec![control_key("*")],
            );
            grant(
                commander,
                Flow::Egress,
                &[Message::Reply, Message::DeclareQueryable],
                vec![control_key("*")],
            );
            grant(
                commander,
                Flow::Ingress,
                &[
                    Message::LivelinessQuery,
                    Message::DeclareLivelinessSubscriber,
                ],
                vec![host_key("**")],
            );
            grant(
                commander,
                Flow::Egress,
                &[Message::LivelinessToken],
                vec![host_key("**")],
            );
        }
        AccessPolicy { grants }
    }
}

/// The control queryable's key of `host` (as the control plane declares it).
fn control_key(host: &str) -> String {
    format!("flotilla/control/{host}")
}

/// A zenoh key without wildcards, empty chunks or verbatim markers.
fn is_plain_key(topic: &str) -> bool {
    let topic = topic.trim_start_matches('/');
    !topic.is_empty()
        && topic
            .split('/')
            .all(|chunk| !chunk.is_empty() && !chunk.contains(['*', '$', '?', '#']))
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    fn manifest(host: &str, role: &str, bridges: &[(&str, &str)]) -> Manifest {
        let mut text = format!("host = \"{host}\"\n[link]\nrole = \"{role}\"\n");
        for (topic, direction) in bridges {
            text.push_str(&format!(
                "[[bridge]]\ntopic = \"{topic}\"\ndirection = \"{direction}\"\n"
            ));
        }
        Manifest::parse(Path::new(&format!("{host}.toml")), &text).unwrap()
    }

    fn fleet() -> FleetAccess {
        FleetAccess::from_manifests(&[
            manifest(
                "central",
                "router",
                &[
                    ("flotilla/boat/1/plan", "out"),
                    ("flotilla/boat/1/actuation", "in"),
                ],
            ),
            manifest(
                "b1",
                "client",
                &[
                    ("flotilla/boat/1/plan", "in"),
                    ("flotilla/boat/1/actuation", "out"),
                ],
            ),
            manifest("b2", "client", &[("flotilla/boat/2/plan", "in")]),
        ])
        .unwrap()
    }

    fn granted(policy: &AccessPolicy, subject: &str, flow: Flow, message: Message) -> Vec<String> {
        let mut keys: Vec<String> = policy
            .grants
            .iter()
            .filter(|g| g.subject == subject && g.flow == flow && g.messages.contains(&message))
            .flat_map(|g| g.key_exprs.clone())
            .collect();
        keys.sort();
        keys
    }

    #[test]
    fn a_host_may_put_only_its_out_topics_under_its_own_name() {
        let policy = fleet().policy();
        assert_eq!(
            granted(&policy, "b1", Flow::Ingress, Message::Put),
            ["flotilla/from/b1/flotilla/boat/1/actuation"]
        );
        assert!(granted(&policy, "b2", Flow::Ingress, Message::Put).is_empty());
    }

    #[test]
    fn a_host_subscribes_and_receives_only_its_in_topics() {
        let policy = fleet().policy();
        assert_eq!(
            granted(&policy, "b1", Flow::Ingress, Message::DeclareSubscriber),
            ["flotilla/from/*/flotilla/boat/1/plan"]
        );
        assert_eq!(
            granted(&policy, "b2", Flow::Egress, Message::Put),
            ["flotilla/from/*/flotilla/boat/2/plan"]
        );
    }

    #[test]
    fn liveliness_only_under_ones_own_name_and_control_only_for_oneself() {
        let policy = fleet().policy();
        assert_eq!(
            granted(&policy, "b2", Flow::Ingress, Message::LivelinessToken),
            ["flotilla/alive/b2", "flotilla/alive/b2/**"]
        );
        assert_eq!(
            granted(&policy, "b2", Flow::Ingress, Message::DeclareQueryable),
            ["flotilla/control/b2"]
        );
        assert!(granted(&policy, "b2", Flow::Ingress, Message::Query).is_empty());
    }

    #[test]
    fn only_the_router_host_and_the_operator_may_query_control() {
        let policy = fleet().policy();
        let queriers: BTreeSet<&str> = policy
            .grants
            .iter()
            .filter(|g| g.flow == Flow::Ingress && g.messages.contains(&Message::Query))
            .map(|g| g.subject.as_str())
            .collect();
        assert_eq!(queriers, BTreeSet::from(["central", OPERATOR]));
        // The router's bridges are its own local session's: no topic grants for its certificate.
        assert!(granted(&policy, "central", Flow::Ingress, Message::Put).is_empty());
    }

    #[test]
    fn a_frame_may_claim_only_a_host_that_bridges_its_topic_out() {
        let fleet = fleet();
        assert!(fleet.may_publish("central", "flotilla/boat/1/plan"));
        assert!(fleet.may_publish("b1", "/flotilla/boat/1/actuation"));
        assert!(!fleet.may_publish("b2", "flotilla/boat/1/actuation"));
        assert!(!fleet.may_publish("b1", "flotilla/boat/1/plan"));
        assert!(!fleet.may_publish("boat-99", "flotilla/boat/1/actuation"));
    }

    #[test]
    fn duplicate_hosts_the_operator_name_and_wildcard_topics_are_refused() {
        let b = manifest("b1", "client", &[]);
        assert!(matches!(
            FleetAccess::from_manifests(&[b.clone(), b]),
            Err(FleetAccessError::DuplicateHost { .. })
        ));
        let operator = manifest(OPERATOR, "client", &[]);
        assert!(matches!(
            FleetAccess::from_manifests(&[operator]),
            Err(FleetAccessError::ReservedName { .. })
        ));
        let wild = manifest("b1", "client", &[("flotilla/*/x", "in")]);
        assert!(matches!(
            FleetAccess::from_manifests(&[wild]),
            Err(FleetAccessError::TopicNotPlain { .. })
        ));
    }
}
