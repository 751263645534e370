//! The published clock model: a line from local time to fleet time, with an error bound that
//! widens from its reference point. Readers evaluate it; only the client's estimator writes it.

use serde::{Deserialize, Serialize};

use crate::local_clock::LocalClock;

/// A fleet time reading: `ns` is within `bound_ns` of the server's clock.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FleetTime {
    /// Fleet time (ns).
    pub ns: i64,
    /// How far it may be from the server's clock (ns).
    pub bound_ns: u64,
}

/// `fleet(local) = fleet_ref + rate·Δ + slew_rate·min(Δ, slew_until − local_ref)`, Δ = local − local_ref.
///
/// The slew term lets the published time converge on a new estimate without a jump: the line
/// starts where the previous one was at `local_ref` and runs slightly fast or slow until
/// `slew_until_ns`, where it meets the estimate. `rate + slew_rate` is always positive, so fleet
/// time never goes backwards.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClockModel {
    /// The local time the line starts at (ns).
    pub local_ref_ns: i64,
    /// Fleet time at `local_ref_ns` (ns).
    pub fleet_ref_ns: i64,
    /// d(fleet)/d(local): 1 + the estimated drift of fleet time against the local clock.
    pub rate: f64,
    /// Extra rate, positive or negative, while the line slews toward the estimate.
    pub slew_rate: f64,
    /// Local time at which the slew ends (ns).
    pub slew_until_ns: i64,
    /// Error bound at `local_ref_ns`.
    pub bound_ns: f64,
    /// Linear widening of the bound: the drift estimate's uncertainty.
    pub bound_growth_ns_per_s: f64,
    /// Quadratic widening of the bound (`½·w·Δ²`): how fast a real oscillator's frequency may wander.
    pub bound_wander_ns_per_s2: f64,
    /// Samples the estimate behind this model used.
    pub samples_used: u32,
    /// The smallest round trip delay in the estimator's window.
    pub min_delay_ns: i64,
    /// Local time of the newest sample behind this model.
    pub last_sync_ns: i64,
    /// Whether the model comes from an estimate; an unsynced one gives no fleet time.
    pub synced: bool,
    /// The local clock every reader must apply to get `local` (synthetic skew in tests).
    pub local_clock: LocalClock,
}

impl ClockModel {
    /// The model before the first sync: readers get `NotSynced`.
    pub fn unsynced(local_clock: LocalClock) -> Self {
        Self {
            local_ref_ns: 0,
            fleet_ref_ns: 0,
            rate: 1.0,
            slew_rate: 0.0,
            slew_until_ns: 0,
            bound_ns: f64::INFINITY,
            bound_growth_ns_per_s: 0.0,
            bound_wander_ns_per_s2: 0.0,
            samples_used: 0,
            min_delay_ns: 0,
            last_sync_ns: 0,
            synced: false,
            local_clock,
        }
    }

    /// Fleet time and its bound at local time `local_now_ns` (clamped to the reference, so that a
    /// reading never precedes the model it came from).
    pub fn fleet_time(&self, local_now_ns: i64) -> FleetTime {
        let elapsed = local_now_ns.saturating_sub(self.local_ref_ns).max(0);
        let slewing = elapsed.min(self.slew_until_ns.saturating_sub(self.local_ref_ns).max(0));
        let advance = elapsed as f64 * self.rate + slewing as f64 * self.slew_rate;
        let seconds = elapsed as f64 * 1e-9;
        let bound = self.bound_ns
            + self.bound_growth_ns_per_s * seconds
            + 0.5 * self.bound_wander_ns_per_s2 * seconds * seconds;
        FleetTime {
            ns: self.fleet_ref_ns.saturating_add(advance.round() as i64),
            bound_ns: bound.ceil().min(u64::MAX as f64) as u64,
        }
    }

    /// How fast the local clock runs against fleet time, in ppm (positive: local runs fast).
    pub fn drift_ppm(&self) -> f64 {
        (1.0 / self.rate - 1.0) * 1e6
    }

    /// Local time minus fleet time at `local_now_ns` (positive: the local clock is ahead).
    pub fn offset_ns(&self, local_now_ns: i64) -> i64 {
        local_now_ns - self.fleet_time(local_now_ns).ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> ClockModel {
        ClockModel {
            local_ref_ns: 1_000_000_000,
            fleet_ref_ns: 5_000_000_000,
            rate: 1.0 - 40e-6,
            slew_rate: 100e-6,
            slew_until_ns: 2_000_000_000,
            bound_ns: 1_000.0,
            bound_growth_ns_per_s: 500.0,
            bound_wander_ns_per_s2: 20.0,
            synced: true,
            ..ClockModel::unsynced(LocalClock::monotonic())
        }
    }

    #[test]
    fn fleet_time_follows_the_rate_and_slews_only_until_the_slew_ends() {
        let model = model();
        assert_eq!(model.fleet_time(1_000_000_000).ns, 5_000_000_000);
        // 0.5 s into the slew: rate plus half the slew.
        assert_eq!(
            model.fleet_time(1_500_000_000).ns,
            5_000_000_000 + 500_000_000 - 20_000 + 50_000
        );
        // 3 s in: the slew stopped after 1 s.
        assert_eq!(
            model.fleet_time(4_000_000_000).ns,
            5_000_000_000 + 3_000_000_000 - 120_000 + 100_000
        );
    }

    #[test]
    fn bound_widens_linearly_with_drift_uncertainty_and_quadratically_with_wander() {
        let model = model();
        assert_eq!(model.fleet_time(1_000_000_000).bound_ns, 1_000);
        assert_eq!(
            model.fleet_time(11_000_000_000).bound_ns,
            1_000 + 5_000 + 1_000
        );
    }

    #[test]
    fn readings_before_the_reference_are_clamped_to_it() {
        let model = model();
        assert_eq!(model.fleet_time(0), model.fleet_time(1_000_000_000));
    }

    #[test]
    fn drift_and_offset_are_reported_from_the_local_clock_point_of_view() {
        let model = model();
        assert!((model.drift_ppm() - 40.0016).abs() < 1e-3);
        assert_eq!(model.offset_ns(1_000_000_000), -4_000_000_000);
    }
}
