//! Convex polygons: hulls for the pool's contacts and obstacles for the planners, one type.

use std::f64::consts::{FRAC_PI_2, TAU};

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::geometry::{cross, distance, Point, Pose2, Rect};

/// Why points do not make a convex polygon.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum PolygonError {
    /// A polygon of this many vertices, fewer than three.
    #[error("a polygon needs at least three vertices, got {0}")]
    TooFewVertices(usize),
    /// The vertex of this index is not finite.
    #[error("polygon vertex {0} is not a finite number")]
    NotFinite(usize),
    /// The vertices, taken in order, are not convex or enclose no area.
    #[error("the polygon is not convex or has no area")]
    NotConvex,
    /// The hull of this many points has no area: they all lie on one line.
    #[error("polygon has no area: its {0} points all lie on one line")]
    Degenerate(usize),
}

/// A convex polygon, vertices counter-clockwise: a hull for contact, an obstacle for planning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvexPolygon {
    vertices: Vec<Point>,
}

/// Segments of the circular arc at each corner of an inflated polygon.
const ARC_SEGMENTS: usize = 3;
/// Distances below this are treated as touching by the planning tests.
pub const TOUCHING_M: f64 = 1e-9;

/// How deep two convex shapes overlap, and along which unit normal (pointing from the first to the second).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Penetration {
    /// Unit normal of the overlap, from the first shape to the second.
    pub normal: Vector2<f64>,
    /// How deep the shapes overlap along the normal (m).
    pub depth: f64,
}

impl ConvexPolygon {
    /// A convex polygon from its vertices in order, in either orientation.
    pub fn new(mut vertices: Vec<Point>) -> Result<ConvexPolygon, PolygonError> {
        if vertices.len() < 3 {
            return Err(PolygonError::TooFewVertices(vertices.len()));
        }
        if let Some(index) = first_non_finite(&vertices) {
            return Err(PolygonError::NotFinite(index));
        }
        let n = vertices.len();
        let area: f64 = (0..n)
            .map(|i| cross(vertices[i], vertices[(i + 1) % n]))
            .sum();
        if area.abs() <= TOUCHING_M {
            return Err(PolygonError::NotConvex);
        }
        if area < 0.0 {
            vertices.reverse();
        }
        let convex = (0..n).all(|i| {
            let a = vertices[i];
            let b = vertices[(i + 1) % n];
            let c = vertices[(i + 2) % n];
            cross(b - a, c - b) >= -TOUCHING_M
        });
        if !convex {
            return Err(PolygonError::NotConvex);
        }
        Ok(ConvexPolygon { vertices })
    }

    /// The axis-aligned rectangle with corners `min` (south-west) and `max` (north-east).
    pub fn spanning(min: Point, max: Point) -> Result<ConvexPolygon, PolygonError> {
        ConvexPolygon::new(vec![
            min,
            Point::new(max.x, min.y),
            max,
            Point::new(min.x, max.y),
        ])
    }

    /// The convex hull of `points`.
    pub fn hull_of(points: &[Point]) -> Result<Self, PolygonError> {
        if let Some(index) = first_non_finite(points) {
            return Err(PolygonError::NotFinite(index));
        }
        let vertices = convex_hull(points);
        if vertices.len() < 3 {
            return Err(PolygonError::Degenerate(points.len()));
        }
        Ok(Self { vertices })
    }

    /// A `length` x `width` rectangle centred at the origin, long side along x.
    pub fn rectangle(length: f64, width: f64) -> Result<Self, PolygonError> {
        let (a, b) = (length / 2.0, width / 2.0);
        Self::hull_of(&[
            Vector2::new(-a, -b),
            Vector2::new(a, -b),
            Vector2::new(a, b),
            Vector2::new(-a, b),
        ])
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Point] {
        &self.vertices
    }

    /// This polygon (given in `pose`'s frame) in the parent frame.
    pub fn transformed(&self, pose: &Pose2) -> ConvexPolygon {
        ConvexPolygon {
            vertices: self
                .vertices
                .iter()
                .map(|v| pose.transform_point(*v))
                .collect(),
        }
    }

