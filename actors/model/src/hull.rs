//! The module's hull: a planar 3-DOF rigid body with added mass and linear + quadratic drag.
//!
//! Body frame: x forward along the long axis (surge), y to port (sway), yaw counter-clockwise.
//! Equations (Fossen's 3-DOF surface vessel, drag and added-mass Coriolis on the velocity relative
//! to the water, so a current carries a hull that does not thrust):
//!
//! ```text
//! (m  + Xa) du/dt = X + m v r + Ya v_r r        - Du(u_r)
//! (m  + Ya) dv/dt = Y - m u r - Xa u_r r        - Dv(v_r)
//! (Iz + Na) dr/dt = N         - (Ya - Xa) u_r v_r - Dr(r)
//! ```
//!
//! with (u_r, v_r) the body velocity minus the water's, and D(v) = linear v + quadratic v |v|.
//!
//! Integration: semi-implicit (symplectic) Euler at a fixed step: velocity first from the forces at
//! the old state, then pose from the new velocity. It is stable for the stiff contact and docking
//! springs at the 10 ms step the world uses, and costs one force evaluation per step.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geometry::{wrap_angle, Pose2, Twist2, Wrench2};
use crate::polygon::{ConvexPolygon, PolygonError};

/// Physical parameters of one hull.
///
/// Defaults are the paper's 1:12 module (48.1 cm x 17.3 cm, 7.3 kg). Added mass and drag are
/// estimates for a slender hull of about 8 cm draft, chosen so that the four jets at their 0.5 N
/// limit (see `thrusters`) give about 0.29 m/s straight ahead (the paper: able to exceed 0.2 m/s),
/// the typical 0.1 m/s costs 0.3 N (a fifth of the available surge force), sideways tops out near
/// 0.14 m/s, and the hull turns at up to about 0.8 rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HullParams {
    /// Length along the long axis (m).
    pub length_m: f64,
    /// Width across the long axis (m).
    pub width_m: f64,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Rigid-body yaw inertia about the centre.
    pub yaw_inertia_kg_m2: f64,
    /// Added mass in surge and sway (kg) and added yaw inertia (kg m^2).
    pub added_mass: [f64; 3],
    /// Linear drag: surge, sway (N s/m) and yaw (N m s/rad).
    pub linear_drag: [f64; 3],
    /// Quadratic drag: surge, sway (N s^2/m^2) and yaw (N m s^2/rad^2).
    pub quadratic_drag: [f64; 3],
    /// How far the padded bumpers round off each corner of the hull, along either side (m).
    /// Square corners meeting end to end stop each other dead; cut ones turn the push sideways,
    /// so a hull a little off a slot's axis is guided into it.
    pub corner_chamfer_m: f64,
}

impl Default for HullParams {
    fn default() -> Self {
        let (length_m, width_m, mass_kg) = (0.481, 0.173, 7.3);
        Self {
            length_m,
            width_m,
            mass_kg,
            // A uniform box: m (L^2 + W^2) / 12.
            yaw_inertia_kg_m2: mass_kg * (length_m * length_m + width_m * width_m) / 12.0,
            // Slender body: little added mass along its axis, about half its mass sideways.
            added_mass: [0.7, 4.0, 0.05],
            linear_drag: [2.0, 6.0, 0.3],
            quadratic_drag: [10.0, 30.0, 0.2],
            corner_chamfer_m: 0.015,
        }
    }
}

/// Why hull parameters were rejected.
#[derive(Debug, Error, PartialEq)]
pub enum HullParamsError {
    /// A parameter is not finite and positive.
    #[error("hull parameter {name} is {value}, it must be finite and positive")]
    NotPositive {
        /// The parameter at fault.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// An added-mass or drag coefficient is not finite or is negative.
    #[error("hull parameter {name} is {value}, it must be finite and not negative")]
    Negative {
        /// The parameter at fault.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The corner chamfer is not finite, is negative or is not under half the width.
    #[error("hull corner chamfer {value} m must be finite, not negative and under half the hull's width")]
    Chamfer {
        /// The chamfer given (m).
        value: f64,
    },
}

impl HullParams {
    /// Checks that every parameter is finite and in range.
    pub fn validate(&self) -> Result<(), HullParamsError> {
        for (name, value) in [
            ("length_m", self.length_m),
            ("width_m", self.width_m),
            ("mass_kg", self.mass_kg),
            ("yaw_inertia_kg_m2", self.yaw_inertia_kg_m2),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(HullParamsError::NotPositive { name, value });
            }
        }
        let named = [
            ("added_mass", self.added_mass),
            ("linear_drag", self.linear_drag),
            ("quadratic_drag", self.quadratic_drag),
        ];
        for (name, values) in named {
            for value in values {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(HullParamsError::Negative { name, value });
                }
            }
        }
        let chamfer = self.corner_chamfer_m;
        if !(chamfer.is_finite() && chamfer >= 0.0 && chamfer < self.width_m / 2.0) {
            return Err(HullParamsError::Chamfer { value: chamfer });
        }
        Ok(())
    }

