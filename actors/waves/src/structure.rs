//! An assembled configuration: where each module floats and which long sides are docked.
//!
//! Built from a blueprint (every site filled, as at the end of an assembly) or from any list of
//! module centres and joints (the structure a run ended with). Land-anchored pieces (`##`) do not
//! move: a joint to one is a spring to the ground.

use flotilla_planning::{Blueprint, Cell, ModuleSize, SiteId};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One side of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum End {
    /// A floating module, by index.
    Module(usize),
    /// A fixed, land-anchored piece (index into the blueprint's fixed pieces).
    Fixed(usize),
}

/// A docked long side: the southern piece's north edge against the northern piece's south edge,
/// along `x_from..x_to` (the overlap of the two) at `y`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    /// The piece whose north (male) side is docked.
    pub south: End,
    /// The piece whose south (female) side is docked.
    pub north: End,
    /// Latitude of the joint line (m).
    pub y: f64,
    /// Western end of the overlap along x (m).
    pub x_from: f64,
    /// Eastern end of the overlap along x (m).
    pub x_to: f64,
}

impl Joint {
    /// Length of the overlap (m).
    pub fn overlap_m(&self) -> f64 {
        self.x_to - self.x_from
    }

    /// Middle of the overlap (m).
    pub fn centre_x(&self) -> f64 {
        (self.x_from + self.x_to) / 2.0
    }
}

/// The modules' centres (m) and the joints between them.
#[derive(Clone, Debug, PartialEq)]
pub struct Structure {
    centres: Vec<(f64, f64)>,
    fixed: Vec<(f64, f64)>,
    joints: Vec<Joint>,
}

/// Why a structure was rejected.
#[derive(Debug, Error, PartialEq)]
pub enum StructureError {
    /// The structure has no modules.
    #[error("the structure has no modules")]
    Empty,
    /// The module of this index has a centre that is not finite.
    #[error("module {0} has a centre that is not finite")]
    BadCentre(usize),
    /// The fixed piece of this index has a centre that is not finite.
    #[error("fixed piece {0} has a centre that is not finite")]
    BadFixedCentre(usize),
    /// A joint names a fixed piece that does not exist.
    #[error("joint {joint} names fixed piece {piece}, but there are only {pieces} fixed pieces")]
    UnknownFixed {
        /// The joint's index.
        joint: usize,
        /// The fixed piece it names.
        piece: usize,
        /// How many fixed pieces there are.
        pieces: usize,
    },
    /// A joint names a module that does not exist.
    #[error("joint {joint} names module {module}, but there are only {modules} modules")]
    UnknownModule {
        /// The joint's index.
        joint: usize,
        /// The module it names.
        module: usize,
        /// How many modules there are.
        modules: usize,
    },
    /// The joint of this index joins a piece to itself, or two fixed pieces.
    #[error("joint {0} joins a piece to itself or two fixed pieces")]
    Degenerate(usize),
    /// The joint of this index has an empty or non-finite overlap.
    #[error("joint {0} has an empty or non-finite overlap")]
    BadOverlap(usize),
}

impl Structure {
    /// A structure from module centres, fixed pieces' centres and joints, checked.
    pub fn new(
        centres: Vec<(f64, f64)>,
        fixed: Vec<(f64, f64)>,
        joints: Vec<Joint>,
    ) -> Result<Structure, StructureError> {
        if centres.is_empty() {
            return Err(StructureError::Empty);
        }
        if let Some(bad) = centres
            .iter()
            .position(|&(x, y)| !(x.is_finite() && y.is_finite()))
        {
            return Err(StructureError::BadCentre(bad));
        }
        if let Some(bad) = fixed
            .iter()
            .position(|&(x, y)| !(x.is_finite() && y.is_finite()))
        {
            return Err(StructureError::BadFixedCentre(bad));
        }
        for (index, joint) in joints.iter().enumerate() {
            for end in [joint.south, joint.north] {
                match end {
                    End::Module(module) if module >= centres.len() => {
                        return Err(StructureError::UnknownModule {
                            joint: index,
                            module,
                            modules: centres.len(),
                        });
                    }
                    End::Fixed(piece) if piece >= fixed.len() => {
                        return Err(StructureError::UnknownFixed {
                            joint: index,
                            piece,
                            pieces: fixed.len(),
                        });
                    }
                    _ => {}
                }
            }
            let degenerate = match (joint.south, joint.north) {
                (End::Fixed(_), End::Fixed(_)) => true,
                (a, b) => a == b,
            };
            if degenerate {
                return Err(StructureError::Degenerate(index));
            }
            if !(joint.y.is_finite() && joint.overlap_m() > 0.0 && joint.x_to.is_finite()) {
                return Err(StructureError::BadOverlap(index));
            }
        }
        Ok(Structure {
            centres,
            fixed,
            joints,
        })
    }

