//! Run control: stepping until stable, with stop rules, reports and observers.

mod error;
mod report;
mod stop;

pub use error::RunError;
pub use report::Report;
pub use stop::{Ended, Stop};

use crate::cell::Cell;
use ndarray::{ArrayViewD, Dimension};
use std::ops::ControlFlow;

/// Anything that advances a lattice state in steps.
///
/// Required: [`Stepper::step`], [`Stepper::steps`] and [`Stepper::view`]. Run control
/// ([`StepperExt`]) comes for free.
pub trait Stepper {
    /// The cell type of the state.
    type Cell: Cell;

    /// Advances one step and returns its residual: the largest [`Cell::distance`] between a
    /// cell's old and new value (divided by `dt` for continuous time, so that it estimates
    /// `max |dx/dt|`). A NaN or infinite residual means the state diverged.
    fn step(&mut self) -> f64;

    /// How many steps have been taken.
    fn steps(&self) -> usize;

    /// The simulated time: by default the number of steps (discrete time); continuous-time
    /// simulators return `steps · dt` (or the sum of their adaptive steps).
    fn time(&self) -> f64 {
        self.steps() as f64
    }

    /// The whole state, shaped `[layers, lattice shape…]` (one layer for single-layer
    /// simulators). It may be a strided view into the simulator's own buffers.
    fn view(&self) -> ArrayViewD<'_, Self::Cell>;

    /// Why the last step failed, when it returned a non-finite residual for a reason other
    /// than a non-finite state (an adaptive step size that could not meet its tolerance).
    /// Defaults to `None`: the run then reports [`RunError::Diverged`].
    fn failure(&self) -> Option<RunError> {
        None
    }
}

impl<S: Stepper + ?Sized> Stepper for &mut S {
    type Cell = S::Cell;
    fn step(&mut self) -> f64 {
        (**self).step()
    }
    fn steps(&self) -> usize {
        (**self).steps()
    }
    fn time(&self) -> f64 {
        (**self).time()
    }
    fn view(&self) -> ArrayViewD<'_, S::Cell> {
        (**self).view()
    }
    fn failure(&self) -> Option<RunError> {
        (**self).failure()
    }
}

/// The output levels of a lattice as the output-stable rule last recorded them, one `f32`
/// a cell, and how many of them the last step moved by more than the band.
struct Levels {
    recorded: Vec<f32>,
    band: f32,
}

impl Levels {
    fn of<T: Cell>(view: &ArrayViewD<'_, T>, band: f64) -> Self {
        let level = |c: &T| output_level(c.to_f64());
        let recorded = match view.as_slice_memory_order() {
            Some(cells) => cells.iter().map(level).collect(),
            None => view.iter().map(level).collect(),
        };
        Levels {
            recorded,
            band: band as f32,
        }
    }

    /// Records the cells of `view` (laid out as before) whose level moved by more than the
    /// band, and returns how many did.
    fn update<T: Cell>(&mut self, view: &ArrayViewD<'_, T>) -> usize {
        let band = self.band;
        let mut changed = 0;
        let mut record = |recorded: &mut f32, c: &T| {
            let level = output_level(c.to_f64());
            if (level - *recorded).abs() > band {
                *recorded = level;
                changed += 1;
            }
        };
        match view.as_slice_memory_order() {
            Some(cells) => {
                for (recorded, c) in self.recorded.iter_mut().zip(cells) {
                    record(recorded, c);
                }
            }
            None => {
                for (recorded, c) in self.recorded.iter_mut().zip(view.iter()) {
                    record(recorded, c);
                }
            }
        }
        changed
    }
}

/// A cell's output level as the output-stable rule reads it: its state clamped to
/// [−1, 1], the output of the standard saturation.
fn output_level(x: f64) -> f32 {
    x.clamp(-1.0, 1.0) as f32
}

