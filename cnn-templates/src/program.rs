//! Any single-layer template, run on an image with the conveniences of a library recipe: a
//! step limit derived from the template and the image, a settle report, PNG output.

use crate::error::TemplateError;
#[cfg(feature = "image")]
use crate::image::{ImageError, PixelMode, write_png};
use crate::options::{Initial, RunOptions, Schedule, Until};
use cnn_core::{
    Boundaries, Boundary, ChuaYang, CloningTemplate, Interaction, Network, NetworkBuilder, Output,
    Report, Stepper, StepperExt, Stop,
};
use ndarray::{Array2, ArrayView2, CowArray, Ix2};
use std::ops::ControlFlow;
#[cfg(feature = "image")]
use std::path::Path;

/// A Chua–Yang template of any radius with everything a run needs: the initial state, the
/// boundaries, the output function, and whether it is a DT-CNN.
///
/// Memory: a run holds a fixed part and so many bytes a pixel, for the whole run (it keeps
/// no history that grows with the steps). One layer with a 3 × 3 control template whose
/// cells read only their own output (EDGE), integrated by RK4, holds 32 bytes a pixel in the
/// engine; templates that couple the cells hold their RK4 stages and halos too, and wider
/// templates, nonlinear interactions and more layers hold more, up to about 830 for the
/// widest file of the CANDY library (`DIFFUS3`, 7 × 7); the image read in takes
/// 8 more. The `apply` example measures the figure of a program on two small images before
/// a run and refuses one that would pass its `--memory-limit`.
///
/// ```
/// use cnn_core::{Boundaries, Boundary, ChuaYang, CloningTemplate, Moore};
/// use cnn_templates::{Initial, Program, RunOptions};
/// use ndarray::Array2;
/// // A radius-2 dilation: a pixel turns black when any pixel within 2 cells is black
/// // (white outside the image).
/// let template = ChuaYang {
///     a: CloningTemplate::centre(2, 1.0)?,
///     b: CloningTemplate::from_fn(Moore(2).offsets(2)?, |_| 1.0),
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
    layers: Vec<Layer>,
    boundaries: Boundaries<f64>,
    output: Output,
    discrete: bool,
    /// The layer whose state and output a run returns.
    result: usize,
}

/// Which of its two input images a program reads, besides its templates: the input P or the
/// second image P2 (an operand of its interactions, a bias map or a fixed-state mask).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InputImage {
    /// The input image P (P1).
    Input,
    /// The second image (P2).
    Second,
}

impl InputImage {
    /// The operand index of the image in a layer's [`Interaction`]s: 0 for the input, 1 for
    /// the second image.
    pub fn operand(self) -> cnn_core::Operand {
        cnn_core::Operand::Input(match self {
            InputImage::Input => 0,
            InputImage::Second => 1,
        })
    }
}

/// One layer of a [`Program`]: its initial state and every term of its dynamics,
/// `dx_k/dt = −x_k + Σ_m A_km ⊛ y_m + Σ B_k ⊛ u + Σ interactions + Σ A^τ_km ⊛ y_m(t − τ) + z_k
/// (+ the bias map)`. A new layer has x(0) = the input and no terms.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Layer {
    /// What the state starts from.
    pub initial: Initial,
    /// `(from layer, A)`: feedback from the outputs of a layer (0-based).
    pub feedback: Vec<(usize, CloningTemplate<f64>)>,
    /// `B`: control by the input image.
    pub control: Vec<CloningTemplate<f64>>,
    /// Nonlinear interactions; [`InputImage::operand`] names the images they read.
    pub interactions: Vec<Interaction<f64>>,
    /// `(from layer, A^τ, τ)`: feedback from the outputs of a layer τ ago.
    pub delayed: Vec<(usize, CloningTemplate<f64>, Delay)>,
    /// The bias z.
    pub z: f64,
    /// An image added to the bias, cell by cell.
    pub bias_map: Option<InputImage>,
    /// An image whose black cells (> 0) keep their initial state: the fixed-state map.
    pub fixed: Option<InputImage>,
}

/// How far back a delayed term reads.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Delay {
    /// A span of the cells' time, in time units (steps in discrete time).
    Time(f64),
    /// A number of the run's steps: `n · dt` in continuous time (with Dormand–Prince, whose
    /// steps vary, `dt` is the first step it tries), `n` steps in discrete time.
    /// CANDY's `delay:` is read this way (see [`crate::tem::TemFile::program`]).
    Steps(f64),
}

impl Delay {
    /// The delay in the units [`cnn_core::NetworkBuilder::delayed_feedback`] takes: time
    /// units in continuous time with step `dt`, steps in discrete time.
    pub fn span(self, discrete: bool, dt: f64) -> f64 {
        match self {
            Delay::Time(t) => t,
            Delay::Steps(n) if discrete => n,
            Delay::Steps(n) => n * dt,
        }
    }
}

impl std::fmt::Display for Delay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Delay::Time(t) => write!(f, "{t}"),
            Delay::Steps(n) => write!(f, "{n} steps"),
        }
    }
}

impl Default for Layer {
    fn default() -> Self {
        Layer {
            initial: Initial::Input,
            feedback: Vec::new(),
            control: Vec::new(),
            interactions: Vec::new(),
            delayed: Vec::new(),
            z: 0.0,
            bias_map: None,
            fixed: None,
        }
    }
}

