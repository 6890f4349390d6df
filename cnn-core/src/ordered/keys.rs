//! The solve's whole-lattice passes, eight lanes at a time: the keys before the queue,
//! the way back from y to x after it, the open bits and the fast taps.

use crate::cell::Real;
use crate::execution::max_residual;
use crate::kernel::TapWeight;
use crate::semiring::MaxPlus;

/// Cells a whole-lattice pass of the solve takes at once: independent lanes, so that the
/// compiler keeps them in vector registers and the running minimum and maximum are eight
/// short chains instead of one long one.
pub(super) const LANES: usize = 8;

/// `W` values of an optional per-cell array from cell `i` on, or `absent` when there is none.
#[inline(always)]
pub(super) fn lanes<U: Copy, const W: usize>(values: Option<&[U]>, i: usize, absent: U) -> [U; W] {
    match values {
        Some(v) => {
            let v = &v[i..i + W];
            std::array::from_fn(|l| v[l])
        }
        None => [absent; W],
    }
}

/// The first-step keys of `W` cells (see [`first_keys`]); without a floor, `floor` is −∞,
/// without gains `gain` is 1.
#[inline(always)]
pub(super) fn keys_of<T: Real, const W: usize>(
    x: [T; W],
    floor: [T; W],
    gain: [T; W],
    held: [bool; W],
    abs: bool,
) -> [T; W] {
    let zero = T::zero();
    std::array::from_fn(|l| {
        let y = if abs { x[l].abs() } else { x[l] };
        // The centre self-link of weight 0 and the floor (−∞ adds nothing).
        let key = <MaxPlus as crate::Semiring<T>>::add(floor[l], y + zero);
        // u = 0: read as y0 by the first step and as 0 ever after. Both arms are computed,
        // so that the choices compile to selects, not to branches on random obstacles.
        let positive = if y > zero { y } else { zero };
        let key = if gain[l] == zero { positive } else { key };
        if held[l] { y } else { key }
    })
}

/// The solve's first pass: keeps the state in `before` and replaces it by every cell's key
/// (the centre self-link of weight 0 and the floor; cells with u = 0, read as y0 by the
/// first step and as 0 ever after; fixed cells); returns the smallest and largest key.
/// Inlined into [`crate::execution::vectorised`], which widens it.
#[inline(always)]
pub(super) fn first_keys<T: Real>(
    state: &mut [T],
    before: &mut [T],
    abs: bool,
    floor: Option<&[T]>,
    gain: Option<&[T]>,
    fixed: Option<&[bool]>,
) -> (T, T) {
    let (mut low, mut top) = ([T::infinity(); LANES], [T::neg_infinity(); LANES]);
    let mut i = 0;
    for (k, b) in state
        .chunks_exact_mut(LANES)
        .zip(before.chunks_exact_mut(LANES))
    {
        let x: [T; LANES] = std::array::from_fn(|l| k[l]);
        b.copy_from_slice(&x);
        let f = lanes(floor, i, T::neg_infinity());
        let g = lanes(gain, i, T::one());
        let h = lanes(fixed, i, false);
        let key = keys_of(x, f, g, h, abs);
        for l in 0..LANES {
            low[l] = if key[l] < low[l] { key[l] } else { low[l] };
            top[l] = if key[l] > top[l] { key[l] } else { top[l] };
        }
        k.copy_from_slice(&key);
        i += LANES;
    }
    let (mut low, mut top) = low
        .into_iter()
        .zip(top)
        .fold((T::infinity(), T::neg_infinity()), |(lo, hi), (l, t)| {
            (if l < lo { l } else { lo }, if t > hi { t } else { hi })
        });
    for j in i..state.len() {
        let x = state[j];
        before[j] = x;
        let [key] = keys_of(
            [x],
            lanes(floor, j, T::neg_infinity()),
            lanes(gain, j, T::one()),
            lanes(fixed, j, false),
            abs,
        );
        low = if key < low { key } else { low };
        top = if key > top { key } else { top };
        state[j] = key;
    }
    (low, top)
}

