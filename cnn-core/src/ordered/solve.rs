//! The solve: the state keyed and seeded, then the ordered propagation by a bucket queue
//! (or a binary heap where the costs spread too far for buckets).

use super::Ordered;
use super::keys::{back_to_x, fast_taps, fill_open, first_keys, keys_above, lanes, x_of};
use super::monotone::{cost_range, has_zero_cost};
use super::queue::{BOUNDED, Entry, FULL, QUERY, TRACK};
use crate::cell::Real;
use crate::output::Output;
use crate::rule::LocalRule;
use ndarray::Dimension;
use std::collections::BinaryHeap;

/// The most buckets the bucket queue may use before the solver switches to a binary heap.
pub(super) const MAX_BUCKETS: f64 = 65_536.0;

impl<T: Real, D: Dimension> Ordered<T, D> {
    pub(super) fn fresh_halo(&mut self) {
        if self.halo_stale {
            self.lat.refill();
            self.halo_stale = false;
        }
    }

    /// Solves for the fixed point and returns the largest change from the state before.
    pub(super) fn solve(&mut self) -> f64 {
        self.repair.forget();
        self.repair.open_valid = true;
        self.lat.steps += 1;
        let top = self.first_step();
        self.run_queue::<FULL>(top, T::infinity());
        // Back from y to x: robots (u = −1) hold −y, cells with u = 0 hold 0, and fixed cells
        // keep their value; in the same pass, the largest change.
        let rule = &self.lat.rule;
        let (fixed, gain) = (rule.fixed.as_deref(), rule.gain.as_deref());
        let (state, before) = (&mut self.lat.state, &self.before);
        let residual = crate::execution::vectorised(
            #[inline(always)]
            || back_to_x(state, before, gain, fixed),
        );
        // The halo is refilled only when it is next read (most solves are followed by a
        // `reset`, which refills it anyway).
        self.halo_stale = true;
        residual
    }

    /// [`Ordered::fixed_point_at`] on C-order positions, from an unsolved state.
    pub(super) fn query(&mut self, cells: &[usize]) -> Vec<T> {
        if cells
            .iter()
            .all(|&q| self.held_at(q) || self.gain_at(q) == T::zero())
        {
            // Nothing to solve: a held cell keeps its value, a cell with u = 0 holds +0 (as
            // `x_of` gives from its key, which is never negative).
            return cells
                .iter()
                .map(|&q| {
                    if self.held_at(q) {
                        self.lat.state[q]
                    } else {
                        T::zero()
                    }
                })
                .collect();
        }
        let top = self.first_step();
        // The open cells asked for (at least one): the others keep their key, which no link
        // raises.
        self.mark_settle(cells);
        self.run_queue::<QUERY>(top, T::infinity());
        self.clear_settle();
        let rule = &self.lat.rule;
        let (fixed, gain) = (rule.fixed.as_deref(), rule.gain.as_deref());
        let values = cells
            .iter()
            .map(|&q| {
                let [x] = x_of(
                    [self.lat.state[q]],
                    [self.before[q]],
                    lanes(gain, q, T::one()),
                    lanes(fixed, q, false),
                );
                x
            })
            .collect();
        // The state as it was: the halo, which the solve only read, still matches it, and
        // the repair's bookkeeping (which reads `expanded` as clear) still holds.
        self.lat.state.copy_from_slice(&self.before);
        self.expanded.iter_mut().for_each(|w| *w = 0);
        values
    }

