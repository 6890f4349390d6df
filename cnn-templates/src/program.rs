//! Any single-layer template, run on an image with the conveniences of a library recipe: a
//! step limit derived from the template and the image, a settle report, PNG output.

use crate::error::TemplateError;
use crate::image::{ImageError, PixelMode, write_png};
use crate::library::{Initial, RunOptions};
use cnn_core::{Boundaries, Boundary, ChuaYang, Network, Output, Report, StepperExt, Stop};
use ndarray::{Array2, ArrayView2, Ix2};
use std::path::Path;

/// A Chua–Yang template of any radius with everything a run needs: the initial state, the
/// boundaries, the output function, and whether it is a DT-CNN.
///
/// ```
/// use cnn_core::{Boundaries, Boundary, ChuaYang, CloningTemplate, Moore};
/// use cnn_templates::{Initial, Program, RunOptions};
/// use ndarray::Array2;
/// // A radius-2 dilation: a pixel turns black when any pixel within 2 cells is black
/// // (white outside the image).
/// let template = ChuaYang {
///     a: CloningTemplate::centre(2, 1.0)?,
///     b: CloningTemplate::from_fn(Moore(2), 2, |_| 1.0)?,
///     z: 24.0,
/// };
/// let mut image = Array2::from_elem((9, 9), -1.0);
/// image[(4, 4)] = 1.0;
/// let white_outside = Boundaries { state: Boundary::Fixed(0.0), input: Boundary::Fixed(-1.0) };
/// let program = Program::new(template)
///     .with_initial(Initial::Constant(0.0))
///     .with_boundaries(white_outside);
/// let out = program.run(image.view(), None, &RunOptions::default())?;
/// assert!(out.report.converged);
/// assert!(out.output[(2, 2)] > 0.0 && out.output[(1, 4)] < 0.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    name: String,
    template: ChuaYang<f64>,
    initial: Initial,
    boundaries: Boundaries<f64>,
    output: Output,
    discrete: bool,
}

impl Program {
    /// A program of `template` with x(0) = the input, a `Fixed(0)` boundary for state and
    /// input, the standard saturation, in continuous time.
    pub fn new(template: ChuaYang<f64>) -> Self {
        Program {
            name: "custom".to_string(),
            template,
            initial: Initial::Input,
            boundaries: Boundaries::both(Boundary::Fixed(0.0)),
            output: Output::Saturation,
            discrete: false,
        }
    }

    /// Names the program (errors and reports use the name).
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The initial state.
    pub fn with_initial(mut self, initial: Initial) -> Self {
        self.initial = initial;
        self
    }

    /// The state and input boundaries.
    pub fn with_boundaries(mut self, boundaries: Boundaries<f64>) -> Self {
        self.boundaries = boundaries;
        self
    }

    /// The output function.
    pub fn with_output(mut self, output: Output) -> Self {
        self.output = output;
        self
    }

    /// Steps the network in discrete time (a DT-CNN, eq. 2) instead of integrating it. DT-CNNs
    /// usually take the hard limiter, [`Output::Step`] or [`Output::Sign`].
    pub fn discrete(mut self, discrete: bool) -> Self {
        self.discrete = discrete;
        self
    }

    /// The name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The template.
    pub fn template(&self) -> &ChuaYang<f64> {
        &self.template
    }

    /// The initial state.
    pub fn initial(&self) -> Initial {
        self.initial
    }

    /// The boundaries.
    pub fn boundaries(&self) -> Boundaries<f64> {
        self.boundaries
    }

    /// The output function.
    pub fn output(&self) -> Output {
        self.output
    }

    /// The radius of the template: the largest reach of A or B along any axis (at least 1).
    pub fn radius(&self) -> usize {
        template_radius([&self.template.a, &self.template.b])
    }

    /// A time step for this template: `min(0.1, 0.3 / ρ)`, where `ρ = |a₀₀ − 1| + Σ_{k≠0} |a_k|`
    /// bounds (Gershgorin) the rates of the linearised dynamics `dx/dt = −x + A⊛x`. A template
    /// with strong feedback switches its cells fast, and a fixed step of 0.1 can then flip a
    /// pixel that a smaller step keeps (CANDY's CONCCONT: ρ = 6.5, step 0.046). For EDGE-like
    /// templates (a₀₀ = 1, no other feedback) it is 0.1.
    pub fn suggested_dt(&self) -> f64 {
        use cnn_core::Template;
        let a = &self.template.a;
        let rho: f64 = a
            .offsets()
            .iter()
            .zip(a.weight_values())
            .map(|(o, &w)| {
                if o.iter().all(|&c| c == 0) {
                    (w - 1.0).abs()
                } else {
                    w.abs()
                }
            })
            .sum();
        if rho > 0.0 { (0.3 / rho).min(0.1) } else { 0.1 }
    }

