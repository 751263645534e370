//! A hand in the pool: the operator lifts a module out of the structure (a fault to recover
//! from, or a test of the coordinator's belief in the world).

use thiserror::Error;

use super::{BodyId, HullState, Mechanism, World, WorldEvent};
use flotilla_model::geometry::Pose2;

/// Why nothing was pulled out.
#[derive(Debug, Error, PartialEq)]
pub enum PullError {
    /// No boat or passive module floats within reach.
    #[error("no boat or passive module floats within {reach_m} m of ({x}, {y})")]
    NothingThere {
        /// The x asked (m).
        x: f64,
        /// The y asked (m).
        y: f64,
        /// The reach (m).
        reach_m: f64,
    },
    /// A pulled-out boat's new pose is not finite or lies outside the pool.
    #[error("a pulled-out boat's new pose {0:?} is not finite or outside the pool")]
    BadPlace(Pose2),
}

impl World {
    /// Takes the boat or passive module nearest `(x, y)` (within `reach_m`) out of the structure:
    /// every connection it has is released (reported as `Released` with the next step's
    /// events). A passive module leaves the pool for good; a boat is put at rest at `to`, its
    /// connectors reset, to be commanded from there. Returns what was pulled out; on error
    /// nothing changes.
    pub fn pull_out(
        &mut self,
        x: f64,
        y: f64,
        reach_m: f64,
        to: Pose2,
    ) -> Result<BodyId, PullError> {
        let distance = |pose: &Pose2| (pose.x - x).hypot(pose.y - y);
        let (index, id) = self
            .bodies
            .iter()
            .enumerate()
            .filter(|(_, b)| !b.fixed && matches!(b.id, BodyId::Boat(_) | BodyId::Module(_)))
            .filter(|(_, b)| distance(&b.state.pose) <= reach_m)
            .min_by(|a, b| distance(&a.1.state.pose).total_cmp(&distance(&b.1.state.pose)))
            .map(|(index, b)| (index, b.id))
            .ok_or(PullError::NothingThere { x, y, reach_m })?;
        let boat = matches!(id, BodyId::Boat(_));
        if boat && !(to.is_finite() && self.config.pool.contains(to.x, to.y)) {
            return Err(PullError::BadPlace(to));
        }
        let released: Vec<(BodyId, BodyId)> = self
            .connections
            .iter()
            .filter(|c| c.male == id || c.female == id)
            .map(|c| (c.male, c.female))
            .collect();
        self.connections.retain(|c| c.male != id && c.female != id);
        self.touching.retain(|&(a, b)| a != id && b != id);
        self.struck
            .retain(|&(male, _, struck)| male != id && struck != id);
        for (male, female) in released {
            self.pending.push(WorldEvent::Released { male, female });
        }
        let body = &mut self.bodies[index];
        body.mechanism = Mechanism::new(&self.config.docking);
        if boat {
            body.state = HullState::at_rest(to);
        } else {
            // Out of the water: far north of the pool, where no camera sees it and nothing
            // touches it.
            let pool = self.config.pool;
            let away = Pose2::new(pool.min_x, pool.max_y + 100.0 + index as f64, 0.0);
            body.state = HullState::at_rest(away);
            body.fixed = true;
        }
        Ok(id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::WorldConfig;

    #[test]
    fn a_pulled_out_module_leaves_the_pool_and_a_pulled_out_boat_is_put_where_asked() {
        let mut world = World::new(WorldConfig::default()).unwrap();
        let boat = world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        let module = world.recycle(boat, Pose2::new(-2.0, 0.0, 0.0)).unwrap();
        let pool = world.config().pool;
        assert_eq!(
            world.pull_out(0.02, 0.0, 0.1, Pose2::default()),
            Ok(BodyId::Module(module))
        );
        let gone = world.modules()[module as usize];
        assert!(!pool.contains(gone.x, gone.y), "{gone:?}");
        let home = Pose2::new(3.0, -1.0, 0.0);
        assert_eq!(world.pull_out(-2.0, 0.0, 0.1, home), Ok(BodyId::Boat(boat)));
        assert_eq!(world.boat(boat).map(|b| b.pose), Some(home));
        assert!(matches!(
            world.pull_out(0.0, 0.0, 0.1, home),
            Err(PullError::NothingThere { .. })
        ));
        assert!(matches!(
            world.pull_out(3.0, -1.0, 0.1, Pose2::new(f64::NAN, 0.0, 0.0)),
            Err(PullError::BadPlace(_))
        ));
        world
            .step(0.1, &[flotilla_model::BoatCommand::default()])
            .unwrap();
        assert!(!pool.contains(world.modules()[0].x, world.modules()[0].y));
    }
}
