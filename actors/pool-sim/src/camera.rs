//! The camera actor: one overhead camera of the paper's rig, observing the pool's truth at its
//! own rate in pool time and publishing what it detects in its own frame.

use flotilla_messages::fleet::{camera_topic, truth_topic, TruthFrame};
use flotilla_physics::camera::{paper_rig, Camera, CameraNoise, Frame};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

#[derive(Debug, Clone, clap::Args)]
pub struct CameraArgs {
    /// Which of the rig's four cameras (0 to 3, west to east).
    #[arg(long)]
    pub id: u32,
    /// Mount the camera off its calibration as in the paper (only camera 1 is off).
    #[arg(long)]
    pub calibration_error: bool,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub struct CameraActor {
    camera: Camera,
    truth: EncodedSubscriber<TruthFrame>,
    frames: EncodedPublisher<Frame>,
    sent: u64,
}

impl CameraActor {
    pub fn build(setup: &mut Setup<'_>, args: &CameraArgs) -> Result<Self, ActorError> {
        let params = paper_rig(args.calibration_error)
            .into_iter()
            .find(|p| p.id == args.id)
            .ok_or_else(|| {
                ActorError::failed(format!("no camera {} in the rig (0 to 3)", args.id))
            })?;
        let camera = Camera::new(params, CameraNoise::default(), Vec::new(), args.seed)
            .map_err(|e| ActorError::failed(format!("camera {}: {e}", args.id)))?;
        Ok(Self {
            camera,
            truth: setup.subscribe_encoded(&truth_topic())?,
            frames: setup.publish_encoded(&camera_topic(args.id))?,
            sent: 0,
        })
    }
}

impl Actor for CameraActor {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        while let Some(truth) = self.truth.next().map_err(ActorError::failed)? {
            let Some(frame) = self.camera.observe(truth.time_s, &truth.boats) else {
                continue;
            };
            match self.frames.send(&frame) {
                Ok(()) => self.sent += 1,
                Err(e) => tracing::warn!(target: "flotilla::camera", error = %e, "frame not sent"),
            }
            if self.sent % 500 == 1 {
                tracing::info!(target: "flotilla::camera", camera = frame.camera, time_s = frame.capture_time_s, detections = frame.detections.len(), "observing");
            }
        }
        Ok(Flow::Continue)
    }
}