    /// Every site of `blueprint` filled with a module of footprint `size`; every pair of
    /// neighbours across a long side (site or fixed piece) docked.
    pub fn from_blueprint(blueprint: &Blueprint, size: ModuleSize) -> Structure {
        let centres: Vec<(f64, f64)> = blueprint
            .positions(size)
            .iter()
            .map(|p| (p.x, p.y))
            .collect();
        let fixed: Vec<(f64, f64)> = blueprint
            .fixed_pieces()
            .iter()
            .map(|&place| {
                let p = blueprint.position_of(place, size);
                (p.x, p.y)
            })
            .collect();
        let centre_of = |cell: Cell| match cell {
            Cell::Site(id) => centres[id],
            Cell::Fixed(id) => fixed[id],
        };
        let end = |cell: Cell| match cell {
            Cell::Site(id) => End::Module(id.index()),
            Cell::Fixed(id) => End::Fixed(id),
        };
        let joint = |south: Cell, north: Cell| {
            let (xs, ys) = centre_of(south);
            let (xn, _) = centre_of(north);
            Joint {
                south: end(south),
                north: end(north),
                y: ys + size.width / 2.0,
                x_from: xs.max(xn) - size.length / 2.0,
                x_to: xs.min(xn) + size.length / 2.0,
            }
        };
        let mut joints = Vec::new();
        for site in (0..centres.len()).map(SiteId) {
            for north in blueprint.north(site) {
                joints.push(joint(Cell::Site(site), north));
            }
            // Site-to-site joints are found from their southern side only; fixed pieces to the
            // south are found here.
            for south in blueprint.south(site) {
                if matches!(south, Cell::Fixed(_)) {
                    joints.push(joint(south, Cell::Site(site)));
                }
            }
        }
        Structure {
            centres,
            fixed,
            joints,
        }
    }

    /// Module centres (m), by index.
    pub fn centres(&self) -> &[(f64, f64)] {
        &self.centres
    }

    /// Fixed pieces' centres (m), by index.
    pub fn fixed_centres(&self) -> &[(f64, f64)] {
        &self.fixed
    }

    /// The joints.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Number of floating modules.
    pub fn modules(&self) -> usize {
        self.centres.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_brick_pair_shares_half_a_module_of_overlap() {
        let blueprint = Blueprint::parse("[]\n []\n").unwrap();
        let structure = Structure::from_blueprint(&blueprint, ModuleSize::POOL);
        assert_eq!(structure.joints().len(), 1);
        let joint = structure.joints()[0];
        assert_eq!(joint.south, End::Module(1));
        assert_eq!(joint.north, End::Module(0));
        assert!((joint.overlap_m() - 0.481 / 2.0).abs() < 1e-12);
        assert!((joint.y - 0.173).abs() < 1e-12);
    }

    #[test]
    fn the_island_of_six_has_one_joint_per_overlapping_pair_and_fixed_pieces_are_ground() {
        let island = Blueprint::parse(" [][]\n[][][]\n []\n").unwrap();
        let structure = Structure::from_blueprint(&island, ModuleSize::POOL);
        // 2-0, 3-0, 3-1, 4-1, and 5 under both 2 and 3.
        assert_eq!(structure.joints().len(), 6);
        let ramp = Blueprint::parse("##\n []\n").unwrap();
        let structure = Structure::from_blueprint(&ramp, ModuleSize::POOL);
        assert_eq!(structure.joints()[0].north, End::Fixed(0));
        assert_eq!(structure.joints()[0].south, End::Module(0));
    }

    #[test]
    fn joints_to_missing_modules_are_rejected() {
        let joint = Joint {
            south: End::Module(0),
            north: End::Module(3),
            y: 0.0,
            x_from: 0.0,
            x_to: 1.0,
        };
        assert!(matches!(
            Structure::new(vec![(0.0, 0.0)], vec![], vec![joint]),
            Err(StructureError::UnknownModule { module: 3, .. })
        ));
        assert_eq!(
            Structure::new(vec![], vec![], vec![]).unwrap_err(),
            StructureError::Empty
        );
    }
}
