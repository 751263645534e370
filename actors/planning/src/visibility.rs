//! Visibility graph of obstacles inflated by the boat radius, and shortest paths over it.
//!
//! A shortest path among convex obstacles bends only at obstacle corners, so the graph's nodes
//! are the corners of the inflated obstacles that lie in free water; a path from a point to a
//! point is either the straight segment or goes through those corners.
//!
//! Where a shortest path bends round a corner, both segments meeting there are tangent to that
//! corner's obstacle (the obstacle lies inside the turn, so neither segment's line cuts it at
//! the corner). Only such segments are kept: corner-to-corner edges tangent at both ends (the
//! pruned visibility graph), and from a start or to a goal only the corners tangent to it. The
//! corner-to-corner distances are computed once (Floyd-Warshall on the pruned graph: a few
//! hundred corners), so a start needs no Dijkstra of its own: its distance to every corner is
//! the least over the corners it sees of the straight leg plus that corner's distance.

use flotilla_model::polygon::{half_planes, segment_crosses};
use flotilla_model::{distance, ConvexPolygon, Point};

/// Cross products within this of zero count as tangent (keeping a segment is always safe).
const TANGENT_TOLERANCE: f64 = 1e-9;
const NO_NODE: u32 = u32::MAX;

/// Inflated obstacles and the shortest distances between their free corners.
#[derive(Clone, Debug)]
pub struct VisibilityGraph {
    obstacles: Vec<ConvexPolygon>,
    /// The inflated obstacles as inner half-planes, for the many segment tests.
    clips: Vec<Clip>,
    bounds: Vec<(Point, Point)>,
    nodes: Vec<Point>,
    /// The corners before and after each node on its obstacle, for the tangent test.
    neighbours: Vec<(Point, Point)>,
    /// Row-major node-to-node shortest distances over the pruned graph (`INFINITY`: none).
    distance: Vec<f64>,
    /// Row-major next node on the shortest path from a node to a node.
    next: Vec<u32>,
}

/// Shortest distances from one start to every corner, with the corner each leaves by.
#[derive(Clone, Debug)]
struct FromStart {
    distance: Vec<f64>,
    first: Vec<u32>,
}

impl VisibilityGraph {
    /// The graph for a boat of `radius` among `obstacles`.
    pub fn new(obstacles: &[ConvexPolygon], radius: f64) -> VisibilityGraph {
        let inflated: Vec<ConvexPolygon> = obstacles.iter().map(|o| o.inflate(radius)).collect();
        let bounds = inflated.iter().map(bounding_box).collect();
        let clips = inflated.iter().map(Clip::new).collect();
        let mut graph = VisibilityGraph {
            obstacles: inflated,
            clips,
            bounds,
            nodes: Vec::new(),
            neighbours: Vec::new(),
            distance: Vec::new(),
            next: Vec::new(),
        };
        for obstacle in &graph.obstacles {
            let v = obstacle.vertices();
            let m = v.len();
            for k in 0..m {
                if graph.is_free(v[k]) {
                    graph.nodes.push(v[k]);
                    graph.neighbours.push((v[(k + m - 1) % m], v[(k + 1) % m]));
                }
            }
        }
        let n = graph.nodes.len();
        graph.distance = vec![f64::INFINITY; n * n];
        graph.next = vec![NO_NODE; n * n];
        for a in 0..n {
            graph.distance[a * n + a] = 0.0;
            graph.next[a * n + a] = a as u32;
            for b in a + 1..n {
                let (pa, pb) = (graph.nodes[a], graph.nodes[b]);
                if graph.tangent(a, pb) && graph.tangent(b, pa) && graph.visible(pa, pb) {
                    let length = distance(pa, pb);
                    graph.distance[a * n + b] = length;
                    graph.distance[b * n + a] = length;
                    graph.next[a * n + b] = b as u32;
                    graph.next[b * n + a] = a as u32;
                }
            }
        }
        // Floyd-Warshall: a few hundred corners, once per graph.
        for k in 0..n {
            let through: Vec<f64> = graph.distance[k * n..(k + 1) * n].to_vec();
            for a in 0..n {
                let to_k = graph.distance[a * n + k];
                if !to_k.is_finite() {
                    continue;
                }
                let hop = graph.next[a * n + k];
                let row = a * n..(a + 1) * n;
                let (distance, next) = (&mut graph.distance[row.clone()], &mut graph.next[row]);
                for ((best, step), &rest) in distance.iter_mut().zip(next.iter_mut()).zip(&through)
                {
                    let candidate = to_k + rest;
                    if candidate < *best {
                        *best = candidate;
                        *step = hop;
                    }
                }
            }
        }
        graph
    }

    /// Whether a boat centred at `point` clears every obstacle.
    pub fn is_free(&self, point: Point) -> bool {
        self.obstacles
            .iter()
            .zip(&self.bounds)
            .all(|(o, b)| !inside_box(b, point) || !o.contains_strictly(point))
    }

