//! The padded bumper along a docked long side: its nonlinear stress-strain curve, and the
//! stiffness it gives a connection once the winch's pretension has compressed it (paper VII-C).
//!
//! Curve: the exponential law of elastomer foams, `sigma(e) = sigma_c (exp(e / e_c) - 1)`. The
//! tether's tension `F` is carried by the pad in compression, `sigma = F / (h l)` for a pad of
//! height `h` along an overlap of length `l`, so the prestrain is `e_0 = e_c ln(1 + sigma /
//! sigma_c)` and the tangent modulus there is `E_t = (sigma + sigma_c) / e_c`: stiffness grows
//! linearly with tension from a small floor (faces touching without pretension).
//!
//! Linearised at the prestrain, a pad of thickness `t` gives per metre of overlap a normal
//! stiffness `E_t h / t` and a rotational stiffness about the joint axis `E_t h^3 / (12 t)`
//! (the pad's second moment of area). Vertical slip across the joint is resisted by the docking
//! geometry (the double cone of Fig. 13, which turns slip into normal compression: a factor
//! `tan^2` of its half-angle, 1 at 45 degrees) where fitted, and only by the hook and loop
//! tether elsewhere (a small fixed fraction of the normal stiffness).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Shear stiffness as a fraction of the pad's normal stiffness without the docking geometry: the
/// tether alone, hanging at a small angle, resists vertical slip weakly.
pub const TETHER_SHEAR_FRACTION: f64 = 0.05;

/// A bumper pad and the winch that compresses it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bumper {
    /// Pad height on the hull's side (m).
    pub height_m: f64,
    /// Uncompressed pad thickness (m).
    pub thickness_m: f64,
    /// Stress scale of the exponential law (Pa).
    pub stress_scale_pa: f64,
    /// Strain scale of the exponential law.
    pub strain_scale: f64,
    /// Pretension at full winch tension, per metre of overlap (N/m).
    pub max_tension_n_per_m: f64,
    /// Docking geometry's half-angle (rad), or `None` where no docking geometry is fitted.
    pub docking_cone_rad: Option<f64>,
    /// Hysteretic loss factor of the pad material (structural damping, `k (1 + i eta)`).
    pub loss_factor: f64,
}

/// Stiffness of a connection per metre of overlap along the joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointStiffness {
    /// Rotation about the joint axis (N m/rad per m).
    pub roll_per_m: f64,
    /// Vertical slip across the joint (N/m per m).
    pub shear_per_m: f64,
    /// Hysteretic loss factor.
    pub loss_factor: f64,
}

