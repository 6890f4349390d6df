//! The ordered exact schedule for monotone (max, +) rules: the fixed point of the synchronous
//! diffusion in one pass, processing the wavefront in order of value.
//!
//! This file holds the type and its whole public API, one way for each need:
//!
//! - build it: [`Ordered::new`];
//! - solve everything from the current state: a [`Stepper`] step;
//! - solve at cells: [`Ordered::fixed_point_at`] reads the fixed point at a few cells without
//!   solving the rest or changing the state;
//! - repair after edits: edit the inputs ([`Ordered::set_gain`], [`Ordered::set_floor`],
//!   [`Ordered::set_held`], [`Ordered::set_cell`]), then bring the state to the least fixed
//!   point of the new inputs, everywhere ([`Ordered::repair`]) or only as far as some cells or
//!   a level need ([`Ordered::repair_until`]).
//!
//! The private submodules: the solve and its queue (`solve`, `queue`), the lane-wise passes
//! that key and restore the lattice (`keys`), the incremental repair's bookkeeping
//! (`repair`) and the monotonicity check (`monotone`).

mod keys;
mod monotone;
mod queue;
mod repair;
mod solve;

pub(crate) use monotone::check_monotone;
pub use repair::Repair;

use crate::boundary::Boundary;
use crate::cell::{Cell, Real};
use crate::error::CoreError;
use crate::execution::Execution;
use crate::grid::Scratch;
use crate::index::CellIndex;
use crate::output::Output;
use crate::rule::{LocalRule, MaxPlusRule};
use crate::run::Stepper;
use crate::schedule::Lattice;
use keys::fill_open;
use monotone::{cost_range, has_zero_cost};
use ndarray::{Array, ArrayView, Dimension};
use queue::{Entry, TRACK};
use repair::set_bit;
use std::collections::BinaryHeap;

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
/// let a = CloningTemplate::from_fn(Moore(1).offsets(2)?, |o| -((o[0] * o[0] + o[1] * o[1]) as f64).sqrt());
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
    pub fn set_cell(&mut self, index: impl CellIndex, value: T) -> Result<(), CoreError> {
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
    /// let a = CloningTemplate::from_fn(Moore(1).offsets(2)?, |o| if o == [0, 0] { 0.0 } else { -1.0 });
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
    pub fn fixed_point_at(&mut self, cells: &[D::Pattern]) -> Result<Vec<T>, CoreError>
    where
        D::Pattern: CellIndex,
    {
        self.on_flat(cells, |this, flat| {
            if this.solved {
                flat.iter().map(|&q| this.lat.state[q]).collect()
            } else {
                this.query(flat)
            }
        })
    }

    /// Sets the gain u of the cell at `index` (`(i, j)` on a 2-D lattice), for the next
    /// [`Ordered::repair`] (or step).
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the index (or [`CoreError::DimensionMismatch`] for
    /// an `IxDyn` index of another length), or [`CoreError::NotMonotone`] for a gain other
    /// than 0 or 1 (or −1 with the abs output).
    pub fn set_gain(&mut self, index: impl CellIndex, u: T) -> Result<(), CoreError> {
        let cell = self.flat(index)?;
        let abs = self.lat.rule.output() == Output::Abs;
        if !(u == T::zero() || u == T::one() || (abs && u == -T::one())) {
            return Err(CoreError::NotMonotone {
                what: "gain u (must be 0 or 1, or -1 with the abs output)",
                value: u.to_f64(),
            });
        }
        if self.gain_at(cell) != u {
            self.note(cell);
            self.lat.rule.gain_mut()[cell] = u;
            self.refresh_open(cell);
        }
        Ok(())
    }

    /// Sets the floor v of the cell at `index`; −∞ means no floor.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the index (or [`CoreError::DimensionMismatch`] for
    /// an `IxDyn` index of another length), or [`CoreError::NonFiniteValue`] for NaN or +∞.
    pub fn set_floor(&mut self, index: impl CellIndex, v: T) -> Result<(), CoreError> {
        let cell = self.flat(index)?;
        if !crate::rule::is_floor(v) {
            return Err(CoreError::NonFiniteValue {
                what: "floor v",
                cell: crate::grid::unravel(cell, &self.lat.halo.geom.shape),
                value: v.to_f64(),
            });
        }
        if self.floor_at(cell) != v {
            self.note(cell);
            self.lat.rule.floor_mut()[cell] = v;
            self.note_source(cell);
        }
        Ok(())
    }

    /// Holds the cell at `index` at `value`, or releases it with `None`.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the index (or [`CoreError::DimensionMismatch`] for
    /// an `IxDyn` index of another length), or [`CoreError::NonFiniteValue`] for a non-finite
    /// value.
    pub fn set_held(&mut self, index: impl CellIndex, value: Option<T>) -> Result<(), CoreError> {
        let cell = self.flat(index)?;
        if let Some(v) = value.filter(|v| !Cell::is_finite(*v)) {
            return Err(CoreError::NonFiniteValue {
                what: "held value",
                cell: crate::grid::unravel(cell, &self.lat.halo.geom.shape),
                value: v.to_f64(),
            });
        }
        let held = self.held_at(cell);
        if held == value.is_some() && value.is_none_or(|v| v == self.lat.state[cell]) {
            return Ok(());
        }
        self.note(cell);
        self.lat.rule.fixed_mut()[cell] = value.is_some();
        self.note_source(cell);
        self.refresh_open(cell);
        if let Some(v) = value {
            self.fresh_halo();
            self.lat.state[cell] = v;
            let src = self.lat.rule.source(v);
            self.lat.halo.set(cell, src, &mut self.scratch);
        }
        Ok(())
    }

    /// Repairs as [`Ordered::repair`] does from scratch, but only until every cell of
    /// `settle` (indices as `(i, j)` on a 2-D lattice) and every cell whose final value (|x|
    /// under [`Output::Abs`]) is at least `level` hold their final values. Every other cell
    /// holds a lower bound (0 where the propagation did not reach), below `level`: a cell that
    /// holds at least `level` holds its final value. `level` = +∞ settles `settle` alone;
    /// −∞ solves every cell.
    ///
    /// This is the exact schedule with a stopping rule, as a shortest-path search stops at its
    /// goals: when the sources move every tick (a leader's slots, a moving goal), the cells a
    /// reader needs are near them, or are where the field is high, and the rest of the
    /// lattice is never visited. Consecutive bounded repairs reset only the cells the
    /// previous one wrote.
    ///
    /// # Complexity
    /// O(N / 64) for the bookkeeping the first time (and a scan of the floors and held cells
    /// for the sources, which are then kept as a list that the cell editors update), then
    /// the cells whose value is at least `level` or the smallest final value in `settle`,
    /// whichever is lower, and the cells the previous bounded repair wrote.
    ///
    /// # Errors
    /// [`CoreError::InvalidTolerance`] for a NaN `level`, or [`CoreError::OutOfBounds`] naming
    /// the first index outside the lattice (or [`CoreError::DimensionMismatch`] for an
    /// `IxDyn` index of another length); nothing is solved then.
    ///
    /// ```
    /// use cnn_core::{Boundary, CloningTemplate, Execution, MaxPlusRule, Moore, Ordered};
    /// use ndarray::Array2;
    /// let a = CloningTemplate::from_fn(Moore(1).offsets(2)?, |o| if o == [0, 0] { 0.0 } else { -1.0 });
    /// let mut held = Array2::from_elem((50, 50), false);
    /// held[(0, 0)] = true;
    /// let rule = MaxPlusRule::new(&a, ndarray::Ix2(50, 50))?.with_fixed(held.view())?;
    /// let mut x0 = Array2::zeros((50, 50));
    /// x0[(0, 0)] = 100.0;
    /// let mut field = Ordered::new(rule, x0, Boundary::Fixed(0.0), Execution::Serial)?;
    /// field.repair_until(&[], 96.0)?;
    /// // Within Chebyshev distance 4 of the held cell: final; beyond it, never visited.
    /// assert_eq!(field.state()[(4, 1)], 96.0);
    /// assert_eq!(field.state()[(40, 40)], 0.0);
    /// // The cell (10, 3) settled too: Chebyshev distance 10.
    /// field.repair_until(&[(10, 3)], f64::INFINITY)?;
    /// assert_eq!(field.state()[(10, 3)], 90.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn repair_until(&mut self, settle: &[D::Pattern], level: T) -> Result<Repair, CoreError>
    where
        D::Pattern: CellIndex,
    {
        if level.is_nan() {
            return Err(CoreError::InvalidTolerance {
                what: "level",
                value: level.to_f64(),
                rule: "a number or an infinity, not NaN",
            });
        }
        self.on_flat(settle, |this, cells| this.repair_until_flat(cells, level))
    }

    /// Whether the state is the least fixed point of the inputs as they were at the last
    /// repair (edits since then are pending).
    pub fn is_repaired(&self) -> bool {
        self.repair.least
    }

    /// What the rule gives the cell at `index` if it were open, gain 1:
    /// `max(v, max_kl (w_kl + f(x_kl)))` over the current state, centre tap included; a held
    /// cell keeps its value (`f(x)`, as its neighbours read it). For a robot's cell under
    /// the paper's eq. 10 this is its value whether the robot is a −1 or an obstacle 0, and G on
    /// a goal held at G (eq. 6).
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the index when it is outside the lattice
    /// ([`CoreError::DimensionMismatch`] for an `IxDyn` index of another length).
    pub fn open_value(&mut self, index: impl CellIndex) -> Result<T, CoreError> {
        let cell = self.flat(index)?;
        let current = self.lat.state[cell];
        self.fresh_halo();
        Ok(self.lat.rule.open_value(current, &self.lat.window(cell)))
    }

    /// Brings the state to the least fixed point of the current inputs: the state that
    /// [`Ordered::reset`] to the basal state (held cells at their values, 0 elsewhere)
    /// followed by a step would reach, bit for bit.
    ///
    /// The first repair solves from scratch. Later ones recompute only what the edits since
    /// the previous repair reach (see the module notes): under the paper's eq. 10, a robot that
    /// moves (its gain −1 moving to another cell) costs a few cells, a new obstacle costs
    /// the cells whose best path it cut.
    ///
    /// # Complexity
    /// From scratch as a step. Otherwise O(E + (R + A) log R), E edits, R cells whose support
    /// was removed, A cells expanded by the propagation.
    pub fn repair(&mut self) -> Repair {
        let edited = self.repair.edits.len();
        let min_cost = self.costs().0;
        let exact = min_cost > 0.0
            && !has_zero_cost(&self.lat.rule)
            && self.repair.scale * f64::EPSILON * 8.0 < min_cost;
        if !self.repair.least || !exact {
            return self.repair_from_scratch(edited);
        }
        if edited == 0 {
            return Repair::default();
        }
        self.fresh_halo();
        let abs = self.lat.rule.output() == Output::Abs;
        let edits = std::mem::take(&mut self.repair.edits);
        self.classify(&edits, abs);
        let Some(reset) = self.mark() else {
            // The change reaches too much of the lattice: a solve from scratch is cheaper.
            for q in self.repair.touched.drain(..) {
                set_bit(&mut self.repair.marked, q as usize, false);
            }
            self.repair.edits = edits;
            return self.repair_from_scratch(edited);
        };
        self.seed();
        let top = self
            .seeds
            .iter()
            .map(|&c| self.lat.state[c as usize])
            .fold(T::neg_infinity(), |m, v| if v > m { v } else { m });
        let before = self.repair.touched.len();
        if !self.seeds.is_empty() {
            self.repair.scale = self.repair.scale.max(top.to_f64().abs());
            self.run_queue::<{ TRACK }>(top, T::infinity());
        }
        let expanded = self.repair.touched.len() - before;
        self.finish(&edits, abs);
        self.repair.edits = edits;
        self.repair.edits.clear();
        self.solved = true;
        Repair {
            from_scratch: false,
            edited,
            reset,
            expanded,
        }
    }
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
