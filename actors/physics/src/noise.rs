//! Seeded random streams: every random process draws from its own ChaCha stream of one seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The stream `stream` of `seed`: independent of the other streams and reproducible.
pub(crate) fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// A standard normal sample (Box-Muller).
pub(crate) fn standard_normal(rng: &mut impl Rng) -> f64 {
    // 1 - u lies in (0, 1], so the logarithm is finite.
    let u: f64 = 1.0 - rng.gen::<f64>();
    let v: f64 = rng.gen();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// Stream numbers, one per random process, so adding one never shifts another.
pub(crate) mod streams {
    pub const GUSTS: u64 = 1;
    pub const WAVES: u64 = 2;
    /// Camera `k` draws from `CAMERA_BASE + k`.
    pub const CAMERA_BASE: u64 = 100;
}
