//! Incremental repair: the least fixed point of the ordered schedule kept up to date while a
//! few inputs change, at a cost that grows with what the change reaches, not with the lattice.
//!
//! The invariant is that the state is the least fixed point of the current inputs: the state
//! a solve reaches from the *basal* state (held cells at their values, every other cell 0).
//! An edit can raise support (a cell opens, a floor rises), lower it (a cell closes, a floor
//! falls, a held cell changes), or, under [`Output::Abs`], only flip the sign of a cell (a gain
//! of 1 becomes −1: a robot in the paper's eq. 10), which changes nothing its neighbours read.
//!
//! A repair, in the spirit of LPA* and the dynamic shortest-path algorithm of Ramalingam and
//! Reps:
//! 1. every cell whose support was lowered is *reset*; so is, in order of decreasing value,
//!    every cell that no longer has a neighbour (or its own floor) giving it its value;
//! 2. the reset cells and the raised cells are seeded with what their neighbours give them
//!    now, and the ordered propagation of the full solve runs from those seeds only.
//!
//! Every value is a sum along a chain of links that the full solve also computes, in the
//! same order of operations, so the repaired state equals a solve from nothing bit for bit.

use super::Ordered;
use super::queue::{BOUNDED, Entry};
use crate::index::CellIndex;
use crate::rule::LocalRule;
use ndarray::Dimension;

use crate::cell::Real;
use crate::error::CoreError;
use crate::kernel::bit;
use crate::output::Output;
use std::collections::BinaryHeap;

/// What one call of [`Ordered::repair`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Repair {
    /// Whether the state was solved from the basal state instead of repaired: on the first
    /// repair, after [`Ordered::reset`], [`Ordered::set_cell`], [`Ordered::rule_mut`] or a
    /// plain step, or when the values are so large that a step's cost could round away.
    pub from_scratch: bool,
    /// Cells whose inputs were edited since the last repair.
    pub edited: usize,
    /// Cells whose support was removed, reset and refilled.
    pub reset: usize,
    /// Cells expanded by the ordered propagation.
    pub expanded: usize,
}

/// The inputs of a cell when it was first edited after a repair.
#[derive(Debug, Clone, Copy)]
pub(super) struct Edit<T> {
    pub(in crate::ordered) cell: u32,
    pub(in crate::ordered) gain: T,
    pub(in crate::ordered) floor: T,
    pub(in crate::ordered) held: bool,
    pub(in crate::ordered) value: T,
}

/// The repair's bookkeeping, kept in the solver so that repairs allocate nothing once warm.
#[derive(Debug, Clone)]
pub(in crate::ordered) struct Book<T> {
    /// The state is the least fixed point of the inputs before the pending edits.
    pub(in crate::ordered) least: bool,
    pub(in crate::ordered) edits: Vec<Edit<T>>,
    pub(in crate::ordered) edited: Vec<u64>,
    /// Open cells with a negative gain, which hold −y (maybe stale: checked when used).
    pub(in crate::ordered) negative: Vec<u32>,
    pub(in crate::ordered) marked: Vec<u64>,
    pub(in crate::ordered) roots: Vec<(u32, T)>,
    pub(in crate::ordered) raises: Vec<u32>,
    pub(in crate::ordered) held: Vec<(u32, T)>,
    pub(in crate::ordered) candidates: BinaryHeap<Entry<T>>,
    /// Cells reset or expanded by the running repair (or the run that tracks them).
    pub(in crate::ordered) touched: Vec<u32>,
    /// The smallest positive and largest finite cost of the rule, once computed.
    pub(in crate::ordered) costs: Option<(f64, f64)>,
    /// The largest |value| so far: with the smallest cost, it tells whether sums can round.
    pub(in crate::ordered) scale: f64,
    /// Cells written by the last bounded solve (with repeats), to reset before the next.
    pub(in crate::ordered) written: Vec<u32>,
    /// Whether the state is a bounded solve's (only `written` cells differ from basal).
    pub(in crate::ordered) bounded: bool,
    /// The settle set of a bounded solve: one bit per cell, and how many are not yet done.
    pub(in crate::ordered) settle: Vec<u64>,
    pub(in crate::ordered) settle_list: Vec<u32>,
    /// The settle set's C-order positions, reused by every bounded solve and query.
    pub(in crate::ordered) settle_cells: Vec<usize>,
    pub(in crate::ordered) remaining: usize,
    /// Every cell that may hold a floor above 0 or be held (a superset, with repeats), so
    /// that a bounded solve finds its sources without a scan of the lattice; `None` until
    /// the first scan, and after [`Ordered::rule_mut`].
    pub(in crate::ordered) sources: Option<Vec<u32>>,
    /// The open bits match the inputs before the pending edits.
    pub(in crate::ordered) open_valid: bool,
}

