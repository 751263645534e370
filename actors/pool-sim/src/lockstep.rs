//! Lock-step running: the pool publishes a truth frame, then steps only once every boat of that
//! frame's pose batch has answered with an actuation stamped with the batch's time and, when the
//! run has one, the planner (the coordinator) has said it acted on that batch. Every actor of the
//! loop answers in simulated time only, so a seed gives the same run bit for bit however loaded
//! the machine.
//!
//! Messages lost while an actor starts or restarts are made good by sending the round's truth
//! frame again; every actor answers a repeat with its answer of the first time. A round that is
//! still short of a boat after [`STALL_AFTER`] steps without it (jets off) and counts a stall:
//! determinism is lost then, but a killed boat does not hang the run. Until the first round
//! completes there is no such limit, as the actors of a fresh run take their time to start.

use std::time::{Duration, Instant};

use flotilla_model::BoatCommand;

/// Wall time without progress after which the round's truth frame is sent again.
pub const RESEND_AFTER: Duration = Duration::from_millis(250);
/// Wall time a round waits for its boats before it steps without the missing ones: long
/// enough for a debug-built boat on a loaded machine, short enough that a killed one does not
/// hold the run for long.
pub const STALL_AFTER: Duration = Duration::from_secs(5);

/// What the pool does next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Next {
    /// Every boat has greeted the pool: publish the first truth frame.
    Start,
    /// Nothing to do until the next message or the next check.
    Wait,
    /// Send the round's truth frame again.
    Resend,
    /// Step the world; `stalled` when the round gave up on a boat.
    Step {
        /// Whether the round stepped without every boat's answer.
        stalled: bool,
    },
}

#[derive(Debug, Clone)]
struct Round {
    time_s: f64,
    /// The boats of the round's pose batch, once it has arrived.
    expected: Option<Vec<u32>>,
    answers: Vec<Option<BoatCommand>>,
    /// Whether the planner acted on the round's batch.
    planned: bool,
    began: Instant,
    sent: Instant,
}

/// The pool's side of the lock-step protocol, apart from the messages that carry it.
#[derive(Debug, Clone)]
pub struct Lockstep {
    greeted: Vec<bool>,
    /// Whether every round also waits for the planner that issues the boats' plans (the
    /// coordinator): a planner that fell behind would otherwise issue its plans at rounds the
    /// run does not determine, or miss batches altogether.
    awaits_planner: bool,
    round: Option<Round>,
    completed: u64,
}

impl Lockstep {
    /// The protocol for `boats` boats, none greeted yet, not waiting for a planner.
    pub fn new(boats: usize) -> Self {
        Self {
            greeted: vec![false; boats],
            awaits_planner: false,
            round: None,
            completed: 0,
        }
    }

    /// Every round also waits for the planner's word ([`Lockstep::planned`]).
    pub fn awaiting_planner(mut self) -> Self {
        self.awaits_planner = true;
        self
    }

    /// The planner acted on the pose batch of `time_s`; words on other rounds are ignored.
    pub fn planned(&mut self, time_s: f64) {
        if let Some(round) = self.round.as_mut().filter(|r| r.time_s == time_s) {
            round.planned = true;
        }
    }

    /// Whether the round still waits for the planner.
    pub fn planner_missing(&self) -> bool {
        self.awaits_planner && self.round.as_ref().is_some_and(|r| !r.planned)
    }

    /// Boat `boat` is up and its link delivers.
    pub fn greet(&mut self, boat: u32) {
        if let Some(greeted) = self.greeted.get_mut(boat as usize) {
            *greeted = true;
        }
    }

    /// The truth frame of time `time_s` was published at `now`: a new round.
    pub fn begin(&mut self, time_s: f64, now: Instant) {
        if self.round.is_some() {
            self.completed += 1;
        }
        self.round = Some(Round {
            time_s,
            expected: None,
            answers: vec![None; self.greeted.len()],
            planned: false,
            began: now,
            sent: now,
        });
    }

    /// The round's truth frame was sent again at `now`.
    pub fn resent(&mut self, now: Instant) {
        if let Some(round) = &mut self.round {
            round.sent = now;
        }
    }

    /// The localizer's pose batch of `time_s` holds `boats`; batches of other times are ignored.
    pub fn batch(&mut self, time_s: f64, boats: impl IntoIterator<Item = u32>) {
        let count = self.greeted.len() as u32;
        if let Some(round) = self.round.as_mut().filter(|r| r.time_s == time_s) {
            round
                .expected
                .get_or_insert_with(|| boats.into_iter().filter(|&b| b < count).collect());
        }
    }

    /// Boat `boat` answered the batch of `time_s` with `command`; false (and ignored) when the
    /// answer is not to this round.
    pub fn answer(&mut self, boat: u32, time_s: f64, command: BoatCommand) -> bool {
        let Some(round) = self.round.as_mut().filter(|r| r.time_s == time_s) else {
            return false;
        };
        match round.answers.get_mut(boat as usize) {
            Some(answer) => {
                *answer = Some(command);
                true
            }
            None => false,
        }
    }