impl Layer {
    /// Whether the layer reads the second image: as its x(0), or as an image.
    fn reads_second(&self) -> bool {
        self.initial == Initial::Second || self.reads_second_image()
    }

    /// Whether the layer reads the second image as an image: a bias or fixed-state map, or
    /// an operand of its interactions.
    fn reads_second_image(&self) -> bool {
        self.bias_map == Some(InputImage::Second)
            || self.fixed == Some(InputImage::Second)
            || self
                .interactions
                .iter()
                .flat_map(Interaction::operands)
                .any(|op| op == InputImage::Second.operand())
    }
}

impl Program {
    /// A program of `template` with x(0) = the input, a `Fixed(0)` boundary for state and
    /// input, the standard saturation, in continuous time.
    pub fn new(template: ChuaYang<f64>) -> Self {
        let layer = Layer {
            feedback: vec![(0, template.a)],
            control: vec![template.b],
            z: template.z,
            ..Layer::default()
        };
        Program {
            name: "custom".to_string(),
            layers: vec![layer],
            boundaries: Boundaries::both(Boundary::Fixed(0.0)),
            output: Output::Saturation,
            discrete: false,
            result: 0,
        }
    }

    /// A program of any number of layers, nonlinear and delayed terms included; a run returns
    /// the last layer (see [`Program::with_result_layer`]).
    ///
    /// # Errors
    /// [`TemplateError::Core`] with [`cnn_core::CoreError::NoLayers`] for no layers, or
    /// [`cnn_core::CoreError::NoSuchLayer`] for a feedback from a layer that does not exist.
    pub fn from_layers(layers: Vec<Layer>) -> Result<Self, TemplateError> {
        let n = layers.len();
        if n == 0 {
            return Err(cnn_core::CoreError::NoLayers.into());
        }
        let froms = layers.iter().flat_map(|l| {
            l.feedback
                .iter()
                .map(|(m, _)| *m)
                .chain(l.delayed.iter().map(|(m, _, _)| *m))
        });
        if let Some(index) = froms.into_iter().find(|&m| m >= n) {
            return Err(cnn_core::CoreError::NoSuchLayer { index, layers: n }.into());
        }
        Ok(Program {
            name: "custom".to_string(),
            layers,
            boundaries: Boundaries::both(Boundary::Fixed(0.0)),
            output: Output::Saturation,
            discrete: false,
            result: n - 1,
        })
    }

