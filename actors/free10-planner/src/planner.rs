//! The free10 planner actor (central): once every boat has been seen (and not before
//! `--plan-after-s`), plans their trajectories to the goals with the trajectory planner, around
//! the virtual obstacle, from where the boats were sensed; then repeats the plans (same `seq`) to
//! keep the boats' commands fresh.
//!
//! Planning from a batch at a fixed simulated time rather than the first one this actor happens to
//! see keeps a lock-step run the same when the planner starts late.

use flotilla_messages::fleet::{plans_topic, poses_topic, BoatPlan, PoseBatch};
use flotilla_model::{MechanismCommand, Pose2, Waypoint};
use flotilla_planning::{plan_trajectories, ConvexPolygon, Point, TrajectoryParams};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

use crate::layout::{Layout, VIRTUAL_OBSTACLE};

/// `flotilla actor free10-planner`'s options.
#[derive(Debug, Clone, clap::Args)]
pub struct PlannerArgs {
    /// Boats in the layout.
    #[arg(long)]
    pub boats: usize,
    /// The layout's seed (the goals); the starts are taken from the sensed poses.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Cruising speed (m/s).
    #[arg(long, default_value_t = 0.12, value_parser = crate::numbers::boat_speed)]
    pub boat_speed: f64,
    /// Seconds between the plan and the first departure (boats turn to their heading meanwhile).
    #[arg(long, default_value_t = 4.0, value_parser = crate::numbers::sim_seconds)]
    pub lead_s: f64,
    /// Seconds between repeats of the plans.
    #[arg(long, default_value_t = 0.5, value_parser = crate::numbers::sim_seconds)]
    pub repeat_s: f64,
    /// Plan from no pose batch older than this (simulated seconds).
    #[arg(long, default_value_t = 1.0, value_parser = crate::numbers::sim_seconds)]
    pub plan_after_s: f64,
}

/// Scenario free10's planner: from the first fresh pose batch, every boat's trajectory from its
/// sensed start to its goal on the ring, repeated so the plans stay fresh.
pub struct Planner {
    args: PlannerArgs,
    layout: Layout,
    poses: EncodedSubscriber<PoseBatch>,
    plans: EncodedPublisher<BoatPlan>,
    issued: Vec<BoatPlan>,
    last_sent_s: f64,
}

/// Every boat's plan: the planner's timed path shifted to start at `start_s`, heading 0 (east).
pub fn plan_fleet(
    starts: &[Point],
    layout: &Layout,
    boat_speed: f64,
    start_s: f64,
) -> Result<Vec<BoatPlan>, ActorError> {
    let r = VIRTUAL_OBSTACLE;
    let obstacle =
        ConvexPolygon::spanning(Point::new(r.min_x, r.min_y), Point::new(r.max_x, r.max_y))
            .map_err(|e| ActorError::caused("the virtual obstacle", e))?;
    let params = TrajectoryParams {
        safety_distance: layout.safety_distance_m,
        speed: boat_speed,
        ..TrajectoryParams::default()
    };
    let plan = plan_trajectories(starts, &layout.goals, &[obstacle], params)
        .map_err(|e| ActorError::caused("no plan", e))?;
    Ok(plan
        .boats
        .iter()
        .map(|boat| {
            let mut trajectory: Vec<Waypoint> = Vec::new();
            for point in &boat.trajectory.waypoints {
                let time_s = start_s + point.t;
                // The planner repeats a point for a wait of zero; a trajectory needs increasing times.
                if trajectory.last().is_none_or(|last| time_s > last.time_s) {
                    trajectory.push(Waypoint {
                        time_s,
                        pose: Pose2::new(point.point.x, point.point.y, 0.0),
                    });
                }
            }
            BoatPlan {
                boat: boat.boat as u32,
                seq: 1,
                issued_s: start_s,
                trajectory,
                mechanism: MechanismCommand::default(),
            }
        })
        .collect())
}

impl Planner {
    /// The planner on its topics: poses in, plans out.
    pub fn build(setup: &mut Setup<'_>, args: &PlannerArgs) -> Result<Self, ActorError> {
        let layout =
            Layout::new(args.boats, args.seed).map_err(|e| ActorError::caused("no layout", e))?;
        Ok(Self {
            args: args.clone(),
            layout,
            poses: setup.subscribe_encoded(&poses_topic())?,
            plans: setup.publish_encoded(&plans_topic())?,
            issued: Vec::new(),
            last_sent_s: f64::NEG_INFINITY,
        })
    }

    fn on_batch(&mut self, batch: &PoseBatch) -> Result<(), ActorError> {
        if self.issued.is_empty() {
            if batch.time_s < self.args.plan_after_s {
                return Ok(());
            }
            let mut starts = vec![None; self.args.boats];
            for pose in batch.poses.iter().filter(|p| !p.coasting) {
                if let Some(start) = starts.get_mut(pose.boat as usize) {
                    *start = Some(Point::new(pose.estimate.pose.x, pose.estimate.pose.y));
                }
            }
            let Some(starts) = starts.into_iter().collect::<Option<Vec<Point>>>() else {
                return Ok(());
            };
            let issued_s = batch.time_s;
            let mut plans = plan_fleet(
                &starts,
                &self.layout,
                self.args.boat_speed,
                issued_s + self.args.lead_s,
            )?;
            // Later plans (a restarted planner's) must replace earlier ones: seq grows with time.
            let seq = (issued_s.max(0.0) * 1e3) as u64 + 1;
            for plan in &mut plans {
                plan.issued_s = issued_s;
                plan.seq = seq;
            }
            let end = plans
                .iter()
                .filter_map(|p| p.trajectory.last())
                .map(|w| w.time_s)
                .fold(0.0, f64::max);
            tracing::info!(target: "flotilla::free10", boats = plans.len(), time_s = issued_s, end_s = end, "planned");
            self.issued = plans;
        }
        if batch.time_s - self.last_sent_s >= self.args.repeat_s {
            self.last_sent_s = batch.time_s;
            for plan in &mut self.issued {
                plan.issued_s = batch.time_s;
                if let Err(e) = self.plans.send(plan) {
                    tracing::warn!(target: "flotilla::free10", boat = plan.boat, error = %e, "plan not sent");
                }
            }
        }
        Ok(())
    }
}

impl Actor for Planner {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        while let Some(batch) = self.poses.next()? {
            self.on_batch(&batch)?;
        }
        Ok(Flow::Continue)
    }
}
