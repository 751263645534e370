//! The docking routine (paper V-C): from the target point (1) approach the standoff point,
//! (2) stabilise and extend hooks and winches on both boats, (3) approach the dock-site centroid
//! and close, (4) judge the final relative offset against a distance and an angle tolerance. On
//! failure the boat retries from a standoff point moved along an outward spiral. A boat joining
//! two neighbours closes on the first, then on the second at zero distance. A closing site, with
//! pieces on both long sides, is entered along its row from an open end: the standoff point
//! lies on the row's axis and retries move it outwards along that axis.
//!
//! The paper tuned these parameters in the water and does not publish their values; the defaults
//! here suit the simulated 1:12 pool boats (`flotilla_physics::DockingParams::default`, the simulator's).

use flotilla_model::{wrap_angle, Pose2};
use flotilla_planning::Point;
use serde::{Deserialize, Serialize};

use crate::state::Approach;

/// Where a docking boat is in the routine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Stage {
    /// (1) Driving from the target point to the standoff point.
    Standoff,
    /// (2) Station keeping at the standoff point, connectors extended.
    Stabilise,
    /// (3) Driving to the dock-site centroid.
    Approach,
    /// (3) Holding at the centroid, connectors still open, so the hook catches the loop before
    /// the winch draws it in.
    Capture,
    /// (3) Closing on the first neighbour, then (4) judging it.
    Close,
    /// Closing on the second neighbour at zero distance, then judging it.
    ZeroDistance,
}

/// Tolerances, times and spiral parameters of the routine.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DockingConfig {
    /// Standoff point: this far from the site centre, on the side away from the neighbours.
    pub standoff_distance_m: f64,
    /// Standoff point of a boat sliding into a site along its row: this far from the site
    /// centre on the row's axis, so the boat waits clear of the site (more than a module
    /// length).
    pub row_standoff_distance_m: f64,
    /// A boat sliding in along a row over pieces whose hooks are always out (ramps, passive
    /// modules) aims this far south of the row's axis, so it leans on them at zero distance,
    /// where their hooks fold back, rather than being pushed off into a strike.
    pub row_press_m: f64,
    /// A free boat has reached its target point within this distance.
    pub arrival_tolerance_m: f64,
    /// The boat has reached the standoff point within this distance.
    pub standoff_tolerance_m: f64,
    /// The boat has reached the dock-site centroid within this distance.
    pub centroid_tolerance_m: f64,
    /// An approach that times out this close to the centroid still goes on to capture (a
    /// neighbour's hull can hold the boat short, and the hooks reach some 9 cm); farther off it
    /// is retried, as its connectors would meet the wrong ones. The default is a quarter of a
    /// module's length, half the spacing of its connectors.
    pub capture_reach_m: f64,
    /// Speed from target to standoff point and from there to the centroid.
    pub approach_speed_m_s: f64,
    /// Station keeping at the standoff point before the approach (stage 2).
    pub stabilise_s: f64,
    /// Hold at the centroid before closing.
    pub capture_s: f64,
    /// Wait after closing before judging (stage 4).
    pub close_wait_s: f64,
    /// Largest error of the relative offset to a neighbour that counts as docked.
    pub distance_tolerance_m: f64,
    /// Largest relative heading to a neighbour that counts as docked.
    pub angle_tolerance_rad: f64,
    /// A stage that has not finished after this long is abandoned and the attempt retried.
    pub stage_timeout_s: f64,
    /// Outward spiral of standoff points: radius growth and turn per retry.
    pub spiral_step_m: f64,
    /// Turn of the spiral per retry (rad).
    pub spiral_turn_rad: f64,
    /// The search is bounded: a retry that would step farther than this from the nominal
    /// standoff point begins the spiral again there. Farther out the point can lie inside the
    /// structure or in another boat's water, and every attempt from it would time out.
    pub spiral_max_radius_m: f64,
    /// Winch tension while closed, a fraction of the maximum.
    pub winch_tension: f64,
}

