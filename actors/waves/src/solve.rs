//! The structure's equations of motion in the frequency domain, solved for complex amplitudes.
//!
//! For each angular frequency omega:
//! `Z(omega) q = F`, `Z = -omega^2 (M + A) + i omega B + C + K_c (1 + i eta)`, with M, A, B, C the
//! modules' diagonal mass, added mass, damping and hydrostatic stiffness, K_c the joints' springs
//! (see `connection`) and F the Froude-Krylov excitation per metre of wave amplitude. Z is
//! block-sparse (3 x 3 blocks, one per module and one per pair of joined modules); numbered by
//! `ordering`, it is a band of half-width `3 (b + 1) - 1` for a module bandwidth b, factorised
//! once per frequency by `band` and solved for every heading as a right-hand side. A dense LU
//! (nalgebra) of the same matrix is kept as the reference the benchmark compares with.

use nalgebra::{Complex, DMatrix, DVector};
use thiserror::Error;

use crate::band::{BandError, BandMatrix};
use crate::bumper::JointStiffness;
use crate::connection::JointSprings;
use crate::excitation::{froude_krylov, wavenumber};
use crate::module::{ModuleError, ModuleMatrices, ModuleParams};
use crate::ordering::{band_ordering, Ordering};
use crate::structure::Structure;

type C = Complex<f64>;

/// Complex heave (m), roll (rad) and pitch (rad) of every module, per metre of wave amplitude.
pub type Motions = Vec<[C; 3]>;

