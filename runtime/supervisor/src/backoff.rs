//! The restart delay of one child after repeated failures (see [`Backoff`]).

use std::time::Duration;

use crate::spec::Backoff;

/// Counts a child's failures since it last ran healthily.
#[derive(Debug, Default)]
pub(crate) struct BackoffState {
    early_failures: u32,
}

impl BackoffState {
    /// Records a failure after `uptime` of running and returns how long to wait before the
    /// restart.
    pub(crate) fn on_failure(&mut self, backoff: &Backoff, uptime: Duration) -> Duration {
        if uptime >= backoff.reset_after {
            self.early_failures = 0;
        }
        let delay = match self.early_failures {
            0 => Duration::ZERO,
            n => {
                let factor = 1u32.checked_shl(n - 1).unwrap_or(u32::MAX);
                backoff
                    .initial
                    .checked_mul(factor)
                    .map_or(backoff.max, |delay| delay.min(backoff.max))
            }
        };
        self.early_failures = self.early_failures.saturating_add(1);
        delay
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    fn backoff() -> Backoff {
        Backoff {
            initial: 100 * MS,
            max: 1000 * MS,
            reset_after: 5000 * MS,
        }
    }

    #[test]
    fn delays_of_consecutive_early_failures_double_from_zero_and_are_capped() {
        let mut state = BackoffState::default();
        let delays: Vec<_> = (0..7)
            .map(|_| state.on_failure(&backoff(), 10 * MS))
            .collect();
        let expected = [0, 100, 200, 400, 800, 1000, 1000].map(|ms| ms * MS);
        assert_eq!(delays, expected);
    }

    #[test]
    fn healthy_run_makes_the_next_restart_immediate_again() {
        let mut state = BackoffState::default();
        for _ in 0..4 {
            state.on_failure(&backoff(), MS);
        }
        assert_eq!(state.on_failure(&backoff(), 5000 * MS), Duration::ZERO);
        assert_eq!(state.on_failure(&backoff(), MS), 100 * MS);
    }

    #[test]
    fn thousands_of_failures_stay_at_the_cap_without_overflow() {
        let mut state = BackoffState::default();
        let last = (0..5000)
            .map(|_| state.on_failure(&backoff(), Duration::ZERO))
            .last();
        assert_eq!(last, Some(1000 * MS));
    }
}