impl Default for DockingConfig {
    fn default() -> Self {
        DockingConfig {
            standoff_distance_m: 0.3,
            row_standoff_distance_m: 0.6,
            row_press_m: 0.03,
            arrival_tolerance_m: 0.08,
            standoff_tolerance_m: 0.04,
            centroid_tolerance_m: 0.02,
            capture_reach_m: 0.12,
            approach_speed_m_s: 0.05,
            stabilise_s: 3.0,
            capture_s: 1.5,
            close_wait_s: 3.0,
            distance_tolerance_m: 0.02,
            angle_tolerance_rad: 5f64.to_radians(),
            stage_timeout_s: 60.0,
            spiral_step_m: 0.015,
            spiral_turn_rad: std::f64::consts::FRAC_PI_2,
            spiral_max_radius_m: 0.09,
            winch_tension: 1.0,
        }
    }
}

/// Where attempt `attempt` lies on the bounded search: 0 is the nominal point, then one step
/// out per retry until the next would pass `spiral_max_radius_m`, then 0 again.
fn search_step(attempt: u32, config: &DockingConfig) -> u32 {
    let steps = if config.spiral_step_m > 0.0 {
        // Saturating float-to-int: a NaN or negative bound leaves only the nominal point.
        (config.spiral_max_radius_m / config.spiral_step_m + 1e-9).floor() as u32
    } else {
        0
    };
    attempt % steps.saturating_add(1)
}

/// Offset of the standoff point for attempt `attempt` (0 = the nominal point): an Archimedean
/// spiral, one turn step and one radius step per retry, begun again past its bound.
pub fn spiral_offset(attempt: u32, config: &DockingConfig) -> Point {
    let k = search_step(attempt, config) as f64;
    let radius = config.spiral_step_m * k;
    let angle = config.spiral_turn_rad * k;
    Point::new(radius * angle.cos(), radius * angle.sin())
}

/// The standoff point of attempt `attempt` for a site at `centroid` approached from
/// `approach`. Along a row the spiral would push the boat into the pieces on either side, so
/// retries step outwards along the row's axis instead, within the same bound.
pub fn standoff_point(
    centroid: Point,
    approach: Approach,
    attempt: u32,
    config: &DockingConfig,
) -> Point {
    let out = approach.outward();
    if approach.along_row() {
        let distance = config.row_standoff_distance_m
            + config.spiral_step_m * search_step(attempt, config) as f64;
        return Point::new(centroid.x + out.x * distance, centroid.y);
    }
    let spiral = spiral_offset(attempt, config);
    Point::new(
        centroid.x + spiral.x,
        centroid.y + out.y * config.standoff_distance_m + spiral.y,
    )
}

/// Stage 4: whether `boat` sits at `expected` (the neighbour's site minus this site) from its
/// `neighbour`, within the distance and angle tolerances, in the neighbour's frame.
pub fn judge(boat: Pose2, neighbour: Pose2, expected: Point, config: &DockingConfig) -> bool {
    let world = flotilla_model::Vector2::new(neighbour.x - boat.x, neighbour.y - boat.y);
    let offset = neighbour.unrotate(world);
    let error = (offset.x - expected.x).hypot(offset.y - expected.y);
    let heading = wrap_angle(boat.heading - neighbour.heading).abs();
    error <= config.distance_tolerance_m && heading <= config.angle_tolerance_rad
}

/// What a docking boat sees at one instant.
#[derive(Clone, Debug)]
pub struct DockView {
    /// The boat's pose.
    pub pose: Pose2,
    /// The dock-site centroid it closes on.
    pub centroid: Point,
    /// Its standoff point for this attempt.
    pub standoff: Point,
    /// Each neighbour's pose and its expected offset (first, then the zero-distance one).
    pub neighbours: Vec<(Pose2, Point)>,
}

/// What the routine does next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Next {
    /// Carry on in the current stage.
    Stay,
    /// Go on to this stage.
    Enter(Stage),
    /// Judged a failure or timed out: release and retry from the next standoff point.
    Retry,
    /// Judged docked to every neighbour: the site is filled.
    Docked,
}