    /// Effective inertia in surge, sway and yaw: rigid body plus added mass.
    pub fn effective_inertia(&self) -> [f64; 3] {
        [
            self.mass_kg + self.added_mass[0],
            self.mass_kg + self.added_mass[1],
            self.yaw_inertia_kg_m2 + self.added_mass[2],
        ]
    }

    /// Drag (body frame) opposing a velocity relative to the water, as a positive-along-velocity wrench.
    pub fn drag(&self, relative: Twist2) -> Wrench2 {
        let d = |i: usize, v: f64| self.linear_drag[i] * v + self.quadratic_drag[i] * v * v.abs();
        Wrench2::new(d(0, relative.x), d(1, relative.y), d(2, relative.yaw))
    }

    /// Body-frame accelerations under `wrench` (body frame), given the body velocity and the water's
    /// velocity (body frame).
    pub fn accelerations(&self, velocity: Twist2, water: Vector2<f64>, wrench: Wrench2) -> Twist2 {
        let [m11, m22, m33] = self.effective_inertia();
        let (m, [xa, ya, _]) = (self.mass_kg, self.added_mass);
        let rel = Twist2::new(velocity.x - water.x, velocity.y - water.y, velocity.yaw);
        let drag = self.drag(rel);
        let r = velocity.yaw;
        // Rigid-body Coriolis on the absolute velocity, added-mass Coriolis (with the Munk moment)
        // on the relative one.
        let coriolis_x = -m * velocity.y * r - ya * rel.y * r;
        let coriolis_y = m * velocity.x * r + xa * rel.x * r;
        let munk = (ya - xa) * rel.x * rel.y;
        Twist2::new(
            (wrench.x - coriolis_x - drag.x) / m11,
            (wrench.y - coriolis_y - drag.y) / m22,
            (wrench.yaw - munk - drag.yaw) / m33,
        )
    }

    /// The footprint at the waterline, centred at the body origin.
    pub fn footprint(&self) -> Result<ConvexPolygon, PolygonError> {
        ConvexPolygon::rectangle(self.length_m, self.width_m)
    }

    /// The outline at the waterline in the world, counter-clockwise: the footprint with each
    /// corner cut by `corner_chamfer_m`, starting on the stern's edge.
    pub fn corners(&self, pose: &Pose2) -> [Vector2<f64>; 8] {
        let (a, b, c) = (
            self.length_m / 2.0,
            self.width_m / 2.0,
            self.corner_chamfer_m,
        );
        // `Pose2::transform_point` with the rotation computed once (the world does this for
        // every hull every substep).
        let (s, cos) = pose.heading.sin_cos();
        let at = |x: f64, y: f64| pose.position() + Vector2::new(cos * x - s * y, s * x + cos * y);
        [
            at(-a + c, -b),
            at(a - c, -b),
            at(a, -b + c),
            at(a, b - c),
            at(a - c, b),
            at(-a + c, b),
            at(-a, b - c),
            at(-a, -b + c),
        ]
    }
}

/// A hull's state: world pose and body-frame velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HullState {
    /// The world pose.
    pub pose: Pose2,
    /// Surge, sway (m/s) and yaw rate (rad/s) in the body frame.
    pub velocity: Twist2,
}

impl HullState {
    /// At `pose`, not moving.
    pub fn at_rest(pose: Pose2) -> Self {
        Self {
            pose,
            velocity: Twist2::default(),
        }
    }

    /// The velocity in the world frame.
    pub fn world_velocity(&self) -> Twist2 {
        let v = self.pose.rotate(self.velocity.linear());
        Twist2::new(v.x, v.y, self.velocity.yaw)
    }

    /// The world velocity of a point fixed to the hull, given in the world frame.
    pub fn point_velocity(&self, point: Vector2<f64>) -> Vector2<f64> {
        let lever = point - self.pose.position();
        let v = self.world_velocity();
        Vector2::new(v.x - v.yaw * lever.y, v.y + v.yaw * lever.x)
    }

