//! One module as a floating rigid box in heave, roll and pitch: its mass and inertia, the
//! hydrostatic stiffness of its waterplane, and constant added mass and damping.
//!
//! Frame: x east along the module's length, y north across it, z up; roll is the rotation about
//! x, pitch about y. The vertical displacement of a point (x, y) of a module centred at
//! (x_i, y_i) is `z + roll (y - y_i) - pitch (x - x_i)`.
//!
//! Approximations, all standard for a shallow box in long waves:
//! - Mass: a uniform box of the hull's height (inertia `m (B^2 + H^2) / 12` in roll and
//!   `m (L^2 + H^2) / 12` in pitch about the centre of gravity).
//! - Hydrostatics: `rho g [L B, V GM_T, V GM_L]` with `GM_T = T/2 + B^2/(12 T) - KG`,
//!   `GM_L = T/2 + L^2/(12 T) - KG` and draft `T = m / (rho L B)`.
//! - Added mass: the infinite-frequency strip value of a flat plate, `A33 = rho pi B^2 L / 8`,
//!   `A44 = rho pi B^4 L / 128`, `A55 = A33 L^2 / 12`, constant in frequency; hydrodynamic
//!   interaction between modules is left out (small for docked boxes in long waves, per Riggs,
//!   Ertekin and Mills 1999).
//! - Damping: radiation and viscous damping lumped into a fraction of critical per degree of
//!   freedom, `b = 2 zeta sqrt(c (m + a))`, from the module's own stiffness and inertia.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Standard gravity, m/s^2.
pub const GRAVITY: f64 = 9.81;
/// Fresh water (the pool), kg/m^3.
pub const FRESH_WATER: f64 = 1000.0;
/// Sea water (full scale), kg/m^3.
pub const SEA_WATER: f64 = 1025.0;

/// The physical description of one module and the water it floats in.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModuleParams {
    /// Length along x (m).
    pub length_m: f64,
    /// Width along y (m).
    pub width_m: f64,
    /// Height of the hull, for its inertia (m).
    pub height_m: f64,
    /// Mass with payload (kg).
    pub mass_kg: f64,
    /// Height of the centre of gravity above the keel (m); `None`: at the centre of buoyancy
    /// (half the draft), the reference figures' assumption.
    pub centre_of_gravity_m: Option<f64>,
    /// Water density (kg/m^3).
    pub water_density: f64,
    /// Fraction of critical damping in heave, roll and pitch.
    pub damping_ratio: [f64; 3],
}

/// Why module parameters were rejected.
#[derive(Debug, Error, PartialEq)]
pub enum ModuleError {
    /// A parameter is not finite and positive.
    #[error("module parameter {name} is {value}; it must be finite and positive")]
    NotPositive {
        /// The parameter at fault.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The damping ratio is not finite or outside [0, 1).
    #[error("damping ratio {value} must be finite and in [0, 1)")]
    BadDamping {
        /// The damping ratio given.
        value: f64,
    },
    /// The module's metacentric height in an axis is not positive: it capsizes.
    #[error(
        "the module is unstable: metacentric height {gm_m:.4} m in {axis} (centre of gravity too high)"
    )]
    Unstable {
        /// The axis, `roll` or `pitch`.
        axis: &'static str,
        /// The metacentric height (m).
        gm_m: f64,
    },
    /// The module's draft reaches its hull's height: it sinks.
    #[error(
        "draft {draft_m:.3} m is deeper than the hull's height {height_m:.3} m: the module sinks"
    )]
    Sinks {
        /// The draft the mass needs (m).
        draft_m: f64,
        /// The hull's height (m).
        height_m: f64,
    },
}

/// The per-module diagonal matrices in (heave, roll, pitch), SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModuleMatrices {
    /// Rigid-body mass and inertia: kg, kg m^2, kg m^2.
    pub mass: [f64; 3],
    /// Added mass and inertia (same units).
    pub added_mass: [f64; 3],
    /// Linear damping: N s/m, N m s/rad, N m s/rad.
    pub damping: [f64; 3],
    /// Hydrostatic stiffness: N/m, N m/rad, N m/rad.
    pub hydrostatic: [f64; 3],
}

impl ModuleMatrices {
    /// Undamped natural periods (s) in heave, roll and pitch of a free module.
    pub fn natural_periods_s(&self) -> [f64; 3] {
        std::array::from_fn(|d| {
            2.0 * std::f64::consts::PI
                * ((self.mass[d] + self.added_mass[d]) / self.hydrostatic[d]).sqrt()
        })
    }
}

