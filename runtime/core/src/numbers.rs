//! Every number taken from the command line (the CLI's and every actor's, which a manifest
//! gives) is checked here, once, by clap's `value_parser`: finite, in its range, with the range
//! in the error. What passes is safe for `Duration::from_secs_f64`, deadlines and rates.

use std::ops::RangeInclusive;

/// Simulation seconds per wall second (`sim --speed`): faster livelocks the pool's pacer.
pub const SPEED: RangeInclusive<f64> = 0.01..=100.0;
/// Wall-clock limits such as `sim --timeout`, seconds: up to a week.
pub const WALL_SECONDS: RangeInclusive<f64> = 0.001..=604_800.0;
/// Simulated durations such as `--sim-seconds`: up to a week of pool time.
pub const SIM_SECONDS: RangeInclusive<f64> = 0.001..=604_800.0;
/// The chaos period (`kill-every=`): a kill at most every 10 ms, at least once a day.
pub const CHAOS_PERIOD_SECONDS: RangeInclusive<f64> = 0.01..=86_400.0;
/// Rates of actors' loops, Hz.
pub const RATE_HZ: RangeInclusive<f64> = 0.001..=10_000.0;
/// Boat speeds, m/s.
pub const BOAT_SPEED: RangeInclusive<f64> = 0.001..=10.0;

/// Positions in the pool frame, m: far beyond any pool, short of losing precision.
pub const POOL_COORDINATE_M: RangeInclusive<f64> = -10_000.0..=10_000.0;
/// Wave heights, m, crest to trough: 0 (none modelled) up to full-scale storms.
pub const WAVE_HEIGHT_M: RangeInclusive<f64> = 0.0..=30.0;
/// Fractions such as a winch's tension (0 slack, 1 full).
pub const FRACTION: RangeInclusive<f64> = 0.0..=1.0;

/// `text` as a finite number in `range`, or an error that names the range and `unit`.
pub fn in_range(text: &str, range: &RangeInclusive<f64>, unit: &str) -> Result<f64, String> {
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number ({})", describe(range, unit)))?;
    check(value, range, unit).map_err(|e| format!("`{text}` {e}"))
}

/// `value` if it is finite and in `range`; else why not, with the range.
pub fn check(value: f64, range: &RangeInclusive<f64>, unit: &str) -> Result<f64, String> {
    if value.is_finite() && range.contains(&value) {
        Ok(value)
    } else {
        Err(format!("is out of range ({})", describe(range, unit)))
    }
}

fn describe(range: &RangeInclusive<f64>, unit: &str) -> String {
    format!("{unit} in [{}, {}]", range.start(), range.end())
}

/// `sim --speed`.
pub fn speed(text: &str) -> Result<f64, String> {
    in_range(text, &SPEED, "simulation seconds per wall second")
}

/// Wall-clock seconds (`sim --timeout`).
pub fn wall_seconds(text: &str) -> Result<f64, String> {
    in_range(text, &WALL_SECONDS, "wall seconds")
}

/// Simulated seconds (`--sim-seconds`, actors' durations in pool time).
pub fn sim_seconds(text: &str) -> Result<f64, String> {
    in_range(text, &SIM_SECONDS, "simulated seconds")
}

/// A loop rate in Hz.
pub fn rate_hz(text: &str) -> Result<f64, String> {
    in_range(text, &RATE_HZ, "Hz")
}

/// A boat speed in m/s.
pub fn boat_speed(text: &str) -> Result<f64, String> {
    in_range(text, &BOAT_SPEED, "m/s")
}

/// A position in the pool frame (m).
pub fn pool_coordinate(text: &str) -> Result<f64, String> {
    in_range(text, &POOL_COORDINATE_M, "m")
}

/// A wave height (m, crest to trough).
pub fn wave_height(text: &str) -> Result<f64, String> {
    in_range(text, &WAVE_HEIGHT_M, "m")
}

/// A fraction from 0 to 1.
pub fn fraction(text: &str) -> Result<f64, String> {
    in_range(text, &FRACTION, "a fraction")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_huge_tiny_and_negative_numbers_are_refused_with_the_range() {
        for text in [
            "inf", "-inf", "nan", "NaN", "1e300", "1e-300", "-1", "0", "x", "",
        ] {
            let error = wall_seconds(text).expect_err(text);
            assert!(error.contains("[0.001, 604800]"), "{text}: {error}");
        }
    }

    #[test]
    fn numbers_in_range_pass_unchanged() {
        assert_eq!(speed("6"), Ok(6.0));
        assert_eq!(speed("100"), Ok(100.0));
        assert!(speed("1e9").is_err());
        assert_eq!(wall_seconds(" 900 "), Ok(900.0));
    }

    proptest::proptest! {
        #[test]
        fn what_passes_is_safe_for_a_duration(value in proptest::num::f64::ANY) {
            if let Ok(seconds) = wall_seconds(&value.to_string()) {
                proptest::prop_assert!(std::time::Duration::try_from_secs_f64(seconds).is_ok());
            }
        }
    }
}
