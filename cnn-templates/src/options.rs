//! How a program or recipe is run: its initial state, the integrator and step, the stop
//! rule, the schedule of cells.

use cnn_core::{Boundaries, Execution, Integrator};

/// What the state starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Initial {
    /// The input image P itself.
    Input,
    /// A constant.
    Constant(f64),
    /// A second image: P2 of the logic operations, or the marker image of CONNECTIVITY and
    /// FIGREC.
    Second,
}

/// How a recipe is run: [`RunOptions::default`], changed with the `with_` methods (the struct
/// may grow, so it is built this way rather than literally).
///
/// ```
/// use cnn_templates::RunOptions;
/// let options = RunOptions::default().with_dt(0.02).with_max_steps(500);
/// assert_eq!((options.dt, options.max_steps), (0.02, Some(500)));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct RunOptions {
    /// The integrator.
    pub integrator: Integrator,
    /// The time step.
    pub dt: f64,
    /// Stop when `max |dx/dt|` falls to this.
    pub tolerance: f64,
    /// The step limit; `None` scales it with the image and the template's radius r, as
    /// propagating templates need time proportional to the distance a wave crosses:
    /// `(200 + 40·(rows + cols)/r) / dt` (see [`Program::step_limit`](crate::Program::step_limit)).
    pub max_steps: Option<usize>,
    /// Replaces the recipe's boundaries.
    pub boundaries: Option<Boundaries<f64>>,
    /// Serial or parallel.
    pub execution: Execution,
    /// The rule that ends a run before its step limit: by default the one the program
    /// needs ([`Program::until`](crate::Program::until)).
    pub until: Until,
    /// Clamp image values outside [−1, 1] into it instead of refusing them
    /// ([`crate::TemplateError::OutOfRange`]).
    pub clamp: bool,
    /// Which integrator steps a continuous-time run's cells.
    pub schedule: Schedule,
    /// A run that reaches its step limit gives the state it reached as its outcome
    /// (`report.ended == Ended::StepLimit`) instead of [`crate::TemplateError::NotSettled`]:
    /// for a caller that asks for the state after a number of steps.
    pub partial: bool,
}

/// Which cells a continuous-time run steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Schedule {
    /// For one layer of linear templates with the saturation, Euler or RK4 at a step of at
    /// most 1, and a stop rule without an output window: the wavefront integrator where the
    /// feedback reads a neighbour (a template that can propagate, such as HOLE), the
    /// uncoupled one where it reads only the cell (EDGE). Every cell every step otherwise.
    #[default]
    Auto,
    /// Every cell every step ([`cnn_core::Continuous`]).
    Dense,
    /// Only the cells that can still change ([`cnn_core::Wavefront`]); an error where it
    /// does not apply.
    Wavefront,
    /// Each cell through many steps at a time, for cells that read no neighbour
    /// ([`cnn_core::Uncoupled`]); an error where it does not apply.
    Uncoupled,
}

/// The rule that ends a run before its step limit (the step limit and a set time aside).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Until {
    /// The rule the program needs ([`Program::until`](crate::Program::until)).
    #[default]
    Auto,
    /// The state settles: `max |dx/dt|` falls to the tolerance (in discrete time, a step
    /// changes nothing).
    Settled,
    /// The state settles, or no cell's output has moved by more than
    /// [`crate::OUTPUT_BAND`] for `window` time units (steps in discrete time): done when
    /// the picture is; or, when `by` is given, the simulated time reaches it, as CANDY runs
    /// a template for a set time.
    OutputStable {
        /// How long the binary output must hold.
        window: f64,
        /// The time by which the run ends in any case.
        by: Option<f64>,
    },
}

impl std::fmt::Display for Until {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Until::Auto => f.write_str("the program's own rule"),
            Until::Settled => f.write_str("settled"),
            Until::OutputStable { window, by } => {
                write!(
                    f,
                    "settled, or the output unchanged for {window} time units"
                )?;
                match by {
                    Some(t) => write!(f, ", or time {t}"),
                    None => Ok(()),
                }
            }
        }
    }
}

impl RunOptions {
    /// The integrator.
    pub fn with_integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        self
    }

    /// The time step (checked when a run starts: it must be finite and > 0).
    pub fn with_dt(mut self, dt: f64) -> Self {
        self.dt = dt;
        self
    }

    /// The settle tolerance on `max |dx/dt|` (checked when a run starts).
    pub fn with_tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance;
        self
    }

    /// A step limit instead of the one derived from the image and the template.
    pub fn with_max_steps(mut self, max_steps: usize) -> Self {
        self.max_steps = Some(max_steps);
        self
    }

    /// Boundaries that replace the recipe's or program's.
    pub fn with_boundaries(mut self, boundaries: Boundaries<f64>) -> Self {
        self.boundaries = Some(boundaries);
        self
    }

    /// Serial or parallel execution.
    pub fn with_execution(mut self, execution: Execution) -> Self {
        self.execution = execution;
        self
    }

    /// Which cells a continuous-time run steps.
    pub fn with_schedule(mut self, schedule: Schedule) -> Self {
        self.schedule = schedule;
        self
    }

    /// Clamp the images' values into [−1, 1] instead of refusing values outside it.
    pub fn with_clamp(mut self, clamp: bool) -> Self {
        self.clamp = clamp;
        self
    }

    /// Whether a run that reaches its step limit is an outcome ([`RunOptions::partial`]).
    pub fn with_partial(mut self, partial: bool) -> Self {
        self.partial = partial;
        self
    }

    /// The rule that ends a run (checked when a run starts: a window must be finite and
    /// > 0).
    pub fn with_until(mut self, until: Until) -> Self {
        self.until = until;
        self
    }
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            integrator: Integrator::Rk4,
            dt: 0.1,
            tolerance: 1e-4,
            max_steps: None,
            boundaries: None,
            execution: Execution::Parallel,
            until: Until::Auto,
            clamp: false,
            schedule: Schedule::Auto,
            partial: false,
        }
    }
}
