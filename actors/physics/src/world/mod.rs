//! The pool: hulls, fixed obstacles, land-anchored pieces, contact, docking, disturbances.
//!
//! `World::step(dt, commands)` advances the pool by `dt` in equal substeps of at most
//! `WorldConfig::step_s`, so a given sequence of steps and commands reproduces the same run for the
//! same seed. Contact between hulls, with the pool walls and with obstacles is a penalty
//! spring-damper on the separating-axis overlap. Land-anchored pieces are module-sized bodies that
//! never move; passive modules (`World::recycle`, the paper's bridge VIII-3) float like a boat's
//! hull but have no thrusters. The connectors of both are passive: hooks always swept, and each
//! loop's winch closes to full tension as soon as a hook catches it.

mod body;
mod config;
mod connectors;
mod contact;
mod events;
mod pull_out;
mod recycle;
#[cfg(test)]
mod tests;

pub use body::BodyId;
pub use config::{ContactParams, PlaceError, StepError, WorldConfig, WorldError};
pub use connectors::Connection;
pub use events::{GroundTruth, WorldEvent};
pub use pull_out::PullError;
pub use recycle::RecycleError;

use std::collections::{BTreeMap, BTreeSet};

use flotilla_model::geometry::{Pose2, Rect, Wrench2};
use flotilla_model::hull::HullState;
use flotilla_model::polygon::ConvexPolygon;
use flotilla_model::{BoatCommand, HookState, WinchCommand};
use nalgebra::Vector2;

use self::body::{Body, BodyIndex};
use self::connectors::connector_margin;
use crate::broad_phase::BroadPhase;
use crate::disturbance::Disturbances;
use crate::docking::{DockingModel, Mechanism};

/// The simulated pool.
#[derive(Debug, Clone)]
pub struct World {
    config: WorldConfig,
    docking: DockingModel,
    disturbances: Disturbances,
    time_s: f64,
    bodies: Vec<Body>,
    index: BodyIndex,
    obstacles: Vec<(ConvexPolygon, Rect)>,
    connections: Vec<Connection>,
    touching: BTreeSet<(BodyId, BodyId)>,
    walls: BTreeSet<u32>,
    obstacle_contacts: BTreeSet<(u32, u32)>,
    struck: BTreeSet<(BodyId, u8, BodyId)>,
    /// Events of calls between steps, reported with the next step's.
    pending: Vec<WorldEvent>,
    // Per-substep scratch, kept to avoid allocating every step.
    wrenches: Vec<Wrench2>,
    corners: Vec<[Vector2<f64>; 8]>,
    boxes: Vec<Rect>,
    broad_phase: BroadPhase,
}

impl World {
    /// An empty pool of `config`; fails if a parameter of it is not valid.
    pub fn new(config: WorldConfig) -> Result<Self, WorldError> {
        if !config.pool.is_valid() {
            return Err(WorldError::BadPool);
        }
        if !(config.step_s.is_finite() && config.step_s > 0.0) {
            return Err(WorldError::BadStep(config.step_s));
        }
        let c = config.contact;
        if !(c.stiffness_n_m.is_finite()
            && c.stiffness_n_m >= 0.0
            && c.damping_n_s_m.is_finite()
            && c.damping_n_s_m >= 0.0)
        {
            return Err(WorldError::BadContact);
        }
        config.hull.validate()?;
        let docking = DockingModel::new(config.docking)?;
        let disturbances = Disturbances::new(config.disturbances, config.seed)?;
        Ok(Self {
            config,
            docking,
            disturbances,
            time_s: 0.0,
            bodies: Vec::new(),
            index: BodyIndex::default(),
            obstacles: Vec::new(),
            connections: Vec::new(),
            touching: BTreeSet::new(),
            walls: BTreeSet::new(),
            obstacle_contacts: BTreeSet::new(),
            struck: BTreeSet::new(),
            pending: Vec::new(),
            wrenches: Vec::new(),
            corners: Vec::new(),
            boxes: Vec::new(),
            broad_phase: BroadPhase::default(),
        })
    }

