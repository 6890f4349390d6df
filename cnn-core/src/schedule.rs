//! Schedules: in which order, and which, cells are recomputed in a discrete step.

use crate::boundary::Boundary;
use crate::cell::Cell;
use crate::error::CoreError;
use crate::execution::{Execution, for_each_row, max_residual};
use crate::grid::{Geometry, Halo, Scratch};
use crate::index::CellIndex;
use crate::rule::LocalRule;
use crate::run::Stepper;
use crate::window::{RowWindow, Window};
use ndarray::{Array, ArrayView, ArrayViewD, Axis, Dimension, IntoDimension, ShapeBuilder};
#[cfg(feature = "rayon")]
use rayon::prelude::*;

/// A lattice's state, the halo of its sources, and the halo offsets of the rule's taps.
type Start<T> = (Vec<T>, Halo<T>, Vec<isize>);

/// Checks a rule against a lattice and builds the halo holding `source(initial)`.
fn start<T: Cell, D: Dimension, R: LocalRule<T>>(
    rule: &R,
    initial: &Array<T, D>,
    boundary: Boundary<T>,
    exec: Execution,
) -> Result<Start<T>, CoreError> {
    let shape = initial.shape().to_vec();
    let offsets = rule.neighbourhood();
    if offsets.ndim() != shape.len() {
        return Err(CoreError::DimensionMismatch {
            what: "rule neighbourhood",
            expected: shape.len(),
            found: offsets.ndim(),
        });
    }
    rule.check_shape(&shape)?;
    crate::grid::cell_count(&shape)?;
    check_states(rule, initial.view())?;
    let state = crate::rule::per_cell("initial state", &shape, initial.view())?;
    let mut halo = Halo::new(&shape, &offsets.radius(), boundary, state[0])?;
    let taps = offsets.iter().map(|o| halo.geom.tap_offset(o)).collect();
    halo.fill_from(
        &state,
        #[inline(always)]
        |x, out| rule.source_row(x, out),
        exec,
    );
    Ok((state, halo, taps))
}

/// Every cell of `cells` is a state of `rule` ([`LocalRule::check_state`]).
pub(crate) fn check_states<T: Cell, D: Dimension, R: LocalRule<T>>(
    rule: &R,
    cells: ArrayView<'_, T, D>,
) -> Result<(), CoreError> {
    for (index, &c) in cells.indexed_iter() {
        rule.check_state(c)
            .map_err(|states| CoreError::InvalidState {
                cell: index.into_dimension().slice().to_vec(),
                value: c.to_f64(),
                rule: states,
            })?;
    }
    Ok(())
}

/// The check of every `set_cell` once the index is known to be inside the lattice: the value
/// is finite.
pub(crate) fn check_cell<T: Cell>(
    cell: usize,
    value: T,
    geom: &Geometry,
    rule: &impl LocalRule<T>,
) -> Result<(), CoreError> {
    if !value.is_finite() {
        return Err(CoreError::NonFiniteValue {
            what: "the new cell value",
            cell: crate::grid::unravel(cell, &geom.shape),
            value: value.to_f64(),
        });
    }
    rule.check_state(value)
        .map_err(|states| CoreError::InvalidState {
            cell: crate::grid::unravel(cell, &geom.shape),
            value: value.to_f64(),
            rule: states,
        })
}

/// A view of `data` as a lattice of shape `dim` laid out with `strides`, from `offset`.
fn strided<'a, T, D: Dimension>(
    dim: &D,
    strides: &[usize],
    data: &'a [T],
    offset: usize,
) -> ArrayView<'a, T, D> {
    let mut s = D::zeros(dim.ndim());
    for (a, &st) in s.slice_mut().iter_mut().zip(strides) {
        *a = st;
    }
    crate::grid::view_of(dim.clone().strides(s), &data[offset..])
}

fn layered<'a, T, D: Dimension>(view: ArrayView<'a, T, D>) -> ArrayViewD<'a, T> {
    view.into_dyn().insert_axis(Axis(0))
}

