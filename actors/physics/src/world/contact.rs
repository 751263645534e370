//! Penalty contact between hulls, and of hulls with the pool walls and fixed obstacles.

use std::collections::{BTreeMap, BTreeSet};

use flotilla_model::geometry::Wrench2;
use flotilla_model::polygon::{centroid, penetration};
use nalgebra::Vector2;

use super::body::BodyId;
use super::events::WorldEvent;
use super::World;

impl World {
    /// Applies `force` (world) at world point `at` to body `index`.
    pub(super) fn push(&mut self, index: usize, force: Vector2<f64>, at: Vector2<f64>) {
        let lever = at - self.bodies[index].state.pose.position();
        self.wrenches[index] += Wrench2::from_force_at(force, lever);
    }

    pub(super) fn hull_contact(
        &mut self,
        a: usize,
        b: usize,
        touching: &mut BTreeMap<(BodyId, BodyId), f64>,
    ) {
        // Hulls farther apart than a diagonal cannot overlap: spare the separating-axis test.
        let hull = &self.config.hull;
        let diagonal_squared = hull.length_m * hull.length_m + hull.width_m * hull.width_m;
        let apart = self.bodies[b].state.pose.position() - self.bodies[a].state.pose.position();
        if apart.norm_squared() > diagonal_squared {
            return;
        }
        let Some(overlap) = penetration(&self.corners[a], &self.corners[b]) else {
            return;
        };
        let normal = overlap.normal;
        // The contact point: between the deepest corner of each hull into the other.
        let deepest_a = self.corners[a]
            .iter()
            .copied()
            .max_by(|p, q| p.dot(&normal).total_cmp(&q.dot(&normal)))
            .unwrap_or_else(|| centroid(&self.corners[a]));
        let deepest_b = self.corners[b]
            .iter()
            .copied()
            .min_by(|p, q| p.dot(&normal).total_cmp(&q.dot(&normal)))
            .unwrap_or_else(|| centroid(&self.corners[b]));
        let at = (deepest_a + deepest_b) / 2.0;
        let closing = (self.bodies[b].state.point_velocity(at)
            - self.bodies[a].state.point_velocity(at))
        .dot(&normal);
        let c = self.config.contact;
        let magnitude = (c.stiffness_n_m * overlap.depth - c.damping_n_s_m * closing).max(0.0);
        self.push(b, normal * magnitude, at);
        self.push(a, -normal * magnitude, at);
        let (ida, idb) = (self.bodies[a].id, self.bodies[b].id);
        if !self.connected(ida, idb) {
            // `closing` is the separation rate: negative while the hulls approach.
            touching.insert((ida.min(idb), ida.max(idb)), (-closing).max(0.0));
        }
    }

    pub(super) fn walls_and_obstacles(&mut self, events: &mut Vec<WorldEvent>) {
        let c = self.config.contact;
        let pool = self.config.pool;
        let mut walls = BTreeSet::new();
        let mut obstacle_contacts = BTreeSet::new();
        for index in 0..self.bodies.len() {
            if self.bodies[index].fixed {
                continue;
            }
            // Modules feel walls and obstacles too; the events are about boats.
            let boat = match self.bodies[index].id {
                BodyId::Boat(boat) => Some(boat),
                _ => None,
            };
            for k in 0..self.corners[index].len() {
                let corner = self.corners[index][k];
                let outside = Vector2::new(
                    (pool.min_x - corner.x).max(0.0) - (corner.x - pool.max_x).max(0.0),
                    (pool.min_y - corner.y).max(0.0) - (corner.y - pool.max_y).max(0.0),
                );
                if outside == Vector2::zeros() {
                    continue;
                }
                let depth = outside.norm();
                let normal = outside / depth;
                let closing = self.bodies[index].state.point_velocity(corner).dot(&normal);
                let magnitude = (c.stiffness_n_m * depth - c.damping_n_s_m * closing).max(0.0);
                self.push(index, normal * magnitude, corner);
                walls.extend(boat);
            }
            for o in 0..self.obstacles.len() {
                if !self.obstacles[o].1.overlaps(&self.boxes[index]) {
                    continue;
                }
                let Some(overlap) =
                    penetration(self.obstacles[o].0.vertices(), &self.corners[index])
                else {
                    continue;
                };
                let normal = overlap.normal;
                let at = self.corners[index]
                    .iter()
                    .copied()
                    .min_by(|p, q| p.dot(&normal).total_cmp(&q.dot(&normal)))
                    .unwrap_or_else(|| self.bodies[index].state.pose.position());
                let closing = -self.bodies[index].state.point_velocity(at).dot(&normal);
                let magnitude =
                    (c.stiffness_n_m * overlap.depth + c.damping_n_s_m * closing).max(0.0);
                self.push(index, normal * magnitude, at);
                obstacle_contacts.extend(boat.map(|boat| (boat, o as u32)));
            }
        }
        for &boat in walls.difference(&self.walls) {
            events.push(WorldEvent::WallContact { boat });
        }
        for &(boat, obstacle) in obstacle_contacts.difference(&self.obstacle_contacts) {
            events.push(WorldEvent::ObstacleContact { boat, obstacle });
        }
        self.walls = walls;
        self.obstacle_contacts = obstacle_contacts;
    }
}