    /// The free point nearest `from`, searched on rings `step` apart out to `reach` (`from`
    /// itself if it is free); `None` if there is none that near.
    pub fn nearest_free(&self, from: Point, step: f64, reach: f64) -> Option<Point> {
        const DIRECTIONS: usize = 32;
        if self.is_free(from) {
            return Some(from);
        }
        if step.is_nan() || step <= 0.0 {
            return None;
        }
        let rings = (reach / step).floor() as usize;
        (1..=rings).find_map(|ring| {
            let r = ring as f64 * step;
            (0..DIRECTIONS)
                .map(|k| {
                    let angle = std::f64::consts::TAU * k as f64 / DIRECTIONS as f64;
                    Point::new(from.x + r * angle.cos(), from.y + r * angle.sin())
                })
                .find(|&p| self.is_free(p))
        })
    }

    /// Whether a boat can travel straight from `from` to `to`.
    pub fn visible(&self, from: Point, to: Point) -> bool {
        let segment = (
            Point::new(from.x.min(to.x), from.y.min(to.y)),
            Point::new(from.x.max(to.x), from.y.max(to.y)),
        );
        self.clips.iter().zip(&self.bounds).all(|(clip, b)| {
            !boxes_overlap(b, &segment) || line_misses_box(b, from, to) || !clip.blocks(from, to)
        })
    }

    /// Shortest path lengths from every start to every goal, row-major (`INFINITY` if none).
    pub fn path_lengths(&self, starts: &[Point], goals: &[Point]) -> Vec<f64> {
        let goal_views: Vec<Vec<(u32, f64)>> = goals.iter().map(|&g| self.view(g)).collect();
        let mut lengths = Vec::with_capacity(starts.len() * goals.len());
        let mut from = FromStart {
            distance: Vec::new(),
            first: Vec::new(),
        };
        for &start in starts {
            self.distances_from(start, &mut from);
            for (g, &goal) in goals.iter().enumerate() {
                // The straight segment is the shortest of all when it is clear.
                let length = if self.visible(start, goal) {
                    // sqrt rather than hypot (no overflow at these scales), for the million pairs.
                    let (dx, dy) = (goal.x - start.x, goal.y - start.y);
                    (dx * dx + dy * dy).sqrt()
                } else {
                    goal_views[g]
                        .iter()
                        .map(|&(node, d)| from.distance[node as usize] + d)
                        .fold(f64::INFINITY, f64::min)
                };
                lengths.push(length);
            }
        }
        lengths
    }

    /// The shortest path from `from` to `to` (both ends included), if any.
    pub fn shortest_path(&self, from: Point, to: Point) -> Option<Vec<Point>> {
        if self.visible(from, to) {
            return Some(vec![from, to]);
        }
        let mut start = FromStart {
            distance: Vec::new(),
            first: Vec::new(),
        };
        self.distances_from(from, &mut start);
        let (last, _) = self
            .view(to)
            .into_iter()
            .map(|(node, d)| (node as usize, start.distance[node as usize] + d))
            .filter(|&(_, total)| total.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let n = self.nodes.len();
        let mut path = vec![from];
        let mut node = start.first[last] as usize;
        path.push(self.nodes[node]);
        while node != last {
            node = self.next[node * n + last] as usize;
            path.push(self.nodes[node]);
        }
        path.push(to);
        Some(path)
    }

    /// Whether the line from `point` to node `node` is tangent to the node's obstacle there
    /// (both of its neighbouring corners on one side).
    fn tangent(&self, node: usize, point: Point) -> bool {
        let b = self.nodes[node];
        let (p, q) = self.neighbours[node];
        let (dx, dy) = (b.x - point.x, b.y - point.y);
        let side = |c: Point| dx * (c.y - b.y) - dy * (c.x - b.x);
        let (s, t) = (side(p), side(q));
        (s >= -TANGENT_TOLERANCE && t >= -TANGENT_TOLERANCE)
            || (s <= TANGENT_TOLERANCE && t <= TANGENT_TOLERANCE)
    }

    /// Nodes tangent to and visible from `point`, with their distances.
    fn view(&self, point: Point) -> Vec<(u32, f64)> {
        (0..self.nodes.len())
            .filter(|&node| self.tangent(node, point) && self.visible(point, self.nodes[node]))
            .map(|node| (node as u32, distance(point, self.nodes[node])))
            .collect()
    }

    /// Distances from a free point to every node, and the node each path leaves by.
    fn distances_from(&self, start: Point, out: &mut FromStart) {
        let n = self.nodes.len();
        out.distance.clear();
        out.distance.resize(n, f64::INFINITY);
        out.first.clear();
        out.first.resize(n, NO_NODE);
        for (a, leg) in self.view(start) {
            let row = &self.distance[a as usize * n..(a as usize + 1) * n];
            for (b, &rest) in row.iter().enumerate() {
                let total = leg + rest;
                if total < out.distance[b] {
                    out.distance[b] = total;
                    out.first[b] = a;
                }
            }
        }
    }
}

/// A convex polygon as the intersection of inner half-planes `nx * x + ny * y >= offset`
/// (unit normals), so a segment test needs no square roots.
#[derive(Clone, Debug)]
struct Clip {
    planes: Vec<(f64, f64, f64)>,
}

impl Clip {
    fn new(polygon: &ConvexPolygon) -> Clip {
        Clip {
            planes: half_planes(polygon.vertices()).collect(),
        }
    }