/// The state and halo of a lattice stepped one cell at a time (active set, ordered).
#[derive(Debug, Clone)]
pub(crate) struct Lattice<T, D, R> {
    pub rule: R,
    pub dim: D,
    pub state: Vec<T>,
    pub halo: Halo<T>,
    pub taps: Vec<isize>,
    pub exec: Execution,
    pub steps: usize,
}

impl<T: Cell, D: Dimension, R: LocalRule<T>> Lattice<T, D, R> {
    pub(crate) fn new(
        rule: R,
        initial: Array<T, D>,
        boundary: Boundary<T>,
        exec: Execution,
    ) -> Result<Self, CoreError> {
        let (state, halo, taps) = start(&rule, &initial, boundary, exec)?;
        Ok(Lattice {
            rule,
            dim: initial.raw_dim(),
            state,
            halo,
            taps,
            exec,
            steps: 0,
        })
    }

    pub(crate) fn view(&self) -> ArrayView<'_, T, D> {
        crate::grid::view_of(self.dim.clone(), &self.state)
    }

    /// Refills the halo from the state.
    pub(crate) fn refill(&mut self) {
        let Lattice {
            rule,
            state,
            halo,
            exec,
            ..
        } = self;
        halo.fill_from(
            state,
            #[inline(always)]
            |x, out| rule.source_row(x, out),
            *exec,
        );
    }

    pub(crate) fn window(&self, cell: usize) -> Window<'_, T> {
        Window {
            halo: &self.halo.data,
            taps: &self.taps,
            centre: self.halo.geom.padded_index(cell),
            cell,
            shape: &self.halo.geom.shape,
        }
    }

    fn set_cell(&mut self, cell: usize, value: T, scratch: &mut Scratch) -> Result<(), CoreError> {
        check_cell(cell, value, &self.halo.geom, &self.rule)?;
        self.state[cell] = value;
        let src = self.rule.source(value);
        self.halo.set(cell, src, scratch);
        Ok(())
    }
}

/// Where a dense schedule keeps its state.
#[derive(Debug, Clone)]
enum Storage<T> {
    /// The rule reads the state itself: the state lives in the interior of two halo buffers,
    /// and a step writes straight into the other one.
    Resident { cur: Halo<T>, next: Halo<T> },
    /// The rule reads `source(x)`: the state, the next state, and a halo of sources.
    Separate {
        state: Vec<T>,
        next: Vec<T>,
        halo: Halo<T>,
    },
}

/// The dense synchronous schedule: every cell, every step, as CNN hardware does.
///
/// Cost per step: one pass over the lattice per tap, split over bands of rows with rayon when
/// the execution is [`Execution::Parallel`]; the serial twin computes the same bits. When the
/// rule reads the state itself ([`LocalRule::source_is_identity`]), the state lives in two halo
/// buffers and a step streams from one into the other.
#[derive(Debug, Clone)]
pub struct Synchronous<T, D, R> {
    rule: R,
    dim: D,
    storage: Storage<T>,
    taps: Vec<isize>,
    exec: Execution,
    steps: usize,
}

impl<T: Cell, D: Dimension, R: LocalRule<T>> Synchronous<T, D, R> {
    /// A simulator of `rule` from the state `initial`, with `boundary` around the lattice.
    ///
    /// # Errors
    /// [`CoreError`] when the lattice is empty, the rule's shape or dimension differs, a
    /// periodic axis is narrower than the neighbourhood, the boundary value is NaN or +∞, or
    /// the initial state holds a NaN or infinite value.
    pub fn new(
        rule: R,
        initial: Array<T, D>,
        boundary: Boundary<T>,
        exec: Execution,
    ) -> Result<Self, CoreError> {
        let Lattice {
            rule,
            dim,
            state,
            halo,
            taps,
            exec,
            steps,
        } = Lattice::new(rule, initial, boundary, exec)?;
        let storage = if rule.source_is_identity() {
            let next = halo.clone();
            Storage::Resident { cur: halo, next }
        } else {
            let next = state.clone();
            Storage::Separate { state, next, halo }
        };
        Ok(Synchronous {
            rule,
            dim,
            storage,
            taps,
            exec,
            steps,
        })
    }

