//! Lock step: plans take effect a fixed simulated time after they were issued, not when they
//! happen to arrive, so a boat's run does not depend on how fast the link delivered them.

use flotilla_messages::fleet::BoatPlan;

/// Simulated seconds from a plan's issue to its effect: longer than any plausible delivery (a
/// lock-step round per 0.04 s takes far longer in wall time than one message across the link),
/// shorter than the lead the planners give before a boat must move.
pub const PLAN_DELAY_S: f64 = 1.0;

/// The plans a lock-step boat has received but that are not yet due, and a count of those that came
/// late.
#[derive(Debug, Clone, Default)]
pub struct PlanDelay {
    pending: Vec<BoatPlan>,
    released_to_s: f64,
    late: u64,
}

impl PlanDelay {
    /// No plans pending, none released yet.
    pub fn new() -> Self {
        Self {
            pending: Vec::new(),
            released_to_s: f64::NEG_INFINITY,
            late: 0,
        }
    }

    /// Holds `plan` until it is due; one that arrives after its due time is counted as late.
    pub fn push(&mut self, plan: BoatPlan) {
        if plan.issued_s + PLAN_DELAY_S < self.released_to_s {
            // It takes effect at the next step instead of its own: the run is no longer the same.
            self.late += 1;
        }
        self.pending.push(plan);
    }

    /// The plans due at simulated time `now_s`, in the order they were issued.
    pub fn due(&mut self, now_s: f64) -> Vec<BoatPlan> {
        self.released_to_s = self.released_to_s.max(now_s);
        self.pending
            .sort_by(|a, b| a.issued_s.total_cmp(&b.issued_s));
        let count = self
            .pending
            .partition_point(|p| p.issued_s + PLAN_DELAY_S <= now_s);
        self.pending.drain(..count).collect()
    }

    /// Plans that arrived after the time they were due.
    pub fn late(&self) -> u64 {
        self.late
    }
}

#[cfg(test)]
mod tests {
    use flotilla_model::MechanismCommand;

    use super::*;

    fn issued(seq: u64, issued_s: f64) -> BoatPlan {
        BoatPlan {
            boat: 0,
            seq,
            issued_s,
            trajectory: Vec::new(),
            mechanism: MechanismCommand::default(),
        }
    }

    #[test]
    fn plans_take_effect_the_delay_after_their_issue_in_issue_order_whenever_they_arrive() {
        let mut delay = PlanDelay::new();
        delay.push(issued(2, 0.5));
        delay.push(issued(1, 0.0));
        assert!(delay.due(0.9).is_empty());
        let seqs = |plans: Vec<BoatPlan>| plans.iter().map(|p| p.seq).collect::<Vec<_>>();
        assert_eq!(seqs(delay.due(PLAN_DELAY_S)), [1]);
        assert_eq!(seqs(delay.due(2.0)), [2]);
        assert_eq!(delay.late(), 0);
        delay.push(issued(3, 0.2));
        assert_eq!(delay.late(), 1, "due at 1.2 s, arrived after 2 s");
        assert_eq!(seqs(delay.due(2.04)), [3]);
    }
}
