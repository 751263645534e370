//! The planners are actors of their own (DESIGN.md): the coordinator asks them over the planner
//! topics, its boats keep the plans they hold while no answer comes, and a planner killed while
//! a question waits is asked again once its supervisor has restarted it. The tests play the
//! localizer (pose batches in) and read the plans the coordinator sends out.

mod support;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use flotilla_messages::fleet::{plans_topic, poses_topic, BoatPlan, PoseBatch};
use flotilla_model::{Estimate, Pose2, Twist2, WorldPose};
use flotilla_transports::{Deployment, EncodedPublisher, EncodedSubscriber};
use rustix::process::{kill_process, Pid, Signal};
use support::Tree;

/// Boat 0 starts docked at the seed site (the pool origin); the others wait west of the island.
fn pose_of(boat: u32) -> Pose2 {
    match boat {
        0 => Pose2::new(0.0, 0.0, 0.0),
        b => Pose2::new(-4.5, -2.0 + 0.9 * f64::from(b), 0.0),
    }
}

fn batch(time_s: f64, boats: u32) -> PoseBatch {
    PoseBatch {
        time_s,
        poses: (0..boats)
            .map(|boat| WorldPose {
                boat,
                estimate: Estimate {
                    time_s,
                    pose: pose_of(boat),
                    velocity: Twist2::default(),
                    position_sigma_m: 0.005,
                    heading_sigma_rad: 0.01,
                },
                last_update_s: time_s,
                coasting: false,
            })
            .collect(),
    }
}

/// The fleet's side of the coordinator's topics: pose batches out at 10 Hz, plans in.
struct Fleet {
    poses: EncodedPublisher<PoseBatch>,
    plans: EncodedSubscriber<BoatPlan>,
    started: Instant,
    /// The newest plan each boat got.
    got: BTreeMap<u32, BoatPlan>,
}

