//! Chua–Yang networks, single- and multi-layer, in continuous and discrete time: the network
//! and its evaluation here, the builder in `builder`, nonlinear and delayed terms laid out on
//! the halos in `terms`, the integrators in `integrate`.

mod banded;
mod biases;
mod builder;
mod integrate;
mod terms;
mod uncoupled;
mod update;
mod wavefront;

pub use builder::NetworkBuilder;
pub use integrate::{Continuous, Discrete, Integrator};
pub use uncoupled::Uncoupled;
pub use wavefront::Wavefront;

use crate::boundary::{Boundaries, Boundary};
use crate::cell::Real;
use crate::error::CoreError;
use crate::execution::{Execution, for_each_row, for_each_row_pair, max_residual};
use crate::grid::Halo;
use crate::kernel::{Kernel, TapWeight};
use crate::output::Output;
use crate::semiring::SumProduct;
use crate::template::CloningTemplate;
use crate::window::RowWindow;
use ndarray::{Array, ArrayView, Dimension};
use terms::{Compiled, DelayLine, Sources};

/// A feedback link: layer `to` reads `f(x_from)` through a compiled template.
#[derive(Debug, Clone)]
pub(crate) struct Link<T> {
    pub(crate) from: usize,
    pub(crate) kernel: Kernel<T>,
    taps: Vec<isize>,
}

impl<T: Real> Link<T> {
    /// `acc += A ⊛ halo` over the row that `rows` locates, whose first lattice cell is
    /// `first`.
    #[inline(always)]
    fn accumulate(&self, rows: Rows<'_, T>, first: usize, acc: &mut [T]) {
        let window = self.window(rows, first, acc.len());
        self.kernel.accumulate_row::<SumProduct>(acc, &window);
    }

    /// `acc = from + A ⊛ halo` over the row that `rows` locates, whose first lattice cell is
    /// `first`: [`Link::accumulate`] starting from `from`.
    #[inline(always)]
    fn accumulate_from(&self, rows: Rows<'_, T>, first: usize, from: &[T], acc: &mut [T]) {
        let window = self.window(rows, first, acc.len());
        self.kernel
            .accumulate_row_from::<SumProduct>(acc, from, &window);
    }

    /// Whether the link reads only the cell itself: one tap, at the centre, with one weight
    /// or a weight per cell.
    fn pointwise(&self) -> bool {
        matches!(
            self.kernel.weights.as_slice(),
            [TapWeight::Scalar(_) | TapWeight::Map(_)]
        ) && self
            .kernel
            .offsets
            .iter()
            .all(|o| o.iter().all(|&d| d == 0))
    }

    /// `acc = from + w·y` (`acc += w·y` without `from`) over the cells from lattice cell
    /// `first` on, for a [`Link::pointwise`] link, `y` being the outputs it reads at those
    /// cells: the row kernel itself, reading its one tap (offset 0) from `y`.
    #[inline(always)]
    fn pointwise_into(
        &self,
        y: &[T],
        shape: &[usize],
        first: usize,
        from: Option<&[T]>,
        acc: &mut [T],
    ) {
        let rows = Rows {
            data: y,
            base: 0,
            shape,
        };
        match from {
            Some(from) => self.accumulate_from(rows, first, from, acc),
            None => self.accumulate(rows, first, acc),
        }
    }

    #[inline(always)]
    fn window<'a>(&'a self, rows: Rows<'a, T>, first: usize, len: usize) -> RowWindow<'a, T> {
        RowWindow {
            halo: rows.data,
            taps: &self.taps,
            base: rows.base,
            first_cell: first,
            len,
            shape: rows.shape,
        }
    }
}

/// Where a row pass reads one lattice row of a layer's outputs: a buffer laid out as that
/// layer's halo (the whole halo, or a band of its axis-0 slabs), and the padded index of the
/// row's first cell in it.
#[derive(Clone, Copy)]
struct Rows<'a, T> {
    data: &'a [T],
    base: usize,
    /// The lattice's shape.
    shape: &'a [usize],
}

