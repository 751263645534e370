//! Connectors in the world: hooks catching loops, winches drawing them in, the forces of every
//! connection, and pieces placed already docked.

use std::collections::BTreeSet;

use flotilla_model::geometry::{cross, Wrench2};
use flotilla_model::{
    BoatCommand, HookCommand, HookState, MechanismCommand, WinchCommand, WinchState,
};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::docking::{DockingParams, HookContact, HookDrive};

use super::body::BodyId;
use super::events::WorldEvent;
use super::World;

/// A hook holding a loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Connection {
    /// The body whose hook holds.
    pub male: BodyId,
    /// The body whose loop is held.
    pub female: BodyId,
    /// Which of the male's two hooks.
    pub hook: u8,
    /// Which of the female's two loops.
    pub loop_index: u8,
    /// Whether `Docked` was reported for it.
    pub docked: bool,
}

/// Passive connectors: hooks always swept, a held loop's winch closed to full tension.
pub(super) fn passive_command(connections: &[Connection], body: BodyId) -> MechanismCommand {
    let winch = |l: u8| {
        if connections
            .iter()
            .any(|c| c.female == body && c.loop_index == l)
        {
            WinchCommand::Close { tension: 1.0 }
        } else {
            WinchCommand::Extend
        }
    };
    MechanismCommand {
        hooks: [HookCommand::Sweep; 2],
        winches: [winch(0), winch(1)],
    }
}

/// How far beyond its hull a body's connectors reach, for the broad phase.
pub(super) fn connector_margin(params: &DockingParams) -> f64 {
    params.hook_reach_m + params.loop_reach_m + 0.01
}

impl World {
    /// Every hook holding a loop now.
    pub fn connections(&self) -> &[Connection] {
        &self.connections
    }

    /// Docks every pair of bodies placed within `tolerance_m` (and 2 degrees) of a docked pose
    /// (a raft laid out already assembled): each such hook holds its loop, swept, and the loop's
    /// winch is drawn in and held at `tension` (a fraction, clamped to [0, 1]). Returns how many
    /// connections were made; `Docked` is reported with the next step's events.
    pub fn dock_placed(&mut self, tolerance_m: f64, tension: f64) -> usize {
        let tension = if tension.is_finite() {
            tension.clamp(0.0, 1.0)
        } else {
            1.0
        };
        let mut made = 0;
        for male in 0..self.bodies.len() {
            for female in 0..self.bodies.len() {
                if male == female || (self.bodies[male].fixed && self.bodies[female].fixed) {
                    continue;
                }
                let relative = self.bodies[female]
                    .state
                    .pose
                    .relative_to(&self.bodies[male].state.pose);
                let (male_id, female_id) = (self.bodies[male].id, self.bodies[female].id);
                for hook in 0..2u8 {
                    for loop_index in 0..2u8 {
                        let docked = self.docking.docked_pose(hook as usize, loop_index as usize);
                        let close = (relative.x - docked.x).hypot(relative.y - docked.y)
                            <= tolerance_m
                            && (relative.heading - docked.heading).abs() <= 2f64.to_radians();
                        let taken = self.connections.iter().any(|c| {
                            (c.male == male_id && c.hook == hook)
                                || (c.female == female_id && c.loop_index == loop_index)
                        });
                        if !close || taken {
                            continue;
                        }
                        self.connections.push(Connection {
                            male: male_id,
                            female: female_id,
                            hook,
                            loop_index,
                            docked: true,
                        });
                        self.bodies[male].mechanism.hooks[hook as usize] = HookState::Swept;
                        let winch = &mut self.bodies[female].mechanism.winches[loop_index as usize];
                        winch.state = WinchState::Tensioned;
                        winch.rope_m = 0.0;
                        winch.tension = tension;
                        self.pending.push(WorldEvent::Docked {
                            male: male_id,
                            female: female_id,
                        });
                        made += 1;
                    }
                }
            }
        }
        made
    }

    /// Whether two bodies are joined by a connection (either way round).
    pub fn connected(&self, a: BodyId, b: BodyId) -> bool {
        self.connections
            .iter()
            .any(|c| (c.male == a && c.female == b) || (c.male == b && c.female == a))
    }

    pub(super) fn update_mechanisms(
        &mut self,
        h: f64,
        commands: &[BoatCommand],
        events: &mut Vec<WorldEvent>,
    ) {
        let params = self.config.docking;
        for index in 0..self.bodies.len() {
            let command = match self.bodies[index].id {
                BodyId::Boat(id) => commands[id as usize].mechanism,
                passive @ (BodyId::Anchored(_) | BodyId::Module(_)) => {
                    passive_command(&self.connections, passive)
                }
            };
            self.bodies[index].mechanism.apply(&params, &command, h);
        }
        let (bodies, index, docking) = (&self.bodies, &self.index, &self.docking);
        let mechanism_of = |id: BodyId| index.of(id).map(|i| bodies[i].mechanism);
        let slipped_off_passive = |c: &Connection| {
            if c.male.hook_drive() == HookDrive::Motor {
                return false;
            }
            let (Some(m), Some(f)) = (index.of(c.male), index.of(c.female)) else {
                return false;
            };
            let relative = bodies[f].state.pose.relative_to(&bodies[m].state.pose);
            docking.slips_off_passive_hook(c.hook as usize, c.loop_index as usize, &relative)
        };
        self.connections.retain(|c| {
            let held = mechanism_of(c.male).is_some_and(|m| m.hook_ready(c.hook as usize))
                && !slipped_off_passive(c);
            if !held {
                events.push(WorldEvent::Released {
                    male: c.male,
                    female: c.female,
                });
            }
            held
        });
        for c in &mut self.connections {
            let tensioned = mechanism_of(c.female)
                .is_some_and(|m| m.winches[c.loop_index as usize].state == WinchState::Tensioned);
            if tensioned && !c.docked {
                c.docked = true;
                events.push(WorldEvent::Docked {
                    male: c.male,
                    female: c.female,
                });
            }
        }
    }

