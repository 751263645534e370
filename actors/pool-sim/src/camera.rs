//! The camera actor: one overhead camera of the paper's rig, observing the pool's truth at its
//! own rate in pool time and publishing what it detects in its own frame.
//!
//! In lock step it answers every truth frame, with an empty frame when its rate skips that
//! instant, so the localizer knows when it has heard every camera; a repeated truth frame gets the
//! same frame again.

use flotilla_messages::fleet::{camera_topic, truth_topic, TruthFrame};
use flotilla_model::Twist2;
use flotilla_model::{paper_rig, CameraParams, Fiducial, Frame, FIDUCIAL_SIDE_M};
use flotilla_physics::GroundTruth;
use flotilla_physics::{camera::Camera, camera::CameraNoise, camera::Occlusion};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

use crate::args::parse_occlusion;
use crate::status::{camera_status_topic, CameraStatus};
use crate::wire;

/// Command-line arguments of the camera actor.
#[derive(Debug, Clone, clap::Args)]
pub struct CameraArgs {
    /// Which of the rig's four cameras (0 to 3, west to east).
    #[arg(long)]
    pub id: u32,
    /// Mount the camera off its calibration as in the paper (only camera 1 is off).
    #[arg(long)]
    pub calibration_error: bool,
    /// Seed of the camera's detection noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A shadow `centre_x,centre_y,width,height,from_s,to_s` (m, s of pool time) in which the
    /// camera detects nothing; repeat per shadow.
    #[arg(long = "occlusion", value_parser = parse_occlusion, allow_hyphen_values = true)]
    pub occlusions: Vec<Occlusion>,
    /// Answer every truth frame (lock-step simulation).
    #[arg(long)]
    pub lockstep: bool,
}

/// The camera actor: turns each truth frame into the camera's noisy detections in its own frame,
/// and reports what its occlusions hid.
pub struct CameraActor {
    camera: Camera,
    occlusions: Vec<Occlusion>,
    lockstep: bool,
    truth: EncodedSubscriber<TruthFrame>,
    frames: EncodedPublisher<Frame>,
    status: EncodedPublisher<CameraStatus>,
    /// The last frame sent, to answer a repeated truth frame with.
    last: Option<Frame>,
    occluded: u64,
    sent: u64,
}

/// Boats at `truth` in view of `params` but inside an occlusion active at `time_s`: the
/// detections the shadows take away from a frame taken then.
pub fn shadowed(
    params: &CameraParams,
    occlusions: &[Occlusion],
    time_s: f64,
    truth: &[GroundTruth],
) -> usize {
    let c = &params.coverage;
    let half = FIDUCIAL_SIDE_M / 2.0;
    truth
        .iter()
        .filter(|boat| {
            let (x, y) = (boat.pose.x, boat.pose.y);
            let in_view = x >= c.min_x + half
                && x <= c.max_x - half
                && y >= c.min_y + half
                && y <= c.max_y - half;
            in_view
                && occlusions
                    .iter()
                    .any(|o| time_s >= o.start_s && time_s < o.end_s && o.region.contains(x, y))
        })
        .count()
}

/// Every fiducial afloat in `truth`: the boats', and the passive modules' (which carry them too).
fn fiducials(truth: &TruthFrame) -> Vec<GroundTruth> {
    let modules = truth.modules.iter().enumerate().filter_map(|(k, &pose)| {
        let id = Fiducial::Module(u32::try_from(k).ok()?).id()?;
        Some(GroundTruth {
            boat: id,
            time_s: truth.time_s,
            pose,
            velocity: Twist2::default(),
        })
    });
    truth
        .boats
        .iter()
        .copied()
        .map(wire::ground_truth)
        .chain(modules)
        .collect()
}

impl CameraActor {
    /// Builds camera `args.id` of the paper's rig and opens its topics; fails for an id not in the
    /// rig.
    pub fn build(setup: &mut Setup<'_>, args: &CameraArgs) -> Result<Self, ActorError> {
        let params = paper_rig(args.calibration_error)
            .into_iter()
            .find(|p| p.id == args.id)
            .ok_or_else(|| {
                ActorError::failed(format!("no camera {} in the rig (0 to 3)", args.id))
            })?;
        let camera = Camera::new(
            params,
            CameraNoise::default(),
            args.occlusions.clone(),
            args.seed,
        )
        .map_err(|e| ActorError::caused(format!("camera {}", args.id), e))?;
        Ok(Self {
            camera,
            occlusions: args.occlusions.clone(),
            lockstep: args.lockstep,
            truth: setup.subscribe_encoded(&truth_topic())?,
            frames: setup.publish_encoded(&camera_topic(args.id))?,
            status: setup.publish_encoded(&camera_status_topic(args.id))?,
            last: None,
            occluded: 0,
            sent: 0,
        })
    }

