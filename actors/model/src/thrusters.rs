//! Four corner water jets and the thrust allocation from a desired body wrench.
//!
//! Orientation (body frame, x forward, y to port): the jets sit near the corners at
//! (+-0.20 m, +-0.065 m) and each pushes along a line at 45 degrees to the hull axes, like an "X":
//! front-left and rear-right push along -45 degrees, front-right and rear-left along +45 degrees.
//! A positive force pushes the hull along that direction, a negative one (the reversed jet) against
//! it. The three rows of the allocation matrix (surge, sway, yaw) are then orthogonal, so the hull
//! is holonomic: it can push forwards, sideways and yaw independently. The one-dimensional null
//! space (front pair against rear pair) is what `allocate` uses to stay within the force limits.

use std::f64::consts::FRAC_PI_4;

use nalgebra::{Matrix3, Matrix3x4, Matrix4x3, Vector3, Vector4};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geometry::Wrench2;

/// One reversible jet: where it sits on the hull and which way a positive force pushes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Jet {
    /// Position in the body frame (m).
    pub position: [f64; 2],
    /// Direction of positive thrust in the body frame (rad from the x axis).
    pub direction_rad: f64,
}

/// Why a jet layout was rejected.
#[derive(Debug, Error, PartialEq)]
pub enum LayoutError {
    /// The force limit is not finite and positive (N).
    #[error("jet force limit {0} N must be finite and positive")]
    BadForceLimit(f64),
    /// The jet of this index has a position or direction that is not finite.
    #[error("jet {0} has a non-finite position or direction")]
    NonFiniteJet(usize),
    /// The jets cannot produce every planar wrench: the allocation matrix has rank below 3.
    #[error(
        "these jets cannot produce every planar wrench (the allocation matrix has rank below 3)"
    )]
    NotHolonomic,
}

/// A wrench handed to the allocation has a component that is not finite.
#[derive(Debug, Error, PartialEq)]
#[error("desired wrench ({x}, {y}, {yaw}) has a non-finite component")]
pub struct NonFiniteWrench {
    /// Its surge force (N).
    pub x: f64,
    /// Its sway force (N).
    pub y: f64,
    /// Its yaw moment (N m).
    pub yaw: f64,
}

/// The jets, their force limit and the derived allocation matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrusterLayout {
    jets: [Jet; 4],
    force_limit_n: f64,
    matrix: Matrix3x4<f64>,
    pseudo_inverse: Matrix4x3<f64>,
    null: Vector4<f64>,
}

impl Default for ThrusterLayout {
    /// The module's layout: the X described in the module docs, 0.5 N per jet.
    fn default() -> Self {
        let (a, b) = (0.20, 0.065);
        let jets = [
            Jet {
                position: [a, b],
                direction_rad: -FRAC_PI_4,
            },
            Jet {
                position: [a, -b],
                direction_rad: FRAC_PI_4,
            },
            Jet {
                position: [-a, b],
                direction_rad: FRAC_PI_4,
            },
            Jet {
                position: [-a, -b],
                direction_rad: -FRAC_PI_4,
            },
        ];
        Self::build(jets, 0.5).unwrap_or_else(|_| unreachable!("the default X layout is holonomic"))
    }
}

impl ThrusterLayout {
    /// The layout of `jets`, each limited to `force_limit_n` (N); fails on a bad limit, a
    /// non-finite jet or jets that cannot produce every wrench.
    pub fn new(jets: [Jet; 4], force_limit_n: f64) -> Result<Self, LayoutError> {
        Self::build(jets, force_limit_n)
    }

