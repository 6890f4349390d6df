//! Templates compiled for one lattice: validated weights laid out for the hot loops.

use crate::cell::Cell;
use crate::error::CoreError;
use crate::neighbourhood::Offsets;
use crate::semiring::{Semiring, is_zero};
use crate::template::{Template, Weights};
use crate::window::{RowWindow, Window};

/// The weight of one compiled tap.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum TapWeight<T> {
    Scalar(T),
    /// One weight per lattice cell, in C order.
    Map(Vec<T>),
    /// One weight where bit `cell` of `bits` is set, the semiring zero elsewhere.
    Gated {
        weight: T,
        bits: Vec<u64>,
    },
}

#[inline(always)]
pub(crate) fn bit(bits: &[u64], i: usize) -> bool {
    (bits[i / 64] >> (i % 64)) & 1 == 1
}

/// A template compiled against a lattice shape and a semiring: taps whose weight is the
/// semiring's zero everywhere are dropped, and every other weight has been checked.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Kernel<T> {
    pub offsets: Offsets,
    pub weights: Vec<TapWeight<T>>,
    /// Every tap has a single weight.
    pub scalar: bool,
}

/// Cloning kernels with at most this many taps take the register-blocked row loop.
const MAX_BLOCKED_TAPS: usize = 27;

/// Cells per register block: four AVX2 registers of f32 (two AVX-512 ones), enough independent chains of add
/// and max to hide their latency (16 measured slower once the kernels were wide). A row's
/// last `len % 32` cells take the per-cell fold; a second, 8-cell block for them was
/// measured slower on 2048-wide rows (2026-12-15) and not kept.
const BLOCK: usize = 32;

/// What each cell of [`Kernel::blocked_from`] starts from before the taps are added.
#[derive(Clone, Copy)]
enum Start<'a, T> {
    /// One value for every cell.
    Value(T),
    /// The output's own value.
    Out,
    /// The same cell of this row (as long as the output).
    Row(&'a [T]),
}

impl<T: Cell> Kernel<T> {
    /// Compiles `template` for a lattice of shape `shape` under semiring `S`.
    ///
    /// A template whose every weight is the semiring zero keeps one (zero) centre tap, so
    /// that the compiled kernel is never empty.
    pub fn compile<S: Semiring<T>>(
        template: &impl Template<T>,
        shape: &[usize],
    ) -> Result<Self, CoreError> {
        let offsets = template.offsets();
        if offsets.ndim() != shape.len() {
            return Err(CoreError::DimensionMismatch {
                what: "template",
                expected: shape.len(),
                found: offsets.ndim(),
            });
        }
        let check_shape = |found: &[usize]| {
            if found == shape {
                Ok(())
            } else {
                Err(CoreError::ShapeMismatch {
                    what: "space-variant weights",
                    expected: shape.to_vec(),
                    found: found.to_vec(),
                })
            }
        };
        let mut kept = Vec::new();
        let mut weights = Vec::new();
        for (k, offset) in offsets.iter().enumerate() {
            let check = |w: T| {
                if w.is_finite() || is_zero::<T, S>(w) {
                    Ok(())
                } else {
                    Err(CoreError::NonFiniteWeight {
                        tap: k,
                        offset: offset.to_vec(),
                        value: w.to_f64(),
                    })
                }
            };
            match template.weights(k) {
                Weights::Cloning(w) => {
                    check(w)?;
                    if !is_zero::<T, S>(w) {
                        kept.push(offset.to_vec());
                        weights.push(TapWeight::Scalar(w));
                    }
                }
                Weights::SpaceVariant(map) => {
                    check_shape(map.shape())?;
                    map.iter().try_for_each(|&w| check(w))?;
                    if !map.iter().all(|&w| is_zero::<T, S>(w)) {
                        kept.push(offset.to_vec());
                        weights.push(TapWeight::Map(map.iter().copied().collect()));
                    }
                }
                Weights::Gated { weight, gate } => {
                    check_shape(gate.shape())?;
                    check(weight)?;
                    if !is_zero::<T, S>(weight) && gate.iter().any(|&g| g) {
                        let mut bits = vec![0u64; gate.len().div_ceil(64)];
                        for (i, _) in gate.iter().enumerate().filter(|(_, g)| **g) {
                            bits[i / 64] |= 1 << (i % 64);
                        }
                        kept.push(offset.to_vec());
                        weights.push(TapWeight::Gated { weight, bits });
                    }
                }
            }
        }
        if kept.is_empty() {
            kept.push(vec![0; shape.len()]);
            weights.push(TapWeight::Scalar(S::zero()));
        }
        let scalar = weights.iter().all(|w| matches!(w, TapWeight::Scalar(_)));
        Ok(Kernel {
            offsets: Offsets::new(shape.len(), kept)?,
            weights,
            scalar,
        })
    }

