//! The bodies of the pool (boats, land-anchored pieces, passive modules) and how the world finds
//! them by id.

use flotilla_model::hull::HullState;
use serde::{Deserialize, Serialize};

use crate::docking::{HookDrive, Mechanism};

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

#[derive(Debug, Clone)]
pub(super) struct Body {
    pub(super) id: BodyId,
    pub(super) state: HullState,
    pub(super) mechanism: Mechanism,
    /// Land-anchored: never moves.
    pub(super) fixed: bool,
}

/// Body index of each boat, anchored piece and module, by id.
#[derive(Debug, Clone, Default)]
pub(super) struct BodyIndex {
    pub(super) boats: Vec<usize>,
    pub(super) anchored: Vec<usize>,
    pub(super) modules: Vec<usize>,
}

impl BodyIndex {
    pub(super) fn of(&self, id: BodyId) -> Option<usize> {
        let (list, i) = match id {
            BodyId::Boat(i) => (&self.boats, i),
            BodyId::Anchored(i) => (&self.anchored, i),
            BodyId::Module(i) => (&self.modules, i),
        };
        list.get(i as usize).copied()
    }
}

/// `id` with `from` renamed to `to`.
pub(super) fn renamed(id: BodyId, from: BodyId, to: BodyId) -> BodyId {
    if id == from {
        to
    } else {
        id
    }
}
