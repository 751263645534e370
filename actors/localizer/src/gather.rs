//! Lock-step fusion order: the cameras' frames grouped by capture time, handed on only once every
//! camera has answered that time, in camera order, so the filter sees the same detections in the
//! same order on every run.

use flotilla_model::Frame;

/// What one arriving frame completes.
#[derive(Debug, Clone, PartialEq)]
pub enum Gathered {
    /// Other cameras have yet to answer its capture time (or it is older than the last fused).
    Waiting,
    /// A frame of the capture time fused last: its round is being repeated.
    Repeat(f64),
    /// Every camera has answered `time_s`: fuse `frames` in this order, then publish at `time_s`.
    /// Captures left incomplete before it come first (a camera restarted and missed them).
    Complete {
        /// The capture time every camera has answered (s).
        time_s: f64,
        /// The frames to fuse, in order.
        frames: Vec<Frame>,
    },
}

/// Incomplete captures kept at most: a camera that stays dead must not grow the backlog without
/// bound (the oldest are dropped; the run is then not repeatable anyway).
const MAX_PENDING: usize = 64;

/// The frames of lock-step captures not yet complete, grouped by capture time.
#[derive(Debug, Clone)]
pub struct Gather {
    cameras: Vec<u32>,
    /// Incomplete captures by time, oldest first; one slot per camera.
    pending: Vec<(f64, Vec<Option<Frame>>)>,
    last_fused_s: f64,
}

impl Gather {
    /// Waits for one frame from each of `cameras` per capture time.
    pub fn new(cameras: Vec<u32>) -> Self {
        Self {
            cameras,
            pending: Vec::new(),
            last_fused_s: f64::NEG_INFINITY,
        }
    }

    /// Adds one camera's frame and says what it completes; frames of cameras not waited for are
    /// ignored.
    pub fn push(&mut self, frame: Frame) -> Gathered {
        let time_s = frame.capture_time_s;
        if time_s == self.last_fused_s {
            return Gathered::Repeat(time_s);
        }
        let Some(slot) = self.cameras.iter().position(|&c| c == frame.camera) else {
            return Gathered::Waiting;
        };
        if time_s.is_nan() || time_s < self.last_fused_s {
            return Gathered::Waiting;
        }
        let at = self.pending.partition_point(|(t, _)| *t < time_s);
        if self.pending.get(at).is_none_or(|(t, _)| *t != time_s) {
            self.pending
                .insert(at, (time_s, vec![None; self.cameras.len()]));
        }
        let frames = &mut self.pending[at].1;
        frames[slot] = Some(frame);
        if frames.iter().any(Option::is_none) {
            if self.pending.len() > MAX_PENDING {
                self.pending.remove(0);
            }
            return Gathered::Waiting;
        }
        self.last_fused_s = time_s;
        let frames = self
            .pending
            .drain(..=at)
            .flat_map(|(_, frames)| frames.into_iter().flatten())
            .collect();
        Gathered::Complete { time_s, frames }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(camera: u32, time_s: f64) -> Frame {
        Frame {
            camera,
            capture_time_s: time_s,
            detections: Vec::new(),
        }
    }

    fn order(gathered: Gathered) -> Vec<(u32, f64)> {
        match gathered {
            Gathered::Complete { frames, .. } => frames
                .iter()
                .map(|f| (f.camera, f.capture_time_s))
                .collect(),
            other => panic!("not complete: {other:?}"),
        }
    }

    #[test]
    fn a_capture_time_is_complete_once_every_camera_answered_and_comes_in_camera_order() {
        let mut gather = Gather::new(vec![0, 1, 2]);
        assert_eq!(gather.push(frame(2, 0.04)), Gathered::Waiting);
        assert_eq!(gather.push(frame(0, 0.04)), Gathered::Waiting);
        assert_eq!(
            gather.push(frame(7, 0.04)),
            Gathered::Waiting,
            "not a camera of the rig"
        );
        let complete = gather.push(frame(1, 0.04));
        assert_eq!(order(complete), [(0, 0.04), (1, 0.04), (2, 0.04)]);
        assert_eq!(gather.push(frame(1, 0.04)), Gathered::Repeat(0.04));
        assert_eq!(
            gather.push(frame(1, 0.0)),
            Gathered::Waiting,
            "older than fused"
        );
    }

    #[test]
    fn captures_left_incomplete_are_fused_before_a_later_complete_one() {
        let mut gather = Gather::new(vec![0, 1]);
        gather.push(frame(1, 0.08));
        gather.push(frame(0, 0.04));
        assert_eq!(
            order(gather.push(frame(0, 0.08))),
            [(0, 0.04), (0, 0.08), (1, 0.08)]
        );
    }
}
