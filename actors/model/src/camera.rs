//! What the overhead cameras (paper VI-B) are and what they report: each camera's coverage,
//! calibration and rate, the fiducials modules wear, and the detections of one image. The
//! simulated camera that produces them lives in the simulator.

use std::f64::consts::{FRAC_PI_2, PI};

use serde::{Deserialize, Serialize};

use crate::geometry::{Pose2, Rect};

/// Side of the square fiducial on each module (m).
pub const FIDUCIAL_SIDE_M: f64 = 0.145;

/// One overhead camera: what it sees, where it is mounted, how often it captures and its clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraParams {
    /// The camera's id.
    pub id: u32,
    /// The part of the world the camera sees.
    pub coverage: Rect,
    /// Its local frame in the world, as calibrated.
    pub calibration: Pose2,
    /// Where it really is relative to its calibration.
    pub calibration_error: Pose2,
    /// Frames per second (Hz).
    pub rate_hz: f64,
    /// The camera host's clock minus pool time (s): frames are stamped in the host's time.
    pub clock_offset_s: f64,
}

/// What wears a fiducial: a boat (its id is the boat's) or a passive module recycled into the
/// structure (module `k` wears [`Fiducial::MODULE_BASE`]` + k`), so the localizer tracks both
/// alike and its consumers tell them apart by id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Fiducial {
    /// A motile boat, by boat id.
    Boat(u32),
    /// A passive module, by module id.
    Module(u32),
}

impl Fiducial {
    /// The first passive module's fiducial id: far above any fleet's boat ids.
    pub const MODULE_BASE: u32 = 1 << 20;

    /// What wears fiducial `id`.
    pub fn from_id(id: u32) -> Fiducial {
        match id.checked_sub(Self::MODULE_BASE) {
            Some(module) => Fiducial::Module(module),
            None => Fiducial::Boat(id),
        }
    }

    /// The id this fiducial is detected by; `None` for a boat or module id out of its range.
    pub fn id(self) -> Option<u32> {
        match self {
            Fiducial::Boat(boat) => (boat < Self::MODULE_BASE).then_some(boat),
            Fiducial::Module(module) => module.checked_add(Self::MODULE_BASE),
        }
    }
}

/// One fiducial detected by one camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// The camera that made it.
    pub camera: u32,
    /// The fiducial's id (see [`Fiducial`]): a boat's id, or a passive module's.
    pub boat: u32,
    /// Capture time in the camera host's clock (s).
    pub capture_time_s: f64,
    /// The fiducial's centre and heading in the camera's local frame.
    pub pose: Pose2,
}

/// Everything one camera detected in one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// The camera that made it.
    pub camera: u32,
    /// Capture time in the camera host's clock (s).
    pub capture_time_s: f64,
    /// Every fiducial detected.
    pub detections: Vec<Detection>,
}

/// The paper's four cameras over the 12.8 m x 3.7 m workspace centred at the origin: 3.6 m wide
/// views overlapping by 0.4 m about the boundaries at x = -3, 0 and 3 m, mounted at different
/// headings, at 22 to 30 Hz. With `calibration_error`, camera 1 (x from -3.2 to 0.2 m) is off its
/// calibration by 4 cm, -3 cm and 0.5 degrees, giving jumps at -3 m and 0 m but not at 3 m.
pub fn paper_rig(calibration_error: bool) -> Vec<CameraParams> {
    let spans = [(-6.4, -2.8), (-3.2, 0.2), (-0.2, 3.2), (2.8, 6.4)];
    let headings = [0.0, FRAC_PI_2, PI, -FRAC_PI_2];
    let rates = [22.0, 25.0, 28.0, 30.0];
    (0..4)
        .map(|k| {
            let (lo, hi) = spans[k];
            let error = if calibration_error && k == 1 {
                Pose2::new(0.04, -0.03, 0.5f64.to_radians())
            } else {
                Pose2::default()
            };
            CameraParams {
                id: k as u32,
                coverage: Rect {
                    min_x: lo,
                    min_y: -1.85,
                    max_x: hi,
                    max_y: 1.85,
                },
                calibration: Pose2::new((lo + hi) / 2.0, 0.0, headings[k]),
                calibration_error: error,
                rate_hz: rates[k],
                clock_offset_s: 0.0,
            }
        })
        .collect()
}
