//! Stepping a network: the integrators of continuous time, and discrete time.

use super::banded::Bands;
use super::update::{Rk4, update_row};
use super::{Layer, Mode, Network, State};
use crate::cell::{Real, real};
use crate::error::CoreError;
use crate::execution::{Execution, for_each_row, max_residual};
use crate::run::Stepper;
use ndarray::{Array, ArrayView, Dimension};

/// Every layer's initial state in layer order, taken from the layers so that the network
/// keeps no copy: a single layer's without a copy, several copied in turn, each layer's freed
/// once it is read.
fn take_initial<T: Real>(layers: &mut [Layer<T>]) -> Vec<T> {
    if let [layer] = layers {
        return std::mem::take(&mut layer.initial);
    }
    let mut x = Vec::with_capacity(layers.iter().map(|l| l.initial.len()).sum());
    for layer in layers {
        x.extend_from_slice(&std::mem::take(&mut layer.initial));
    }
    x
}

/// The states `x` of every layer of `net`, shaped `[layers, lattice…]`.
fn shaped_states<T: Real, D: Dimension>(net: &Network<T, D>, x: Vec<T>) -> ndarray::ArrayD<T> {
    ndarray::ArrayD::from_shape_vec(net.layers_shape(), x)
        .unwrap_or_else(|_| unreachable!("one value a cell of each layer"))
}

impl<T: Real, D: Dimension> Network<T, D> {
    /// A continuous-time simulator integrating with `integrator` and step `dt`.
    ///
    /// # Errors
    /// [`CoreError::InvalidTimeStep`] when `dt` is not finite and positive.
    pub fn continuous(
        self,
        integrator: Integrator,
        dt: f64,
    ) -> Result<Continuous<T, D>, CoreError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CoreError::InvalidTimeStep { dt });
        }
        let mut net = self;
        let x = take_initial(&mut net.layers);
        let len = x.len();
        // RK4 runs blocked across its stages where it can (`banded`), without whole-lattice
        // slopes.
        let bands = match integrator {
            Integrator::Rk4 => Bands::plan(&net, None),
            _ => None,
        };
        let stages = match integrator {
            Integrator::Euler => 1,
            Integrator::Rk4 if bands.is_some() => 0,
            // The running sum of the slopes and the slope of the stage ([`Continuous::rk4_stages`]).
            Integrator::Rk4 => 2,
            Integrator::Dopri5 => 7,
        };
        Ok(Continuous {
            net,
            x,
            k: (0..stages).map(|_| vec![T::zero(); len]).collect(),
            tmp: if integrator == Integrator::Euler {
                Vec::new()
            } else {
                vec![T::zero(); len]
            },
            bands,
            integrator,
            dt: real(dt),
            dt_f64: dt,
            steps: 0,
            time: 0.0,
            tolerance: 1e-6,
            max_step: dt.max(1.0),
            failed: false,
            fsal: false,
            coefficients: Vec::with_capacity(DP_A.iter().map(|row| row.len()).sum()),
        })
    }

    /// A discrete-time simulator (DT-CNN).
    pub fn discrete(self) -> Discrete<T, D> {
        let mut net = self;
        let x = take_initial(&mut net.layers);
        let next = x.clone();
        Discrete {
            net,
            x,
            next,
            steps: 0,
        }
    }
}

/// An integrator for continuous time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Integrator {
    /// Forward Euler: first order, one evaluation per step.
    Euler,
    /// The classical fourth-order Runge–Kutta method: four evaluations per step.
    ///
    /// Where a network's every term is linear (no nonlinear interaction, no delayed link),
    /// a step takes all four stages of a band of rows at a time, in cache, rather than four
    /// passes over the lattice, and allocates no whole-lattice slopes: where every feedback
    /// template is centre-only, runs of cells; for one such layer, each cell in registers.
    /// The states are the same bit for bit as stage by stage.
    #[default]
    Rk4,
    /// Adaptive Dormand–Prince 5(4) (J. R. Dormand and P. J. Prince, 1980): fifth order, six
    /// new evaluations per attempted step (the last of an accepted step is the first of the
    /// next), with the step size chosen so that the local error estimate of every cell stays
    /// within `tolerance · (1 + |x|)` (see [`Continuous::with_tolerance`]; 10⁻⁶ by default).
    /// The `dt` given to [`Network::continuous`] is the first step tried; no step is longer
    /// than [`Continuous::with_max_step`] (1 by default).
    ///
    /// The two tolerances bound different things. The integration tolerance bounds each
    /// step's local error. The residual a step reports is `max |dx/dt|` at the state it
    /// returns (the derivative its last stage evaluated), so a [`crate::Stop`] tolerance bounds
    /// the derivative of the state a run ends on, whatever the step size. Near a stable
    /// equilibrium whose cells relax at rate λ (1 for an uncoupled cell), the distance to it is
    /// about that residual divided by λ. A step size that falls below 10⁻¹² · (1 + |t|) without
    /// meeting the tolerance ends a run with [`crate::RunError::StepSize`].
    Dopri5,
}

