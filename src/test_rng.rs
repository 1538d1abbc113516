//! Deterministic pseudo-random numbers for unit tests (one LCG instead of a
//! copy per test), so randomised tests are reproducible without a crate.

/// Values in [-1, 1) from a 64-bit LCG started at `seed`.
pub(crate) fn signed(mut seed: u64) -> impl FnMut() -> f32 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
    }
}
