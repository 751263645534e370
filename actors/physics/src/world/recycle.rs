//! Recycling: a boat whose site is filled is replaced by a passive module that keeps its
//! connections (the paper's bridge, VIII-3), and the boat goes home.

use flotilla_model::geometry::Pose2;
use flotilla_model::hull::HullState;
use flotilla_model::polygon::penetration;
use thiserror::Error;

use crate::docking::Mechanism;

use super::body::{renamed, Body, BodyId};
use super::events::WorldEvent;
use super::World;

/// Why a boat cannot be recycled.
#[derive(Debug, Error, PartialEq)]
pub enum RecycleError {
    /// There is no boat of this id.
    #[error("there is no boat {0} to recycle")]
    UnknownBoat(u32),
    /// The boat's new pose is not finite.
    #[error("recycled boat's new pose {0:?} is not finite")]
    NonFinite(Pose2),
    /// The boat's hull at its new pose would not lie wholly inside the pool.
    #[error("recycled boat's hull at ({x}, {y}) would not lie wholly inside the pool")]
    OutsidePool {
        /// The new pose's x (m).
        x: f64,
        /// Its y (m).
        y: f64,
    },
    /// `body` is the boat itself when `to` overlaps its current place, where the module goes.
    #[error("recycled boat's hull at ({x}, {y}) would overlap {body:?}")]
    OverlapsBody {
        /// The new pose's x (m).
        x: f64,
        /// Its y (m).
        y: f64,
        /// The body it would overlap.
        body: BodyId,
    },
    /// The boat's hull at its new pose would overlap an obstacle.
    #[error("recycled boat's hull at ({x}, {y}) would overlap obstacle {obstacle}")]
    OverlapsObstacle {
        /// The new pose's x (m).
        x: f64,
        /// Its y (m).
        y: f64,
        /// The obstacle, by index.
        obstacle: u32,
    },
    /// The world already holds this many modules.
    #[error("the world already holds {0} modules")]
    TooMany(usize),
}

impl World {
    /// The paper's bridge operator (VIII-3): replaces boat `boat` by a passive module where it
    /// floats and reuses the boat.
    ///
    /// The module takes the boat's pose, velocity, connector state and every connection (and
    /// contact) the boat had, so the structure feels no swap: no `Released`, `Docked` or
    /// `ContactBegan` for them. The boat is then put at `to`, at rest, hooks retracted and winches
    /// extended; its commands from the next step on act on it there. Returns the module's id and
    /// reports `WorldEvent::Recycled` with the next step's events. `to` must put the whole hull
    /// inside the pool, clear of every obstacle and every other hull, the new module's included;
    /// on error nothing changes.
    pub fn recycle(&mut self, boat: u32, to: Pose2) -> Result<u32, RecycleError> {
        let boat_id = BodyId::Boat(boat);
        let index = self
            .index
            .of(boat_id)
            .ok_or(RecycleError::UnknownBoat(boat))?;
        self.check_recycle_place(&to)?;
        let modules = self.index.modules.len();
        let module = u32::try_from(modules).map_err(|_| RecycleError::TooMany(modules))?;
        let module_id = BodyId::Module(module);

        let old = &self.bodies[index];
        let (state, mechanism) = (old.state, old.mechanism);
        self.index.modules.push(self.bodies.len());
        self.bodies.push(Body {
            id: module_id,
            state,
            mechanism,
            fixed: false,
        });
        for c in &mut self.connections {
            c.male = renamed(c.male, boat_id, module_id);
            c.female = renamed(c.female, boat_id, module_id);
        }
        self.touching = std::mem::take(&mut self.touching)
            .into_iter()
            .map(|(a, b)| {
                let (a, b) = (
                    renamed(a, boat_id, module_id),
                    renamed(b, boat_id, module_id),
                );
                (a.min(b), a.max(b))
            })
            .collect();
        self.struck = std::mem::take(&mut self.struck)
            .into_iter()
            .map(|(male, hook, struck)| {
                (
                    renamed(male, boat_id, module_id),
                    hook,
                    renamed(struck, boat_id, module_id),
                )
            })
            .collect();
        // Wall and obstacle contacts are reported for boats only, and the boat leaves its own.
        self.walls.remove(&boat);
        self.obstacle_contacts.retain(|&(b, _)| b != boat);

        let body = &mut self.bodies[index];
        body.state = HullState::at_rest(to);
        body.mechanism = Mechanism::new(&self.config.docking);
        self.pending.push(WorldEvent::Recycled { boat, module });
        Ok(module)
    }

    fn check_recycle_place(&self, to: &Pose2) -> Result<(), RecycleError> {
        if !to.is_finite() {
            return Err(RecycleError::NonFinite(*to));
        }
        let (x, y) = (to.x, to.y);
        let corners = self.config.hull.corners(to);
        let pool = self.config.pool;
        if !corners.iter().all(|c| pool.contains(c.x, c.y)) {
            return Err(RecycleError::OutsidePool { x, y });
        }
        // Every body still sits where it is, so the boat's own place is where the module goes.
        for body in &self.bodies {
            if penetration(&corners, &self.config.hull.corners(&body.state.pose)).is_some() {
                return Err(RecycleError::OverlapsBody {
                    x,
                    y,
                    body: body.id,
                });
            }
        }
        for (o, (polygon, _)) in self.obstacles.iter().enumerate() {
            if penetration(&corners, polygon.vertices()).is_some() {
                let obstacle = u32::try_from(o).unwrap_or(u32::MAX);
                return Err(RecycleError::OverlapsObstacle { x, y, obstacle });
            }
        }
        Ok(())
    }
}