    /// The part of a solve before the queue: keeps the state in `self.before`, replaces it
    /// by every cell's key and seeds the queue; returns the largest key.
    ///
    /// Every cell starts with a key that no value of the synchronous run from the first step on
    /// is below, and no greater than the first step's value where the cell accepts propagation;
    /// the ordered propagation from those keys then finds the synchronous fixed point (see
    /// the type's documentation).
    pub(super) fn first_step(&mut self) -> T {
        self.fresh_halo();
        let mut before = std::mem::take(&mut self.before);
        let abs = self.lat.rule.output() == Output::Abs;
        self.expanded.iter_mut().for_each(|w| *w = 0);
        let n = self.lat.state.len();
        before.resize(n, T::zero());
        let Ordered {
            lat,
            open,
            open_fresh,
            border,
            ..
        } = self;
        let rule = &lat.rule;
        let (fixed, gain, floor) = (
            rule.fixed.as_deref(),
            rule.gain.as_deref(),
            rule.floor.as_deref(),
        );
        if !*open_fresh {
            fill_open(open, n, fixed, gain);
            *open_fresh = true;
        }
        // The keys, in one pass that also keeps the state before. The smallest key bounds
        // the seed threshold from below.
        let (low, mut top) = crate::execution::vectorised(
            #[inline(always)]
            || first_keys(&mut lat.state, &mut before, abs, floor, gain, fixed),
        );
        let y0 = |x: T| if abs { x.abs() } else { x };
        let keys = &mut lat.state;
        // Cells near the edge also read the boundary: take their whole first step.
        let geom = &lat.halo.geom;
        for &q in border.iter() {
            let q = q as usize;
            if crate::kernel::bit(open, q) {
                let window = crate::window::Window {
                    halo: &lat.halo.data,
                    taps: &lat.taps,
                    centre: geom.padded_index(q),
                    cell: q,
                    shape: &geom.shape,
                };
                let first = y0(rule.next(before[q], &window));
                if first > keys[q] {
                    keys[q] = first;
                    top = if first > top { first } else { top };
                }
            }
        }
        self.before = before;
        // `low` is the smallest key before the border's first steps, which only raise keys:
        // a threshold from it can only seed more cells, never fewer.
        let seed = self.seed_threshold(low);
        let (keys, seeds) = (&self.lat.state, &mut self.seeds);
        crate::execution::vectorised(
            #[inline(always)]
            || keys_above(keys, seed, seeds),
        );
        top
    }

    /// Propagates from `self.seeds` in order of value, with a bucket queue when the costs
    /// allow one and a binary heap otherwise; `top` is the largest seed value.
    /// Runs the queue from `self.seeds` (see [`Ordered::run_buckets`]); with [`BOUNDED`], also
    /// until every cell at or above `level` is final.
    pub(super) fn run_queue<const MODE: u8>(&mut self, top: T, level: T) {
        let rule = &self.lat.rule;
        let (min_cost, max_cost) = *self.repair.costs.get_or_insert_with(|| cost_range(rule));
        if min_cost > 0.0 && max_cost.is_finite() && max_cost / min_cost <= MAX_BUCKETS {
            let count = (max_cost / min_cost).ceil() as usize + 2;
            self.run_buckets::<MODE>(top, level, count, min_cost);
        } else {
            self.run_heap::<MODE>(level);
        }
    }

    pub(super) fn relax(
        &mut self,
        c: usize,
        mut push: impl FnMut(&mut Vec<Vec<u32>>, &mut BinaryHeap<Entry<T>>, usize, T),
    ) {
        let (yc, centre) = (self.lat.state[c], self.centre);
        let (open, deep, loffsets) = (&self.open, &self.deep, &self.loffsets);
        let (expanded, buckets, heap) = (&mut self.expanded, &mut self.buckets, &mut self.heap);
        let (lat, scratch) = (&mut self.lat, &mut self.scratch);
        let rule = &lat.rule;
        let state = &mut lat.state;
        let kernel = &rule.kernel;
        let mut relax_one = |q: usize, k: usize| {
            if k == centre || !crate::kernel::bit(open, q) {
                return;
            }
            let Some(w) = kernel.link(k, q) else { return };
            let candidate = w + yc;
            if candidate > state[q] {
                state[q] = candidate;
                expanded[q / 64] &= !(1u64 << (q % 64));
                push(buckets, heap, q, candidate);
            }
        };
        if crate::kernel::bit(deep, c) {
            // Away from the edge the readers are plain offsets: no coordinates needed.
            for (k, &lo) in loffsets.iter().enumerate() {
                relax_one((c as isize - lo) as usize, k);
            }
        } else {
            lat.halo
                .for_each_reader(c, rule.neighbourhood(), loffsets, scratch, &mut relax_one);
        }
    }

    /// Cells at or below this value cannot improve any reader with their first-step value:
    /// every value is at least the smallest one, `L`, and a link adds at most the largest
    /// non-centre weight, so a cell below `L − w_max` only matters once it has improved, when
    /// it is queued anyway.
    pub(super) fn seed_threshold(&self, low: T) -> T {
        let (min_cost, _) = cost_range(&self.lat.rule);
        let w_max = if min_cost.is_finite() {
            crate::cell::real::<T>(-min_cost)
        } else {
            T::zero()
        };
        let zero_links = has_zero_cost(&self.lat.rule);
        let w_max = if zero_links { T::zero() } else { w_max };
        // Rounding in `low − w_max` must never make the threshold too high: step one ulp down.
        let t = low - w_max;
        if crate::Cell::is_finite(t) {
            t - t.abs() * T::epsilon() - T::min_positive_value()
        } else {
            T::neg_infinity()
        }
    }

