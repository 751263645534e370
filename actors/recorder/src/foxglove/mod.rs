//! Foxglove's well-known schemas, so Foxglove and Lichtblick draw the pool without a custom
//! layout: [`schemas`] are the JSON schemas (written from Foxglove's published definitions),
//! [`derive`] turns the fleet's messages into them.

pub mod derive;
pub mod schemas;
