//! A stiffness map put on a running host's stiffness command topic from outside the actor: the
//! control plane's `stiffness` request (`flotilla stiffness set`) ends here.

use flotilla_messages::stiffness::StiffnessCommand;

/// How long the control plane's stiffness publisher stays up after sending, so the stiffness
/// actor takes the map before the publisher's connection goes.
const STIFFNESS_LINGER: std::time::Duration = std::time::Duration::from_millis(300);

/// Checks a stiffness map and puts it on the stiffness actor's command topic of the host with
/// this prefix; the error says what failed (the control plane's reply carries it as text).
pub fn send_command(prefix: &str, command: &StiffnessCommand) -> Result<(), String> {
    crate::map::validate(command).map_err(|e| e.to_string())?;
    let deployment = flotilla_transports::Deployment::new(prefix).map_err(|e| e.to_string())?;
    let node = deployment
        .node("control-stiffness")
        .map_err(|e| format!("cannot open an iceoryx2 node: {e}"))?;
    let mut publisher = flotilla_transports::EncodedPublisher::open(
        &node,
        &flotilla_messages::stiffness::stiffness_command_topic(),
    )
    .map_err(|e| format!("cannot open the stiffness topic: {e}"))?;
    publisher
        .send(command)
        .map_err(|e| format!("stiffness map not sent: {e}"))?;
    tracing::info!(uniform = ?command.uniform, connections = command.connections.len(), "stiffness map sent");
    std::thread::sleep(STIFFNESS_LINGER);
    Ok(())
}
