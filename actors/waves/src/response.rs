//! What a structure does in a regular wave: each module's response amplitude operators and each
//! joint's relative motion and loads.
//!
//! RAOs are per metre of wave amplitude: heave in m/m, roll and pitch in rad/m (a module that
//! follows a long wave's slope has a pitch RAO of k cos(heading)). Joint loads and relative
//! motions are amplitudes in the given wave (its amplitude is half its height).

use serde::{Deserialize, Serialize};

use crate::connection::JointLoad;
use crate::excitation::Wave;
use crate::solve::{Model, Motions, SolveError};

/// One module's response amplitude operators.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModuleRao {
    /// Heave amplitude per wave amplitude (m/m).
    pub heave_rao: f64,
    /// Roll amplitude per wave amplitude (rad/m).
    pub roll_rao: f64,
    /// Pitch amplitude per wave amplitude (rad/m).
    pub pitch_rao: f64,
    /// Heave phase relative to the wave's crest at the structure's origin (rad).
    pub heave_phase_rad: f64,
}

/// The structure's response to one wave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Response {
    /// The wave solved for.
    pub wave: Wave,
    /// Deep-water wavelength (m).
    pub wavelength_m: f64,
    /// Per module, in the structure's order.
    pub modules: Vec<ModuleRao>,
    /// Per joint, in the structure's order, for the wave's amplitude.
    pub joints: Vec<JointLoad>,
}

impl Response {
    /// RAOs and loads from unit-amplitude `motions` of `model` in `wave`.
    pub fn from_motions(model: &Model, wave: Wave, motions: &Motions) -> Response {
        let amplitude = wave.amplitude_m();
        let modules = motions
            .iter()
            .map(|[z, roll, pitch]| ModuleRao {
                heave_rao: z.norm(),
                roll_rao: roll.norm(),
                pitch_rao: pitch.norm(),
                heave_phase_rad: z.arg(),
            })
            .collect();
        let joints = model
            .springs()
            .iter()
            .map(|springs| {
                let unit = springs.load(motions);
                JointLoad {
                    moment_nm: unit.moment_nm * amplitude,
                    twist_nm: unit.twist_nm * amplitude,
                    shear_n: unit.shear_n * amplitude,
                    relative_m: unit.relative_m * amplitude,
                    relative_roll_rad: unit.relative_roll_rad * amplitude,
                }
            })
            .collect();
        Response {
            wave,
            wavelength_m: wave.wavelength_m(),
            modules,
            joints,
        }
    }

    /// The largest joint figures: (bending moment, twist, shear, relative motion); zeros without
    /// joints.
    pub fn peaks(&self) -> JointLoad {
        let max = |f: fn(&JointLoad) -> f64| self.joints.iter().map(f).fold(0.0, f64::max);
        JointLoad {
            moment_nm: max(|j| j.moment_nm),
            twist_nm: max(|j| j.twist_nm),
            shear_n: max(|j| j.shear_n),
            relative_m: max(|j| j.relative_m),
            relative_roll_rad: max(|j| j.relative_roll_rad),
        }
    }

    /// The largest module RAOs (heave, roll, pitch).
    pub fn peak_raos(&self) -> [f64; 3] {
        let max = |f: fn(&ModuleRao) -> f64| self.modules.iter().map(f).fold(0.0, f64::max);
        [
            max(|m| m.heave_rao),
            max(|m| m.roll_rao),
            max(|m| m.pitch_rao),
        ]
    }
}

impl Model {
    /// The response to one wave.
    pub fn response(&self, wave: &Wave) -> Result<Response, SolveError> {
        let heading = wave.heading_deg.to_radians();
        let motions = self.motions(wave.omega(), &[heading])?;
        Ok(Response::from_motions(self, *wave, &motions[0]))
    }

    /// The responses to waves of `height_m` and `heading_deg` at each of `periods_s`, with one
    /// band storage for the sweep.
    pub fn sweep(
        &self,
        periods_s: &[f64],
        height_m: f64,
        heading_deg: f64,
    ) -> Result<Vec<Response>, SweepError> {
        let mut band = self.band_storage();
        periods_s
            .iter()
            .map(|&period| {
                let wave = Wave::new(period, height_m, heading_deg)?;
                let motions =
                    self.motions_with(&mut band, wave.omega(), &[heading_deg.to_radians()])?;
                Ok(Response::from_motions(self, wave, &motions[0]))
            })
            .collect()
    }
}

/// Why a sweep of periods failed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SweepError {
    /// A wave of the sweep is not valid.
    #[error(transparent)]
    Wave(#[from] crate::excitation::WaveError),
    /// A frequency of the sweep could not be solved.
    #[error(transparent)]
    Solve(#[from] SolveError),
}