/// The Dormand–Prince 5(4) tableau: nodes, stage weights, and the fifth- and fourth-order
/// weights.
const DP_A: [&[f64]; 6] = [
    &[1.0 / 5.0],
    &[3.0 / 40.0, 9.0 / 40.0],
    &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
    &[
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
    ],
    &[
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
    ],
    &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// The Dormand–Prince nodes of stages 2–7: the time of each stage's evaluation.
const DP_C: [f64; 6] = [1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const DP_B4: [f64; 7] = [
    5179.0 / 57600.0,
    0.0,
    7571.0 / 16695.0,
    393.0 / 640.0,
    -92097.0 / 339200.0,
    187.0 / 2100.0,
    1.0 / 40.0,
];

/// A network integrated in continuous time. Its buffers are allocated once, here, and reused
/// by every step.
#[derive(Debug, Clone)]
pub struct Continuous<T, D> {
    net: Network<T, D>,
    x: Vec<T>,
    k: Vec<Vec<T>>,
    tmp: Vec<T>,
    /// The banded RK4 step, where it runs (then `k` is empty and `tmp` takes the new state).
    bands: Option<Bands<T>>,
    integrator: Integrator,
    dt: T,
    dt_f64: f64,
    steps: usize,
    /// Simulated time (adaptive steps).
    time: f64,
    tolerance: f64,
    /// The largest adaptive step.
    max_step: f64,
    /// Set when an adaptive step could not meet the tolerance.
    failed: bool,
    /// Whether `k[0]` holds the derivative at `x` (first-same-as-last).
    fsal: bool,
    /// The Dormand–Prince coefficients `h·a_ij` of the step being attempted, row after row.
    coefficients: Vec<T>,
}

impl<T: Real, D: Dimension> Continuous<T, D> {
    /// The state of one layer, or `None` if there is no such layer.
    pub fn state(&self, layer: usize) -> Option<ArrayView<'_, T, D>> {
        self.net.layer_view(&self.x, layer)
    }

    /// The states of every layer, shaped `[layers, lattice…]` as [`Stepper::view`] shows
    /// them, taking the simulator: the array is its own state buffer, with no copy.
    pub fn into_states(self) -> ndarray::ArrayD<T> {
        shaped_states(&self.net, self.x)
    }

    /// The output `y = f(x)` of one layer.
    pub fn output(&self, layer: usize) -> Option<Array<T, D>> {
        let f = self.net.layers.get(layer)?.output;
        Some(self.state(layer)?.mapv(|v| f.apply(v)))
    }

    /// The simulated time, `steps · dt`.
    pub fn time(&self) -> f64 {
        match self.integrator {
            Integrator::Dopri5 => self.time,
            _ => self.steps as f64 * self.dt_f64,
        }
    }

    /// The error tolerance of [`Integrator::Dopri5`] (ignored by the fixed-step integrators).
    ///
    /// # Errors
    /// [`CoreError::InvalidTolerance`] unless it is finite and positive.
    pub fn with_tolerance(mut self, tolerance: f64) -> Result<Self, CoreError> {
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(CoreError::InvalidTolerance {
                what: "integration tolerance",
                value: tolerance,
                rule: "finite and > 0",
            });
        }
        self.tolerance = tolerance;
        Ok(self)
    }

    /// The largest step [`Integrator::Dopri5`] may take (by default 1, the cells' time
    /// constant, or the first step if that is larger). Without a bound the step grows as the
    /// state settles until it reaches the edge of the method's stability region.
    ///
    /// # Errors
    /// [`CoreError::InvalidTolerance`] naming `max_step` unless it is finite and positive.
    pub fn with_max_step(mut self, max_step: f64) -> Result<Self, CoreError> {
        if !(max_step.is_finite() && max_step > 0.0) {
            return Err(CoreError::InvalidTolerance {
                what: "max_step",
                value: max_step,
                rule: "finite and > 0",
            });
        }
        self.max_step = max_step;
        self.dt_f64 = self.dt_f64.min(max_step);
        self.dt = real(self.dt_f64);
        Ok(self)
    }

    /// Steps until the simulated time reaches `t_end` (the last adaptive step is shortened to
    /// land on it; fixed steps stop at the first time ≥ `t_end`). Returns the largest residual.
    ///
    /// # Errors
    /// [`crate::RunError::Diverged`] when the state becomes NaN or infinite, or
    /// [`crate::RunError::Setting`] for a `t_end` that is not finite.
    pub fn advance_to(&mut self, t_end: f64) -> Result<f64, crate::RunError> {
        if !t_end.is_finite() {
            return Err(crate::RunError::Setting(CoreError::NonFiniteSetting {
                what: "t_end of advance_to",
                value: t_end,
            }));
        }
        let mut worst: f64 = 0.0;
        while self.time() < t_end - 1e-12 * t_end.abs().max(1.0) {
            if self.integrator == Integrator::Dopri5 && self.time + self.dt_f64 > t_end {
                self.dt_f64 = t_end - self.time;
                self.dt = real(self.dt_f64);
            }
            let r = self.step();
            if !r.is_finite() {
                return Err(crate::StepperExt::divergence(self));
            }
            worst = worst.max(r);
        }
        Ok(worst)
    }

    /// The time step (for [`Integrator::Dopri5`], the step the next attempt will try).
    pub fn dt(&self) -> f64 {
        self.dt_f64
    }

    /// The network.
    pub fn network(&self) -> &Network<T, D> {
        &self.net
    }
}