    /// Names the program (errors and reports use the name).
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The initial state of every layer.
    pub fn with_initial(mut self, initial: Initial) -> Self {
        for l in &mut self.layers {
            l.initial = initial;
        }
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

    /// The layer (0-based) whose state and output a run returns.
    ///
    /// # Errors
    /// [`cnn_core::CoreError::NoSuchLayer`] for a layer the program does not have.
    pub fn with_result_layer(mut self, layer: usize) -> Result<Self, TemplateError> {
        if layer >= self.layers.len() {
            return Err(cnn_core::CoreError::NoSuchLayer {
                index: layer,
                layers: self.layers.len(),
            }
            .into());
        }
        self.result = layer;
        Ok(self)
    }

    /// The name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The layers.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// The layer a run returns.
    pub fn result_layer(&self) -> usize {
        self.result
    }

    /// The initial state of the layer a run returns.
    pub fn initial(&self) -> Initial {
        self.layers[self.result].initial
    }

    /// Whether a run needs the second image.
    pub fn needs_second(&self) -> bool {
        self.layers.iter().any(Layer::reads_second)
    }

    /// Whether every term is linear and undelayed.
    pub fn is_linear(&self) -> bool {
        self.layers
            .iter()
            .all(|l| l.interactions.is_empty() && l.delayed.is_empty())
    }

    /// Whether the program steps in discrete time.
    pub fn is_discrete(&self) -> bool {
        self.discrete
    }

    /// The boundaries.
    pub fn boundaries(&self) -> Boundaries<f64> {
        self.boundaries
    }

    /// The output function.
    pub fn output(&self) -> Output {
        self.output
    }

    /// The radius of the program: the largest reach of any template or interaction along any
    /// axis (at least 1).
    pub fn radius(&self) -> usize {
        let interactions = self
            .layers
            .iter()
            .flat_map(|l| &l.interactions)
            .flat_map(|i| {
                i.taps()
                    .iter()
                    .flat_map(|(o, _)| o.iter().map(|c| c.unsigned_abs()))
            });
        template_radius(self.templates())
            .max(interactions.max().unwrap_or(1))
            .max(1)
    }

    fn templates(&self) -> impl Iterator<Item = &CloningTemplate<f64>> {
        self.layers.iter().flat_map(|l| {
            l.feedback
                .iter()
                .map(|(_, a)| a)
                .chain(&l.control)
                .chain(l.delayed.iter().map(|(_, a, _)| a))
        })
    }

    /// A time step for this program: `min(0.1, 0.3 / ρ)`, where ρ bounds (Gershgorin) the
    /// rates of the linearised dynamics: for each layer, `|a₀₀ − 1|` of its self-feedback plus
    /// `|a_k|` of every other feedback tap, delayed ones included, plus, for each interaction
    /// tap that reads a state or an output, the steepest slope of its function (twice that
    /// for a difference, which moves with both cells); ρ is the largest over the layers. A
    /// template with strong feedback switches its cells fast, and a fixed step of 0.1 can then
    /// flip a pixel that a smaller step keeps (CANDY's CONCCONT: ρ = 6.5, step 0.046). For
    /// EDGE-like templates (a₀₀ = 1, no other feedback) it is 0.1. A program whose state
    /// chatters ([`Program::until`]) takes at most [`CHATTER_DT`]: the chatter's size is
    /// about twice the step (MEDIAN: ±0.19 at 0.1, ±0.04 at 0.02, ±0.02 at 0.01).
    pub fn suggested_dt(&self) -> f64 {
        use cnn_core::Template;
        let rate = |(k, l): (usize, &Layer)| -> f64 {
            let linear = l
                .feedback
                .iter()
                .map(|(m, a)| (*m, a))
                .chain(l.delayed.iter().map(|(m, a, _)| (*m, a)))
                .flat_map(|(m, a)| {
                    a.offsets()
                        .iter()
                        .zip(a.weight_values())
                        .map(move |(o, &w)| {
                            if m == k && o.iter().all(|&c| c == 0) {
                                (w - 1.0).abs()
                            } else {
                                w.abs()
                            }
                        })
                })
                .sum::<f64>();
            let nonlinear = l
                .interactions
                .iter()
                .map(|i| {
                    // A difference of two changing values moves with both cells.
                    let reads = i.argument().operands().filter(|&op| is_dynamic(op)).count() as f64;
                    i.taps()
                        .iter()
                        .map(|(_, f)| steepest(f) * reads)
                        .sum::<f64>()
                })
                .sum::<f64>();
            linear + nonlinear
        };
        let rho = self.layers.iter().enumerate().map(rate).fold(0.0, f64::max);
        let dt = if rho > 0.0 { (0.3 / rho).min(0.1) } else { 0.1 };
        if self.chatters() {
            dt.min(CHATTER_DT)
        } else {
            dt
        }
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
    /// with `options.boundaries` in place of the program's when given. The input, and the
    /// second image where it is read as an image (not as x(0) alone), must lie in [−1, 1], or
    /// be clamped into it by `options.clamp`.
    ///
    /// `input` is a view or an owned array (anything that becomes a [`CowArray`]). The
    /// network keeps what it needs of it: an owned input becomes the x(0) of the last layer
    /// that starts from it ([`Initial::Input`]), without a copy, or is dropped once the
    /// control terms have read it. [`Program::run`] and the other runs hand theirs on, so
    /// that none holds a large image beside the network's own buffers (8 bytes a pixel of a
    /// run's peak).
    ///
    /// # Errors
    /// [`TemplateError::OutOfRange`] naming the first pixel outside [−1, 1],
    /// [`TemplateError::MissingSecondImage`] or shape mismatches.
    pub fn network<'a>(
        &self,
        input: impl Into<CowArray<'a, f64, Ix2>>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
    ) -> Result<Network<f64, Ix2>, TemplateError> {
        // Held to the end of the build, then dropped with it when owned, or moved into the
        // last layer whose x(0) is the input.
        let given = input.into();
        // The second image as an image (a bias or fixed-state map, an operand); as x(0)
        // alone it is a state, which may lie anywhere (a sequence's previous stage).
        let second_is_image = self.layers.iter().any(Layer::reads_second_image);
        let clamped = |image: ArrayView2<'_, f64>| image.mapv(|v| v.clamp(-1.0, 1.0));
        let input_clamped = options.clamp.then(|| clamped(given.view()));
        let second_clamped = second
            .filter(|_| options.clamp && second_is_image)
            .map(clamped);
        let input = input_clamped.as_ref().map_or(given.view(), |c| c.view());
        let second = second_clamped.as_ref().map(|s| s.view()).or(second);
        if !options.clamp {
            self.check_range("input", input)?;
            if let (Some(s), true) = (second, second_is_image) {
                self.check_range("second image", s)?;
            }
        }
        let dim = input.raw_dim();
        let second = match second {
            Some(s) if s.dim() != input.dim() => {
                return Err(cnn_core::CoreError::ShapeMismatch {
                    what: "second image",
                    expected: input.shape().to_vec(),
                    found: s.shape().to_vec(),
                }
                .into());
            }
            Some(s) => Some(s),
            None if self.needs_second() => {
                return Err(TemplateError::MissingSecondImage {
                    template: self.name.clone(),
                });
            }
            None => None,
        };
        let image = |which: InputImage| match which {
            InputImage::Input => Ok(input),
            InputImage::Second => second.ok_or_else(|| TemplateError::MissingSecondImage {
                template: self.name.clone(),
            }),
        };
        let boundaries = options.boundaries.unwrap_or(self.boundaries);
        let mut b = NetworkBuilder::new(dim, options.execution)?;
        // The last layer that starts from the input takes it once the control terms have
        // read it, and constant states are made once the input is gone: until then their
        // x(0) is zeros, which the allocator hands out untouched. So no more than two
        // images' worth (the input and the bias) is held while the bias is made.
        let takes_input = self
            .layers
            .iter()
            .rposition(|l| matches!(l.initial, Initial::Input));
        for (k, l) in self.layers.iter().enumerate() {
            let initial = match l.initial {
                Initial::Input if Some(k) != takes_input => input.to_owned(),
                Initial::Input | Initial::Constant(_) => Array2::zeros(dim),
                Initial::Second => image(InputImage::Second)?.to_owned(),
            };
            b.layer(initial, self.output, boundaries.state)?;
        }
        // The images as interaction operands (InputImage::operand's indices), only when some
        // layer has interactions: linear control reads the input directly.
        if self.layers.iter().any(|l| !l.interactions.is_empty()) {
            b.input(input, boundaries.input)?;
            if let Some(s) = second {
                b.input(s, boundaries.input)?;
            }
        }
        for (k, l) in self.layers.iter().enumerate() {
            for (from, a) in &l.feedback {
                b.feedback(k, *from, a)?;
            }
            for bt in &l.control {
                b.control(k, bt, input, boundaries.input)?;
            }
            for i in &l.interactions {
                b.interaction(k, i.clone())?;
            }
            for (from, a, delay) in &l.delayed {
                b.delayed_feedback(k, *from, a, delay.span(self.discrete, options.dt))?;
            }
            b.bias(k, l.z)?;
            if let Some(which) = l.bias_map {
                b.bias_map(k, image(which)?)?;
            }
            if let Some(which) = l.fixed {
                b.fixed(k, image(which)?.mapv(|v| v > 0.0).view())?;
            }
        }
        // The input is read no more.
        match takes_input {
            Some(k) => {
                b.initial(k, input_clamped.unwrap_or_else(|| given.into_owned()))?;
            }
            None => drop((given, input_clamped)),
        }
        for (k, l) in self.layers.iter().enumerate() {
            if let Initial::Constant(c) = l.initial {
                b.initial(k, Array2::from_elem(dim, c))?;
            }
        }
        Ok(b.build()?)
    }

    /// Every finite value of `image` lies in [−1, 1] (the engine names a NaN or an infinity
    /// itself, as a non-finite input).
    fn check_range(
        &self,
        image: &'static str,
        values: ArrayView2<'_, f64>,
    ) -> Result<(), TemplateError> {
        match values
            .indexed_iter()
            .find(|(_, v)| v.is_finite() && !(-1.0..=1.0).contains(*v))
        {
            Some(((row, col), &value)) => Err(TemplateError::OutOfRange {
                template: self.name.clone(),
                image,
                row,
                col,
                value,
            }),
            None => Ok(()),
        }
    }

    /// Runs the program on `input` until its stop rule holds. `second` is the image that
    /// [`Initial::Second`] starts from.
    ///
    /// `input` is a view, or an owned array (anything that becomes a [`CowArray`]): an owned
    /// input is dropped once the network is built, before the run ([`Program::network`]).
    ///
    /// # Errors
    /// [`TemplateError::MissingSecondImage`], shape mismatches, bad options, or a run that
    /// reaches its step limit first ([`TemplateError::NotSettled`], naming the program and
    /// carrying the report), unless [`RunOptions::partial`] asks for the state then.
    pub fn run<'a>(
        &self,
        input: impl Into<CowArray<'a, f64, Ix2>>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
    ) -> Result<Outcome, TemplateError> {
        self.run_observed(input, second, options, |_| ControlFlow::Continue(()))
    }

