//! Stop rules: when a run ends, and which rule ended it.

use crate::error::CoreError;
use std::ops::ControlFlow;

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
/// or, when none of them holds within `max_steps` steps, with [`RunError::NotSettled`](crate::RunError::NotSettled).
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
    /// simulated time ([`Stepper::time`](crate::Stepper::time); steps in discrete time). The report then says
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

    /// Also stops at the first step whose simulated time ([`Stepper::time`](crate::Stepper::time)) reaches `time`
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
    /// The step limit was reached first (the report inside [`RunError::NotSettled`](crate::RunError::NotSettled)).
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