#[cfg(test)]
impl<T: Real, D: Dimension> Continuous<T, D> {
    /// The same simulator with the stage-by-stage RK4 step (the banded step's twin).
    pub(crate) fn unbanded(mut self) -> Self {
        if self.bands.take().is_some() {
            self.k = (0..2).map(|_| vec![T::zero(); self.x.len()]).collect();
        }
        self
    }

    /// The same simulator with the banded RK4 step cut into bands of `band` slabs, or
    /// `None` where the banded step does not run.
    pub(crate) fn banded(mut self, band: usize) -> Option<Self> {
        self.bands = Some(Bands::plan(&self.net, Some(band))?);
        Some(self)
    }

    /// Whether the RK4 step runs banded.
    pub(crate) fn is_banded(&self) -> bool {
        self.bands.is_some()
    }
}

/// A stage's update `tr = x + h·k` of the row whose first position is `first`, for
/// [`Network::evaluate_then`].
fn stage_row<T: Real>(
    x: &[T],
    h: T,
) -> impl Fn(usize, &mut [T], &mut [T]) -> f64 + Sync + Send + '_ {
    #[inline(always)]
    move |first, k, tr| {
        Rk4::stage_input(tr, &x[first..], k, h);
        0.0
    }
}

/// [`stage_row`], then the running sum of the slopes one stage on: the row of `k` becomes
/// `sum + 2·k` ([`Rk4::accumulate`]).
fn summing_stage_row<'a, T: Real>(
    x: &'a [T],
    sum: &'a [T],
    h: T,
    rk4: Rk4<T>,
) -> impl Fn(usize, &mut [T], &mut [T]) -> f64 + Sync + Send + 'a {
    let stage = stage_row(x, h);
    #[inline(always)]
    move |first, k, tr| {
        stage(first, k, tr);
        rk4.accumulate(k, &sum[first..]);
        0.0
    }
}

impl<T: Real, D: Dimension> Stepper for Continuous<T, D> {
    type Cell = T;