    /// The current state.
    pub fn state(&self) -> ArrayView<'_, T, D> {
        match &self.storage {
            Storage::Resident { cur, .. } => strided(
                &self.dim,
                &cur.geom.pstride,
                &cur.data,
                cur.geom.row_base(0),
            ),
            Storage::Separate { state, .. } => crate::grid::view_of(self.dim.clone(), state),
        }
    }

    /// The rule.
    pub fn rule(&self) -> &R {
        &self.rule
    }

    /// The rule, for editing its inputs between steps (a dynamic world).
    pub fn rule_mut(&mut self) -> &mut R {
        &mut self.rule
    }

    /// Overwrites the state of the cell at `index` (`(i, j)` on a 2-D lattice).
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the index when it is outside the lattice
    /// ([`CoreError::DimensionMismatch`] for an `IxDyn` index of another length), or
    /// [`CoreError::NonFiniteValue`] for a NaN or infinite value.
    pub fn set_cell(&mut self, index: impl CellIndex, value: T) -> Result<(), CoreError> {
        let cell = index.flat(self.dim.slice())?;
        let mut scratch = Scratch::default();
        match &mut self.storage {
            Storage::Resident { cur, .. } => {
                check_cell(cell, value, &cur.geom, &self.rule)?;
                cur.set(cell, value, &mut scratch);
            }
            Storage::Separate { state, halo, .. } => {
                check_cell(cell, value, &halo.geom, &self.rule)?;
                state[cell] = value;
                halo.set(cell, self.rule.source(value), &mut scratch);
            }
        }
        Ok(())
    }

    /// The execution mode.
    pub fn execution(&self) -> Execution {
        self.exec
    }
}

/// One resident step: every lattice row of `cur` into the same row of `next`.
fn resident_step<T: Cell, R: LocalRule<T>>(
    rule: &R,
    taps: &[isize],
    cur: &Halo<T>,
    next: &mut Halo<T>,
    exec: Execution,
) -> f64 {
    let g: &Geometry = &cur.geom;
    let slabs = g.len / g.lslab;
    let region = &mut next.data[g.pstart..g.pstart + g.pslab * slabs];
    let work = |(s, slab): (usize, &mut [T])| -> f64 {
        crate::execution::vectorised(
            #[inline(always)]
            || slab_step(rule, taps, cur, s, slab),
        )
    };
    match exec {
        #[cfg(feature = "rayon")]
        Execution::Parallel => region
            .par_chunks_mut(g.pslab)
            .enumerate()
            .with_min_len(crate::execution::min_items(g.lslab, 1))
            .map(work)
            .reduce(|| 0.0, max_residual),
        _ => region
            .chunks_mut(g.pslab)
            .enumerate()
            .map(work)
            .fold(0.0, max_residual),
    }
}

/// The rows of slab `s` of `cur` into `slab`, the same slab of the next halo; returns the
/// largest change.
#[inline(always)]
fn slab_step<T: Cell, R: LocalRule<T>>(
    rule: &R,
    taps: &[isize],
    cur: &Halo<T>,
    s: usize,
    slab: &mut [T],
) -> f64 {
    let g: &Geometry = &cur.geom;
    let (cols, per_slab) = (g.cols, g.inner.len());
    let mut residual = 0.0;
    for (k, &(_, po)) in g.inner.iter().enumerate() {
        let row = s * per_slab + k;
        let base = g.row_base(row);
        let window = RowWindow {
            halo: &cur.data,
            taps,
            base,
            first_cell: row * cols,
            len: cols,
            shape: &g.shape,
        };
        let current = &cur.data[base..base + cols];
        let out = &mut slab[po..po + cols];
        rule.next_row(current, &window, out);
        residual = max_residual(residual, T::max_distance(current, out));
    }
    residual
}

impl<T: Cell, D: Dimension, R: LocalRule<T>> Stepper for Synchronous<T, D, R> {
    type Cell = T;

