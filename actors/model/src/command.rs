//! What a boat's actuators are told each control step.

use serde::{Deserialize, Serialize};

use crate::connector::MechanismCommand;

/// What one boat's actuators are told for the next step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BoatCommand {
    /// Force of each jet (N), in `ThrusterLayout` order; clamped to the jets' limit.
    pub thrust_n: [f64; 4],
    /// What the hooks and winches are told.
    pub mechanism: MechanismCommand,
}

impl BoatCommand {
    /// What the actuators do once their controller has gone quiet: the jets stop, and the hook
    /// and winch motors hold their last command. A winch that paid its loop out instead would
    /// have it caught by whatever hook lies below, a ramp's passive one included.
    pub fn jets_off(self) -> BoatCommand {
        BoatCommand {
            thrust_n: [0.0; 4],
            mechanism: self.mechanism,
        }
    }
}
