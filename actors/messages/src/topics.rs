//! Every fleet topic's declaration, once: the topic functions of this crate are built from these,
//! and the manifest loader and the gateway check a bridged topic's limits against them.

use flotilla_transports::{LinkClass, TopicDeclaration, TopicLimits};

/// Room for a 40-boat message before the publisher reallocates.
const FLEET_MESSAGE_LEN: usize = 16 * 1024;
/// Room for one boat's message.
const BOAT_MESSAGE_LEN: usize = 1024;
/// Room for one boat's tension set point.
const SET_POINT_LEN: usize = 256;
/// The least real-time rate of the pose and actuation streams: half the localizer's 25 Hz and
/// the boat's 20 Hz control loop, so that a stream warned of has lost half its messages.
const STREAM_MIN_HZ: u32 = 10;

/// The pool's ground truth (pool → cameras).
pub const TRUTH: TopicDeclaration =
    TopicDeclaration::new("flotilla/pool/truth", TopicLimits::STATE, FLEET_MESSAGE_LEN);
/// One camera's detections, by camera id.
pub const CAMERA_FRAME: TopicDeclaration = TopicDeclaration::new(
    "flotilla/camera/{}/frame",
    TopicLimits::STATE,
    FLEET_MESSAGE_LEN,
);
/// Every boat's estimated pose (localizer → distributor, coordinator).
pub const POSES: TopicDeclaration = TopicDeclaration::new(
    "flotilla/fleet/poses",
    TopicLimits::STATE,
    FLEET_MESSAGE_LEN,
)
.at_least_hz(STREAM_MIN_HZ);
/// Every plan the coordinator issues: a state buffer would drop all but the last 16 of a round.
pub const PLANS: TopicDeclaration = TopicDeclaration::new(
    "flotilla/fleet/plans",
    TopicLimits::COMMANDS,
    FLEET_MESSAGE_LEN,
);
/// One boat's own pose, by boat id (distributor → boat, across the link).
pub const BOAT_POSE: TopicDeclaration = TopicDeclaration::new(
    "flotilla/boat/{}/pose",
    TopicLimits::STATE,
    BOAT_MESSAGE_LEN,
)
.at_least_hz(STREAM_MIN_HZ);
/// One boat's plan, by boat id (distributor → boat, across the link).
pub const BOAT_PLAN: TopicDeclaration = TopicDeclaration::new(
    "flotilla/boat/{}/plan",
    TopicLimits::STATE,
    BOAT_MESSAGE_LEN,
)
.crossing_as(LinkClass::Commands);
/// One boat's actuation, by boat id (boat → pool, across the link).
pub const BOAT_ACTUATION: TopicDeclaration = TopicDeclaration::new(
    "flotilla/boat/{}/actuation",
    TopicLimits::STATE,
    BOAT_MESSAGE_LEN,
)
.at_least_hz(STREAM_MIN_HZ);
/// One boat's winch tension set point, by boat id (stiffness → boat, across the link).
pub const BOAT_TENSION: TopicDeclaration = TopicDeclaration::new(
    "flotilla/boat/{}/tension",
    TopicLimits::STATE,
    SET_POINT_LEN,
)
.crossing_as(LinkClass::Commands);
/// Requests to recycle a boat into a passive module (coordinator → pool).
pub const RECYCLE: TopicDeclaration = TopicDeclaration::new(
    "flotilla/pool/recycle",
    TopicLimits::FAN_IN,
    BOAT_MESSAGE_LEN,
);
/// A hand taking a module out of the structure (launcher → pool).
pub const PULL_OUT: TopicDeclaration = TopicDeclaration::new(
    "flotilla/pool/pull-out",
    TopicLimits::FAN_IN,
    BOAT_MESSAGE_LEN,
);
/// The coordinator's word that it acted on a round's poses (coordinator → lock-step pool).
pub const PLANNED: TopicDeclaration = TopicDeclaration::new(
    "flotilla/fleet/planned",
    TopicLimits::STATE,
    BOAT_MESSAGE_LEN,
);
/// The assembly's progress (coordinator → launcher, dashboard).
pub const PROGRESS: TopicDeclaration = TopicDeclaration::new(
    "flotilla/fleet/progress",
    TopicLimits::STATE,
    BOAT_MESSAGE_LEN,
);
/// Why each open site waits (coordinator → launcher).
pub const DIAGNOSIS: TopicDeclaration = TopicDeclaration::new(
    "flotilla/fleet/diagnosis",
    TopicLimits::STATE,
    FLEET_MESSAGE_LEN,
);
/// Stiffness maps (control plane → stiffness actor).
pub const STIFFNESS: TopicDeclaration = TopicDeclaration::new(
    "flotilla/fleet/stiffness",
    TopicLimits::STATE,
    FLEET_MESSAGE_LEN,
);
/// The whole fleet's tension order (stiffness actor → pool): every order counts.
pub const TENSION_ORDER: TopicDeclaration = TopicDeclaration::new(
    "flotilla/fleet/tension",
    TopicLimits::COMMANDS,
    FLEET_MESSAGE_LEN,
);
/// Docked rafts' heave, roll and pitch (pool → stiffness experiment, recorder).
pub const OUT_OF_PLANE: TopicDeclaration = TopicDeclaration::new(
    "flotilla/pool/out_of_plane",
    TopicLimits::STATE,
    FLEET_MESSAGE_LEN,
);
/// Requests for an assembly plan (coordinator → assembly planner): every request counts.
pub const PLAN_REQUESTS: TopicDeclaration = TopicDeclaration::new(
    "flotilla/planner/assembly/requests",
    TopicLimits::COMMANDS,
    FLEET_MESSAGE_LEN,
);
/// The assembly planner's answers (assembly planner → coordinator): every answer counts.
pub const PLAN_ANSWERS: TopicDeclaration = TopicDeclaration::new(
    "flotilla/planner/assembly/answers",
    TopicLimits::COMMANDS,
    FLEET_MESSAGE_LEN,
);
/// Requests for trajectories (coordinator → trajectory planner): every request counts.
pub const TRAJECTORY_REQUESTS: TopicDeclaration = TopicDeclaration::new(
    "flotilla/planner/trajectory/requests",
    TopicLimits::COMMANDS,
    FLEET_MESSAGE_LEN,
);
/// The trajectory planner's answers (trajectory planner → coordinator): every answer counts.
pub const TRAJECTORY_ANSWERS: TopicDeclaration = TopicDeclaration::new(
    "flotilla/planner/trajectory/answers",
    TopicLimits::COMMANDS,
    FLEET_MESSAGE_LEN,
);