    fn step(&mut self) -> f64 {
        let (rule, taps, exec) = (&self.rule, &self.taps, self.exec);
        let residual = match &mut self.storage {
            Storage::Resident { cur, next } => {
                let r = resident_step(rule, taps, cur, next, exec);
                next.fill_ghosts();
                std::mem::swap(cur, next);
                r
            }
            Storage::Separate { state, next, halo } => {
                let geom = &halo.geom;
                let cols = geom.cols;
                let (halo_ref, state_ref) = (&*halo, &*state);
                let r = for_each_row(
                    exec,
                    next,
                    cols,
                    #[inline(always)]
                    |row, out| {
                        let first = row * cols;
                        let window = RowWindow {
                            halo: &halo_ref.data,
                            taps,
                            base: geom.row_base(row),
                            first_cell: first,
                            len: cols,
                            shape: &geom.shape,
                        };
                        let current = &state_ref[first..first + cols];
                        rule.next_row(current, &window, out);
                        T::max_distance(current, out)
                    },
                );
                std::mem::swap(state, next);
                halo.fill_from(
                    state,
                    #[inline(always)]
                    |x, out| rule.source_row(x, out),
                    exec,
                );
                r
            }
        };
        self.steps += 1;
        residual
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn view(&self) -> ArrayViewD<'_, T> {
        layered(self.state())
    }
}

/// The active-set synchronous schedule: a step recomputes only the cells that have a neighbour
/// (or themselves) changed by the previous step.
///
/// Every other cell would compute the same value as before, so the state is bit-identical to
/// [`Synchronous`] at every step, while the work per step is proportional to the number of
/// changed cells times the neighbourhood size. The first step recomputes every cell.
///
/// When a rule's inputs change (a robot moves), call [`ActiveSet::touch`] on the cells whose
/// inputs changed.
#[derive(Debug, Clone)]
pub struct ActiveSet<T, D, R> {
    lat: Lattice<T, D, R>,
    /// Lattice offsets of the taps, used to find readers of a changed cell away from the border.
    loffsets: Vec<isize>,
    /// Cells to recompute in the next step.
    frontier: Vec<usize>,
    /// Bit `c` is set when `c` is in the frontier: a bitset small enough to stay in cache.
    queued: Vec<u64>,
    changes: Vec<(usize, T)>,
    scratch: Scratch,
    /// Cells whose readers and mirrors need no coordinates: one bit per cell.
    deep: Vec<u64>,
}

impl<T: Cell, D: Dimension, R: LocalRule<T>> ActiveSet<T, D, R> {
    /// A simulator of `rule` from `initial`, with `boundary` around the lattice. It takes no
    /// [`Execution`], unlike [`Synchronous::new`]: it steps its frontier serially, one cell
    /// after another (after the first step a frontier is the few cells that can still
    /// change).
    ///
    /// # Errors
    /// As for [`Synchronous::new`].
    pub fn new(rule: R, initial: Array<T, D>, boundary: Boundary<T>) -> Result<Self, CoreError> {
        let lat = Lattice::new(rule, initial, boundary, Execution::Serial)?;
        let n = lat.halo.geom.len;
        let offsets = lat.rule.neighbourhood();
        let loffsets = offsets
            .iter()
            .map(|o| lat.halo.geom.lattice_offset(o))
            .collect();
        let deep = lat.halo.geom.deep_cells().0;
        Ok(ActiveSet {
            deep,
            lat,
            loffsets,
            frontier: (0..n).collect(),
            queued: {
                let mut q = vec![u64::MAX; n.div_ceil(64)];
                if n % 64 != 0
                    && let Some(last) = q.last_mut()
                {
                    *last = (1u64 << (n % 64)) - 1;
                }
                q
            },
            changes: Vec::new(),
            scratch: Scratch::default(),
        })
    }

