//! One request's answer: the wire request checked and turned into the planning crate's
//! problem, planned for as many goals as can be scheduled, and turned back into a wire answer.

use flotilla_messages::planner::{
    Obstacle, PlanePoint, PlannedPath, TimedPlanePoint, TrajectoryAnswer, TrajectoryLimits,
    TrajectoryRequest,
};
use flotilla_planning::{plan_most_goals, ConvexPolygon, Point, PolygonError, TrajectoryParams};

/// At most this many starts or goals: the assignment's cost grows with their product.
pub const MAX_POINTS: usize = 2_000;
/// At most this many obstacles in one request.
pub const MAX_OBSTACLES: usize = 10_000;
/// At most this many vertices in one obstacle.
pub const MAX_VERTICES: usize = 64;
/// Every coordinate lies this close to the origin (m): a harbour, not the planet.
pub const MAX_COORDINATE_M: f64 = 1_000.0;
/// A boat radius or safety distance (m).
const LENGTH_M: std::ops::RangeInclusive<f64> = 0.0..=10.0;
/// A speed limit (m/s). A speed near zero (a fuzzer found 8e-320) makes every path last for
/// ever and the schedule's search for departure delays never end.
const SPEED_M_S: std::ops::RangeInclusive<f64> = 0.01..=10.0;
/// A granularity of departure delays (s): a step near zero makes that search endless too.
const DELAY_STEP_S: std::ops::RangeInclusive<f64> = 0.05..=60.0;

/// Why a request was refused before planning.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    /// More starts, goals, obstacles or vertices than the planner takes.
    #[error("{what}: {count} (at most {max})")]
    TooMany {
        /// What there were too many of.
        what: &'static str,
        /// How many there were.
        count: usize,
        /// How many the planner takes.
        max: usize,
    },
    /// A start, goal or vertex that is not a finite point within [`MAX_COORDINATE_M`] of the
    /// origin.
    #[error("{what} {index} is not a finite point within 1000 m of the origin")]
    NotFinite {
        /// Starts or goals.
        what: &'static str,
        /// Which one.
        index: usize,
    },
    /// An obstacle that is not a convex polygon.
    #[error("obstacle {index}: {source}")]
    Obstacle {
        /// Which obstacle.
        index: usize,
        /// What is wrong with it.
        #[source]
        source: PolygonError,
    },
    /// A limit that is negative, not finite, or (speed, delay step) zero.
    #[error(
        "limit {0} must be finite and positive (the boat radius and safety distance may be zero)"
    )]
    Limit(&'static str),
}

/// The answer to `request`: trajectories for its starts to as many of its goals (the first
/// ones) as can be scheduled, or none, with the reason, when not one can (or the request is
/// malformed).
pub fn answer(request: &TrajectoryRequest) -> TrajectoryAnswer {
    let refused = |problem: String| TrajectoryAnswer {
        id: request.id,
        goals_used: 0,
        paths: Vec::new(),
        problem: Some(problem),
    };
    let problem = match problem(request) {
        Ok(problem) => problem,
        Err(error) => return refused(format!("request refused: {error}")),
    };
    match plan_most_goals(
        &problem.starts,
        &problem.goals,
        &problem.obstacles,
        problem.params,
    ) {
        Ok((used, plan)) => TrajectoryAnswer {
            id: request.id,
            goals_used: used as u32,
            paths: plan
                .boats
                .iter()
                .map(|boat| PlannedPath {
                    goal: boat.goal.map(|g| g as u32),
                    waypoints: boat
                        .trajectory
                        .waypoints
                        .iter()
                        .map(|w| TimedPlanePoint {
                            t_s: w.t,
                            point: plane_point(w.point),
                        })
                        .collect(),
                })
                .collect(),
            problem: (used < request.goals.len())
                .then(|| format!("{} of {} goals planned", used, request.goals.len())),
        },
        Err(error) => refused(error.to_string()),
    }
}

/// A request in the planning crate's terms.
struct Problem {
    starts: Vec<Point>,
    goals: Vec<Point>,
    obstacles: Vec<ConvexPolygon>,
    params: TrajectoryParams,
}

