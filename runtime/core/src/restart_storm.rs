//! The restart-storm rule, one definition for every watcher of a host's tree (the dashboard's
//! banner, the black box's trigger): [`STORM_RESTARTS`] restarts within [`STORM_WINDOW`].

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crate::tree_telemetry::TreeReport;

/// This many restarts within [`STORM_WINDOW`] on one host is a restart storm.
pub const STORM_RESTARTS: u32 = 3;
/// The window of the restart-storm rule.
pub const STORM_WINDOW: Duration = Duration::from_secs(30);

/// One host's restarts in the last [`STORM_WINDOW`], counted from its successive tree reports.
#[derive(Debug, Clone, Default)]
pub struct RestartWindow {
    /// Restarts of every node in the last report; `None` before the first.
    last_total: Option<u64>,
    times: VecDeque<Instant>,
}

impl RestartWindow {
    /// Counts the restarts `report` adds to the last one at `now`. True when this report
    /// begins a storm: the window reaches [`STORM_RESTARTS`] from below.
    pub fn observe(&mut self, report: &TreeReport, now: Instant) -> bool {
        let total: u64 = report.nodes.iter().map(|n| u64::from(n.restarts)).sum();
        let before = self.is_storm();
        // The first report is the baseline: restarts before the watcher came are not news.
        let more = self.last_total.map_or(0, |last| total.saturating_sub(last));
        self.last_total = Some(total);
        // Bounded, so a report of a huge count cannot grow the queue without end.
        for _ in 0..more.min(u64::from(STORM_RESTARTS) * 4) {
            self.times.push_back(now);
        }
        self.expire(now);
        !before && self.is_storm()
    }

    /// Forgets restarts older than the window.
    pub fn expire(&mut self, now: Instant) {
        while self
            .times
            .front()
            .is_some_and(|t| now.duration_since(*t) > STORM_WINDOW)
        {
            self.times.pop_front();
        }
    }

    /// Restarts in the window.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether the window holds no restart.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Whether the window holds a storm now.
    pub fn is_storm(&self) -> bool {
        self.times.len() >= STORM_RESTARTS as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree_telemetry::TreeNode;

    fn report(restarts: &[u32]) -> TreeReport {
        TreeReport {
            host: "h".into(),
            prefix: "h".into(),
            unix_ns: 0,
            fleet: None,
            nodes: restarts
                .iter()
                .enumerate()
                .map(|(i, &restarts)| TreeNode {
                    name: format!("n{i}"),
                    path: format!("root/n{i}"),
                    supervisor: false,
                    state: "running".into(),
                    pid: None,
                    restarts,
                    uptime_s: None,
                    last_exit: None,
                })
                .collect(),
            event: None,
        }
    }

    #[test]
    fn restarts_before_the_first_report_do_not_count() {
        let mut window = RestartWindow::default();
        assert!(!window.observe(&report(&[50, 50]), Instant::now()));
        assert!(window.is_empty());
    }

    #[test]
    fn the_third_restart_within_the_window_begins_a_storm_once() {
        let mut window = RestartWindow::default();
        let t0 = Instant::now();
        window.observe(&report(&[0, 0]), t0);
        assert!(!window.observe(&report(&[1, 0]), t0));
        assert!(!window.observe(&report(&[1, 1]), t0 + Duration::from_secs(1)));
        assert!(window.observe(&report(&[2, 1]), t0 + Duration::from_secs(2)));
        // Still a storm, but not a new one.
        assert!(!window.observe(&report(&[3, 1]), t0 + Duration::from_secs(3)));
        assert!(window.is_storm());
    }

    #[test]
    fn restarts_further_apart_than_the_window_are_no_storm() {
        let mut window = RestartWindow::default();
        let t0 = Instant::now();
        window.observe(&report(&[0]), t0);
        for i in 1..=5u32 {
            let at = t0 + (STORM_WINDOW + Duration::from_secs(1)) * i;
            assert!(!window.observe(&report(&[i]), at));
        }
        assert_eq!(window.len(), 1);
    }
}
