//! What the raw iceoryx2 baselines of `bench ipc` share: written straight against iceoryx2's API,
//! so the ratio beside them is the cost of Flotilla's layer.

use flotilla_transports::iceoryx2;
use flotilla_transports::iceoryx2::port::listener::Listener;
use flotilla_transports::iceoryx2::port::notifier::Notifier;
use flotilla_transports::iceoryx2::prelude::{ipc, NodeBuilder, ServiceName, SignalHandlingMode};

/// An iceoryx2 error as an `anyhow` one.
pub fn raw_error(e: impl std::fmt::Debug) -> anyhow::Error {
    anyhow::anyhow!("{e:?}")
}

/// A node on `config` that leaves signals to the bench.
pub fn node(
    config: &iceoryx2::config::Config,
) -> anyhow::Result<iceoryx2::node::Node<ipc::Service>> {
    NodeBuilder::new()
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(raw_error)
}

/// The service name `name`.
pub fn service_name(name: &str) -> anyhow::Result<ServiceName> {
    name.try_into().map_err(raw_error)
}

/// One side's wake-up ports: a notifier on the event service of `send`, a listener on that of
/// `receive`.
pub fn wake_ports(
    node: &iceoryx2::node::Node<ipc::Service>,
    send: &str,
    receive: &str,
) -> anyhow::Result<(Notifier<ipc::Service>, Listener<ipc::Service>)> {
    let event = |name: &str| {
        node.service_builder(&service_name(name)?)
            .event()
            .open_or_create()
            .map_err(raw_error)
    };
    let notifier = event(send)?
        .notifier_builder()
        .create()
        .map_err(raw_error)?;
    let listener = event(receive)?
        .listener_builder()
        .create()
        .map_err(raw_error)?;
    Ok((notifier, listener))
}