fn problem(request: &TrajectoryRequest) -> Result<Problem, RequestError> {
    let within = |what, count, max| {
        if count > max {
            Err(RequestError::TooMany { what, count, max })
        } else {
            Ok(())
        }
    };
    within("starts", request.starts.len(), MAX_POINTS)?;
    within("goals", request.goals.len(), MAX_POINTS)?;
    within("obstacles", request.obstacles.len(), MAX_OBSTACLES)?;
    let points = |what, points: &[PlanePoint]| {
        points
            .iter()
            .enumerate()
            .map(|(index, p)| {
                if within_reach(p.x) && within_reach(p.y) {
                    Ok(Point::new(p.x, p.y))
                } else {
                    Err(RequestError::NotFinite { what, index })
                }
            })
            .collect::<Result<Vec<Point>, RequestError>>()
    };
    let obstacles = request
        .obstacles
        .iter()
        .enumerate()
        .map(|(index, o)| obstacle(index, o))
        .collect::<Result<_, _>>()?;
    Ok(Problem {
        starts: points("start", &request.starts)?,
        goals: points("goal", &request.goals)?,
        obstacles,
        params: params(request.limits)?,
    })
}

fn within_reach(coordinate: f64) -> bool {
    coordinate.is_finite() && coordinate.abs() <= MAX_COORDINATE_M
}

fn obstacle(index: usize, obstacle: &Obstacle) -> Result<ConvexPolygon, RequestError> {
    let count = obstacle.vertices.len();
    if count > MAX_VERTICES {
        return Err(RequestError::TooMany {
            what: "vertices in one obstacle",
            count,
            max: MAX_VERTICES,
        });
    }
    if let Some(vertex) = obstacle
        .vertices
        .iter()
        .position(|v| !within_reach(v.x) || !within_reach(v.y))
    {
        return Err(RequestError::NotFinite {
            what: "vertex",
            index: vertex,
        });
    }
    let vertices = obstacle
        .vertices
        .iter()
        .map(|v| Point::new(v.x, v.y))
        .collect();
    ConvexPolygon::new(vertices).map_err(|source| RequestError::Obstacle { index, source })
}

fn params(limits: TrajectoryLimits) -> Result<TrajectoryParams, RequestError> {
    let checked = |name, value: f64, range: &std::ops::RangeInclusive<f64>| {
        if range.contains(&value) {
            Ok(value)
        } else {
            Err(RequestError::Limit(name))
        }
    };
    Ok(TrajectoryParams {
        boat_radius: checked("boat_radius_m", limits.boat_radius_m, &LENGTH_M)?,
        safety_distance: checked("safety_distance_m", limits.safety_distance_m, &LENGTH_M)?,
        speed: checked("speed_m_s", limits.speed_m_s, &SPEED_M_S)?,
        delay_step: checked("delay_step_s", limits.delay_step_s, &DELAY_STEP_S)?,
    })
}

/// A planning point on the wire.
pub fn plane_point(point: Point) -> PlanePoint {
    PlanePoint {
        x: point.x,
        y: point.y,
    }
}

/// The planner's parameters on the wire.
pub fn limits(params: TrajectoryParams) -> TrajectoryLimits {
    TrajectoryLimits {
        boat_radius_m: params.boat_radius,
        safety_distance_m: params.safety_distance,
        speed_m_s: params.speed,
        delay_step_s: params.delay_step,
    }
}

/// A planning polygon on the wire.
pub fn wire_obstacle(polygon: &ConvexPolygon) -> Obstacle {
    Obstacle {
        vertices: polygon.vertices().iter().map(|&v| plane_point(v)).collect(),
    }
}

#[cfg(test)]
mod tests {
    use flotilla_planning::plan_trajectories;

    use super::*;

    fn request(starts: &[(f64, f64)], goals: &[(f64, f64)]) -> TrajectoryRequest {
        let wall = ConvexPolygon::spanning(Point::new(-0.5, -0.5), Point::new(0.5, 0.5))
            .expect("a square");
        TrajectoryRequest {
            id: 42,
            starts: starts.iter().map(|&(x, y)| PlanePoint { x, y }).collect(),
            goals: goals.iter().map(|&(x, y)| PlanePoint { x, y }).collect(),
            obstacles: vec![wire_obstacle(&wall)],
            limits: limits(TrajectoryParams::default()),
        }
    }