/// Why a bumper or a tension was rejected.
#[derive(Debug, Error, PartialEq)]
pub enum BumperError {
    /// A parameter is not finite and positive.
    #[error("bumper parameter {name} is {value}; it must be finite and positive")]
    NotPositive {
        /// The parameter at fault.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A winch tension fraction is not finite or outside [0, 1].
    #[error("tension fraction {0} must be finite and in [0, 1]")]
    BadTension(f64),
    /// A roll stiffness is not finite or is negative (N m/rad).
    #[error("roll stiffness {0} N m/rad must be finite and not negative")]
    BadStiffness(f64),
    /// A roll stiffness lies outside what the connector's pretension can give.
    #[error("roll stiffness {value} N m/rad is outside the connector's range {min} to {max} N m/rad (no to full pretension)")]
    OutOfRange {
        /// The stiffness asked for (N m/rad).
        value: f64,
        /// The stiffness with the winches slack (N m/rad).
        min: f64,
        /// The stiffness at full pretension (N m/rad).
        max: f64,
    },
}

impl Bumper {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), BumperError> {
        let cone = self.docking_cone_rad.unwrap_or(1.0);
        for (name, value) in [
            ("height_m", self.height_m),
            ("thickness_m", self.thickness_m),
            ("stress_scale_pa", self.stress_scale_pa),
            ("strain_scale", self.strain_scale),
            ("max_tension_n_per_m", self.max_tension_n_per_m),
            ("docking_cone_rad", cone),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(BumperError::NotPositive { name, value });
            }
        }
        if !(self.loss_factor.is_finite() && self.loss_factor >= 0.0) {
            return Err(BumperError::NotPositive {
                name: "loss_factor",
                value: self.loss_factor,
            });
        }
        Ok(())
    }

    /// Stress at compressive strain `strain` (Pa).
    pub fn stress_pa(&self, strain: f64) -> f64 {
        self.stress_scale_pa * ((strain / self.strain_scale).exp() - 1.0)
    }

    /// Prestrain under a tension fraction of the maximum (0 to 1).
    pub fn prestrain(&self, tension: f64) -> Result<f64, BumperError> {
        let stress = self.stress_at(tension)?;
        Ok(self.strain_scale * (1.0 + stress / self.stress_scale_pa).ln())
    }

    /// Tangent modulus of the curve at the prestrain of a tension fraction (Pa).
    pub fn tangent_modulus_pa(&self, tension: f64) -> Result<f64, BumperError> {
        Ok((self.stress_at(tension)? + self.stress_scale_pa) / self.strain_scale)
    }

    /// The linearised joint stiffness at a tension fraction of the maximum (0 to 1).
    pub fn at_tension(&self, tension: f64) -> Result<JointStiffness, BumperError> {
        self.validate()?;
        let modulus = self.tangent_modulus_pa(tension)?;
        Ok(self.joint_of_normal(modulus * self.height_m / self.thickness_m))
    }

    /// The joint stiffness of a pad whose roll stiffness is `roll_per_m` (N m/rad per metre of
    /// overlap): the pad's normal and shear stiffness follow from the same tangent modulus.
    pub fn with_roll_stiffness(&self, roll_per_m: f64) -> Result<JointStiffness, BumperError> {
        self.validate()?;
        if !(roll_per_m.is_finite() && roll_per_m >= 0.0) {
            return Err(BumperError::BadStiffness(roll_per_m));
        }
        Ok(self.joint_of_normal(12.0 * roll_per_m / self.height_m.powi(2)))
    }

    /// The tension fraction (0 to 1) whose tangent gives a roll stiffness of `roll_per_m` (N m/rad
    /// per metre of overlap): the inverse of [`Bumper::at_tension`]. Stiffness the pad cannot
    /// reach, below its floor without pretension or beyond full pretension, is an error that
    /// says the range.
    pub fn tension_for_roll_stiffness(&self, roll_per_m: f64) -> Result<f64, BumperError> {
        self.validate()?;
        if !(roll_per_m.is_finite() && roll_per_m >= 0.0) {
            return Err(BumperError::BadStiffness(roll_per_m));
        }
        let modulus = 12.0 * roll_per_m * self.thickness_m / self.height_m.powi(3);
        let stress = modulus * self.strain_scale - self.stress_scale_pa;
        let tension = stress * self.height_m / self.max_tension_n_per_m;
        // A rounding hair outside the range is the range's end, not an error.
        const SLACK: f64 = 1e-9;
        if !(-SLACK..=1.0 + SLACK).contains(&tension) {
            return Err(BumperError::OutOfRange {
                value: roll_per_m,
                min: self.at_tension(0.0)?.roll_per_m,
                max: self.at_tension(1.0)?.roll_per_m,
            });
        }
        Ok(tension.clamp(0.0, 1.0))
    }

    /// Factor from normal pad stiffness to vertical slip stiffness.
    pub fn shear_factor(&self) -> f64 {
        match self.docking_cone_rad {
            Some(cone) => cone.tan().powi(2),
            None => TETHER_SHEAR_FRACTION,
        }
    }

    fn joint_of_normal(&self, normal_per_m: f64) -> JointStiffness {
        JointStiffness {
            roll_per_m: normal_per_m * self.height_m.powi(2) / 12.0,
            shear_per_m: normal_per_m * self.shear_factor(),
            loss_factor: self.loss_factor,
        }
    }

    fn stress_at(&self, tension: f64) -> Result<f64, BumperError> {
        if !(tension.is_finite() && (0.0..=1.0).contains(&tension)) {
            return Err(BumperError::BadTension(tension));
        }
        Ok(tension * self.max_tension_n_per_m / self.height_m)
    }
}

