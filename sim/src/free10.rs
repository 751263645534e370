//! Scenario free10 (paper VIII-1, Fig. 15): boats from arbitrary starts on the left of the
//! 12.8 m x 3.7 m workspace to a ring on the right, around a virtual obstacle at (0, 0), crossing
//! all four camera regions. The free10 planner actor plans with the trajectory planner; the run
//! ends when every boat is within [`GOAL_TOLERANCE_M`] of its goal after its plan has ended, or
//! at the run's simulated time limit.
//!
//! As the paper's quadrotor did, a shadow ([`DEFAULT_OCCLUSION`]) hides part of the route from
//! every camera for a while; the localizer coasts the boats through it.
//!
//! Fleets of more than [`MAX_RING`] boats (for load tests) start on a grid on the left and go to a
//! grid on the right: a ring that size would not fit in the pool.

use std::f64::consts::PI;

use flotilla_model::{Pose2, Rect};
use flotilla_physics::camera::Occlusion;
use flotilla_planning::Point;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Map, Value};

use super::monitor::Observed;
use super::scenario::{ActorLine, Marks, Scenario};

pub const GOAL_TOLERANCE_M: f64 = 0.15;
/// The virtual obstacle: a 1 m square at the origin, for the planner only.
pub const VIRTUAL_OBSTACLE: Rect = Rect {
    min_x: -0.5,
    min_y: -0.5,
    max_x: 0.5,
    max_y: 0.5,
};
pub const MAX_RING: usize = 12;
/// A strip the cameras do not see into for 20 s, across the southern lanes west of the virtual
/// obstacle while the boats pass there: 0.4 m along the route, so a boat coasts some 3.5 s. (A
/// 1 m square, 8 s of coasting, drifts boats up to 0.6 m off their paths, into their neighbours.)
pub const DEFAULT_OCCLUSION: Occlusion = Occlusion {
    region: Rect {
        min_x: -2.0,
        min_y: -1.3,
        max_x: -1.6,
        max_y: -0.3,
    },
    start_s: 20.0,
    end_s: 40.0,
};
/// Least distance between starts, so a boat turning in place clears its neighbours.
const START_SEPARATION_M: f64 = 0.9;
const RING_CENTRE: (f64, f64) = (4.4, 0.0);
const RING_MIN_RADIUS_M: f64 = 1.2;
/// Spacing of the grid layout (x, y) for large fleets.
const GRID_SPACING_M: (f64, f64) = (0.7, 0.6);

/// Where the boats start and where the goals are.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub starts: Vec<Pose2>,
    pub goals: Vec<Point>,
    /// Least centre distance the planner keeps between boats.
    pub safety_distance_m: f64,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayoutError {
    #[error("free10 needs at least one boat")]
    NoBoats,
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

/// The free10 run: its layout and how the launcher judges it.
pub struct Free10 {
    layout: Layout,
    boats: usize,
    seed: u64,
}

impl Free10 {
    pub fn new(boats: usize, seed: u64) -> Result<Self, LayoutError> {
        Ok(Self {
            layout: Layout::new(boats, seed)?,
            boats,
            seed,
        })
    }

    /// Boats whose plan has ended and who are within tolerance of its final pose.
    fn arrived(&self, observed: &Observed) -> usize {
        observed
            .truth
            .iter()
            .filter(|truth| {
                observed.plans.get(&truth.boat).is_some_and(|plan| {
                    let goal = plan.final_pose();
                    observed.time_s >= plan.end_time_s()
                        && (truth.pose.x - goal.x).hypot(truth.pose.y - goal.y) <= GOAL_TOLERANCE_M
                })
            })
            .count()
    }
}

impl Scenario for Free10 {
    fn start_poses(&self) -> &[Pose2] {
        &self.layout.starts
    }

    fn occlusions(&self) -> Vec<Occlusion> {
        vec![DEFAULT_OCCLUSION]
    }

    fn central_actors(&self) -> Vec<ActorLine> {
        vec![ActorLine {
            name: "free10-planner".into(),
            kind: "free10-planner".into(),
            args: vec![
                "--boats".into(),
                self.boats.to_string(),
                "--seed".into(),
                self.seed.to_string(),
            ],
        }]
    }

    fn done(&self, observed: &Observed) -> bool {
        self.arrived(observed) == self.boats
    }

    fn reached(&self, observed: &Observed) -> usize {
        self.arrived(observed)
    }

    fn summary(&self, observed: &Observed) -> Map<String, Value> {
        let mut map = Map::new();
        let makespan = observed
            .plans
            .values()
            .map(|p| p.end_time_s())
            .fold(0.0, f64::max);
        map.insert("plan_end_s".into(), Value::from(makespan));
        map.insert("goal_tolerance_m".into(), Value::from(GOAL_TOLERANCE_M));
        map
    }

    fn marks(&self) -> Marks {
        Marks {
            goals: self.layout.goals.iter().map(|g| (g.x, g.y)).collect(),
            virtual_obstacles: vec![VIRTUAL_OBSTACLE],
            anchored: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use flotilla_model::paper_rig;
    use flotilla_planning::{plan_trajectories, ConvexPolygon, TrajectoryParams};

    use super::*;

    fn obstacle() -> ConvexPolygon {
        let r = VIRTUAL_OBSTACLE;
        ConvexPolygon::rectangle(Point::new(r.min_x, r.min_y), Point::new(r.max_x, r.max_y))
            .unwrap()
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
    fn the_default_shadow_lies_on_the_route_of_several_boats_while_it_lasts() {
        use super::super::free10_planner::plan_fleet;
        let shadow = DEFAULT_OCCLUSION;
        for seed in 0..10 {
            let layout = Layout::new(10, seed).unwrap();
            let starts: Vec<Point> = layout.starts.iter().map(|p| Point::new(p.x, p.y)).collect();
            // As the planner does by default: from the batch at 1 s, departures 4 s later.
            let plans = plan_fleet(&starts, &layout, 0.12, 5.0).unwrap();
            let crossing = plans
                .iter()
                .filter(|plan| {
                    let trajectory =
                        flotilla_control::Trajectory::new(plan.trajectory.clone()).unwrap();
                    let (from, to) = (shadow.start_s as i32, shadow.end_s as i32);
                    (from..to).any(|t| {
                        let p = trajectory.sample(f64::from(t)).pose;
                        shadow.region.contains(p.x, p.y)
                    })
                })
                .count();
            assert!(
                crossing >= 2,
                "seed {seed}: {crossing} boats cross the shadow"
            );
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