    /// The answers of the round so far, by boat.
    pub fn answers(&self) -> &[Option<BoatCommand>] {
        self.round.as_ref().map_or(&[], |r| &r.answers)
    }

    /// The boats the round still waits for: those of its batch without an answer, or every boat
    /// without one while the batch has not arrived.
    pub fn missing(&self) -> Vec<u32> {
        let Some(round) = &self.round else {
            return Vec::new();
        };
        let unanswered = |b: &u32| round.answers[*b as usize].is_none();
        match &round.expected {
            Some(expected) => expected.iter().copied().filter(unanswered).collect(),
            None => (0..round.answers.len() as u32).filter(unanswered).collect(),
        }
    }

    /// Simulated time of the current round.
    pub fn time_s(&self) -> Option<f64> {
        self.round.as_ref().map(|r| r.time_s)
    }

    /// What to do at `now`.
    pub fn next(&self, now: Instant) -> Next {
        let Some(round) = &self.round else {
            return if self.greeted.iter().all(|&g| g) {
                Next::Start
            } else {
                Next::Wait
            };
        };
        if round.expected.is_some() && self.missing().is_empty() && !self.planner_missing() {
            return Next::Step { stalled: false };
        }
        if self.completed > 0 && now.duration_since(round.began) >= STALL_AFTER {
            return Next::Step { stalled: true };
        }
        if now.duration_since(round.sent) >= RESEND_AFTER {
            return Next::Resend;
        }
        Next::Wait
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forward(command: f64) -> BoatCommand {
        BoatCommand {
            thrust_n: [command; 4],
            ..BoatCommand::default()
        }
    }

    #[test]
    fn a_pool_awaiting_its_planner_steps_a_round_only_once_the_planner_acted_on_its_batch() {
        let now = Instant::now();
        let mut lockstep = Lockstep::new(1).awaiting_planner();
        lockstep.greet(0);
        assert_eq!(lockstep.next(now), Next::Start);
        lockstep.begin(0.0, now);
        lockstep.batch(0.0, [0]);
        lockstep.answer(0, 0.0, forward(1.0));
        assert_eq!(
            lockstep.next(now),
            Next::Wait,
            "the boat answered, not the planner"
        );
        assert!(lockstep.planner_missing());
        lockstep.planned(-0.04);
        assert_eq!(lockstep.next(now), Next::Wait, "word on another round");
        lockstep.planned(0.0);
        assert_eq!(lockstep.next(now), Next::Step { stalled: false });
        lockstep.begin(0.04, now);
        lockstep.batch(0.04, [0]);
        lockstep.answer(0, 0.04, forward(1.0));
        assert_eq!(
            lockstep.next(now + STALL_AFTER),
            Next::Step { stalled: true },
            "a planner that is gone does not hold the run"
        );
    }

    #[test]
    fn the_pool_starts_once_every_boat_has_greeted_it() {
        let mut lockstep = Lockstep::new(2);
        let now = Instant::now();
        lockstep.greet(1);
        assert_eq!(lockstep.next(now), Next::Wait);
        lockstep.greet(7);
        lockstep.greet(0);
        assert_eq!(lockstep.next(now), Next::Start);
    }

    #[test]
    fn a_round_steps_once_every_boat_of_its_batch_answered_with_its_time() {
        let mut lockstep = Lockstep::new(3);
        let now = Instant::now();
        lockstep.begin(0.04, now);
        assert_eq!(lockstep.next(now), Next::Wait);
        assert!(lockstep.answer(0, 0.04, forward(1.0)));
        assert!(
            !lockstep.answer(2, 0.0, forward(1.0)),
            "an answer to an older round"
        );
        assert_eq!(lockstep.next(now), Next::Wait, "no batch yet");
        lockstep.batch(0.0, [0]);
        lockstep.batch(0.04, [0, 2]);
        assert_eq!(lockstep.missing(), [2]);
        assert_eq!(lockstep.next(now), Next::Wait);
        assert!(lockstep.answer(2, 0.04, forward(2.0)));
        assert_eq!(lockstep.next(now), Next::Step { stalled: false });
        assert_eq!(
            lockstep.answers(),
            [Some(forward(1.0)), None, Some(forward(2.0))]
        );
    }

    #[test]
    fn a_silent_round_is_sent_again_and_after_the_first_round_gives_up_on_its_boats() {
        let mut lockstep = Lockstep::new(1);
        let start = Instant::now();
        lockstep.begin(0.0, start);
        let late = start + STALL_AFTER * 3;
        assert_eq!(lockstep.next(late), Next::Resend, "the first round waits");
        lockstep.resent(late);
        assert_eq!(lockstep.next(late), Next::Wait);
        lockstep.batch(0.0, [0]);
        lockstep.answer(0, 0.0, forward(1.0));
        lockstep.begin(0.04, late);
        lockstep.batch(0.04, [0]);
        assert_eq!(lockstep.next(late + RESEND_AFTER), Next::Resend);
        assert_eq!(
            lockstep.next(late + STALL_AFTER),
            Next::Step { stalled: true }
        );
        assert_eq!(lockstep.missing(), [0]);
    }
}
