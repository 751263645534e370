//! The gateway: one actor per host that carries the manifest's bridged topics between the host's
//! iceoryx2 topics and zenoh, so actors never know whether a peer is local or remote.
//!
//! Out-bound topics (local → zenoh) are read in the actor's event loop; in-bound ones arrive on a
//! thread of their own, which owns its own iceoryx2 node (iceoryx2 ports stay on the thread that
//! made them). Every message on the wire is a postcard [`Frame`] naming the host it came from, so
//! a gateway never re-publishes its own messages. A frame travels under a key that names its
//! publisher ([`frame::wire_key`]); one that does not decode, is over the size limit, or claims
//! another origin than its key (or, given the fleet's manifests, a host that may not publish the
//! topic) is counted and dropped. A router given the fleet's manifests also enforces the
//! default-deny zenoh access control [`access::FleetAccess`] derives from them.

#![warn(missing_docs)]

pub mod access;
pub mod frame;
pub mod gateway;
pub mod liveliness;

pub use frame::Frame;
pub use gateway::{Gateway, GatewayArgs};
