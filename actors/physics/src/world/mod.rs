//! The pool: hulls, fixed obstacles, land-anchored pieces, contact, docking, disturbances.
//!
//! `World::step(dt, commands)` advances the pool by `dt` in equal substeps of at most
//! `WorldConfig::step_s`, so a given sequence of steps and commands reproduces the same run for the
//! same seed. Contact between hulls, with the pool walls and with obstacles is a penalty
//! spring-damper on the separating-axis overlap. Land-anchored pieces are module-sized bodies that
//! never move; passive modules (`World::recycle`, the paper's bridge VIII-3) float like a boat's
//! hull but have no thrusters. The connectors of both are passive: hooks always swept, and each
//! loop's winch closes to full tension as soon as a hook catches it.

mod pull_out;

pub use pull_out::PullError;

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::broad_phase::BroadPhase;
use crate::disturbance::{DisturbanceError, DisturbanceParams, Disturbances};
use crate::docking::{
    DockingError, DockingModel, DockingParams, HookContact, HookDrive, Mechanism,
};
use flotilla_model::geometry::{
    centroid, cross, penetration, ConvexPolygon, Pose2, Rect, Twist2, Wrench2,
};
use flotilla_model::hull::{HullParams, HullParamsError, HullState};
use flotilla_model::thrusters::ThrusterLayout;
use flotilla_model::{
    BoatCommand, HookCommand, HookState, MechanismCommand, WinchCommand, WinchState,
};

/// A body in the pool.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum BodyId {
    /// A motile boat, by boat id.
    Boat(u32),
    /// A land-anchored piece, by the order it was added in.
    Anchored(u32),
    /// A passive module, created by `World::recycle`.
    Module(u32),
}

impl BodyId {
    /// Only boats have motors on their hooks; land-anchored pieces and modules have springs.
    pub fn hook_drive(self) -> HookDrive {
        match self {
            BodyId::Boat(_) => HookDrive::Motor,
            BodyId::Anchored(_) | BodyId::Module(_) => HookDrive::Spring,
        }
    }
}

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

/// Penalty contact between hulls, walls and obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactParams {
    /// Stiffness of the penalty spring per metre of overlap (N/m).
    pub stiffness_n_m: f64,
    /// Damping of the penalty spring (N s/m).
    pub damping_n_s_m: f64,
}

impl Default for ContactParams {
    /// Stiff enough that a 0.2 m/s impact sinks about 1 cm, damped to about a third of critical.
    fn default() -> Self {
        Self {
            stiffness_n_m: 2000.0,
            damping_n_s_m: 40.0,
        }
    }
}

/// Everything the pool is made with: walls, substep, hull, jets, connectors, disturbances, contact
/// and seed.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldConfig {
    /// The pool walls.
    pub pool: Rect,
    /// Largest integration substep (s).
    pub step_s: f64,
    /// Every hull's parameters (boats, anchored pieces and modules alike).
    pub hull: HullParams,
    /// Every boat's jets.
    pub thrusters: ThrusterLayout,
    /// The connectors' geometry and stiffness.
    pub docking: DockingParams,
    /// Current, gusts and waves.
    pub disturbances: DisturbanceParams,
    /// Contact between hulls, walls and obstacles.
    pub contact: ContactParams,
    /// Seed of the disturbances' random streams (gusts, wave phase).
    pub seed: u64,
}

impl Default for WorldConfig {
    /// The paper's 12.8 m x 3.7 m camera workspace centred at the origin, 10 ms steps, pool
    /// disturbances, seed 0.
    fn default() -> Self {
        let hull = HullParams::default();
        Self {
            pool: Rect::centred(0.0, 0.0, 12.8, 3.7),
            step_s: 0.01,
            hull,
            thrusters: ThrusterLayout::default(),
            docking: DockingParams::for_hull(&hull),
            disturbances: DisturbanceParams::pool(),
            contact: ContactParams::default(),
            seed: 0,
        }
    }
}

