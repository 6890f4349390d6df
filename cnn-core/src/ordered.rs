//! The ordered exact schedule for monotone (max, +) rules: the fixed point of the synchronous
//! diffusion in one pass, processing the wavefront in order of value.

use crate::boundary::Boundary;
use crate::cell::Real;
use crate::error::CoreError;
use crate::execution::{Execution, max_residual};
use crate::grid::Scratch;
use crate::kernel::TapWeight;
use crate::output::Output;
use crate::rule::{LocalRule, MaxPlusRule};
use crate::run::Stepper;
use crate::schedule::Lattice;
use crate::semiring::MaxPlus;
use ndarray::{Array, ArrayView, Dimension};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

mod repair;
pub use repair::Repair;

/// Queue runs: a full solve, a repair that records the cells it expands, a bounded solve that
/// records the cells it writes and stops once its settle set is done, and a query that stops
/// there too but records nothing.
const FULL: u8 = 0;
const TRACK: u8 = 1;
const BOUNDED: u8 = 2;
const QUERY: u8 = 3;

/// The most buckets the bucket queue may use before the solver switches to a binary heap.
const MAX_BUCKETS: f64 = 65_536.0;

/// The exact schedule of a monotone [`MaxPlusRule`]: it computes, in one step, the state that
/// the dense synchronous schedule reaches at its fixed point (the paper's eq. 7).
///
/// A rule is monotone when its output is [`Output::Identity`] with gains in {0, 1}, or
/// [`Output::Abs`] with gains in {−1, 0, 1} (the paper's eq. 10, robots as −1), every weight is
/// ≤ 0 (a cost) or −∞, and the centre tap has weight 0 at every cell, so that no value ever
/// falls. From the first synchronous step on, a value then only rises, by the best path
/// from a source, and the solver finds those paths in order of value as Dijkstra's
/// algorithm does, with the same floating-point sums as the synchronous schedule: the
/// result is equal bit for bit.
///
/// # Complexity
/// One dense step, then O(N + E) with a bucket queue whose buckets are as wide as the smallest
/// positive cost (when the cost range spans at most 65 536 buckets), or O(E log N) with a
/// binary heap otherwise. N cells, E = N × taps. No per-cell allocation.
///
/// ```
/// use cnn_core::{Boundary, CloningTemplate, Execution, MaxPlusRule, Moore, Ordered, Stepper, Synchronous, StepperExt, Stop};
/// use ndarray::Array2;
/// let a = CloningTemplate::from_fn(Moore(1), 2, |o| -((o[0] * o[0] + o[1] * o[1]) as f64).sqrt())?;
/// let mut held = Array2::from_elem((20, 30), false);
/// held[(3, 4)] = true;
/// let rule = MaxPlusRule::new(&a, ndarray::Ix2(20, 30))?.with_fixed(held.view())?;
/// let mut x0 = Array2::zeros((20, 30));
/// x0[(3, 4)] = 1000.0;
/// let mut exact = Ordered::new(rule.clone(), x0.clone(), Boundary::Fixed(0.0), Execution::Serial)?;
/// exact.step();
/// let mut dense = Synchronous::new(rule, x0, Boundary::Fixed(0.0), Execution::Serial)?;
/// dense.run_until_stable(&Stop::new(0.0, 1000)?)?;
/// assert_eq!(exact.state(), dense.state());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct Ordered<T, D> {
    lat: Lattice<T, D, MaxPlusRule<T>>,
    loffsets: Vec<isize>,
    scratch: Scratch,
    /// The value each cell had when it was last expanded is current: one bit per cell.
    expanded: Vec<u64>,
    /// Cells that accept propagation (not fixed, gain ≠ 0): one bit per cell.
    open: Vec<u64>,
    /// `open` matches the rule as it is now (the cell editors keep it so; `rule_mut` ends it).
    open_fresh: bool,
    /// For a full solve, each gated tap's links that are open: `open & gate`, tap after tap.
    links: Vec<u64>,
    /// Cells far enough from the edge that every reader is `cell − offset`: one bit per cell.
    deep: Vec<u64>,
    /// The other cells, near the edge.
    border: Vec<u32>,
    buckets: Vec<Vec<u32>>,
    heap: BinaryHeap<Entry<T>>,
    /// The centre tap, whose self-link never improves a value.
    centre: usize,
    /// The state before the solve, reused by every solve.
    before: Vec<T>,
    /// Whether the halo lags behind the state.
    halo_stale: bool,
    solved: bool,
    /// The cells a queue run starts from.
    seeds: Vec<u32>,
    /// The incremental repair's bookkeeping (see [`Ordered::repair`]).
    repair: repair::Book<T>,
}

