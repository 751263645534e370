//! Percentiles of latency samples, shared by the benchmarks.

#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Percentiles {
    pub p50_ns: u64,
    pub p99_ns: u64,
    pub samples: usize,
}

impl Percentiles {
    /// `None` when there are no samples.
    pub fn of(mut samples: Vec<u64>) -> Option<Self> {
        if samples.is_empty() {
            return None;
        }
        samples.sort_unstable();
        let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
        Some(Self {
            p50_ns: at(0.50),
            p99_ns: at(0.99),
            samples: samples.len(),
        })
    }
}

/// CLOCK_MONOTONIC in ns.
pub fn now_ns() -> u64 {
    flotilla_demo::monotonic_ns()
}
