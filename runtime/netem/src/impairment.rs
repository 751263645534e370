//! What one direction of an emulated link does to the packets that cross it, and the named
//! profiles a run picks from (`lan`, `wifi`, `bad`).

use serde::{Deserialize, Serialize};

/// Bursty loss after Gilbert and Elliott: a two-state chain stepped once per packet. In the good
/// state a packet is lost with `loss_good`, in the bad state with `loss_bad`; the chain moves from
/// good to bad with `to_bad` and back with `to_good`. Mean loss is
/// `(to_good * loss_good + to_bad * loss_bad) / (to_bad + to_good)`, mean burst length (packets
/// in the bad state) `1 / to_good`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GilbertElliott {
    /// Probability per packet of moving from the good to the bad state.
    pub to_bad: f64,
    /// Probability per packet of moving from the bad to the good state.
    pub to_good: f64,
    /// Loss probability in the good state.
    pub loss_good: f64,
    /// Loss probability in the bad state.
    pub loss_bad: f64,
}

impl GilbertElliott {
    /// Independent losses with probability `loss` (both states alike).
    pub fn bernoulli(loss: f64) -> Self {
        Self {
            to_bad: 0.0,
            to_good: 1.0,
            loss_good: loss,
            loss_bad: loss,
        }
    }

    /// No loss at all.
    pub fn none() -> Self {
        Self::bernoulli(0.0)
    }

    /// Losses of mean rate `mean` in bursts of `burst` packets on average: every packet of a
    /// burst is lost, none outside one.
    pub fn bursty(mean: f64, burst: f64) -> Self {
        let to_good = 1.0 / burst.max(1.0);
        // Stationary share of the bad state: to_bad / (to_bad + to_good) = mean.
        let to_bad = if mean >= 1.0 {
            1.0
        } else {
            (mean * to_good / (1.0 - mean)).min(1.0)
        };
        Self {
            to_bad,
            to_good,
            loss_good: 0.0,
            loss_bad: 1.0,
        }
    }

    /// The long-run share of packets lost.
    pub fn mean_loss(&self) -> f64 {
        let total = self.to_bad + self.to_good;
        if total <= 0.0 {
            return self.loss_good;
        }
        (self.to_good * self.loss_good + self.to_bad * self.loss_bad) / total
    }
}

/// One direction of a link.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Impairment {
    /// Mean one-way delay (ns).
    pub delay_ns: u64,
    /// Half-width of the uniform jitter around the delay (ns). Packets still leave in order: a
    /// WiFi link delays a queue, it does not shuffle it.
    pub jitter_ns: u64,
    /// Losses.
    pub loss: GilbertElliott,
    /// Link rate (bits per second); 0 for unlimited.
    pub rate_bps: u64,
    /// A packet that would wait longer than this in the rate limiter's queue is dropped (ns).
    pub queue_limit_ns: u64,
    /// Mean time between delay spikes (ns); 0 for none. Spikes start at exponentially
    /// distributed times.
    pub spike_every_ns: u64,
    /// How long a spike stalls the link (ns): what arrives during it leaves after it.
    pub spike_ns: u64,
}

impl Impairment {
    /// A perfect direction: no delay, loss or limit.
    pub fn ideal() -> Self {
        Self {
            delay_ns: 0,
            jitter_ns: 0,
            loss: GilbertElliott::none(),
            rate_bps: 0,
            queue_limit_ns: 0,
            spike_every_ns: 0,
            spike_ns: 0,
        }
    }
}

/// Both directions of a host's link to the hub: `up` from the host, `down` to it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkProfile {
    /// Packets the host sends.
    pub up: Impairment,
    /// Packets the host receives.
    pub down: Impairment,
}

/// The names [`LinkProfile::named`] knows.
pub const PROFILE_NAMES: [&str; 4] = ["ideal", "lan", "wifi", "bad"];

const MS: u64 = 1_000_000;

impl LinkProfile {
    /// The same impairment both ways.
    pub fn symmetric(impairment: Impairment) -> Self {
        Self {
            up: impairment,
            down: impairment,
        }
    }

    /// No impairment at all.
    pub fn ideal() -> Self {
        Self::symmetric(Impairment::ideal())
    }

    /// A wired LAN: 0.1 ms each way, 20 µs jitter, no loss, 1 Gbit/s.
    pub fn lan() -> Self {
        Self::symmetric(Impairment {
            delay_ns: 100_000,
            jitter_ns: 20_000,
            rate_bps: 1_000_000_000,
            queue_limit_ns: 50 * MS,
            ..Impairment::ideal()
        })
    }

    /// Pool WiFi: 5 ms ± 2 ms each way, 5 % of packets lost (independently), 20 Mbit/s.
    pub fn wifi() -> Self {
        Self::symmetric(Impairment {
            delay_ns: 5 * MS,
            jitter_ns: 2 * MS,
            loss: GilbertElliott::bernoulli(0.05),
            rate_bps: 20_000_000,
            queue_limit_ns: 200 * MS,
            ..Impairment::ideal()
        })
    }

    /// A bad WiFi: 10 ms ± 5 ms, 20 % of packets lost in bursts of 3 on average, the link stalled
    /// for 200 ms every 5 s on average, 5 Mbit/s.
    pub fn bad() -> Self {
        Self::symmetric(Impairment {
            delay_ns: 10 * MS,
            jitter_ns: 5 * MS,
            loss: GilbertElliott::bursty(0.20, 3.0),
            rate_bps: 5_000_000,
            queue_limit_ns: 500 * MS,
            spike_every_ns: 5_000 * MS,
            spike_ns: 200 * MS,
        })
    }

    /// The profile of this name (one of [`PROFILE_NAMES`]).
    pub fn named(name: &str) -> Option<Self> {
        match name {
            "ideal" => Some(Self::ideal()),
            "lan" => Some(Self::lan()),
            "wifi" => Some(Self::wifi()),
            "bad" => Some(Self::bad()),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bursty_loss_has_the_mean_it_was_made_with() {
        let model = GilbertElliott::bursty(0.2, 3.0);
        assert!((model.mean_loss() - 0.2).abs() < 1e-12);
        assert!((1.0 / model.to_good - 3.0).abs() < 1e-12);
        assert!((GilbertElliott::bernoulli(0.05).mean_loss() - 0.05).abs() < 1e-12);
    }

    #[test]
    fn every_name_has_a_profile_and_nothing_else_does() {
        for name in PROFILE_NAMES {
            assert!(LinkProfile::named(name).is_some(), "{name}");
        }
        assert!(LinkProfile::named("wfi").is_none());
    }
}