/// Why a model could not be built.
#[derive(Debug, Error, PartialEq)]
pub enum ModelError {
    /// The module parameters are not valid.
    #[error("module parameters: {0}")]
    Module(#[from] ModuleError),
    /// A joint stiffness is not finite or is negative.
    #[error("joint stiffness {name} is {value}; it must be finite and not negative")]
    BadStiffness {
        /// The stiffness at fault.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The per-joint stiffnesses do not match the structure's joints.
    #[error("{given} joint stiffnesses given for {joints} joints")]
    JointCount {
        /// Joints in the structure.
        joints: usize,
        /// Stiffnesses given.
        given: usize,
    },
}

/// Why a frequency could not be solved.
#[derive(Debug, Error, PartialEq)]
pub enum SolveError {
    /// The angular frequency is not finite and positive (rad/s).
    #[error("angular frequency {0} rad/s must be finite and positive")]
    BadFrequency(f64),
    /// The wave heading is not finite (rad).
    #[error("heading {0} rad is not finite")]
    BadHeading(f64),
    /// The band solver failed at a frequency.
    #[error("at {omega} rad/s: {source}")]
    Band {
        /// The angular frequency (rad/s).
        omega: f64,
        /// Why the band solver failed.
        source: BandError,
    },
    /// The dense system is singular at a frequency.
    #[error("at {omega} rad/s the dense system is singular")]
    DenseSingular {
        /// The angular frequency (rad/s).
        omega: f64,
    },
}

/// A structure of identical modules with identical joints, ready to solve at any frequency.
#[derive(Clone, Debug)]
pub struct Model {
    params: ModuleParams,
    matrices: ModuleMatrices,
    structure: Structure,
    springs: Vec<JointSprings>,
    ordering: Ordering,
}

impl Model {
    /// Builds the matrices of `structure` made of `params` modules joined with `stiffness`.
    pub fn new(
        structure: Structure,
        params: ModuleParams,
        stiffness: JointStiffness,
    ) -> Result<Model, ModelError> {
        let each = vec![stiffness; structure.joints().len()];
        Model::with_joints(structure, params, &each)
    }

    /// Builds the matrices of `structure` with each joint's own stiffness (`stiffness[j]` for
    /// the structure's joint `j`), as when every connector's winch holds its own pretension.
    pub fn with_joints(
        structure: Structure,
        params: ModuleParams,
        stiffness: &[JointStiffness],
    ) -> Result<Model, ModelError> {
        params.validate()?;
        if stiffness.len() != structure.joints().len() {
            return Err(ModelError::JointCount {
                joints: structure.joints().len(),
                given: stiffness.len(),
            });
        }
        for joint in stiffness {
            for (name, value) in [
                ("roll_per_m", joint.roll_per_m),
                ("shear_per_m", joint.shear_per_m),
                ("loss_factor", joint.loss_factor),
            ] {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(ModelError::BadStiffness { name, value });
                }
            }
        }
        let fixed = structure.fixed_centres().to_vec();
        let springs: Vec<JointSprings> = structure
            .joints()
            .iter()
            .zip(stiffness)
            .map(|(joint, k)| JointSprings::new(joint, k, structure.centres(), |i| fixed[i]))
            .collect();
        let edges: Vec<(usize, usize)> = springs
            .iter()
            .filter_map(|s| match s.modules {
                [Some(a), Some(b)] => Some((a, b)),
                _ => None,
            })
            .collect();
        let ordering = band_ordering(structure.modules(), &edges);
        tracing::debug!(
            modules = structure.modules(),
            joints = springs.len(),
            bandwidth = ordering.bandwidth,
            "wave model built"
        );
        Ok(Model {
            matrices: params.matrices(),
            params,
            structure,
            springs,
            ordering,
        })
    }

    /// The module parameters.
    pub fn params(&self) -> &ModuleParams {
        &self.params
    }

    /// One module's matrices.
    pub fn module_matrices(&self) -> &ModuleMatrices {
        &self.matrices
    }

    /// The structure.
    pub fn structure(&self) -> &Structure {
        &self.structure
    }

    /// The joints' springs, in the structure's joint order.
    pub fn springs(&self) -> &[JointSprings] {
        &self.springs
    }

    /// Band half-width of Z in unknowns.
    pub fn band_half_width(&self) -> usize {
        3 * (self.ordering.bandwidth + 1) - 1
    }

    /// Number of unknowns (three per module).
    pub fn unknowns(&self) -> usize {
        3 * self.structure.modules()
    }

    /// Excitation per metre of amplitude, in the band numbering.
    fn excitation(&self, omega: f64, heading_rad: f64) -> Vec<C> {
        let k = wavenumber(omega);
        let mut f = vec![C::new(0.0, 0.0); self.unknowns()];
        for (module, &(x, y)) in self.structure.centres().iter().enumerate() {
            let forces = froude_krylov(&self.params, k, heading_rad, x, y);
            let base = 3 * self.ordering.position[module];
            f[base..base + 3].copy_from_slice(&forces);
        }
        f
    }

    /// Calls `add(row, col, value)` for every entry of Z(omega), in the band numbering.
    fn for_each_entry(&self, omega: f64, mut add: impl FnMut(usize, usize, C)) {
        let m = &self.matrices;
        for module in 0..self.structure.modules() {
            let base = 3 * self.ordering.position[module];
            for d in 0..3 {
                let value = C::new(
                    m.hydrostatic[d] - omega * omega * (m.mass[d] + m.added_mass[d]),
                    omega * m.damping[d],
                );
                add(base + d, base + d, value);
            }
        }
        for springs in &self.springs {
            let spring = C::new(1.0, springs.loss_factor);
            let dof = |a: usize| {
                springs.modules[a / 3].map(|module| 3 * self.ordering.position[module] + a % 3)
            };
            for a in 0..6 {
                let Some(row) = dof(a) else { continue };
                for b in 0..6 {
                    let Some(col) = dof(b) else { continue };
                    if springs.stiffness[a][b] != 0.0 {
                        add(row, col, spring * springs.stiffness[a][b]);
                    }
                }
            }
        }
    }

    fn check(omega: f64, headings_rad: &[f64]) -> Result<(), SolveError> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(SolveError::BadFrequency(omega));
        }
        if let Some(&bad) = headings_rad.iter().find(|h| !h.is_finite()) {
            return Err(SolveError::BadHeading(bad));
        }
        Ok(())
    }

    fn unpermute(&self, x: &[C]) -> Motions {
        (0..self.structure.modules())
            .map(|module| {
                let base = 3 * self.ordering.position[module];
                [x[base], x[base + 1], x[base + 2]]
            })
            .collect()
    }

    /// Module motions per metre of amplitude at `omega` for each heading (band solver).
    pub fn motions(&self, omega: f64, headings_rad: &[f64]) -> Result<Vec<Motions>, SolveError> {
        let mut band = BandMatrix::zeros(
            self.unknowns(),
            self.band_half_width(),
            self.band_half_width(),
        );
        self.motions_with(&mut band, omega, headings_rad)
    }

    /// As [`Model::motions`], reusing `band`'s storage (from [`Model::band_storage`]).
    pub fn motions_with(
        &self,
        band: &mut BandMatrix,
        omega: f64,
        headings_rad: &[f64],
    ) -> Result<Vec<Motions>, SolveError> {
        Self::check(omega, headings_rad)?;
        band.clear();
        let mut outside = None;
        self.for_each_entry(omega, |row, col, value| {
            if let Err(error) = band.add(row, col, value) {
                outside.get_or_insert(error);
            }
        });
        let wrap = |source| SolveError::Band { omega, source };
        if let Some(error) = outside {
            return Err(wrap(error));
        }
        band.factorise().map_err(wrap)?;
        headings_rad
            .iter()
            .map(|&heading| {
                let mut x = self.excitation(omega, heading);
                band.solve_in_place(&mut x).map_err(wrap)?;
                Ok(self.unpermute(&x))
            })
            .collect()
    }

    /// Storage for [`Model::motions_with`], allocated once for a sweep of frequencies.
    pub fn band_storage(&self) -> BandMatrix {
        BandMatrix::zeros(
            self.unknowns(),
            self.band_half_width(),
            self.band_half_width(),
        )
    }

    /// The same motions from a dense LU of Z (the reference; `n^3` work).
    pub fn motions_dense(
        &self,
        omega: f64,
        headings_rad: &[f64],
    ) -> Result<Vec<Motions>, SolveError> {
        Self::check(omega, headings_rad)?;
        let n = self.unknowns();
        let mut z = DMatrix::from_element(n, n, C::new(0.0, 0.0));
        self.for_each_entry(omega, |row, col, value| z[(row, col)] += value);
        let lu = z.lu();
        headings_rad
            .iter()
            .map(|&heading| {
                let f = DVector::from_vec(self.excitation(omega, heading));
                let x = lu.solve(&f).ok_or(SolveError::DenseSingular { omega })?;
                Ok(self.unpermute(x.as_slice()))
            })
            .collect()
    }
}
