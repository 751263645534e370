//! The pool's out-of-plane motion: heave, roll and pitch of every hull in a regular wave, with
//! docked boats joined by springs whose stiffness follows their winch's tension (paper VIII-4).
//!
//! The planar world integrates surge, sway and yaw; the vertical motions are left to the linear
//! frequency-domain model of `flotilla-waves`. Each frame, the hulls and their docked connections
//! make a [`Structure`] (a connection is a joint along the overlap of the male's north edge and
//! the female's south edge), each joint's stiffness is the bumper's at its winch's tension, and
//! every module's state is `Re(q A exp(i omega t))` for its complex response `q` per metre of
//! wave amplitude `A`.
//!
//! Approximations, stated: the response is quasi-steady. It is solved again whenever the docked
//! set, a tension (by 0.001) or a hull's position (by 2 cm) changes, and jumps to the new steady
//! state; since a winch changes its tension over its tension time (0.5 s), a stiffness change is
//! spread over some 25 solves rather than followed by a transient of its own. Hulls are taken
//! at heading zero (a raft laid out along x), and the vertical motion does not feed back into
//! the planar one.

use std::collections::BTreeMap;

use flotilla_messages::stiffness::{
    JointMotion, ModuleMotion, OutOfPlaneFrame, TensionApplied, TensionOrder,
};
use flotilla_model::Pose2;
use flotilla_physics::{BodyId, World};
use flotilla_waves::{
    period_of_wavelength, Bumper, End, Joint, JointStiffness, Model, ModuleParams, Motions, Scale,
    Structure, Wave,
};
use nalgebra::Complex;
use thiserror::Error;

/// A tension within this of its set point has reached it.
const TENSION_REACHED: f64 = 0.01;
/// Solve again when a tension moves this much ...
const TENSION_STEP: f64 = 1e-3;
/// ... or a hull this far (m).
const MOVE_STEP_M: f64 = 0.02;

