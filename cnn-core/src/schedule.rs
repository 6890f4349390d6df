//! Schedules: in which order, and which, cells are recomputed in a discrete step.

use crate::boundary::Boundary;
use crate::cell::Cell;
use crate::error::CoreError;
use crate::execution::{Execution, for_each_row, max_residual};
use crate::grid::{Halo, Scratch};
use crate::rule::LocalRule;
use crate::run::Stepper;
use crate::window::{RowWindow, Window};
use ndarray::{Array, ArrayView, Dimension};

/// Everything both discrete schedules share: the state, its halo and the compiled taps.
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
        let dim = initial.raw_dim();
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
        let state: Vec<T> = initial.iter().copied().collect();
        let fill = state[0];
        let mut halo = Halo::new(&shape, &offsets.radius(), boundary.map(|v| v), fill)?;
        let taps = offsets.iter().map(|o| halo.geom.tap_offset(o)).collect();
        halo.fill_from(&state, |x| rule.source(x), exec);
        Ok(Lattice {
            rule,
            dim,
            state,
            halo,
            taps,
            exec,
            steps: 0,
        })
    }

    pub(crate) fn view(&self) -> ArrayView<'_, T, D> {
        ArrayView::from_shape(self.dim.clone(), &self.state)
            .unwrap_or_else(|_| unreachable!("shape fixed at construction"))
    }

    /// One dense synchronous step, using `next` as the buffer for the new state.
    pub(crate) fn dense_step(&mut self, next: &mut Vec<T>) -> f64 {
        let residual = self.dense_rows(next);
        std::mem::swap(&mut self.state, next);
        self.refill();
        self.steps += 1;
        residual
    }

    /// Computes the next state of every cell into `next`, without touching the state.
    pub(crate) fn dense_rows(&self, next: &mut [T]) -> f64 {
        let Lattice {
            rule,
            state,
            halo,
            taps,
            exec,
            ..
        } = self;
        let geom = &halo.geom;
        let cols = geom.cols;
        for_each_row(*exec, next, cols, |row, out| {
            let first = row * cols;
            let window = RowWindow {
                halo: &halo.data,
                taps,
                base: geom.row_base(row),
                first_cell: first,
                len: cols,
            };
            let current = &state[first..first + cols];
            rule.next_row(current, &window, out);
            current
                .iter()
                .zip(out.iter())
                .fold(0.0, |m, (&a, &b)| max_residual(m, a.distance(b)))
        })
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
        halo.fill_from(state, |x| rule.source(x), *exec);
    }

    fn window(&self, cell: usize) -> Window<'_, T> {
        Window {
            halo: &self.halo.data,
            taps: &self.taps,
            centre: self.halo.geom.padded_index(cell),
            cell,
        }
    }
}

/// The dense synchronous schedule: every cell, every step, as CNN hardware does.
///
/// Cost per step: one pass over the lattice per tap, split over row bands with rayon when the
/// execution is [`Execution::Parallel`]. The serial twin computes the same bits.
#[derive(Debug, Clone)]
pub struct Synchronous<T, D, R> {
    lat: Lattice<T, D, R>,
    next: Vec<T>,
}

impl<T: Cell, D: Dimension, R: LocalRule<T>> Synchronous<T, D, R> {
    /// A simulator of `rule` from the state `initial`, with `boundary` around the lattice.
    ///
    /// # Errors
    /// [`CoreError`] when the lattice is empty, the rule's shape or dimension differs, or a
    /// periodic axis is narrower than the neighbourhood.
    pub fn new(
        rule: R,
        initial: Array<T, D>,
        boundary: Boundary<T>,
        exec: Execution,
    ) -> Result<Self, CoreError> {
        let lat = Lattice::new(rule, initial, boundary, exec)?;
        let next = lat.state.clone();
        Ok(Synchronous { lat, next })
    }

