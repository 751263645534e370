//! The distributor actor: one pose topic and one plan topic per boat, each carrying only that
//! boat's content, and a count of what each boat was sent.
//!
//! Plans are forwarded as they come; whoever issues plans repeats them (same `seq`) to keep the
//! boats' commands fresh, so the distributor holds no plan state.

use flotilla_messages::fleet::{
    boat_plan_topic, boat_pose_topic, plans_topic, poses_topic, BoatPlan, BoatPose, PoseBatch,
};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{BytesPublisher, EncodedSubscriber};
use serde::Serialize;

use crate::traffic::Traffic;

/// Simulated seconds between traffic reports in the log.
const REPORT_EVERY_S: f64 = 10.0;

/// Command-line arguments of the distributor actor.
#[derive(Debug, Clone, clap::Args)]
pub struct DistributorArgs {
    /// Boats 0 .. N-1 get topics.
    #[arg(long)]
    pub boats: u32,
}

struct BoatPorts {
    pose: BytesPublisher,
    plan: BytesPublisher,
}

/// The distributor actor: splits the fleet's pose batches and plans into one pose topic and one
/// plan topic per boat, and counts what each boat was sent.
pub struct DistributorActor {
    poses: EncodedSubscriber<PoseBatch>,
    plans: EncodedSubscriber<BoatPlan>,
    boats: Vec<BoatPorts>,
    traffic: Traffic,
    last_report_s: f64,
}

fn open(
    setup: &Setup<'_>,
    topic: &flotilla_transports::EncodedTopic<impl Sized>,
) -> Result<BytesPublisher, ActorError> {
    Ok(BytesPublisher::open(
        setup.node(),
        topic.name(),
        topic.limits(),
        topic.initial_max_len(),
    )?)
}

/// Encodes and sends one message; returns its size on the wire.
fn send(publisher: &BytesPublisher, message: &impl Serialize) -> Option<usize> {
    let bytes = match postcard::to_stdvec(message) {
        Ok(bytes) => bytes,
        Err(e) => {
            tracing::warn!(target: "flotilla::distributor", topic = publisher.topic(), error = %e, "cannot encode");
            return None;
        }
    };
    match publisher.send(&bytes) {
        Ok(()) => Some(bytes.len()),
        Err(e) => {
            tracing::warn!(target: "flotilla::distributor", error = %e, "not sent");
            None
        }
    }
}

impl DistributorActor {
    /// Subscribes to the fleet's poses and plans and opens the per-boat topics of boats 0 ..
    /// `args.boats` - 1.
    pub fn build(setup: &mut Setup<'_>, args: &DistributorArgs) -> Result<Self, ActorError> {
        let mut boats = Vec::with_capacity(args.boats as usize);
        for boat in 0..args.boats {
            boats.push(BoatPorts {
                pose: open(setup, &boat_pose_topic(boat))?,
                plan: open(setup, &boat_plan_topic(boat))?,
            });
        }
        Ok(Self {
            poses: setup.subscribe_encoded(&poses_topic())?,
            plans: setup.subscribe_encoded(&plans_topic())?,
            boats,
            traffic: Traffic::default(),
            last_report_s: 0.0,
        })
    }

    fn distribute_poses(&mut self, batch: &PoseBatch) {
        for pose in &batch.poses {
            let Some(ports) = self.boats.get(pose.boat as usize) else {
                continue;
            };
            if let Some(bytes) = send(
                &ports.pose,
                &BoatPose {
                    time_s: batch.time_s,
                    pose: *pose,
                },
            ) {
                self.traffic.pose_sent(pose.boat, bytes);
            }
        }
        if batch.time_s - self.last_report_s >= REPORT_EVERY_S {
            self.last_report_s = batch.time_s;
            for (boat, traffic) in self.traffic.iter() {
                tracing::info!(target: "flotilla::distributor", boat, poses = traffic.poses, plans = traffic.plans, bytes = traffic.bytes, "sent");
            }
            let total = self.traffic.total();
            tracing::info!(target: "flotilla::distributor", time_s = batch.time_s, poses = total.poses, plans = total.plans, bytes = total.bytes, "sent to all boats");
        }
    }

    fn distribute_plan(&mut self, plan: &BoatPlan) {
        let Some(ports) = self.boats.get(plan.boat as usize) else {
            tracing::warn!(target: "flotilla::distributor", boat = plan.boat, "plan for a boat without topics dropped");
            return;
        };
        if let Some(bytes) = send(&ports.plan, plan) {
            self.traffic.plan_sent(plan.boat, bytes);
        }
    }
}

impl Actor for DistributorActor {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        while let Some(plan) = self.plans.next()? {
            self.distribute_plan(&plan);
        }
        while let Some(batch) = self.poses.next()? {
            self.distribute_poses(&batch);
        }
        Ok(Flow::Continue)
    }
}
