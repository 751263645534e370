//! The postcard bytes of every message type, pinned: a renamed, reordered or retyped field in a
//! message or in the model types it carries fails here, so a wire change is a reviewed change.
//! When a change is meant, the failure prints the new bytes to paste in.

use std::fmt::Debug;

use flotilla_messages::demo::TickReport;
use flotilla_messages::fleet::{
    AssemblyDiagnosis, AssemblyProgress, BoatActuation, BoatPlan, BoatPose, OpenSite, Planned,
    PoseBatch, PullOut, Recycle, SiteWait, TruthFrame,
};
use flotilla_messages::planner::{
    Obstacle, PlanePoint, PlannedPath, TimedPlanePoint, TrajectoryAnswer, TrajectoryLimits,
    TrajectoryRequest,
};
use flotilla_messages::stiffness::{
    ConnectionStiffness, JointMotion, ModuleMotion, OutOfPlaneFrame, StiffnessCommand,
    TensionApplied, TensionOrder, TensionSetPoint,
};
use flotilla_messages::truth::{BoatTruth, Body, PoolEvent};
use flotilla_model::{
    BoatCommand, Detection, Estimate, Frame, HookCommand, MechanismCommand, Pose2, Twist2,
    Waypoint, WinchCommand, WorldPose,
};
use serde::de::DeserializeOwned;
use serde::Serialize;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Checks one message's encoding against `expected` and that it decodes back to itself;
/// returns a line to print when it does not.
fn check<M>(name: &str, message: &M, expected: &str) -> Option<String>
where
    M: Serialize + DeserializeOwned + PartialEq + Debug,
{
    let bytes = postcard::to_stdvec(message).expect("every message encodes");
    let decoded: M = postcard::from_bytes(&bytes).expect("its bytes decode");
    assert_eq!(&decoded, message, "{name} does not survive a round trip");
    let actual = hex(&bytes);
    (actual != expected).then(|| format!("{name}: \"{actual}\""))
}

fn pose(x: f64) -> Pose2 {
    Pose2::new(x, x + 0.5, 0.25)
}

fn mechanism() -> MechanismCommand {
    MechanismCommand {
        hooks: [HookCommand::Sweep, HookCommand::Retract],
        winches: [WinchCommand::Close { tension: 0.5 }, WinchCommand::Extend],
    }
}

fn world_pose() -> WorldPose {
    WorldPose {
        boat: 3,
        estimate: Estimate {
            time_s: 2.0,
            pose: pose(1.0),
            velocity: Twist2 {
                x: 0.125,
                y: -0.125,
                yaw: 0.0625,
            },
            position_sigma_m: 0.01,
            heading_sigma_rad: 0.02,
        },
        last_update_s: 1.5,
        coasting: true,
    }
}

fn truth_frame() -> TruthFrame {
    TruthFrame {
        time_s: 4.0,
        boats: vec![BoatTruth {
            boat: 1,
            time_s: 4.0,
            pose: pose(-1.0),
            velocity: Twist2::default(),
        }],
        events: vec![
            PoolEvent::Captured {
                male: Body::Boat(1),
                female: Body::Anchored(0),
                hook: 1,
                loop_index: 0,
            },
            PoolEvent::Docked {
                male: Body::Boat(1),
                female: Body::Module(2),
            },
            PoolEvent::Released {
                male: Body::Module(2),
                female: Body::Boat(1),
            },
            PoolEvent::HookStruck {
                male: Body::Boat(1),
                struck: Body::Boat(2),
            },
            PoolEvent::ContactBegan {
                a: Body::Boat(1),
                b: Body::Boat(2),
                closing_speed_m_s: 0.25,
            },
            PoolEvent::WallContact { boat: 2 },
            PoolEvent::ObstacleContact {
                boat: 2,
                obstacle: 1,
            },
            PoolEvent::Recycled { boat: 2, module: 0 },
        ],
        modules: vec![pose(2.0)],
    }
}

