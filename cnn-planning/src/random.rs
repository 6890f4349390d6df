//! The planner's one source of deterministic pseudo-random numbers: rand_xoshiro's
//! SplitMix64, read at any position of its stream.

use rand_xoshiro::SplitMix64;
use rand_xoshiro::rand_core::{RngCore, SeedableRng};

/// SplitMix64's increment: its state after `x` steps from `seed` is `seed + x·γ`.
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The `x`-th output (1-based) of SplitMix64 seeded with `seed`: the generator is started
/// one step before it, at state `seed + (x − 1)·γ`, and stepped once. Any `(seed, x)` gives
/// the same value on every machine, so that tie-breaking and random draws are reproducible
/// without a generator to carry around.
#[inline]
pub(crate) fn mix(seed: u64, x: u64) -> u64 {
    SplitMix64::seed_from_u64(seed.wrapping_add(x.wrapping_sub(1).wrapping_mul(GAMMA))).next_u64()
}

#[cfg(test)]
mod tests {
    use super::mix;

    /// The first outputs of the reference `splitmix64.c` seeded with 1234567.
    #[test]
    fn mix_reads_the_splitmix64_stream() {
        let reference = [
            6457827717110365317,
            3203168211198807973,
            9817491932198370423,
            4593380528125082431,
            16408922859458223821,
        ];
        for (x, want) in (1..).zip(reference) {
            assert_eq!(mix(1234567, x), want, "output {x}");
        }
    }
}
