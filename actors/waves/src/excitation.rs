//! Regular waves and the Froude-Krylov forces they put on a module.
//!
//! Deep water, linear: `omega^2 = g k`; the complex elevation is `a exp(-i (kx x + ky y))` with
//! time factor `exp(i omega t)`, `kx = k cos(heading)`, `ky = k sin(heading)`; heading 0 travels
//! east (along the modules' length), 90 degrees north. The force is the incident wave's pressure
//! `rho g a exp(-k T)` integrated over the module's flat bottom at draft T (Froude-Krylov);
//! diffraction is left out, which is the long-wave approximation (waves much longer than a
//! module's width and draft).

use nalgebra::Complex;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::module::{ModuleParams, GRAVITY};

/// Longest period accepted (s): far beyond any sea state at either scale.
pub const MAX_PERIOD_S: f64 = 1000.0;
/// Highest wave accepted (m): the linear model is meaningless long before this.
pub const MAX_HEIGHT_M: f64 = 100.0;

/// A regular wave.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wave {
    /// Period (s).
    pub period_s: f64,
    /// Crest-to-trough height (m); the amplitude is half of it.
    pub height_m: f64,
    /// Direction of travel (degrees, counter-clockwise from east).
    pub heading_deg: f64,
}

/// Why a wave was rejected.
#[derive(Debug, Error, PartialEq)]
pub enum WaveError {
    /// The wave period is not finite or outside its range (s).
    #[error("wave period {0} s must be finite and in (0, {MAX_PERIOD_S}]")]
    BadPeriod(f64),
    /// The wave height is not finite or outside its range (m).
    #[error("wave height {0} m must be finite and in (0, {MAX_HEIGHT_M}]")]
    BadHeight(f64),
    /// The wave heading is not finite or outside [-360, 360] (degrees).
    #[error("wave heading {0} degrees must be finite and in [-360, 360]")]
    BadHeading(f64),
    /// The wavelength is not finite and positive (m).
    #[error("wavelength {0} m must be finite and positive")]
    BadWavelength(f64),
}

impl Wave {
    /// A checked wave.
    pub fn new(period_s: f64, height_m: f64, heading_deg: f64) -> Result<Wave, WaveError> {
        if !(period_s.is_finite() && period_s > 0.0 && period_s <= MAX_PERIOD_S) {
            return Err(WaveError::BadPeriod(period_s));
        }
        if !(height_m.is_finite() && height_m > 0.0 && height_m <= MAX_HEIGHT_M) {
            return Err(WaveError::BadHeight(height_m));
        }
        if !(heading_deg.is_finite() && heading_deg.abs() <= 360.0) {
            return Err(WaveError::BadHeading(heading_deg));
        }
        Ok(Wave {
            period_s,
            height_m,
            heading_deg,
        })
    }

    /// Angular frequency (rad/s).
    pub fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.period_s
    }

    /// Amplitude (m).
    pub fn amplitude_m(&self) -> f64 {
        self.height_m / 2.0
    }

    /// Deep-water wavenumber (rad/m).
    pub fn wavenumber(&self) -> f64 {
        wavenumber(self.omega())
    }

    /// Wavelength (m).
    pub fn wavelength_m(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.wavenumber()
    }
}

/// Deep-water wavenumber of angular frequency `omega`: `k = omega^2 / g`.
pub fn wavenumber(omega: f64) -> f64 {
    omega * omega / GRAVITY
}

/// Deep-water period (s) of a wavelength (m), checked.
pub fn period_of_wavelength(wavelength_m: f64) -> Result<f64, WaveError> {
    if !(wavelength_m.is_finite() && wavelength_m > 0.0) {
        return Err(WaveError::BadWavelength(wavelength_m));
    }
    Ok((2.0 * std::f64::consts::PI * wavelength_m / GRAVITY).sqrt())
}