impl<'a, T> Rows<'a, T> {
    /// Lattice row `row` of the whole halo.
    #[inline(always)]
    fn of(halo: &'a Halo<T>, row: usize) -> Self {
        Rows {
            data: &halo.data,
            base: halo.geom.row_base(row),
            shape: &halo.geom.shape,
        }
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Layer<T> {
    pub(crate) links: Vec<Link<T>>,
    /// Nonlinear interactions that read a state or an output (those that read only inputs
    /// are folded into the bias when the network is built).
    interactions: Vec<Compiled<T>>,
    /// Whether the layer has nonlinear or delayed terms: no energy function covers it.
    pub(crate) nonlinear: bool,
    pub(crate) bias: Vec<T>,
    pub(crate) output: Output,
    pub(crate) boundary: Boundary<T>,
    pub(crate) fixed: Option<Vec<bool>>,
    pub(crate) initial: Vec<T>,
}

/// Where [`Network::evaluate_then`] reads the state it evaluates.
#[derive(Debug, Clone, Copy)]
enum State<'a, T> {
    /// A buffer of its own.
    Apart(&'a [T]),
    /// The pass's side buffer.
    Side,
}

/// Whether an evaluation returns `dx/dt` or the next discrete state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Continuous,
    Discrete,
}

/// A (multi-layer) Chua–Yang CNN. Layer k obeys
///
/// `dx_k/dt = −x_k + Σ_m A_km ⊛ f_m(x_m) + w_k` (continuous time, the paper's eq. 1), or
/// `x_k(t+1) = Σ_m A_km ⊛ f_m(x_m) + w_k` (discrete time, the paper's eq. 2),
///
/// where `w_k = Σ B_k ⊛ u + z_k` is the layer's bias map, computed once. Cells in a layer's
/// fixed-state mask never change. Build one with [`NetworkBuilder`] or [`ChuaYang::network`],
/// then step it with [`Network::continuous`] or [`Network::discrete`].
#[derive(Debug, Clone)]
pub struct Network<T, D> {
    pub(crate) dim: D,
    n: usize,
    pub(crate) layers: Vec<Layer<T>>,
    /// The outputs of each layer, as the linear links and the interactions read them.
    halos: Vec<Halo<T>>,
    /// The states of the layers an interaction reads.
    state_halos: Vec<(usize, Halo<T>)>,
    /// The static images of the interactions.
    inputs: Vec<Halo<T>>,
    delays: Vec<DelayLine<T>>,
    exec: Execution,
}

impl<T: Real, D: Dimension> Network<T, D> {
    /// The number of layers.
    pub fn layers(&self) -> usize {
        self.layers.len()
    }

    /// `out = dx/dt` (continuous) or `x(t+1)` (discrete) for the state `x` at time `time`
    /// (which only delayed links read), all layers.
    fn evaluate(&mut self, x: &[T], out: &mut [T], mode: Mode, time: f64) {
        self.fill(x, time);
        let (n, exec) = (self.n, self.exec);
        let net = &*self;
        for k in 0..net.layers.len() {
            let xk = &x[k * n..(k + 1) * n];
            let cols = net.halos[k].geom.cols;
            for_each_row(
                exec,
                &mut out[k * n..(k + 1) * n],
                cols,
                #[inline(always)]
                |row, acc| {
                    let first = row * cols;
                    net.row(k, row, &xk[first..first + cols], acc, mode);
                    0.0
                },
            );
        }
    }

