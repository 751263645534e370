//! The pool's boundary with the wire: the simulator's truth and events as `flotilla/pool/truth`
//! carries them, and back for the simulated cameras.

use flotilla_messages::truth::{BoatTruth, Body, PoolEvent};
use flotilla_physics::{BodyId, GroundTruth, WorldEvent};

/// A boat's truth as the wire carries it.
pub fn boat_truth(truth: GroundTruth) -> BoatTruth {
    BoatTruth {
        boat: truth.boat,
        time_s: truth.time_s,
        pose: truth.pose,
        velocity: truth.velocity,
    }
}

/// A wire truth as the simulated cameras take it.
pub fn ground_truth(truth: BoatTruth) -> GroundTruth {
    GroundTruth {
        boat: truth.boat,
        time_s: truth.time_s,
        pose: truth.pose,
        velocity: truth.velocity,
    }
}

/// A body as the wire names it.
pub fn body(id: BodyId) -> Body {
    match id {
        BodyId::Boat(k) => Body::Boat(k),
        BodyId::Anchored(k) => Body::Anchored(k),
        BodyId::Module(k) => Body::Module(k),
    }
}

/// A world event as the wire carries it.
pub fn pool_event(event: WorldEvent) -> PoolEvent {
    match event {
        WorldEvent::Captured {
            male,
            female,
            hook,
            loop_index,
        } => PoolEvent::Captured {
            male: body(male),
            female: body(female),
            hook,
            loop_index,
        },
        WorldEvent::Docked { male, female } => PoolEvent::Docked {
            male: body(male),
            female: body(female),
        },
        WorldEvent::Released { male, female } => PoolEvent::Released {
            male: body(male),
            female: body(female),
        },
        WorldEvent::HookStruck { male, struck } => PoolEvent::HookStruck {
            male: body(male),
            struck: body(struck),
        },
        WorldEvent::ContactBegan {
            a,
            b,
            closing_speed_m_s,
        } => PoolEvent::ContactBegan {
            a: body(a),
            b: body(b),
            closing_speed_m_s,
        },
        WorldEvent::WallContact { boat } => PoolEvent::WallContact { boat },
        WorldEvent::ObstacleContact { boat, obstacle } => {
            PoolEvent::ObstacleContact { boat, obstacle }
        }
        WorldEvent::Recycled { boat, module } => PoolEvent::Recycled { boat, module },
    }
}
