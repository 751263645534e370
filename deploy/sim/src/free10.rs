//! Scenario free10 (paper VIII-1, Fig. 15): boats from arbitrary starts on the left of the
//! 12.8 m x 3.7 m workspace to a ring on the right, around a virtual obstacle at (0, 0), crossing
//! all four camera regions. The free10 planner actor plans with the trajectory planner; the run
//! ends when every boat is within [`GOAL_TOLERANCE_M`] of its goal after its plan has ended, or
//! at the run's simulated time limit.
//!
//! As the paper's quadrotor did, a shadow ([`DEFAULT_OCCLUSION`]) hides part of the route from
//! every camera for a while; the localizer coasts the boats through it.
//!
//! Fleets of more than [`flotilla_free10_planner::MAX_RING`] boats (for load tests) start on a grid on the left and go to a
//! grid on the right: a ring that size would not fit in the pool.

use flotilla_free10_planner::{Layout, LayoutError, VIRTUAL_OBSTACLE};
use flotilla_model::{Pose2, Rect};
use flotilla_physics::camera::Occlusion;

use serde_json::{Map, Value};

use super::monitor::Observed;
use super::scenario::{ActorLine, Marks, Scenario};

/// How near its goal a boat counts as arrived.
pub const GOAL_TOLERANCE_M: f64 = 0.15;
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
    use flotilla_free10_planner::plan_fleet;
    use flotilla_planning::Point;

    use super::*;

    #[test]
    fn the_default_shadow_lies_on_the_route_of_several_boats_while_it_lasts() {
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
}
