//! The stiffness actor (central computer): takes stiffness maps, sends every docked boat its
//! winches' tension set points, and tells the pool which order to watch for.
//!
//! Which winch holds which connection comes from the pool's out-of-plane frames (each docked
//! joint names its male, female and the female's loop); their time is the pool time an order is
//! stamped with, so the pool can say how long the change took. Set points are sent again every
//! second, for a boat that restarted or missed one.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use flotilla_messages::stiffness::{
    boat_tension_topic, out_of_plane_topic, stiffness_command_topic, tension_order_topic,
    JointMotion, OutOfPlaneFrame, StiffnessCommand, TensionOrder, TensionSetPoint,
};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

use crate::map::{tension_for, validate, MapError};

/// Wall time between repeats of the set points held.
const REPEAT: Duration = Duration::from_secs(1);
/// How often the actor looks at its topics.
const POLL: Duration = Duration::from_millis(10);

/// `flotilla actor stiffness`'s arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct StiffnessArgs {
    /// Boats in the fleet (ids 0 to N-1).
    #[arg(long)]
    pub boats: u32,
    /// A uniform roll stiffness (N m/rad per joint) to command once the pool's first frame is in.
    #[arg(long)]
    pub initial: Option<f64>,
}

/// What the actor holds: the tension of every boat's winches, by boat.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SetPoints {
    /// Per boat, per winch; `None` where nothing was commanded yet.
    pub winches: BTreeMap<u32, [Option<f64>; 2]>,
}

/// The set points after `command`, from `held`, for `boats` boats joined by `joints`: the uniform
/// stiffness on every winch of every boat, then each listed connection's on the female's winch
/// holding it. A connection not docked now is refused (its winch is unknown).
pub fn apply(
    held: &SetPoints,
    command: &StiffnessCommand,
    boats: u32,
    joints: &[JointMotion],
) -> Result<SetPoints, MapError> {
    validate(command)?;
    let mut next = held.clone();
    if let Some(uniform) = command.uniform {
        let tension = tension_for(uniform).map_err(|reason| MapError::Stiffness {
            what: "uniform".into(),
            reason,
        })?;
        for boat in 0..boats {
            next.winches.insert(boat, [Some(tension); 2]);
        }
    }
    for c in &command.connections {
        let tension = tension_for(c.roll_nm_rad).map_err(|reason| MapError::Stiffness {
            what: format!("connection {} -> {}", c.male, c.female),
            reason,
        })?;
        let Some(joint) = joints
            .iter()
            .find(|j| (j.male, j.female) == (c.male, c.female))
        else {
            return Err(MapError::NotDocked {
                male: c.male,
                female: c.female,
            });
        };
        next.winches.entry(c.female).or_insert([None; 2])[joint.loop_index as usize] =
            Some(tension);
    }
    Ok(next)
}

/// The stiffness actor: takes stiffness maps (from the control plane or `--initial`) and holds
/// every docked boat's winch tension to them.
pub struct StiffnessActor {
    boats: u32,
    initial: Option<StiffnessCommand>,
    commands: EncodedSubscriber<StiffnessCommand>,
    frames: EncodedSubscriber<OutOfPlaneFrame>,
    orders: EncodedPublisher<TensionOrder>,
    tensions: Vec<EncodedPublisher<TensionSetPoint>>,
    /// The latest pool frame's time and docked joints.
    pool: Option<(f64, Vec<JointMotion>)>,
    held: SetPoints,
    seq: u64,
    sent: Option<Instant>,
    /// Commands that came before the pool's first frame.
    waiting: Vec<StiffnessCommand>,
}

