//! The two scales of the model: the paper's 1:12 pool modules and full-scale ISO container
//! modules, with Froude scaling between them.
//!
//! Froude scaling at ratio `s = 12` keeps `omega^2 L / g` and the ratio of inertia to gravity
//! forces: lengths x s, times x sqrt(s), masses and forces x s^3, moments x s^4, translational
//! stiffness (N/m) x s^2, rotational stiffness (N m/rad) x s^4, stress x s. Full scale differs
//! from a pure Froude copy of the pool module in two stated ways: the footprint is the 20 ft ISO
//! container's (`ModuleSize::CONTAINER`, 6.1 m x 2.44 m, against 5.77 m x 2.08 m for 12 x the
//! pool's), at the Froude-scaled draft (12 x 8.8 cm = 1.05 m, 16 t: inside the container's 2.2 t
//! tare to 30 t gross), and the water is sea water.
//!
//! The bumper is calibrated at pool scale, where the paper (VIII-4) quotes the padding's roll
//! stiffness "up to 2 kN m/rad" for its 0.5 m boats: full pretension gives 2 kN m/rad across
//! a brick joint (half a module's length of overlap). That is about 1,000 times a pool module's
//! hydrostatic roll stiffness (2.0 N m/rad), so at full pretension the pool raft is nearly rigid.
//! The pad's law is Froude-scaled to full scale (lengths and stress x 12), which makes its roll
//! stiffness 12^4 times larger, 41 MN m/rad per brick joint.

use flotilla_planning::ModuleSize;
use serde::{Deserialize, Serialize};

use crate::bumper::{Bumper, BumperError, JointStiffness};
use crate::module::{ModuleParams, FRESH_WATER, SEA_WATER};

/// Length ratio between full scale and the pool.
pub const FROUDE_RATIO: f64 = 12.0;

/// The paper's estimate of the padding's maximum roll stiffness at pool scale (N m/rad per joint).
pub const POOL_MAX_ROLL_STIFFNESS: f64 = 2000.0;

/// Pool module: mass (kg) of the paper's boat, as in the pool simulation's hull.
const POOL_MASS_KG: f64 = 7.3;
/// ISO 668 container height (m); the pool hull gets this height / 12.
const CONTAINER_HEIGHT_M: f64 = 2.591;

/// How much stiffer than at full pretension a "rigid" joint is: enough for a flat deck (the
/// joints' deflection is then a thousandth of the compliant one) while the matrix stays well
/// conditioned.
pub const RIGID_FACTOR: f64 = 1000.0;

/// How the joints are set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StiffnessSetting {
    /// Winch pretension as a fraction of the maximum (0 to 1), through the bumper's curve.
    Tension(f64),
    /// Roll stiffness of a brick joint (half a module's length of overlap), N m/rad; the pad's
    /// shear stiffness follows from the same tangent modulus. Other overlaps scale with length.
    RollPerJoint(f64),
    /// [`RIGID_FACTOR`] times the stiffness at full pretension: a flat deck.
    Rigid,
}

/// Which modules the model is built of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// The paper's 1:12 boats, 0.481 m x 0.173 m, in fresh water.
    Pool,
    /// 20 ft ISO containers in sea water.
    Full,
}

/// The regular wave standing for the paper's sea: 1.25 m height (the significant height of the
/// top of sea state 3, taken as a regular wave) and 88 m length at full scale; Froude-scaled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceSea {
    /// Crest-to-trough height (m).
    pub height_m: f64,
    /// Deep-water wavelength (m).
    pub wavelength_m: f64,
}

impl Scale {
    /// Length factor from this scale to full scale.
    pub fn to_full(self) -> f64 {
        match self {
            Scale::Pool => FROUDE_RATIO,
            Scale::Full => 1.0,
        }
    }

    /// The footprint of one module.
    pub fn module_size(self) -> ModuleSize {
        match self {
            Scale::Pool => ModuleSize::POOL,
            Scale::Full => ModuleSize::CONTAINER,
        }
    }

    /// The module's parameters (see the module docs for the full-scale choices).
    pub fn module(self) -> ModuleParams {
        let pool = ModuleSize::POOL;
        let pool_draft = POOL_MASS_KG / (FRESH_WATER * pool.length * pool.width);
        let size = self.module_size();
        let (height_m, mass_kg, water_density) = match self {
            Scale::Pool => (CONTAINER_HEIGHT_M / FROUDE_RATIO, POOL_MASS_KG, FRESH_WATER),
            Scale::Full => (
                CONTAINER_HEIGHT_M,
                SEA_WATER * size.length * size.width * pool_draft * FROUDE_RATIO,
                SEA_WATER,
            ),
        };
        ModuleParams {
            length_m: size.length,
            width_m: size.width,
            height_m,
            mass_kg,
            centre_of_gravity_m: None,
            water_density,
            damping_ratio: [0.1, 0.1, 0.1],
        }
    }