/// The parts of the book a queue run writes.
pub(in crate::ordered) struct Bounds<'a> {
    pub touched: &'a mut Vec<u32>,
    pub written: &'a mut Vec<u32>,
    pub settle: &'a mut [u64],
    pub remaining: &'a mut usize,
}

impl<T: Real> Book<T> {
    pub(in crate::ordered) fn new(words: usize) -> Self {
        Book {
            least: false,
            edits: Vec::new(),
            edited: vec![0; words],
            negative: Vec::new(),
            marked: vec![0; words],
            roots: Vec::new(),
            raises: Vec::new(),
            held: Vec::new(),
            candidates: BinaryHeap::new(),
            touched: Vec::new(),
            costs: None,
            scale: 0.0,
            written: Vec::new(),
            bounded: false,
            settle: vec![0; words],
            settle_list: Vec::new(),
            settle_cells: Vec::new(),
            remaining: 0,
            sources: None,
            open_valid: false,
        }
    }

    pub(in crate::ordered) fn bounds(&mut self) -> Bounds<'_> {
        Bounds {
            touched: &mut self.touched,
            written: &mut self.written,
            settle: &mut self.settle,
            remaining: &mut self.remaining,
        }
    }

    /// Counts `c` as settled if it is in the settle set and was not counted before; whether
    /// the set is now done.
    pub(in crate::ordered) fn settled(&mut self, c: usize) -> bool {
        if bit(&self.settle, c) {
            set_bit(&mut self.settle, c, false);
            self.remaining -= 1;
        }
        self.remaining == 0
    }

    /// The state may no longer be the least fixed point: the next repair starts from scratch.
    pub(in crate::ordered) fn forget(&mut self) {
        self.least = false;
        self.bounded = false;
        for e in self.edits.drain(..) {
            let c = e.cell as usize;
            self.edited[c / 64] &= !(1u64 << (c % 64));
        }
    }
}

pub(super) fn set_bit(bits: &mut [u64], i: usize, on: bool) {
    let (w, b) = (i / 64, 1u64 << (i % 64));
    if on {
        bits[w] |= b;
    } else {
        bits[w] &= !b;
    }
}

