//! Default-deny access control for a zenoh router: what each certificate's common name may send
//! through it and receive from it, rendered as zenoh's `access_control` configuration.
//!
//! Flows are seen from the router: `Ingress` is what a peer sends to it (a put, a declaration, a
//! query), `Egress` what it forwards to that peer (a sample, a subscriber declaration, a reply).
//! Anything no grant covers is refused; a grant covers a message when one of its key
//! expressions includes the message's key (so a grant on `a/b` does not cover a subscriber on
//! `a/**`).

use serde::Serialize;

/// The direction of a message through the router, seen from the router.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Flow {
    /// From the peer to the router.
    Ingress,
    /// From the router to the peer.
    Egress,
}

/// The kinds of zenoh message a grant allows (zenoh's ACL message names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Message {
    /// A sample put on a key.
    Put,
    /// A subscriber's declaration.
    DeclareSubscriber,
    /// A query (a get).
    Query,
    /// A queryable's declaration.
    DeclareQueryable,
    /// A reply to a query.
    Reply,
    /// A liveliness token's declaration.
    LivelinessToken,
    /// A liveliness query (listing the live tokens).
    LivelinessQuery,
    /// A liveliness subscriber's declaration.
    DeclareLivelinessSubscriber,
}

/// One permission: the peer whose certificate names `subject` may pass `messages` on `key_exprs`
/// in `flow`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grant {
    /// The common name of the peer's TLS certificate.
    pub subject: String,
    /// Which way through the router the messages may pass.
    pub flow: Flow,
    /// The kinds of message allowed.
    pub messages: Vec<Message>,
    /// The key expressions the messages may be on.
    pub key_exprs: Vec<String>,
}

/// A router's whole access control: the grants; everything else is denied.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AccessPolicy {
    /// Every permission; whatever none covers is denied.
    pub grants: Vec<Grant>,
}

#[derive(Serialize)]
struct Rule<'a> {
    id: String,
    permission: &'static str,
    flows: [Flow; 1],
    messages: &'a [Message],
    key_exprs: &'a [String],
}

#[derive(Serialize)]
struct Subject<'a> {
    id: String,
    cert_common_names: [&'a str; 1],
}

#[derive(Serialize)]
struct Policy {
    rules: Vec<String>,
    subjects: [String; 1],
}

#[derive(Serialize)]
struct AclConfig<'a> {
    enabled: bool,
    default_permission: &'static str,
    rules: Vec<Rule<'a>>,
    subjects: Vec<Subject<'a>>,
    policies: Vec<Policy>,
}

impl AccessPolicy {
    /// zenoh's `access_control` section (JSON) for this policy, default permission deny.
    pub fn to_zenoh_json(&self) -> String {
        let mut names: Vec<&str> = self.grants.iter().map(|g| g.subject.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        let rules = self
            .grants
            .iter()
            .enumerate()
            .map(|(i, g)| Rule {
                id: format!("g{i}"),
                permission: "allow",
                flows: [g.flow],
                messages: &g.messages,
                key_exprs: &g.key_exprs,
            })
            .collect();
        let subjects = names
            .iter()
            .enumerate()
            .map(|(i, name)| Subject {
                id: format!("s{i}"),
                cert_common_names: [name],
            })
            .collect();
        let policies = names
            .iter()
            .enumerate()
            .map(|(i, name)| Policy {
                rules: self
                    .grants
                    .iter()
                    .enumerate()
                    .filter(|(_, g)| g.subject == *name)
                    .map(|(r, _)| format!("g{r}"))
                    .collect(),
                subjects: [format!("s{i}")],
            })
            .collect();
        let config = AclConfig {
            enabled: true,
            default_permission: "deny",
            rules,
            subjects,
            policies,
        };
        // Serialising plain strings, enums and vectors cannot fail.
        serde_json::to_string(&config).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_common_name_gets_one_subject_and_a_policy_with_exactly_its_grants() {
        let policy = AccessPolicy {
            grants: vec![
                Grant {
                    subject: "boat-1".into(),
                    flow: Flow::Ingress,
                    messages: vec![Message::Put],
                    key_exprs: vec!["a/b".into()],
                },
                Grant {
                    subject: "central".into(),
                    flow: Flow::Egress,
                    messages: vec![Message::Reply],
                    key_exprs: vec!["c/*".into()],
                },
                Grant {
                    subject: "boat-1".into(),
                    flow: Flow::Egress,
                    messages: vec![Message::DeclareSubscriber],
                    key_exprs: vec!["a/b".into()],
                },
            ],
        };
        let json: serde_json::Value = serde_json::from_str(&policy.to_zenoh_json()).unwrap();
        assert_eq!(json["enabled"], true);
        assert_eq!(json["default_permission"], "deny");
        assert_eq!(json["subjects"][0]["cert_common_names"][0], "boat-1");
        assert_eq!(
            json["policies"][0]["rules"],
            serde_json::json!(["g0", "g2"])
        );
        assert_eq!(json["policies"][1]["rules"], serde_json::json!(["g1"]));
        assert_eq!(json["rules"][2]["flows"], serde_json::json!(["egress"]));
        assert_eq!(
            json["rules"][2]["messages"],
            serde_json::json!(["declare_subscriber"])
        );
    }

    #[test]
    fn the_rendered_policy_is_accepted_by_zenoh() {
        let policy = AccessPolicy {
            grants: vec![Grant {
                subject: "boat-1".into(),
                flow: Flow::Ingress,
                messages: vec![
                    Message::LivelinessToken,
                    Message::DeclareLivelinessSubscriber,
                    Message::LivelinessQuery,
                ],
                key_exprs: vec!["flotilla/alive/boat-1/**".into()],
            }],
        };
        let mut config = zenoh::Config::default();
        config
            .insert_json5("access_control", &policy.to_zenoh_json())
            .unwrap();
    }
}