    /// `acc[j] ⊕= ⊕_k w_k ⊗ tap_k[j]` over a row, taps in order. The window's taps must be this
    /// kernel's offsets.
    #[inline(always)]
    pub fn accumulate_row<S: Semiring<T>>(&self, acc: &mut [T], win: &RowWindow<'_, T>) {
        if self.scalar && self.weights.len() <= MAX_BLOCKED_TAPS {
            self.accumulate_row_blocked::<S>(acc, win);
            return;
        }
        let first = win.first_cell;
        for (k, weight) in self.weights.iter().enumerate() {
            let src = win.tap(k);
            match weight {
                TapWeight::Scalar(w) => {
                    let w = *w;
                    for (a, &s) in acc.iter_mut().zip(src) {
                        *a = S::add(*a, S::mul(w, s));
                    }
                }
                TapWeight::Map(map) => {
                    let map = &map[first..first + acc.len()];
                    for ((a, &s), &w) in acc.iter_mut().zip(src).zip(map) {
                        *a = S::add(*a, S::mul(w, s));
                    }
                }
                TapWeight::Gated { weight, bits } => {
                    let w = *weight;
                    for (j, (a, &s)) in acc.iter_mut().zip(src).enumerate() {
                        if bit(bits, first + j) {
                            *a = S::add(*a, S::mul(w, s));
                        }
                    }
                }
            }
        }
    }

    /// [`Kernel::accumulate_row`] for cloning kernels, register-blocked: a chunk of cells stays
    /// in registers while every tap is added in order, so each cell is loaded and stored once
    /// rather than once per tap. Per cell the arithmetic is that of `accumulate_cell`.
    #[inline(always)]
    fn accumulate_row_blocked<S: Semiring<T>>(&self, acc: &mut [T], win: &RowWindow<'_, T>) {
        self.blocked::<S>(acc, win, None, |_, _| {});
    }

    /// `acc[j] = from[j] ⊕ (⊕_k w_k ⊗ tap_k[j])`: [`Kernel::accumulate_row`] starting from
    /// `from` (as long as `acc`) instead of from `acc`'s own values, with the same arithmetic;
    /// the register-blocked loop reads `from` directly instead of a copy of it.
    #[inline(always)]
    pub fn accumulate_row_from<S: Semiring<T>>(
        &self,
        acc: &mut [T],
        from: &[T],
        win: &RowWindow<'_, T>,
    ) {
        if self.can_block() {
            self.blocked_from::<S>(acc, win, Start::Row(from), |_, _| {});
        } else {
            acc.copy_from_slice(from);
            self.accumulate_row::<S>(acc, win);
        }
    }

    /// Whether [`Kernel::blocked`] applies.
    pub fn can_block(&self) -> bool {
        self.scalar && self.weights.len() <= MAX_BLOCKED_TAPS
    }

    /// The register-blocked row loop of a cloning kernel. Each chunk of `out` starts from
    /// `init` (or from `out` itself when `init` is `None`), takes every tap in order, then
    /// `finish(offset_in_row, chunk)`, and is stored once.
    ///
    /// Only for kernels where [`Kernel::can_block`] holds.
    #[inline(always)]
    pub fn blocked<S: Semiring<T>>(
        &self,
        out: &mut [T],
        win: &RowWindow<'_, T>,
        init: Option<T>,
        finish: impl FnMut(usize, &mut [T]),
    ) {
        let from = init.map_or(Start::Out, Start::Value);
        self.blocked_from::<S>(out, win, from, finish);
    }