/// A heap entry ordered by value, largest first.
#[derive(Debug, Clone, Copy)]
struct Entry<T>(T, u32);

impl<T: Real> PartialEq for Entry<T> {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl<T: Real> Eq for Entry<T> {}
impl<T: Real> PartialOrd for Entry<T> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl<T: Real> Ord for Entry<T> {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0
            .partial_cmp(&o.0)
            .unwrap_or(Ordering::Equal)
            .then(o.1.cmp(&self.1))
    }
}

fn not_monotone(what: &'static str, value: f64) -> CoreError {
    CoreError::NotMonotone { what, value }
}

impl<T: Real, D: Dimension> Ordered<T, D> {
    /// The exact schedule of `rule` from `initial`, with `boundary` around the lattice.
    ///
    /// # Errors
    /// [`CoreError::NotMonotone`] naming the first offending setting, the lattice errors of
    /// [`crate::Synchronous::new`], or [`CoreError::TooLarge`] beyond 2³² cells.
    pub fn new(
        rule: MaxPlusRule<T>,
        initial: Array<T, D>,
        boundary: Boundary<T>,
        exec: Execution,
    ) -> Result<Self, CoreError> {
        check_monotone(&rule)?;
        if u32::try_from(initial.len()).is_err() {
            return Err(CoreError::TooLarge {
                shape: initial.shape().to_vec(),
            });
        }
        let lat = Lattice::new(rule, initial, boundary, exec)?;
        let centre = lat.rule.kernel.offsets.centre().unwrap_or(usize::MAX);
        let loffsets = lat
            .rule
            .neighbourhood()
            .iter()
            .map(|o| lat.halo.geom.lattice_offset(o))
            .collect();
        let words = lat.state.len().div_ceil(64);
        let (deep, border) = lat.halo.geom.deep_cells();
        Ok(Ordered {
            lat,
            loffsets,
            scratch: Scratch::default(),
            expanded: vec![0; words],
            open: vec![0; words],
            open_fresh: false,
            links: Vec::new(),
            deep,
            border,
            buckets: Vec::new(),
            heap: BinaryHeap::new(),
            centre,
            before: Vec::new(),
            halo_stale: false,
            solved: false,
            seeds: Vec::new(),
            repair: repair::Book::new(words),
        })
    }

