//! The planner of scenario station (`flotilla actor station-planner`), a load test: up to 100
//! boats on a grid over the whole workspace, each shuttling a short way east and back on its own
//! line. The scenario itself (how long the fleet holds, how a run is judged) is
//! `flotilla_sim`'s; the grid and the shuttle are here, where the planner needs them.

#![warn(missing_docs)]

use flotilla_messages::fleet::{plans_topic, poses_topic, BoatPlan, PoseBatch};
use flotilla_model::{MechanismCommand, Pose2, Waypoint};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

/// The most boats the grid holds.
pub const MAX_BOATS: usize = 100;
/// The grid: ten columns 1.2 m apart, up to ten rows 0.34 m apart (a hull is 0.173 m wide).
const COLUMNS: usize = 10;
const SPACING_M: (f64, f64) = (1.2, 0.34);
/// Each boat goes this far east of its start and back, taking this long each way.
const SHUTTLE_M: f64 = 0.3;
const LEG_S: f64 = 5.0;
/// Seconds between the first pose and the first departure.
const LEAD_S: f64 = 3.0;
/// A plan covers this long; a new one is issued halfway through.
const PLAN_SPAN_S: f64 = 40.0;
const REPEAT_S: f64 = 0.5;

/// A fleet the grid does not hold.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("station runs 1 to {MAX_BOATS} boats, not {0}")]
pub struct FleetSize(usize);

/// Start poses: rows from the north, west to east.
pub fn grid(boats: usize) -> Result<Vec<Pose2>, FleetSize> {
    if !(1..=MAX_BOATS).contains(&boats) {
        return Err(FleetSize(boats));
    }
    let rows = boats.div_ceil(COLUMNS);
    let (dx, dy) = SPACING_M;
    Ok((0..boats)
        .map(|k| {
            let (row, col) = (k / COLUMNS, k % COLUMNS);
            let x = (col as f64 - (COLUMNS as f64 - 1.0) / 2.0) * dx - SHUTTLE_M / 2.0;
            let y = ((rows as f64 - 1.0) / 2.0 - row as f64) * dy;
            Pose2::new(x, y, 0.0)
        })
        .collect())
}

/// The shuttle of a boat starting at `home`, from `from_s` for [`PLAN_SPAN_S`], legs aligned to
/// `epoch_s` so consecutive plans continue one another.
pub fn shuttle(home: Pose2, epoch_s: f64, from_s: f64) -> Vec<Waypoint> {
    let first_leg = ((from_s - epoch_s) / LEG_S).floor().max(0.0) as u64;
    let legs = (PLAN_SPAN_S / LEG_S).ceil() as u64 + 1;
    (first_leg..=first_leg + legs)
        .map(|leg| Waypoint {
            time_s: epoch_s + leg as f64 * LEG_S,
            pose: Pose2::new(
                home.x + if leg % 2 == 1 { SHUTTLE_M } else { 0.0 },
                home.y,
                0.0,
            ),
        })
        .collect()
}

/// `flotilla actor station-planner`'s options.
#[derive(Debug, Clone, clap::Args)]
pub struct StationPlannerArgs {
    /// Boats on the grid.
    #[arg(long)]
    pub boats: usize,
}

/// Plans each boat's shuttle from the grid (the launcher's layout for `--boats`), from the first
/// pose batch on, and repeats the plans so they stay fresh.
pub struct StationPlanner {
    homes: Vec<Pose2>,
    poses: EncodedSubscriber<PoseBatch>,
    plans: EncodedPublisher<BoatPlan>,
    epoch_s: Option<f64>,
    planned_from_s: f64,
    seq: u64,
    last_sent_s: f64,
}

impl StationPlanner {
    /// The planner on its topics: poses in, plans out.
    pub fn build(setup: &mut Setup<'_>, args: &StationPlannerArgs) -> Result<Self, ActorError> {
        Ok(Self {
            homes: grid(args.boats).map_err(|e| ActorError::caused("no grid", e))?,
            poses: setup.subscribe_encoded(&poses_topic())?,
            plans: setup.publish_encoded(&plans_topic())?,
            epoch_s: None,
            planned_from_s: f64::NEG_INFINITY,
            seq: 0,
            last_sent_s: f64::NEG_INFINITY,
        })
    }

    fn on_batch(&mut self, time_s: f64) {
        let epoch_s = *self.epoch_s.get_or_insert(time_s + LEAD_S);
        let replan = time_s - self.planned_from_s >= PLAN_SPAN_S / 2.0;
        if replan {
            self.planned_from_s = time_s;
            self.seq += 1;
        }
        if !replan && time_s - self.last_sent_s < REPEAT_S {
            return;
        }
        self.last_sent_s = time_s;
        for (boat, home) in self.homes.iter().enumerate() {
            let plan = BoatPlan {
                boat: boat as u32,
                seq: self.seq,
                issued_s: time_s,
                trajectory: shuttle(*home, epoch_s, self.planned_from_s),
                mechanism: MechanismCommand::default(),
            };
            if let Err(e) = self.plans.send(&plan) {
                tracing::warn!(target: "flotilla::station", boat, error = %e, "plan not sent");
            }
        }
    }
}

impl Actor for StationPlanner {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        while let Some(batch) = self.poses.next()? {
            self.on_batch(batch.time_s);
        }
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use flotilla_physics::WorldConfig;

    use super::*;

    #[test]
    fn a_hundred_boats_fit_the_pool_with_room_to_shuttle() {
        let pool = WorldConfig::default().pool;
        let starts = grid(MAX_BOATS).unwrap();
        for (k, a) in starts.iter().enumerate() {
            assert!(
                a.x - 0.25 > pool.min_x && a.x + SHUTTLE_M + 0.25 < pool.max_x,
                "{a:?}"
            );
            assert!(a.y.abs() + 0.1 < pool.max_y, "{a:?}");
            for b in &starts[k + 1..] {
                let apart_in_rows = (a.y - b.y).abs() >= 0.3;
                let apart_in_row = (a.x - b.x).abs() >= 1.0;
                assert!(apart_in_rows || apart_in_row, "{a:?} {b:?}");
            }
        }
        assert_eq!(grid(0), Err(FleetSize(0)));
        assert_eq!(grid(MAX_BOATS + 1), Err(FleetSize(MAX_BOATS + 1)));
    }

    #[test]
    fn consecutive_shuttle_plans_agree_where_they_overlap() {
        let home = Pose2::new(1.0, 0.5, 0.0);
        let first = shuttle(home, 3.0, 0.0);
        let second = shuttle(home, 3.0, 20.0);
        assert_eq!(first[0].time_s, 3.0);
        assert!(first.last().unwrap().time_s >= 40.0);
        for w in &second {
            if let Some(same) = first.iter().find(|f| f.time_s == w.time_s) {
                assert_eq!(same.pose, w.pose);
            }
        }
        assert!(second[0].time_s <= 20.0 && second.last().unwrap().time_s >= 60.0);
    }
}