    /// The bumper and winch of this scale, calibrated at pool scale to the paper's maximum roll
    /// stiffness and Froude-scaled from there.
    pub fn bumper(self) -> Bumper {
        // Length factor from the pool to this scale.
        let s = FROUDE_RATIO / self.to_full();
        let (height_m, thickness_m, stress_scale_pa, strain_scale): (f64, f64, f64, f64) =
            (0.1, 0.02, 2000.0, 0.1);
        // Pool calibration: the tension per metre whose tangent gives 2 kN m/rad over L/2.
        let roll_per_m = POOL_MAX_ROLL_STIFFNESS / (ModuleSize::POOL.length / 2.0);
        let modulus = roll_per_m * 12.0 * thickness_m / height_m.powi(3);
        let max_tension_n_per_m = height_m * (modulus * strain_scale - stress_scale_pa);
        Bumper {
            height_m: height_m * s,
            thickness_m: thickness_m * s,
            stress_scale_pa: stress_scale_pa * s,
            strain_scale,
            max_tension_n_per_m: max_tension_n_per_m * s * s,
            docking_cone_rad: Some(std::f64::consts::FRAC_PI_4),
            loss_factor: 0.1,
        }
    }

    /// The joint stiffness of `setting` at this scale, with this scale's bumper.
    pub fn joint_stiffness(self, setting: StiffnessSetting) -> Result<JointStiffness, BumperError> {
        self.joint_stiffness_with(&self.bumper(), setting)
    }

    /// The joint stiffness of `setting` with `bumper` (for instance without docking geometry)
    /// on this scale's modules.
    pub fn joint_stiffness_with(
        self,
        bumper: &Bumper,
        setting: StiffnessSetting,
    ) -> Result<JointStiffness, BumperError> {
        match setting {
            StiffnessSetting::Tension(fraction) => bumper.at_tension(fraction),
            StiffnessSetting::RollPerJoint(roll) => {
                if !(roll.is_finite() && roll >= 0.0) {
                    return Err(BumperError::BadStiffness(roll));
                }
                bumper.with_roll_stiffness(roll / (self.module_size().length / 2.0))
            }
            StiffnessSetting::Rigid => Ok(bumper.at_tension(1.0)?.scaled(RIGID_FACTOR)),
        }
    }

    /// The tension fraction that gives a brick joint (half a module's length of overlap) a roll
    /// stiffness of `roll_nm_rad`, with this scale's bumper (see
    /// [`Bumper::tension_for_roll_stiffness`]).
    pub fn tension_for_roll_per_joint(self, roll_nm_rad: f64) -> Result<f64, BumperError> {
        if !(roll_nm_rad.is_finite() && roll_nm_rad >= 0.0) {
            return Err(BumperError::BadStiffness(roll_nm_rad));
        }
        let overlap = self.module_size().length / 2.0;
        self.bumper()
            .tension_for_roll_stiffness(roll_nm_rad / overlap)
            .map_err(|e| match e {
                BumperError::OutOfRange { min, max, .. } => BumperError::OutOfRange {
                    value: roll_nm_rad,
                    min: min * overlap,
                    max: max * overlap,
                },
                other => other,
            })
    }

    /// The roll stiffness of a brick joint (N m/rad) at a tension fraction.
    pub fn roll_per_joint_at_tension(self, tension: f64) -> Result<f64, BumperError> {
        Ok(self.bumper().at_tension(tension)?.roll_per_m * self.module_size().length / 2.0)
    }

    /// The paper's sea at this scale.
    pub fn reference_sea(self) -> ReferenceSea {
        let s = self.to_full();
        ReferenceSea {
            height_m: 1.25 / s,
            wavelength_m: 88.0 / s,
        }
    }

    /// A full-scale moment (N m) at this scale: Froude, x s^-4.
    pub fn moment_from_full(self, full_nm: f64) -> f64 {
        full_nm / self.to_full().powi(4)
    }

    /// A full-scale force (N) at this scale: Froude, x s^-3.
    pub fn force_from_full(self, full_n: f64) -> f64 {
        full_n / self.to_full().powi(3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_scales_float_upright() {
        Scale::Pool.module().validate().unwrap();
        Scale::Full.module().validate().unwrap();
        Scale::Pool.bumper().validate().unwrap();
        Scale::Full.bumper().validate().unwrap();
    }

    #[test]
    fn full_scale_draft_is_twelve_times_the_pools() {
        let ratio = Scale::Full.module().draft_m() / Scale::Pool.module().draft_m();
        assert!((ratio - FROUDE_RATIO).abs() < 1e-9);
        let mass = Scale::Full.module().mass_kg;
        assert!((2_200.0..30_000.0).contains(&mass), "{mass}");
    }

    #[test]
    fn full_scale_bumper_is_froude_scaled_from_the_pools() {
        let pool = Scale::Pool.bumper().at_tension(0.7).unwrap();
        let full = Scale::Full.bumper().at_tension(0.7).unwrap();
        // Per metre of overlap: rotational x s^3, translational x s.
        assert!((full.roll_per_m / pool.roll_per_m - 12f64.powi(3)).abs() < 1e-6 * 1728.0);
        assert!((full.shear_per_m / pool.shear_per_m - 12.0).abs() < 1e-9);
    }

    #[test]
    fn the_papers_loads_are_tens_of_newtons_at_pool_scale() {
        assert!((Scale::Pool.moment_from_full(900e3) - 43.4).abs() < 0.1);
        assert!((Scale::Pool.force_from_full(300e3) - 173.6).abs() < 0.1);
    }
}