    /// [`Program::run`], calling `observer` after every step with the run's [`Progress`]: to
    /// report progress on long runs, record frames, or end the run early with
    /// `ControlFlow::Break(())` (the outcome then says [`cnn_core::Ended::Observer`]). The
    /// uncoupled integrator ([`Schedule::Uncoupled`], which [`Schedule::Auto`] picks for
    /// templates whose cells read no neighbour) takes its cells through blocks of up to 32
    /// steps, and is observed after every block; ask for [`Schedule::Dense`] to see every
    /// step. An owned `input` is dropped before the run, as for [`Program::run`].
    ///
    /// # Errors
    /// As for [`Program::run`].
    pub fn run_observed<'a>(
        &self,
        input: impl Into<CowArray<'a, f64, Ix2>>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
        observer: impl FnMut(&Progress<'_>) -> ControlFlow<()>,
    ) -> Result<Outcome, TemplateError> {
        let input = input.into();
        let (rows, cols) = input.dim();
        let network = self.network(input, second, options)?;
        let stop = self.stop(rows, cols, options)?;
        self.drive(network, options, &stop, options.partial, observer)
    }

    /// The stop rule of a run on a `rows × cols` image: the residual tolerance (0 in
    /// discrete time: a step that changes nothing), the output window of
    /// [`Program::until`], and [`Program::step_limit`].
    ///
    /// # Errors
    /// [`TemplateError::Core`] for a tolerance or window out of range.
    pub fn stop(
        &self,
        rows: usize,
        cols: usize,
        options: &RunOptions,
    ) -> Result<Stop, TemplateError> {
        let tolerance = if self.discrete {
            0.0
        } else {
            options.tolerance
        };
        let stop = Stop::new(tolerance, self.step_limit(rows, cols, options))?;
        Ok(match self.until(options.until) {
            Until::OutputStable { window, by } => {
                let stop = stop
                    .with_output_stable(window)?
                    .with_output_band(OUTPUT_BAND)?;
                match by {
                    Some(t) => stop.with_time(t)?,
                    None => stop,
                }
            }
            Until::Auto | Until::Settled => stop,
        })
    }