    /// The current state: the initial state before the first step, the fixed point after.
    pub fn state(&self) -> ArrayView<'_, T, D> {
        self.lat.view()
    }

    /// The rule.
    pub fn rule(&self) -> &MaxPlusRule<T> {
        &self.lat.rule
    }

    /// The rule, for editing its inputs; the next step solves again from the current state.
    ///
    /// The edits must keep the rule monotone (gains in {0, 1}, or −1 with the abs output),
    /// which [`Ordered::new`] checked and a step does not check again: through
    /// [`MaxPlusRule::set_gain`] a gain of 0.5 goes in, and the solve then does not find the
    /// fixed point. [`Ordered::set_gain`] and [`Ordered::set_held`] check, and keep the
    /// solver's bookkeeping instead of rebuilding it.
    pub fn rule_mut(&mut self) -> &mut MaxPlusRule<T> {
        self.solved = false;
        self.open_fresh = false;
        self.repair.forget();
        self.repair.costs = None;
        self.repair.sources = None;
        &mut self.lat.rule
    }

    /// Replaces the whole state; the next step solves again from it. Buffers are reused, so
    /// solving many fields on one lattice allocates nothing after the first.
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] or [`CoreError::NonFiniteValue`].
    pub fn reset(&mut self, state: ArrayView<'_, T, D>) -> Result<(), CoreError> {
        let shape = self.lat.halo.geom.shape.clone();
        if state.shape() != shape.as_slice() {
            return Err(CoreError::ShapeMismatch {
                what: "state",
                expected: shape,
                found: state.shape().to_vec(),
            });
        }
        if let Some((flat, v)) = state
            .iter()
            .enumerate()
            .find(|(_, v)| !crate::Cell::is_finite(**v))
        {
            return Err(CoreError::NonFiniteValue {
                what: "state",
                cell: crate::grid::unravel(flat, &shape),
                value: crate::Cell::to_f64(*v),
            });
        }
        match state.as_slice() {
            Some(s) => self.lat.state.copy_from_slice(s),
            None => {
                for (x, &v) in self.lat.state.iter_mut().zip(state.iter()) {
                    *x = v;
                }
            }
        }
        self.lat.refill();
        self.halo_stale = false;
        self.solved = false;
        self.repair.forget();
        Ok(())
    }

    /// Overwrites the state of the cell at `index` (`(i, j)` on a 2-D lattice); the next
    /// step solves again.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the index when it is outside the lattice
    /// ([`CoreError::DimensionMismatch`] for an `IxDyn` index of another length), or
    /// [`CoreError::NonFiniteValue`] for a NaN or infinite value.
    pub fn set_cell(&mut self, index: D::Pattern, value: T) -> Result<(), CoreError> {
        let cell = self.flat(index)?;
        crate::schedule::check_cell(cell, value, &self.lat.halo.geom, &self.lat.rule)?;
        self.fresh_halo();
        self.lat.state[cell] = value;
        let src = self.lat.rule.source(value);
        self.lat.halo.set(cell, src, &mut self.scratch);
        self.solved = false;
        self.repair.forget();
        Ok(())
    }

    fn fresh_halo(&mut self) {
        if self.halo_stale {
            self.lat.refill();
            self.halo_stale = false;
        }
    }

    /// Solves for the fixed point and returns the largest change from the state before.
    fn solve(&mut self) -> f64 {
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

    /// The fixed-point values at `cells` (indices as `(i, j)` on a 2-D lattice), bit for bit
    /// those a [`Stepper::step`] would give, without changing the state.
    ///
    /// The solve runs in order of value as a step does and stops once every cell asked for
    /// holds its final value, so it visits only the cells whose value is at least about the
    /// smallest of theirs: for a distance field, the cells no farther from the sources than
    /// the farthest cell asked for. A shortest-path search stops at its goal the same way.
    /// The state, the halo and the repair's bookkeeping are left as they were, so that one
    /// solver answers query after query on inputs edited in between (through
    /// [`Ordered::set_cell`], [`Ordered::set_held`] and the other cell editors).
    ///
    /// # Complexity
    /// Three passes over the lattice (the first step's keys, the seeds, the restore), then the
    /// queue over the cells visited. With the state already solved, only the reads.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the first index outside the lattice (or
    /// [`CoreError::DimensionMismatch`] for an `IxDyn` index of another length); nothing is
    /// solved then.
    ///
    /// ```
    /// use cnn_core::{Boundary, CloningTemplate, Execution, MaxPlusRule, Moore, Ordered, Stepper};
    /// use ndarray::Array2;
    /// let a = CloningTemplate::from_fn(Moore(1), 2, |o| if o == [0, 0] { 0.0 } else { -1.0 })?;
    /// let mut held = Array2::from_elem((50, 50), false);
    /// held[(0, 0)] = true;
    /// let rule = MaxPlusRule::new(&a, ndarray::Ix2(50, 50))?.with_fixed(held.view())?;
    /// let mut x0 = Array2::zeros((50, 50));
    /// x0[(0, 0)] = 100.0;
    /// let mut field = Ordered::new(rule, x0.clone(), Boundary::Fixed(0.0), Execution::Serial)?;
    /// // Chebyshev distance 3 from the held cell: 100 − 3.
    /// assert_eq!(field.fixed_point_at(&[(3, 2)])?, vec![97.0]);
    /// assert_eq!(field.state(), x0);
    /// field.step();
    /// assert_eq!(field.state()[(3, 2)], 97.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn fixed_point_at(&mut self, cells: &[D::Pattern]) -> Result<Vec<T>, CoreError> {
        self.on_flat(cells, |this, flat| {
            if this.solved {
                flat.iter().map(|&q| this.lat.state[q]).collect()
            } else {
                this.query(flat)
            }
        })
    }

    /// [`Ordered::fixed_point_at`] on C-order positions, from an unsolved state.
    fn query(&mut self, cells: &[usize]) -> Vec<T> {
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
    fn first_step(&mut self) -> T {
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
    fn run_queue<const MODE: u8>(&mut self, top: T, level: T) {
        let rule = &self.lat.rule;
        let (min_cost, max_cost) = *self.repair.costs.get_or_insert_with(|| cost_range(rule));
        if min_cost > 0.0 && max_cost.is_finite() && max_cost / min_cost <= MAX_BUCKETS {
            let count = (max_cost / min_cost).ceil() as usize + 2;
            self.run_buckets::<MODE>(top, level, count, min_cost);
        } else {
            self.run_heap::<MODE>(level);
        }
    }

    fn relax(
        &mut self,
        c: usize,
        mut push: impl FnMut(&mut Vec<Vec<u32>>, &mut BinaryHeap<Entry<T>>, usize, T),
    ) {
        let yc = self.lat.state[c];
        let Ordered {
            lat,
            loffsets,
            scratch,
            expanded,
            open,
            deep,
            buckets,
            heap,
            centre,
            ..
        } = self;
        let centre = *centre;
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
    fn seed_threshold(&self, low: T) -> T {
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
    fn take(&mut self, c: usize) -> bool {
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
    fn run_buckets<const MODE: u8>(&mut self, top: T, level: T, count: usize, width: f64) {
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
        let repair::Bounds {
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
    fn run_heap<const MODE: u8>(&mut self, level: T) {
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

/// Cells a whole-lattice pass of the solve takes at once: independent lanes, so that the
/// compiler keeps them in vector registers and the running minimum and maximum are eight
/// short chains instead of one long one.
const LANES: usize = 8;

/// `W` values of an optional per-cell array from cell `i` on, or `absent` when there is none.
#[inline(always)]
fn lanes<U: Copy, const W: usize>(values: Option<&[U]>, i: usize, absent: U) -> [U; W] {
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
fn keys_of<T: Real, const W: usize>(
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
fn first_keys<T: Real>(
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
fn keys_above<T: Real>(keys: &[T], seed: T, seeds: &mut Vec<u32>) {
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
fn x_of<T: Real, const W: usize>(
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
fn back_to_x<T: Real>(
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
fn fill_open<T: Real>(open: &mut [u64], n: usize, fixed: Option<&[bool]>, gain: Option<&[T]>) {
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
struct FastTap<'a, T> {
    offset: isize,
    weight: T,
    /// The cells whose link from this tap is open, before the gate.
    mask: &'a [u64],
    gate: Option<&'a [u64]>,
}

/// The non-centre taps as [`FastTap`]s, or `None` when a tap has a weight map.
fn fast_taps<'a, T: Copy>(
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

/// The smallest positive and the largest finite cost (−weight) over all taps except the centre.
fn cost_range<T: Real>(rule: &MaxPlusRule<T>) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi: f64 = 0.0;
    let mut see = |w: T| {
        let c = -crate::Cell::to_f64(w);
        if c.is_finite() {
            hi = hi.max(c);
            if c > 0.0 {
                lo = lo.min(c);
            }
        }
    };
    for k in 0..rule.kernel.weights.len() {
        if rule.kernel.offsets.get(k).iter().all(|&o| o == 0) {
            continue;
        }
        rule.kernel.tap_values(k).for_each(&mut see);
    }
    (lo, hi)
}

/// Whether some non-centre tap has weight exactly 0 somewhere.
fn has_zero_cost<T: Real>(rule: &MaxPlusRule<T>) -> bool {
    (0..rule.kernel.weights.len()).any(|k| {
        !rule.kernel.offsets.get(k).iter().all(|&o| o == 0)
            && rule.kernel.tap_values(k).any(|w| w == T::zero())
    })
}

pub(crate) fn check_monotone<T: Real>(rule: &MaxPlusRule<T>) -> Result<(), CoreError> {
    let abs = match rule.output() {
        Output::Identity => false,
        Output::Abs => true,
        _ => {
            return Err(not_monotone(
                "output function (only identity or abs)",
                f64::NAN,
            ));
        }
    };
    if let Some(gain) = &rule.gain {
        for &u in gain {
            let ok = u == T::zero() || u == T::one() || (abs && u == -T::one());
            if !ok {
                return Err(not_monotone(
                    "gain u (must be 0 or 1, or -1 with the abs output)",
                    crate::Cell::to_f64(u),
                ));
            }
        }
    }
    let centre = rule
        .kernel
        .offsets
        .centre()
        .ok_or_else(|| not_monotone("centre tap (missing)", f64::NAN))?;
    for k in 0..rule.kernel.weights.len() {
        let check = |w: T| {
            if k == centre {
                if w != T::zero() {
                    return Err(not_monotone(
                        "centre weight (must be 0)",
                        crate::Cell::to_f64(w),
                    ));
                }
            } else if w > T::zero() {
                return Err(not_monotone(
                    "weight (must be <= 0)",
                    crate::Cell::to_f64(w),
                ));
            }
            Ok(())
        };
        // A gated-off centre is a centre of weight −∞: values could fall there.
        if k == centre && matches!(rule.kernel.weights[k], TapWeight::Gated { .. }) {
            return Err(not_monotone("centre tap (gated)", f64::NAN));
        }
        rule.kernel.tap_values(k).try_for_each(check)?;
    }
    Ok(())
}

impl<T: Real, D: Dimension> Stepper for Ordered<T, D> {
    type Cell = T;

    /// Solves to the fixed point. A second step, with nothing changed, has residual 0.
    fn step(&mut self) -> f64 {
        let residual = if self.solved { 0.0 } else { self.solve() };
        self.solved = true;
        residual
    }

    fn steps(&self) -> usize {
        self.lat.steps
    }

    fn view(&self) -> ndarray::ArrayViewD<'_, T> {
        self.lat.view().into_dyn().insert_axis(ndarray::Axis(0))
    }
}