impl Fleet {
    /// Sends pose batches and gathers plans for `wall`, or until `enough` holds.
    fn run(&mut self, wall: Duration, mut enough: impl FnMut(&BTreeMap<u32, BoatPlan>) -> bool) {
        let until = Instant::now() + wall;
        while Instant::now() < until && !enough(&self.got) {
            let time_s = self.started.elapsed().as_secs_f64();
            self.poses.send(&batch(time_s, BOATS)).expect("poses sent");
            while let Some(plan) = self.plans.next().expect("plans readable") {
                self.got.insert(plan.boat, plan);
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

const BOATS: u32 = 6;

/// A free boat's plan that sends it somewhere: more than one waypoint.
fn sent(plan: &BoatPlan) -> bool {
    plan.boat != 0 && plan.trajectory.len() > 1
}

/// A tree of the coordinator of the island of six and both planners, heartbeats off for the
/// planners (only a test's SIGKILL ends a frozen one), and its journal.
fn planners_tree(stem: &str, scratch: &std::path::Path) -> (Tree, std::path::PathBuf) {
    let blueprint = support::deploy_dir().join("blueprints/island6.txt");
    std::fs::create_dir_all(scratch).expect("scratch dir");
    let journal = scratch.join("journal.redb");
    let tree = Tree::up(
        stem,
        &format!(
            "[[child]]\nname = \"assembly-planner\"\nactor = \"assembly-planner\"\nheartbeat_ms = 0\n\
             [[child]]\nname = \"trajectory-planner\"\nactor = \"trajectory-planner\"\nheartbeat_ms = 0\n\
             [[child]]\nname = \"coordinator\"\nactor = \"coordinator\"\n\
             args = [\"--blueprint\", \"{}\", \"--journal\", \"{}\", \"--boats\", \"{BOATS}\"]\n",
            blueprint.display(),
            journal.display()
        ),
    );
    tree.wait_for(Duration::from_secs(30), "the assembly begun", |t| {
        t.log("coordinator").contains("coordinator ready")
    });
    (tree, journal)
}

/// Stops (SIGSTOP) the running actor `name` of `tree`: it takes requests and answers none.
fn freeze(tree: &Tree, name: &str) -> (u64, Pid) {
    let pid = tree.pid(name).expect("actor runs");
    let frozen = Pid::from_raw(pid as i32).expect("a pid");
    // The actor is the tree's child, alive and not reaped: its pid names no stranger.
    kill_process(frozen, Signal::STOP).expect("actor stopped");
    (pid, frozen)
}

#[test]
fn an_assembly_planner_killed_while_a_new_coordinator_waits_for_its_plan_is_asked_again() {
    let scratch = std::env::temp_dir().join(support::unique("plan-journal-"));
    let (tree, journal) = planners_tree("plan", &scratch);
    let (planner, frozen) = freeze(&tree, "assembly-planner");
    // A coordinator that finds no journal asks for a plan again: the running one's journal is
    // unlinked (it keeps its open file) and the coordinator killed.
    std::fs::remove_file(&journal).expect("journal removed");
    let coordinator = tree.kill("coordinator");
    tree.wait_for(Duration::from_secs(20), "a new coordinator", |t| {
        t.pid("coordinator").is_some_and(|p| p != coordinator)
    });
    tree.wait_for(Duration::from_secs(10), "the plan asked again", |t| {
        t.log("coordinator").contains("no answer: asking again")
    });
    assert_eq!(
        tree.log("coordinator").matches("coordinator ready").count(),
        1,
        "no assembly begins without a plan"
    );
    kill_process(frozen, Signal::KILL).expect("planner killed");
    tree.wait_for(Duration::from_secs(20), "a new assembly planner", |t| {
        t.pid("assembly-planner").is_some_and(|p| p != planner)
    });
    tree.wait_for(
        Duration::from_secs(20),
        "the assembly begun on its answer",
        |t| t.log("coordinator").matches("coordinator ready").count() == 2,
    );
    assert!(journal.exists(), "the new assembly is journaled");
    drop(tree);
    let _ = std::fs::remove_dir_all(&scratch);
}

#[test]
fn a_trajectory_planner_killed_mid_replan_is_asked_again_and_the_free_boats_then_get_their_trajectories(
) {
    let scratch = std::env::temp_dir().join(support::unique("replan-journal-"));
    let (tree, _) = planners_tree("replan", &scratch);
    let coordinator = tree.pid("coordinator").expect("coordinator runs");
    let (planner, frozen) = freeze(&tree, "trajectory-planner");

    let deployment = Deployment::new(&tree.host).expect("the tree's deployment");
    let node = deployment.node("test-fleet").expect("a node");
    let mut fleet = Fleet {
        poses: EncodedPublisher::open(&node, &poses_topic()).expect("poses publisher"),
        plans: EncodedSubscriber::open(&node, &plans_topic()).expect("plans subscriber"),
        started: Instant::now(),
        got: BTreeMap::new(),
    };
    // The seed boat's plan comes at once; the free boats' wait for the frozen planner's answer.
    fleet.run(Duration::from_secs(4), |_| false);
    assert!(
        fleet.got.contains_key(&0),
        "the seed boat holds its site: {:?}",
        fleet.got.keys()
    );
    assert!(
        !fleet.got.values().any(sent),
        "no free boat is sent anywhere while the planner cannot answer: {:?}",
        fleet.got
    );
    tree.wait_for(Duration::from_secs(10), "the coordinator asks again", |t| {
        t.log("coordinator").contains("asking again")
    });

    kill_process(frozen, Signal::KILL).expect("planner killed");
    tree.wait_for(Duration::from_secs(20), "a new planner", |t| {
        t.pid("trajectory-planner").is_some_and(|p| p != planner)
    });
    fleet.run(Duration::from_secs(30), |got| got.values().any(sent));
    assert!(
        fleet.got.values().any(sent),
        "the restarted planner's answer sends the free boats to the open sites: {:?}",
        fleet.got
    );
    assert_eq!(
        tree.pid("coordinator"),
        Some(coordinator),
        "the coordinator lived through the planner's death"
    );
    assert!(
        tree.log("trajectory-planner").contains("answered"),
        "{}",
        tree.log("trajectory-planner")
    );
    drop(fleet);
    drop(node);
    drop(tree);
    let _ = std::fs::remove_dir_all(&scratch);
}
