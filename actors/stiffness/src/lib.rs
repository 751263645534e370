//! Active stiffness (paper VIII-4): the stiffness actor on the central computer turns a stiffness
//! map (one roll stiffness for every connection, or one per connection) into winch tension set
//! points for every docked boat, through the bumper's curve ([`map`]), and sends them to the
//! boats ([`actor`]).

#![warn(missing_docs)]

pub mod actor;
pub mod map;
pub mod send;

pub use actor::{StiffnessActor, StiffnessArgs};
pub use map::{parse_map, tension_for, MapError};