    /// The step limit of a run on a `rows × cols` image when `options.max_steps` is `None`.
    /// Propagating templates need time in proportion to the distance a wave crosses, counted
    /// in template radii: a budget of `200 + 40·(rows + cols)/radius` time units, divided by
    /// `dt` in continuous time and taken as a number of steps in discrete time.
    pub fn step_limit(&self, rows: usize, cols: usize, options: &RunOptions) -> usize {
        options.max_steps.unwrap_or_else(|| {
            let time = 200.0 + 40.0 * (rows + cols) as f64 / self.radius() as f64;
            let steps = if self.discrete {
                time
            } else {
                time / options.dt
            };
            steps.ceil() as usize
        })
    }

    /// The network of this program on `input` (x(0) from `second` for [`Initial::Second`]),
    /// with `options.boundaries` in place of the program's when given.
    ///
    /// # Errors
    /// [`TemplateError::MissingSecondImage`] or shape mismatches.
    pub fn network(
        &self,
        input: ArrayView2<'_, f64>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
    ) -> Result<Network<f64, Ix2>, TemplateError> {
        let dim = input.raw_dim();
        let initial = match self.initial {
            Initial::Input => input.to_owned(),
            Initial::Constant(c) => Array2::from_elem(dim, c),
            Initial::Second => {
                let s = second.ok_or_else(|| TemplateError::MissingSecondImage {
                    template: self.name.clone(),
                })?;
                if s.dim() != input.dim() {
                    return Err(cnn_core::CoreError::ShapeMismatch {
                        what: "second image",
                        expected: input.shape().to_vec(),
                        found: s.shape().to_vec(),
                    }
                    .into());
                }
                s.to_owned()
            }
        };
        let boundaries = options.boundaries.unwrap_or(self.boundaries);
        Ok(self
            .template
            .network(input, initial, boundaries, self.output, options.execution)?)
    }

    /// Runs the program on `input` until stable. `second` is the image that
    /// [`Initial::Second`] starts from.
    ///
    /// # Errors
    /// [`TemplateError::MissingSecondImage`], shape mismatches, bad options, or a run that
    /// does not settle ([`TemplateError::Run`] carrying the report).
    pub fn run(
        &self,
        input: ArrayView2<'_, f64>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
    ) -> Result<Outcome, TemplateError> {
        self.settle(input, second, options, false)
    }

    /// Like [`Program::run`], but a run that reaches its step limit is an outcome, not an
    /// error: the state then, with `report.ended == Ended::StepLimit`. For a caller that asked
    /// for the state after a number of steps.
    ///
    /// # Errors
    /// As for [`Program::run`], except the step limit.
    pub fn run_partial(
        &self,
        input: ArrayView2<'_, f64>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
    ) -> Result<Outcome, TemplateError> {
        self.settle(input, second, options, true)
    }

    /// Runs until stable or the step limit: the one run function of recipes, programs and
    /// `.tem` files. With `partial`, a reached limit is an outcome instead of an error.
    fn settle(
        &self,
        input: ArrayView2<'_, f64>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
        partial: bool,
    ) -> Result<Outcome, TemplateError> {
        let (rows, cols) = input.dim();
        let network = self.network(input, second, options)?;
        let tolerance = if self.discrete {
            0.0
        } else {
            options.tolerance
        };
        let stop = Stop::new(tolerance, self.step_limit(rows, cols, options))?;
        let settled = |r: Result<Report, cnn_core::RunError>| match r {
            Err(cnn_core::RunError::NotSettled { report, .. }) if partial => Ok(report),
            other => other,
        };
        let (report, state, time) = if self.discrete {
            let mut sim = network.discrete();
            let report = settled(sim.run_until_stable(&stop))?;
            (
                report,
                sim.state(0).map(|s| s.to_owned()),
                report.steps as f64,
            )
        } else {
            let mut sim = network.continuous(options.integrator, options.dt)?;
            let report = settled(sim.run_until_stable(&stop))?;
            (report, sim.state(0).map(|s| s.to_owned()), sim.time())
        };
        outcome(state, self.output, report, time)
    }

