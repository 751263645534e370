//! Offset and drift of the local clock against fleet time, from four-timestamp samples.
//!
//! Causality gives every sample two exact constraints on the offset line θ(x) = fleet − local:
//! the probe cannot arrive before it was sent, so θ(t1) ≤ t2 − t1, and the reply cannot arrive
//! before it was sent, so θ(t4) ≥ t3 − t4. Queueing and jitter only ever loosen them. The
//! estimator therefore fits, over a window, the two *floors*: the highest line under every
//! "up" point (t1, t2 − t1) and the lowest line over every "down" point (t4, t3 − t4), with one
//! common slope, chosen so that the band between them is as wide as the data allow (the linear
//! programming skew estimate of Moon, Skelly and Towsley, 1999). The floors are the minimum-delay
//! selection done per direction: a probe that queued on the way back still pins the way out, so a
//! jittery link yields many more useful samples than selecting by round trip alone.
//!
//! The offset is the middle of the band and the drift its slope. Half the band's width is the
//! asymmetry no two-way method can see (the true time may sit anywhere between the floors), so it
//! is always part of the bound; on top of it come the uncertainty of the floors themselves and of
//! the slope, which also makes the bound widen during holdover, plus an allowance for oscillator
//! wander.
//!
//! Samples whose round trip is far above the window's minimum are rejected as delayed; samples
//! with a leg below its fitted floor (the path's asymmetry changed, or the fit is wrong) are
//! rejected as asymmetric, and when they persist the window starts over from them.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::model::ClockModel;

/// One exchange: t1 client send and t4 client receive in local time, t2 server receive and t3
/// server send in fleet time, all in nanoseconds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sample {
    /// Client send time, local (ns).
    pub t1_ns: i64,
    /// Server receive time, fleet (ns).
    pub t2_ns: i64,
    /// Server send time, fleet (ns).
    pub t3_ns: i64,
    /// Client receive time, local (ns).
    pub t4_ns: i64,
}

impl Sample {
    /// Round trip time spent on the network (server processing excluded).
    pub fn delay_ns(&self) -> i64 {
        (self.t4_ns - self.t1_ns) - (self.t3_ns - self.t2_ns)
    }
}

/// Tuning of the estimator and of how the published time follows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EstimatorConfig {
    /// Most samples kept.
    pub window: usize,
    /// Oldest sample kept, in seconds.
    pub window_span_s: f64,
    /// Samples needed before the first estimate.
    pub min_samples: usize,
    /// The largest drift a real oscillator has; the slope search stays within it.
    pub max_drift_ppm: f64,
    /// A sample whose delay exceeds this multiple of the window's minimum (plus 100 µs) is delayed.
    pub delay_reject_factor: f64,
    /// How far below its fitted floor a leg may fall before the sample counts as asymmetric.
    pub asymmetry_tolerance_ns: f64,
    /// This many asymmetric samples in a row mean the path changed: start over from them.
    pub reset_after: usize,
    /// Allowance for oscillator frequency wander, in ns/s²: the bound grows by ½·w·Δt² in holdover.
    pub wander_ns_per_s2: f64,
    /// Fastest rate at which the published time may be steered toward the estimate.
    pub max_slew_ppm: f64,
    /// The published time closes a gap over about this many seconds (unless `max_slew_ppm` caps it).
    pub slew_time_s: f64,
    /// A restarted client inherits the published model when it is within this of the estimate,
    /// and steps otherwise.
    pub step_threshold_ns: f64,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            window: 1200,
            window_span_s: 120.0,
            min_samples: 8,
            max_drift_ppm: 500.0,
            delay_reject_factor: 4.0,
            asymmetry_tolerance_ns: 20_000.0,
            reset_after: 8,
            wander_ns_per_s2: 10.0,
            max_slew_ppm: 500.0,
            slew_time_s: 1.0,
            step_threshold_ns: 10_000_000.0,
        }
    }
}