    /// One semi-implicit Euler step of `dt` seconds under a world-frame wrench about the hull
    /// origin, in water moving at `current` (world frame, m/s).
    pub fn step(&mut self, params: &HullParams, dt: f64, wrench: Wrench2, current: Vector2<f64>) {
        let body_force = self.pose.unrotate(wrench.force());
        let body_wrench = Wrench2::new(body_force.x, body_force.y, wrench.yaw);
        let water = self.pose.unrotate(current);
        let acc = params.accelerations(self.velocity, water, body_wrench);
        self.velocity = Twist2::new(
            self.velocity.x + dt * acc.x,
            self.velocity.y + dt * acc.y,
            self.velocity.yaw + dt * acc.yaw,
        );
        let v = self.pose.rotate(self.velocity.linear());
        self.pose = Pose2::new(
            self.pose.x + dt * v.x,
            self.pose.y + dt * v.y,
            wrap_angle(self.pose.heading + dt * self.velocity.yaw),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_are_the_footprint_with_its_corners_cut_carried_by_the_pose_counter_clockwise() {
        let params = HullParams::default();
        let (a, b, c) = (
            params.length_m / 2.0,
            params.width_m / 2.0,
            params.corner_chamfer_m,
        );
        for k in 0..16 {
            let pose = Pose2::new(
                0.3 * f64::from(k) - 2.0,
                1.0 - 0.1 * f64::from(k),
                f64::from(k),
            );
            let corners = params.corners(&pose);
            let expected = [
                (-a + c, -b),
                (a - c, -b),
                (a, -b + c),
                (a, b - c),
                (a - c, b),
                (-a + c, b),
                (-a, b - c),
                (-a, -b + c),
            ]
            .map(|(x, y)| pose.transform_point(Vector2::new(x, y)));
            assert_eq!(corners, expected);
        }
    }

    fn terminal_body_velocity(wrench: Wrench2) -> Twist2 {
        let params = HullParams::default();
        let mut state = HullState::at_rest(Pose2::new(0.0, 0.0, 0.7));
        for _ in 0..6000 {
            let f = state.pose.rotate(wrench.force());
            state.step(
                &params,
                0.01,
                Wrench2::new(f.x, f.y, wrench.yaw),
                Vector2::zeros(),
            );
        }
        state.velocity
    }

    #[test]
    fn full_surge_thrust_exceeds_the_papers_top_speed_and_a_fifth_gives_the_typical_speed() {
        let full = terminal_body_velocity(Wrench2::new(
            4.0 * 0.5 * std::f64::consts::FRAC_1_SQRT_2,
            0.0,
            0.0,
        ));
        assert!(full.x > 0.2 && full.x < 0.4, "top speed {}", full.x);
        let typical = terminal_body_velocity(Wrench2::new(0.3, 0.0, 0.0));
        assert!(
            (typical.x - 0.1).abs() < 0.01,
            "typical speed {}",
            typical.x
        );
    }

    #[test]
    fn a_sideways_force_moves_the_hull_sideways_without_turning_it() {
        let v = terminal_body_velocity(Wrench2::new(0.0, 0.5, 0.0));
        assert!(
            v.y > 0.05 && v.x.abs() < 1e-9 && v.yaw.abs() < 1e-9,
            "{v:?}"
        );
    }

    #[test]
    fn a_current_carries_an_unpowered_hull_at_the_water_speed() {
        let params = HullParams::default();
        let mut state = HullState::at_rest(Pose2::new(0.0, 0.0, 0.3));
        let current = Vector2::new(0.05, -0.02);
        for _ in 0..12000 {
            state.step(&params, 0.01, Wrench2::default(), current);
        }
        let v = state.world_velocity();
        assert!(
            (v.x - 0.05).abs() < 1e-3 && (v.y + 0.02).abs() < 1e-3,
            "{v:?}"
        );
    }

    #[test]
    fn negative_mass_is_rejected() {
        let params = HullParams {
            mass_kg: -1.0,
            ..HullParams::default()
        };
        assert!(matches!(
            params.validate(),
            Err(HullParamsError::NotPositive {
                name: "mass_kg",
                ..
            })
        ));
        assert_eq!(HullParams::default().validate(), Ok(()));
        let square_beyond_its_width = HullParams {
            corner_chamfer_m: 0.1,
            ..HullParams::default()
        };
        assert_eq!(
            square_beyond_its_width.validate(),
            Err(HullParamsError::Chamfer { value: 0.1 })
        );
    }
}