    #[test]
    fn an_answer_carries_its_request_id_and_the_planners_own_trajectories() {
        let request = request(&[(-2.0, 0.0), (-2.0, 1.0)], &[(2.0, 0.0), (2.0, 1.0)]);
        let answer = answer(&request);
        assert_eq!(answer.id, 42);
        assert_eq!(answer.goals_used, 2);
        assert_eq!(answer.problem, None);
        let wall = ConvexPolygon::spanning(Point::new(-0.5, -0.5), Point::new(0.5, 0.5))
            .expect("a square");
        let direct = plan_trajectories(
            &[Point::new(-2.0, 0.0), Point::new(-2.0, 1.0)],
            &[Point::new(2.0, 0.0), Point::new(2.0, 1.0)],
            &[wall],
            TrajectoryParams::default(),
        )
        .expect("a plan");
        for (path, boat) in answer.paths.iter().zip(&direct.boats) {
            assert_eq!(path.goal, boat.goal.map(|g| g as u32));
            let points: Vec<(f64, f64, f64)> = path
                .waypoints
                .iter()
                .map(|w| (w.t_s, w.point.x, w.point.y))
                .collect();
            let expected: Vec<(f64, f64, f64)> = boat
                .trajectory
                .waypoints
                .iter()
                .map(|w| (w.t, w.point.x, w.point.y))
                .collect();
            assert_eq!(points, expected);
        }
    }

    #[test]
    fn a_goal_inside_an_obstacle_is_dropped_from_the_end_and_said_so() {
        // The second goal lies inside the square: only the first can be planned.
        let request = request(&[(-2.0, 0.0), (-2.0, 1.0)], &[(2.0, 1.0), (0.0, 0.0)]);
        let answer = answer(&request);
        assert_eq!(answer.goals_used, 1);
        assert_eq!(answer.paths.iter().filter(|p| p.goal == Some(0)).count(), 1);
        assert!(answer.paths.iter().all(|p| p.goal != Some(1)));
        assert_eq!(answer.problem.as_deref(), Some("1 of 2 goals planned"));
    }

    #[test]
    fn malformed_requests_are_answered_with_the_reason_and_no_paths() {
        let mut not_finite = request(&[(f64::NAN, 0.0)], &[(2.0, 0.0)]);
        let mut flat = request(&[(-2.0, 0.0)], &[(2.0, 0.0)]);
        flat.obstacles.push(Obstacle {
            vertices: vec![PlanePoint { x: 0.0, y: 0.0 }, PlanePoint { x: 1.0, y: 0.0 }],
        });
        let mut stopped = request(&[(-2.0, 0.0)], &[(2.0, 0.0)]);
        stopped.limits.speed_m_s = 0.0;
        // What a fuzzer found: a speed and a delay step of denormals kept the planner busy.
        let mut crawling = request(&[(-2.0, 0.0)], &[(2.0, 0.0)]);
        crawling.limits.speed_m_s = 8.063e-320;
        let mut tiny_steps = request(&[(-2.0, 0.0)], &[(2.0, 0.0)]);
        tiny_steps.limits.delay_step_s = 2.49e-316;
        let far = request(&[(-2.0, 1e9)], &[(2.0, 0.0)]);
        let mut crowded = request(&[(-2.0, 0.0)], &[(2.0, 0.0)]);
        crowded.goals = vec![PlanePoint { x: 2.0, y: 0.0 }; MAX_POINTS + 1];
        not_finite.id = 7;
        for (request, reason) in [
            (not_finite, "start 0 is not a finite point"),
            (flat, "obstacle 1"),
            (stopped, "speed_m_s"),
            (crawling, "speed_m_s"),
            (tiny_steps, "delay_step_s"),
            (far, "start 0 is not a finite point within"),
            (crowded, "goals: 2001"),
        ] {
            let answer = answer(&request);
            assert_eq!(answer.id, request.id);
            assert!(answer.paths.is_empty(), "{answer:?}");
            let problem = answer.problem.unwrap_or_default();
            assert!(problem.contains(reason), "{problem:?} names {reason:?}");
        }
    }

    #[test]
    fn a_request_with_no_goals_plans_nothing() {
        let answer = answer(&request(&[(-2.0, 0.0)], &[]));
        assert_eq!((answer.goals_used, answer.paths.len()), (0, 0));
        assert!(answer.problem.is_some());
    }
}