/// What the estimator did with a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The sample joined the window and the line was refitted.
    Accepted,
    /// Its round trip was far above the window's minimum.
    Delayed,
    /// One of its legs contradicts the fitted floors.
    Asymmetric,
    /// Asymmetric samples persisted; the window restarted from them.
    Restarted,
    /// Its timestamps are impossible (negative delay, or older than the newest sample).
    Invalid,
}

/// The estimator's current line: `fleet = local + offset + drift·(local − local_ref)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The local time the line is referred to (ns).
    pub local_ref_ns: i64,
    /// Fleet time minus local time at `local_ref_ns` (ns).
    pub offset_ns: f64,
    /// The slope of fleet minus local time against local time (dimensionless: 1e-6 is 1 ppm).
    pub drift: f64,
    /// Error bound at `local_ref_ns` (ns).
    pub bound_ns: f64,
    /// Linear widening of the bound away from `local_ref_ns`: the slope's uncertainty (ns/s).
    pub bound_growth_ns_per_s: f64,
    /// Quadratic widening of the bound (`½·w·Δ²`) for oscillator wander (ns/s²).
    pub wander_ns_per_s2: f64,
    /// Samples in the window the fit used.
    pub samples_used: usize,
    /// The smallest round trip delay in the window (ns).
    pub min_delay_ns: i64,
}

impl Estimate {
    /// Estimated fleet time and its bound at `local_ns`.
    pub fn fleet_at(&self, local_ns: i64) -> (i64, f64) {
        let elapsed = (local_ns - self.local_ref_ns) as f64;
        let seconds = elapsed.abs() * 1e-9;
        let correction = self.offset_ns + self.drift * elapsed;
        let bound = self.bound_ns
            + self.bound_growth_ns_per_s * seconds
            + 0.5 * self.wander_ns_per_s2 * seconds * seconds;
        (local_ns + correction.round() as i64, bound)
    }
}

/// The excess above the floor of the k-th closest point estimates how well the data pin a floor.
const FLOOR_RESOLUTION_RANK: usize = 4;
const DELAY_REJECT_SLACK_NS: f64 = 100_000.0;
const SEARCH_ITERATIONS: usize = 64;

/// Fits the offset and drift of the local clock against fleet time over a window of samples.
pub struct Estimator {
    config: EstimatorConfig,
    samples: VecDeque<Sample>,
    suspects: Vec<Sample>,
    fit: Option<Fit>,
    estimate: Option<Estimate>,
}

impl Estimator {
    /// An estimator with no samples yet.
    pub fn new(config: EstimatorConfig) -> Self {
        Self {
            config,
            samples: VecDeque::new(),
            suspects: Vec::new(),
            fit: None,
            estimate: None,
        }
    }

    /// The estimator's tuning.
    pub fn config(&self) -> &EstimatorConfig {
        &self.config
    }

    /// The current estimate, once `min_samples` samples are in.
    pub fn estimate(&self) -> Option<&Estimate> {
        self.estimate.as_ref()
    }

    /// Forgets every sample, e.g. when the server's time line changed.
    pub fn reset(&mut self) {
        self.samples.clear();
        self.suspects.clear();
        self.fit = None;
        self.estimate = None;
    }

    /// Judges one sample and, when it is accepted, adds it to the window and refits the line.
    pub fn add(&mut self, sample: Sample) -> Verdict {
        let newest = self.samples.back().map(|last| last.t4_ns);
        if sample.delay_ns() < 0
            || sample.t4_ns < sample.t1_ns
            || newest.is_some_and(|t4| sample.t4_ns < t4)
        {
            return Verdict::Invalid;
        }
        if let Some(min_delay) = self.samples.iter().map(Sample::delay_ns).min() {
            let limit = self.config.delay_reject_factor * min_delay as f64 + DELAY_REJECT_SLACK_NS;
            if sample.delay_ns() as f64 > limit {
                return Verdict::Delayed;
            }
        }
        if self.contradicts_floors(&sample) {
            self.suspects.push(sample);
            if self.suspects.len() < self.config.reset_after.max(1) {
                return Verdict::Asymmetric;
            }
            self.samples = self.suspects.drain(..).collect();
            self.refit();
            return Verdict::Restarted;
        }
        self.suspects.clear();
        self.samples.push_back(sample);
        let span_ns = (self.config.window_span_s * 1e9) as i64;
        while self.samples.len() > self.config.window.max(2)
            || self
                .samples
                .front()
                .is_some_and(|oldest| sample.t4_ns - oldest.t1_ns > span_ns)
        {
            self.samples.pop_front();
        }
        self.refit();
        Verdict::Accepted
    }

