//! The host's local clock: `CLOCK_MONOTONIC`, optionally skewed by a synthetic offset and drift.
//!
//! `CLOCK_MONOTONIC` is never stepped (only slewed, by at most 500 ppm, by an NTP daemon), so the
//! estimator sees one continuous line per boot. The synthetic skew exists so tests and benchmarks
//! know the truth: on one machine every network namespace shares the same kernel clock.

use serde::{Deserialize, Serialize};

/// The kernel's `CLOCK_MONOTONIC` in nanoseconds.
pub fn monotonic_ns() -> i64 {
    // Through the vDSO, like libc's: no system call.
    let now = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    now.tv_sec * 1_000_000_000 + now.tv_nsec
}

/// A local clock: `local = monotonic * (1 + drift_ppm / 1e6) + offset_ns`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LocalClock {
    offset_ns: i64,
    drift_ppm: f64,
}

impl LocalClock {
    /// The plain monotonic clock (what every real host uses).
    pub fn monotonic() -> Self {
        Self::default()
    }

    /// The monotonic clock shifted by `offset_ns` and running `drift_ppm` fast, for tests.
    pub fn synthetic(offset_ns: i64, drift_ppm: f64) -> Self {
        Self {
            offset_ns,
            drift_ppm,
        }
    }

    /// The synthetic offset (ns).
    pub fn offset_ns(&self) -> i64 {
        self.offset_ns
    }

    /// The synthetic drift (ppm).
    pub fn drift_ppm(&self) -> f64 {
        self.drift_ppm
    }

    /// The local time now.
    pub fn now_ns(&self) -> i64 {
        self.from_monotonic(monotonic_ns())
    }

    /// The local time at the instant the monotonic clock read `monotonic_ns`.
    pub fn from_monotonic(&self, monotonic_ns: i64) -> i64 {
        let skew = (monotonic_ns as f64 * self.drift_ppm * 1e-6).round() as i64;
        monotonic_ns
            .saturating_add(skew)
            .saturating_add(self.offset_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_clock_applies_its_offset_and_drift_to_the_monotonic_reading() {
        let clock = LocalClock::synthetic(37_000_000, 40.0);
        let one_hour = 3_600_000_000_000;
        assert_eq!(clock.from_monotonic(0), 37_000_000);
        assert_eq!(
            clock.from_monotonic(one_hour),
            one_hour + 144_000_000 + 37_000_000
        );
    }

    #[test]
    fn monotonic_clock_is_the_identity_and_never_goes_backwards() {
        let clock = LocalClock::monotonic();
        let first = clock.now_ns();
        let second = clock.now_ns();
        assert!(second >= first);
        assert_eq!(clock.from_monotonic(12_345), 12_345);
    }
}