impl StiffnessActor {
    /// Opens the actor's topics: the commands and pool frames it reads, the orders and set
    /// points it sends.
    pub fn build(setup: &mut Setup<'_>, args: &StiffnessArgs) -> Result<Self, ActorError> {
        let initial = args.initial.map(|k| StiffnessCommand {
            uniform: Some(k),
            connections: Vec::new(),
        });
        if let Some(command) = &initial {
            validate(command).map_err(|e| ActorError::caused("--initial", e))?;
        }
        let tensions = (0..args.boats)
            .map(|boat| setup.publish_encoded(&boat_tension_topic(boat)))
            .collect::<Result<Vec<_>, _>>()?;
        setup.every(POLL);
        Ok(Self {
            boats: args.boats,
            initial,
            commands: setup.subscribe_encoded(&stiffness_command_topic())?,
            frames: setup.subscribe_encoded(&out_of_plane_topic())?,
            orders: setup.publish_encoded(&tension_order_topic())?,
            tensions,
            pool: None,
            held: SetPoints::default(),
            // Sequence numbers go on from a restart: the boats keep only newer set points.
            seq: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_millis() as u64)
                * 1000,
            sent: None,
            waiting: Vec::new(),
        })
    }

    fn command(&mut self, command: &StiffnessCommand) {
        let Some((time_s, joints)) = &self.pool else {
            tracing::info!(target: "flotilla::stiffness", uniform = ?command.uniform, connections = command.connections.len(), "stiffness map held until the pool's first frame");
            self.waiting.push(command.clone());
            return;
        };
        let next = match apply(&self.held, command, self.boats, joints) {
            Ok(next) => next,
            Err(e) => {
                tracing::warn!(target: "flotilla::stiffness", error = %e, "stiffness command refused");
                return;
            }
        };
        self.seq += 1;
        self.held = next;
        let set_points = self.set_points();
        let order = TensionOrder {
            seq: self.seq,
            commanded_s: *time_s,
            set_points: set_points.clone(),
        };
        tracing::info!(target: "flotilla::stiffness", seq = self.seq, commanded_s = time_s, uniform = ?command.uniform, connections = command.connections.len(), "stiffness commanded");
        if let Err(e) = self.orders.send(&order) {
            tracing::warn!(target: "flotilla::stiffness", error = %e, "tension order not sent to the pool");
        }
        self.send(&set_points);
    }

    /// Every boat's set points held (winches never commanded at full tension, the boats' own).
    fn set_points(&self) -> Vec<TensionSetPoint> {
        self.held
            .winches
            .iter()
            .map(|(&boat, winches)| TensionSetPoint {
                boat,
                seq: self.seq,
                winches: winches.map(|w| w.unwrap_or(1.0)),
            })
            .collect()
    }

    fn send(&mut self, set_points: &[TensionSetPoint]) {
        for set in set_points {
            if let Some(publisher) = self.tensions.get_mut(set.boat as usize) {
                if let Err(e) = publisher.send(set) {
                    tracing::warn!(target: "flotilla::stiffness", boat = set.boat, error = %e, "set point not sent");
                }
            }
        }
        self.sent = Some(Instant::now());
    }
}

impl Actor for StiffnessActor {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        // Commands first: a restarted actor's first one is the latest map (the topic's history),
        // which then replaces `--initial`.
        while let Some(command) = self.commands.next()? {
            self.command(&command);
        }
        while let Some(frame) = self.frames.next()? {
            let first = self.pool.is_none();
            self.pool = Some((frame.time_s, frame.joints));
            if first {
                let waiting = std::mem::take(&mut self.waiting);
                let initial = self.initial.take().filter(|_| waiting.is_empty());
                for command in initial.into_iter().chain(waiting) {
                    self.command(&command);
                }
            }
        }
        if self.sent.is_some_and(|at| at.elapsed() >= REPEAT) {
            let set_points = self.set_points();
            self.send(&set_points);
        }
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use flotilla_messages::stiffness::ConnectionStiffness;

    use super::*;

    fn joint(male: u32, female: u32, loop_index: u8) -> JointMotion {
        JointMotion {
            male,
            female,
            loop_index,
            tension: 0.0,
            roll_nm_rad: 0.0,
            relative_m: 0.0,
        }
    }

    #[test]
    fn a_uniform_map_sets_every_winch_and_a_connection_its_females_loop() {
        let joints = [joint(0, 2, 1), joint(1, 2, 0)];
        let uniform = StiffnessCommand {
            uniform: Some(2000.0),
            connections: Vec::new(),
        };
        let held = apply(&SetPoints::default(), &uniform, 3, &joints).unwrap();
        assert_eq!(held.winches.len(), 3);
        assert!(held.winches.values().all(|w| *w == [Some(1.0); 2]));
        let one = StiffnessCommand {
            uniform: None,
            connections: vec![ConnectionStiffness {
                male: 0,
                female: 2,
                roll_nm_rad: flotilla_waves::Scale::Pool
                    .roll_per_joint_at_tension(0.5)
                    .unwrap(),
            }],
        };
        let held = apply(&held, &one, 3, &joints).unwrap();
        let winches = held.winches[&2];
        assert_eq!(winches[0], Some(1.0));
        assert!((winches[1].unwrap() - 0.5).abs() < 1e-9);
    }

    #[test]
    fn a_connection_not_docked_or_out_of_range_is_refused_and_changes_nothing() {
        let held = SetPoints::default();
        let absent = StiffnessCommand {
            uniform: None,
            connections: vec![ConnectionStiffness {
                male: 7,
                female: 8,
                roll_nm_rad: 1000.0,
            }],
        };
        assert_eq!(
            apply(&held, &absent, 9, &[]),
            Err(MapError::NotDocked { male: 7, female: 8 })
        );
        let wild = StiffnessCommand {
            uniform: Some(f64::INFINITY),
            connections: Vec::new(),
        };
        assert!(apply(&held, &wild, 9, &[]).is_err());
    }
}