    fn check_place(&self, pose: &Pose2) -> Result<(), PlaceError> {
        if !pose.is_finite() {
            return Err(PlaceError::NonFinite(*pose));
        }
        if !self.config.pool.contains(pose.x, pose.y) {
            return Err(PlaceError::OutsidePool {
                x: pose.x,
                y: pose.y,
            });
        }
        Ok(())
    }

    /// Adds a boat at rest; its id is the number of boats added before it.
    pub fn add_boat(&mut self, pose: Pose2) -> Result<u32, PlaceError> {
        self.check_place(&pose)?;
        let boats = self.index.boats.len();
        let id = u32::try_from(boats).map_err(|_| PlaceError::TooMany(boats))?;
        self.index.boats.push(self.bodies.len());
        self.bodies.push(Body {
            id: BodyId::Boat(id),
            state: HullState::at_rest(pose),
            mechanism: Mechanism::new(&self.config.docking),
            fixed: false,
        });
        Ok(id)
    }

    /// Adds a land-anchored, module-sized piece (a ramp or pier end boats can dock to).
    pub fn add_anchored(&mut self, pose: Pose2) -> Result<u32, PlaceError> {
        self.check_place(&pose)?;
        let anchored = self.index.anchored.len();
        let id = u32::try_from(anchored).map_err(|_| PlaceError::TooMany(anchored))?;
        self.index.anchored.push(self.bodies.len());
        let mut mechanism = Mechanism::new(&self.config.docking);
        mechanism.hooks = [HookState::Swept; 2];
        self.bodies.push(Body {
            id: BodyId::Anchored(id),
            state: HullState::at_rest(pose),
            mechanism,
            fixed: true,
        });
        Ok(id)
    }

    /// Adds a fixed convex obstacle (world frame); returns its index.
    pub fn add_obstacle(&mut self, polygon: ConvexPolygon) -> u32 {
        let bounds = polygon.bounds();
        self.obstacles.push((polygon, bounds));
        u32::try_from(self.obstacles.len() - 1).unwrap_or(u32::MAX)
    }

    /// What the world was made with.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// The connector shapes.
    pub fn docking(&self) -> &DockingModel {
        &self.docking
    }

    /// Pool time (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Boats in the pool.
    pub fn boat_count(&self) -> usize {
        self.index.boats.len()
    }

    /// Boat `boat`'s hull state, if there is such a boat.
    pub fn boat(&self, boat: u32) -> Option<&HullState> {
        let index = self.index.of(BodyId::Boat(boat))?;
        Some(&self.bodies[index].state)
    }

    /// `body`'s connectors, if there is such a body.
    pub fn mechanism(&self, body: BodyId) -> Option<&Mechanism> {
        let index = self.index.of(body)?;
        Some(&self.bodies[index].mechanism)
    }

    /// Every passive module's pose, by module id.
    pub fn modules(&self) -> Vec<Pose2> {
        self.index
            .modules
            .iter()
            .map(|&index| self.bodies[index].state.pose)
            .collect()
    }

    /// Every boat's ground truth, by boat id.
    pub fn ground_truth(&self) -> Vec<GroundTruth> {
        self.index
            .boats
            .iter()
            .enumerate()
            .map(|(id, &index)| {
                let state = &self.bodies[index].state;
                GroundTruth {
                    boat: id as u32,
                    time_s: self.time_s,
                    pose: state.pose,
                    velocity: state.world_velocity(),
                }
            })
            .collect()
    }

