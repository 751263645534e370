//! Typed ids of the things the actors talk about.

use std::ops::{Index, IndexMut};

use serde::{Deserialize, Serialize};

/// A motile boat's id: boats are numbered `0..N` in the fleet, and vectors by boat id index with
/// it directly (`boats[boat]`).
///
/// A newtype so that a boat cannot be mistaken for a site, a module or a count; serialized as the
/// bare `u32` it wraps, so journals written before it existed still load and the wire is
/// unchanged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct BoatId(pub u32);

impl BoatId {
    /// The position of this boat in a vector by boat id.
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

impl std::fmt::Display for BoatId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl From<u32> for BoatId {
    fn from(id: u32) -> BoatId {
        BoatId(id)
    }
}

impl From<BoatId> for u32 {
    fn from(boat: BoatId) -> u32 {
        boat.0
    }
}

impl<T> Index<BoatId> for [T] {
    type Output = T;
    fn index(&self, boat: BoatId) -> &T {
        &self[boat.index()]
    }
}

impl<T> IndexMut<BoatId> for [T] {
    fn index_mut(&mut self, boat: BoatId) -> &mut T {
        &mut self[boat.index()]
    }
}

impl<T> Index<BoatId> for Vec<T> {
    type Output = T;
    fn index(&self, boat: BoatId) -> &T {
        &self[boat.index()]
    }
}

impl<T> IndexMut<BoatId> for Vec<T> {
    fn index_mut(&mut self, boat: BoatId) -> &mut T {
        &mut self[boat.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_boat_id_is_serialized_as_its_bare_integer() {
        for id in [0u32, 1, 127, 128, 300, u32::MAX] {
            assert_eq!(
                postcard::to_allocvec(&BoatId(id)).unwrap(),
                postcard::to_allocvec(&id).unwrap()
            );
            let back: BoatId = postcard::from_bytes(&postcard::to_allocvec(&id).unwrap()).unwrap();
            assert_eq!(back, BoatId(id));
        }
    }

    #[test]
    fn vectors_by_boat_index_with_a_boat_id() {
        let mut boats = vec!['a', 'b', 'c'];
        boats[BoatId(1)] = 'x';
        assert_eq!(boats[BoatId(1)], 'x');
        assert_eq!(boats.as_slice()[BoatId(2)], 'c');
        assert_eq!(BoatId(2).to_string(), "2");
    }
}
