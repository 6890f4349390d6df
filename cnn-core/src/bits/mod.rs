//! Binary automata as bits: a bit-packed 2-D lattice, 64 cells to a word, and bit-sliced
//! steppers that update 64 cells with a few dozen word operations — the outer-totalistic
//! two-state rules on the Moore neighbourhood (every Life-like `B…/S…` rule).
//!
//! The neighbour count of 64 cells at once is a sum of eight bit-planes, done with a bitwise
//! adder: each row's horizontal sums of three (and of two, without the cell itself) are
//! formed once per generation and added across the row above, the row and the row below.
//! Serial and parallel runs (bands of rows on rayon) compute the same bits.
//!
//! One file an engine: [`BitGrid`] (the packed lattice), [`BitLife`], [`BitElementary`] and
//! [`BitGenerations`], over the shared bit-sliced arithmetic of `slice`.

mod elementary;
mod generations;
mod grid;
mod life;
mod slice;

pub use elementary::BitElementary;
pub use generations::BitGenerations;
pub use grid::BitGrid;
pub use life::BitLife;

/// `flags` (at most `len` of them) packed 64 to a word, bit k of word w the flag of index
/// 64 w + k: one bit a cell, as [`Uncoupled::positive`](crate::Uncoupled::positive) gives
/// it.
pub fn pack_bits(flags: impl Iterator<Item = bool>, len: usize) -> Vec<u64> {
    let mut words = vec![0u64; len.div_ceil(64)];
    for (i, on) in flags.take(len).enumerate() {
        words[i / 64] |= u64::from(on) << (i % 64);
    }
    words
}