/// The cells whose key is above `seed`, in C order, into `seeds` (cleared first). Most
/// cells are not seeds: a chunk of [`LANES`] keys is tested at once, and only a chunk with a
/// seed is looked at cell by cell. Inlined into [`crate::execution::vectorised`].
#[inline(always)]
pub(super) fn keys_above<T: Real>(keys: &[T], seed: T, seeds: &mut Vec<u32>) {
    seeds.clear();
    let mut push = |from: usize, chunk: &[T]| {
        for (c, &k) in (from as u32..).zip(chunk) {
            if k > seed {
                seeds.push(c);
            }
        }
    };
    let mut chunks = keys.chunks_exact(LANES);
    for (i, chunk) in chunks.by_ref().enumerate() {
        let above = chunk.iter().fold(false, |any, &k| any | (k > seed));
        if above {
            push(i * LANES, chunk);
        }
    }
    let rest = chunks.remainder();
    push(keys.len() - rest.len(), rest);
}

/// Back from y to x for `W` cells: robots (u = −1) hold −y, cells with u = 0 hold 0 (their y
/// is the key max(y0, 0), which no link raises, so u·y is +0), cells with u = 1 hold y, and
/// fixed cells keep their value from `before`.
#[inline(always)]
pub(super) fn x_of<T: Real, const W: usize>(
    y: [T; W],
    before: [T; W],
    gain: [T; W],
    held: [bool; W],
) -> [T; W] {
    // A product and a select rather than branches on the gain, which follows the obstacles.
    std::array::from_fn(|l| if held[l] { before[l] } else { gain[l] * y[l] })
}

/// The solve's last pass: the state from y back to x (see [`x_of`]); returns the largest
/// change from `before`. Inlined into [`crate::execution::vectorised`], which widens it.
#[inline(always)]
pub(super) fn back_to_x<T: Real>(
    state: &mut [T],
    before: &[T],
    gain: Option<&[T]>,
    fixed: Option<&[bool]>,
) -> f64 {
    let mut residual = [0.0; LANES];
    let mut i = 0;
    for (k, b) in state
        .chunks_exact_mut(LANES)
        .zip(before.chunks_exact(LANES))
    {
        let b: [T; LANES] = std::array::from_fn(|l| b[l]);
        let y = std::array::from_fn(|l| k[l]);
        let x = x_of(y, b, lanes(gain, i, T::one()), lanes(fixed, i, false));
        for l in 0..LANES {
            residual[l] = max_residual(residual[l], crate::Cell::distance(b[l], x[l]));
        }
        k.copy_from_slice(&x);
        i += LANES;
    }
    let mut residual = residual.into_iter().fold(0.0, max_residual);
    for j in i..state.len() {
        let [x] = x_of(
            [state[j]],
            [before[j]],
            lanes(gain, j, T::one()),
            lanes(fixed, j, false),
        );
        residual = max_residual(residual, crate::Cell::distance(before[j], x));
        state[j] = x;
    }
    residual
}

/// Sets the bit of every cell that accepts propagation: not fixed, gain ≠ 0.
pub(super) fn fill_open<T: Real>(
    open: &mut [u64],
    n: usize,
    fixed: Option<&[bool]>,
    gain: Option<&[T]>,
) {
    let zero = T::zero();
    for (w, word) in open.iter_mut().enumerate() {
        let mut bits = 0u64;
        for b in 0..64.min(n - w * 64) {
            let q = w * 64 + b;
            let accepts = !fixed.is_some_and(|f| f[q]) && gain.is_none_or(|g| g[q] != zero);
            bits |= u64::from(accepts) << b;
        }
        *word = bits;
    }
}

/// A tap of a kernel without weight maps, laid out for the deep-cell loop.
pub(super) struct FastTap<'a, T> {
    pub(super) offset: isize,
    pub(super) weight: T,
    /// The cells whose link from this tap is open, before the gate.
    pub(super) mask: &'a [u64],
    pub(super) gate: Option<&'a [u64]>,
}

/// The non-centre taps as [`FastTap`]s, or `None` when a tap has a weight map.
pub(super) fn fast_taps<'a, T: Copy>(
    weights: &'a [TapWeight<T>],
    offsets: &[isize],
    centre: usize,
    open: &'a [u64],
) -> Option<Vec<FastTap<'a, T>>> {
    weights
        .iter()
        .zip(offsets)
        .enumerate()
        .filter(|(k, _)| *k != centre)
        .map(|(_, (w, &offset))| match w {
            TapWeight::Scalar(weight) => Some(FastTap {
                offset,
                weight: *weight,
                mask: open,
                gate: None,
            }),
            TapWeight::Gated { weight, bits } => Some(FastTap {
                offset,
                weight: *weight,
                mask: open,
                gate: Some(bits),
            }),
            TapWeight::Map(_) => None,
        })
        .collect()
}
