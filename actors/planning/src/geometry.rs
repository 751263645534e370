//! Convex polygons and their inflation by a boat radius.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A point or vector in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// East (m).
    pub x: f64,
    /// North (m).
    pub y: f64,
}

impl Point {
    /// The point (`x`, `y`).
    pub const fn new(x: f64, y: f64) -> Point {
        Point { x, y }
    }

    /// Euclidean distance to `other` (m).
    pub fn distance(self, other: Point) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    fn minus(self, other: Point) -> Point {
        Point::new(self.x - other.x, self.y - other.y)
    }

    fn cross(self, other: Point) -> f64 {
        self.x * other.y - self.y * other.x
    }
}

/// Why a polygon was rejected.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum PolygonError {
    /// A polygon of this many vertices, fewer than three.
    #[error("a polygon needs at least three vertices, got {0}")]
    TooFewVertices(usize),
    /// The vertex of this index is not finite.
    #[error("polygon vertex {0} is not a finite number")]
    NotFinite(usize),
    /// The vertices are not convex or enclose no area.
    #[error("the polygon is not convex or has no area")]
    NotConvex,
}

/// A convex polygon, vertices counter-clockwise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvexPolygon {
    vertices: Vec<Point>,
}

/// Segments of the circular arc at each corner of an inflated polygon.
const ARC_SEGMENTS: usize = 3;
/// Distances below this are treated as touching.
pub(crate) const EPSILON: f64 = 1e-9;

impl ConvexPolygon {
    /// A convex polygon from its vertices in either orientation.
    pub fn new(mut vertices: Vec<Point>) -> Result<ConvexPolygon, PolygonError> {
        if vertices.len() < 3 {
            return Err(PolygonError::TooFewVertices(vertices.len()));
        }
        if let Some(index) = vertices
            .iter()
            .position(|p| !p.x.is_finite() || !p.y.is_finite())
        {
            return Err(PolygonError::NotFinite(index));
        }
        let area: f64 = (0..vertices.len())
            .map(|i| vertices[i].cross(vertices[(i + 1) % vertices.len()]))
            .sum();
        if area.abs() <= EPSILON {
            return Err(PolygonError::NotConvex);
        }
        if area < 0.0 {
            vertices.reverse();
        }
        let n = vertices.len();
        let convex = (0..n).all(|i| {
            let a = vertices[i];
            let b = vertices[(i + 1) % n];
            let c = vertices[(i + 2) % n];
            b.minus(a).cross(c.minus(b)) >= -EPSILON
        });
        if !convex {
            return Err(PolygonError::NotConvex);
        }
        Ok(ConvexPolygon { vertices })
    }

    /// An axis-aligned rectangle.
    pub fn rectangle(min: Point, max: Point) -> Result<ConvexPolygon, PolygonError> {
        ConvexPolygon::new(vec![
            min,
            Point::new(max.x, min.y),
            max,
            Point::new(min.x, max.y),
        ])
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Point] {
        &self.vertices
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
                sweep += std::f64::consts::TAU;
            }
            sweep
        };
        let mut out = Vec::with_capacity(n * (ARC_SEGMENTS + 1));
        for i in 0..n {
            let previous = self.vertices[(i + n - 1) % n];
            let vertex = self.vertices[i];
            let next = self.vertices[(i + 1) % n];
            // Outward normals of the edges before and after this vertex (CCW polygon).
            let normal = |from: Point, to: Point| {
                let d = to.minus(from);
                (d.y).atan2(d.x) - std::f64::consts::FRAC_PI_2
            };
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
        out.dedup_by(|a, b| a.distance(*b) <= EPSILON);
        ConvexPolygon { vertices: out }
    }

    /// Whether `point` lies strictly inside (farther than `EPSILON` from the boundary).
    pub fn contains_strictly(&self, point: Point) -> bool {
        let n = self.vertices.len();
        (0..n).all(|i| {
            let a = self.vertices[i];
            let b = self.vertices[(i + 1) % n];
            b.minus(a).cross(point.minus(a)) / a.distance(b) > EPSILON
        })
    }

    /// Whether the segment `from`-`to` passes through the interior (touching the boundary or
    /// running along an edge does not count).
    pub fn blocks(&self, from: Point, to: Point) -> bool {
        segment_crosses(half_planes(&self.vertices), from, to)
    }
}

/// The inner half-planes `nx * x + ny * y >= offset` (unit normals) of a counter-clockwise convex
/// polygon's edges.
pub(crate) fn half_planes(vertices: &[Point]) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
    let n = vertices.len();
    (0..n).map(move |i| {
        let (a, b) = (vertices[i], vertices[(i + 1) % n]);
        let length = a.distance(b);
        // Counter-clockwise: the interior is to the left of each edge.
        let (nx, ny) = (-(b.y - a.y) / length, (b.x - a.x) / length);
        (nx, ny, nx * a.x + ny * a.y)
    })
}

/// Whether the segment `from`-`to` passes through the interior of the intersection of `planes`,
/// by clipping its parameter range against each half-plane (touching does not count).
pub(crate) fn segment_crosses(
    planes: impl IntoIterator<Item = (f64, f64, f64)>,
    from: Point,
    to: Point,
) -> bool {
    let (dx, dy) = (to.x - from.x, to.y - from.y);
    let (mut low, mut high) = (0.0f64, 1.0f64);
    for (nx, ny, offset) in planes {
        // Signed distance inside the edge at the start, and its rate along the segment.
        let inside = nx * from.x + ny * from.y - offset - EPSILON;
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
    (high - low) * dx.hypot(dy) > EPSILON
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> ConvexPolygon {
        ConvexPolygon::rectangle(Point::new(0.0, 0.0), Point::new(1.0, 1.0)).unwrap()
    }

    #[test]
    fn polygons_must_be_convex_with_area() {
        assert!(ConvexPolygon::new(vec![Point::new(0.0, 0.0), Point::new(1.0, 0.0)]).is_err());
        let dart = vec![
            Point::new(0.0, 0.0),
            Point::new(2.0, 0.0),
            Point::new(1.0, 0.5),
            Point::new(1.0, 2.0),
        ];
        assert_eq!(
            ConvexPolygon::new(dart).unwrap_err(),
            PolygonError::NotConvex
        );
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
