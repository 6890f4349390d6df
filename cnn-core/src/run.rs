//! Run control: stepping until stable, with stop rules, reports and observers.

use crate::cell::Cell;
use crate::error::{CoreError, RunError};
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

/// When a run stops. A run ends at the first of these that holds:
///
/// - **settled**: a step's residual (`max |dx/dt|`) is at most the tolerance;
/// - **output stable** ([`Stop::with_output_stable`]): no cell's output has changed for a
///   stated simulated time, while the state may still move. This is how CNN practice
///   judges a template whose state chatters for ever (a staircase nonlinearity such as
///   CANDY's MEDIAN): the run is done when its picture stops changing;
/// - **time** ([`Stop::with_time`]): the simulated time has reached a set value, as CANDY
///   runs a template for a set time;
///
/// or, when none of them holds within `max_steps` steps, with [`RunError::NotSettled`].
///
/// The output the rule watches is the state clamped to [−1, 1], the standard saturation
/// `y = f(x)`: a black-and-white result is output-stable once every cell is saturated and
/// none switches. For a hard-limiter output it is stricter than the output itself (a
/// cell's level moves inside (−1, 1) while its sign holds), so the rule never ends such a
/// run early.
#[derive(Debug, Clone, Copy)]
pub struct Stop {
    tolerance: f64,
    max_steps: usize,
    /// The output-stable window, 0 when the rule does not watch the output (a window is
    /// positive), and the set time, NaN when there is none: kept small, as the stop rule
    /// travels in errors.
    output_window: f64,
    band: f64,
    time: f64,
}

impl Stop {
    /// A stop rule. A tolerance of 0 asks for an exact fixed point (the paper's eq. 7).
    ///
    /// # Errors
    /// [`CoreError::InvalidTolerance`] for a negative, NaN or infinite tolerance.
    pub fn new(tolerance: f64, max_steps: usize) -> Result<Self, CoreError> {
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(CoreError::InvalidTolerance {
                what: "tolerance",
                value: tolerance,
                rule: "finite and >= 0",
            });
        }
        Ok(Stop {
            tolerance,
            max_steps,
            output_window: 0.0,
            band: 0.0,
            time: f64::NAN,
        })
    }

    /// Also stops once no cell's output level (its state clamped to [−1, 1]) has moved by
    /// more than the band ([`Stop::with_output_band`], by default 0) for `window` units of
    /// simulated time ([`Stepper::time`]; steps in discrete time). The report then says
    /// [`Ended::OutputStable`] and is not `converged`: the state may still move. It keeps
    /// one `f32` a cell.
    ///
    /// # Errors
    /// [`CoreError::InvalidTolerance`] naming `output window` unless it is finite and > 0.
    pub fn with_output_stable(mut self, window: f64) -> Result<Self, CoreError> {
        if !(window.is_finite() && window > 0.0) {
            return Err(CoreError::InvalidTolerance {
                what: "output window",
                value: window,
                rule: "finite and > 0",
            });
        }
        self.output_window = window;
        Ok(self)
    }

    /// The band of the output-stable rule: a cell's output counts as changed when its level
    /// has moved by more than `band` from where it was when it last changed. A state that
    /// chatters by less than the band (a staircase template integrated in fixed steps)
    /// then changes no output. By default 0: any change counts.
    ///
    /// # Errors
    /// [`CoreError::InvalidTolerance`] naming `output band` unless it is finite and >= 0.
    pub fn with_output_band(mut self, band: f64) -> Result<Self, CoreError> {
        if !(band.is_finite() && band >= 0.0) {
            return Err(CoreError::InvalidTolerance {
                what: "output band",
                value: band,
                rule: "finite and >= 0",
            });
        }
        self.band = band;
        Ok(self)
    }

    /// Also stops at the first step whose simulated time ([`Stepper::time`]) reaches `time`
    /// (to within a millionth of a step's time, so that `n` steps of `dt` reach `n·dt`). The
    /// report then says [`Ended::Time`].
    ///
    /// # Errors
    /// [`CoreError::InvalidTolerance`] naming `time` unless it is finite and >= 0.
    pub fn with_time(mut self, time: f64) -> Result<Self, CoreError> {
        if !(time.is_finite() && time >= 0.0) {
            return Err(CoreError::InvalidTolerance {
                what: "time",
                value: time,
                rule: "finite and >= 0",
            });
        }
        self.time = time;
        Ok(self)
    }

    /// The tolerance on the residual.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// The step limit.
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// The output-stable window, when the rule watches the output.
    pub fn output_window(&self) -> Option<f64> {
        (self.output_window > 0.0).then_some(self.output_window)
    }

    /// The output-stable rule's hysteresis band.
    pub fn output_band(&self) -> f64 {
        self.band
    }

    /// The set simulated time, when there is one.
    pub fn time(&self) -> Option<f64> {
        (!self.time.is_nan()).then_some(self.time)
    }
}

