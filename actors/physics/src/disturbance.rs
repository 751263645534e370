//! Disturbances in the pool: a constant current, wind gusts and small waves, all from one seed.
//!
//! - The current is a water velocity; hull drag acts on the velocity relative to the water, so a
//!   current drifts an idle hull at its speed.
//! - Gusts (wind from overhead aircraft) are a force field uniform over the pool whose vector is an
//!   Ornstein-Uhlenbeck process: a mean, a standard deviation and a correlation time. It is
//!   advanced with the exact discretisation, so the statistics do not depend on the step.
//! - Waves are a travelling sinusoid of force along their direction and a yaw moment that turns a
//!   hull broadside to them, with a seeded phase.

use nalgebra::Vector2;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::noise::{standard_normal, stream, streams};
use flotilla_model::geometry::{Pose2, Wrench2};

/// Wind gusts: an Ornstein-Uhlenbeck force uniform over the pool.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GustParams {
    /// Mean gust force on one hull (N, world frame).
    pub mean_n: [f64; 2],
    /// Standard deviation of each force component (N).
    pub std_n: f64,
    /// Correlation time of the gusts (s).
    pub correlation_s: f64,
}

/// Waves: a travelling sinusoid of force and a yaw moment that turns a hull broadside.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WaveParams {
    /// Peak wave force on one hull (N).
    pub force_amplitude_n: f64,
    /// Peak wave yaw moment on a hull at 45 degrees to the waves (N m).
    pub moment_amplitude_n_m: f64,
    /// Wave period (s).
    pub period_s: f64,
    /// Wavelength (m).
    pub wavelength_m: f64,
    /// Direction the waves travel (rad).
    pub direction_rad: f64,
}

/// The pool's disturbances: current, gusts and waves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DisturbanceParams {
    /// Water velocity (m/s, world frame).
    pub current_m_s: [f64; 2],
    /// The wind gusts.
    pub gusts: GustParams,
    /// The waves.
    pub waves: WaveParams,
}

impl DisturbanceParams {
    /// Still water and no wind.
    pub fn calm() -> Self {
        Self {
            current_m_s: [0.0, 0.0],
            gusts: GustParams {
                mean_n: [0.0, 0.0],
                std_n: 0.0,
                correlation_s: 1.0,
            },
            waves: WaveParams {
                force_amplitude_n: 0.0,
                moment_amplitude_n_m: 0.0,
                period_s: 1.0,
                wavelength_m: 1.0,
                direction_rad: 0.0,
            },
        }
    }

    /// An indoor pool with a weak drift, light draughts and the ripples of ~1 m wavelength the
    /// paper's experiments saw; small against the 1.4 N the jets give forwards.
    pub fn pool() -> Self {
        Self {
            current_m_s: [0.01, -0.005],
            gusts: GustParams {
                mean_n: [0.0, 0.0],
                std_n: 0.04,
                correlation_s: 2.0,
            },
            waves: WaveParams {
                force_amplitude_n: 0.05,
                moment_amplitude_n_m: 0.004,
                period_s: 0.8,
                wavelength_m: 1.0,
                direction_rad: 0.4,
            },
        }
    }

    /// Checks that every parameter is finite and that those that must be are positive.
    pub fn validate(&self) -> Result<(), DisturbanceError> {
        let finite = self
            .current_m_s
            .iter()
            .chain(self.gusts.mean_n.iter())
            .all(|v| v.is_finite())
            && self.gusts.std_n.is_finite()
            && self.waves.force_amplitude_n.is_finite()
            && self.waves.moment_amplitude_n_m.is_finite()
            && self.waves.direction_rad.is_finite();
        if !finite {
            return Err(DisturbanceError::NonFinite);
        }
        for (name, value) in [
            ("gusts.correlation_s", self.gusts.correlation_s),
            ("waves.period_s", self.waves.period_s),
            ("waves.wavelength_m", self.waves.wavelength_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(DisturbanceError::NotPositive { name, value });
            }
        }
        if self.gusts.std_n < 0.0 {
            return Err(DisturbanceError::NotPositive {
                name: "gusts.std_n",
                value: self.gusts.std_n,
            });
        }
        Ok(())
    }
}

/// Why disturbance parameters were rejected.
#[derive(Debug, Error, PartialEq)]
pub enum DisturbanceError {
    /// A parameter is not finite.
    #[error("a disturbance parameter is not finite")]
    NonFinite,
    /// A parameter that must be positive is not.
    #[error("disturbance parameter {name} is {value}, it must be positive")]
    NotPositive {
        /// The parameter at fault.
        name: &'static str,
        /// Its value.
        value: f64,
    },
}

