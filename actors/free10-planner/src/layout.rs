//! Scenario free10's layout (paper VIII-1, Fig. 15): seeded starts on the left of the
//! 12.8 m x 3.7 m workspace, goals on a ring on the right, around a virtual obstacle at (0, 0).
//! Fleets of more than [`MAX_RING`] boats (for load tests) start on a grid on the left and go to a
//! grid on the right: a ring that size would not fit in the pool.

use std::f64::consts::PI;

use flotilla_model::{Pose2, Rect};
use flotilla_planning::Point;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The virtual obstacle: a 1 m square at the origin, for the planner only.
pub const VIRTUAL_OBSTACLE: Rect = Rect {
    min_x: -0.5,
    min_y: -0.5,
    max_x: 0.5,
    max_y: 0.5,
};
/// The largest fleet that goes to a ring; larger ones go to a grid.
pub const MAX_RING: usize = 12;
/// Least distance between starts, so a boat turning in place clears its neighbours.
const START_SEPARATION_M: f64 = 0.9;
const RING_CENTRE: (f64, f64) = (4.4, 0.0);
const RING_MIN_RADIUS_M: f64 = 1.2;
/// Spacing of the grid layout (x, y) for large fleets.
const GRID_SPACING_M: (f64, f64) = (0.7, 0.6);

/// Where the boats start and where the goals are.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Each boat's start.
    pub starts: Vec<Pose2>,
    /// Each boat's goal.
    pub goals: Vec<Point>,
    /// Least centre distance the planner keeps between boats.
    pub safety_distance_m: f64,
}

/// A fleet the layout cannot place.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayoutError {
    /// No boats.
    #[error("free10 needs at least one boat")]
    NoBoats,
    /// More boats (first) than the grid holds (second).
    #[error("{0} boats do not fit in the pool's start and goal areas (at most {1})")]
    TooMany(usize, usize),
}

fn grid(boats: usize, min_x: f64, max_x: f64) -> Vec<(f64, f64)> {
    let (dx, dy) = GRID_SPACING_M;
    let cols = ((max_x - min_x) / dx).floor() as usize + 1;
    let rows = (3.0 / dy).floor() as usize + 1;
    (0..boats.min(cols * rows))
        .map(|k| {
            (
                min_x + (k / rows) as f64 * dx,
                -1.5 + (k % rows) as f64 * dy,
            )
        })
        .collect()
}

/// Largest fleet the grid layout holds.
pub fn max_boats() -> usize {
    grid(usize::MAX, -5.9, -1.0).len()
}

impl Layout {
    /// Random starts on the left (seeded), goals on a ring on the right (or grids, see the module doc).
    pub fn new(boats: usize, seed: u64) -> Result<Self, LayoutError> {
        if boats == 0 {
            return Err(LayoutError::NoBoats);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        if boats <= MAX_RING {
            let mut starts: Vec<Pose2> = Vec::with_capacity(boats);
            let mut misses = 0;
            while starts.len() < boats {
                let candidate = Pose2::new(
                    rng.gen_range(-5.9..-3.4),
                    rng.gen_range(-1.5..1.5),
                    rng.gen_range(-PI..PI),
                );
                if starts
                    .iter()
                    .all(|s| (s.x - candidate.x).hypot(s.y - candidate.y) >= START_SEPARATION_M)
                {
                    starts.push(candidate);
                } else {
                    misses += 1;
                }
                // Random placement can jam before the fleet fits: start the draw over.
                if misses > 1000 {
                    starts.clear();
                    misses = 0;
                }
            }
            let radius = RING_MIN_RADIUS_M.max(boats as f64 * 0.75 / (2.0 * PI));
            let goals = (0..boats)
                .map(|k| {
                    let angle = 2.0 * PI * k as f64 / boats as f64;
                    Point::new(
                        RING_CENTRE.0 + radius * angle.cos(),
                        RING_CENTRE.1 + radius * angle.sin(),
                    )
                })
                .collect();
            return Ok(Self {
                starts,
                goals,
                safety_distance_m: 0.7,
            });
        }
        if boats > max_boats() {
            return Err(LayoutError::TooMany(boats, max_boats()));
        }
        let left = grid(boats, -5.9, -1.0);
        let starts = left
            .iter()
            .map(|&(x, y)| {
                Pose2::new(
                    x + rng.gen_range(-0.02..0.02),
                    y + rng.gen_range(-0.02..0.02),
                    rng.gen_range(-PI..PI),
                )
            })
            .collect();
        let goals = grid(boats, 1.0, 5.9)
            .into_iter()
            .map(|(x, y)| Point::new(x, y))
            .collect();
        Ok(Self {
            starts,
            goals,
            safety_distance_m: 0.55,
        })
    }
}

#[cfg(test)]
mod tests {
    use flotilla_model::paper_rig;
    use flotilla_planning::{plan_trajectories, ConvexPolygon, TrajectoryParams};

    use super::*;

    fn obstacle() -> ConvexPolygon {
        let r = VIRTUAL_OBSTACLE;
        ConvexPolygon::spanning(Point::new(r.min_x, r.min_y), Point::new(r.max_x, r.max_y)).unwrap()
    }

    #[test]
    fn ten_boats_start_apart_in_the_first_camera_and_end_in_the_last_on_a_ring() {
        let rig = paper_rig(false);
        for seed in 0..20 {
            let layout = Layout::new(10, seed).unwrap();
            for (i, a) in layout.starts.iter().enumerate() {
                assert!(
                    a.x < rig[0].coverage.max_x - 0.4,
                    "start {a:?} not in camera 0 alone"
                );
                for b in &layout.starts[i + 1..] {
                    assert!((a.x - b.x).hypot(a.y - b.y) >= START_SEPARATION_M);
                }
            }
            for goal in &layout.goals {
                assert!(
                    goal.x > rig[3].coverage.min_x + 0.4,
                    "goal {goal:?} not in camera 3 alone"
                );
                let r = (goal.x - RING_CENTRE.0).hypot(goal.y - RING_CENTRE.1);
                assert!((r - RING_MIN_RADIUS_M).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn the_planner_finds_collision_free_paths_around_the_virtual_obstacle_for_every_layout() {
        for boats in [1, 7, 10, 20, max_boats()] {
            let layout = Layout::new(boats, 3).unwrap();
            let starts: Vec<Point> = layout.starts.iter().map(|p| Point::new(p.x, p.y)).collect();
            let params = TrajectoryParams {
                safety_distance: layout.safety_distance_m,
                ..TrajectoryParams::default()
            };
            let plan = plan_trajectories(&starts, &layout.goals, &[obstacle()], params).unwrap();
            for boat in &plan.boats {
                let crosses = boat.path.windows(2).any(|w| obstacle().blocks(w[0], w[1]));
                assert!(!crosses, "boat {} crosses the obstacle", boat.boat);
            }
        }
    }

    #[test]
    fn fleets_too_large_or_empty_are_refused() {
        assert_eq!(Layout::new(0, 1), Err(LayoutError::NoBoats));
        let too_many = max_boats() + 1;
        assert_eq!(
            Layout::new(too_many, 1),
            Err(LayoutError::TooMany(too_many, max_boats()))
        );
    }
}