impl Stop {
    /// Which rule ends a run after step `taken` (1-based), whose residual is `residual` and
    /// simulated time `time`, when the output has held for the window (`stable`) and the
    /// observer said `flow`; `None` to go on. The rules in the order they are reported.
    pub(crate) fn ended(
        &self,
        residual: f64,
        stable: bool,
        time: f64,
        taken: usize,
        flow: ControlFlow<()>,
    ) -> Option<Ended> {
        // n steps of dt reach n·dt to within a millionth of a step.
        let timed = self
            .time()
            .is_some_and(|t| time >= t - 1e-6 * (time / taken as f64));
        if residual <= self.tolerance {
            Some(Ended::Tolerance)
        } else if stable {
            Some(Ended::OutputStable)
        } else if timed {
            Some(Ended::Time)
        } else if flow.is_break() {
            Some(Ended::Observer)
        } else {
            None
        }
    }
}

impl PartialEq for Stop {
    fn eq(&self, other: &Self) -> bool {
        (self.tolerance, self.max_steps, self.band)
            == (other.tolerance, other.max_steps, other.band)
            && self.output_window() == other.output_window()
            && self.time() == other.time()
    }
}

impl std::fmt::Display for Stop {
    /// The rule in words: `max |dx/dt| <= 0.0001, or the output unchanged for 10 time
    /// units, or time 5, within 1000 steps`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "max |dx/dt| <= {}", self.tolerance)?;
        if let Some(w) = self.output_window() {
            write!(f, ", or the output unchanged for {w} time units")?;
            if self.band > 0.0 {
                write!(f, " (by more than {})", self.band)?;
            }
        }
        if let Some(t) = self.time() {
            write!(f, ", or time {t}")?;
        }
        write!(f, ", within {} steps", self.max_steps)
    }
}

/// Which criterion ended a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Ended {
    /// A step's residual fell to the stop tolerance: the run settled.
    Tolerance,
    /// No cell's output changed for the rule's window ([`Stop::with_output_stable`]).
    OutputStable,
    /// The simulated time reached the rule's time ([`Stop::with_time`]).
    Time,
    /// The observer returned `ControlFlow::Break` before the state settled.
    Observer,
    /// The step limit was reached first (the report inside [`RunError::NotSettled`]).
    StepLimit,
}

impl std::fmt::Display for Ended {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Ended::Tolerance => "settled",
            Ended::OutputStable => "output stable",
            Ended::Time => "time reached",
            Ended::Observer => "stopped by the observer",
            Ended::StepLimit => "step limit",
        })
    }
}

/// How a run ended: the settle report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    /// Steps taken by this run.
    pub steps: usize,
    /// The residual of the last step (`f64::INFINITY` if no step was taken).
    pub residual: f64,
    /// Whether the residual reached the tolerance (`ended == Ended::Tolerance`). An
    /// output-stable or timed end is not converged.
    pub converged: bool,
    /// Which criterion ended the run.
    pub ended: Ended,
    /// The simulated time at the end ([`Stepper::time`]).
    pub time: f64,
    /// When the rule watched the output: the simulated time of the last step that changed
    /// some cell's output (the start time when none did).
    pub output_changed: Option<f64>,
}

impl Report {
    /// The report of a run that did not watch the output: `steps` taken, the last step's
    /// `residual`, ended by `ended` at simulated time `time`.
    pub fn unwatched(steps: usize, residual: f64, ended: Ended, time: f64) -> Self {
        Report {
            steps,
            residual,
            converged: ended == Ended::Tolerance,
            ended,
            time,
            output_changed: None,
        }
    }

    /// What did not hold at the end of a run that reached its step limit under `stop`: the
    /// residual against the tolerance, and the output's last change against its window when
    /// the rule watched it: `residual 0.5 > tolerance 0.0001, and the output changed at time
    /// 99.9 of 100 (window 10)`.
    pub fn unmet(&self, stop: &Stop) -> String {
        let mut text = format!(
            "residual {} > tolerance {}",
            self.residual,
            stop.tolerance()
        );
        if let (Some(window), Some(changed)) = (stop.output_window(), self.output_changed) {
            text += &format!(
                ", and the output changed at time {changed} of {} (window {window})",
                self.time
            );
        }
        text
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
            .map(|_| Levels::of(&self.view(), stop.band));
        let mut output_changed = stop.output_window().map(|_| self.time());
        let end = |this: &Self, steps, residual, ended, output_changed| Report {
            steps,
            residual,
            converged: ended == Ended::Tolerance,
            ended,
            time: this.time(),
            output_changed,
        };
        for taken in 1..=stop.max_steps {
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
                stop.max_steps,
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
