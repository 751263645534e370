//! Active stiffness (paper VIII-4): how a stiffness map reaches every docked boat's winches and
//! what the pool reports of the out-of-plane motion it gives.
//!
//! ```text
//! control plane / launcher ──fleet/stiffness──▶ stiffness actor ──boat/N/tension──▶ boat N
//!                                                     │                                 │ winch set points
//!                                                     └──fleet/tension──▶ pool ◀────────┘ actuation
//! pool ──pool/out_of_plane──▶ stiffness actor (docked joints, pool time), launcher (figures)
//! ```

use flotilla_transports::EncodedTopic;
use serde::{Deserialize, Serialize};

use crate::topics;

/// One connection's roll stiffness in a map: the connection whose male (hooks, south) side is
/// boat `male` and whose female (loop, north) side is boat `female`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConnectionStiffness {
    /// The boat whose hooks hold the joint (its south side).
    pub male: u32,
    /// The boat whose loop the hooks hold (its north side).
    pub female: u32,
    /// Roll stiffness of the joint (N m/rad at pool scale, per brick joint).
    pub roll_nm_rad: f64,
}

/// A stiffness map for every docked connection: `uniform` where `connections` says nothing
/// (`None`: those connections keep their set point).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StiffnessCommand {
    /// Roll stiffness of every connection not listed (N m/rad per brick joint).
    pub uniform: Option<f64>,
    /// Connections with a stiffness of their own.
    pub connections: Vec<ConnectionStiffness>,
}

/// Stiffness maps for the stiffness actor (control plane or launcher → stiffness actor). A state
/// topic: a restarted stiffness actor gets the latest map again on connecting.
pub fn stiffness_command_topic() -> EncodedTopic<StiffnessCommand> {
    topics::STIFFNESS.encoded()
}

/// One boat's winch tension set points, fractions of the winch's maximum (stiffness actor →
/// that boat). A newer `seq` replaces an older one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TensionSetPoint {
    /// The boat the set points are for.
    pub boat: u32,
    /// Order of the set points: a newer one replaces an older one.
    pub seq: u64,
    /// Per winch (loop), in [0, 1].
    pub winches: [f64; 2],
}

/// A boat's tension set points (stiffness actor → that boat, across the link).
pub fn boat_tension_topic(boat: u32) -> EncodedTopic<TensionSetPoint> {
    topics::BOAT_TENSION.encoded_for(boat)
}

/// Every set point of one stiffness command, with the pool time it was commanded at, so the pool
/// can tell when the command is in effect (stiffness actor → pool).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TensionOrder {
    /// The order's number, as in its set points.
    pub seq: u64,
    /// Pool time the stiffness actor received the command (its latest out-of-plane frame's).
    pub commanded_s: f64,
    /// Every boat's set points.
    pub set_points: Vec<TensionSetPoint>,
}

/// Tension orders (stiffness actor → pool).
pub fn tension_order_topic() -> EncodedTopic<TensionOrder> {
    topics::TENSION_ORDER.encoded()
}

/// One floating body's out-of-plane state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModuleMotion {
    /// Boat id (passive modules are not reported).
    pub boat: u32,
    /// Heave, up (m).
    pub heave_m: f64,
    /// Roll about the long axis (rad).
    pub roll_rad: f64,
    /// Pitch about the short axis (rad).
    pub pitch_rad: f64,
}

/// One docked joint between two boats.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointMotion {
    /// The boat whose hook holds the joint.
    pub male: u32,
    /// The boat whose loop the hook holds.
    pub female: u32,
    /// The female's winch holding the male's hook.
    pub loop_index: u8,
    /// The winch's tension fraction now.
    pub tension: f64,
    /// The joint's roll stiffness at that tension (N m/rad).
    pub roll_nm_rad: f64,
    /// Relative vertical motion across the joint now, the larger of its two ends (m, signed).
    pub relative_m: f64,
}

/// When the pool's connections reached a tension order's set points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TensionApplied {
    /// The order's number.
    pub seq: u64,
    /// Pool time it was commanded (s).
    pub commanded_s: f64,
    /// Pool time every connection had reached it (s).
    pub applied_s: f64,
}

/// The pool's out-of-plane state: heave, roll and pitch of every boat in the regular wave and the
/// relative motion of every docked joint (pool → stiffness actor, launcher).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutOfPlaneFrame {
    /// Pool time of the frame (s).
    pub time_s: f64,
    /// Every boat's out-of-plane state.
    pub modules: Vec<ModuleMotion>,
    /// Every docked joint's state.
    pub joints: Vec<JointMotion>,
    /// The latest order the connections have reached, if any.
    pub applied: Option<TensionApplied>,
}

/// The pool's out-of-plane frames (pool → stiffness actor, launcher).
pub fn out_of_plane_topic() -> EncodedTopic<OutOfPlaneFrame> {
    topics::OUT_OF_PLANE.encoded()
}
