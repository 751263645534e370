//! The localization side of the fleet (paper VI-B, VI-C): the localizer actor turns the cameras'
//! local detections into every boat's world pose, and the distributor splits the fleet's poses and
//! plans into one topic per boat, so a boat receives only what is its own (what crosses the WiFi).

#![warn(missing_docs)]

pub mod distributor;
pub mod gather;
pub mod localizer;
pub mod traffic;

pub use distributor::{DistributorActor, DistributorArgs};
pub use localizer::{LocalizerActor, LocalizerArgs};
pub use traffic::{BoatTraffic, Traffic};