/// Run control for every [`Stepper`].
pub trait StepperExt: Stepper {
    /// Steps until the residual is at most the tolerance.
    ///
    /// # Errors
    /// [`RunError::Diverged`] when the state becomes NaN or infinite, naming the step and the
    /// cell; [`RunError::NotSettled`], carrying the report, when the step limit is reached.
    fn run_until_stable(&mut self, stop: &Stop) -> Result<Report, RunError> {
        self.run_observed(stop, |_, _| ControlFlow::Continue(()))
    }

    /// Like [`StepperExt::run_until_stable`], calling `observer(self, residual)` after every
    /// step. The observer can record frames or report progress, and can end the run early with
    /// `ControlFlow::Break(())`, which returns the report so far (not converged).
    ///
    /// # Errors
    /// As for [`StepperExt::run_until_stable`].
    fn run_observed(
        &mut self,
        stop: &Stop,
        mut observer: impl FnMut(&Self, f64) -> ControlFlow<()>,
    ) -> Result<Report, RunError> {
        let mut residual = f64::INFINITY;
        let mut levels = stop
            .output_window()
            .map(|_| Levels::of(&self.view(), stop.output_band()));
        let mut output_changed = stop.output_window().map(|_| self.time());
        let end = |this: &Self, steps, residual, ended, output_changed| Report {
            steps,
            residual,
            converged: ended == Ended::Tolerance,
            ended,
            time: this.time(),
            output_changed,
        };
        for taken in 1..=stop.max_steps() {
            residual = self.step();
            if !residual.is_finite() {
                return Err(self.divergence());
            }
            let time = self.time();
            if let (Some(levels), Some(changed)) = (&mut levels, &mut output_changed)
                && levels.update(&self.view()) > 0
            {
                *changed = time;
            }
            let flow = observer(self, residual);
            let stable = match (stop.output_window(), output_changed) {
                (Some(window), Some(changed)) => time - changed >= window * (1.0 - 1e-9),
                _ => false,
            };
            if let Some(ended) = stop.ended(residual, stable, time, taken, flow) {
                return Ok(end(self, taken, residual, ended, output_changed));
            }
        }
        Err(RunError::NotSettled {
            report: end(
                self,
                stop.max_steps(),
                residual,
                Ended::StepLimit,
                output_changed,
            ),
            stop: *stop,
        })
    }

    /// Takes exactly `n` steps, calling `observer` after each, and returns the largest residual.
    ///
    /// # Errors
    /// [`RunError::Diverged`] when the state becomes NaN or infinite.
    fn run_for(&mut self, n: usize, mut observer: impl FnMut(&Self, f64)) -> Result<f64, RunError> {
        let mut worst: f64 = 0.0;
        for _ in 0..n {
            let residual = self.step();
            if !residual.is_finite() {
                return Err(self.divergence());
            }
            worst = worst.max(residual);
            observer(self, residual);
        }
        Ok(worst)
    }

    /// The divergence error for the current state: the first non-finite cell. Used after a
    /// step reported a non-finite residual.
    fn divergence(&self) -> RunError {
        match self.failure() {
            Some(failure) => failure,
            None => diverged(self.steps(), self.view()),
        }
    }
}

/// The divergence error at step `step` of a state shaped `[layers, lattice…]`: its first
/// non-finite cell.
pub(crate) fn diverged<T: Cell>(step: usize, view: ArrayViewD<'_, T>) -> RunError {
    let bad = view.indexed_iter().find(|(_, c)| !c.is_finite());
    let (index, value) = match bad {
        Some((index, c)) => (index.slice().to_vec(), c.to_f64()),
        None => (vec![0; view.ndim()], f64::NAN),
    };
    RunError::Diverged {
        step,
        layer: index.first().copied().unwrap_or(0),
        cell: index.get(1..).map(<[usize]>::to_vec).unwrap_or_default(),
        value,
    }
}

impl<S: Stepper + ?Sized> StepperExt for S {}