impl<T: Real, D: Dimension> Ordered<T, D> {
    pub(super) fn repair_until_flat(&mut self, settle: &[usize], level: T) -> Repair {
        let n = self.lat.state.len();
        let zero = T::zero();
        let abs = self.lat.rule.output() == Output::Abs;
        let edited = self.repair.edits.len();
        // 1. Back to the basal state.
        let mut written = std::mem::take(&mut self.repair.written);
        let reset = written.len();
        if self.repair.bounded && !self.halo_stale {
            for &q in &written {
                let q = q as usize;
                if !self.held_at(q) {
                    self.lat.state[q] = zero;
                    self.set_halo(q, zero);
                }
            }
        } else {
            self.reset_to_basal();
            self.expanded.iter_mut().for_each(|w| *w = 0);
            self.repair.open_valid = false;
        }
        written.clear();
        // 2. Which cells accept propagation.
        for e in &self.repair.edits {
            let q = e.cell as usize;
            if !self.held_at(q) {
                self.lat.state[q] = zero;
                self.lat.halo.set(q, zero, &mut self.scratch);
            }
        }
        if self.repair.open_valid {
            for e in &self.repair.edits {
                let q = e.cell as usize;
                let open = !self.held_at(q) && self.gain_at(q) != zero;
                set_bit(&mut self.open, q, open);
            }
        } else {
            let rule = &self.lat.rule;
            super::fill_open(
                &mut self.open,
                n,
                rule.fixed.as_deref(),
                rule.gain.as_deref(),
            );
            self.repair.open_valid = true;
            self.open_fresh = true;
        }
        for e in self.repair.edits.drain(..) {
            set_bit(&mut self.repair.edited, e.cell as usize, false);
        }
        // 3. The sources: floors above 0 and held cells, and the border's first step.
        self.seeds.clear();
        let mut held = std::mem::take(&mut self.repair.held);
        held.clear();
        let y0 = |x: T| if abs { x.abs() } else { x };
        // Held cells, then floors on open cells, in C order, from the list of cells that may
        // be sources (one scan of the lattice the first time).
        let mut sources = self.repair.sources.take().unwrap_or_else(|| {
            let rule = &self.lat.rule;
            let held = rule.fixed.iter().flat_map(|f| f.iter().enumerate());
            let floors = rule.floor.iter().flat_map(|v| v.iter().enumerate());
            held.filter(|(_, f)| **f)
                .map(|(q, _)| q as u32)
                .chain(floors.filter(|(_, v)| **v > zero).map(|(q, _)| q as u32))
                .collect()
        });
        sources.sort_unstable();
        sources.dedup();
        sources.retain(|&q| self.held_at(q as usize) || self.floor_at(q as usize) > zero);
        for &c in &sources {
            let q = c as usize;
            if self.held_at(q) {
                let x = self.lat.state[q];
                if y0(x) > zero {
                    held.push((c, x));
                    self.lat.state[q] = y0(x);
                    self.seeds.push(c);
                }
            }
        }
        for &c in &sources {
            let q = c as usize;
            let v = self.floor_at(q);
            if v > zero && bit(&self.open, q) {
                self.lat.state[q] = v;
                self.seeds.push(c);
            }
        }
        self.repair.sources = Some(sources);
        for k in 0..self.border.len() {
            let q = self.border[k] as usize;
            if bit(&self.open, q) {
                let first = y0(self.lat.rule.next(zero, &self.lat.window(q)));
                if first > self.lat.state[q] {
                    if self.lat.state[q] == zero {
                        self.seeds.push(q as u32);
                    }
                    self.lat.state[q] = first;
                }
            }
        }
        written.extend_from_slice(&self.seeds);
        self.repair.written = written;
        // 4. The settle set: its open cells must be expanded.
        self.mark_settle(settle);
        let remaining = self.repair.remaining;
        let top = self
            .seeds
            .iter()
            .map(|&c| self.lat.state[c as usize])
            .fold(T::neg_infinity(), |m, v| if v > m { v } else { m });
        if (remaining > 0 || level <= top) && !self.seeds.is_empty() {
            self.run_queue::<{ BOUNDED }>(top, level);
        }
        // 5. The halo, the signs and the marks, on the written cells only.
        let written = std::mem::take(&mut self.repair.written);
        for &q in &written {
            let q = q as usize;
            set_bit(&mut self.expanded, q, false);
            if bit(&self.repair.marked, q) {
                continue;
            }
            set_bit(&mut self.repair.marked, q, true);
            let y = self.lat.state[q];
            self.set_halo(q, self.lat.rule.source(y));
            if self.gain_at(q) < zero && !self.held_at(q) {
                self.lat.state[q] = -y;
            }
        }
        for &q in &written {
            set_bit(&mut self.repair.marked, q as usize, false);
        }
        for &(q, x) in &held {
            self.lat.state[q as usize] = x;
        }
        self.clear_settle();
        let expanded = written.len();
        self.repair.written = written;
        self.repair.held = held;
        self.repair.least = false;
        self.repair.bounded = true;
        self.solved = false;
        Repair {
            from_scratch: true,
            edited,
            reset,
            expanded,
        }
    }

