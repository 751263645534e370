//! How a world is configured, and why making, placing in or stepping one fails.

use flotilla_model::geometry::{Pose2, Rect};
use flotilla_model::hull::{HullParams, HullParamsError};
use flotilla_model::thrusters::ThrusterLayout;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::disturbance::{DisturbanceError, DisturbanceParams};
use crate::docking::{DockingError, DockingParams};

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