    fn step(&mut self) -> f64 {
        let dt = self.dt;
        let cols = *self.net.shape().last().unwrap_or(&1);
        let inv_dt = 1.0 / dt.to_f64();
        let residual = match self.integrator {
            Integrator::Euler => {
                let t = self.time();
                // x ← x + dt·k in the pass that evaluates k, each row after its k.
                let largest = self.net.evaluate_then(
                    State::Side,
                    &mut self.k[0],
                    &mut self.x,
                    t,
                    #[inline(always)]
                    |_, k, xr| {
                        update_row(xr, |o, chunk| {
                            for (x, &k) in chunk.iter_mut().zip(&k[o..]) {
                                *x = *x + dt * k;
                            }
                        })
                    },
                );
                largest * inv_dt
            }
            Integrator::Rk4 => match &mut self.bands {
                Some(bands) => {
                    let largest = bands.step(&self.net, &self.x, &mut self.tmp, dt);
                    std::mem::swap(&mut self.x, &mut self.tmp);
                    largest * inv_dt
                }
                None => self.rk4_stages() * inv_dt,
            },
            Integrator::Dopri5 => {
                let residual = self.dopri_step(cols);
                if !self.failed {
                    self.net.record(self.time, &self.x);
                }
                return residual;
            }
        };
        self.steps += 1;
        let t = self.time();
        self.net.record(t, &self.x);
        residual
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn time(&self) -> f64 {
        Continuous::time(self)
    }

    fn view(&self) -> ndarray::ArrayViewD<'_, T> {
        self.net.all_layers(&self.x)
    }

    fn failure(&self) -> Option<crate::RunError> {
        self.failed.then(|| crate::RunError::StepSize {
            step: self.steps + 1,
            time: self.time,
            dt: self.dt_f64,
            tolerance: self.tolerance,
        })
    }
}

impl<T: Real, D: Dimension> Continuous<T, D> {
    /// The RK4 step stage by stage over the whole lattice (where the banded step does not
    /// run); returns the largest change of a cell.
    ///
    /// It keeps two lattices of slopes, not four: the running sum `k1 + 2k2 + 2k3` is formed
    /// in the passes that evaluate k2 and k3, in the order [`Rk4::combine`] adds them, so the
    /// new state is the four-slope update's bit for bit.
    fn rk4_stages(&mut self) -> f64 {
        let t = self.time();
        let t_half = t + 0.5 * self.dt_f64;
        let t_end = t + self.dt_f64;
        let rk4 = Rk4::new(self.dt);
        let [a, b] = &mut self.k[..] else {
            unreachable!("the stage-by-stage RK4 keeps two lattices of slopes")
        };
        let (x, tmp, net) = (&mut self.x, &mut self.tmp, &mut self.net);
        // Each stage's state `x + h·k` is written in the pass that evaluates k, and the
        // final update in the pass of k4: five passes over the rows, not nine.
        net.evaluate_then(State::Apart(x), a, tmp, t, stage_row(x, rk4.step(0)));
        // k2 into `b`, then `b = k1 + 2·k2` once the stage's state is written.
        let h = rk4.step(1);
        net.evaluate_then(State::Side, b, tmp, t_half, summing_stage_row(x, a, h, rk4));
        // k3 into `a`, then `a = (k1 + 2·k2) + 2·k3`.
        let h = rk4.step(2);
        net.evaluate_then(State::Side, a, tmp, t_half, summing_stage_row(x, b, h, rk4));
        let sum = &*a;
        net.evaluate_then(
            State::Apart(tmp),
            b,
            x,
            t_end,
            #[inline(always)]
            |first, k4, xr| {
                update_row(xr, |o, chunk| {
                    let cells = first + o..first + o + chunk.len();
                    rk4.finish_into(chunk, &sum[cells], &k4[o..o + chunk.len()]);
                })
            },
        )
    }