    /// Every cell but the held ones back to 0, and the halo with them.
    pub(super) fn reset_to_basal(&mut self) {
        let held = self.lat.rule.fixed.as_deref();
        for (q, x) in self.lat.state.iter_mut().enumerate() {
            if !held.is_some_and(|f| f[q]) {
                *x = T::zero();
            }
        }
        self.lat.refill();
        self.halo_stale = false;
    }

    pub(super) fn repair_from_scratch(&mut self, edited: usize) -> Repair {
        self.reset_to_basal();
        self.solved = false;
        crate::Stepper::step(self);
        self.lat.refill();
        self.halo_stale = false;
        self.expanded.iter_mut().for_each(|w| *w = 0);
        let book = &mut self.repair;
        book.forget();
        let rule = &self.lat.rule;
        book.negative.clear();
        if let Some(gain) = &rule.gain {
            book.negative.extend(
                (0u32..)
                    .zip(gain)
                    .filter(|&(q, &u)| {
                        u < T::zero() && !rule.fixed.as_ref().is_some_and(|f| f[q as usize])
                    })
                    .map(|(q, _)| q),
            );
        }
        book.scale = self
            .lat
            .state
            .iter()
            .fold(0.0, |m: f64, &x| m.max(x.to_f64().abs()));
        book.least = true;
        Repair {
            from_scratch: true,
            edited,
            reset: 0,
            expanded: self.lat.state.len(),
        }
    }

    /// Sorts the edits into roots (support lowered) and raises, updates the open bits, and
    /// turns every cell that may hold −y into y.
    pub(super) fn classify(&mut self, edits: &[Edit<T>], abs: bool) {
        let zero = T::zero();
        let mut roots = std::mem::take(&mut self.repair.roots);
        let mut raises = std::mem::take(&mut self.repair.raises);
        let mut held = std::mem::take(&mut self.repair.held);
        roots.clear();
        raises.clear();
        held.clear();
        for e in edits {
            let q = e.cell as usize;
            let (u, v, h) = (self.gain_at(q), self.floor_at(q), self.held_at(q));
            set_bit(&mut self.open, q, !h && u != zero);
            if h {
                held.push((e.cell, self.lat.state[q]));
            }
            // A held value written and released again leaves a state the inputs no longer
            // hold: that is a change too.
            let lower = e.held != h
                || e.value != self.lat.state[q]
                || (e.gain != zero && u == zero)
                || v < e.floor;
            let raise = (e.gain == zero && u != zero) || v > e.floor;
            let y_old = if abs { e.value.abs() } else { e.value };
            if lower {
                roots.push((e.cell, y_old));
            } else if raise {
                raises.push(e.cell);
            }
        }
        if abs {
            let state = &mut self.lat.state;
            for &q in &self.repair.negative {
                state[q as usize] = state[q as usize].abs();
            }
            for e in edits {
                state[e.cell as usize] = state[e.cell as usize].abs();
            }
        }
        self.repair.roots = roots;
        self.repair.raises = raises;
        self.repair.held = held;
    }

    /// What the non-centre taps and the floor give cell `q` from the halo as it stands.
    pub(super) fn support(&self, q: usize) -> T {
        let rule = &self.lat.rule;
        let window = self.lat.window(q);
        let mut acc = self.floor_at(q);
        for k in 0..rule.kernel.weights.len() {
            if k == self.centre {
                continue;
            }
            if let Some(w) = rule.kernel.link(k, q) {
                let c = w + window.get(k);
                if c > acc {
                    acc = c;
                }
            }
        }
        acc
    }

