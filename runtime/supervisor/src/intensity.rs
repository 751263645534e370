//! A supervisor's sliding window of restarts (see [`Intensity`]).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crate::spec::Intensity;

/// The restarts counted in the window when the limit was exceeded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Exceeded {
    pub(crate) restarts: u32,
    /// From the oldest restart in the window to the one that exceeded the limit.
    pub(crate) elapsed: Duration,
}

#[derive(Debug)]
pub(crate) struct RestartLog {
    limit: Intensity,
    times: VecDeque<Instant>,
}

impl RestartLog {
    pub(crate) fn new(limit: Intensity) -> Self {
        RestartLog {
            limit,
            times: VecDeque::new(),
        }
    }

    pub(crate) fn limit(&self) -> Intensity {
        self.limit
    }

    /// Counts a restart at `now`; fails when it is one too many.
    pub(crate) fn record(&mut self, now: Instant) -> Result<(), Exceeded> {
        self.times.push_back(now);
        while self
            .times
            .front()
            .is_some_and(|&oldest| now.saturating_duration_since(oldest) > self.limit.within)
        {
            self.times.pop_front();
        }
        let restarts = u32::try_from(self.times.len()).unwrap_or(u32::MAX);
        if restarts > self.limit.max_restarts {
            let elapsed = self.times.front().map_or(Duration::ZERO, |&oldest| {
                now.saturating_duration_since(oldest)
            });
            return Err(Exceeded { restarts, elapsed });
        }
        Ok(())
    }

    /// A restarted supervisor starts with a clean slate, as a fresh OTP supervisor would.
    pub(crate) fn clear(&mut self) {
        self.times.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SECOND: Duration = Duration::from_secs(1);

    fn log(max_restarts: u32) -> RestartLog {
        RestartLog::new(Intensity {
            max_restarts,
            within: 10 * SECOND,
        })
    }

    #[test]
    fn restart_beyond_the_limit_within_the_window_is_exceeded() {
        let start = Instant::now();
        let mut log = log(2);
        assert_eq!(log.record(start), Ok(()));
        assert_eq!(log.record(start + SECOND), Ok(()));
        assert_eq!(
            log.record(start + 3 * SECOND),
            Err(Exceeded {
                restarts: 3,
                elapsed: 3 * SECOND
            })
        );
    }

    #[test]
    fn restarts_older_than_the_window_no_longer_count() {
        let start = Instant::now();
        let mut log = log(2);
        for second in [0, 5, 11, 16, 22, 27] {
            assert_eq!(log.record(start + second * SECOND), Ok(()), "at {second} s");
        }
    }

    #[test]
    fn zero_max_restarts_gives_up_at_the_first_restart() {
        assert!(log(0).record(Instant::now()).is_err());
    }

    #[test]
    fn cleared_log_counts_from_zero() {
        let start = Instant::now();
        let mut log = log(1);
        assert_eq!(log.record(start), Ok(()));
        log.clear();
        assert_eq!(log.record(start), Ok(()));
    }
}