/// The disturbances' state: the gust vector, the wave phase and the time.
#[derive(Debug, Clone)]
pub struct Disturbances {
    params: DisturbanceParams,
    gust_rng: ChaCha8Rng,
    gust: Vector2<f64>,
    wave_phase: f64,
    time_s: f64,
}

impl Disturbances {
    /// The disturbances of `params` at time 0, their gusts and wave phase drawn from `seed`; fails
    /// if `params` is not valid.
    pub fn new(params: DisturbanceParams, seed: u64) -> Result<Self, DisturbanceError> {
        params.validate()?;
        let mut gust_rng = stream(seed, streams::GUSTS);
        let mut wave_rng = stream(seed, streams::WAVES);
        let mean = Vector2::from(params.gusts.mean_n);
        // Start the gusts in their stationary distribution.
        let gust = mean
            + Vector2::new(
                standard_normal(&mut gust_rng),
                standard_normal(&mut gust_rng),
            ) * params.gusts.std_n;
        let wave_phase = rand::Rng::gen::<f64>(&mut wave_rng) * std::f64::consts::TAU;
        Ok(Self {
            params,
            gust_rng,
            gust,
            wave_phase,
            time_s: 0.0,
        })
    }

    /// The parameters they run with.
    pub fn params(&self) -> &DisturbanceParams {
        &self.params
    }

    /// The water velocity (m/s, world frame).
    pub fn current(&self) -> Vector2<f64> {
        Vector2::from(self.params.current_m_s)
    }

    /// The current gust force on one hull (N, world frame).
    pub fn gust(&self) -> Vector2<f64> {
        self.gust
    }

    /// Advances the gust process and the wave clock by `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        let g = &self.params.gusts;
        let decay = (-dt / g.correlation_s).exp();
        let spread = g.std_n * (1.0 - decay * decay).max(0.0).sqrt();
        let mean = Vector2::from(g.mean_n);
        let noise = Vector2::new(
            standard_normal(&mut self.gust_rng),
            standard_normal(&mut self.gust_rng),
        );
        self.gust = mean + (self.gust - mean) * decay + noise * spread;
        self.time_s += dt;
    }

    /// The wind and wave wrench (world frame, about the hull origin) on a hull at `pose`.
    pub fn wrench_on(&self, pose: &Pose2) -> Wrench2 {
        let w = &self.params.waves;
        let direction = Vector2::new(w.direction_rad.cos(), w.direction_rad.sin());
        let k = std::f64::consts::TAU / w.wavelength_m;
        let omega = std::f64::consts::TAU / w.period_s;
        let phase = k * pose.position().dot(&direction) - omega * self.time_s + self.wave_phase;
        let force = self.gust + direction * (w.force_amplitude_n * phase.sin());
        let moment =
            w.moment_amplitude_n_m * (2.0 * (pose.heading - w.direction_rad)).sin() * phase.cos();
        Wrench2::new(force.x, force.y, moment)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(seed: u64) -> Vec<Wrench2> {
        let mut d = Disturbances::new(DisturbanceParams::pool(), seed).unwrap();
        (0..500)
            .map(|i| {
                d.advance(0.01);
                d.wrench_on(&Pose2::new(i as f64 * 0.01, 0.5, 0.3))
            })
            .collect()
    }

    #[test]
    fn the_same_seed_gives_the_same_disturbances_and_another_seed_does_not() {
        assert_eq!(trace(7), trace(7));
        assert_ne!(trace(7), trace(8));
    }

    #[test]
    fn gusts_keep_their_configured_standard_deviation() {
        let mut params = DisturbanceParams::calm();
        params.gusts.std_n = 0.1;
        params.gusts.correlation_s = 0.5;
        let mut d = Disturbances::new(params, 3).unwrap();
        let mut sum_sq = 0.0;
        let n = 40_000;
        for _ in 0..n {
            d.advance(0.05);
            sum_sq += d.gust().x * d.gust().x;
        }
        let std = (sum_sq / n as f64).sqrt();
        assert!((std - 0.1).abs() < 0.01, "gust std {std}");
    }

    #[test]
    fn calm_water_exerts_nothing() {
        let mut d = Disturbances::new(DisturbanceParams::calm(), 1).unwrap();
        d.advance(0.3);
        assert_eq!(d.wrench_on(&Pose2::new(1.0, 2.0, 0.5)), Wrench2::default());
        assert_eq!(d.current(), Vector2::zeros());
    }

    #[test]
    fn a_non_positive_wave_period_is_rejected() {
        let mut params = DisturbanceParams::pool();
        params.waves.period_s = 0.0;
        assert!(matches!(
            Disturbances::new(params, 1),
            Err(DisturbanceError::NotPositive {
                name: "waves.period_s",
                ..
            })
        ));
    }
}