    /// One accepted Dormand–Prince step (retrying with smaller steps as the error estimate
    /// demands); returns `max |dx/dt|` at the accepted state, NaN if the state diverged or no
    /// step down to the smallest allowed met the tolerance (then `failed` is set).
    fn dopri_step(&mut self, cols: usize) -> f64 {
        let exec = self.net.exec;
        self.failed = false;
        if !self.fsal {
            self.net
                .evaluate(&self.x, &mut self.k[0], Mode::Continuous, self.time);
            self.fsal = true;
        }
        for _attempt in 0..64 {
            let h = self.dt_f64;
            let ht: T = real(h);
            // Row i of the tableau, times h, at `coefficients[i(i+1)/2..][..i+1]`.
            self.coefficients.clear();
            for row in DP_A {
                self.coefficients
                    .extend(row.iter().map(|&a| ht * real::<T>(a)));
            }
            let coefficients = &self.coefficients[..];
            let row_of = |i: usize| &coefficients[i * (i + 1) / 2..][..i + 1];
            let (x, tmp, k, net) = (&self.x, &mut self.tmp, &mut self.k, &mut self.net);
            // Stages 2–7: k_{i+1} = F(tmp), where tmp = x + h Σ_{j ≤ i} a_ij k_j is written,
            // for the next stage, in the pass that evaluates the stage before (the first
            // in a pass of its own); stage 7's input is the fifth-order solution, and the
            // pass that evaluates it also takes the error of the embedded fourth-order
            // solution, scaled per cell.
            combine(exec, tmp, x, &k[..1], row_of(0), cols);
            let tol = self.tolerance;
            // The error weights b5_s − b4_s of the seven stages (b5_7 = 0).
            let weights: [T; 7] = std::array::from_fn(|s| {
                real::<T>(DP_A[5].get(s).copied().unwrap_or(0.0) - DP_B4[s])
            });
            let mut error = 0.0;
            for i in 0..6 {
                let t = self.time + DP_C[i] * h;
                let (done, rest) = k.split_at_mut(i + 1);
                let done = &*done;
                if i < 5 {
                    let c = row_of(i + 1);
                    net.evaluate_then(
                        State::Side,
                        &mut rest[0],
                        tmp,
                        t,
                        #[inline(always)]
                        |first, fresh, tr| {
                            stage_input(tr, first, x, done, c, Some((&*fresh, c[i + 1])));
                            0.0
                        },
                    );
                } else {
                    error = net.evaluate_then(
                        State::Side,
                        &mut rest[0],
                        tmp,
                        t,
                        #[inline(always)]
                        |first, fresh, tr| {
                            let mut worst = 0.0f64;
                            let mut e = [T::zero(); DP_CHUNK];
                            for (n, chunk) in tr.chunks(DP_CHUNK).enumerate() {
                                let (o, m) = (n * DP_CHUNK, chunk.len());
                                let (at, e) = (first + o, &mut e[..m]);
                                e.fill(T::zero());
                                for (ks, &w) in done.iter().zip(&weights) {
                                    for (e, &v) in e.iter_mut().zip(&ks[at..at + m]) {
                                        *e = *e + w * v;
                                    }
                                }
                                for (e, &v) in e.iter_mut().zip(&fresh[o..o + m]) {
                                    *e = *e + weights[6] * v;
                                }
                                for ((&e, &xv), &candidate) in
                                    e.iter().zip(&x[at..at + m]).zip(chunk)
                                {
                                    let size = crate::Cell::to_f64(xv.abs())
                                        .max(crate::Cell::to_f64(candidate.abs()));
                                    let scale = tol * (1.0 + size);
                                    let r = crate::Cell::to_f64((e * ht).abs()) / scale;
                                    worst = max_residual(worst, r);
                                }
                            }
                            worst
                        },
                    );
                }
            }
            // An infinite estimate of a finite candidate only means a tolerance too small to
            // measure against: reject the step. A non-finite candidate is divergence.
            let error = if error.is_finite() || error.is_nan() {
                error
            } else if self.tmp.iter().all(|v| crate::Cell::is_finite(*v)) {
                f64::MAX
            } else {
                error
            };
            if !error.is_finite() {
                self.x.copy_from_slice(&self.tmp);
                return f64::NAN;
            }
            let factor = if error == 0.0 {
                5.0
            } else {
                (0.9 * error.powf(-0.2)).clamp(0.2, 5.0)
            };
            if error <= 1.0 {
                std::mem::swap(&mut self.x, &mut self.tmp);
                self.k.swap(0, 6);
                self.time += h;
                self.steps += 1;
                self.dt_f64 = (h * factor).min(self.max_step);
                self.dt = real(self.dt_f64);
                // The residual of the state returned: max |dx/dt| there, which the last stage
                // evaluated (first same as last), not the step's mean slope, which shrinks as
                // the step grows.
                return self.k[0]
                    .iter()
                    .fold(0.0, |m, &d| max_residual(m, crate::Cell::to_f64(d.abs())));
            }
            if h <= MIN_STEP * (1.0 + self.time.abs()) {
                break;
            }
            self.dt_f64 = h * factor;
            self.dt = real(self.dt_f64);
        }
        self.failed = true;
        f64::NAN
    }
}