    fn contradicts_floors(&self, sample: &Sample) -> bool {
        let Some(fit) = &self.fit else { return false };
        let allowance = |at: i64| {
            let seconds = (at - fit.local_ref_ns).abs() as f64 * 1e-9;
            self.config.asymmetry_tolerance_ns
                + fit.resolution_ns
                + fit.slope_uncertainty * 1e9 * seconds
        };
        let floor = |at_ref: f64, at: i64| at_ref + fit.slope * (at - fit.local_ref_ns) as f64;
        let up = (sample.t2_ns - sample.t1_ns) as f64;
        let down = (sample.t3_ns - sample.t4_ns) as f64;
        up < floor(fit.upper_ns, sample.t1_ns) - allowance(sample.t1_ns)
            || down > floor(fit.lower_ns, sample.t4_ns) + allowance(sample.t4_ns)
    }

    fn refit(&mut self) {
        if self.samples.len() < self.config.min_samples.max(2) {
            self.fit = None;
            self.estimate = None;
            return;
        }
        let fit = Floors::new(&self.samples).fit(self.config.max_drift_ppm * 1e-6);
        self.estimate = Some(Estimate {
            local_ref_ns: fit.local_ref_ns,
            offset_ns: (fit.upper_ns + fit.lower_ns) / 2.0,
            drift: fit.slope,
            bound_ns: fit.bound_ns,
            bound_growth_ns_per_s: fit.slope_uncertainty * 1e9,
            wander_ns_per_s2: self.config.wander_ns_per_s2,
            samples_used: self.samples.len(),
            min_delay_ns: self.samples.iter().map(Sample::delay_ns).min().unwrap_or(0),
        });
        self.fit = Some(fit);
    }
}

/// The window's constraints relative to its newest local time, in f64 nanoseconds.
struct Floors {
    local_ref_ns: i64,
    value_ref_ns: i64,
    /// (local time − ref, upper bound on θ − value_ref), all at or before the reference.
    up: Vec<(f64, f64)>,
    down: Vec<(f64, f64)>,
    /// Only the lower hull of the up points can touch an up floor, and only the upper hull of
    /// the down points a down floor: searching the hulls is what keeps a refit cheap.
    up_hull: Vec<(f64, f64)>,
    down_hull: Vec<(f64, f64)>,
}

struct Fit {
    local_ref_ns: i64,
    /// The up floor and the down floor at the reference, fleet − local in ns.
    upper_ns: f64,
    lower_ns: f64,
    slope: f64,
    bound_ns: f64,
    slope_uncertainty: f64,
    resolution_ns: f64,
}

impl Floors {
    fn new(samples: &VecDeque<Sample>) -> Self {
        let local_ref_ns = samples.iter().map(|s| s.t4_ns).max().unwrap_or(0);
        let value_ref_ns = samples.back().map(|s| s.t2_ns - s.t1_ns).unwrap_or(0);
        let point = |x: i64, y: i64| ((x - local_ref_ns) as f64, (y - value_ref_ns) as f64);
        let mut up: Vec<(f64, f64)> = samples
            .iter()
            .map(|s| point(s.t1_ns, s.t2_ns - s.t1_ns))
            .collect();
        let mut down: Vec<(f64, f64)> = samples
            .iter()
            .map(|s| point(s.t4_ns, s.t3_ns - s.t4_ns))
            .collect();
        up.sort_by(|a, b| a.0.total_cmp(&b.0));
        down.sort_by(|a, b| a.0.total_cmp(&b.0));
        let up_hull = hull(&up, 1.0);
        let down_hull = hull(&down, -1.0);
        Self {
            local_ref_ns,
            value_ref_ns,
            up,
            down,
            up_hull,
            down_hull,
        }
    }