    /// The rule a run of this program stops by: `requested`, or for [`Until::Auto`] the
    /// rule the program needs.
    ///
    /// - A continuous-time program whose cells' rates jump towards a breakpoint of their
    ///   own value from both sides (a staircase that steps down, of the cell's own state
    ///   or output: CANDY's MEDIAN, D_MEDIAN, PARITY) never settles in fixed steps: the
    ///   state chatters about the breakpoint by about `dt` times the jump for ever. It runs
    ///   [`Until::OutputStable`] with a window of [`CHATTER_WINDOW`] time units: until no
    ///   cell's output has moved by more than [`OUTPUT_BAND`] for 5 time units.
    /// - Every other program runs until its state settles ([`Until::Settled`]).
    pub fn until(&self, requested: Until) -> Until {
        match requested {
            Until::Auto if self.chatters() => Until::OutputStable {
                window: CHATTER_WINDOW,
                by: None,
            },
            Until::Auto => Until::Settled,
            other => other,
        }
    }

    /// Whether a cell's rate jumps towards a breakpoint of its own value from both sides,
    /// which holds it there chattering: a continuous-time program with a staircase that
    /// reads the cell's own state or output (as the centre of a difference, or as the value
    /// at the centre tap) and steps down somewhere, so that the rate falls as the value
    /// rises past that point. A staircase that only steps up (MAJVOT2) pushes cells away
    /// from its breakpoints instead, and they settle.
    fn chatters(&self) -> bool {
        use cnn_core::{Argument, Operand};
        let own =
            |k: usize, op: Operand| matches!(op, Operand::State(j) | Operand::Output(j) if j == k);
        let steps_down = |f: &cnn_core::Piecewise<f64>| {
            f.interpolation() == cnn_core::Interpolation::Step
                && f.points()
                    .zip(f.points().skip(1))
                    .any(|((_, a), (_, b))| b < a)
        };
        !self.discrete
            && self.layers.iter().enumerate().any(|(k, l)| {
                l.interactions.iter().any(|i| {
                    i.taps().iter().any(|(offset, f)| {
                        let reads_own = match i.argument() {
                            Argument::Difference { centre, .. } => own(k, centre),
                            Argument::Value(op) => own(k, op) && offset.iter().all(|&d| d == 0),
                        };
                        reads_own && steps_down(f)
                    })
                })
            })
    }

    /// Which integrator a continuous-time run under `stop` takes: as `options.schedule`
    /// asks, or for [`Schedule::Auto`], when the rule watches no output window and the
    /// program is one layer of linear templates with the saturation, integrated by Euler or
    /// RK4 at a step of at most 1 (below 1 for Euler's uncoupled cells), the wavefront
    /// integrator where its feedback reads a neighbour (a template that can propagate) and
    /// the uncoupled one where it reads only the cell itself. The dense one otherwise.
    ///
    /// # Errors
    /// [`TemplateError::Core`] for [`Schedule::Wavefront`] or [`Schedule::Uncoupled`] with
    /// an output window.
    fn stepping(&self, options: &RunOptions, stop: &Stop) -> Result<Schedule, TemplateError> {
        use cnn_core::{Integrator, Template};
        let linear = |layer: &Layer| {
            layer.interactions.is_empty()
                && layer.delayed.is_empty()
                && layer.fixed.is_none()
                && self.output == Output::Saturation
                && matches!(options.integrator, Integrator::Euler | Integrator::Rk4)
                && options.dt <= 1.0
        };
        let reads_neighbour = |layer: &Layer| {
            layer.feedback.iter().any(|(_, a)| {
                a.offsets()
                    .iter()
                    .zip(a.weight_values())
                    .any(|(o, &w)| w != 0.0 && o.iter().any(|&d| d != 0))
            })
        };
        let auto = match self.layers.as_slice() {
            [layer] if linear(layer) && reads_neighbour(layer) => Schedule::Wavefront,
            [layer]
                if linear(layer)
                    && layer.feedback.len() <= 1
                    && !(options.integrator == Integrator::Euler && options.dt >= 1.0) =>
            {
                Schedule::Uncoupled
            }
            _ => Schedule::Dense,
        };
        let what = match options.schedule {
            Schedule::Auto if stop.output_window().is_some() => return Ok(Schedule::Dense),
            Schedule::Auto => return Ok(auto),
            Schedule::Dense => return Ok(Schedule::Dense),
            Schedule::Wavefront => "the wavefront integrator",
            Schedule::Uncoupled => "the uncoupled integrator",
        };
        if stop.output_window().is_some() {
            return Err(cnn_core::CoreError::Unsupported {
                what,
                reason: "it does not watch an output window",
            }
            .into());
        }
        Ok(options.schedule)
    }