    /// The current state.
    pub fn state(&self) -> ArrayView<'_, T, D> {
        self.lat.view()
    }

    /// The rule.
    pub fn rule(&self) -> &R {
        &self.lat.rule
    }

    /// The rule, for editing its inputs between steps (a dynamic world).
    pub fn rule_mut(&mut self) -> &mut R {
        &mut self.lat.rule
    }

    /// Overwrites the state of one cell (flat C-order index).
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] when the index is outside the lattice.
    pub fn set_cell(&mut self, cell: usize, value: T) -> Result<(), CoreError> {
        let geom = &self.lat.halo.geom;
        if cell >= geom.len {
            return Err(CoreError::OutOfBounds {
                cell: vec![cell],
                shape: geom.shape.clone(),
            });
        }
        self.lat.state[cell] = value;
        let src = self.lat.rule.source(value);
        self.lat.halo.set(cell, src, &mut Scratch::default());
        Ok(())
    }

    /// The execution mode.
    pub fn execution(&self) -> Execution {
        self.lat.exec
    }
}

impl<T: Cell, D: Dimension, R: LocalRule<T>> Stepper for Synchronous<T, D, R> {
    type Cell = T;

    fn step(&mut self) -> f64 {
        self.lat.dense_step(&mut self.next)
    }

    fn steps(&self) -> usize {
        self.lat.steps
    }

    fn cells(&self) -> &[T] {
        &self.lat.state
    }

    fn shape(&self) -> &[usize] {
        &self.lat.halo.geom.shape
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
    /// `stamp[c] == epoch` when `c` is already in the frontier.
    stamp: Vec<u32>,
    epoch: u32,
    changes: Vec<(usize, T)>,
    scratch: Scratch,
}

impl<T: Cell, D: Dimension, R: LocalRule<T>> ActiveSet<T, D, R> {
    /// A simulator of `rule` from `initial`, with `boundary` around the lattice.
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
        Ok(ActiveSet {
            lat,
            loffsets,
            frontier: (0..n).collect(),
            stamp: vec![1; n],
            epoch: 1,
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

    /// Schedules `cell` (flat C-order index) to be recomputed in the next step. Out-of-range
    /// indices are ignored.
    pub fn touch(&mut self, cell: usize) {
        if cell < self.stamp.len() && self.stamp[cell] != self.epoch {
            self.stamp[cell] = self.epoch;
            self.frontier.push(cell);
        }
    }

    /// Schedules every cell to be recomputed in the next step.
    pub fn touch_all(&mut self) {
        for c in 0..self.stamp.len() {
            self.touch(c);
        }
    }

    /// Overwrites the state of one cell and schedules the cells that read it.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] when the index is outside the lattice.
    pub fn set_cell(&mut self, cell: usize, value: T) -> Result<(), CoreError> {
        let geom = &self.lat.halo.geom;
        if cell >= geom.len {
            return Err(CoreError::OutOfBounds {
                cell: vec![cell],
                shape: geom.shape.clone(),
            });
        }
        self.lat.state[cell] = value;
        let src = self.lat.rule.source(value);
        self.lat.halo.set(cell, src, &mut self.scratch);
        self.schedule_readers(cell);
        Ok(())
    }

    /// The number of cells the next step will recompute.
    pub fn active(&self) -> usize {
        self.frontier.len()
    }

    fn schedule_readers(&mut self, cell: usize) {
        let (stamp, frontier, epoch) = (&mut self.stamp, &mut self.frontier, self.epoch);
        let offsets = self.lat.rule.neighbourhood();
        self.lat.halo.for_each_reader(
            cell,
            offsets,
            &self.loffsets,
            &mut self.scratch,
            &mut |q, _| {
                if stamp[q] != epoch {
                    stamp[q] = epoch;
                    frontier.push(q);
                }
            },
        );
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
        self.frontier.clear();
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.stamp.fill(0);
            self.epoch = 1;
        }
        let changes = std::mem::take(&mut self.changes);
        for &(cell, new) in &changes {
            self.lat.state[cell] = new;
            let src = self.lat.rule.source(new);
            self.lat.halo.set(cell, src, &mut self.scratch);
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

    fn cells(&self) -> &[T] {
        &self.lat.state
    }

    fn shape(&self) -> &[usize] {
        &self.lat.halo.geom.shape
    }
}
