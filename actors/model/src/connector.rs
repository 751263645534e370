//! The docking connector's commands and states (paper IV-B): what a boat tells its two hooks and
//! two loop winches, and what they report. The mechanism's physics lives in the simulator.

use serde::{Deserialize, Serialize};

/// Hook connector state (paper IV-B).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum HookState {
    /// Lying along the edge: catches nothing.
    #[default]
    Retracted,
    /// Swept out: catches a loop in its area of acceptance, and strikes a hull too close.
    Swept,
    /// Swept but folded back by a neighbour at zero distance; it still catches a loop there.
    CompliantRetraction,
}

/// Loop winch state (paper IV-B, VII-C).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum WinchState {
    /// Arms out, rope paid out: the loop can be caught.
    #[default]
    Extended,
    /// Drawing the rope in.
    Closing,
    /// Rope in, held at the commanded tension.
    Tensioned,
}

/// What a hook is told to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum HookCommand {
    /// Lie along the edge.
    #[default]
    Retract,
    /// Sweep out.
    Sweep,
}

/// What a loop's winch is told to do.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum WinchCommand {
    /// Arms out, rope paid out, so the loop can be caught (releases a caught one).
    #[default]
    Extend,
    /// Close and hold `tension`, a fraction of the winch's maximum in [0, 1].
    Close {
        /// The tension fraction, in [0, 1].
        tension: f64,
    },
}

/// Commands for both hooks and both winches of one module.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MechanismCommand {
    /// The two hooks, at x = -offset then +offset along the long axis.
    pub hooks: [HookCommand; 2],
    /// The two winches, at x = -offset then +offset along the long axis.
    pub winches: [WinchCommand; 2],
}