/// Why a world cannot be made.
#[derive(Debug, Error, PartialEq)]
pub enum WorldError {
    /// The pool rectangle is empty or not finite.
    #[error("pool rectangle is empty or not finite")]
    BadPool,
    /// The integration substep is not finite and positive (s).
    #[error("integration step {0} s must be finite and positive")]
    BadStep(f64),
    /// A contact parameter is not finite or is negative.
    #[error("contact parameters must be finite and not negative")]
    BadContact,
    /// The hull parameters are not valid.
    #[error(transparent)]
    Hull(#[from] HullParamsError),
    /// The docking parameters are not valid.
    #[error(transparent)]
    Docking(#[from] DockingError),
    /// The disturbance parameters are not valid.
    #[error(transparent)]
    Disturbance(#[from] DisturbanceError),
}

/// Why a body cannot be placed.
#[derive(Debug, Error, PartialEq)]
pub enum PlaceError {
    /// The pose is not finite.
    #[error("pose {0:?} is not finite")]
    NonFinite(Pose2),
    /// The pose lies outside the pool.
    #[error("pose ({x}, {y}) lies outside the pool")]
    OutsidePool {
        /// Its x (m).
        x: f64,
        /// Its y (m).
        y: f64,
    },
    /// The world already holds this many bodies of the kind.
    #[error("the world already holds {0} bodies of this kind")]
    TooMany(usize),
}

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

/// Why a step was refused.
#[derive(Debug, Error, PartialEq)]
pub enum StepError {
    /// The step is not finite and positive (s).
    #[error("step {0} s must be finite and positive")]
    BadDuration(f64),
    /// There is not one command per boat.
    #[error("{got} commands for {expected} boats")]
    CommandCount {
        /// Boats in the world.
        expected: usize,
        /// Commands given.
        got: usize,
    },
    /// A boat's jet force is not finite.
    #[error("boat {boat} commanded a non-finite thrust")]
    NonFiniteThrust {
        /// The boat.
        boat: u32,
    },
    /// A boat's winch tension lies outside [0, 1].
    #[error("boat {boat} commanded winch tension {tension}, it must lie in [0, 1]")]
    BadTension {
        /// The boat.
        boat: u32,
        /// The tension.
        tension: f64,
    },
}

/// A hook holding a loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Connection {
    /// The body whose hook holds.
    pub male: BodyId,
    /// The body whose loop is held.
    pub female: BodyId,
    /// Which of the male's two hooks.
    pub hook: u8,
    /// Which of the female's two loops.
    pub loop_index: u8,
    /// Whether `Docked` was reported for it.
    pub docked: bool,
}

#[derive(Debug, Clone)]
struct Body {
    id: BodyId,
    state: HullState,
    mechanism: Mechanism,
    /// Land-anchored: never moves.
    fixed: bool,
}

/// Body index of each boat, anchored piece and module, by id.
#[derive(Debug, Clone, Default)]
struct BodyIndex {
    boats: Vec<usize>,
    anchored: Vec<usize>,
    modules: Vec<usize>,
}

impl BodyIndex {
    fn of(&self, id: BodyId) -> Option<usize> {
        let (list, i) = match id {
            BodyId::Boat(i) => (&self.boats, i),
            BodyId::Anchored(i) => (&self.anchored, i),
            BodyId::Module(i) => (&self.modules, i),
        };
        list.get(i as usize).copied()
    }
}

/// Passive connectors: hooks always swept, a held loop's winch closed to full tension.
fn passive_command(connections: &[Connection], body: BodyId) -> MechanismCommand {
    let winch = |l: u8| {
        if connections
            .iter()
            .any(|c| c.female == body && c.loop_index == l)
        {
            WinchCommand::Close { tension: 1.0 }
        } else {
            WinchCommand::Extend
        }
    };
    MechanismCommand {
        hooks: [HookCommand::Sweep; 2],
        winches: [winch(0), winch(1)],
    }
}

/// `id` with `from` renamed to `to`.
fn renamed(id: BodyId, from: BodyId, to: BodyId) -> BodyId {
    if id == from {
        to
    } else {
        id
    }
}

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

/// How far beyond its hull a body's connectors reach, for the broad phase.
fn connector_margin(params: &DockingParams) -> f64 {
    params.hook_reach_m + params.loop_reach_m + 0.01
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

    /// Every hook holding a loop now.
    pub fn connections(&self) -> &[Connection] {
        &self.connections
    }

    /// Docks every pair of bodies placed within `tolerance_m` (and 2 degrees) of a docked pose
    /// (a raft laid out already assembled): each such hook holds its loop, swept, and the loop's
    /// winch is drawn in and held at `tension` (a fraction, clamped to [0, 1]). Returns how many
    /// connections were made; `Docked` is reported with the next step's events.
    pub fn dock_placed(&mut self, tolerance_m: f64, tension: f64) -> usize {
        let tension = if tension.is_finite() {
            tension.clamp(0.0, 1.0)
        } else {
            1.0
        };
        let mut made = 0;
        for male in 0..self.bodies.len() {
            for female in 0..self.bodies.len() {
                if male == female || (self.bodies[male].fixed && self.bodies[female].fixed) {
                    continue;
                }
                let relative = self.bodies[female]
                    .state
                    .pose
                    .relative_to(&self.bodies[male].state.pose);
                let (male_id, female_id) = (self.bodies[male].id, self.bodies[female].id);
                for hook in 0..2u8 {
                    for loop_index in 0..2u8 {
                        let docked = self.docking.docked_pose(hook as usize, loop_index as usize);
                        let close = (relative.x - docked.x).hypot(relative.y - docked.y)
                            <= tolerance_m
                            && (relative.heading - docked.heading).abs() <= 2f64.to_radians();
                        let taken = self.connections.iter().any(|c| {
                            (c.male == male_id && c.hook == hook)
                                || (c.female == female_id && c.loop_index == loop_index)
                        });
                        if !close || taken {
                            continue;
                        }
                        self.connections.push(Connection {
                            male: male_id,
                            female: female_id,
                            hook,
                            loop_index,
                            docked: true,
                        });
                        self.bodies[male].mechanism.hooks[hook as usize] = HookState::Swept;
                        let winch = &mut self.bodies[female].mechanism.winches[loop_index as usize];
                        winch.state = WinchState::Tensioned;
                        winch.rope_m = 0.0;
                        winch.tension = tension;
                        self.pending.push(WorldEvent::Docked {
                            male: male_id,
                            female: female_id,
                        });
                        made += 1;
                    }
                }
            }
        }
        made
    }

    /// Whether two bodies are joined by a connection (either way round).
    pub fn connected(&self, a: BodyId, b: BodyId) -> bool {
        self.connections
            .iter()
            .any(|c| (c.male == a && c.female == b) || (c.male == b && c.female == a))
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

    fn update_mechanisms(
        &mut self,
        h: f64,
        commands: &[BoatCommand],
        events: &mut Vec<WorldEvent>,
    ) {
        let params = self.config.docking;
        for index in 0..self.bodies.len() {
            let command = match self.bodies[index].id {
                BodyId::Boat(id) => commands[id as usize].mechanism,
                passive @ (BodyId::Anchored(_) | BodyId::Module(_)) => {
                    passive_command(&self.connections, passive)
                }
            };
            self.bodies[index].mechanism.apply(&params, &command, h);
        }
        let (bodies, index, docking) = (&self.bodies, &self.index, &self.docking);
        let mechanism_of = |id: BodyId| index.of(id).map(|i| bodies[i].mechanism);
        let slipped_off_passive = |c: &Connection| {
            if c.male.hook_drive() == HookDrive::Motor {
                return false;
            }
            let (Some(m), Some(f)) = (index.of(c.male), index.of(c.female)) else {
                return false;
            };
            let relative = bodies[f].state.pose.relative_to(&bodies[m].state.pose);
            docking.slips_off_passive_hook(c.hook as usize, c.loop_index as usize, &relative)
        };
        self.connections.retain(|c| {
            let held = mechanism_of(c.male).is_some_and(|m| m.hook_ready(c.hook as usize))
                && !slipped_off_passive(c);
            if !held {
                events.push(WorldEvent::Released {
                    male: c.male,
                    female: c.female,
                });
            }
            held
        });
        for c in &mut self.connections {
            let tensioned = mechanism_of(c.female)
                .is_some_and(|m| m.winches[c.loop_index as usize].state == WinchState::Tensioned);
            if tensioned && !c.docked {
                c.docked = true;
                events.push(WorldEvent::Docked {
                    male: c.male,
                    female: c.female,
                });
            }
        }
    }

    /// Applies `force` (world) at world point `at` to body `index`.
    fn push(&mut self, index: usize, force: Vector2<f64>, at: Vector2<f64>) {
        let lever = at - self.bodies[index].state.pose.position();
        self.wrenches[index] += Wrench2::from_force_at(force, lever);
    }

    fn hull_contact(&mut self, a: usize, b: usize, touching: &mut BTreeMap<(BodyId, BodyId), f64>) {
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

    /// Hooks of `male` against the hull and loops of `female`.
    fn hooks(
        &mut self,
        male: usize,
        female: usize,
        struck: &mut BTreeSet<(BodyId, u8, BodyId)>,
        compliant: &mut [[bool; 2]],
        events: &mut Vec<WorldEvent>,
    ) {
        let mechanism = &self.bodies[male].mechanism;
        if !(mechanism.hook_ready(0) || mechanism.hook_ready(1)) {
            return;
        }
        let relative = self.bodies[female]
            .state
            .pose
            .relative_to(&self.bodies[male].state.pose);
        let params = *self.docking.params();
        // Only a module on the male's north side can meet its hooks.
        if relative.y <= 0.0
            || relative.position().norm() > params.hull_length_m + 2.0 * connector_margin(&params)
        {
            return;
        }
        let (male_id, female_id) = (self.bodies[male].id, self.bodies[female].id);
        for hook in 0..2u8 {
            let h = hook as usize;
            if !self.bodies[male].mechanism.hook_ready(h)
                || self
                    .connections
                    .iter()
                    .any(|c| c.male == male_id && c.hook == hook)
            {
                continue;
            }
            let male_pose = self.bodies[male].state.pose;
            match self
                .docking
                .hook_contact(h, male_id.hook_drive(), &relative)
            {
                HookContact::Strike { normal, depth } => {
                    let force = male_pose.rotate(normal) * (params.strike_stiffness_n_m * depth);
                    let anchor = male_pose.transform_point(self.docking.hook_anchor(h));
                    self.push(female, force, anchor);
                    self.push(male, -force, anchor);
                    struck.insert((male_id, hook, female_id));
                    continue;
                }
                HookContact::Compliant => {
                    let force = male_pose.rotate(Vector2::new(0.0, params.compliant_force_n));
                    let anchor = male_pose.transform_point(self.docking.hook_anchor(h));
                    self.push(female, force, anchor);
                    self.push(male, -force, anchor);
                    compliant[male][h] = true;
                }
                HookContact::Clear => {}
            }
            for loop_index in 0..2u8 {
                let l = loop_index as usize;
                let free = !self
                    .connections
                    .iter()
                    .any(|c| c.female == female_id && c.loop_index == loop_index);
                if free
                    && self.bodies[female].mechanism.loop_catchable(l)
                    && self.docking.catches(h, l, &relative)
                {
                    self.connections.push(Connection {
                        male: male_id,
                        female: female_id,
                        hook,
                        loop_index,
                        docked: false,
                    });
                    events.push(WorldEvent::Captured {
                        male: male_id,
                        female: female_id,
                        hook,
                        loop_index,
                    });
                    break;
                }
            }
        }
    }

    fn walls_and_obstacles(&mut self, events: &mut Vec<WorldEvent>) {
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

    fn connection_forces(&mut self) {
        let params = *self.docking.params();
        for k in 0..self.connections.len() {
            let connection = self.connections[k];
            let find = |id: BodyId| self.index.of(id);
            let (Some(m), Some(f)) = (find(connection.male), find(connection.female)) else {
                continue;
            };
            let (male, female) = (&self.bodies[m], &self.bodies[f]);
            let winch = female.mechanism.winches[connection.loop_index as usize];
            let (stiffness, yaw_stiffness) = female
                .mechanism
                .connection_stiffness(&params, connection.loop_index as usize);
            let p_male = male
                .state
                .pose
                .transform_point(self.docking.hook_anchor(connection.hook as usize));
            let p_female = female
                .state
                .pose
                .transform_point(self.docking.loop_anchor(connection.loop_index as usize));
            let d = p_female - p_male;
            let distance = d.norm();
            let mut force = Vector2::zeros();
            if distance > winch.rope_m && distance > 1e-12 {
                let along = d / distance;
                let stretch_rate = (female.state.point_velocity(p_female)
                    - male.state.point_velocity(p_male))
                .dot(&along);
                let pull =
                    stiffness * (distance - winch.rope_m) + params.damping_n_s_m * stretch_rate;
                force = along * pull.max(0.0);
            }
            let twist = flotilla_model::geometry::wrap_angle(
                female.state.pose.heading - male.state.pose.heading,
            );
            let spin = female.state.velocity.yaw - male.state.velocity.yaw;
            let tension = winch.tension;
            let moment = yaw_stiffness * twist + tension * params.yaw_damping_n_m_s * spin;
            let male_lever = p_male - male.state.pose.position();
            let female_lever = p_female - female.state.pose.position();
            self.wrenches[m] += Wrench2::new(force.x, force.y, cross(male_lever, force) + moment);
            self.wrenches[f] +=
                Wrench2::new(-force.x, -force.y, cross(female_lever, -force) - moment);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn calm_world() -> World {
        World::new(WorldConfig {
            disturbances: DisturbanceParams::calm(),
            ..WorldConfig::default()
        })
        .unwrap()
    }

    fn forward(force: f64) -> BoatCommand {
        // Pure surge: all four jets equal (see `thrusters`).
        BoatCommand {
            thrust_n: [force; 4],
            ..BoatCommand::default()
        }
    }

    #[test]
    fn the_same_seed_and_steps_reproduce_the_same_run() {
        let run = |seed: u64| {
            let mut world = World::new(WorldConfig {
                seed,
                ..WorldConfig::default()
            })
            .unwrap();
            for i in 0..5 {
                world
                    .add_boat(Pose2::new(-2.0 + i as f64 * 0.6, 0.1 * i as f64, 0.2))
                    .unwrap();
            }
            let commands = vec![forward(0.1); 5];
            for _ in 0..300 {
                world.step(0.02, &commands).unwrap();
            }
            world.ground_truth()
        };
        assert_eq!(run(11), run(11));
        assert_ne!(run(11), run(12));
    }

    #[test]
    fn two_boats_driven_together_touch_and_do_not_pass_through() {
        let mut world = calm_world();
        world.add_boat(Pose2::new(-1.0, 0.0, 0.0)).unwrap();
        world
            .add_boat(Pose2::new(1.0, 0.0, std::f64::consts::PI))
            .unwrap();
        let mut began = 0;
        for _ in 0..2000 {
            let events = world.step(0.01, &[forward(0.3), forward(0.3)]).unwrap();
            began += events
                .iter()
                .filter(|e| matches!(e, WorldEvent::ContactBegan { .. }))
                .count();
        }
        let truth = world.ground_truth();
        let gap = truth[1].pose.x - truth[0].pose.x;
        assert!(began >= 1, "the boats should touch");
        assert!(
            gap > 0.45 && gap < 0.49,
            "centres {gap} m apart: the hulls overlap too much or never met"
        );
    }

    #[test]
    fn a_boat_driven_into_the_wall_stays_in_the_pool() {
        let mut world = calm_world();
        world.add_boat(Pose2::new(5.5, 0.0, 0.0)).unwrap();
        let mut wall = false;
        for _ in 0..3000 {
            let events = world.step(0.01, &[forward(0.5)]).unwrap();
            wall |= events.contains(&WorldEvent::WallContact { boat: 0 });
        }
        let x = world.boat(0).unwrap().pose.x;
        assert!(wall && x < 6.4 - 0.24 + 0.02 && x > 6.0, "boat at x = {x}");
    }

    #[test]
    fn a_boat_driven_into_an_obstacle_is_stopped_by_it() {
        let mut world = calm_world();
        world.add_boat(Pose2::new(-1.0, 0.0, 0.0)).unwrap();
        let pillar = ConvexPolygon::rectangle(0.4, 0.4).unwrap();
        world.add_obstacle(pillar);
        let mut hit = false;
        for _ in 0..3000 {
            let events = world.step(0.01, &[forward(0.4)]).unwrap();
            hit |= events.contains(&WorldEvent::ObstacleContact {
                boat: 0,
                obstacle: 0,
            });
        }
        let x = world.boat(0).unwrap().pose.x;
        assert!(hit && x < -0.2 - 0.24 + 0.02, "boat at x = {x}");
    }

    #[test]
    fn boats_placed_at_their_docked_poses_start_docked_and_stay_joined() {
        let mut world = docking_pair(0.0);
        assert_eq!(world.dock_placed(0.005, 0.2), 1);
        let female = world.mechanism(BodyId::Boat(1)).unwrap();
        assert_eq!(female.winches[0].state, WinchState::Tensioned);
        assert!((female.winches[0].tension - 0.2).abs() < 1e-12);
        let hold = [BoatCommand {
            mechanism: MechanismCommand {
                hooks: [HookCommand::Sweep; 2],
                winches: [WinchCommand::Close { tension: 0.2 }; 2],
            },
            ..BoatCommand::default()
        }; 2];
        for _ in 0..100 {
            world.step(0.01, &hold).unwrap();
        }
        assert!(world.connected(BodyId::Boat(0), BodyId::Boat(1)));
        // Placed apart, nothing docks.
        let mut apart = docking_pair(0.05);
        assert_eq!(apart.dock_placed(0.005, 0.2), 0);
    }

    /// A female boat north of a male one, offset by half a module (brick pattern), `gap` apart.
    fn docking_pair(gap: f64) -> World {
        let mut world = calm_world();
        world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        let nominal = world.docking().docked_pose(1, 0);
        world
            .add_boat(Pose2::new(nominal.x, nominal.y + gap, 0.0))
            .unwrap();
        world
    }

    fn hooks_out_winch_closing(close: bool) -> [BoatCommand; 2] {
        let male = BoatCommand {
            mechanism: MechanismCommand {
                hooks: [HookCommand::Sweep; 2],
                ..MechanismCommand::default()
            },
            ..BoatCommand::default()
        };
        let winch = if close {
            WinchCommand::Close { tension: 1.0 }
        } else {
            WinchCommand::Extend
        };
        let female = BoatCommand {
            mechanism: MechanismCommand {
                winches: [winch; 2],
                ..MechanismCommand::default()
            },
            ..BoatCommand::default()
        };
        [male, female]
    }

    #[test]
    fn a_hook_in_range_catches_the_loop_and_the_winch_pulls_the_boats_into_the_brick_pattern() {
        let mut world = docking_pair(0.05);
        let events = world.step(0.01, &hooks_out_winch_closing(false)).unwrap();
        assert!(events.contains(&WorldEvent::Captured {
            male: BodyId::Boat(0),
            female: BodyId::Boat(1),
            hook: 1,
            loop_index: 0
        }));
        let mut docked = false;
        for _ in 0..500 {
            let events = world.step(0.01, &hooks_out_winch_closing(true)).unwrap();
            docked |= events.contains(&WorldEvent::Docked {
                male: BodyId::Boat(0),
                female: BodyId::Boat(1),
            });
        }
        assert!(docked);
        let truth = world.ground_truth();
        let relative = truth[1].pose.relative_to(&truth[0].pose);
        let nominal = world.docking().docked_pose(1, 0);
        assert!(
            (relative.x - nominal.x).abs() < 0.01 && (relative.y - nominal.y).abs() < 0.01,
            "{relative:?}"
        );
        assert!(relative.heading.abs() < 0.02);
        // Retracting the hook releases the pair.
        let mut released = false;
        for _ in 0..10 {
            let events = world
                .step(0.01, &[BoatCommand::default(), BoatCommand::default()])
                .unwrap();
            released |= events.contains(&WorldEvent::Released {
                male: BodyId::Boat(0),
                female: BodyId::Boat(1),
            });
        }
        assert!(released && world.connections().is_empty());
    }

    #[test]
    fn a_hook_too_close_strikes_the_other_hull_and_pushes_the_boats_apart() {
        let mut world = docking_pair(0.015);
        let mut struck = false;
        let mut captured = false;
        for _ in 0..100 {
            let events = world.step(0.01, &hooks_out_winch_closing(false)).unwrap();
            struck |= events
                .iter()
                .any(|e| matches!(e, WorldEvent::HookStruck { .. }));
            captured |= events
                .iter()
                .any(|e| matches!(e, WorldEvent::Captured { .. }));
        }
        let truth = world.ground_truth();
        let gap = truth[1].pose.y - truth[0].pose.y - world.config().hull.width_m;
        assert!(struck && gap > 0.015, "gap {gap}");
        // Pushed out of the strike band, the hook then catches the loop.
        assert!(captured);
    }

    #[test]
    fn at_zero_distance_the_hook_retracts_compliantly_and_still_docks() {
        let mut world = docking_pair(0.0);
        let events = world.step(0.01, &hooks_out_winch_closing(false)).unwrap();
        assert!(!events
            .iter()
            .any(|e| matches!(e, WorldEvent::HookStruck { .. })));
        assert!(events
            .iter()
            .any(|e| matches!(e, WorldEvent::Captured { .. })));
        let mechanism = world.mechanism(BodyId::Boat(0)).unwrap();
        assert_eq!(mechanism.hooks[1], HookState::CompliantRetraction);
    }

    /// A boat `beyond_m` north of where it would dock to the hook of an anchored piece (a ramp)
    /// at the origin, and that docked pose.
    fn boat_over_an_anchored_hook(beyond_m: f64) -> (World, Pose2) {
        let mut world = calm_world();
        world.add_anchored(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        let nominal = world.docking().docked_pose(1, 0);
        world
            .add_boat(Pose2::new(nominal.x, nominal.y + beyond_m, 0.0))
            .unwrap();
        (world, nominal)
    }

    #[test]
    fn a_passive_piece_folds_its_hook_under_a_hull_too_close_instead_of_striking_it() {
        // In the strike band of a motor-driven hook (see the boat-to-boat strike test).
        let (mut world, _) = boat_over_an_anchored_hook(0.015);
        let [_, loops_in] = hooks_out_winch_closing(true);
        for _ in 0..50 {
            let events = world.step(0.01, &[loops_in]).unwrap();
            assert!(!events
                .iter()
                .any(|e| matches!(e, WorldEvent::HookStruck { .. })));
        }
        let mechanism = world.mechanism(BodyId::Anchored(0)).unwrap();
        assert_eq!(mechanism.hooks[1], HookState::CompliantRetraction);
    }

    #[test]
    fn a_hull_sliding_into_a_slot_one_module_wide_is_guided_in_by_its_bumpers_from_off_its_axis() {
        // Two pieces a module apart whose ends line up: the last site of a bridge row, between
        // the row above and the ramp below, entered along the row.
        let mut world = calm_world();
        let hull = world.config().hull;
        for side in [1.0, -1.0] {
            let centre = Pose2::new(hull.length_m / 2.0, side * hull.width_m, 0.0);
            world.add_anchored(centre).unwrap();
        }
        // Holding 1.5 cm south of the slot's axis with a sway spring like the tracker's.
        let (lateral_m, sway_n_m, yaw_n_m_rad) = (-0.015, 7.0, 2.0);
        world.add_boat(Pose2::new(-0.4, lateral_m, 0.0)).unwrap();
        let layout = ThrusterLayout::default();
        let loops_in = hooks_out_winch_closing(true)[1].mechanism;
        for _ in 0..3000 {
            let state = *world.boat(0).unwrap();
            let wrench = Wrench2::new(
                0.3,
                sway_n_m * (lateral_m - state.pose.y) - 10.0 * state.velocity.y,
                -yaw_n_m_rad * state.pose.heading - 1.0 * state.velocity.yaw,
            );
            let command = BoatCommand {
                thrust_n: layout.allocate(&wrench).unwrap(),
                mechanism: loops_in,
            };
            world.step(0.01, &[command]).unwrap();
        }
        let pose = world.boat(0).unwrap().pose;
        assert!(
            pose.x > hull.length_m / 2.0,
            "held at the slot's mouth: {pose:?}"
        );
    }

    #[test]
    fn a_loop_caught_on_a_passive_hook_slides_off_when_its_boat_pulls_away_along_the_edge() {
        let (mut world, nominal) = boat_over_an_anchored_hook(0.03);
        let loops_out = BoatCommand::default();
        let events = world.step(0.01, &[loops_out]).unwrap();
        assert!(events
            .iter()
            .any(|e| matches!(e, WorldEvent::Captured { .. })));
        let mut released = false;
        for _ in 0..600 {
            let events = world.step(0.01, &[with_mechanism(0.3, loops_out)]).unwrap();
            released |= events.contains(&WorldEvent::Released {
                male: BodyId::Anchored(0),
                female: BodyId::Boat(0),
            });
        }
        assert!(released, "the boat stayed hooked");
        let boat = world.boat(0).unwrap().pose;
        assert!(
            boat.x > nominal.x + 0.3 && world.connections().is_empty(),
            "the boat at {boat:?} with {:?}",
            world.connections()
        );
    }

    #[test]
    fn a_boat_whose_controller_goes_quiet_over_a_ramps_hook_keeps_its_loops_in_and_is_not_caught() {
        let (mut world, _) = boat_over_an_anchored_hook(0.03);
        let captured = |events: &[WorldEvent]| {
            events
                .iter()
                .any(|e| matches!(e, WorldEvent::Captured { .. }))
        };
        let [_, loops_in] = hooks_out_winch_closing(true);
        let quiet = BoatCommand {
            thrust_n: [0.2; 4],
            ..loops_in
        }
        .jets_off();
        assert_eq!(quiet.thrust_n, [0.0; 4]);
        for _ in 0..300 {
            let events = world.step(0.01, &[quiet]).unwrap();
            assert!(!captured(&events), "caught with its loops held in");
        }
        // Reset to the default instead, its loops paid out, it is caught at once.
        let events = world.step(0.01, &[BoatCommand::default()]).unwrap();
        assert!(captured(&events));
    }

    #[test]
    fn a_boat_docks_to_a_land_anchored_piece() {
        let mut world = calm_world();
        world.add_anchored(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        // The boat is the female: its loops face the anchored piece's hooks.
        let nominal = world.docking().docked_pose(0, 1);
        world
            .add_boat(Pose2::new(nominal.x, nominal.y + 0.05, 0.0))
            .unwrap();
        let events = world.step(0.01, &[BoatCommand::default()]).unwrap();
        assert!(events.iter().any(|e| matches!(
            e,
            WorldEvent::Captured {
                male: BodyId::Anchored(0),
                ..
            }
        )));
        let [_, close] = hooks_out_winch_closing(true);
        let mut docked = false;
        for _ in 0..300 {
            let events = world.step(0.01, &[close]).unwrap();
            docked |= events.contains(&WorldEvent::Docked {
                male: BodyId::Anchored(0),
                female: BodyId::Boat(0),
            });
        }
        assert!(docked);
        let pose = world.boat(0).unwrap().pose;
        assert!((pose.y - nominal.y).abs() < 0.01, "{pose:?}");
    }

    #[test]
    fn bad_steps_and_commands_are_rejected() {
        let mut world = calm_world();
        world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        assert_eq!(
            world.step(0.0, &[BoatCommand::default()]),
            Err(StepError::BadDuration(0.0))
        );
        assert_eq!(
            world.step(0.01, &[]),
            Err(StepError::CommandCount {
                expected: 1,
                got: 0
            })
        );
        let nan = BoatCommand {
            thrust_n: [f64::NAN, 0.0, 0.0, 0.0],
            ..BoatCommand::default()
        };
        assert_eq!(
            world.step(0.01, &[nan]),
            Err(StepError::NonFiniteThrust { boat: 0 })
        );
        let mut tight = BoatCommand::default();
        tight.mechanism.winches[0] = WinchCommand::Close { tension: 2.0 };
        assert_eq!(
            world.step(0.01, &[tight]),
            Err(StepError::BadTension {
                boat: 0,
                tension: 2.0
            })
        );
        assert_eq!(
            world.add_boat(Pose2::new(9.0, 0.0, 0.0)),
            Err(PlaceError::OutsidePool { x: 9.0, y: 0.0 })
        );
    }

    fn with_mechanism(thrust: f64, of: BoatCommand) -> BoatCommand {
        BoatCommand {
            thrust_n: [thrust; 4],
            mechanism: of.mechanism,
        }
    }

    #[test]
    fn a_recycled_boat_leaves_a_module_that_holds_its_connection_and_the_boat_docks_again_elsewhere(
    ) {
        // Pool disturbances throughout.
        let mut world = World::new(WorldConfig::default()).unwrap();
        world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        let nominal = world.docking().docked_pose(1, 0);
        let in_reach = Pose2::new(nominal.x, nominal.y + 0.05, 0.0);
        world.add_boat(in_reach).unwrap();
        let elsewhere = Pose2::new(-4.0, 0.0, 0.0);
        world.add_boat(elsewhere).unwrap();
        let [sweep, close] = hooks_out_winch_closing(true);
        let idle = BoatCommand::default();
        world.step(0.01, &[sweep, idle, idle]).unwrap();
        let mut docked = false;
        for _ in 0..300 {
            let events = world.step(0.01, &[sweep, close, idle]).unwrap();
            docked |= events.contains(&WorldEvent::Docked {
                male: BodyId::Boat(0),
                female: BodyId::Boat(1),
            });
        }
        assert!(docked);

        // Put boat 1 where boat 2's hook reaches its loop.
        let to = elsewhere.compose(&in_reach);
        assert_eq!(world.recycle(1, to), Ok(0));
        assert_eq!(world.boat(1), Some(&HullState::at_rest(to)));
        assert_eq!(
            world.mechanism(BodyId::Boat(1)),
            Some(&Mechanism::new(&world.config().docking))
        );
        assert!(
            world.connected(BodyId::Boat(0), BodyId::Module(0))
                && !world.connected(BodyId::Boat(0), BodyId::Boat(1))
        );

        // 10 s: boat 0 drags the module through the disturbances while boat 1 docks to boat 2.
        let mut events = world
            .step(0.01, &[with_mechanism(0.2, sweep), idle, sweep])
            .unwrap();
        for _ in 0..1000 {
            events.extend(
                world
                    .step(0.01, &[with_mechanism(0.2, sweep), close, sweep])
                    .unwrap(),
            );
        }
        assert!(events.contains(&WorldEvent::Recycled { boat: 1, module: 0 }));
        assert!(events.contains(&WorldEvent::Docked {
            male: BodyId::Boat(2),
            female: BodyId::Boat(1),
        }));
        let touches_the_old_pair = |e: &&WorldEvent| match **e {
            WorldEvent::Captured { male, female, .. }
            | WorldEvent::Docked { male, female }
            | WorldEvent::Released { male, female } => {
                male == BodyId::Boat(0) || female == BodyId::Module(0)
            }
            _ => false,
        };
        assert_eq!(events.iter().find(touches_the_old_pair), None);
        let boat = world.boat(0).unwrap().pose;
        assert!(boat.x > 0.5, "boat 0 should have moved, at {boat:?}");
        let relative = world.modules()[0].relative_to(&boat);
        assert!(
            (relative.x - nominal.x).abs() < 0.01
                && (relative.y - nominal.y).abs() < 0.01
                && relative.heading.abs() < 0.02,
            "module at {relative:?} from boat 0"
        );
    }

    #[test]
    fn a_free_boat_docks_to_a_passive_module_as_male_and_as_female() {
        let mut world = calm_world();
        world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        let module = world.recycle(0, Pose2::new(-4.0, 0.0, 0.0)).unwrap();
        let nominal = world.docking().docked_pose(1, 0);
        // Boat 1 north of the module (the module's hooks catch its loop), boat 2 south of it.
        world
            .add_boat(Pose2::new(nominal.x, nominal.y + 0.05, 0.0))
            .unwrap();
        world
            .add_boat(Pose2::new(-nominal.x, -nominal.y - 0.05, 0.0))
            .unwrap();
        let [sweep, close] = hooks_out_winch_closing(true);
        let idle = BoatCommand::default();
        let mut events = world.step(0.01, &[idle, idle, sweep]).unwrap();
        for _ in 0..300 {
            events.extend(world.step(0.01, &[idle, close, sweep]).unwrap());
        }
        let module = BodyId::Module(module);
        for (male, female) in [(module, BodyId::Boat(1)), (BodyId::Boat(2), module)] {
            assert!(
                events.contains(&WorldEvent::Docked { male, female }),
                "{male:?} and {female:?} should dock: {events:?}"
            );
        }
        let module_pose = world.modules()[0];
        for (boat, expected) in [(1, nominal), (2, nominal.inverse())] {
            let relative = world.boat(boat).unwrap().pose.relative_to(&module_pose);
            assert!(
                (relative.x - expected.x).abs() < 0.01 && (relative.y - expected.y).abs() < 0.01,
                "boat {boat} at {relative:?} from the module"
            );
        }
    }

    #[test]
    fn recycling_with_bad_input_is_refused_and_changes_nothing() {
        let mut world = calm_world();
        world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        world.add_boat(Pose2::new(2.0, 0.0, 0.0)).unwrap();
        world.add_obstacle(
            ConvexPolygon::rectangle(0.4, 0.4)
                .unwrap()
                .transformed(&Pose2::new(-2.0, 0.0, 0.0)),
        );
        let commands = [forward(0.2), forward(-0.1)];
        for _ in 0..20 {
            world.step(0.01, &commands).unwrap();
        }
        let pristine = world.clone();
        let here = world.boat(0).unwrap().pose;
        let edge = world.config().pool.max_x - 0.1;
        let refused = [
            (7, Pose2::new(3.0, 1.0, 0.0), RecycleError::UnknownBoat(7)),
            (
                0,
                Pose2::new(f64::NAN, 1.0, 0.0),
                RecycleError::NonFinite(Pose2::new(f64::NAN, 1.0, 0.0)),
            ),
            (
                0,
                Pose2::new(edge, 1.0, 0.0),
                RecycleError::OutsidePool { x: edge, y: 1.0 },
            ),
            (
                0,
                Pose2::new(here.x + 0.3, here.y, here.heading),
                RecycleError::OverlapsBody {
                    x: here.x + 0.3,
                    y: here.y,
                    body: BodyId::Boat(0),
                },
            ),
            (
                0,
                Pose2::new(2.0, 0.1, 0.0),
                RecycleError::OverlapsBody {
                    x: 2.0,
                    y: 0.1,
                    body: BodyId::Boat(1),
                },
            ),
            (
                1,
                Pose2::new(-2.2, 0.1, 0.5),
                RecycleError::OverlapsObstacle {
                    x: -2.2,
                    y: 0.1,
                    obstacle: 0,
                },
            ),
        ];
        for (boat, to, error) in refused {
            match world.recycle(boat, to) {
                // NaN is not equal to itself: compare the variant.
                Err(RecycleError::NonFinite(_)) if matches!(error, RecycleError::NonFinite(_)) => {}
                result => assert_eq!(result, Err(error)),
            }
        }
        assert!(world.modules().is_empty());
        let mut twin = pristine;
        for _ in 0..100 {
            assert_eq!(
                world.step(0.01, &commands).unwrap(),
                twin.step(0.01, &commands).unwrap()
            );
        }
        assert_eq!(world.ground_truth(), twin.ground_truth());
    }

    #[test]
    fn a_contact_reports_the_speed_at_which_the_hulls_closed() {
        let impact = |thrust: f64| {
            let mut world = calm_world();
            world.add_boat(Pose2::new(-0.8, 0.0, 0.0)).unwrap();
            world.add_boat(Pose2::new(0.0, 0.0, 0.0)).unwrap();
            let mut speed_before = 0.0;
            for _ in 0..2000 {
                let events = world
                    .step(0.01, &[forward(thrust), BoatCommand::default()])
                    .unwrap();
                if let Some(&WorldEvent::ContactBegan {
                    a,
                    b,
                    closing_speed_m_s,
                }) = events.first()
                {
                    assert_eq!((a, b), (BodyId::Boat(0), BodyId::Boat(1)));
                    return (closing_speed_m_s, speed_before);
                }
                speed_before = world.boat(0).unwrap().velocity.x;
            }
            panic!("the boats never touched");
        };
        let (slow, slow_before) = impact(0.05);
        let (fast, fast_before) = impact(0.4);
        // The hull behind is at rest: the closing speed is the driven hull's speed at impact.
        for (closing, before) in [(slow, slow_before), (fast, fast_before)] {
            assert!((closing - before).abs() < 1e-3, "{closing} vs {before}");
        }
        assert!(slow > 0.04 && fast > 2.0 * slow, "slow {slow}, fast {fast}");
    }
}
