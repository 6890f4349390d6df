//! The planner's one source of deterministic pseudo-random numbers.

/// The `x`-th output of SplitMix64 (Steele, Lea and Flood, 2014) seeded with `seed`: the
/// generator's state after `x` steps is `seed + x·γ`, mixed by its finaliser. Any `(seed, x)`
/// gives the same value on every machine, so that tie-breaking and random draws are
/// reproducible without a generator to carry around.
#[inline]
pub(crate) fn mix(seed: u64, x: u64) -> u64 {
    let mut z = seed.wrapping_add(x.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