    /// Resets the roots and, in order of decreasing value, every cell left without support;
    /// returns how many, or `None` (with the marks still set) once they exceed an eighth of
    /// the lattice, when solving from scratch costs less.
    pub(super) fn mark(&mut self) -> Option<usize> {
        let budget = self.lat.state.len() / 8 + 64;
        let roots = std::mem::take(&mut self.repair.roots);
        self.repair.touched.clear();
        self.repair.candidates.clear();
        for &(r, y_old) in &roots {
            self.mark_one(r as usize, y_old);
        }
        while let Some(Entry(y, q)) = self.repair.candidates.pop() {
            let q = q as usize;
            if bit(&self.repair.marked, q) || self.lat.state[q] != y {
                continue;
            }
            if self.support(q) >= y {
                continue;
            }
            self.mark_one(q, y);
            if self.repair.touched.len() > budget {
                self.repair.roots = roots;
                return None;
            }
        }
        let zero = T::zero();
        for &q in &self.repair.touched {
            self.lat.state[q as usize] = zero;
        }
        // Held cells come back at their (new) values, as sources for the refill.
        for &(q, v) in &self.repair.held {
            let q = q as usize;
            self.lat.state[q] = if self.lat.rule.output() == Output::Abs {
                v.abs()
            } else {
                v
            };
            let src = self.lat.rule.source(v);
            self.lat.halo.set(q, src, &mut self.scratch);
        }
        self.repair.roots = roots;
        Some(self.repair.touched.len())
    }

    /// Resets `q` (its halo now reads 0) and queues the readers it may have supported.
    pub(super) fn mark_one(&mut self, q: usize, y_old: T) {
        set_bit(&mut self.repair.marked, q, true);
        self.repair.touched.push(q as u32);
        let zero = T::zero();
        self.lat.halo.set(q, zero, &mut self.scratch);
        let Ordered {
            lat,
            loffsets,
            scratch,
            open,
            repair,
            ..
        } = self;
        let state = &lat.state;
        let marked = &repair.marked;
        let candidates = &mut repair.candidates;
        lat.halo.for_each_reader(
            q,
            lat.rule.neighbourhood(),
            loffsets,
            scratch,
            &mut |r, _| {
                let y = state[r];
                if bit(open, r) && !bit(marked, r) && y < y_old && y > zero {
                    candidates.push(Entry(y, r as u32));
                }
            },
        );
    }

    /// Seeds the reset cells and the raised ones with what their neighbours give them now.
    pub(super) fn seed(&mut self) {
        self.seeds.clear();
        let touched = std::mem::take(&mut self.repair.touched);
        let raises = std::mem::take(&mut self.repair.raises);
        for &c in touched.iter().chain(&raises) {
            let q = c as usize;
            if self.held_at(q) {
                self.seeds.push(c);
                continue;
            }
            if !bit(&self.open, q) {
                continue;
            }
            let key = self.support(q);
            if key > self.lat.state[q] {
                self.lat.state[q] = key;
                self.seeds.push(c);
            }
        }
        self.repair.touched = touched;
        self.repair.raises = raises;
    }

    /// Brings the halo up to date on every touched cell, clears the marks, and turns y back
    /// into x: −y where the gain is −1, the held values where cells are held.
    pub(super) fn finish(&mut self, edits: &[Edit<T>], abs: bool) {
        let book = &mut self.repair;
        for &q in &book.touched {
            let q = q as usize;
            let src = self.lat.rule.source(self.lat.state[q]);
            self.lat.halo.set(q, src, &mut self.scratch);
            set_bit(&mut self.expanded, q, false);
            set_bit(&mut book.marked, q, false);
        }
        book.touched.clear();
        let rule = &self.lat.rule;
        let gain_below = |q: usize| {
            rule.gain.as_ref().is_some_and(|g| g[q] < T::zero())
                && !rule.fixed.as_ref().is_some_and(|f| f[q])
        };
        let edited = &book.edited;
        book.negative
            .retain(|&q| gain_below(q as usize) && !bit(edited, q as usize));
        book.negative.extend(
            edits
                .iter()
                .map(|e| e.cell)
                .filter(|&q| gain_below(q as usize)),
        );
        for e in edits {
            set_bit(&mut book.edited, e.cell as usize, false);
        }
        let state = &mut self.lat.state;
        if abs {
            for &q in &book.negative {
                state[q as usize] = -state[q as usize];
            }
        }
        for &(q, v) in &book.held {
            state[q as usize] = v;
        }
    }

