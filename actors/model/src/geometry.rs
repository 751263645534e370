//! Planar points, poses, velocities and wrenches: the vocabulary every model shares.

use std::f64::consts::{PI, TAU};

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// A point in the pool's plane, or a vector in it (m): x east, y north.
pub type Point = Vector2<f64>;

/// The distance between two points (m).
pub fn distance(a: Point, b: Point) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(angle: f64) -> f64 {
    let wrapped = (angle + PI).rem_euclid(TAU) - PI;
    if wrapped <= -PI {
        wrapped + TAU
    } else {
        wrapped
    }
}

/// A planar pose: position in metres, heading in radians counter-clockwise from the x axis.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// Position along x (m).
    pub x: f64,
    /// Position along y (m).
    pub y: f64,
    /// Heading, counter-clockwise from the x axis (rad).
    pub heading: f64,
}

impl Pose2 {
    /// The pose at (`x`, `y`) with `heading`.
    pub const fn new(x: f64, y: f64, heading: f64) -> Self {
        Self { x, y, heading }
    }

    /// The position as a vector (m).
    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.y)
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.heading.is_finite()
    }

    /// A vector expressed in this pose's frame, rotated into the parent frame.
    pub fn rotate(&self, v: Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.heading.sin_cos();
        Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
    }

    /// A vector expressed in the parent frame, rotated into this pose's frame.
    pub fn unrotate(&self, v: Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.heading.sin_cos();
        Vector2::new(c * v.x + s * v.y, -s * v.x + c * v.y)
    }

    /// A point given in this pose's frame, in the parent frame.
    pub fn transform_point(&self, p: Vector2<f64>) -> Vector2<f64> {
        self.position() + self.rotate(p)
    }

    /// A point given in the parent frame, in this pose's frame.
    pub fn inverse_transform_point(&self, p: Vector2<f64>) -> Vector2<f64> {
        self.unrotate(p - self.position())
    }

    /// `other` (expressed in this pose's frame) expressed in the parent frame.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let p = self.transform_point(other.position());
        Pose2::new(p.x, p.y, wrap_angle(self.heading + other.heading))
    }

    /// The pose that undoes this one: `self.compose(&self.inverse())` is the identity.
    pub fn inverse(&self) -> Pose2 {
        let p = self.unrotate(-self.position());
        Pose2::new(p.x, p.y, wrap_angle(-self.heading))
    }

    /// This pose expressed in the frame of `base`.
    pub fn relative_to(&self, base: &Pose2) -> Pose2 {
        base.inverse().compose(self)
    }
}

/// A planar velocity: linear (m/s) and yaw rate (rad/s); the frame (world or body) is named where used.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist2 {
    /// Velocity along x (m/s).
    pub x: f64,
    /// Velocity along y (m/s).
    pub y: f64,
    /// Yaw rate, counter-clockwise (rad/s).
    pub yaw: f64,
}

impl Twist2 {
    /// The twist (`x`, `y`, `yaw`).
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// The linear velocity as a vector (m/s).
    pub fn linear(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.y)
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// A planar wrench: force (N) and yaw moment (N m); the frame is named where used.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench2 {
    /// Force along x (N).
    pub x: f64,
    /// Force along y (N).
    pub y: f64,
    /// Yaw moment, counter-clockwise (N m).
    pub yaw: f64,
}

impl Wrench2 {
    /// The wrench (`x`, `y`, `yaw`).
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// The force as a vector (N).
    pub fn force(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.y)
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }

    /// The wrench about a body origin of a force applied at `lever` from that origin.
    pub fn from_force_at(force: Vector2<f64>, lever: Vector2<f64>) -> Self {
        Self::new(force.x, force.y, cross(lever, force))
    }
}

impl std::ops::Add for Wrench2 {
    type Output = Wrench2;
    fn add(self, rhs: Wrench2) -> Wrench2 {
        Wrench2::new(self.x + rhs.x, self.y + rhs.y, self.yaw + rhs.yaw)
    }
}

impl std::ops::AddAssign for Wrench2 {
    fn add_assign(&mut self, rhs: Wrench2) {
        *self = *self + rhs;
    }
}

/// The z component of the cross product of two planar vectors.
pub fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// An axis-aligned rectangle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    /// West edge (m).
    pub min_x: f64,
    /// South edge (m).
    pub min_y: f64,
    /// East edge (m).
    pub max_x: f64,
    /// North edge (m).
    pub max_y: f64,
}

impl Rect {
    /// A rectangle of the given size centred at (`cx`, `cy`).
    pub fn centred(cx: f64, cy: f64, width: f64, height: f64) -> Self {
        Self {
            min_x: cx - width / 2.0,
            min_y: cy - height / 2.0,
            max_x: cx + width / 2.0,
            max_y: cy + height / 2.0,
        }
    }

    /// Whether (`x`, `y`) lies inside or on the edge.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.min_x && x <= self.max_x && y >= self.min_y && y <= self.max_y
    }

    /// Whether the two rectangles share a point, edges included.
    pub fn overlaps(&self, other: &Rect) -> bool {
        self.min_x <= other.max_x
            && other.min_x <= self.max_x
            && self.min_y <= other.max_y
            && other.min_y <= self.max_y
    }

    /// Whether the edges are finite and the rectangle has an area.
    pub fn is_valid(&self) -> bool {
        [self.min_x, self.min_y, self.max_x, self.max_y]
            .iter()
            .all(|v| v.is_finite())
            && self.min_x < self.max_x
            && self.min_y < self.max_y
    }

    /// The bounding box of points, grown by `margin` on every side.
    pub fn bounding(points: &[Vector2<f64>], margin: f64) -> Self {
        let mut rect = Rect {
            min_x: f64::INFINITY,
            min_y: f64::INFINITY,
            max_x: f64::NEG_INFINITY,
            max_y: f64::NEG_INFINITY,
        };
        for p in points {
            rect.min_x = rect.min_x.min(p.x - margin);
            rect.min_y = rect.min_y.min(p.y - margin);
            rect.max_x = rect.max_x.max(p.x + margin);
            rect.max_y = rect.max_y.max(p.y + margin);
        }
        rect
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapped_angles_stay_in_the_half_open_interval() {
        for k in -20..=20 {
            let a = wrap_angle(0.3 + k as f64 * TAU);
            assert!((a - 0.3).abs() < 1e-9);
        }
        assert!((wrap_angle(PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
    }

    #[test]
    fn composing_a_pose_with_its_inverse_gives_identity() {
        let p = Pose2::new(1.5, -2.0, 2.5);
        let id = p.compose(&p.inverse());
        assert!(id.x.abs() < 1e-12 && id.y.abs() < 1e-12 && id.heading.abs() < 1e-12);
        let q = Pose2::new(-0.3, 0.7, -1.0);
        let back = p.compose(&q.relative_to(&p));
        assert!((back.x - q.x).abs() < 1e-12 && (back.y - q.y).abs() < 1e-12);
        assert!(wrap_angle(back.heading - q.heading).abs() < 1e-12);
    }
}
