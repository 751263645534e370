//! The boat's actuators behind a trait: a real boat drives its jets and servos, the simulated one
//! sends the same commands to the pool.

use flotilla_messages::fleet::{boat_actuation_topic, BoatActuation};
use flotilla_model::BoatCommand;
use flotilla_runtime::{ActorError, Setup};
use flotilla_transports::EncodedPublisher;
use thiserror::Error;

/// The actuators of a boat could not be driven.
#[derive(Debug, Error)]
#[error("boat {boat}: actuators not driven: {reason}")]
pub struct HardwareError {
    /// The boat whose actuators failed.
    pub boat: u32,
    /// Why they could not be driven.
    pub reason: String,
}

/// The jets, hooks and winches of one boat.
pub trait HardwareInterface {
    /// Applies `command` (jet forces, hook and winch commands) from fleet time `time_s` on.
    fn drive(&mut self, time_s: f64, command: &BoatCommand) -> Result<(), HardwareError>;
}

/// The simulated boat's actuators: every command goes to the pool on the boat's actuation topic.
pub struct SimHardware {
    boat: u32,
    actuation: EncodedPublisher<BoatActuation>,
}

impl SimHardware {
    /// Opens boat `boat`'s actuation topic.
    pub fn open(setup: &Setup<'_>, boat: u32) -> Result<Self, ActorError> {
        Ok(Self {
            boat,
            actuation: setup.publish_encoded(&boat_actuation_topic(boat))?,
        })
    }
}

impl HardwareInterface for SimHardware {
    fn drive(&mut self, time_s: f64, command: &BoatCommand) -> Result<(), HardwareError> {
        let message = BoatActuation {
            boat: self.boat,
            time_s,
            command: *command,
        };
        self.actuation.send(&message).map_err(|e| HardwareError {
            boat: self.boat,
            reason: e.to_string(),
        })
    }
}