    /// The frame that answers `truth`, if any.
    fn observe(&mut self, truth: &TruthFrame) -> Option<Frame> {
        let params = *self.camera.params();
        let capture_time_s = truth.time_s + params.clock_offset_s;
        if let Some(last) = &self.last {
            if capture_time_s <= last.capture_time_s {
                // A repeat of the round answered last, or an older one: the same answer or none.
                return (capture_time_s == last.capture_time_s).then(|| last.clone());
            }
        }
        let seen = fiducials(truth);
        let frame = match self.camera.observe(truth.time_s, &seen) {
            Some(frame) => {
                let lost = shadowed(&params, &self.occlusions, truth.time_s, &seen);
                if lost > 0 {
                    self.occluded += lost as u64;
                    let status = CameraStatus {
                        camera: params.id,
                        occluded: self.occluded,
                    };
                    if let Err(e) = self.status.send(&status) {
                        tracing::warn!(target: "flotilla::camera", error = %e, "status not sent");
                    }
                }
                frame
            }
            None if self.lockstep => Frame {
                camera: params.id,
                capture_time_s,
                detections: Vec::new(),
            },
            None => return None,
        };
        if self.lockstep {
            self.last = Some(frame.clone());
        }
        Some(frame)
    }
}

impl Actor for CameraActor {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        while let Some(truth) = self.truth.next()? {
            let Some(frame) = self.observe(&truth) else {
                continue;
            };
            match self.frames.send(&frame) {
                Ok(()) => self.sent += 1,
                Err(e) => tracing::warn!(target: "flotilla::camera", error = %e, "frame not sent"),
            }
            if self.sent % 500 == 1 {
                tracing::info!(target: "flotilla::camera", camera = frame.camera, time_s = frame.capture_time_s, detections = frame.detections.len(), occluded = self.occluded, "observing");
            }
        }
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use flotilla_model::{Pose2, Rect};

    use super::*;

    fn boat_at(boat: u32, x: f64, y: f64) -> GroundTruth {
        GroundTruth {
            boat,
            time_s: 0.0,
            pose: Pose2::new(x, y, 0.0),
            velocity: Twist2::default(),
        }
    }

    #[test]
    fn a_shadow_takes_the_boats_in_view_inside_it_while_it_lasts_and_the_camera_sees_none_of_them()
    {
        let params = paper_rig(false)[1];
        let shadow = Occlusion {
            region: Rect::centred(-1.5, 0.0, 1.0, 1.0),
            start_s: 1.0,
            end_s: 2.0,
        };
        // Boat 0 in the shadow, boat 1 in view beside it, boat 2 in the shadow's rectangle
        // extended but out of this camera's view.
        let mut truth = vec![boat_at(0, -1.5, 0.2), boat_at(1, -0.5, 0.0)];
        assert_eq!(shadowed(&params, &[shadow], 0.5, &truth), 0);
        assert_eq!(shadowed(&params, &[shadow], 1.5, &truth), 1);
        assert_eq!(shadowed(&params, &[shadow], 2.0, &truth), 0);
        truth.push(boat_at(2, -5.0, 0.0));
        let wide = Occlusion {
            region: Rect::centred(-3.0, 0.0, 6.0, 1.0),
            ..shadow
        };
        assert_eq!(shadowed(&params, &[wide], 1.5, &truth), 2);

        let mut camera = Camera::new(params, CameraNoise::default(), vec![shadow], 2).unwrap();
        let seen: Vec<u32> = (100..200)
            .filter_map(|k| camera.observe(k as f64 * 0.01, &truth))
            .flat_map(|f| f.detections)
            .map(|d| d.boat)
            .collect();
        assert!(!seen.contains(&0) && seen.contains(&1), "{seen:?}");
    }

    #[test]
    fn passive_modules_wear_fiducials_the_camera_detects_by_their_own_ids() {
        let frame = TruthFrame {
            time_s: 0.0,
            boats: vec![wire::boat_truth(boat_at(0, -1.5, 0.2))],
            events: Vec::new(),
            modules: vec![Pose2::new(-1.0, 0.0, 0.0), Pose2::new(-0.5, 0.0, 0.0)],
        };
        let seen = fiducials(&frame);
        let ids: Vec<u32> = seen.iter().map(|g| g.boat).collect();
        assert_eq!(ids, [0, Fiducial::MODULE_BASE, Fiducial::MODULE_BASE + 1]);
        assert_eq!(Fiducial::from_id(ids[2]), Fiducial::Module(1));
        assert_eq!(Fiducial::from_id(0), Fiducial::Boat(0));
        let mut camera =
            Camera::new(paper_rig(false)[1], CameraNoise::default(), vec![], 2).unwrap();
        let detected: Vec<u32> = (0..50)
            .filter_map(|k| camera.observe(k as f64 * 0.01, &seen))
            .flat_map(|f| f.detections)
            .map(|d| d.boat)
            .collect();
        assert!(
            detected.contains(&(Fiducial::MODULE_BASE + 1)),
            "{detected:?}"
        );
    }
}