    /// Advances the pool by `dt` seconds with one command per boat (by boat id).
    pub fn step(
        &mut self,
        dt: f64,
        commands: &[BoatCommand],
    ) -> Result<Vec<WorldEvent>, StepError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::BadDuration(dt));
        }
        if commands.len() != self.index.boats.len() {
            return Err(StepError::CommandCount {
                expected: self.index.boats.len(),
                got: commands.len(),
            });
        }
        for (boat, command) in commands.iter().enumerate() {
            let boat = boat as u32;
            if command.thrust_n.iter().any(|f| !f.is_finite()) {
                return Err(StepError::NonFiniteThrust { boat });
            }
            for winch in command.mechanism.winches {
                if let WinchCommand::Close { tension } = winch {
                    if !(0.0..=1.0).contains(&tension) {
                        return Err(StepError::BadTension { boat, tension });
                    }
                }
            }
        }
        let substeps = (dt / self.config.step_s).ceil().max(1.0) as usize;
        let h = dt / substeps as f64;
        let mut events = std::mem::take(&mut self.pending);
        for _ in 0..substeps {
            self.substep(h, commands, &mut events);
        }
        Ok(events)
    }

    fn substep(&mut self, h: f64, commands: &[BoatCommand], events: &mut Vec<WorldEvent>) {
        self.update_mechanisms(h, commands, events);
        let n = self.bodies.len();
        self.wrenches.clear();
        self.wrenches.resize(n, Wrench2::default());
        self.corners.clear();
        self.boxes.clear();
        let margin = connector_margin(&self.config.docking);
        for body in &self.bodies {
            let corners = self.config.hull.corners(&body.state.pose);
            self.boxes.push(Rect::bounding(&corners, margin));
            self.corners.push(corners);
        }

        for (boat, &index) in self.index.boats.iter().enumerate() {
            let body = &self.bodies[index];
            let thrust = self
                .config
                .thrusters
                .wrench(&self.config.thrusters.saturate(&commands[boat].thrust_n));
            let force = body.state.pose.rotate(thrust.force());
            self.wrenches[index] += Wrench2::new(force.x, force.y, thrust.yaw);
        }
        for (body, wrench) in self.bodies.iter().zip(&mut self.wrenches) {
            if !body.fixed {
                *wrench += self.disturbances.wrench_on(&body.state.pose);
            }
        }

        // Pairs in contact this substep, with the speed at which each pair is closing.
        let mut touching = BTreeMap::new();
        let mut struck = BTreeSet::new();
        let mut compliant = vec![[false; 2]; n];
        let mut broad_phase = std::mem::take(&mut self.broad_phase);
        for &(a, b) in broad_phase.overlapping_pairs(&self.boxes) {
            if self.bodies[a].fixed && self.bodies[b].fixed {
                continue;
            }
            self.hull_contact(a, b, &mut touching);
            self.hooks(a, b, &mut struck, &mut compliant, events);
            self.hooks(b, a, &mut struck, &mut compliant, events);
        }
        self.broad_phase = broad_phase;
        for (body, flags) in self.bodies.iter_mut().zip(&compliant) {
            for (hook, &blocked) in body.mechanism.hooks.iter_mut().zip(flags) {
                if *hook != HookState::Retracted {
                    *hook = if blocked {
                        HookState::CompliantRetraction
                    } else {
                        HookState::Swept
                    };
                }
            }
        }
        self.walls_and_obstacles(events);
        self.connection_forces();

        for (&(a, b), &closing_speed_m_s) in &touching {
            if !self.touching.contains(&(a, b)) {
                events.push(WorldEvent::ContactBegan {
                    a,
                    b,
                    closing_speed_m_s,
                });
            }
        }
        self.touching = touching.into_keys().collect();
        for key in struck.difference(&self.struck) {
            events.push(WorldEvent::HookStruck {
                male: key.0,
                struck: key.2,
            });
        }
        self.struck = struck;

        let current = self.disturbances.current();
        for (body, wrench) in self.bodies.iter_mut().zip(&self.wrenches) {
            if !body.fixed {
                body.state.step(&self.config.hull, h, *wrench, current);
            }
        }
        self.disturbances.advance(h);
        self.time_s += h;
    }
}