    /// The current state.
    pub fn state(&self) -> ArrayView<'_, T, D> {
        self.lat.view()
    }

    /// The rule.
    pub fn rule(&self) -> &R {
        &self.lat.rule
    }

    /// The rule, for editing its inputs. Call [`ActiveSet::touch`] on every cell whose inputs
    /// you changed, or the schedule will not look at it again.
    pub fn rule_mut(&mut self) -> &mut R {
        &mut self.lat.rule
    }

    /// Schedules the cell at `index` (`(i, j)` on a 2-D lattice) to be recomputed in the
    /// next step.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the index when it is outside the lattice
    /// ([`CoreError::DimensionMismatch`] for an `IxDyn` index of another length).
    pub fn touch(&mut self, index: impl CellIndex) -> Result<(), CoreError> {
        let cell = index.flat(self.lat.dim.slice())?;
        self.queue(cell);
        Ok(())
    }

    fn queue(&mut self, cell: usize) {
        if !crate::kernel::bit(&self.queued, cell) {
            self.queued[cell / 64] |= 1 << (cell % 64);
            self.frontier.push(cell);
        }
    }

    /// Schedules every cell to be recomputed in the next step.
    pub fn touch_all(&mut self) {
        for c in 0..self.lat.state.len() {
            self.queue(c);
        }
    }

    /// Overwrites the state of the cell at `index` and schedules the cells that read it.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the index when it is outside the lattice
    /// ([`CoreError::DimensionMismatch`] for an `IxDyn` index of another length), or
    /// [`CoreError::NonFiniteValue`] for a NaN or infinite value.
    pub fn set_cell(&mut self, index: impl CellIndex, value: T) -> Result<(), CoreError> {
        let cell = index.flat(self.lat.dim.slice())?;
        self.lat.set_cell(cell, value, &mut self.scratch)?;
        self.schedule_readers(cell);
        Ok(())
    }

    /// The number of cells the next step will recompute.
    pub fn active(&self) -> usize {
        self.frontier.len()
    }

    fn schedule_readers(&mut self, cell: usize) {
        let (queued, frontier) = (&mut self.queued, &mut self.frontier);
        let mut queue = |q: usize| {
            let (word, bit) = (q / 64, 1u64 << (q % 64));
            if queued[word] & bit == 0 {
                queued[word] |= bit;
                frontier.push(q);
            }
        };
        if crate::kernel::bit(&self.deep, cell) {
            for &lo in &self.loffsets {
                queue((cell as isize - lo) as usize);
            }
            return;
        }
        let offsets = self.lat.rule.neighbourhood();
        self.lat.halo.for_each_reader(
            cell,
            offsets,
            &self.loffsets,
            &mut self.scratch,
            &mut |q, _| queue(q),
        );
    }
}

impl<T: crate::Real, D: Dimension> ActiveSet<T, D, crate::MaxPlusRule<T>> {
    /// What the rule gives the cell at `index` if it were open, gain 1:
    /// `max(v, max_kl (w_kl + f(x_kl)))` over the current state; a fixed cell keeps its value
    /// (`f(x)`).
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] naming the index when it is outside the lattice
    /// ([`CoreError::DimensionMismatch`] for an `IxDyn` index of another length).
    pub fn open_value(&self, index: impl CellIndex) -> Result<T, CoreError> {
        let cell = index.flat(self.lat.dim.slice())?;
        let current = self.lat.state[cell];
        Ok(self.lat.rule.open_value(current, &self.lat.window(cell)))
    }
}

impl<T: Cell, D: Dimension, R: LocalRule<T>> Stepper for ActiveSet<T, D, R> {
    type Cell = T;

    fn step(&mut self) -> f64 {
        let mut residual = 0.0;
        self.changes.clear();
        for &cell in &self.frontier {
            let current = self.lat.state[cell];
            let new = self.lat.rule.next(current, &self.lat.window(cell));
            if new != current || !new.is_finite() {
                residual = max_residual(residual, current.distance(new));
                self.changes.push((cell, new));
            }
        }
        for &c in &self.frontier {
            self.queued[c / 64] &= !(1u64 << (c % 64));
        }
        self.frontier.clear();
        let changes = std::mem::take(&mut self.changes);
        for &(cell, new) in &changes {
            self.lat.state[cell] = new;
            let src = self.lat.rule.source(new);
            if crate::kernel::bit(&self.deep, cell) {
                let p = self.lat.halo.geom.padded_index(cell);
                self.lat.halo.data[p] = src;
            } else {
                self.lat.halo.set(cell, src, &mut self.scratch);
            }
        }
        for &(cell, _) in &changes {
            self.schedule_readers(cell);
        }
        self.changes = changes;
        self.lat.steps += 1;
        residual
    }

    fn steps(&self) -> usize {
        self.lat.steps
    }

    fn view(&self) -> ArrayViewD<'_, T> {
        layered(self.lat.view())
    }
}