    /// Same test as [`ConvexPolygon::blocks`], on planes computed once.
    fn blocks(&self, from: Point, to: Point) -> bool {
        segment_crosses(self.planes.iter().copied(), from, to)
    }
}

fn bounding_box(polygon: &ConvexPolygon) -> (Point, Point) {
    let v = polygon.vertices();
    let min = v
        .iter()
        .fold(Point::new(f64::INFINITY, f64::INFINITY), |a, p| {
            Point::new(a.x.min(p.x), a.y.min(p.y))
        });
    let max = v
        .iter()
        .fold(Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY), |a, p| {
            Point::new(a.x.max(p.x), a.y.max(p.y))
        });
    (min, max)
}

fn inside_box(b: &(Point, Point), p: Point) -> bool {
    p.x >= b.0.x && p.x <= b.1.x && p.y >= b.0.y && p.y <= b.1.y
}

/// Whether the whole box lies strictly on one side of the line through `from` and `to` (then
/// the segment cannot cross the obstacle inside it): four cross products instead of clipping
/// against every edge, for the many diagonal segments whose box overlaps an obstacle's.
fn line_misses_box(b: &(Point, Point), from: Point, to: Point) -> bool {
    const MARGIN: f64 = 1e-6;
    let (dx, dy) = (to.x - from.x, to.y - from.y);
    let side = |x: f64, y: f64| dx * (y - from.y) - dy * (x - from.x);
    let corners = [
        side(b.0.x, b.0.y),
        side(b.1.x, b.0.y),
        side(b.0.x, b.1.y),
        side(b.1.x, b.1.y),
    ];
    // Scaled by the segment's length, so the margin is a distance.
    let margin = MARGIN * (dx.abs() + dy.abs());
    corners.iter().all(|&c| c > margin) || corners.iter().all(|&c| c < -margin)
}

fn boxes_overlap(a: &(Point, Point), b: &(Point, Point)) -> bool {
    a.0.x <= b.1.x && b.0.x <= a.1.x && a.0.y <= b.1.y && b.0.y <= a.1.y
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_free_point_to_one_inside_an_inflated_obstacle_lies_just_past_its_nearest_edge() {
        let block = ConvexPolygon::spanning(Point::new(-1.0, -0.2), Point::new(1.0, 0.2)).unwrap();
        let graph = VisibilityGraph::new(&[block], 0.3);
        let inside = Point::new(0.2, 0.4);
        let out = graph.nearest_free(inside, 0.05, 1.0).unwrap();
        assert!(graph.is_free(out));
        assert!(
            (out.x - 0.2).abs() < 1e-9 && (out.y - 0.5).abs() < 1e-9,
            "{out:?}"
        );
        let clear = Point::new(3.0, 3.0);
        assert_eq!(graph.nearest_free(clear, 0.05, 1.0), Some(clear));
        assert_eq!(graph.nearest_free(Point::new(0.0, 0.0), 0.05, 0.3), None);
    }

    #[test]
    fn paths_go_around_an_obstacle_and_straight_where_clear() {
        let wall = ConvexPolygon::spanning(Point::new(-0.1, -1.0), Point::new(0.1, 1.0)).unwrap();
        let graph = VisibilityGraph::new(&[wall], 0.2);
        let from = Point::new(-2.0, 0.0);
        let to = Point::new(2.0, 0.0);
        let path = graph.shortest_path(from, to).unwrap();
        assert!(path.len() > 2);
        let length: f64 = path.windows(2).map(|w| distance(w[0], w[1])).sum();
        // Around the inflated corner at (0.3, 1.2): at least 2 * hypot(1.7, 1.2).
        assert!(
            length >= 2.0 * 1.7f64.hypot(1.2) - 1e-6 && length < 5.0,
            "{length}"
        );
        let lengths =
            graph.path_lengths(&[from, Point::new(-2.0, 3.0)], &[to, Point::new(2.0, 3.0)]);
        assert!((lengths[0] - length).abs() < 1e-9);
        assert!((lengths[3] - 4.0).abs() < 1e-9);
        for pair in path.windows(2) {
            assert!(graph.visible(pair[0], pair[1]));
        }
    }
}
