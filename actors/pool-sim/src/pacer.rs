//! How far the pool advances per tick: the wall time that elapsed times the speed, capped so a
//! stalled process does not make the world jump.

use std::time::Duration;

use thiserror::Error;

/// A simulation speed that is not finite and positive.
#[derive(Debug, Error, PartialEq)]
#[error("speed {0} must be finite and positive (simulation seconds per wall second)")]
pub struct BadSpeed(pub f64);

/// Paces the world against wall time at a fixed speed, with a cap on each advance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pacer {
    speed: f64,
    max_step_s: f64,
}

impl Pacer {
    /// Runs at `speed`; one advance never exceeds `max_step_s` of simulation time.
    pub fn new(speed: f64, max_step_s: f64) -> Result<Self, BadSpeed> {
        if !(speed.is_finite() && speed > 0.0) {
            return Err(BadSpeed(speed));
        }
        Ok(Self { speed, max_step_s })
    }

    /// Simulation seconds per wall second.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// The wall period that advances the world by `sim_period_s`.
    pub fn wall_period(&self, sim_period_s: f64) -> Duration {
        // A speed so small that the period overflows waits as long as a period can.
        Duration::try_from_secs_f64((sim_period_s / self.speed).max(1e-4)).unwrap_or(Duration::MAX)
    }

    /// Simulation seconds for `wall` of wall time.
    pub fn advance(&self, wall: Duration) -> f64 {
        (wall.as_secs_f64() * self.speed).min(self.max_step_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulation_time_is_wall_time_times_the_speed_up_to_the_cap() {
        let pacer = Pacer::new(4.0, 0.1).unwrap();
        assert!((pacer.advance(Duration::from_millis(5)) - 0.02).abs() < 1e-12);
        assert_eq!(pacer.advance(Duration::from_secs(3)), 0.1);
        assert_eq!(pacer.wall_period(0.02), Duration::from_millis(5));
    }

    #[test]
    fn a_speed_that_is_not_positive_is_rejected() {
        assert_eq!(Pacer::new(0.0, 1.0), Err(BadSpeed(0.0)));
        assert!(Pacer::new(f64::NAN, 1.0).is_err());
    }
}