    fn build(jets: [Jet; 4], force_limit_n: f64) -> Result<Self, LayoutError> {
        if !(force_limit_n.is_finite() && force_limit_n > 0.0) {
            return Err(LayoutError::BadForceLimit(force_limit_n));
        }
        let mut matrix = Matrix3x4::zeros();
        for (i, jet) in jets.iter().enumerate() {
            let [px, py] = jet.position;
            if !(px.is_finite() && py.is_finite() && jet.direction_rad.is_finite()) {
                return Err(LayoutError::NonFiniteJet(i));
            }
            let (dy, dx) = jet.direction_rad.sin_cos();
            matrix[(0, i)] = dx;
            matrix[(1, i)] = dy;
            matrix[(2, i)] = px * dy - py * dx;
        }
        let gram: Matrix3<f64> = matrix * matrix.transpose();
        if gram.determinant().abs() < 1e-12 {
            return Err(LayoutError::NotHolonomic);
        }
        let gram_inverse = gram.try_inverse().ok_or(LayoutError::NotHolonomic)?;
        let pseudo_inverse = matrix.transpose() * gram_inverse;
        // The null space of a rank-3 3x4 matrix: the generalised cross product of its rows.
        let mut null = Vector4::zeros();
        for j in 0..4 {
            let minor = matrix.remove_column(j);
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            null[j] = sign * minor.determinant();
        }
        let null = null / null.norm();
        Ok(Self {
            jets,
            force_limit_n,
            matrix,
            pseudo_inverse,
            null,
        })
    }

    /// The four jets.
    pub fn jets(&self) -> &[Jet; 4] {
        &self.jets
    }

    /// Each jet's force limit (N).
    pub fn force_limit_n(&self) -> f64 {
        self.force_limit_n
    }

    /// The 3x4 allocation matrix: body wrench (surge, sway, yaw) = matrix * jet forces.
    pub fn matrix(&self) -> &Matrix3x4<f64> {
        &self.matrix
    }

    /// The body wrench the four jet forces produce.
    pub fn wrench(&self, forces: &[f64; 4]) -> Wrench2 {
        let w = self.matrix * Vector4::from_column_slice(forces);
        Wrench2::new(w[0], w[1], w[2])
    }

    /// Jet forces, each clamped to the limit.
    pub fn saturate(&self, forces: &[f64; 4]) -> [f64; 4] {
        forces.map(|f| f.clamp(-self.force_limit_n, self.force_limit_n))
    }