/// One decision of the routine: the next step and, if a dock was judged, its result.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Decision {
    /// The step to take.
    pub next: Next,
    /// Whether the dock was judged a success, when it was judged at all.
    pub judged: Option<bool>,
}

impl Decision {
    fn plain(next: Next) -> Decision {
        Decision { next, judged: None }
    }

    fn judged(success: bool, then: Next) -> Decision {
        let next = if success { then } else { Next::Retry };
        Decision {
            next,
            judged: Some(success),
        }
    }
}

/// The routine's decision for a boat `elapsed_s` into `stage`.
pub fn decide(stage: Stage, elapsed_s: f64, view: &DockView, config: &DockingConfig) -> Decision {
    let at = |p: Point, tolerance: f64| (view.pose.x - p.x).hypot(view.pose.y - p.y) <= tolerance;
    let timed_out = elapsed_s > config.stage_timeout_s;
    let judge_neighbour = |k: usize| {
        view.neighbours
            .get(k)
            .is_some_and(|&(pose, expected)| judge(view.pose, pose, expected, config))
    };
    match stage {
        Stage::Standoff if at(view.standoff, config.standoff_tolerance_m) => {
            Decision::plain(Next::Enter(Stage::Stabilise))
        }
        Stage::Stabilise if elapsed_s >= config.stabilise_s => {
            Decision::plain(Next::Enter(Stage::Approach))
        }
        Stage::Approach
            if at(view.centroid, config.centroid_tolerance_m)
                || (timed_out && at(view.centroid, config.capture_reach_m)) =>
        {
            Decision::plain(Next::Enter(Stage::Capture))
        }
        Stage::Capture if elapsed_s >= config.capture_s => {
            Decision::plain(Next::Enter(Stage::Close))
        }
        Stage::Close if elapsed_s >= config.close_wait_s => {
            let then = if view.neighbours.len() > 1 {
                Next::Enter(Stage::ZeroDistance)
            } else {
                Next::Docked
            };
            Decision::judged(judge_neighbour(0), then)
        }
        Stage::ZeroDistance if elapsed_s >= config.close_wait_s => {
            Decision::judged(judge_neighbour(1), Next::Docked)
        }
        _ if timed_out => Decision::plain(Next::Retry),
        _ => Decision::plain(Next::Stay),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flotilla_model::distance;

    fn view(pose: Pose2, neighbour: Pose2) -> DockView {
        DockView {
            pose,
            centroid: Point::new(0.0, 0.0),
            standoff: Point::new(0.0, -0.3),
            neighbours: vec![(neighbour, Point::new(0.2405, 0.173))],
        }
    }

    #[test]
    fn a_boat_at_the_expected_offset_from_its_neighbour_is_judged_docked() {
        let config = DockingConfig::default();
        let neighbour = Pose2::new(0.2405, 0.173, 0.0);
        let d = decide(
            Stage::Close,
            3.0,
            &view(Pose2::new(0.01, 0.0, 0.02), neighbour),
            &config,
        );
        assert_eq!(
            d,
            Decision {
                next: Next::Docked,
                judged: Some(true)
            }
        );
    }

    #[test]
    fn a_failed_judgement_retries_from_standoff_points_on_an_outward_spiral() {
        let config = DockingConfig::default();
        let neighbour = Pose2::new(0.2405, 0.173, 0.0);
        // Pushed 6 cm away by a struck hook: outside the distance tolerance.
        let d = decide(
            Stage::Close,
            3.0,
            &view(Pose2::new(0.0, -0.06, 0.0), neighbour),
            &config,
        );
        assert_eq!(
            d,
            Decision {
                next: Next::Retry,
                judged: Some(false)
            }
        );
        // Turned too far: outside the angle tolerance.
        let d = decide(
            Stage::Close,
            3.0,
            &view(Pose2::new(0.0, 0.0, 0.2), neighbour),
            &config,
        );
        assert_eq!(d.judged, Some(false));

        let centroid = Point::new(1.0, 2.0);
        let nominal = standoff_point(centroid, Approach::FromSouth, 0, &config);
        assert_eq!(nominal, Point::new(1.0, 2.0 - config.standoff_distance_m));
        let mut last_radius = 0.0;
        let mut seen = vec![nominal];
        for attempt in 1..=6 {
            let point = standoff_point(centroid, Approach::FromSouth, attempt, &config);
            let radius = distance(point, nominal);
            assert!(
                radius > last_radius,
                "attempt {attempt} is not farther out: {radius}"
            );
            assert!(
                seen.iter().all(|p| distance(*p, point) > 1e-6),
                "attempt {attempt} repeats a point"
            );
            last_radius = radius;
            seen.push(point);
        }
    }

    #[test]
    fn the_spiral_search_begins_again_at_the_nominal_point_past_its_bound() {
        let config = DockingConfig::default();
        let centroid = Point::new(1.0, 2.0);
        for approach in [Approach::FromSouth, Approach::FromWest] {
            let nominal = standoff_point(centroid, approach, 0, &config);
            let farthest = (1..40)
                .map(|attempt| standoff_point(centroid, approach, attempt, &config))
                .map(|point| distance(point, nominal))
                .fold(0.0, f64::max);
            assert!(
                farthest <= config.spiral_max_radius_m + 1e-9,
                "{approach:?}: a retry {farthest} m out"
            );
            // Six steps of 1.5 cm reach the 9 cm bound; the seventh retry starts over.
            assert_eq!(standoff_point(centroid, approach, 7, &config), nominal);
            assert_eq!(
                standoff_point(centroid, approach, 8, &config),
                standoff_point(centroid, approach, 1, &config)
            );
        }
    }

    #[test]
    fn a_boat_with_two_neighbours_closes_on_the_second_at_zero_distance_before_docking() {
        let config = DockingConfig::default();
        let first = Pose2::new(0.2405, 0.173, 0.0);
        let second = Pose2::new(-0.2405, 0.173, 0.0);
        let mut v = view(Pose2::new(0.0, 0.0, 0.0), first);
        v.neighbours.push((second, Point::new(-0.2405, 0.173)));
        let d = decide(Stage::Close, 3.0, &v, &config);
        assert_eq!(
            d,
            Decision {
                next: Next::Enter(Stage::ZeroDistance),
                judged: Some(true)
            }
        );
        assert_eq!(
            decide(Stage::ZeroDistance, 1.0, &v, &config).next,
            Next::Stay
        );
        let d = decide(Stage::ZeroDistance, 3.0, &v, &config);
        assert_eq!(
            d,
            Decision {
                next: Next::Docked,
                judged: Some(true)
            }
        );
    }

    #[test]
    fn a_stage_that_does_not_finish_times_out_into_a_retry() {
        let config = DockingConfig::default();
        let v = view(Pose2::new(3.0, 3.0, 0.0), Pose2::new(0.24, 0.17, 0.0));
        assert_eq!(decide(Stage::Standoff, 10.0, &v, &config).next, Next::Stay);
        assert_eq!(decide(Stage::Standoff, 61.0, &v, &config).next, Next::Retry);
    }

    #[test]
    fn an_approach_held_short_captures_but_one_stuck_far_off_retries() {
        let config = DockingConfig::default();
        let neighbour = Pose2::new(0.24, 0.17, 0.0);
        // Held 10 cm short of the neighbours, within the hooks' reach.
        let short = view(Pose2::new(0.0, -0.10, 0.0), neighbour);
        assert_eq!(
            decide(Stage::Approach, 10.0, &short, &config).next,
            Next::Stay
        );
        assert_eq!(
            decide(Stage::Approach, 61.0, &short, &config).next,
            Next::Enter(Stage::Capture)
        );
        // A connector spacing short: capturing there would hook the wrong loop.
        let far = view(Pose2::new(0.23, 0.0, 0.0), neighbour);
        assert_eq!(
            decide(Stage::Approach, 61.0, &far, &config).next,
            Next::Retry
        );
    }
}