    /// The polygon mirrored through the origin.
    pub fn negated(&self) -> ConvexPolygon {
        // Point reflection keeps counter-clockwise order.
        ConvexPolygon {
            vertices: self.vertices.iter().map(|v| -v).collect(),
        }
    }

    /// The Minkowski sum (the convolution of the two shapes' indicator functions, thresholded).
    pub fn minkowski_sum(&self, other: &ConvexPolygon) -> ConvexPolygon {
        let sums: Vec<Point> = self
            .vertices
            .iter()
            .flat_map(|a| other.vertices.iter().map(move |b| a + b))
            .collect();
        ConvexPolygon {
            vertices: convex_hull(&sums),
        }
    }

    /// Whether `p` lies inside or on the boundary.
    pub fn contains(&self, p: Point) -> bool {
        let n = self.vertices.len();
        (0..n).all(|i| {
            let a = self.vertices[i];
            let b = self.vertices[(i + 1) % n];
            cross(b - a, p - a) >= -1e-12
        })
    }

    /// The mean of the vertices (see [`centroid`]).
    pub fn centroid(&self) -> Point {
        centroid(&self.vertices)
    }

    /// The axis-aligned bounding box.
    pub fn bounds(&self) -> Rect {
        Rect::bounding(&self.vertices, 0.0)
    }

    /// Separating-axis overlap test with the minimum translation to separate.
    pub fn penetration(&self, other: &ConvexPolygon) -> Option<Penetration> {
        penetration(&self.vertices, &other.vertices)
    }

    /// The polygon grown by `radius`: every point within `radius` of it lies inside the result
    /// (the corner arcs are approximated from outside).
    pub fn inflate(&self, radius: f64) -> ConvexPolygon {
        if radius <= 0.0 {
            return self.clone();
        }
        let n = self.vertices.len();
        let step_angle = |a: f64, b: f64| {
            let mut sweep = b - a;
            while sweep < 0.0 {
                sweep += TAU;
            }
            sweep
        };
        // The outward normal's angle of the edge `from`-`to` (counter-clockwise polygon).
        let normal = |from: Point, to: Point| {
            let d = to - from;
            d.y.atan2(d.x) - FRAC_PI_2
        };
        let mut out = Vec::with_capacity(n * (ARC_SEGMENTS + 2));
        for i in 0..n {
            let previous = self.vertices[(i + n - 1) % n];
            let vertex = self.vertices[i];
            let next = self.vertices[(i + 1) % n];
            let start = normal(previous, vertex);
            let sweep = step_angle(start, normal(vertex, next));
            // Circumscribed arc: tangent points pushed out so the polygon contains the disc.
            let segment = sweep / ARC_SEGMENTS as f64;
            let reach = radius / (segment / 2.0).cos();
            out.push(Point::new(
                vertex.x + radius * start.cos(),
                vertex.y + radius * start.sin(),
            ));
            for k in 0..ARC_SEGMENTS {
                let angle = start + segment * (k as f64 + 0.5);
                out.push(Point::new(
                    vertex.x + reach * angle.cos(),
                    vertex.y + reach * angle.sin(),
                ));
            }
            let end = start + sweep;
            out.push(Point::new(
                vertex.x + radius * end.cos(),
                vertex.y + radius * end.sin(),
            ));
        }
        out.dedup_by(|a, b| distance(*a, *b) <= TOUCHING_M);
        ConvexPolygon { vertices: out }
    }

    /// Whether `point` lies strictly inside (farther than [`TOUCHING_M`] from the boundary).
    pub fn contains_strictly(&self, point: Point) -> bool {
        let n = self.vertices.len();
        (0..n).all(|i| {
            let a = self.vertices[i];
            let b = self.vertices[(i + 1) % n];
            cross(b - a, point - a) / distance(a, b) > TOUCHING_M
        })
    }

    /// Whether the segment `from`-`to` passes through the interior (touching the boundary or
    /// running along an edge does not count).
    pub fn blocks(&self, from: Point, to: Point) -> bool {
        segment_crosses(half_planes(&self.vertices), from, to)
    }
}

