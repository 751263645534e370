//! Message types shared by several actors, and the topics they travel on.
//!
//! iceoryx2 matches a service's payload by type name and layout, so every actor that opens a
//! topic must use the one definition here.

pub mod demo;
