//! The trajectory planner on arbitrary request bytes: whatever decodes is answered, with its id.
#![no_main]

use flotilla_messages::planner::TrajectoryRequest;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    if let Ok(request) = postcard::from_bytes::<TrajectoryRequest>(bytes) {
        let answer = flotilla_trajectory_planner::answer(&request);
        assert_eq!(answer.id, request.id);
    }
});
