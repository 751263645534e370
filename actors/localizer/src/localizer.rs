//! The localizer actor: fuses the four cameras' detections per boat and publishes every boat's
//! world pose at the camera rate, stamped with the latest capture time it has seen.
//!
//! In lock step it fuses a capture time only once all four cameras have answered it (see
//! [`crate::gather`]) and publishes one batch per capture time, again when the round repeats.

use flotilla_estimation::{Calibration, Localizer, LocalizerConfig};
use flotilla_messages::fleet::{camera_topic, poses_topic, PoseBatch};
use flotilla_model::{paper_rig, Frame};
use flotilla_runtime::{Actor, ActorError, Context, Flow, Setup, Wake};
use flotilla_transports::{EncodedPublisher, EncodedSubscriber};

use crate::gather::{Gather, Gathered};

/// Command-line arguments of the localizer actor.
#[derive(Debug, Clone, clap::Args)]
pub struct LocalizerArgs {
    /// Pose batches per simulated second.
    #[arg(long, default_value_t = 25.0, value_parser = flotilla_runtime::numbers::rate_hz)]
    pub rate_hz: f64,
    /// Run the paper's ad hoc low-pass filter instead of the Kalman filter.
    #[arg(long)]
    pub low_pass: bool,
    /// One batch per truth frame, from every camera's frame of it (lock-step simulation).
    #[arg(long)]
    pub lockstep: bool,
}

/// The localizer actor: fuses every camera's detections into every boat's world pose and publishes
/// them as pose batches.
pub struct LocalizerActor {
    localizer: Localizer,
    cameras: Vec<EncodedSubscriber<Frame>>,
    poses: EncodedPublisher<PoseBatch>,
    period_s: f64,
    latest_capture_s: f64,
    last_batch_s: f64,
    batches: u64,
    lockstep: Option<Rounds>,
}

/// In lock step: the frames waiting for their capture time to complete, and the last batch, to
/// send again when its round repeats.
struct Rounds {
    gather: Gather,
    last: Option<PoseBatch>,
}

/// The rig's calibration as the localizer knows it (the cameras' real mounts may be off it).
pub fn rig_calibration() -> Calibration {
    // The rig's ids are distinct and its poses finite, so this cannot fail.
    Calibration::new(paper_rig(false).into_iter().map(|p| (p.id, p.calibration)))
        .unwrap_or_default()
}

impl LocalizerActor {
    /// Subscribes to every camera of the rig and opens the poses topic; fails if `args.rate_hz` is
    /// not positive.
    pub fn build(setup: &mut Setup<'_>, args: &LocalizerArgs) -> Result<Self, ActorError> {
        if !(args.rate_hz.is_finite() && args.rate_hz > 0.0) {
            return Err(ActorError::failed(format!(
                "--rate-hz {} must be positive",
                args.rate_hz
            )));
        }
        let config = if args.low_pass {
            LocalizerConfig::low_pass()
        } else {
            LocalizerConfig::default()
        };
        let localizer = Localizer::new(rig_calibration(), config)
            .map_err(|e| ActorError::caused("cannot make the localizer", e))?;
        let mut cameras = Vec::new();
        let rig: Vec<u32> = paper_rig(false).iter().map(|p| p.id).collect();
        for &camera in &rig {
            cameras.push(setup.subscribe_encoded(&camera_topic(camera))?);
        }
        Ok(Self {
            localizer,
            cameras,
            poses: setup.publish_encoded(&poses_topic())?,
            period_s: 1.0 / args.rate_hz,
            latest_capture_s: f64::NEG_INFINITY,
            last_batch_s: f64::NEG_INFINITY,
            batches: 0,
            lockstep: args.lockstep.then(|| Rounds {
                gather: Gather::new(rig),
                last: None,
            }),
        })
    }

    fn ingest(&mut self, frame: &Frame) {
        self.latest_capture_s = self.latest_capture_s.max(frame.capture_time_s);
        for detection in &frame.detections {
            if let Err(e) = self.localizer.ingest(detection) {
                tracing::warn!(target: "flotilla::localizer", error = %e, "detection dropped");
            }
        }
    }
}

impl LocalizerActor {
    fn publish(&mut self, batch: &PoseBatch) {
        if let Err(e) = self.poses.send(batch) {
            tracing::warn!(target: "flotilla::localizer", error = %e, "pose batch not sent");
        }
        self.batches += 1;
        if self.batches % 250 == 1 {
            let stats = self.localizer.stats();
            tracing::info!(
                target: "flotilla::localizer",
                time_s = batch.time_s,
                boats = batch.poses.len(),
                accepted = stats.accepted,
                rejected = stats.rejected,
                too_old = stats.too_old,
                "localizing"
            );
        }
    }

    /// Paced running: every camera's frames as they come, a batch at the rate.
    fn free_running(&mut self) -> Result<(), ActorError> {
        for k in 0..self.cameras.len() {
            while let Some(frame) = self.cameras[k].next()? {
                self.ingest(&frame);
            }
        }
        if self.latest_capture_s - self.last_batch_s < self.period_s {
            return Ok(());
        }
        self.last_batch_s = self.latest_capture_s;
        let batch = PoseBatch {
            time_s: self.latest_capture_s,
            poses: self.localizer.poses_at(self.latest_capture_s),
        };
        self.publish(&batch);
        Ok(())
    }

    fn lockstep(&mut self) -> Result<(), ActorError> {
        for k in 0..self.cameras.len() {
            while let Some(frame) = self.cameras[k].next()? {
                let Some(rounds) = self.lockstep.as_mut() else {
                    return Ok(());
                };
                let batch = match rounds.gather.push(frame) {
                    Gathered::Waiting => continue,
                    Gathered::Repeat(time_s) => {
                        match rounds.last.as_ref().filter(|b| b.time_s == time_s) {
                            Some(batch) => batch.clone(),
                            None => continue,
                        }
                    }
                    Gathered::Complete { time_s, frames } => {
                        for frame in &frames {
                            self.ingest(frame);
                        }
                        let batch = PoseBatch {
                            time_s,
                            poses: self.localizer.poses_at(time_s),
                        };
                        if let Some(rounds) = self.lockstep.as_mut() {
                            rounds.last = Some(batch.clone());
                        }
                        batch
                    }
                };
                self.publish(&batch);
            }
        }
        Ok(())
    }
}

impl Actor for LocalizerActor {
    fn on_wake(&mut self, _ctx: &mut Context<'_>, _wake: Wake) -> Result<Flow, ActorError> {
        if self.lockstep.is_some() {
            self.lockstep()?;
        } else {
            self.free_running()?;
        }
        Ok(Flow::Continue)
    }
}
