//! The boat's estimate of fleet time from the stamps it receives.
//!
//! In the pool, fleet time is pool time. Between stamps the estimate advances with the local
//! clock at `rate` fleet seconds per local second (the simulation's speed; 1 on a real boat);
//! each newer stamp resets it, so an estimate that ran ahead of a slowed pool is pulled back.

use std::time::Instant;

/// The boat's running estimate of fleet time, anchored at the newest stamp it has received.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetTime {
    rate: f64,
    anchor: Option<(f64, Instant)>,
}

impl FleetTime {
    /// An estimate that advances `rate` fleet seconds per local second, with no stamp yet.
    pub fn new(rate: f64) -> Self {
        Self { rate, anchor: None }
    }

    /// A message stamped `time_s` arrived at `at`.
    pub fn stamp(&mut self, time_s: f64, at: Instant) {
        let newer = self.anchor.is_none_or(|(last, _)| time_s > last);
        if newer && time_s.is_finite() {
            self.anchor = Some((time_s, at));
        }
    }

    /// Fleet time at `at`, once a stamp has arrived.
    pub fn at(&self, at: Instant) -> Option<f64> {
        let (time_s, then) = self.anchor?;
        Some(time_s + at.saturating_duration_since(then).as_secs_f64() * self.rate)
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    #[test]
    fn time_runs_at_the_rate_from_the_latest_stamp_and_never_before_one() {
        let start = Instant::now();
        let mut clock = FleetTime::new(4.0);
        assert_eq!(clock.at(start), None);
        clock.stamp(10.0, start);
        let later = start + Duration::from_millis(500);
        assert!((clock.at(later).unwrap() - 12.0).abs() < 1e-9);
        // A newer stamp re-anchors, even behind the extrapolation; an older one is ignored.
        clock.stamp(11.0, later);
        assert!((clock.at(later).unwrap() - 11.0).abs() < 1e-9);
        clock.stamp(10.5, later);
        assert!((clock.at(later).unwrap() - 11.0).abs() < 1e-9);
    }
}
