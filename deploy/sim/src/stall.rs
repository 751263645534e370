//! A run that stops making progress: no site filled and no docking attempt for a stretch of pool
//! time (`--stall-after`). The launcher then ends it with exit code 2 and the scenario's
//! diagnosis.

/// Watches a scenario's progress key (see `Scenario::advancing`) over pool time.
#[derive(Debug, Clone)]
pub struct StallWatch {
    after_s: f64,
    key: Option<u64>,
    since_s: f64,
}

impl StallWatch {
    /// Calls a run stalled once its key has not changed for `after_s` seconds of pool time.
    pub fn new(after_s: f64) -> Self {
        Self {
            after_s,
            key: None,
            since_s: 0.0,
        }
    }

    /// The key at pool time `time_s`; true once the run has stalled.
    pub fn observe(&mut self, time_s: f64, key: Option<u64>) -> bool {
        let Some(key) = key else { return false };
        if self.key != Some(key) {
            self.key = Some(key);
            self.since_s = time_s;
        }
        time_s - self.since_s >= self.after_s
    }

    /// Pool time of the last progress.
    pub fn since_s(&self) -> f64 {
        self.since_s
    }

    pub fn after_s(&self) -> f64 {
        self.after_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_is_stalled_only_after_its_key_holds_still_for_the_whole_stretch() {
        let mut watch = StallWatch::new(180.0);
        assert!(!watch.observe(0.0, Some(1)));
        assert!(!watch.observe(179.0, Some(1)));
        assert!(
            !watch.observe(200.0, Some(2)),
            "progress resets the stretch"
        );
        assert!(!watch.observe(379.0, Some(2)));
        assert!(watch.observe(380.0, Some(2)));
        assert_eq!(watch.since_s(), 200.0);
        let mut never = StallWatch::new(1.0);
        assert!(
            !never.observe(1e6, None),
            "a scenario without a key never stalls"
        );
    }
}