/// Froude-Krylov force and moments (heave N, roll N m, pitch N m) per metre of wave amplitude
/// on a module centred at (x, y), for wavenumber `k` and heading `heading_rad`.
pub fn froude_krylov(
    module: &ModuleParams,
    k: f64,
    heading_rad: f64,
    x: f64,
    y: f64,
) -> [Complex<f64>; 3] {
    let (kx, ky) = (k * heading_rad.cos(), k * heading_rad.sin());
    let (l, b) = (module.length_m, module.width_m);
    let pressure = module.water_density * GRAVITY * (-k * module.draft_m()).exp();
    let phase = Complex::from_polar(pressure, -(kx * x + ky * y));
    let (sx, sy) = (sinc(kx * l / 2.0), sinc(ky * b / 2.0));
    [
        phase * (l * b * sx * sy),
        phase * first_moment(ky, b / 2.0) * (l * sx),
        -phase * first_moment(kx, l / 2.0) * (b * sy),
    ]
}

/// sin(u) / u, 1 at 0.
fn sinc(u: f64) -> f64 {
    if u.abs() < 1e-4 {
        1.0 - u * u / 6.0
    } else {
        u.sin() / u
    }
}

/// `integral over [-c, c] of s exp(-i kappa s) ds`
/// `= -2i (sin(kappa c) / kappa^2 - c cos(kappa c) / kappa)`.
fn first_moment(kappa: f64, c: f64) -> Complex<f64> {
    let u = kappa * c;
    let real = if u.abs() < 1e-3 {
        // Series: kappa c^3 / 3 - kappa^3 c^5 / 30.
        kappa * c.powi(3) / 3.0 - kappa.powi(3) * c.powi(5) / 30.0
    } else {
        (u.sin() - u * u.cos()) / (kappa * kappa)
    };
    Complex::new(0.0, -2.0 * real)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scale::Scale;

    #[test]
    fn an_88_metre_wave_has_a_seven_and_a_half_second_period() {
        let period = period_of_wavelength(88.0).unwrap();
        assert!((period - 7.51).abs() < 0.01, "{period}");
        let wave = Wave::new(period, 1.25, 0.0).unwrap();
        assert!((wave.wavenumber() - 0.0714).abs() < 1e-4);
        assert!((wave.wavelength_m() - 88.0).abs() < 1e-9);
    }

    #[test]
    fn bad_waves_are_rejected_with_their_range() {
        assert_eq!(
            Wave::new(0.0, 1.0, 0.0).unwrap_err(),
            WaveError::BadPeriod(0.0)
        );
        assert!(Wave::new(1.0, f64::NAN, 0.0).is_err());
        assert!(Wave::new(1.0, 1.0, 400.0)
            .unwrap_err()
            .to_string()
            .contains("[-360, 360]"));
        assert!(period_of_wavelength(-1.0).is_err());
    }

    #[test]
    fn the_first_moment_matches_numerical_quadrature() {
        for &(kappa, c) in &[(0.3, 1.2), (5e-5, 2.0), (8.0, 0.24)] {
            let n = 20_000;
            let h = 2.0 * c / n as f64;
            let numeric: Complex<f64> = (0..n)
                .map(|i| {
                    let s = -c + (i as f64 + 0.5) * h;
                    Complex::from_polar(s * h, -kappa * s)
                })
                .sum();
            let exact = first_moment(kappa, c);
            assert!(
                (numeric - exact).norm() < 1e-6 * (1.0 + exact.norm()),
                "{kappa}"
            );
        }
    }

    #[test]
    fn long_waves_lift_a_module_by_its_waterplane_and_tilt_it_by_the_slope() {
        let module = Scale::Pool.module();
        let k = 1e-3;
        let [heave, roll, pitch] = froude_krylov(&module, k, 0.0, 0.0, 0.0);
        let rho_g = module.water_density * GRAVITY;
        let waterplane = module.length_m * module.width_m;
        assert!((heave.re / (rho_g * waterplane) - 1.0).abs() < 1e-3);
        assert!(roll.norm() < 1e-12, "head seas do not roll");
        // Pitch moment: i k C55' with C55' = rho g B L^3 / 12.
        let c55 = rho_g * module.width_m * module.length_m.powi(3) / 12.0;
        assert!((pitch.im / (k * c55) - 1.0).abs() < 1e-3, "{pitch}");
    }
}
