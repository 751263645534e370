//! Liveliness tokens: one for the host, one per actor whose iceoryx2 node is alive, so the other
//! side of the link sees who is up without asking.

use std::collections::BTreeMap;

use flotilla_transports::remote::LivelinessToken;
use flotilla_transports::remote::RemoteSession;
use flotilla_transports::Deployment;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::prelude::{ipc, CallbackProgression, Node};

/// The liveliness key of a host, and of an actor on it.
pub fn host_key(host: &str) -> String {
    format!("flotilla/alive/{host}")
}

/// The liveliness key of actor `actor` on host `host`.
pub fn actor_key(host: &str, actor: &str) -> String {
    format!("flotilla/alive/{host}/actor/{actor}")
}

/// The liveliness tokens this host holds: its own and one per live actor.
pub struct Liveliness {
    host: String,
    _host_token: LivelinessToken,
    actor_tokens: BTreeMap<String, LivelinessToken>,
}

impl Liveliness {
    /// Declares the host's own token on `session`; actor tokens come with [`Liveliness::refresh`].
    pub fn declare(
        session: &RemoteSession,
        host: &str,
    ) -> Result<Self, flotilla_transports::remote::RemoteError> {
        Ok(Self {
            host: host.to_owned(),
            _host_token: session.liveliness_token(&host_key(host))?,
            actor_tokens: BTreeMap::new(),
        })
    }

    /// Matches the actor tokens to the deployment's live iceoryx2 nodes: a token for every new
    /// one, and dropping a token withdraws it for the actors that died.
    pub fn refresh(&mut self, session: &RemoteSession, deployment: &Deployment) {
        let mut alive = Vec::new();
        let listed = Node::<ipc::Service>::list(deployment.iceoryx2_config(), |state| {
            if let NodeState::Alive(view) = state {
                if let Some(details) = view.details() {
                    alive.push(details.name().as_str().to_owned());
                }
            }
            CallbackProgression::Continue
        });
        if let Err(e) = listed {
            tracing::warn!(target: "flotilla::gateway", error = ?e, "cannot list local actors");
            return;
        }
        self.actor_tokens.retain(|name, _| alive.contains(name));
        for name in alive {
            if self.actor_tokens.contains_key(&name) || !is_key_safe(&name) {
                continue;
            }
            match session.liveliness_token(&actor_key(&self.host, &name)) {
                Ok(token) => {
                    self.actor_tokens.insert(name, token);
                }
                Err(e) => {
                    tracing::warn!(target: "flotilla::gateway", error = %e, "liveliness token not declared")
                }
            }
        }
    }
}

/// zenoh key chunks may not hold wildcards or separators.
fn is_key_safe(name: &str) -> bool {
    !name.is_empty() && !name.contains(['*', '$', '?', '#', '/'])
}