    #[inline]
    pub(super) fn take(&mut self, c: usize) -> bool {
        let (word, bit) = (c / 64, 1u64 << (c % 64));
        let fresh = self.expanded[word] & bit == 0;
        self.expanded[word] |= bit;
        fresh
    }

    /// Runs the bucket queue from `self.seeds`. With `MODE` [`TRACK`], every expanded cell is
    /// also recorded in the repair's list of touched cells; with [`BOUNDED`], every improved
    /// cell is recorded in its list of written cells; with [`BOUNDED`] and [`QUERY`], the run
    /// stops once every cell of the settle set holds its final value.
    ///
    /// A settle cell is counted when it is expanded from the bucket its value belongs to, and
    /// the run stops at the end of the bucket where the last one was counted. That is exact:
    /// the bucket index is monotone in the value (a subtraction and a product by a positive
    /// constant round monotonically), so a cell with a larger value is never in a later
    /// bucket, and once a bucket is drained no value that maps into it or an earlier one
    /// can still appear. Stopping at the count itself would not be: a zero-cost link, or a
    /// cost that rounding puts within one bucket, can still raise the cell from its own
    /// bucket.
    pub(super) fn run_buckets<const MODE: u8>(
        &mut self,
        top: T,
        level: T,
        count: usize,
        width: f64,
    ) {
        // A power of two, so that the circular index is a mask.
        let count = count.next_power_of_two();
        let mask = count as u64 - 1;
        let inv = 1.0 / width;
        let top = crate::Cell::to_f64(top);
        // Through i64: the f64 → u64 conversion takes several instructions on x86-64.
        let index =
            move |v: T| -> u64 { ((top - crate::Cell::to_f64(v)) * inv).max(0.0) as i64 as u64 };
        self.buckets.resize_with(count, Vec::new);
        self.buckets.iter_mut().for_each(Vec::clear);
        let mut live = self.seeds.len();
        for &c in &self.seeds {
            let v = self.lat.state[c as usize];
            self.buckets[(index(v) & mask) as usize].push(c);
        }
        let mut current = 0u64;
        // The hot loop works on plain fields and a small table of the taps, so that nothing
        // is re-read through `self` between relaxations.
        let Ordered {
            lat,
            loffsets,
            scratch,
            expanded,
            open,
            links,
            deep,
            buckets,
            centre,
            repair,
            ..
        } = self;
        let (centre, open) = (*centre, &*open);
        let super::repair::Bounds {
            touched,
            written,
            settle,
            remaining,
        } = repair.bounds();
        // A bounded solve with a level also drains every bucket that can hold a value at or
        // above it (the index is monotone in the value).
        let level_bucket = if MODE == BOUNDED { index(level) } else { 0 };
        let crate::schedule::Lattice {
            rule, state, halo, ..
        } = lat;
        let (rule, halo) = (&*rule, &*halo);
        let mut fast = fast_taps(&rule.kernel.weights, loffsets, centre, open);
        if MODE == FULL || MODE == QUERY {
            // The open bits do not change during a full solve or a query: fold each gate into
            // them once, so that the hot loop tests one bit per link.
            if let Some(taps) = &mut fast {
                links.clear();
                for t in taps.iter() {
                    if let Some(g) = t.gate {
                        links.extend(open.iter().zip(g).map(|(o, g)| o & g));
                    }
                }
                let mut rest = &links[..];
                for t in taps.iter_mut().filter(|t| t.gate.is_some()) {
                    let (mine, more) = rest.split_at(open.len());
                    (t.mask, t.gate, rest) = (mine, None, more);
                }
            }
        }
        // With every gate folded into a mask, a deep cell's links fit one word of flags.
        let branch_free = fast
            .as_ref()
            .is_some_and(|taps| taps.len() <= 64 && taps.iter().all(|t| t.gate.is_none()));
        // A seed far below the top can share a slot of the ring with the current bucket. The
        // full solve expands it early and again once it improves; a bounded solve must expand
        // every cell at its final value, and a query must count each settle cell at its final
        // value, so they defer the seed to its own lap.
        let mut deferred: Vec<u32> = Vec::new();
        let mut done = MODE == BOUNDED && *remaining == 0;
        // Slots drained in a row without a cell expanded.
        let mut idle = 0u64;
        while live > 0 && !(done && current > level_bucket) {
            let slot = (current & mask) as usize;
            let mut busy = false;
            while let Some(c) = buckets[slot].pop() {
                live -= 1;
                let c = c as usize;
                let (word, bit) = (c / 64, 1u64 << (c % 64));
                if expanded[word] & bit != 0 {
                    continue;
                }
                let settles = (MODE == BOUNDED || MODE == QUERY) && settle[word] & bit != 0;
                // A query defers only the settle cells: the others may be expanded early (and
                // again once they improve), as in a full solve.
                let defers = MODE == BOUNDED || (MODE == QUERY && settles);
                if defers && index(state[c]) > current {
                    deferred.push(c as u32);
                    live += 1;
                    continue;
                }
                if settles {
                    settle[word] &= !bit;
                    *remaining -= 1;
                    done = *remaining == 0;
                }
                busy = true;
                expanded[word] |= bit;
                if MODE == TRACK {
                    touched.push(c as u32);
                }
                let yc = state[c];
                let mut improve = |state: &mut [T], q: usize, w: T, buckets: &mut Vec<Vec<u32>>| {
                    let candidate = w + yc;
                    if candidate > state[q] {
                        // A cell is written first from its basal 0 (candidates are > 0).
                        if MODE == BOUNDED && state[q] == T::zero() {
                            written.push(q as u32);
                        }
                        state[q] = candidate;
                        expanded[q / 64] &= !(1u64 << (q % 64));
                        // A child never lands before the current bucket; rounding or a zero
                        // cost can put it in the current one, which is still being drained.
                        let b = index(candidate).max(current);
                        buckets[(b & mask) as usize].push(q as u32);
                        live += 1;
                    }
                };
                match &fast {
                    Some(taps) if branch_free && crate::kernel::bit(deep, c) => {
                        // Which links improve, without a branch per link (whether a link is
                        // open and whether it improves are both hard to predict); then the
                        // improving ones, typically one or two.
                        let mut hits = 0u64;
                        for (k, t) in taps.iter().enumerate() {
                            let q = (c as isize - t.offset) as usize;
                            let better = t.weight + yc > state[q];
                            hits |= u64::from(crate::kernel::bit(t.mask, q) & better) << k;
                        }
                        while hits != 0 {
                            let t = &taps[hits.trailing_zeros() as usize];
                            hits &= hits - 1;
                            improve(state, (c as isize - t.offset) as usize, t.weight, buckets);
                        }
                    }
                    Some(taps) if crate::kernel::bit(deep, c) => {
                        for t in taps {
                            let q = (c as isize - t.offset) as usize;
                            if !crate::kernel::bit(t.mask, q)
                                || t.gate.is_some_and(|g| !crate::kernel::bit(g, q))
                            {
                                continue;
                            }
                            improve(state, q, t.weight, buckets);
                        }
                    }
                    _ => {
                        let kernel = &rule.kernel;
                        halo.for_each_reader(
                            c,
                            rule.neighbourhood(),
                            loffsets,
                            scratch,
                            &mut |q, k| {
                                if k == centre || !crate::kernel::bit(open, q) {
                                    return;
                                }
                                let Some(w) = kernel.link(k, q) else { return };
                                improve(state, q, w, buckets);
                            },
                        );
                    }
                }
            }
            if MODE == BOUNDED || MODE == QUERY {
                buckets[slot].append(&mut deferred);
                // A whole lap of the ring with nothing expanded: every queued cell waits for a
                // later lap, and nothing can raise it before then. Go straight to the first of
                // them instead of lapping the ring (a seed far below the others can be
                // 10¹² buckets away).
                idle = if busy { 0 } else { idle + 1 };
                if idle > mask {
                    let first = buckets
                        .iter()
                        .flatten()
                        .map(|&c| index(state[c as usize]))
                        .min();
                    current = first.map_or(current, |b| b.max(current + 1) - 1);
                    idle = 0;
                }
            }
            current += 1;
        }
    }

    /// Runs the binary heap from `self.seeds`; `MODE` as for [`Ordered::run_buckets`].
    pub(super) fn run_heap<const MODE: u8>(&mut self, level: T) {
        self.heap.clear();
        for &c in &self.seeds {
            self.heap.push(Entry(self.lat.state[c as usize], c));
        }
        let mut written = std::mem::take(&mut self.repair.written);
        while let Some(Entry(_, c)) = self.heap.pop() {
            let c = c as usize;
            if !self.take(c) {
                continue;
            }
            if MODE == TRACK {
                self.repair.touched.push(c as u32);
            }
            // The heap pops in order of value, so a popped cell's value is final: no later
            // candidate exceeds it.
            if (MODE == BOUNDED || MODE == QUERY)
                && self.repair.settled(c)
                && (MODE == QUERY || self.lat.state[c] < level)
            {
                break;
            }
            self.relax(c, |_, heap, q, v| {
                if MODE == BOUNDED {
                    written.push(q as u32);
                }
                heap.push(Entry(v, q as u32))
            });
        }
        self.repair.written = written;
    }
}