    /// Steps `network` under `stop`: in discrete time, or integrated as `options` say.
    fn drive(
        &self,
        network: Network<f64, Ix2>,
        options: &RunOptions,
        stop: &Stop,
        partial: bool,
        mut observer: impl FnMut(&Progress<'_>) -> ControlFlow<()>,
    ) -> Result<Outcome, TemplateError> {
        let settled = |r: Result<Report, cnn_core::RunError>| match r {
            Err(cnn_core::RunError::NotSettled { report, .. }) if partial => Ok(report),
            Err(cnn_core::RunError::NotSettled { report, stop }) => {
                Err(TemplateError::NotSettled {
                    template: self.name.clone(),
                    report,
                    stop,
                })
            }
            other => other.map_err(TemplateError::from),
        };
        fn observed<S: Stepper<Cell = f64>>(
            observer: &mut impl FnMut(&Progress<'_>) -> ControlFlow<()>,
            sim: &S,
            residual: f64,
            output: Output,
        ) -> ControlFlow<()> {
            observer(&Progress {
                steps: sim.steps(),
                time: sim.time(),
                residual,
                states: &|| sim.view().to_owned(),
                outputs: &|| sim.view().mapv(|x| output.apply(x)),
                positive: &|| {
                    let view = sim.view();
                    cnn_core::pack_bits(view.iter().map(|&x| output.apply(x) > 0.0), view.len())
                },
            })
        }
        // The final states are copied out and the simulator dropped before the outcome is
        // formed: its buffers and the outcome's arrays are never alive together.
        let (states, report) = if self.discrete {
            let mut sim = network.discrete();
            let report =
                settled(sim.run_observed(stop, |s, r| observed(&mut observer, s, r, self.output)))?;
            (sim.into_states(), report)
        } else {
            // The one-layer schedules: the same calls on two simulator types.
            macro_rules! one_layer {
                ($sim:expr) => {{
                    let mut sim = $sim?;
                    let report = settled(sim.run_observed(stop, |s, r| {
                        observer(&Progress {
                            steps: s.steps(),
                            time: s.time(),
                            residual: r,
                            states: &|| s.state().insert_axis(ndarray::Axis(0)).into_dyn(),
                            outputs: &|| s.output().insert_axis(ndarray::Axis(0)).into_dyn(),
                            positive: &|| s.positive(),
                        })
                    }))?;
                    // Made in the integrator's own buffer: no second copy of the state.
                    (
                        sim.into_state().insert_axis(ndarray::Axis(0)).into_dyn(),
                        report,
                    )
                }};
            }
            match self.stepping(options, stop)? {
                Schedule::Wavefront => {
                    one_layer!(network.wavefront(options.integrator, options.dt))
                }
                Schedule::Uncoupled => {
                    one_layer!(network.uncoupled(options.integrator, options.dt))
                }
                _ => {
                    let mut sim = network.continuous(options.integrator, options.dt)?;
                    let report =
                        settled(sim.run_observed(stop, |s, r| {
                            observed(&mut observer, s, r, self.output)
                        }))?;
                    (sim.into_states(), report)
                }
            }
        };
        self.outcome(states.into(), report)
    }

    /// The state at time `t` (in discrete time, after `t` steps, rounded up), settled or not:
    /// for templates read "after a certain time" and for oscillating ones. With
    /// [`Until::OutputStable`] in `options` the run ends earlier when the output holds for
    /// the window (and at an exact fixed point); [`Until::Auto`] and [`Until::Settled`] run
    /// to `t`. An owned `input` is dropped before the run, as for [`Program::run`].
    ///
    /// # Errors
    /// As for [`Program::network`], bad options, a `t` that is negative or not finite, or a
    /// state that diverges.
    pub fn run_to<'a>(
        &self,
        input: impl Into<CowArray<'a, f64, Ix2>>,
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
        if let Until::OutputStable { window, by } = options.until {
            let t = by.map_or(t, |by| by.min(t));
            // Enough steps to reach t in either time.
            let steps = if self.discrete { t } else { t / options.dt };
            let stop = Stop::new(0.0, steps.ceil() as usize + 1)?
                .with_time(t)?
                .with_output_stable(window)?
                .with_output_band(OUTPUT_BAND)?;
            return self.drive(network, options, &stop, true, |_| ControlFlow::Continue(()));
        }
        let report = |steps, residual, time| Report {
            steps,
            residual,
            converged: false,
            ended: cnn_core::Ended::Time,
            time,
            output_changed: None,
        };
        if self.discrete {
            let mut sim = network.discrete();
            let steps = t.ceil() as usize;
            let residual = sim.run_for(steps, |_, _| {})?;
            self.outcome(sim.view().into(), report(steps, residual, steps as f64))
        } else {
            let mut sim = network.continuous(options.integrator, options.dt)?;
            let residual = sim.advance_to(t)?;
            let steps = sim.steps();
            self.outcome(sim.view().into(), report(steps, residual, sim.time()))
        }
    }

    /// The outcome of a run that ended in `states` (shaped `[layers, rows, cols]`). Owned
    /// states of one layer become the outcome's state without a copy.
    fn outcome(
        &self,
        states: ndarray::CowArray<'_, f64, ndarray::IxDyn>,
        report: Report,
    ) -> Result<Outcome, TemplateError> {
        let states = states.into_dimensionality::<ndarray::Ix3>().map_err(|_| {
            cnn_core::CoreError::DimensionMismatch {
                what: "network state",
                expected: 3,
                found: 0,
            }
        })?;
        let f = self.output;
        let mut others: Vec<Array2<f64>> = states
            .outer_iter()
            .map(|s| s.mapv(|x| f.apply(x)))
            .collect();
        let output = others.remove(self.result);
        let state = if states.len_of(ndarray::Axis(0)) == 1 {
            states.into_owned().index_axis_move(ndarray::Axis(0), 0)
        } else {
            states.index_axis(ndarray::Axis(0), self.result).to_owned()
        };
        Ok(Outcome {
            output,
            state,
            others,
            result: self.result,
            steps: report.steps,
            time: report.time,
            report,
        })
    }
}

/// Where a run is, as [`Program::run_observed`] shows it after every step.
#[non_exhaustive]
pub struct Progress<'a> {
    /// Steps taken.
    pub steps: usize,
    /// The simulated time.
    pub time: f64,
    /// The last step's residual, `max |dx/dt|`.
    pub residual: f64,
    /// The states and the outputs, formed only when asked for.
    states: &'a dyn Fn() -> ndarray::ArrayD<f64>,
    outputs: &'a dyn Fn() -> ndarray::ArrayD<f64>,
    positive: &'a dyn Fn() -> Vec<u64>,
}

