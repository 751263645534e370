//! A docked joint as springs between its two pieces' heave, roll and pitch, and the loads those
//! springs carry.
//!
//! The relative vertical motion across the joint line at x is
//! `delta(x) = G_n(x) q_n - G_s(x) q_s`, `G(x) = [1, y_joint - y_c, -(x - x_c)]` for a piece
//! centred at (x_c, y_c); it is linear along the overlap. The bumper's shear stiffness is spread
//! evenly along the overlap; two springs at the Gauss points `x_mid +- l / (2 sqrt 3)` carry it
//! exactly for a linear `delta`. Their sum is the joint's shear force; their couple is the twist
//! about the joint's normal (how the brick pattern carries bending along the rows, whose ends are
//! not joined). The pad's rotational spring about the joint axis, on `roll_n - roll_s`, carries
//! the bending moment across the joint. All springs are hysteretic: `k (1 + i eta)`.

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use crate::bumper::JointStiffness;
use crate::structure::{End, Joint};

/// A joint's springs: which modules it couples (`None`: a fixed piece) and its real 6 x 6
/// stiffness on (south heave, roll, pitch, north heave, roll, pitch).
#[derive(Clone, Debug, PartialEq)]
pub struct JointSprings {
    /// The floating modules on the south and north sides.
    pub modules: [Option<usize>; 2],
    /// Stiffness before the loss factor.
    pub stiffness: [[f64; 6]; 6],
    /// Hysteretic loss factor.
    pub loss_factor: f64,
    shear_each: f64,
    roll: f64,
    gauss: [f64; 2],
    rows: [[f64; 6]; 2],
    ends: [[f64; 6]; 2],
    centre_x: f64,
}

/// What one joint carries in a wave (amplitudes, SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLoad {
    /// Bending moment about the joint axis (N m).
    pub moment_nm: f64,
    /// Twisting moment about the joint's horizontal normal, from the shear's couple (N m).
    pub twist_nm: f64,
    /// Vertical shear force (N).
    pub shear_n: f64,
    /// Largest relative vertical motion along the overlap (m).
    pub relative_m: f64,
    /// Relative rotation about the joint axis (rad).
    pub relative_roll_rad: f64,
}

impl JointSprings {
    /// The springs of `joint` between modules centred at `centres`, for fixed pieces centred at
    /// `fixed(index)`.
    pub fn new(
        joint: &Joint,
        stiffness: &JointStiffness,
        centres: &[(f64, f64)],
        fixed: impl Fn(usize) -> (f64, f64),
    ) -> JointSprings {
        let centre = |end: End| match end {
            End::Module(i) => centres[i],
            End::Fixed(i) => fixed(i),
        };
        let (cs, cn) = (centre(joint.south), centre(joint.north));
        let length = joint.overlap_m();
        let mid = joint.centre_x();
        let half_gap = length / (2.0 * 3f64.sqrt());
        let gauss = [mid - half_gap, mid + half_gap];
        let row = |x: f64| {
            let g = |(xc, yc): (f64, f64)| [1.0, joint.y - yc, -(x - xc)];
            let (s, n) = (g(cs), g(cn));
            [-s[0], -s[1], -s[2], n[0], n[1], n[2]]
        };
        let rows = gauss.map(row);
        let ends = [row(joint.x_from), row(joint.x_to)];
        let shear_each = stiffness.shear_per_m * length / 2.0;
        let roll = stiffness.roll_per_m * length;
        let roll_row = [0.0, -1.0, 0.0, 0.0, 1.0, 0.0];
        let mut k = [[0.0; 6]; 6];
        for a in 0..6 {
            for b in 0..6 {
                k[a][b] = shear_each * (rows[0][a] * rows[0][b] + rows[1][a] * rows[1][b])
                    + roll * roll_row[a] * roll_row[b];
            }
        }
        let module = |end: End| match end {
            End::Module(i) => Some(i),
            End::Fixed(_) => None,
        };
        JointSprings {
            modules: [module(joint.south), module(joint.north)],
            stiffness: k,
            loss_factor: stiffness.loss_factor,
            shear_each,
            roll,
            gauss,
            rows,
            ends,
            centre_x: mid,
        }
    }

