//! One direction of a link as a state machine over packets: each packet offered at a time either
//! is dropped (and why) or leaves at a later time. Pure (time comes in, no clock read), so its
//! statistics are testable without sockets.

use crate::impairment::Impairment;
use crate::rng::SplitMix64;

/// What became of one packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fate {
    /// It leaves the link at this time (ns, the caller's clock).
    Deliver(i64),
    /// Lost to the loss model.
    Lost,
    /// Dropped because the rate limiter's queue was full.
    Overflow,
}

/// One direction's state: the loss chain, the rate limiter, the current spike and the last
/// departure (so packets leave in order).
pub struct Channel {
    impairment: Impairment,
    rng: SplitMix64,
    /// Gilbert-Elliott state: in the bad state.
    bad: bool,
    /// The rate limiter is busy until then (ns).
    busy_until: i64,
    /// The last packet leaves then (ns); nothing may leave before it.
    last_departure: i64,
    /// The current or next spike: `[start, end)` (ns); `None` until the first packet.
    spike: Option<(i64, i64)>,
}

impl Channel {
    /// A channel with `impairment`, its randomness drawn from `seed`.
    pub fn new(impairment: Impairment, seed: u64) -> Self {
        Self {
            impairment,
            rng: SplitMix64::new(seed),
            bad: false,
            busy_until: i64::MIN,
            last_departure: i64::MIN,
            spike: None,
        }
    }

    /// The impairment it applies.
    pub fn impairment(&self) -> &Impairment {
        &self.impairment
    }

    /// Offers a packet of `len` bytes at time `now_ns`.
    pub fn offer(&mut self, now_ns: i64, len: usize) -> Fate {
        let loss = self.impairment.loss;
        // Step the chain first, then judge the packet in the state it finds.
        let flip = self.rng.next_f64();
        if self.bad {
            if flip < loss.to_good {
                self.bad = false;
            }
        } else if flip < loss.to_bad {
            self.bad = true;
        }
        let lose = if self.bad {
            loss.loss_bad
        } else {
            loss.loss_good
        };
        if lose > 0.0 && self.rng.next_f64() < lose {
            return Fate::Lost;
        }
        let mut start = now_ns;
        if self.impairment.rate_bps > 0 {
            let wait = self.busy_until.saturating_sub(now_ns).max(0);
            if self.impairment.queue_limit_ns > 0 && wait as u64 > self.impairment.queue_limit_ns {
                return Fate::Overflow;
            }
            let serialise =
                (len as u128 * 8 * 1_000_000_000 / self.impairment.rate_bps as u128) as i64;
            start = now_ns.max(self.busy_until);
            self.busy_until = start + serialise;
            start = self.busy_until;
        }
        start = self.after_spike(now_ns, start);
        let jitter = (self.rng.next_f64() * 2.0 - 1.0) * self.impairment.jitter_ns as f64;
        let delay = (self.impairment.delay_ns as f64 + jitter).max(0.0) as i64;
        let departure = (start + delay).max(self.last_departure);
        self.last_departure = departure;
        Fate::Deliver(departure)
    }

    /// When a packet ready at `ready` may go, given the spikes: a packet arriving during one waits
    /// for its end.
    fn after_spike(&mut self, now_ns: i64, ready: i64) -> i64 {
        let every = self.impairment.spike_every_ns;
        if every == 0 || self.impairment.spike_ns == 0 {
            return ready;
        }
        let length = self.impairment.spike_ns as i64;
        let (mut start, mut end) = match self.spike {
            Some(spike) => spike,
            None => {
                let start = now_ns + self.exponential(every);
                (start, start + length)
            }
        };
        while end <= now_ns {
            start = end + self.exponential(every);
            end = start + length;
        }
        self.spike = Some((start, end));
        if now_ns >= start {
            ready.max(end)
        } else {
            ready
        }
    }

    fn exponential(&mut self, mean_ns: u64) -> i64 {
        // 1 - u is in (0, 1], so the logarithm is finite.
        let u = 1.0 - self.rng.next_f64();
        (-(u.ln()) * mean_ns as f64) as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::impairment::{GilbertElliott, LinkProfile};

    const MS: i64 = 1_000_000;

    /// Offers `n` packets of 100 bytes, one every `spacing` ns: the delays of those delivered,
    /// how many were lost and the longest run of consecutive losses.
    fn run_spaced(impairment: Impairment, n: usize, spacing: i64) -> (Vec<i64>, usize, usize) {
        let mut channel = Channel::new(impairment, 7);
        let (mut delays, mut lost, mut run, mut longest) = (Vec::new(), 0, 0, 0);
        for i in 0..n {
            let now = i as i64 * spacing;
            match channel.offer(now, 100) {
                Fate::Deliver(at) => {
                    delays.push(at - now);
                    run = 0;
                }
                Fate::Lost | Fate::Overflow => {
                    lost += 1;
                    run += 1;
                    longest = longest.max(run);
                }
            }
        }
        (delays, lost, longest)
    }

    fn run(impairment: Impairment, n: usize) -> (Vec<i64>, usize, usize) {
        run_spaced(impairment, n, MS)
    }

    #[test]
    fn wifi_delays_lie_within_the_jitter_and_lose_five_percent() {
        // 10 ms apart, farther than the jitter's width: every packet gets its own draw.
        let (delays, lost, _) = run_spaced(LinkProfile::wifi().up, 100_000, 10 * MS);
        let mean = delays.iter().sum::<i64>() as f64 / delays.len() as f64;
        assert!((mean - 5.0e6).abs() < 0.05e6, "mean {mean}");
        assert!(delays
            .iter()
            .all(|d| (3 * MS..=7 * MS + 100_000).contains(d)));
        let share = lost as f64 / 100_000.0;
        assert!((share - 0.05).abs() < 0.005, "loss {share}");
        // Closer than the jitter, packets still leave in order: some wait for the one before.
        let (close, _, _) = run_spaced(LinkProfile::wifi().up, 100_000, MS / 2);
        let close_mean = close.iter().sum::<i64>() as f64 / close.len() as f64;
        assert!(close_mean > mean && close_mean < 6.0e6, "{close_mean}");
    }

    #[test]
    fn bursty_losses_come_in_runs_and_spikes_stall_the_link() {
        let (delays, lost, longest) = run(LinkProfile::bad().up, 100_000);
        let share = lost as f64 / 100_000.0;
        assert!((share - 0.2).abs() < 0.02, "loss {share}");
        assert!(longest >= 8, "bursts: longest run {longest}");
        assert!(
            delays.iter().any(|d| *d > 150 * MS),
            "a spike delayed packets"
        );
        let independent = Impairment {
            loss: GilbertElliott::bernoulli(0.2),
            ..Impairment::ideal()
        };
        let (_, _, longest_independent) = run(independent, 100_000);
        assert!(
            longest > longest_independent,
            "{longest} vs {longest_independent}"
        );
    }

    #[test]
    fn the_rate_limit_spaces_packets_and_drops_what_overflows_the_queue() {
        let mut channel = Channel::new(
            Impairment {
                rate_bps: 8_000_000, // a byte a microsecond
                queue_limit_ns: 10 * MS as u64,
                ..Impairment::ideal()
            },
            1,
        );
        let fates: Vec<Fate> = (0..30).map(|_| channel.offer(0, 1000)).collect();
        assert_eq!(fates[0], Fate::Deliver(MS / 1000 * 1000));
        assert_eq!(fates[1], Fate::Deliver(2 * MS));
        assert!(
            fates[20..].iter().all(|f| *f == Fate::Overflow),
            "{fates:?}"
        );
    }
}