impl Progress<'_> {
    /// Every layer's state now, shaped `[layers, rows, cols]`: a copy, formed when asked for
    /// (the wavefront integrator brings its sleeping cells up to date for it).
    pub fn states(&self) -> ndarray::ArrayD<f64> {
        (self.states)()
    }

    /// Every layer's output now, shaped as [`Progress::states`]: what a progress line that
    /// counts changing pixels needs. The wavefront integrator copies it from the outputs its
    /// cells read, with no sleeping cell to bring up to date, so on a large image it costs a
    /// fraction of [`Progress::states`].
    pub fn outputs(&self) -> ndarray::ArrayD<f64> {
        (self.outputs)()
    }

    /// Where every layer's output is above 0 now (black), one bit a cell in the order of
    /// [`Progress::outputs`], 64 to a word (bit k of word w is cell 64 w + k): what a
    /// progress line that counts changing pixels needs, at 1 bit a cell instead of a copy of
    /// the outputs (8 bytes a cell, which on a large image set the run's peak memory).
    pub fn positive(&self) -> Vec<u64> {
        (self.positive)()
    }
}

impl std::fmt::Debug for Progress<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Progress")
            .field("steps", &self.steps)
            .field("time", &self.time)
            .field("residual", &self.residual)
            .finish_non_exhaustive()
    }
}

/// The largest time step [`Program::suggested_dt`] gives a program whose state chatters.
pub const CHATTER_DT: f64 = 0.02;

/// How long the output of a chattering program must hold ([`Program::until`]).
pub const CHATTER_WINDOW: f64 = 5.0;

/// The band of the output-stable rule ([`cnn_core::Stop::with_output_band`]): a cell's
/// output counts as changed when it has moved by more than 0.1 (a twentieth of the output
/// range) since it last changed. The chatter of a staircase template (MEDIAN at `dt` =
/// 0.1) stays inside it.
pub const OUTPUT_BAND: f64 = 0.1;

/// Whether an operand changes during a run (a state or an output, not an image).
fn is_dynamic(op: cnn_core::Operand) -> bool {
    !matches!(op, cnn_core::Operand::Input(_))
}

/// The steepest slope of a piecewise function (0 for a staircase).
fn steepest(f: &cnn_core::Piecewise<f64>) -> f64 {
    if f.interpolation() == cnn_core::Interpolation::Step {
        return 0.0;
    }
    let points: Vec<(f64, f64)> = f.points().collect();
    points
        .windows(2)
        .map(|w| ((w[1].1 - w[0].1) / (w[1].0 - w[0].0)).abs())
        .fold(0.0, f64::max)
}

/// The largest reach of any of `templates` along any axis, at least 1.
fn template_radius<'a>(templates: impl IntoIterator<Item = &'a CloningTemplate<f64>>) -> usize {
    use cnn_core::Template;
    templates
        .into_iter()
        .flat_map(|t| t.offsets().radius())
        .max()
        .unwrap_or(1)
        .max(1)
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Outcome {
    /// The output `y = f(x)` of the result layer.
    pub output: Array2<f64>,
    /// The final state of the result layer.
    pub state: Array2<f64>,
    /// The outputs of the other layers, in order (the result layer's is `output`, kept once;
    /// [`Outcome::layer`] reads any layer's).
    others: Vec<Array2<f64>>,
    /// The result layer.
    result: usize,
    /// Steps taken.
    pub steps: usize,
    /// Simulated time: `steps · dt` for fixed steps, the integrated time for Dormand–Prince,
    /// the number of steps in discrete time.
    pub time: f64,
    /// The settle report: the last residual, and which criterion ended the run.
    pub report: Report,
}

impl Outcome {
    /// The number of layers of the network that ran.
    pub fn layers(&self) -> usize {
        self.others.len() + 1
    }

    /// The output of layer `k` (0-based; the result layer's is [`Outcome::output`]), or
    /// `None` for a layer the network did not have.
    pub fn layer(&self, k: usize) -> Option<ArrayView2<'_, f64>> {
        match k.cmp(&self.result) {
            std::cmp::Ordering::Less => self.others.get(k),
            std::cmp::Ordering::Equal => Some(&self.output),
            std::cmp::Ordering::Greater => self.others.get(k - 1),
        }
        .map(|a| a.view())
    }

    /// Writes the output as a PNG: thresholded at 0 (black where `y > 0`) or in grays.
    ///
    /// # Errors
    /// [`ImageError::Io`] naming the file.
    #[cfg(feature = "image")]
    pub fn write_png(&self, path: &Path, mode: PixelMode) -> Result<(), ImageError> {
        write_png(path, self.output.view(), mode)
    }

    /// Writes the output in the format the path's extension names
    /// ([`crate::write_image`]).
    ///
    /// # Errors
    /// As for [`crate::write_image`].
    #[cfg(feature = "image")]
    pub fn write_image(&self, path: &Path, mode: PixelMode) -> Result<(), ImageError> {
        crate::write_image(path, self.output.view(), mode)
    }
}