/// Why the out-of-plane model could not be set up or solved.
#[derive(Debug, Error)]
pub enum OutOfPlaneError {
    /// The wave is not valid.
    #[error("wave: {0}")]
    Wave(#[from] flotilla_waves::WaveError),
    /// The raft's model could not be built.
    #[error("model: {0}")]
    Model(#[from] flotilla_waves::ModelError),
    /// The docked set is not a structure the model takes.
    #[error("structure: {0}")]
    Structure(#[from] flotilla_waves::StructureError),
    /// The response could not be solved.
    #[error("solve: {0}")]
    Solve(#[from] flotilla_waves::SolveError),
    /// A tension has no stiffness on the bumper curve.
    #[error("bumper: {0}")]
    Bumper(#[from] flotilla_waves::BumperError),
}

/// A docked connection between two floating hulls, as the model takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockedJoint {
    /// Index into the hulls' list of the male (south, hooks) side.
    pub male: usize,
    /// Index of the female (north, loop) side.
    pub female: usize,
    /// The female's winch that holds the joint.
    pub loop_index: u8,
    /// The female winch's tension fraction.
    pub tension: f64,
}

/// A solved raft: every hull's complex response and the joints' geometry.
#[derive(Debug, Clone)]
pub struct Raft {
    centres: Vec<(f64, f64)>,
    joints: Vec<(DockedJoint, Joint, f64)>,
    motions: Motions,
    amplitude_m: f64,
    omega: f64,
}

/// The pool's regular wave and the module and bumper it acts on.
#[derive(Debug, Clone)]
pub struct WaveField {
    wave: Wave,
    params: ModuleParams,
    bumper: Bumper,
}

impl WaveField {
    /// Deep-water waves of `wavelength_m`, crest to trough `height_m`, travelling towards
    /// `heading_rad` (from +x), on the paper's pool modules.
    pub fn new(
        wavelength_m: f64,
        height_m: f64,
        heading_rad: f64,
    ) -> Result<WaveField, OutOfPlaneError> {
        let period = period_of_wavelength(wavelength_m)?;
        Ok(WaveField {
            wave: Wave::new(period, height_m, heading_rad.to_degrees())?,
            params: Scale::Pool.module(),
            bumper: Scale::Pool.bumper(),
        })
    }

    /// The joint stiffness of a winch at `tension`.
    fn stiffness(&self, tension: f64) -> Result<JointStiffness, OutOfPlaneError> {
        Ok(self.bumper.at_tension(tension.clamp(0.0, 1.0))?)
    }

    /// Solves hulls centred at `centres` joined by `joints`.
    pub fn solve(
        &self,
        centres: &[(f64, f64)],
        joints: &[DockedJoint],
    ) -> Result<Raft, OutOfPlaneError> {
        let mut geometry = Vec::with_capacity(joints.len());
        let half = self.params.length_m / 2.0;
        for joint in joints {
            let (xs, ys) = centres[joint.male];
            let (xn, yn) = centres[joint.female];
            let (x_from, x_to) = (xs.max(xn) - half, xs.min(xn) + half);
            if x_to <= x_from {
                continue;
            }
            let line = Joint {
                south: End::Module(joint.male),
                north: End::Module(joint.female),
                y: (ys + yn) / 2.0,
                x_from,
                x_to,
            };
            let roll = self.stiffness(joint.tension)?.roll_per_m * line.overlap_m();
            geometry.push((*joint, line, roll));
        }
        let stiffness = geometry
            .iter()
            .map(|(j, _, _)| self.stiffness(j.tension))
            .collect::<Result<Vec<_>, _>>()?;
        let structure = Structure::new(
            centres.to_vec(),
            Vec::new(),
            geometry.iter().map(|(_, line, _)| *line).collect(),
        )?;
        let model = Model::with_joints(structure, self.params, &stiffness)?;
        let omega = self.wave.omega();
        let motions = model
            .motions(omega, &[self.wave.heading_deg.to_radians()])?
            .remove(0);
        Ok(Raft {
            centres: centres.to_vec(),
            joints: geometry,
            motions,
            amplitude_m: self.wave.amplitude_m(),
            omega,
        })
    }
}

impl Raft {
    fn at(&self, value: Complex<f64>, time_s: f64) -> f64 {
        (value * self.amplitude_m * Complex::from_polar(1.0, self.omega * time_s)).re
    }

    /// Heave (m), roll and pitch (rad) of hull `index` at `time_s`.
    pub fn module(&self, index: usize, time_s: f64) -> [f64; 3] {
        self.motions[index].map(|q| self.at(q, time_s))
    }

    /// Each joint at `time_s`: the joint, its roll stiffness (N m/rad) and the relative vertical
    /// motion across it, the larger (in size) of its two ends' (m).
    pub fn joints(&self, time_s: f64) -> impl Iterator<Item = (DockedJoint, f64, f64)> + '_ {
        self.joints.iter().map(move |(joint, line, roll)| {
            let vertical = |index: usize, x: f64| {
                let (xc, yc) = self.centres[index];
                let [z, r, p] = self.module(index, time_s);
                z + (line.y - yc) * r - (x - xc) * p
            };
            let relative = [line.x_from, line.x_to]
                .map(|x| vertical(joint.female, x) - vertical(joint.male, x));
            let worst = if relative[0].abs() >= relative[1].abs() {
                relative[0]
            } else {
                relative[1]
            };
            (*joint, *roll, worst)
        })
    }

    /// Relative motion amplitudes of every joint (m), as the waves crate reports them.
    pub fn relative_amplitudes(&self) -> Vec<f64> {
        // The largest over a period, sampled finely.
        let period = std::f64::consts::TAU / self.omega;
        let mut peaks = vec![0.0f64; self.joints.len()];
        for k in 0..64 {
            let t = period * k as f64 / 64.0;
            for (peak, (_, _, relative)) in peaks.iter_mut().zip(self.joints(t)) {
                *peak = peak.max(relative.abs());
            }
        }
        peaks
    }
}

/// What the raft was last solved for (centres, joints, bodies in order) and its solution.
type Solved = (Vec<(f64, f64)>, Vec<DockedJoint>, Vec<BodyId>, Raft);

/// The pool's out-of-plane state, kept between frames: the solved raft and the tension order
/// being awaited.
pub struct OutOfPlane {
    field: WaveField,
    solved: Option<Solved>,
    order: Option<TensionOrder>,
    applied: Option<TensionApplied>,
}

impl OutOfPlane {
    /// A model of the rafts in `field`, with nothing docked yet.
    pub fn new(field: WaveField) -> OutOfPlane {
        OutOfPlane {
            field,
            solved: None,
            order: None,
            applied: None,
        }
    }

    /// A tension order to watch for: the frame says when the connections have reached it.
    pub fn order(&mut self, order: TensionOrder) {
        if self.order.as_ref().is_none_or(|o| order.seq > o.seq) {
            self.order = Some(order);
        }
    }

    /// The frame at the world's time, solving again if the raft changed.
    pub fn frame(&mut self, world: &World) -> Result<OutOfPlaneFrame, OutOfPlaneError> {
        let time_s = world.time_s();
        let mut bodies: Vec<BodyId> = Vec::new();
        let mut centres = Vec::new();
        for boat in 0..world.boat_count() as u32 {
            if let Some(hull) = world.boat(boat) {
                bodies.push(BodyId::Boat(boat));
                centres.push(position(&hull.pose));
            }
        }
        for (module, pose) in world.modules().iter().enumerate() {
            bodies.push(BodyId::Module(module as u32));
            centres.push(position(pose));
        }
        let index: BTreeMap<BodyId, usize> =
            bodies.iter().enumerate().map(|(i, b)| (*b, i)).collect();
        let mut joints = Vec::new();
        for c in world.connections().iter().filter(|c| c.docked) {
            let (Some(&male), Some(&female)) = (index.get(&c.male), index.get(&c.female)) else {
                continue;
            };
            let tension = world
                .mechanism(c.female)
                .map_or(0.0, |m| m.winches[c.loop_index as usize].tension);
            joints.push(DockedJoint {
                male,
                female,
                loop_index: c.loop_index,
                tension,
            });
        }
        let stale = match &self.solved {
            None => true,
            Some((old_centres, old_joints, old_bodies, _)) => {
                old_bodies != &bodies
                    || old_joints.len() != joints.len()
                    || old_joints.iter().zip(&joints).any(|(a, b)| {
                        (a.male, a.female, a.loop_index) != (b.male, b.female, b.loop_index)
                            || (a.tension - b.tension).abs() >= TENSION_STEP
                    })
                    || old_centres
                        .iter()
                        .zip(&centres)
                        .any(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1) >= MOVE_STEP_M)
            }
        };
        if stale {
            let raft = self.field.solve(&centres, &joints)?;
            self.solved = Some((centres, joints.clone(), bodies.clone(), raft));
        }
        let Some((_, _, _, raft)) = &self.solved else {
            unreachable!("solved above")
        };
        let boat = |i: usize| match bodies[i] {
            BodyId::Boat(b) => Some(b),
            _ => None,
        };
        let modules = (0..bodies.len())
            .filter_map(|i| {
                let [heave_m, roll_rad, pitch_rad] = raft.module(i, time_s);
                boat(i).map(|boat| ModuleMotion {
                    boat,
                    heave_m,
                    roll_rad,
                    pitch_rad,
                })
            })
            .collect();
        let joint_motions: Vec<JointMotion> = raft
            .joints(time_s)
            .filter_map(|(j, roll, relative)| {
                Some(JointMotion {
                    male: boat(j.male)?,
                    female: boat(j.female)?,
                    loop_index: j.loop_index,
                    tension: joints
                        .iter()
                        .find(|now| (now.male, now.female) == (j.male, j.female))
                        .map_or(j.tension, |now| now.tension),
                    roll_nm_rad: roll,
                    relative_m: relative,
                })
            })
            .collect();
        self.check_order(time_s, &joint_motions);
        Ok(OutOfPlaneFrame {
            time_s,
            modules,
            joints: joint_motions,
            applied: self.applied,
        })
    }

    /// Whether every docked joint's winch has reached the awaited order's set point.
    fn check_order(&mut self, time_s: f64, joints: &[JointMotion]) {
        let Some(order) = &self.order else { return };
        let mut targets = 0;
        let reached = joints.iter().all(|j| {
            let Some(set) = order.set_points.iter().find(|s| s.boat == j.female) else {
                return true;
            };
            targets += 1;
            (j.tension - set.winches[j.loop_index as usize]).abs() <= TENSION_REACHED
        });
        if reached && targets > 0 {
            let applied = TensionApplied {
                seq: order.seq,
                commanded_s: order.commanded_s,
                applied_s: time_s,
            };
            tracing::info!(target: "flotilla::pool", seq = applied.seq, commanded_s = applied.commanded_s, applied_s = time_s, took_s = time_s - applied.commanded_s, "stiffness applied");
            self.applied = Some(applied);
            self.order = None;
        }
    }
}

fn position(pose: &Pose2) -> (f64, f64) {
    (pose.x, pose.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2 x 5 brick raft: row 0 at y = 0, row 1 north of it shifted half a module east.
    fn raft(tension: f64) -> (Vec<(f64, f64)>, Vec<DockedJoint>) {
        let (length, pitch_y) = (0.481, 0.18);
        let mut centres = Vec::new();
        for row in 0..2 {
            for col in 0..5 {
                centres.push((
                    col as f64 * length + row as f64 * length / 2.0,
                    row as f64 * pitch_y,
                ));
            }
        }
        let mut joints = Vec::new();
        for col in 0..5usize {
            // Each south module holds the north ones overlapping it.
            for north in [col, col.wrapping_sub(1)] {
                if north < 5 {
                    joints.push(DockedJoint {
                        male: col,
                        female: 5 + north,
                        loop_index: if north == col { 0 } else { 1 },
                        tension,
                    });
                }
            }
        }
        (centres, joints)
    }

    fn field() -> WaveField {
        WaveField::new(1.0, 0.02, 0.4).unwrap()
    }

    #[test]
    fn stiffened_joints_cut_the_relative_motion_between_neighbours() {
        let (centres, low) = raft(0.0);
        let (_, high) = raft(1.0);
        let field = field();
        let soft = field.solve(&centres, &low).unwrap().relative_amplitudes();
        let stiff = field.solve(&centres, &high).unwrap().relative_amplitudes();
        let (soft, stiff) = (
            soft.iter().cloned().fold(0.0, f64::max),
            stiff.iter().cloned().fold(0.0, f64::max),
        );
        assert!(soft > 3.0 * stiff, "soft {soft} m, stiff {stiff} m");
    }

    #[test]
    fn a_twenty_module_brick_raft_in_the_pools_waves_moves_less_between_neighbours_when_stiff() {
        use flotilla_physics::{DockingModel, DockingParams};
        let docking = DockingModel::new(DockingParams::default()).unwrap();
        let (east, west) = (docking.docked_pose(1, 0), docking.docked_pose(0, 1));
        let mut centres = Vec::new();
        for k in 0..20 {
            let (row, col) = (k / 5, k % 5);
            let shift = if row % 2 == 1 { east.x } else { 0.0 };
            centres.push((col as f64 * (east.x - west.x) + shift, row as f64 * east.y));
        }
        let joints_at = |tension: f64| {
            let mut joints = Vec::new();
            for (m, &(xm, ym)) in centres.iter().enumerate() {
                for (f, &(xf, yf)) in centres.iter().enumerate() {
                    for (loop_index, pose) in [(0u8, east), (1u8, west)] {
                        if ((xf - xm) - pose.x).abs() < 1e-6 && ((yf - ym) - pose.y).abs() < 1e-6 {
                            joints.push(DockedJoint {
                                male: m,
                                female: f,
                                loop_index,
                                tension,
                            });
                        }
                    }
                }
            }
            joints
        };
        assert_eq!(joints_at(0.0).len(), 27);
        let field = field();
        let max = |v: Vec<f64>| v.into_iter().fold(0.0, f64::max);
        let soft = field.solve(&centres, &joints_at(0.0)).unwrap();
        let stiff = field.solve(&centres, &joints_at(1.0)).unwrap();
        let (soft_rel, stiff_rel) = (
            max(soft.relative_amplitudes()),
            max(stiff.relative_amplitudes()),
        );
        let roll = |raft: &Raft| {
            (0..64)
                .flat_map(|k| (0..20).map(move |i| (k, i)))
                .map(|(k, i)| raft.module(i, k as f64 * 0.8 / 64.0)[1].abs())
                .fold(0.0, f64::max)
        };
        let (soft_roll, stiff_roll) = (roll(&soft), roll(&stiff));
        println!("relative {soft_rel} -> {stiff_rel} m, roll {soft_roll} -> {stiff_roll} rad");
        assert!(
            soft_rel > 2.0 * stiff_rel,
            "relative {soft_rel} -> {stiff_rel} m"
        );
        assert!(
            soft_roll > stiff_roll,
            "roll {soft_roll} -> {stiff_roll} rad"
        );
    }

    #[test]
    fn the_time_series_has_the_frequency_models_amplitude() {
        let (centres, joints) = raft(0.3);
        let field = field();
        let raft = field.solve(&centres, &joints).unwrap();
        let structure = Structure::new(
            centres.clone(),
            Vec::new(),
            raft.joints.iter().map(|(_, line, _)| *line).collect(),
        )
        .unwrap();
        let model = Model::new(structure, field.params, field.stiffness(0.3).unwrap()).unwrap();
        let response = model.response(&field.wave).unwrap();
        for (peak, joint) in raft.relative_amplitudes().iter().zip(&response.joints) {
            assert!(
                (peak - joint.relative_m).abs() < 0.01 * joint.relative_m + 1e-9,
                "{peak} against {}",
                joint.relative_m
            );
        }
    }

    #[test]
    fn two_equal_hulls_alone_in_beam_seas_move_alike_and_a_rigid_pair_moves_as_one() {
        // Beam seas on two hulls side by side along the crest: symmetric loads, equal motion.
        let field = WaveField::new(1.0, 0.02, std::f64::consts::FRAC_PI_2).unwrap();
        let centres = [(0.0, 0.0), (0.481, 0.0)];
        let apart = field.solve(&centres, &[]).unwrap();
        for t in [0.0, 0.2, 0.5] {
            let (a, b) = (apart.module(0, t), apart.module(1, t));
            for d in 0..3 {
                assert!((a[d] - b[d]).abs() < 1e-9, "{a:?} {b:?}");
            }
        }
        // A stiff brick pair in head seas: the joint barely opens next to the hulls' heave.
        let field = WaveField::new(1.0, 0.02, 0.0).unwrap();
        let pair = [(0.0, 0.0), (0.24, 0.18)];
        let joint = DockedJoint {
            male: 0,
            female: 1,
            loop_index: 0,
            tension: 1.0,
        };
        let rigid = field.solve(&pair, &[joint]).unwrap();
        let heave = (0..32)
            .map(|k| rigid.module(0, k as f64 * 0.025)[0].abs())
            .fold(0.0, f64::max);
        let relative = rigid.relative_amplitudes()[0];
        assert!(
            relative < 0.2 * heave,
            "relative {relative} m, heave {heave} m"
        );
    }
}
