//! What the world reports: events of a step, and each boat's ground truth.

use flotilla_model::geometry::{Pose2, Twist2};
use serde::{Deserialize, Serialize};

use super::body::BodyId;

/// Things that happened during a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WorldEvent {
    /// Hook `hook` of `male` caught loop `loop_index` of `female`.
    Captured {
        /// The body whose hook caught.
        male: BodyId,
        /// The body whose loop was caught.
        female: BodyId,
        /// Which of the male's two hooks.
        hook: u8,
        /// Which of the female's two loops.
        loop_index: u8,
    },
    /// The caught loop's winch reached its tension: the two are docked.
    Docked {
        /// The body whose hook holds the loop.
        male: BodyId,
        /// The body whose loop is held.
        female: BodyId,
    },
    /// The hook let go.
    Released {
        /// The body whose hook let go.
        male: BodyId,
        /// The body whose loop it held.
        female: BodyId,
    },
    /// A swept hook started striking another hull, pushing the two apart.
    HookStruck {
        /// The body whose hook struck.
        male: BodyId,
        /// The hull it struck.
        struck: BodyId,
    },
    /// Two hulls not joined by a connection started touching, `a < b`.
    ContactBegan {
        /// One hull.
        a: BodyId,
        /// The other hull.
        b: BodyId,
        /// How fast the hulls approached along the contact normal, at the contact point, in the
        /// substep they first overlapped (>= 0).
        closing_speed_m_s: f64,
    },
    /// A boat started touching the pool wall.
    WallContact {
        /// The boat.
        boat: u32,
    },
    /// A boat started touching a fixed obstacle.
    ObstacleContact {
        /// The boat.
        boat: u32,
        /// The obstacle, by index.
        obstacle: u32,
    },
    /// `World::recycle` replaced boat `boat` by passive module `module`; reported with the next
    /// step's events.
    Recycled {
        /// The boat recycled.
        boat: u32,
        /// The passive module that took its place.
        module: u32,
    },
}

/// Ground truth of one boat: for the cameras only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// The boat.
    pub boat: u32,
    /// Pool time of the truth (s).
    pub time_s: f64,
    /// The hull's world pose.
    pub pose: Pose2,
    /// World-frame velocity.
    pub velocity: Twist2,
}