impl JointStiffness {
    /// The same joint stiffened by `factor` (loss factor unchanged).
    pub fn scaled(&self, factor: f64) -> JointStiffness {
        JointStiffness {
            roll_per_m: self.roll_per_m * factor,
            shear_per_m: self.shear_per_m * factor,
            loss_factor: self.loss_factor,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::BumperError;
    use crate::scale::Scale;

    #[test]
    fn stiffness_grows_with_tension_along_the_curves_tangent() {
        let bumper = Scale::Pool.bumper();
        let low = bumper.at_tension(0.1).unwrap();
        let high = bumper.at_tension(1.0).unwrap();
        assert!(high.roll_per_m > 5.0 * low.roll_per_m);
        // The tangent is the curve's slope at the prestrain.
        let strain = bumper.prestrain(0.5).unwrap();
        let slope = (bumper.stress_pa(strain + 1e-6) - bumper.stress_pa(strain - 1e-6)) / 2e-6;
        let modulus = bumper.tangent_modulus_pa(0.5).unwrap();
        assert!((slope - modulus).abs() < 1e-4 * modulus);
    }

    #[test]
    fn full_pretension_gives_the_papers_two_kilonewton_metres_per_radian_at_pool_scale() {
        let bumper = Scale::Pool.bumper();
        let joint = bumper.at_tension(1.0).unwrap();
        let overlap = Scale::Pool.module().length_m / 2.0;
        assert!(
            (joint.roll_per_m * overlap - 2000.0).abs() < 1.0,
            "{joint:?} {bumper:?}"
        );
    }

    #[test]
    fn a_given_roll_stiffness_round_trips_through_the_pad() {
        let bumper = Scale::Pool.bumper();
        let joint = bumper.with_roll_stiffness(1234.0).unwrap();
        assert!((joint.roll_per_m - 1234.0).abs() < 1e-9);
        assert!(bumper.with_roll_stiffness(-1.0).is_err());
        assert!(bumper.at_tension(1.5).is_err());
    }

    #[test]
    fn the_tension_for_a_roll_stiffness_inverts_the_curve_and_refuses_what_the_pad_cannot_reach() {
        let bumper = Scale::Pool.bumper();
        for tension in [0.0, 0.25, 0.5, 1.0] {
            let roll = bumper.at_tension(tension).unwrap().roll_per_m;
            let back = bumper.tension_for_roll_stiffness(roll).unwrap();
            assert!(
                (back - tension).abs() < 1e-9,
                "{tension} -> {roll} -> {back}"
            );
        }
        let max = bumper.at_tension(1.0).unwrap().roll_per_m;
        assert!(matches!(
            bumper.tension_for_roll_stiffness(2.0 * max),
            Err(BumperError::OutOfRange { .. })
        ));
        assert!(matches!(
            bumper.tension_for_roll_stiffness(0.0),
            Err(BumperError::OutOfRange { .. })
        ));
        assert!(bumper.tension_for_roll_stiffness(f64::NAN).is_err());
    }

    #[test]
    fn without_docking_geometry_vertical_slip_is_held_by_the_tether_only() {
        let mut bumper = Scale::Pool.bumper();
        let fitted = bumper.at_tension(1.0).unwrap();
        bumper.docking_cone_rad = None;
        let bare = bumper.at_tension(1.0).unwrap();
        assert_eq!(bare.roll_per_m, fitted.roll_per_m);
        assert!(bare.shear_per_m < 0.1 * fitted.shear_per_m);
    }
}