    /// [`Kernel::blocked`], each cell starting from `from`.
    #[inline(always)]
    fn blocked_from<S: Semiring<T>>(
        &self,
        out: &mut [T],
        win: &RowWindow<'_, T>,
        from: Start<'_, T>,
        mut finish: impl FnMut(usize, &mut [T]),
    ) {
        let n = self.weights.len().min(MAX_BLOCKED_TAPS);
        let filler = match from {
            Start::Value(v) => v,
            _ => S::zero(),
        };
        let mut taps: [(&[T], T); MAX_BLOCKED_TAPS] = [(&[], filler); MAX_BLOCKED_TAPS];
        for (slot, (k, weight)) in taps.iter_mut().zip(self.weights.iter().enumerate()) {
            if let TapWeight::Scalar(w) = weight {
                *slot = (win.tap(k), *w);
            }
        }
        let taps = &taps[..n];
        let mut chunks = out.chunks_exact_mut(BLOCK);
        let mut start = 0;
        for chunk in &mut chunks {
            let mut a: [T; BLOCK] = [filler; BLOCK];
            match from {
                Start::Value(_) => {}
                Start::Out => a.copy_from_slice(chunk),
                Start::Row(row) => a.copy_from_slice(&row[start..start + BLOCK]),
            }
            for &(src, w) in taps {
                let Some(s) = src.get(start..start + BLOCK) else {
                    continue;
                };
                for (a, &s) in a.iter_mut().zip(s) {
                    *a = S::add(*a, S::mul(w, s));
                }
            }
            finish(start, &mut a);
            chunk.copy_from_slice(&a);
            start += BLOCK;
        }
        let rest = chunks.into_remainder();
        for (j, a) in rest.iter_mut().enumerate() {
            let j = start + j;
            let start_value = match from {
                Start::Value(v) => v,
                Start::Out => *a,
                Start::Row(row) => row[j],
            };
            *a = taps
                .iter()
                .fold(start_value, |a, &(src, w)| S::add(a, S::mul(w, src[j])));
        }
        if !rest.is_empty() {
            finish(start, rest);
        }
    }

    /// The weight of the link that tap `k` makes at `cell`, or `None` where the tap is gated
    /// off there.
    #[inline]
    pub fn link(&self, k: usize, cell: usize) -> Option<T> {
        match &self.weights[k] {
            TapWeight::Scalar(w) => Some(*w),
            TapWeight::Gated { weight, bits } => bit(bits, cell).then_some(*weight),
            TapWeight::Map(m) => Some(m[cell]),
        }
    }

    /// Every weight of tap `k` that occurs somewhere (gated-off cells excluded).
    pub fn tap_values(&self, k: usize) -> Box<dyn Iterator<Item = T> + '_> {
        match &self.weights[k] {
            TapWeight::Scalar(w) | TapWeight::Gated { weight: w, .. } => {
                Box::new(std::iter::once(*w))
            }
            TapWeight::Map(map) => Box::new(map.iter().copied()),
        }
    }

    /// The same as [`Kernel::accumulate_row`] for one cell, with the same arithmetic.
    #[inline]
    pub fn accumulate_cell<S: Semiring<T>>(&self, mut acc: T, win: &Window<'_, T>) -> T {
        for (k, weight) in self.weights.iter().enumerate() {
            let w = match weight {
                TapWeight::Scalar(w) => *w,
                TapWeight::Map(map) => map[win.cell],
                TapWeight::Gated { weight, bits } => {
                    if !bit(bits, win.cell) {
                        continue;
                    }
                    *weight
                }
            };
            acc = S::add(acc, S::mul(w, win.get(k)));
        }
        acc
    }
}