    /// `out = dx/dt` at the state `state` and time `time`, and in the same pass over each row
    /// `then(first, dx/dt, side)`, where `first` is the row's first position in `out` and
    /// `side` the same row of `side`; returns the largest value `then` returns. With
    /// [`State::Side`] the state is `side` itself, each row read before `then` writes it:
    /// an integrator's stage update or its final one, fused into the evaluation so that the
    /// rows are not read again in a pass of their own. `then` may also rewrite the row of
    /// `dx/dt` (the stage-by-stage RK4 keeps its running sum of the slopes there).
    fn evaluate_then(
        &mut self,
        state: State<'_, T>,
        out: &mut [T],
        side: &mut [T],
        time: f64,
        then: impl Fn(usize, &mut [T], &mut [T]) -> f64 + Sync + Send,
    ) -> f64 {
        match state {
            State::Apart(x) => self.fill(x, time),
            State::Side => self.fill(side, time),
        }
        let (n, exec) = (self.n, self.exec);
        let net = &*self;
        let mut residual = 0.0;
        for k in 0..net.layers.len() {
            let cols = net.halos[k].geom.cols;
            let r = for_each_row_pair(
                exec,
                &mut out[k * n..(k + 1) * n],
                &mut side[k * n..(k + 1) * n],
                cols,
                #[inline(always)]
                |row, acc, side_row| {
                    let first = row * cols;
                    match state {
                        State::Apart(x) => {
                            let at = k * n + first;
                            net.row(k, row, &x[at..at + cols], acc, Mode::Continuous);
                        }
                        State::Side => net.row(k, row, side_row, acc, Mode::Continuous),
                    }
                    then(k * n + first, acc, side_row)
                },
            );
            residual = max_residual(residual, r);
        }
        residual
    }

    /// Fills the halos that a row pass reads from the state `x` at time `time`.
    fn fill(&mut self, x: &[T], time: f64) {
        let (n, exec) = (self.n, self.exec);
        for (m, halo) in self.halos.iter_mut().enumerate() {
            let output = self.layers[m].output;
            halo.fill_from(
                &x[m * n..(m + 1) * n],
                #[inline(always)]
                |v, out| output.apply_slice(v, out),
                exec,
            );
        }
        for (m, halo) in &mut self.state_halos {
            let m = *m;
            halo.fill_from(
                &x[m * n..(m + 1) * n],
                #[inline(always)]
                |v, out| out.copy_from_slice(v),
                exec,
            );
        }
        for line in &mut self.delays {
            line.fill(time, exec);
        }
    }

    /// Row `row` of layer `k` into `acc`: `dx/dt` (continuous) or the next state
    /// (discrete), `xr` being the row's state. The halos must have been filled.
    #[inline(always)]
    fn row(&self, k: usize, row: usize, xr: &[T], acc: &mut [T], mode: Mode) {
        let halos = &self.halos;
        self.row_in(k, row, xr, acc, mode, |m| Rows::of(&halos[m], row));
    }

    /// [`Network::row`] reading each layer `m`'s outputs where `outputs(m)` locates the row:
    /// the network's halos, or a band of them. Nonlinear and delayed terms read the
    /// network's own halos (the banded step never runs a network that has them).
    #[inline(always)]
    fn row_in<'a>(
        &'a self,
        k: usize,
        row: usize,
        xr: &[T],
        acc: &mut [T],
        mode: Mode,
        outputs: impl Fn(usize) -> Rows<'a, T>,
    ) {
        let layer = &self.layers[k];
        let cols = acc.len();
        let first = row * cols;
        // The bias, then every link: the first link reads the bias as its starting value.
        let bias = &layer.bias[first..first + cols];
        let mut links = layer.links.iter();
        match links.next() {
            Some(link) => link.accumulate_from(outputs(link.from), first, bias, acc),
            None => acc.copy_from_slice(bias),
        }
        for link in links {
            link.accumulate(outputs(link.from), first, acc);
        }
        if !layer.interactions.is_empty() {
            let sources = Sources {
                outputs: &self.halos,
                states: &self.state_halos,
                inputs: &self.inputs,
            };
            for interaction in &layer.interactions {
                interaction.accumulate(&sources, row, acc);
            }
        }
        for line in self.delays.iter().filter(|l| l.to == k) {
            line.link.accumulate(Rows::of(&line.halo, row), first, acc);
        }
        let fixed = layer.fixed.as_deref().map(|f| &f[first..first + cols]);
        settle(acc, xr, fixed, mode);
    }