    /// Jet forces for a desired body wrench.
    ///
    /// Within the limits this is the least-squares (minimum-norm, pseudo-inverse) solution. When
    /// that saturates a jet, the null space is used first; if the wrench is still out of reach it is
    /// scaled down to the largest multiple the jets can produce, so its direction is kept exactly
    /// (a two-variable linear programme, solved in closed form).
    pub fn allocate(&self, desired: &Wrench2) -> Result<[f64; 4], NonFiniteWrench> {
        if !desired.is_finite() {
            return Err(NonFiniteWrench {
                x: desired.x,
                y: desired.y,
                yaw: desired.yaw,
            });
        }
        let least_squares = self.pseudo_inverse * Vector3::new(desired.x, desired.y, desired.yaw);
        let limit = self.force_limit_n;
        if least_squares.amax() <= limit {
            return Ok(least_squares.into());
        }
        // Forces f = alpha * f0 + t * n with |f_i| <= limit. For jet i with n_i != 0 that bounds t
        // to [s_i alpha - limit / |n_i|, s_i alpha + limit / |n_i|] with s_i = -f0_i / n_i; all
        // these intervals meet iff every pair (i, j) does, which bounds alpha linearly.
        let mut alpha: f64 = 1.0;
        let slope = |i: usize| -least_squares[i] / self.null[i];
        let free = |i: usize| self.null[i].abs() > 1e-9;
        for i in 0..4 {
            if !free(i) {
                alpha = alpha.min(limit / least_squares[i].abs().max(f64::MIN_POSITIVE));
                continue;
            }
            for j in (0..4).filter(|&j| free(j)) {
                let spread = slope(i) - slope(j);
                if spread > 0.0 {
                    let room = limit * (1.0 / self.null[i].abs() + 1.0 / self.null[j].abs());
                    alpha = alpha.min(room / spread);
                }
            }
        }
        let (mut low, mut high) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in (0..4).filter(|&i| free(i)) {
            let half_width = limit / self.null[i].abs();
            low = low.max(slope(i) * alpha - half_width);
            high = high.min(slope(i) * alpha + half_width);
        }
        // The smallest null-space shift keeps the solution closest to minimum norm.
        let shift = if low > high {
            (low + high) / 2.0
        } else {
            0.0_f64.clamp(low, high)
        };
        let forces = least_squares * alpha + self.null * shift;
        Ok(self.saturate(&forces.into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Wrench2, b: &Wrench2, tol: f64) -> bool {
        (a.x - b.x).abs() < tol && (a.y - b.y).abs() < tol && (a.yaw - b.yaw).abs() < tol
    }

    #[test]
    fn the_default_layout_is_holonomic_with_orthogonal_rows() {
        let layout = ThrusterLayout::default();
        let m = layout.matrix();
        let gram = m * m.transpose();
        assert!(
            gram[(0, 1)].abs() < 1e-12 && gram[(0, 2)].abs() < 1e-12 && gram[(1, 2)].abs() < 1e-12
        );
        assert!((m * layout.null).norm() < 1e-12);
    }

    #[test]
    fn a_reachable_wrench_is_produced_exactly_with_minimum_norm() {
        let layout = ThrusterLayout::default();
        let desired = Wrench2::new(0.4, -0.2, 0.05);
        let forces = layout.allocate(&desired).unwrap();
        assert!(close(&layout.wrench(&forces), &desired, 1e-12));
        // Minimum norm: orthogonal to the null space.
        assert!(Vector4::from(forces).dot(&layout.null).abs() < 1e-12);
    }

    #[test]
    fn every_allocation_respects_the_limit_and_keeps_the_wrench_direction() {
        let layout = ThrusterLayout::default();
        for k in 0..500 {
            let a = k as f64 * 0.731;
            let magnitude = 0.1 + (k % 7) as f64 * 0.6;
            let desired = Wrench2::new(
                magnitude * a.cos(),
                magnitude * a.sin() * 0.8,
                0.3 * magnitude * (1.7 * a).sin(),
            );
            let forces = layout.allocate(&desired).unwrap();
            assert!(forces.iter().all(|f| f.abs() <= 0.5 + 1e-12));
            let got = layout.wrench(&forces);
            let scale = got.x * desired.x + got.y * desired.y + got.yaw * desired.yaw;
            let norm2 = desired.x.powi(2) + desired.y.powi(2) + desired.yaw.powi(2);
            let alpha = scale / norm2;
            assert!(alpha > 0.0 && alpha <= 1.0 + 1e-9, "alpha {alpha}");
            let scaled = Wrench2::new(desired.x * alpha, desired.y * alpha, desired.yaw * alpha);
            assert!(
                close(&got, &scaled, 1e-9),
                "direction changed: {got:?} vs {scaled:?}"
            );
        }
    }

    #[test]
    fn saturated_allocation_reaches_as_far_as_any_feasible_forces_can() {
        let layout = ThrusterLayout::default();
        let desired = Wrench2::new(2.0, 0.0, 0.0);
        let forces = layout.allocate(&desired).unwrap();
        // All four jets at their limit give the most forward force: 4 * 0.5 * cos 45 deg.
        let reached = layout.wrench(&forces).x;
        assert!(
            (reached - std::f64::consts::SQRT_2).abs() < 1e-9,
            "{reached}"
        );
    }

    #[test]
    fn the_null_space_is_used_before_scaling_down() {
        let layout = ThrusterLayout::default();
        // Minimum-norm forces (orthogonal to the null space) with one jet over the limit, whose
        // spread along the null space still fits: the exact wrench is reachable by a shift.
        let over_limit = Vector4::new(0.55, -0.45, 0.0, 0.1);
        assert!(over_limit.dot(&layout.null).abs() < 1e-12);
        let desired = layout.wrench(&over_limit.into());
        let forces = layout.allocate(&desired).unwrap();
        assert!(forces.iter().all(|f| f.abs() <= 0.5 + 1e-12));
        assert!(close(&layout.wrench(&forces), &desired, 1e-9));
    }

    #[test]
    fn non_finite_wrenches_and_degenerate_layouts_are_rejected() {
        let layout = ThrusterLayout::default();
        assert!(layout.allocate(&Wrench2::new(f64::NAN, 0.0, 0.0)).is_err());
        let parallel = [Jet {
            position: [0.0, 0.0],
            direction_rad: 0.0,
        }; 4];
        assert_eq!(
            ThrusterLayout::new(parallel, 0.5),
            Err(LayoutError::NotHolonomic)
        );
        assert_eq!(
            ThrusterLayout::new(*layout.jets(), 0.0),
            Err(LayoutError::BadForceLimit(0.0))
        );
    }
}