    /// The state at time `t` (in discrete time, after `t` steps, rounded up), settled or not:
    /// for templates read "after a certain time" and for oscillating ones.
    ///
    /// # Errors
    /// As for [`Program::network`], bad options, a `t` that is negative or not finite, or a
    /// state that diverges.
    pub fn run_to(
        &self,
        input: ArrayView2<'_, f64>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
        t: f64,
    ) -> Result<Outcome, TemplateError> {
        if !(t.is_finite() && t >= 0.0) {
            return Err(TemplateError::NonFinite {
                what: "time t",
                value: t,
            });
        }
        let network = self.network(input, second, options)?;
        let output = self.output;
        let (state, steps, time, residual) = if self.discrete {
            let mut sim = network.discrete();
            let steps = t.ceil() as usize;
            let residual = sim.run_for(steps, |_, _| {})?;
            (
                sim.state(0).map(|s| s.to_owned()),
                steps,
                steps as f64,
                residual,
            )
        } else {
            let mut sim = network.continuous(options.integrator, options.dt)?;
            let residual = sim.advance_to(t)?;
            use cnn_core::Stepper;
            (
                sim.state(0).map(|s| s.to_owned()),
                sim.steps(),
                sim.time(),
                residual,
            )
        };
        let report = Report {
            steps,
            residual,
            converged: false,
            ended: cnn_core::Ended::StepLimit,
        };
        outcome(state, output, report, time)
    }
}

/// The largest reach of any of `templates` along any axis, at least 1.
fn template_radius<'a>(
    templates: impl IntoIterator<Item = &'a cnn_core::CloningTemplate<f64>>,
) -> usize {
    use cnn_core::Template;
    templates
        .into_iter()
        .flat_map(|t| t.offsets().radius())
        .max()
        .unwrap_or(1)
        .max(1)
}

/// The outcome of a run that ended in `state` (the network's layer 0).
fn outcome(
    state: Option<Array2<f64>>,
    output: Output,
    report: Report,
    time: f64,
) -> Result<Outcome, TemplateError> {
    let state = state.ok_or(cnn_core::CoreError::NoSuchLayer {
        index: 0,
        layers: 0,
    })?;
    Ok(Outcome {
        output: state.mapv(|x| output.apply(x)),
        state,
        steps: report.steps,
        time,
        report,
    })
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Outcome {
    /// The output `y = f(x)`.
    pub output: Array2<f64>,
    /// The final state.
    pub state: Array2<f64>,
    /// Steps taken.
    pub steps: usize,
    /// Simulated time: `steps · dt` for fixed steps, the integrated time for Dormand–Prince,
    /// the number of steps in discrete time.
    pub time: f64,
    /// The settle report: the last residual, and which criterion ended the run.
    pub report: Report,
}

impl Outcome {
    /// Writes the output as a PNG: thresholded at 0 (black where `y > 0`) or in grays.
    ///
    /// # Errors
    /// [`ImageError::Io`] naming the file.
    pub fn write_png(&self, path: &Path, mode: PixelMode) -> Result<(), ImageError> {
        write_png(path, self.output.view(), mode)
    }
}

/// A template as a square matrix of its weights, rows top to bottom.
fn matrix(t: &cnn_core::CloningTemplate<f64>) -> String {
    use cnn_core::Template;
    let r = t.offsets().radius().into_iter().max().unwrap_or(0) as isize;
    (-r..=r)
        .map(|i| {
            (-r..=r)
                .map(|j| format!("{:7.3}", t.weight_at(&[i, j]).unwrap_or(0.0)))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect::<Vec<_>>()
        .join("\n    ")
}

/// The program as a user checks it: A, B, z, x(0), the boundaries, the output function and
/// the time mode.
///
/// ```
/// let edge = cnn_templates::Recipe::lookup("EDGE")?.program()?;
/// let text = edge.to_string();
/// assert!(text.contains("z = -1") && text.contains("state boundary ZeroFlux"));
/// # Ok::<(), cnn_templates::TemplateError>(())
/// ```
impl std::fmt::Display for Program {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = &self.template;
        let initial = match self.initial {
            Initial::Input => "the input image".to_string(),
            Initial::Constant(c) => format!("{c} everywhere"),
            Initial::Second => "the second image".to_string(),
        };
        writeln!(f, "{}", self.name)?;
        writeln!(f, "  A =\n    {}", matrix(&t.a))?;
        writeln!(f, "  B =\n    {}", matrix(&t.b))?;
        writeln!(f, "  z = {}", t.z)?;
        writeln!(f, "  x(0) = {initial}")?;
        writeln!(
            f,
            "  state boundary {:?}, input boundary {:?}",
            self.boundaries.state, self.boundaries.input
        )?;
        write!(
            f,
            "  output {:?}, {} time",
            self.output,
            if self.discrete {
                "discrete"
            } else {
                "continuous"
            }
        )
    }
}
