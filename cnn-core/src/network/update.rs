//! The arithmetic that every integrator shares: the weights of one RK4 step, and the
//! update of a row in place with its largest change. Every RK4 path (stage by stage in
//! `integrate`, and the banded, run-of-cells and fused ones of `banded`) takes its
//! arithmetic from here, which is what keeps them equal bit for bit.

use crate::cell::{Real, real};
use crate::execution::max_residual;

/// The step sizes and weights of one classical RK4 step, formed once a step.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rk4<T> {
    dt: T,
    half: T,
    /// `dt / 6` once: the same number every cell computed before (a division per cell,
    /// reloading `dt` each time, kept the update from vectorising).
    sixth: T,
    two: T,
}

impl<T: Real> Rk4<T> {
    pub(super) fn new(dt: T) -> Self {
        let two = T::one() + T::one();
        Rk4 {
            dt,
            half: dt / two,
            sixth: dt / real::<T>(6.0),
            two,
        }
    }

    /// The step from x to the input of the stage after `stage` (0, 1, 2 for k1, k2, k3):
    /// dt/2, dt/2, dt.
    #[inline(always)]
    pub(super) fn step(self, stage: usize) -> T {
        if stage == 2 { self.dt } else { self.half }
    }

    /// A stage's input `tr = x + h·k`.
    #[inline(always)]
    pub(super) fn stage_input(tr: &mut [T], x: &[T], k: &[T], h: T) {
        for ((t, &xv), &kv) in tr.iter_mut().zip(x).zip(k) {
            *t = xv + h * kv;
        }
    }

    /// The new state of one cell, `x + dt/6·(k1 + 2k2 + 2k3 + k4)`.
    #[inline(always)]
    pub(super) fn combine(self, x: T, k1: T, k2: T, k3: T, k4: T) -> T {
        x + self.sixth * (k1 + self.two * k2 + self.two * k3 + k4)
    }

    /// The running sum of the slopes one stage on: `sum + 2·k` into `k`, cell by cell, where
    /// `sum` is k1 or k1 + 2k2, the first terms of [`Rk4::combine`]'s sum in its order.
    #[inline(always)]
    pub(super) fn accumulate(self, k: &mut [T], sum: &[T]) {
        for (k, &s) in k.iter_mut().zip(sum) {
            *k = s + self.two * *k;
        }
    }

    /// [`Rk4::combine`] over `chunk`, which holds x and takes the new states, from the
    /// running sum `k1 + 2k2 + 2k3` ([`Rk4::accumulate`]) and `k4`: the same value.
    #[inline(always)]
    pub(super) fn finish_into(self, chunk: &mut [T], sum: &[T], k4: &[T]) {
        for ((x, &s), &d) in chunk.iter_mut().zip(sum).zip(k4) {
            *x = *x + self.sixth * (s + d);
        }
    }

    /// [`Rk4::combine`] over `chunk`, which holds x and takes the new states.
    #[inline(always)]
    pub(super) fn combine_into(self, chunk: &mut [T], [k1, k2, k3, k4]: [&[T]; 4]) {
        for ((((x, &a), &b), &c), &d) in chunk.iter_mut().zip(k1).zip(k2).zip(k3).zip(k4) {
            *x = self.combine(*x, a, b, c, d);
        }
    }
}

/// `update(offset, chunk)` over one row in chunks, where `chunk` is `xr[offset..]` and is to
/// be updated in place; returns the row's largest change `max |x_new − x|`. Chunk by chunk:
/// the update, then the chunk's largest change, each a loop that vectorises (a fold that
/// carries the residual cell by cell does not).
#[inline(always)]
pub(super) fn update_row<T: Real>(xr: &mut [T], mut update: impl FnMut(usize, &mut [T])) -> f64 {
    const CHUNK: usize = 64;
    let mut old = [T::zero(); CHUNK];
    let mut largest = 0.0;
    for (c, chunk) in xr.chunks_mut(CHUNK).enumerate() {
        let old = &mut old[..chunk.len()];
        old.copy_from_slice(chunk);
        update(c * CHUNK, chunk);
        largest = max_residual(largest, T::max_distance(old, chunk));
    }
    largest
}