/// Every fleet topic, for the manifest loader and the gateway.
pub const DECLARATIONS: &[TopicDeclaration] = &[
    TRUTH,
    CAMERA_FRAME,
    POSES,
    PLANS,
    BOAT_POSE,
    BOAT_PLAN,
    BOAT_ACTUATION,
    BOAT_TENSION,
    RECYCLE,
    PULL_OUT,
    PLANNED,
    PROGRESS,
    DIAGNOSIS,
    STIFFNESS,
    TENSION_ORDER,
    OUT_OF_PLANE,
    PLAN_REQUESTS,
    PLAN_ANSWERS,
    TRAJECTORY_REQUESTS,
    TRAJECTORY_ANSWERS,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_a_boat_is_told_crosses_its_link_as_commands_and_what_it_senses_as_state() {
        assert_eq!(BOAT_PLAN.link, LinkClass::Commands);
        assert_eq!(BOAT_TENSION.link, LinkClass::Commands);
        assert_eq!(BOAT_POSE.link, LinkClass::State);
        assert_eq!(BOAT_ACTUATION.link, LinkClass::State);
        assert_eq!(CAMERA_FRAME.link, LinkClass::State);
    }

    #[test]
    fn no_topic_name_is_an_instance_of_two_declarations() {
        for (k, a) in DECLARATIONS.iter().enumerate() {
            let name = a.name_for(7);
            let owners = DECLARATIONS.iter().filter(|d| d.matches(&name)).count();
            assert_eq!(
                owners, 1,
                "{name} (declaration {k}) matches {owners} declarations"
            );
        }
    }
}
