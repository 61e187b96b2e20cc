//! Shared settings of the property tests (included with `mod`): arbitrary f64 values (NaN, infinities,
//! subnormals, zeros, huge magnitudes) mixed with physically plausible ones, and a deterministic
//! configuration: a fixed seed, no failure files, `PM_FUZZ_CASES` cases (default 256; the bench script
//! `benches/fuzz.py` runs 10^4 and more).
#![allow(dead_code)]

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngAlgorithm, RngSeed};

/// Cases per property: `PM_FUZZ_CASES`, default 256.
pub fn cases() -> u32 {
    std::env::var("PM_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(256)
}

/// The deterministic configuration.
pub fn config() -> Config {
    Config {
        cases: cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(0x0070_6d2d_6178_6973),
        max_shrink_iters: 2_000,
        ..Config::default()
    }
}

/// Any f64 bit class: NaN, +-inf, subnormal, zero, normal of any magnitude.
pub fn wild() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MIN_POSITIVE / 3.0),
        Just(-0.0),
        Just(f64::MAX),
        Just(-1e300),
        proptest::num::f64::ANY,
    ]
}

/// `wild()` a quarter of the time, else uniform in `[lo, hi]` (to reach the deep paths).
pub fn around(lo: f64, hi: f64) -> impl Strategy<Value = f64> + Clone {
    prop_oneof![1 => wild(), 3 => lo..=hi]
}

/// A measurement `(x_S, v_S, p_l, p_r)`: each channel wild or plausible.
pub fn measurement() -> impl Strategy<Value = [f64; 4]> + Clone {
    (
        around(-0.2, 0.5),
        around(-3.0, 3.0),
        around(1e4, 9e5),
        around(1e4, 9e5),
    )
        .prop_map(|(x, v, l, r)| [x, v, l, r])
}

/// A measurement near the working point (so runs of steps stay on the normal path).
pub fn plausible() -> impl Strategy<Value = [f64; 4]> + Clone {
    (0.02..0.28f64, -0.5..0.5f64, 2e5..6e5f64, 2e5..6e5f64).prop_map(|(x, v, l, r)| [x, v, l, r])
}
