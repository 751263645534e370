//! Whatever a request holds (points anywhere or not finite, polygons of any shape, any limits),
//! the planner answers it, with its id, and never panics: a bad coordinator or a forged message
//! must not take the planner down.

use flotilla_messages::planner::{Obstacle, PlanePoint, TrajectoryLimits, TrajectoryRequest};
use flotilla_trajectory_planner::answer;
use proptest::prelude::*;

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -6.0..6.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-1e300),
        1 => Just(0.0),
    ]
}

fn point() -> impl Strategy<Value = PlanePoint> {
    (coordinate(), coordinate()).prop_map(|(x, y)| PlanePoint { x, y })
}

fn limit() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => 0.1..1.0f64,
        1 => Just(0.0),
        1 => Just(-1.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
    ]
}

fn request() -> impl Strategy<Value = TrajectoryRequest> {
    (
        any::<u64>(),
        prop::collection::vec(point(), 0..6),
        prop::collection::vec(point(), 0..6),
        prop::collection::vec(
            prop::collection::vec(point(), 0..6).prop_map(|vertices| Obstacle { vertices }),
            0..4,
        ),
        (limit(), limit(), limit(), limit()),
    )
        .prop_map(
            |(id, starts, goals, obstacles, (r, s, v, d))| TrajectoryRequest {
                id,
                starts,
                goals,
                obstacles,
                limits: TrajectoryLimits {
                    boat_radius_m: r,
                    safety_distance_m: s,
                    speed_m_s: v,
                    delay_step_s: d,
                },
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn any_request_is_answered_with_its_id_and_paths_for_its_starts_or_none(request in request()) {
        let answer = answer(&request);
        prop_assert_eq!(answer.id, request.id);
        prop_assert!(answer.paths.is_empty() || answer.paths.len() == request.starts.len());
        prop_assert!(answer.goals_used as usize <= request.goals.len());
        for path in &answer.paths {
            prop_assert!(path.goal.is_none_or(|g| g < answer.goals_used));
            prop_assert!(path.waypoints.iter().all(|w| w.t_s.is_finite()
                && w.point.x.is_finite() && w.point.y.is_finite()));
        }
    }
}

/// Every file of the fuzz corpus `trajectory_request`, decoded and answered as the fuzz target
/// does (the corpus is read at run time from the checkout).
#[test]
fn the_fuzz_corpus_replays_without_panic() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus/trajectory_request");
    let mut decoded = 0;
    for entry in std::fs::read_dir(&dir).expect("the corpus folder") {
        let bytes = std::fs::read(entry.expect("an entry").path()).expect("a corpus file");
        if let Ok(request) = postcard::from_bytes::<TrajectoryRequest>(&bytes) {
            assert_eq!(answer(&request).id, request.id);
            decoded += 1;
        }
    }
    assert!(decoded > 0, "the corpus holds well-formed requests too");
}
