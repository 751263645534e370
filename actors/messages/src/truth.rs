//! The pool's ground truth as it travels on `flotilla/pool/truth`: the wire's own copy of what the
//! simulator knows, so a change inside the simulator cannot change these bytes unseen (the pool
//! converts at its boundary; `tests/wire.rs` pins the encoding).

use flotilla_model::{Pose2, Twist2};
use serde::{Deserialize, Serialize};

/// A body in the pool, as truth frames name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Body {
    /// A motile boat, by boat id.
    Boat(u32),
    /// A land-anchored piece (a ramp), by the order it was added in.
    Anchored(u32),
    /// A passive (recycled) module, by module id.
    Module(u32),
}

/// The true state of one boat's hull.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoatTruth {
    /// The boat.
    pub boat: u32,
    /// Pool time of the truth (s).
    pub time_s: f64,
    /// The hull's world pose.
    pub pose: Pose2,
    /// World-frame velocity.
    pub velocity: Twist2,
}

/// Something that happened in the pool between two truth frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum PoolEvent {
    /// Hook `hook` of `male` caught loop `loop_index` of `female`.
    Captured {
        /// The body whose hook caught.
        male: Body,
        /// The body whose loop was caught.
        female: Body,
        /// Which of the male's two hooks.
        hook: u8,
        /// Which of the female's two loops.
        loop_index: u8,
    },
    /// The caught loop's winch reached its tension: the two are docked.
    Docked {
        /// The body whose hook holds the loop.
        male: Body,
        /// The body whose loop is held.
        female: Body,
    },
    /// The hook let go.
    Released {
        /// The body whose hook let go.
        male: Body,
        /// The body whose loop it held.
        female: Body,
    },
    /// A swept hook started striking another hull, pushing the two apart.
    HookStruck {
        /// The body whose hook struck.
        male: Body,
        /// The hull it struck.
        struck: Body,
    },
    /// Two hulls not joined by a connection started touching, `a < b`.
    ContactBegan {
        /// One hull.
        a: Body,
        /// The other hull.
        b: Body,
        /// How fast the hulls approached along the contact normal when they first overlapped
        /// (m/s, >= 0).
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
    /// Boat `boat` was replaced by passive module `module` (recycled into the structure).
    Recycled {
        /// The boat recycled.
        boat: u32,
        /// The passive module that took its place.
        module: u32,
    },
}