    /// Records the outputs at `time` for the delayed links (after every step, and at the
    /// start, where they stand for all earlier times).
    fn record(&mut self, time: f64, x: &[T]) {
        let n = self.n;
        for line in &mut self.delays {
            let from = line.link.from;
            let output = self.layers[from].output;
            // Drop the records no later stage reads (it needs the last one at or before
            // `time − delay`), and reuse the buffer of the last one dropped.
            let mut buffer = Vec::new();
            while line.history.len() >= 2 && line.history[1].0 <= time - line.delay {
                if let Some((_, old)) = line.history.pop_front() {
                    buffer = old;
                }
            }
            buffer.resize(n, T::zero());
            output.apply_slice(&x[from * n..(from + 1) * n], &mut buffer);
            line.history.push_back((time, buffer));
        }
    }

    pub(crate) fn shape(&self) -> &[usize] {
        self.dim.slice()
    }

    /// The shape of every layer's states together, `[layers, lattice…]`.
    fn layers_shape(&self) -> Vec<usize> {
        let mut shape = vec![self.layers.len()];
        shape.extend_from_slice(self.dim.slice());
        shape
    }

    /// All layers of `x`, shaped `[layers, lattice…]`.
    fn all_layers<'a>(&self, x: &'a [T]) -> ndarray::ArrayViewD<'a, T> {
        crate::grid::view_of(self.layers_shape(), x)
    }

    fn layer_view<'a>(&self, x: &'a [T], layer: usize) -> Option<ArrayView<'a, T, D>> {
        let slice = x.get(layer * self.n..(layer + 1) * self.n)?;
        ArrayView::from_shape(self.dim.clone(), slice).ok()
    }
}
/// The end of a row's sums `a` over cells whose states are `xr`: `dx/dt = sum − x`
/// (continuous) or the next state `sum` (discrete), a fixed cell's `dx/dt` 0 and its next
/// state its own.
#[inline(always)]
fn settle<T: Real>(a: &mut [T], xr: &[T], fixed: Option<&[bool]>, mode: Mode) {
    if mode == Mode::Continuous {
        for (a, &xv) in a.iter_mut().zip(xr) {
            *a = *a - xv;
        }
    }
    if let Some(fixed) = fixed {
        for ((a, &xv), &f) in a.iter_mut().zip(xr).zip(fixed) {
            if f {
                *a = if mode == Mode::Continuous {
                    T::zero()
                } else {
                    xv
                };
            }
        }
    }
}

/// A single-layer Chua–Yang template: feedback A, control B and bias z.
#[derive(Debug, Clone, PartialEq)]
pub struct ChuaYang<T> {
    /// The feedback template A.
    pub a: CloningTemplate<T>,
    /// The control template B.
    pub b: CloningTemplate<T>,
    /// The bias (current) z.
    pub z: T,
}

impl<T: Real> ChuaYang<T> {
    /// The single-layer network of this template with input `u` and initial state `initial`.
    ///
    /// # Errors
    /// Shape, template and boundary errors.
    pub fn network<D: Dimension>(
        &self,
        u: ArrayView<'_, T, D>,
        initial: Array<T, D>,
        boundaries: Boundaries<T>,
        output: Output,
        exec: Execution,
    ) -> Result<Network<T, D>, CoreError> {
        // The lattice is the input's: a wrong-shaped initial state is then named as such.
        let mut builder = NetworkBuilder::new(u.raw_dim(), exec)?;
        let layer = builder.layer(initial, output, boundaries.state)?;
        builder
            .feedback(layer, layer, &self.a)?
            .control(layer, &self.b, u, boundaries.input)?
            .bias(layer, self.z)?;
        builder.build()
    }
}