/// The smallest adaptive step, relative to `1 + |t|`, before a step counts as failed.
const MIN_STEP: f64 = 1e-12;

/// `tmp = x + Σ_j c_j k_j`, the terms added in order.
fn combine<T: Real>(exec: Execution, tmp: &mut [T], x: &[T], k: &[Vec<T>], c: &[T], cols: usize) {
    for_each_row(
        exec,
        tmp,
        cols,
        #[inline(always)]
        |row, t| {
            stage_input(t, row * cols, x, k, c, None);
            0.0
        },
    );
}

/// Cells per chunk of the Dormand–Prince row loops.
const DP_CHUNK: usize = 64;

/// `tr = x + Σ_j c_j k_j (+ c_f·fresh)` over the row whose first position is `first`, the
/// terms added in order, `fresh` (this row of the stage just evaluated, with its
/// coefficient) last. Chunk by chunk, each term a loop over the chunk, so that the loops
/// vectorise; every cell's sum is the same as term by term.
#[inline(always)]
fn stage_input<T: Real>(
    tr: &mut [T],
    first: usize,
    x: &[T],
    k: &[Vec<T>],
    c: &[T],
    fresh: Option<(&[T], T)>,
) {
    let mut acc = [T::zero(); DP_CHUNK];
    for (n, chunk) in tr.chunks_mut(DP_CHUNK).enumerate() {
        let (o, m) = (n * DP_CHUNK, chunk.len());
        let (at, acc) = (first + o, &mut acc[..m]);
        acc.fill(T::zero());
        for (kj, &cj) in k.iter().zip(c) {
            for (a, &v) in acc.iter_mut().zip(&kj[at..at + m]) {
                *a = *a + cj * v;
            }
        }
        if let Some((row, cf)) = fresh {
            for (a, &v) in acc.iter_mut().zip(&row[o..o + m]) {
                *a = *a + cf * v;
            }
        }
        for ((t, &xv), &a) in chunk.iter_mut().zip(&x[at..at + m]).zip(&*acc) {
            *t = xv + a;
        }
    }
}

/// A network stepped in discrete time (a DT-CNN, single- or multi-layer).
#[derive(Debug, Clone)]
pub struct Discrete<T, D> {
    net: Network<T, D>,
    x: Vec<T>,
    next: Vec<T>,
    steps: usize,
}

impl<T: Real, D: Dimension> Discrete<T, D> {
    /// The state of one layer, or `None` if there is no such layer.
    pub fn state(&self, layer: usize) -> Option<ArrayView<'_, T, D>> {
        self.net.layer_view(&self.x, layer)
    }

    /// The states of every layer, shaped `[layers, lattice…]` as [`Stepper::view`] shows
    /// them, taking the simulator: the array is its own state buffer, with no copy.
    pub fn into_states(self) -> ndarray::ArrayD<T> {
        shaped_states(&self.net, self.x)
    }

    /// The output `y = f(x)` of one layer.
    pub fn output(&self, layer: usize) -> Option<Array<T, D>> {
        let f = self.net.layers.get(layer)?.output;
        Some(self.state(layer)?.mapv(|v| f.apply(v)))
    }
}

impl<T: Real, D: Dimension> Stepper for Discrete<T, D> {
    type Cell = T;

    fn step(&mut self) -> f64 {
        self.net
            .evaluate(&self.x, &mut self.next, Mode::Discrete, self.steps as f64);
        let residual = self
            .x
            .iter()
            .zip(&self.next)
            .fold(0.0, |m, (&a, &b)| max_residual(m, a.distance(b)));
        std::mem::swap(&mut self.x, &mut self.next);
        self.steps += 1;
        self.net.record(self.steps as f64, &self.x);
        residual
    }

    fn steps(&self) -> usize {
        self.steps
    }

    fn view(&self) -> ndarray::ArrayViewD<'_, T> {
        self.net.all_layers(&self.x)
    }
}