    /// Total vertical shear stiffness (N/m) and roll stiffness about the joint axis (N m/rad).
    pub fn totals(&self) -> (f64, f64) {
        (2.0 * self.shear_each, self.roll)
    }

    /// The joint's loads for module motions `motion` (complex heave, roll, pitch per module).
    pub fn load(&self, motion: &[[Complex<f64>; 3]]) -> JointLoad {
        let zero = [Complex::new(0.0, 0.0); 3];
        let [s, n] = self.modules.map(|m| m.map_or(zero, |i| motion[i]));
        let q = [s[0], s[1], s[2], n[0], n[1], n[2]];
        let dot =
            |row: &[f64; 6]| -> Complex<f64> { row.iter().zip(&q).map(|(r, q)| q * *r).sum() };
        let spring = Complex::new(1.0, self.loss_factor);
        let forces = self.rows.map(|row| spring * self.shear_each * dot(&row));
        let relative_roll = n[1] - s[1];
        JointLoad {
            moment_nm: (spring * self.roll * relative_roll).norm(),
            twist_nm: (forces[0] * (self.gauss[0] - self.centre_x)
                + forces[1] * (self.gauss[1] - self.centre_x))
                .norm(),
            shear_n: (forces[0] + forces[1]).norm(),
            relative_m: self
                .ends
                .iter()
                .map(|row| dot(row).norm())
                .fold(0.0, f64::max),
            relative_roll_rad: relative_roll.norm(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn springs(roll_per_m: f64, shear_per_m: f64) -> JointSprings {
        let joint = Joint {
            south: End::Module(0),
            north: End::Module(1),
            y: 0.5,
            x_from: 0.5,
            x_to: 1.5,
        };
        let stiffness = JointStiffness {
            roll_per_m,
            shear_per_m,
            loss_factor: 0.0,
        };
        JointSprings::new(&joint, &stiffness, &[(0.0, 0.0), (2.0, 1.0)], |_| {
            (0.0, 0.0)
        })
    }

    #[test]
    fn a_rigid_body_motion_of_both_modules_loads_nothing() {
        let springs = springs(100.0, 1000.0);
        // Raft pitching by 0.01 rad and rolling by 0.02 rad about the origin, heaving 0.1 m.
        let (z, roll, pitch) = (0.1, 0.02, 0.01);
        let at = |(x, y): (f64, f64)| {
            [z + roll * y - pitch * x, roll, pitch].map(|v| Complex::new(v, 0.0))
        };
        let load = springs.load(&[at((0.0, 0.0)), at((2.0, 1.0))]);
        assert!(load.shear_n < 1e-9 && load.moment_nm < 1e-9 && load.relative_m < 1e-12);
    }

    #[test]
    fn relative_heave_gives_shear_and_relative_roll_gives_moment() {
        let springs = springs(100.0, 1000.0);
        let one = Complex::new(1.0, 0.0);
        let zero = Complex::new(0.0, 0.0);
        let load = springs.load(&[[zero; 3], [one * 0.01, zero, zero]]);
        // 1000 N/m per metre over 1 m, 1 cm apart.
        assert!((load.shear_n - 10.0).abs() < 1e-9);
        assert!((load.relative_m - 0.01).abs() < 1e-12);
        // Roll of the north module about its own centre moves the joint line (0.5 m south).
        let load = springs.load(&[[zero; 3], [zero, one * 0.01, zero]]);
        assert!((load.moment_nm - 1.0).abs() < 1e-9);
        assert!((load.shear_n - 1000.0 * 0.005).abs() < 1e-9);
    }

    #[test]
    fn the_stiffness_matrix_is_symmetric_and_its_energy_matches_the_springs() {
        let springs = springs(100.0, 1000.0);
        for a in 0..6 {
            for b in 0..6 {
                assert!((springs.stiffness[a][b] - springs.stiffness[b][a]).abs() < 1e-9);
            }
        }
        assert_eq!(springs.totals(), (1000.0, 100.0));
    }
}
