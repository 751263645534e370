//! How a bridged topic crosses the WiFi: what zenoh does when the link's queue is full, and which
//! of its priority queues the topic takes.

use zenoh::qos::{CongestionControl, Priority};

use crate::TopicLimits;

/// How long a blocked command may wait for room in the link's queue before zenoh closes the
/// link (and the client dials again): under the gateway's heartbeat deadline, so a congested
/// link is not taken for a hung gateway.
pub const BLOCK_BEFORE_CLOSE_US: u64 = 1_000_000;

/// The three kinds of traffic a fleet sends over its links.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkClass {
    /// Commands and plans: every one counts, so a full queue makes the sender wait rather than
    /// drop; high priority, sent at once (not batched).
    Commands,
    /// State (poses, frames, ticks): the newest supersedes the rest, so a full queue drops it.
    State,
    /// Telemetry and logs: dropped first, behind everything else.
    Background,
}

impl LinkClass {
    /// The class of a topic, from the limits it is declared with: a commands topic keeps every
    /// message locally too, a fan-in topic collects telemetry and logs.
    pub const fn of(limits: TopicLimits) -> LinkClass {
        if limits.same_as(&TopicLimits::COMMANDS) {
            LinkClass::Commands
        } else if limits.same_as(&TopicLimits::FAN_IN) {
            LinkClass::Background
        } else {
            LinkClass::State
        }
    }

    /// What zenoh does with this class's message when the link's queue is full.
    pub fn congestion_control(self) -> CongestionControl {
        match self {
            LinkClass::Commands => CongestionControl::Block,
            LinkClass::State | LinkClass::Background => CongestionControl::Drop,
        }
    }

    /// The zenoh priority queue this class takes.
    pub fn priority(self) -> Priority {
        match self {
            LinkClass::Commands => Priority::InteractiveHigh,
            LinkClass::State => Priority::Data,
            LinkClass::Background => Priority::Background,
        }
    }

    /// Whether a message goes out at once rather than batched with others.
    pub fn express(self) -> bool {
        self == LinkClass::Commands
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_block_at_high_priority_and_state_and_telemetry_drop_below_them() {
        let commands = LinkClass::of(TopicLimits::COMMANDS);
        let state = LinkClass::of(TopicLimits::STATE);
        let telemetry = LinkClass::of(TopicLimits::FAN_IN);
        assert_eq!(
            (commands, state, telemetry),
            (LinkClass::Commands, LinkClass::State, LinkClass::Background)
        );
        assert_eq!(commands.congestion_control(), CongestionControl::Block);
        assert_eq!(state.congestion_control(), CongestionControl::Drop);
        assert_eq!(telemetry.congestion_control(), CongestionControl::Drop);
        // zenoh serves lower numbers first.
        assert!((commands.priority() as u8) < (state.priority() as u8));
        assert!((state.priority() as u8) < (telemetry.priority() as u8));
        assert!(commands.express() && !state.express());
    }
}