    /// Hooks of `male` against the hull and loops of `female`.
    pub(super) fn hooks(
        &mut self,
        male: usize,
        female: usize,
        struck: &mut BTreeSet<(BodyId, u8, BodyId)>,
        compliant: &mut [[bool; 2]],
        events: &mut Vec<WorldEvent>,
    ) {
        let mechanism = &self.bodies[male].mechanism;
        if !(mechanism.hook_ready(0) || mechanism.hook_ready(1)) {
            return;
        }
        let relative = self.bodies[female]
            .state
            .pose
            .relative_to(&self.bodies[male].state.pose);
        let params = *self.docking.params();
        // Only a module on the male's north side can meet its hooks.
        if relative.y <= 0.0
            || relative.position().norm() > params.hull_length_m + 2.0 * connector_margin(&params)
        {
            return;
        }
        let (male_id, female_id) = (self.bodies[male].id, self.bodies[female].id);
        for hook in 0..2u8 {
            let h = hook as usize;
            if !self.bodies[male].mechanism.hook_ready(h)
                || self
                    .connections
                    .iter()
                    .any(|c| c.male == male_id && c.hook == hook)
            {
                continue;
            }
            let male_pose = self.bodies[male].state.pose;
            match self
                .docking
                .hook_contact(h, male_id.hook_drive(), &relative)
            {
                HookContact::Strike { normal, depth } => {
                    let force = male_pose.rotate(normal) * (params.strike_stiffness_n_m * depth);
                    let anchor = male_pose.transform_point(self.docking.hook_anchor(h));
                    self.push(female, force, anchor);
                    self.push(male, -force, anchor);
                    struck.insert((male_id, hook, female_id));
                    continue;
                }
                HookContact::Compliant => {
                    let force = male_pose.rotate(Vector2::new(0.0, params.compliant_force_n));
                    let anchor = male_pose.transform_point(self.docking.hook_anchor(h));
                    self.push(female, force, anchor);
                    self.push(male, -force, anchor);
                    compliant[male][h] = true;
                }
                HookContact::Clear => {}
            }
            for loop_index in 0..2u8 {
                let l = loop_index as usize;
                let free = !self
                    .connections
                    .iter()
                    .any(|c| c.female == female_id && c.loop_index == loop_index);
                if free
                    && self.bodies[female].mechanism.loop_catchable(l)
                    && self.docking.catches(h, l, &relative)
                {
                    self.connections.push(Connection {
                        male: male_id,
                        female: female_id,
                        hook,
                        loop_index,
                        docked: false,
                    });
                    events.push(WorldEvent::Captured {
                        male: male_id,
                        female: female_id,
                        hook,
                        loop_index,
                    });
                    break;
                }
            }
        }
    }

    pub(super) fn connection_forces(&mut self) {
        let params = *self.docking.params();
        for k in 0..self.connections.len() {
            let connection = self.connections[k];
            let find = |id: BodyId| self.index.of(id);
            let (Some(m), Some(f)) = (find(connection.male), find(connection.female)) else {
                continue;
            };
            let (male, female) = (&self.bodies[m], &self.bodies[f]);
            let winch = female.mechanism.winches[connection.loop_index as usize];
            let (stiffness, yaw_stiffness) = female
                .mechanism
                .connection_stiffness(&params, connection.loop_index as usize);
            let p_male = male
                .state
                .pose
                .transform_point(self.docking.hook_anchor(connection.hook as usize));
            let p_female = female
                .state
                .pose
                .transform_point(self.docking.loop_anchor(connection.loop_index as usize));
            let d = p_female - p_male;
            let distance = d.norm();
            let mut force = Vector2::zeros();
            if distance > winch.rope_m && distance > 1e-12 {
                let along = d / distance;
                let stretch_rate = (female.state.point_velocity(p_female)
                    - male.state.point_velocity(p_male))
                .dot(&along);
                let pull =
                    stiffness * (distance - winch.rope_m) + params.damping_n_s_m * stretch_rate;
                force = along * pull.max(0.0);
            }
            let twist = flotilla_model::geometry::wrap_angle(
                female.state.pose.heading - male.state.pose.heading,
            );
            let spin = female.state.velocity.yaw - male.state.velocity.yaw;
            let tension = winch.tension;
            let moment = yaw_stiffness * twist + tension * params.yaw_damping_n_m_s * spin;
            let male_lever = p_male - male.state.pose.position();
            let female_lever = p_female - female.state.pose.position();
            self.wrenches[m] += Wrench2::new(force.x, force.y, cross(male_lever, force) + moment);
            self.wrenches[f] +=
                Wrench2::new(-force.x, -force.y, cross(female_lever, -force) - moment);
        }
    }
}