fn first_non_finite(points: &[Point]) -> Option<usize> {
    points
        .iter()
        .position(|p| !p.x.is_finite() || !p.y.is_finite())
}

/// The inner half-planes `nx * x + ny * y >= offset` (unit normals) of a counter-clockwise convex
/// polygon's edges.
pub fn half_planes(vertices: &[Point]) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
    let n = vertices.len();
    (0..n).map(move |i| {
        let (a, b) = (vertices[i], vertices[(i + 1) % n]);
        let length = distance(a, b);
        // Counter-clockwise: the interior is to the left of each edge.
        let (nx, ny) = (-(b.y - a.y) / length, (b.x - a.x) / length);
        (nx, ny, nx * a.x + ny * a.y)
    })
}

/// Whether the segment `from`-`to` passes through the interior of the intersection of `planes`,
/// by clipping its parameter range against each half-plane (touching does not count).
pub fn segment_crosses(
    planes: impl IntoIterator<Item = (f64, f64, f64)>,
    from: Point,
    to: Point,
) -> bool {
    let (dx, dy) = (to.x - from.x, to.y - from.y);
    let (mut low, mut high) = (0.0f64, 1.0f64);
    for (nx, ny, offset) in planes {
        // Signed distance inside the edge at the start, and its rate along the segment.
        let inside = nx * from.x + ny * from.y - offset - TOUCHING_M;
        let rate = nx * dx + ny * dy;
        if rate.abs() < 1e-15 {
            if inside <= 0.0 {
                return false;
            }
        } else {
            let t = -inside / rate;
            if rate > 0.0 {
                low = low.max(t);
            } else {
                high = high.min(t);
            }
        }
        if low >= high {
            return false;
        }
    }
    (high - low) * dx.hypot(dy) > TOUCHING_M
}

/// Centroid of a polygon's vertices (the mean vertex: enough for contact normals).
pub fn centroid(vertices: &[Point]) -> Point {
    let sum = vertices.iter().fold(Vector2::zeros(), |acc, v| acc + v);
    sum / vertices.len().max(1) as f64
}

/// Separating-axis test of two convex counter-clockwise polygons; the normal points from `a` to `b`.
pub fn penetration(a: &[Point], b: &[Point]) -> Option<Penetration> {
    let mut best = Penetration {
        normal: Vector2::zeros(),
        depth: f64::INFINITY,
    };
    for polygon in [a, b] {
        let n = polygon.len();
        for i in 0..n {
            let edge = polygon[(i + 1) % n] - polygon[i];
            let norm = edge.norm();
            if norm < 1e-15 {
                continue;
            }
            let axis = Vector2::new(edge.y, -edge.x) / norm;
            let (a_min, a_max) = project(a, axis);
            let (b_min, b_max) = project(b, axis);
            let overlap = (a_max - b_min).min(b_max - a_min);
            if overlap <= 0.0 {
                return None;
            }
            if overlap < best.depth {
                best = Penetration {
                    normal: axis,
                    depth: overlap,
                };
            }
        }
    }
    if !best.depth.is_finite() {
        return None;
    }
    if (centroid(b) - centroid(a)).dot(&best.normal) < 0.0 {
        best.normal = -best.normal;
    }
    Some(best)
}

fn project(polygon: &[Point], axis: Vector2<f64>) -> (f64, f64) {
    polygon
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            let d = v.dot(&axis);
            (lo.min(d), hi.max(d))
        })
}

/// Andrew's monotone chain; drops collinear points; counter-clockwise.
fn convex_hull(points: &[Point]) -> Vec<Point> {
    let mut sorted: Vec<Point> = points.to_vec();
    sorted.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    sorted.dedup();
    if sorted.len() < 3 {
        return sorted;
    }
    let mut hull = half_hull(sorted.iter());
    hull.extend(half_hull(sorted.iter().rev()));
    hull
}