    /// Writes the halo of one cell: a single store away from the edge.
    pub(super) fn set_halo(&mut self, q: usize, value: T) {
        if bit(&self.deep, q) {
            let p = self.lat.halo.geom.padded_index(q);
            self.lat.halo.data[p] = value;
        } else {
            self.lat.halo.set(q, value, &mut self.scratch);
        }
    }

    /// Keeps the list of possible sources, once there is one, a superset after an edit. A
    /// list grown past an eighth of the lattice (edits without bounded solves, which trim it)
    /// is dropped, and the next bounded solve scans again.
    pub(super) fn note_source(&mut self, cell: usize) {
        let limit = self.lat.state.len() / 8 + 1024;
        if let Some(sources) = &mut self.repair.sources {
            sources.push(cell as u32);
            if sources.len() > limit {
                self.repair.sources = None;
            }
        }
    }

    pub(super) fn note(&mut self, cell: usize) {
        self.solved = false;
        if bit(&self.repair.edited, cell) {
            return;
        }
        set_bit(&mut self.repair.edited, cell, true);
        let edit = Edit {
            cell: cell as u32,
            gain: self.gain_at(cell),
            floor: self.floor_at(cell),
            held: self.held_at(cell),
            value: self.lat.state[cell],
        };
        self.repair.edits.push(edit);
    }

    /// Keeps a fresh `open` bit fresh after an edit of `cell`'s gain or hold.
    pub(super) fn refresh_open(&mut self, cell: usize) {
        if self.open_fresh {
            let open = !self.held_at(cell) && self.gain_at(cell) != T::zero();
            set_bit(&mut self.open, cell, open);
        }
    }

    pub(super) fn costs(&mut self) -> (f64, f64) {
        let rule = &self.lat.rule;
        *self
            .repair
            .costs
            .get_or_insert_with(|| super::cost_range(rule))
    }

    pub(super) fn floor_at(&self, q: usize) -> T {
        self.lat
            .rule
            .floor
            .as_ref()
            .map_or(T::neg_infinity(), |v| v[q])
    }

    /// Marks the open cells of `cells` as the settle set of a queue run, which counts each
    /// of them once it holds its final value and stops when none is left.
    pub(in crate::ordered) fn mark_settle(&mut self, cells: &[usize]) {
        let book = &mut self.repair;
        book.remaining = 0;
        for &q in cells {
            if bit(&self.open, q) && !bit(&book.settle, q) {
                set_bit(&mut book.settle, q, true);
                book.settle_list.push(q as u32);
                book.remaining += 1;
            }
        }
    }

    /// Clears what is left of the settle set.
    pub(in crate::ordered) fn clear_settle(&mut self) {
        for q in self.repair.settle_list.drain(..) {
            set_bit(&mut self.repair.settle, q as usize, false);
        }
    }

    /// Runs `f` on the C-order positions of `indices`, gathered in a buffer the solver
    /// reuses. The first index outside the lattice is the error, and `f` does not run then,
    /// so that a bad index changes nothing.
    pub(in crate::ordered) fn on_flat<R>(
        &mut self,
        indices: &[D::Pattern],
        f: impl FnOnce(&mut Self, &[usize]) -> R,
    ) -> Result<R, CoreError>
    where
        D::Pattern: CellIndex,
    {
        let mut cells = std::mem::take(&mut self.repair.settle_cells);
        cells.clear();
        let gathered = indices.iter().try_for_each(|index| {
            cells.push(self.flat(index)?);
            Ok(())
        });
        let result = gathered.map(|()| f(self, &cells));
        self.repair.settle_cells = cells;
        result
    }

    /// The C-order position of the cell at `index`.
    pub(in crate::ordered) fn flat(&self, index: impl CellIndex) -> Result<usize, CoreError> {
        index.flat(&self.lat.halo.geom.shape)
    }

    pub(in crate::ordered) fn gain_at(&self, q: usize) -> T {
        self.lat.rule.gain.as_ref().map_or(T::one(), |g| g[q])
    }

    pub(in crate::ordered) fn held_at(&self, q: usize) -> bool {
        self.lat.rule.fixed.as_ref().is_some_and(|f| f[q])
    }
}