impl ModuleParams {
    /// Checks the parameters and that the module floats upright.
    pub fn validate(&self) -> Result<(), ModuleError> {
        for (name, value) in [
            ("length_m", self.length_m),
            ("width_m", self.width_m),
            ("height_m", self.height_m),
            ("mass_kg", self.mass_kg),
            ("water_density", self.water_density),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ModuleError::NotPositive { name, value });
            }
        }
        if let Some(value) = self.centre_of_gravity_m {
            if !(value.is_finite() && value > 0.0) {
                return Err(ModuleError::NotPositive {
                    name: "centre_of_gravity_m",
                    value,
                });
            }
        }
        for &value in &self.damping_ratio {
            if !(value.is_finite() && (0.0..1.0).contains(&value)) {
                return Err(ModuleError::BadDamping { value });
            }
        }
        let draft_m = self.draft_m();
        if draft_m >= self.height_m {
            return Err(ModuleError::Sinks {
                draft_m,
                height_m: self.height_m,
            });
        }
        let [gm_t, gm_l] = self.metacentric_heights_m();
        if gm_t <= 0.0 {
            return Err(ModuleError::Unstable {
                axis: "roll",
                gm_m: gm_t,
            });
        }
        if gm_l <= 0.0 {
            return Err(ModuleError::Unstable {
                axis: "pitch",
                gm_m: gm_l,
            });
        }
        Ok(())
    }

    /// Draft T = m / (rho L B), m.
    pub fn draft_m(&self) -> f64 {
        self.mass_kg / (self.water_density * self.length_m * self.width_m)
    }

    /// Transverse and longitudinal metacentric heights GM_T, GM_L (m).
    pub fn metacentric_heights_m(&self) -> [f64; 2] {
        let t = self.draft_m();
        let kg = self.centre_of_gravity_m.unwrap_or(t / 2.0);
        [
            t / 2.0 + self.width_m.powi(2) / (12.0 * t) - kg,
            t / 2.0 + self.length_m.powi(2) / (12.0 * t) - kg,
        ]
    }

    /// The module's matrices (see the module docs for the approximations).
    pub fn matrices(&self) -> ModuleMatrices {
        let (l, b, h, m, rho) = (
            self.length_m,
            self.width_m,
            self.height_m,
            self.mass_kg,
            self.water_density,
        );
        let volume = m / rho;
        let [gm_t, gm_l] = self.metacentric_heights_m();
        let mass = [m, m * (b * b + h * h) / 12.0, m * (l * l + h * h) / 12.0];
        let a33 = rho * std::f64::consts::PI * b * b * l / 8.0;
        let added_mass = [
            a33,
            rho * std::f64::consts::PI * b.powi(4) * l / 128.0,
            a33 * l * l / 12.0,
        ];
        let hydrostatic = [
            rho * GRAVITY * l * b,
            rho * GRAVITY * volume * gm_t,
            rho * GRAVITY * volume * gm_l,
        ];
        let damping = std::array::from_fn(|d| {
            2.0 * self.damping_ratio[d] * (hydrostatic[d] * (mass[d] + added_mass[d])).sqrt()
        });
        ModuleMatrices {
            mass,
            added_mass,
            damping,
            hydrostatic,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scale::Scale;

    #[test]
    fn pool_module_hydrostatics_match_the_reference_figures() {
        let k = Scale::Pool.module().matrices().hydrostatic;
        assert!((k[0] - 816.0).abs() < 2.0, "heave {}", k[0]);
        assert!((k[1] - 2.0).abs() < 0.1, "roll {}", k[1]);
        assert!((k[2] - 15.7).abs() < 0.2, "pitch {}", k[2]);
    }

    #[test]
    fn a_high_centre_of_gravity_is_rejected_as_unstable() {
        let mut params = Scale::Pool.module();
        params.centre_of_gravity_m = Some(0.2);
        assert!(matches!(
            params.validate(),
            Err(ModuleError::Unstable { axis: "roll", .. })
        ));
    }

    #[test]
    fn a_module_heavier_than_its_displacement_sinks() {
        let mut params = Scale::Pool.module();
        params.mass_kg = 100.0;
        assert!(matches!(params.validate(), Err(ModuleError::Sinks { .. })));
    }

    #[test]
    fn non_positive_or_nan_parameters_are_rejected_by_name() {
        let mut params = Scale::Pool.module();
        params.width_m = f64::NAN;
        assert!(matches!(
            params.validate(),
            Err(ModuleError::NotPositive {
                name: "width_m",
                ..
            })
        ));
    }
}
