//! Flotilla waves: the linearized response of an assembled raft of modules to regular waves
//! (the paper's section VII-B).
//!
//! Every module is a rigid floating box in heave, roll and pitch ([`module`]); docked long
//! sides are springs whose stiffness follows the connector's pretension through the bumper's
//! nonlinear curve ([`bumper`], [`connection`]); regular deep-water waves excite the modules by
//! Froude-Krylov pressure ([`excitation`]). For each frequency the complex system is assembled
//! and solved with a banded LU ([`solve`], [`band`], [`ordering`]) for each module's response
//! amplitude operators and each joint's relative motion, bending moment, twist and shear
//! ([`response`]), at the pool's 1:12 scale or full scale ([`scale`]).
//!
//! In-plane motion (surge, sway, yaw) is left out: the joints and the waterplane lie in one
//! horizontal plane, where linear theory decouples it from the vertical motions that a flat
//! deck is about. No I/O; the only Flotilla dependency is the blueprint of `flotilla-planning`.

#![warn(missing_docs)]

pub mod band;
pub mod bumper;
pub mod connection;
pub mod excitation;
pub mod module;
mod ordering;
pub mod response;
pub mod scale;
pub mod solve;
pub mod structure;

pub use bumper::{Bumper, BumperError, JointStiffness};
pub use connection::{JointLoad, JointSprings};
pub use excitation::{period_of_wavelength, Wave, WaveError};
pub use module::{ModuleError, ModuleMatrices, ModuleParams};
pub use response::{ModuleRao, Response, SweepError};
pub use scale::{ReferenceSea, Scale, StiffnessSetting, FROUDE_RATIO, RIGID_FACTOR};
pub use solve::{Model, ModelError, Motions, SolveError};
pub use structure::{End, Joint, Structure, StructureError};