/// One chain of the monotone-chain hull, without its last point (the next chain's first).
fn half_hull<'a>(points: impl Iterator<Item = &'a Point>) -> Vec<Point> {
    let mut chain: Vec<Point> = Vec::new();
    for p in points {
        while chain.len() >= 2
            && cross(
                chain[chain.len() - 1] - chain[chain.len() - 2],
                p - chain[chain.len() - 2],
            ) <= 1e-15
        {
            chain.pop();
        }
        chain.push(*p);
    }
    chain.pop();
    chain
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minkowski_sum_of_two_squares_is_the_square_of_summed_sides() {
        let a = ConvexPolygon::rectangle(2.0, 2.0).unwrap();
        let b = ConvexPolygon::rectangle(1.0, 1.0).unwrap();
        let sum = a.minkowski_sum(&b);
        assert_eq!(sum.vertices().len(), 4);
        assert!(sum.contains(Vector2::new(1.49, 1.49)));
        assert!(!sum.contains(Vector2::new(1.51, 0.0)));
    }

    #[test]
    fn penetration_depth_and_normal_match_overlapping_boxes() {
        let a = ConvexPolygon::rectangle(2.0, 1.0).unwrap();
        let b = a.transformed(&Pose2::new(1.9, 0.2, 0.0));
        let pen = a.penetration(&b).unwrap();
        assert!((pen.depth - 0.1).abs() < 1e-12);
        assert!((pen.normal - Vector2::new(1.0, 0.0)).norm() < 1e-12);
        assert!(a
            .penetration(&a.transformed(&Pose2::new(2.1, 0.0, 0.0)))
            .is_none());
    }

    #[test]
    fn collinear_points_are_rejected_as_a_polygon() {
        let line = [
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 1.0),
            Vector2::new(2.0, 2.0),
        ];
        assert_eq!(
            ConvexPolygon::hull_of(&line),
            Err(PolygonError::Degenerate(3))
        );
        assert_eq!(
            ConvexPolygon::hull_of(&[Vector2::new(0.0, 0.0), Vector2::new(f64::NAN, 0.0)]),
            Err(PolygonError::NotFinite(1))
        );
    }

    fn square() -> ConvexPolygon {
        ConvexPolygon::spanning(Point::new(0.0, 0.0), Point::new(1.0, 1.0)).unwrap()
    }

    #[test]
    fn polygons_given_in_order_must_be_convex_with_area() {
        assert_eq!(
            ConvexPolygon::new(vec![Point::new(0.0, 0.0), Point::new(1.0, 0.0)]),
            Err(PolygonError::TooFewVertices(2))
        );
        let dart = vec![
            Point::new(0.0, 0.0),
            Point::new(2.0, 0.0),
            Point::new(1.0, 0.5),
            Point::new(1.0, 2.0),
        ];
        assert_eq!(ConvexPolygon::new(dart), Err(PolygonError::NotConvex));
        let clockwise = vec![
            Point::new(0.0, 0.0),
            Point::new(0.0, 1.0),
            Point::new(1.0, 0.0),
        ];
        assert!(ConvexPolygon::new(clockwise).is_ok());
    }

    #[test]
    fn inflation_contains_every_point_within_the_radius() {
        let grown = square().inflate(0.3);
        for k in 0..360 {
            let angle = (k as f64).to_radians();
            let corner = Point::new(1.0 + 0.299 * angle.cos(), 1.0 + 0.299 * angle.sin());
            assert!(grown.contains_strictly(corner), "{corner:?}");
        }
        assert!(!grown.contains_strictly(Point::new(1.5, 0.5)));
    }

    #[test]
    fn segments_through_the_interior_are_blocked_but_touching_ones_are_not() {
        let square = square();
        assert!(square.blocks(Point::new(-1.0, 0.5), Point::new(2.0, 0.5)));
        assert!(!square.blocks(Point::new(-1.0, 0.0), Point::new(2.0, 0.0)));
        assert!(!square.blocks(Point::new(-1.0, 2.0), Point::new(2.0, 2.0)));
        assert!(square.blocks(Point::new(0.0, 0.0), Point::new(1.0, 1.0)));
        assert!(!square.blocks(Point::new(1.0, 1.0), Point::new(2.0, 3.0)));
    }
}