fn diagnosis() -> AssemblyDiagnosis {
    let waits = [
        SiteWait::Docking {
            boat: 1,
            attempt: 2,
            stage: "standoff".into(),
            for_s: 3.0,
        },
        SiteWait::OnItsWay {
            boat: 1,
            distance_m: 0.5,
        },
        SiteWait::NoFreeBoat {
            docked: 1,
            returning: 2,
            unseen: 3,
        },
        SiteWait::TargetBlocked { x: 1.0, y: -1.0 },
        SiteWait::TargetCrowded { site: 4 },
        SiteWait::NotPlanned { free: 2 },
    ];
    AssemblyDiagnosis {
        time_s: 8.0,
        filled: vec![0, 1],
        open: waits
            .into_iter()
            .enumerate()
            .map(|(k, wait)| OpenSite {
                site: k as u32 + 2,
                wait,
            })
            .collect(),
        lanes_crossed: vec![(2, 3)],
        displaced: vec![(5, 0.125)],
    }
}

#[test]
fn every_message_type_encodes_to_its_pinned_postcard_bytes() {
    let set_point = TensionSetPoint {
        boat: 1,
        seq: 7,
        winches: [0.5, 1.0],
    };
    let mismatches: Vec<String> = [
        check("TruthFrame", &truth_frame(), "000000000000104001010000000000001040000000000000f0bf000000000000e0bf000000000000d03f00000000000000000000000000000000000000000000000008000001010001000100010202020202000103000100020400010002000000000000d03f05020602010702000100000000000000400000000000000440000000000000d03f"),
        check(
            "Frame",
            &Frame {
                camera: 2,
                capture_time_s: 1.0,
                detections: vec![Detection {
                    camera: 2,
                    boat: 5,
                    capture_time_s: 1.0,
                    pose: pose(0.5),
                }],
            },
            "02000000000000f03f010205000000000000f03f000000000000e03f000000000000f03f000000000000d03f",
        ),
        check(
            "PoseBatch",
            &PoseBatch {
                time_s: 2.0,
                poses: vec![world_pose()],
            },
            "000000000000004001030000000000000040000000000000f03f000000000000f83f000000000000d03f000000000000c03f000000000000c0bf000000000000b03f7b14ae47e17a843f7b14ae47e17a943f000000000000f83f01",
        ),
        check(
            "BoatPlan",
            &BoatPlan {
                boat: 3,
                seq: 9,
                issued_s: 2.5,
                trajectory: vec![Waypoint {
                    time_s: 3.0,
                    pose: pose(1.5),
                }],
                mechanism: mechanism(),
            },
            "03090000000000000440010000000000000840000000000000f83f0000000000000040000000000000d03f010001000000000000e03f00",
        ),
        check(
            "BoatPose",
            &BoatPose {
                time_s: 2.0,
                pose: world_pose(),
            },
            "0000000000000040030000000000000040000000000000f03f000000000000f83f000000000000d03f000000000000c03f000000000000c0bf000000000000b03f7b14ae47e17a843f7b14ae47e17a943f000000000000f83f01",
        ),
        check(
            "BoatActuation",
            &BoatActuation {
                boat: 3,
                time_s: 2.0,
                command: BoatCommand {
                    thrust_n: [0.5, -0.5, 0.25, -0.25],
                    mechanism: mechanism(),
                },
            },
            "030000000000000040000000000000e03f000000000000e0bf000000000000d03f000000000000d0bf010001000000000000e03f00",
        ),
        check(
            "Recycle",
            &Recycle {
                boat: 4,
                issued_s: 6.0,
                at: pose(0.0),
                to: pose(-2.0),
            },
            "0400000000000018400000000000000000000000000000e03f000000000000d03f00000000000000c0000000000000f8bf000000000000d03f",
        ),
        check(
            "PullOut",
            &PullOut {
                at: pose(0.0),
                to: pose(3.0),
            },
            "0000000000000000000000000000e03f000000000000d03f00000000000008400000000000000c40000000000000d03f",
        ),
        check("Planned", &Planned { time_s: 6.5 }, "0000000000001a40"),
        check(
            "AssemblyProgress",
            &AssemblyProgress {
                sites: 6,
                filled: 4,
                dock_attempts: 5,
                dock_failures: 1,
                sites_lost: 1,
                refills: 1,
                done: false,
            },
            "06040501010100",
        ),
        check("AssemblyDiagnosis", &diagnosis(), "00000000000020400200010602000102087374616e646f66660000000000000840030101000000000000e03f04020102030503000000000000f03f000000000000f0bf0604040705020102030105000000000000c03f"),
        check(
            "StiffnessCommand",
            &StiffnessCommand {
                uniform: Some(2000.0),
                connections: vec![ConnectionStiffness {
                    male: 1,
                    female: 2,
                    roll_nm_rad: 20.0,
                }],
            },
            "010000000000409f400101020000000000003440",
        ),
        check("TensionSetPoint", &set_point, "0107000000000000e03f000000000000f03f"),
        check(
            "TensionOrder",
            &TensionOrder {
                seq: 7,
                commanded_s: 10.0,
                set_points: vec![set_point],
            },
            "070000000000002440010107000000000000e03f000000000000f03f",
        ),
        check(
            "OutOfPlaneFrame",
            &OutOfPlaneFrame {
                time_s: 12.0,
                modules: vec![ModuleMotion {
                    boat: 1,
                    heave_m: 0.01,
                    roll_rad: 0.02,
                    pitch_rad: 0.03,
                }],
                joints: vec![JointMotion {
                    male: 1,
                    female: 2,
                    loop_index: 1,
                    tension: 0.5,
                    roll_nm_rad: 2000.0,
                    relative_m: 0.001,
                }],
                applied: Some(TensionApplied {
                    seq: 7,
                    commanded_s: 10.0,
                    applied_s: 10.5,
                }),
            },
            "000000000000284001017b14ae47e17a843f7b14ae47e17a943fb81e85eb51b89e3f01010201000000000000e03f0000000000409f40fca9f1d24d62503f010700000000000024400000000000002540",
        ),
        check(
            "TrajectoryRequest",
            &TrajectoryRequest {
                id: 9,
                starts: vec![PlanePoint { x: -4.0, y: 0.5 }],
                goals: vec![PlanePoint { x: 1.0, y: -0.5 }],
                obstacles: vec![Obstacle {
                    vertices: vec![
                        PlanePoint { x: 0.0, y: 0.0 },
                        PlanePoint { x: 0.5, y: 0.0 },
                        PlanePoint { x: 0.0, y: 0.25 },
                    ],
                }],
                limits: TrajectoryLimits {
                    boat_radius_m: 0.25,
                    safety_distance_m: 0.5,
                    speed_m_s: 0.125,
                    delay_step_s: 1.0,
                },
            },
            "090100000000000010c0000000000000e03f01000000000000f03f000000000000e0bf010300000000000000000000000000000000000000000000e03f00000000000000000000000000000000000000000000d03f000000000000d03f000000000000e03f000000000000c03f000000000000f03f",
        ),
        check(
            "TrajectoryAnswer",
            &TrajectoryAnswer {
                id: 9,
                goals_used: 1,
                paths: vec![PlannedPath {
                    goal: Some(0),
                    waypoints: vec![TimedPlanePoint {
                        t_s: 2.0,
                        point: PlanePoint { x: 1.0, y: -0.5 },
                    }],
                }],
                problem: Some("1 of 2 goals planned".into()),
            },
            "0901010100010000000000000040000000000000f03f000000000000e0bf011431206f66203220676f616c7320706c616e6e6564",
        ),
        check(
            "TickReport",
            &TickReport {
                host: "boat-1".into(),
                seq: 300,
                publisher_pid: 4242,
            },
            "06626f61742d31ac029221",
        ),
    ]
    .into_iter()
    .flatten()
    .collect();
    assert!(
        mismatches.is_empty(),
        "wire bytes changed; if meant, pin the new bytes:\n{}",
        mismatches.join("\n")
    );
}
