//! The operator's swap (paper VIII-3) as the pool performs it: only while the boat still floats
//! where the request saw it, so a request repeated until its effect is seen swaps once.

use flotilla_messages::fleet::{Recycle, RECYCLE_REACH_M};
use flotilla_model::Pose2;

/// Whether a boat whose hull is at `hull` is the one `request` means to swap.
pub fn in_reach(hull: &Pose2, request: &Recycle) -> bool {
    (hull.x - request.at.x).hypot(hull.y - request.at.y) <= RECYCLE_REACH_M
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_boat_is_swapped_only_within_reach_of_where_the_request_saw_it() {
        let request = Recycle {
            boat: 2,
            issued_s: 0.0,
            at: Pose2::new(1.0, -1.0, 0.3),
            to: Pose2::new(-5.0, 1.0, 0.0),
        };
        assert!(in_reach(&Pose2::new(1.05, -1.05, 2.0), &request));
        assert!(!in_reach(
            &Pose2::new(1.0 + RECYCLE_REACH_M + 0.01, -1.0, 0.3),
            &request
        ));
        // Once swapped the boat is at `to`: the same request again does nothing.
        assert!(!in_reach(&request.to, &request));
    }
}
