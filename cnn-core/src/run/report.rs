//! The report of a run: how it ended.

use super::stop::{Ended, Stop};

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
    /// The simulated time at the end ([`Stepper::time`](crate::Stepper::time)).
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