    /// The highest line of slope `b` under every up point, at the reference.
    fn upper(&self, b: f64) -> f64 {
        self.up_hull
            .iter()
            .map(|&(x, y)| y - b * x)
            .fold(f64::INFINITY, f64::min)
    }

    /// The lowest line of slope `b` over every down point, at the reference.
    fn lower(&self, b: f64) -> f64 {
        self.down_hull
            .iter()
            .map(|&(x, y)| y - b * x)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn width(&self, b: f64) -> f64 {
        self.upper(b) - self.lower(b)
    }

    fn fit(&self, max_slope: f64) -> Fit {
        let slope = maximise_concave(|b| self.width(b), -max_slope, max_slope);
        let resolution_ns = floor_resolution(&self.up, slope, self.upper(slope), 1.0)
            + floor_resolution(&self.down, slope, self.lower(slope), -1.0);
        // Slopes whose band is narrower by no more than the floors' own resolution fit as well.
        let threshold = self.width(slope) - resolution_ns;
        let slope_high = superlevel_edge(|b| self.width(b) >= threshold, slope, max_slope);
        let slope_low = superlevel_edge(|b| self.width(b) >= threshold, slope, -max_slope);
        let upper = self.upper(slope);
        let lower = self.lower(slope);
        let offset = (upper + lower) / 2.0;
        // Both floors rise with the slope (every point precedes the reference), so the extreme
        // plausible slopes give the extreme plausible offsets.
        let highest = self.upper(slope_high);
        let lowest = self.lower(slope_low);
        Fit {
            local_ref_ns: self.local_ref_ns,
            upper_ns: upper + self.value_ref_ns as f64,
            lower_ns: lower + self.value_ref_ns as f64,
            slope,
            bound_ns: (highest - offset).max(offset - lowest),
            slope_uncertainty: (slope_high - slope).max(slope - slope_low),
            resolution_ns,
        }
    }
}

/// The lower (`side` +1) or upper (`side` −1) convex hull of points sorted by x (monotone chain).
fn hull(points: &[(f64, f64)], side: f64) -> Vec<(f64, f64)> {
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for &p in points {
        while let [.., o, a] = hull[..] {
            let turn = (a.0 - o.0) * (p.1 - o.1) - (a.1 - o.1) * (p.0 - o.0);
            if side * turn > 0.0 {
                break;
            }
            hull.pop();
        }
        hull.push(p);
    }
    hull
}

/// The excess over the floor of the `FLOOR_RESOLUTION_RANK`-th closest point; `side` is +1 for
/// points above their floor (up), −1 for points below it (down).
fn floor_resolution(points: &[(f64, f64)], slope: f64, floor: f64, side: f64) -> f64 {
    let mut excess: Vec<f64> = points
        .iter()
        .map(|&(x, y)| side * (y - slope * x - floor))
        .collect();
    let rank = FLOOR_RESOLUTION_RANK.min(excess.len() - 1);
    excess.select_nth_unstable_by(rank, f64::total_cmp);
    excess[rank].max(0.0)
}

/// Golden-section search for the maximum of a concave function on [low, high].
fn maximise_concave(f: impl Fn(f64) -> f64, mut low: f64, mut high: f64) -> f64 {
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let mut a = high - ratio * (high - low);
    let mut b = low + ratio * (high - low);
    let (mut fa, mut fb) = (f(a), f(b));
    for _ in 0..SEARCH_ITERATIONS {
        if fa < fb {
            low = a;
            a = b;
            fa = fb;
            b = low + ratio * (high - low);
            fb = f(b);
        } else {
            high = b;
            b = a;
            fb = fa;
            a = high - ratio * (high - low);
            fa = f(a);
        }
    }
    (low + high) / 2.0
}

/// The point between `inside` (where `holds`) and `limit` where `holds` stops, by bisection;
/// `limit` itself when it still holds there.
fn superlevel_edge(holds: impl Fn(f64) -> bool, mut inside: f64, limit: f64) -> f64 {
    if holds(limit) {
        return limit;
    }
    let mut outside = limit;
    for _ in 0..SEARCH_ITERATIONS {
        let middle = (inside + outside) / 2.0;
        if holds(middle) {
            inside = middle;
        } else {
            outside = middle;
        }
    }
    outside
}

/// The next published model: the estimate itself on a `step` (or when nothing was published
/// yet), otherwise a line that continues `previous` without a jump and slews toward the estimate
/// at a bounded rate.
pub fn steer(
    previous: &ClockModel,
    estimate: &Estimate,
    local_now_ns: i64,
    step: bool,
    config: &EstimatorConfig,
) -> ClockModel {
    let (target_ns, target_bound) = estimate.fleet_at(local_now_ns);
    let stepped = ClockModel {
        local_ref_ns: local_now_ns,
        fleet_ref_ns: target_ns,
        rate: 1.0 + estimate.drift,
        slew_rate: 0.0,
        slew_until_ns: local_now_ns,
        bound_ns: target_bound,
        bound_growth_ns_per_s: estimate.bound_growth_ns_per_s,
        bound_wander_ns_per_s2: estimate.wander_ns_per_s2,
        samples_used: u32::try_from(estimate.samples_used).unwrap_or(u32::MAX),
        min_delay_ns: estimate.min_delay_ns,
        last_sync_ns: estimate.local_ref_ns,
        synced: true,
        local_clock: previous.local_clock,
    };
    if step || !previous.synced {
        return stepped;
    }
    let current_ns = previous.fleet_time(local_now_ns).ns;
    let gap = (target_ns - current_ns) as f64;
    if gap == 0.0 {
        return stepped;
    }
    let max_slew = config.max_slew_ppm.clamp(1e-3, 1e5) * 1e-6;
    let slew_rate = (gap / (config.slew_time_s.max(1e-3) * 1e9)).clamp(-max_slew, max_slew);
    ClockModel {
        fleet_ref_ns: current_ns,
        slew_rate,
        slew_until_ns: local_now_ns.saturating_add((gap / slew_rate).ceil() as i64),
        // Until the slew ends the published time is off the estimate by at most the gap.
        bound_ns: target_bound + gap.abs(),
        ..stepped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::SplitMix64;

    /// A synthetic link between a server clock (the truth) and a skewed local clock.
    struct Link {
        offset_ns: f64,
        drift: f64,
        up_ns: (f64, f64),
        down_ns: (f64, f64),
        rng: SplitMix64,
    }

    impl Link {
        fn new(seed: u64, up_ns: (f64, f64), down_ns: (f64, f64)) -> Self {
            // local = fleet·(1 + 40 ppm) + 37 ms
            Self {
                offset_ns: 37e6,
                drift: 40e-6,
                up_ns,
                down_ns,
                rng: SplitMix64::new(seed),
            }
        }

        fn local(&self, fleet_ns: f64) -> i64 {
            (fleet_ns * (1.0 + self.drift) + self.offset_ns) as i64
        }

        /// The true fleet time at local time `local_ns`.
        fn truth(&self, local_ns: i64) -> f64 {
            (local_ns as f64 - self.offset_ns) / (1.0 + self.drift)
        }

        fn leg(&mut self, (base, jitter): (f64, f64)) -> f64 {
            base + jitter * self.rng.next_f64()
        }

        fn exchange(&mut self, fleet_send_ns: f64) -> Sample {
            let up = self.leg(self.up_ns);
            let down = self.leg(self.down_ns);
            let t2 = fleet_send_ns + up;
            let t3 = t2 + 20_000.0;
            Sample {
                t1_ns: self.local(fleet_send_ns),
                t2_ns: t2 as i64,
                t3_ns: t3 as i64,
                t4_ns: self.local(t3 + down),
            }
        }
    }

    fn run(
        link: &mut Link,
        estimator: &mut Estimator,
        from_s: f64,
        seconds: f64,
        rate_hz: f64,
        loss: f64,
    ) {
        let steps = (seconds * rate_hz) as usize;
        for step in 0..steps {
            let sample = link.exchange((from_s + step as f64 / rate_hz) * 1e9 + 1e12);
            if link.rng.next_f64() >= loss {
                estimator.add(sample);
            }
        }
    }

    fn error_and_bound(link: &Link, estimator: &Estimator, local_ns: i64) -> (f64, f64) {
        let (fleet, bound) = estimator.estimate().expect("synced").fleet_at(local_ns);
        (fleet as f64 - link.truth(local_ns), bound)
    }

    const WIFI_UP: (f64, f64) = (3e6, 4e6);
    const WIFI_DOWN: (f64, f64) = (3e6, 4e6);

    #[test]
    fn recovers_offset_and_drift_through_a_jittery_lossy_link() {
        for seed in 0..8 {
            let mut link = Link::new(seed, WIFI_UP, WIFI_DOWN);
            let mut estimator = Estimator::new(EstimatorConfig::default());
            run(&mut link, &mut estimator, 0.0, 60.0, 20.0, 0.1);
            let estimate = *estimator.estimate().expect("synced");
            let (error, bound) = error_and_bound(&link, &estimator, estimate.local_ref_ns);
            assert!(error.abs() < 50_000.0, "seed {seed}: error {error} ns");
            assert!(
                error.abs() <= bound,
                "seed {seed}: error {error} ns outside bound {bound} ns"
            );
            let drift_error = estimate.drift - (1.0 / (1.0 + link.drift) - 1.0);
            assert!(
                drift_error.abs() < 0.5e-6,
                "seed {seed}: drift off by {drift_error}"
            );
            assert!(
                drift_error.abs() * 1e9 <= estimate.bound_growth_ns_per_s,
                "seed {seed}: drift error above its uncertainty"
            );
        }
    }

    #[test]
    fn bound_contains_the_truth_at_every_sample_from_the_first_estimate_on() {
        for seed in 0..4 {
            let mut link = Link::new(100 + seed, WIFI_UP, WIFI_DOWN);
            let mut estimator = Estimator::new(EstimatorConfig::default());
            for step in 0..1200 {
                let sample = link.exchange(step as f64 * 50e6 + 1e12);
                estimator.add(sample);
                if estimator.estimate().is_some() {
                    let (error, bound) = error_and_bound(&link, &estimator, sample.t4_ns);
                    assert!(
                        error.abs() <= bound,
                        "seed {seed} step {step}: error {error} outside bound {bound}"
                    );
                }
            }
        }
    }

    #[test]
    fn asymmetric_link_error_is_covered_by_the_bound() {
        // 2 ms out, 8 ms back: any two-way method is 3 ms off, and the bound must say so.
        let mut link = Link::new(7, (2e6, 0.2e6), (8e6, 0.2e6));
        let mut estimator = Estimator::new(EstimatorConfig::default());
        run(&mut link, &mut estimator, 0.0, 30.0, 20.0, 0.0);
        let (error, bound) = error_and_bound(
            &link,
            &estimator,
            estimator.estimate().expect("synced").local_ref_ns,
        );
        assert!((error.abs() - 3e6).abs() < 0.1e6, "error {error}");
        assert!(error.abs() <= bound, "error {error} outside bound {bound}");
    }

    #[test]
    fn holdover_bound_widens_and_keeps_containing_the_truth() {
        let mut link = Link::new(3, WIFI_UP, WIFI_DOWN);
        let mut estimator = Estimator::new(EstimatorConfig::default());
        run(&mut link, &mut estimator, 0.0, 30.0, 20.0, 0.05);
        let reference = estimator.estimate().expect("synced").local_ref_ns;
        let mut last_bound = 0.0;
        for second in 0..=60 {
            let (error, bound) =
                error_and_bound(&link, &estimator, reference + second * 1_000_000_000);
            assert!(
                error.abs() <= bound,
                "{second} s into holdover: error {error} outside bound {bound}"
            );
            assert!(bound > last_bound);
            last_bound = bound;
        }
    }

    #[test]
    fn delayed_samples_are_rejected() {
        let mut link = Link::new(4, (1e6, 0.1e6), (1e6, 0.1e6));
        let mut estimator = Estimator::new(EstimatorConfig::default());
        run(&mut link, &mut estimator, 0.0, 5.0, 20.0, 0.0);
        let mut late = link.exchange(5.0e9 + 1e12);
        late.t4_ns += 50_000_000;
        assert_eq!(estimator.add(late), Verdict::Delayed);
    }

    #[test]
    fn a_lasting_change_of_path_asymmetry_restarts_the_window() {
        let mut link = Link::new(5, (4e6, 0.1e6), (4e6, 0.1e6));
        let mut estimator = Estimator::new(EstimatorConfig::default());
        run(&mut link, &mut estimator, 0.0, 10.0, 20.0, 0.0);
        // The way out becomes 3 ms faster: its leg now falls far below the fitted floor.
        link.up_ns = (1e6, 0.1e6);
        let verdicts: Vec<Verdict> = (0..8)
            .map(|i| estimator.add(link.exchange((10.0 + i as f64 * 0.05) * 1e9 + 1e12)))
            .collect();
        assert!(
            verdicts[..7].iter().all(|v| *v == Verdict::Asymmetric),
            "{verdicts:?}"
        );
        assert_eq!(verdicts[7], Verdict::Restarted);
        run(&mut link, &mut estimator, 10.5, 5.0, 20.0, 0.0);
        let (error, bound) = error_and_bound(
            &link,
            &estimator,
            estimator.estimate().expect("synced").local_ref_ns,
        );
        assert!(error.abs() <= bound, "error {error} outside bound {bound}");
    }

    #[test]
    fn impossible_samples_are_invalid_and_no_estimate_comes_before_min_samples() {
        let mut estimator = Estimator::new(EstimatorConfig::default());
        let negative_delay = Sample {
            t1_ns: 0,
            t2_ns: 100,
            t3_ns: 1_000,
            t4_ns: 500,
        };
        assert_eq!(estimator.add(negative_delay), Verdict::Invalid);
        let mut link = Link::new(6, (1e6, 0.1e6), (1e6, 0.1e6));
        run(&mut link, &mut estimator, 0.0, 0.35, 20.0, 0.0);
        assert!(estimator.estimate().is_none());
        run(&mut link, &mut estimator, 0.35, 0.05, 20.0, 0.0);
        assert!(estimator.estimate().is_some());
    }

    #[test]
    fn first_model_steps_to_the_estimate_and_later_ones_slew_without_going_backwards() {
        let config = EstimatorConfig::default();
        let estimate = Estimate {
            local_ref_ns: 0,
            offset_ns: 1e9,
            drift: 0.0,
            bound_ns: 1_000.0,
            bound_growth_ns_per_s: 0.0,
            wander_ns_per_s2: 0.0,
            samples_used: 8,
            min_delay_ns: 0,
        };
        let unsynced = ClockModel::unsynced(crate::LocalClock::monotonic());
        let first = steer(&unsynced, &estimate, 0, false, &config);
        assert_eq!(first.fleet_time(0).ns, 1_000_000_000);
        // The next estimate says fleet time is 2 ms earlier: the published time must not jump back.
        let behind = Estimate {
            offset_ns: 1e9 - 2e6,
            ..estimate
        };
        let steered = steer(&first, &behind, 1_000_000, false, &config);
        let mut last = first.fleet_time(1_000_000).ns;
        assert_eq!(steered.fleet_time(1_000_000).ns, last);
        for step in 1..=10_000 {
            let local = 1_000_000 + step * 1_000_000;
            let now = steered.fleet_time(local).ns;
            assert!(now >= last);
            let (target, _) = behind.fleet_at(local);
            assert!((now - target).unsigned_abs() <= steered.fleet_time(local).bound_ns);
            last = now;
        }
        // 2 ms at 500 ppm takes 4 s; after it the published time is the estimate.
        assert_eq!(
            steered.fleet_time(6_000_000_000).ns,
            behind.fleet_at(6_000_000_000).0
        );
    }
}
