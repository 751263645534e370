//! Which topics exist on a host: the publish-subscribe services of its iceoryx2 deployment.

use iceoryx2::prelude::{ipc, CallbackProgression};
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern;
use iceoryx2::service::Service as _;

use crate::deployment::Deployment;

/// The services of a deployment could not be listed.
#[derive(Debug, thiserror::Error)]
#[error("cannot list the topics of prefix {prefix:?}: {reason}")]
pub struct DiscoveryError {
    /// The deployment's prefix.
    pub prefix: String,
    /// What iceoryx2 said.
    pub reason: String,
}

/// The names of every topic (publish-subscribe service) of `deployment`, sorted, each once.
pub fn topic_names(deployment: &Deployment) -> Result<Vec<String>, DiscoveryError> {
    let mut names = Vec::new();
    ipc::Service::list(deployment.iceoryx2_config(), |service| {
        if let MessagingPattern::PublishSubscribe(_) = service.static_details.messaging_pattern() {
            names.push(service.static_details.name().as_str().to_owned());
        }
        CallbackProgression::Continue
    })
    .map_err(|e| DiscoveryError {
        prefix: deployment.prefix().to_owned(),
        reason: format!("{e:?}"),
    })?;
    names.sort();
    names.dedup();
    Ok(names)
}
