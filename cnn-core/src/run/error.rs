//! Why a run until stable did not settle.

use super::report::Report;
use super::stop::Stop;
use crate::error::CoreError;

/// Why a run until stable did not end in a settled state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The state became NaN or infinite.
    #[error("diverged at step {step}: layer {layer}, cell {cell:?} became {value}")]
    Diverged {
        /// The step (1-based) whose result was not finite.
        step: usize,
        /// The layer of the offending cell (0 for single-layer simulators).
        layer: usize,
        /// Coordinates of the first offending cell.
        cell: Vec<usize>,
        /// Its value, as f64.
        value: f64,
    },
    /// An adaptive integrator could not meet its tolerance with any step down to the
    /// smallest it allows.
    #[error(
        "step size failure at step {step}, t = {time}: no step down to {dt} meets the tolerance {tolerance}"
    )]
    StepSize {
        /// The step (1-based) that failed.
        step: usize,
        /// The simulated time.
        time: f64,
        /// The last step size tried.
        dt: f64,
        /// The integration tolerance.
        tolerance: f64,
    },
    /// A setting of the run itself is invalid (for example a time that is not finite).
    #[error(transparent)]
    Setting(#[from] CoreError),
    /// The step limit was reached before any rule of the [`Stop`] held.
    #[error("did not settle within {} steps: {}", report.steps, report.unmet(stop))]
    NotSettled {
        /// Where the run stopped.
        report: Report,
        /// The rule that did not hold.
        stop: Stop,
    },
}
