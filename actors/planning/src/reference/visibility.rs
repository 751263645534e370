//! The visibility graph as it was before the fast path (kept as the benchmark's baseline and
//! the tests' reference): every pair of free corners, a dense Dijkstra from every start, run
//! again for every assigned path.
//!
//! A shortest path among convex obstacles bends only at obstacle corners, so the graph's nodes
//! are the corners of the inflated obstacles that lie in free water; a path from a point to a
//! point is either the straight segment or goes through those corners (Dijkstra).

use flotilla_model::polygon::{half_planes, segment_crosses};
use flotilla_model::{distance, ConvexPolygon, Point};

/// Inflated obstacles and the visibility between their free corners.
#[derive(Clone, Debug)]
pub struct DenseVisibilityGraph {
    obstacles: Vec<ConvexPolygon>,
    /// The inflated obstacles as inner half-planes, for the many segment tests.
    clips: Vec<Clip>,
    bounds: Vec<(Point, Point)>,
    nodes: Vec<Point>,
    /// Row-major node-to-node distances, `INFINITY` where not visible.
    edges: Vec<f64>,
}

impl DenseVisibilityGraph {
    /// The graph for a boat of `radius` among `obstacles`.
    pub fn new(obstacles: &[ConvexPolygon], radius: f64) -> DenseVisibilityGraph {
        let inflated: Vec<ConvexPolygon> = obstacles.iter().map(|o| o.inflate(radius)).collect();
        let bounds = inflated.iter().map(bounding_box).collect();
        let clips = inflated.iter().map(Clip::new).collect();
        let mut graph = DenseVisibilityGraph {
            obstacles: inflated,
            clips,
            bounds,
            nodes: Vec::new(),
            edges: Vec::new(),
        };
        let corners: Vec<Point> = graph
            .obstacles
            .iter()
            .flat_map(|o| o.vertices().iter().copied())
            .collect();
        graph.nodes = corners.into_iter().filter(|&p| graph.is_free(p)).collect();
        let n = graph.nodes.len();
        graph.edges = vec![f64::INFINITY; n * n];
        for a in 0..n {
            for b in a + 1..n {
                if graph.visible(graph.nodes[a], graph.nodes[b]) {
                    let length = distance(graph.nodes[a], graph.nodes[b]);
                    graph.edges[a * n + b] = length;
                    graph.edges[b * n + a] = length;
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

    /// Whether a boat can travel straight from `from` to `to`.
    pub fn visible(&self, from: Point, to: Point) -> bool {
        let segment = (
            Point::new(from.x.min(to.x), from.y.min(to.y)),
            Point::new(from.x.max(to.x), from.y.max(to.y)),
        );
        self.clips
            .iter()
            .zip(&self.bounds)
            .all(|(clip, b)| !boxes_overlap(b, &segment) || !clip.blocks(from, to))
    }

    /// Shortest path lengths from every start to every goal, row-major (`INFINITY` if none).
    pub fn path_lengths(&self, starts: &[Point], goals: &[Point]) -> Vec<f64> {
        let goal_views: Vec<Vec<(usize, f64)>> = goals.iter().map(|&g| self.view(g)).collect();
        let mut lengths = Vec::with_capacity(starts.len() * goals.len());
        for &start in starts {
            let (from_start, _) = self.dijkstra(start);
            for (g, &goal) in goals.iter().enumerate() {
                // The straight segment is the shortest of all when it is clear.
                let length = if self.visible(start, goal) {
                    distance(start, goal)
                } else {
                    goal_views[g]
                        .iter()
                        .map(|&(node, d)| from_start[node] + d)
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
        let (distance, previous) = self.dijkstra(from);
        let (last, _) = self
            .view(to)
            .into_iter()
            .map(|(node, d)| (node, distance[node] + d))
            .filter(|&(_, total)| total.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let mut path = vec![to];
        let mut node = Some(last);
        while let Some(current) = node {
            path.push(self.nodes[current]);
            node = previous[current];
        }
        path.push(from);
        path.reverse();
        Some(path)
    }

    /// Nodes visible from `point`, with their distances.
    fn view(&self, point: Point) -> Vec<(usize, f64)> {
        (0..self.nodes.len())
            .filter(|&node| self.visible(point, self.nodes[node]))
            .map(|node| (node, distance(point, self.nodes[node])))
            .collect()
    }

    /// Dense Dijkstra from a free point over the nodes: distances and predecessors.
    fn dijkstra(&self, from: Point) -> (Vec<f64>, Vec<Option<usize>>) {
        let n = self.nodes.len();
        let mut distance = vec![f64::INFINITY; n];
        let mut previous = vec![None; n];
        let mut done = vec![false; n];
        for (node, d) in self.view(from) {
            distance[node] = d;
        }
        for _ in 0..n {
            let next = (0..n)
                .filter(|&v| !done[v] && distance[v].is_finite())
                .min_by(|&a, &b| distance[a].total_cmp(&distance[b]));
            let Some(u) = next else { break };
            done[u] = true;
            for v in 0..n {
                let through = distance[u] + self.edges[u * n + v];
                if !done[v] && through < distance[v] {
                    distance[v] = through;
                    previous[v] = Some(u);
                }
            }
        }
        (distance, previous)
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

fn boxes_overlap(a: &(Point, Point), b: &(Point, Point)) -> bool {
    a.0.x <= b.1.x && b.0.x <= a.1.x && a.0.y <= b.1.y && b.0.y <= a.1.y
}