/// A template as a square matrix of its weights, rows top to bottom.
fn matrix(t: &CloningTemplate<f64>) -> String {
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

fn operand(op: cnn_core::Operand, layer_names: bool) -> String {
    match op {
        cnn_core::Operand::State(m) if layer_names => format!("x{}", m + 1),
        cnn_core::Operand::Output(m) if layer_names => format!("y{}", m + 1),
        cnn_core::Operand::State(_) => "x".to_string(),
        cnn_core::Operand::Output(_) => "y".to_string(),
        cnn_core::Operand::Input(0) => "u".to_string(),
        cnn_core::Operand::Input(_) => "u2".to_string(),
    }
}

fn argument(a: cnn_core::Argument, layer_names: bool) -> String {
    match a {
        cnn_core::Argument::Value(q) => format!("{}_kl", operand(q, layer_names)),
        cnn_core::Argument::Difference { centre, neighbour } => format!(
            "{}_ij − {}_kl",
            operand(centre, layer_names),
            operand(neighbour, layer_names)
        ),
    }
}

fn function(f: &cnn_core::Piecewise<f64>) -> String {
    let points: Vec<String> = f.points().map(|(x, y)| format!("({x}, {y})")).collect();
    let kind = match f.interpolation() {
        cnn_core::Interpolation::Linear => "linear",
        cnn_core::Interpolation::Step => "step",
    };
    format!("{kind} through {}", points.join(" "))
}

fn initial(i: Initial) -> String {
    match i {
        Initial::Input => "the input image".to_string(),
        Initial::Constant(c) => format!("{c} everywhere"),
        Initial::Second => "the second image".to_string(),
    }
}

/// The program as a user checks it: A, B, z, x(0), the boundaries, the output function and
/// the time mode, and for each further layer or term its matrices and functions.
///
/// ```
/// let edge = cnn_templates::Recipe::lookup("EDGE")?.program()?;
/// let text = edge.to_string();
/// assert!(text.contains("z = -1") && text.contains("state boundary ZeroFlux"));
/// # Ok::<(), cnn_templates::TemplateError>(())
/// ```
impl std::fmt::Display for Program {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{}", self.name)?;
        let many = self.layers.len() > 1;
        for (k, l) in self.layers.iter().enumerate() {
            let indent = if many {
                writeln!(
                    f,
                    "  layer {}{}",
                    k + 1,
                    if k == self.result {
                        " (the result)"
                    } else {
                        ""
                    }
                )?;
                "    "
            } else {
                "  "
            };
            let from = |m: usize| {
                if many {
                    format!(" from layer {}", m + 1)
                } else {
                    String::new()
                }
            };
            if l.feedback.is_empty() && !many {
                writeln!(f, "{indent}A = 0")?;
            }
            for (m, a) in &l.feedback {
                writeln!(
                    f,
                    "{indent}A{} =\n{indent}  {}",
                    from(*m),
                    matrix(a).replace("\n    ", &format!("\n{indent}  "))
                )?;
            }
            if l.control.is_empty() && !many {
                writeln!(f, "{indent}B = 0")?;
            }
            for b in &l.control {
                writeln!(
                    f,
                    "{indent}B =\n{indent}  {}",
                    matrix(b).replace("\n    ", &format!("\n{indent}  "))
                )?;
            }
            for i in &l.interactions {
                let factor = i
                    .factor()
                    .map(|m| format!(" · ({})", argument(m, many)))
                    .unwrap_or_default();
                writeln!(
                    f,
                    "{indent}Σ f(arg){factor}, arg = {}:",
                    argument(i.argument(), many)
                )?;
                for (o, func) in i.taps() {
                    writeln!(f, "{indent}  at {o:?}: {}", function(func))?;
                }
            }
            for (m, a, tau) in &l.delayed {
                writeln!(
                    f,
                    "{indent}A(t − {tau}){} =\n{indent}  {}",
                    from(*m),
                    matrix(a).replace("\n    ", &format!("\n{indent}  "))
                )?;
            }
            writeln!(f, "{indent}z = {}", l.z)?;
            if let Some(map) = l.bias_map {
                writeln!(f, "{indent}bias map = the {map:?} image")?;
            }
            if let Some(map) = l.fixed {
                writeln!(f, "{indent}fixed where the {map:?} image is black")?;
            }
            writeln!(f, "{indent}x(0) = {}", initial(l.initial))?;
        }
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
