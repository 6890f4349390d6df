//! The uncoupled integrator: a network whose cells read no neighbour, integrated cell by
//! cell, many steps of a cell at a time in registers.
//!
//! Where every cell reads only its own output (a centre-only feedback template, or none, as
//! in CANDY's EDGE), the cells are independent ordinary differential equations
//! `dx/dt = −x + a·f(x) + w`. The dense integrator still passes over the whole lattice once a
//! step, and on a large image that pass is bound by memory, not by arithmetic. Here each cell
//! is taken through a block of steps while it sits in registers, with the dense integrator's
//! arithmetic term by term, and only the block's largest change at each step is kept, so
//! that the run stops at the step the dense one would.
//!
//! A cell whose output is saturated and whose target `c = a·y + w` lies beyond the threshold
//! on the same side sleeps, as in the wavefront integrator: its state relaxes towards `c` by
//! the integrator's factor `R` a step (`x_n − c = R^n·(x_0 − c)`), which also gives its
//! change at every later step in closed form. A cell whose step leaves it where it was is at
//! rest for good. So most cells of a binary image cost a few steps, whatever the run's length.
//!
//! A cell that reads its own output with weight 1 (EDGE's A) and lies inside the linear
//! region moves at the constant rate `w` there (`dx/dt = −x + x + w`), as every stage of a
//! step does: it glides, `x_n = x_0 + n·dt·w`, up to the last step whose states all stay
//! inside the region, and is stepped again from there. Its change at each of those steps is
//! `|w|`, which a glide needs above the tolerance, so that no run can stop there; the state
//! it reaches differs from the dense one by rounding, as a sleeper's does.

use super::update::Rk4;
use super::wavefront::{powers, relaxation};
use super::{Integrator, Network};
use crate::cell::{Real, real};
use crate::error::CoreError;
use crate::execution::{Execution, max_residual};
use crate::kernel::TapWeight;
use crate::output::saturate;
use crate::run::RunError;
use crate::run::{Ended, Report, Stop};
use ndarray::Dimension;
use std::ops::ControlFlow;

/// `since` of a cell still integrated.
const AWAKE: u32 = u32::MAX;
/// `since` of a cell whose last step left it unchanged: its state is final.
const REST: u32 = u32::MAX - 1;
/// Steps a sweep takes each awake cell through.
const BLOCK: usize = 32;

/// A single-layer Chua–Yang network of uncoupled cells, integrated cell by cell
/// ([`Network::uncoupled`]).
#[derive(Debug, Clone)]
pub struct Uncoupled<T, D> {
    dim: D,
    /// The state: current for awake cells and cells at rest, as of step `since` for
    /// sleeping ones.
    x: Vec<T>,
    /// For each cell, the step its sleep began, or [`AWAKE`] or [`REST`].
    since: Vec<u32>,
    bias: Vec<T>,
    fixed: Option<Vec<bool>>,
    kernel: Kernel<T>,
    steps: usize,
    /// The largest `ln|x − c| − since·ln R` over the sleepers (their residual in closed
    /// form).
    sleepers: f64,
    /// How many cells are awake, and, once they are few, which.
    awake: usize,
    list: Option<Vec<u32>>,
    exec: Execution,
}

/// One cell's step: the integrator, the feedback weight and the step's constants.
#[derive(Debug, Clone, Copy)]
struct Kernel<T> {
    integrator: Integrator,
    rk4: Rk4<T>,
    dt: T,
    /// The cell's weight on its own output (0 without feedback).
    weight: T,
    /// The integrator's factor for one step of `x' = −x + c`, and its logarithm.
    factor: T,
    ln_factor: f64,
    inv_dt: f64,
    /// A cell glides through the linear region only where its rate there, `|w|`, is above
    /// this (twice the stop rule's tolerance; +∞, no glide, until a run sets it) and the
    /// feedback weight is 1.
    glide_above: f64,
}

impl<T: Real> Kernel<T> {
    /// The states one step after `x` of [`LANES`] cells with biases `b` (held cells do not
    /// move), a stage at a time across them.
    #[inline(always)]
    fn step_lanes(&self, x: &[T; LANES], b: &[T; LANES], held: &[bool; LANES]) -> [T; LANES] {
        let zero = T::zero();
        let slope = |s: &[T; LANES]| {
            let mut k = [zero; LANES];
            for l in 0..LANES {
                let v = b[l] + self.weight * saturate(s[l]) - s[l];
                k[l] = if held[l] { zero } else { v };
            }
            k
        };
        let ahead = |h: T, k: &[T; LANES]| {
            let mut s = [zero; LANES];
            for l in 0..LANES {
                s[l] = x[l] + h * k[l];
            }
            s
        };
        let mut new = [zero; LANES];
        if self.integrator == Integrator::Euler {
            let k = slope(x);
            for l in 0..LANES {
                new[l] = x[l] + self.dt * k[l];
            }
            return new;
        }
        let rk4 = self.rk4;
        let k1 = slope(x);
        let k2 = slope(&ahead(rk4.step(0), &k1));
        let k3 = slope(&ahead(rk4.step(1), &k2));
        let k4 = slope(&ahead(rk4.step(2), &k3));
        for l in 0..LANES {
            new[l] = rk4.combine(x[l], k1[l], k2[l], k3[l], k4[l]);
        }
        new
    }

    /// The target of a cell at state `x` with bias `b`, if it sleeps there: its output
    /// saturated, and the target beyond the threshold on the same side.
    #[inline(always)]
    fn asleep_at(&self, x: T, b: T) -> Option<T> {
        if x.abs() < T::one() {
            return None;
        }
        let y = if x > T::zero() { T::one() } else { -T::one() };
        let c = b + self.weight * y;
        (y * c >= T::one()).then_some(c)
    }

    /// How many steps a cell at `x` with bias `b` glides (see the module's documentation):
    /// the steps whose states all stay inside the linear region with a margin, so that the
    /// dense integrator's rounding cannot carry one of them out; 0 where it does not glide.
    #[inline(always)]
    fn glide(&self, x: T, b: T, held: bool) -> usize {
        // The edge of the region, 4096 ulps inside ±1.
        let edge = T::one() - T::epsilon() * real(4096.0);
        let per_step = self.dt * b.abs();
        if held
            || self.weight != T::one()
            || b.abs().to_f64() <= self.glide_above
            || per_step <= T::one() - edge
        {
            return 0;
        }
        // The distance to the edge that the cell moves towards; written so that a NaN state
        // never glides, and is stepped (and caught) as before.
        let room = edge - if b > T::zero() { x } else { -x };
        if !(x.abs() <= edge && room > T::zero()) {
            return 0;
        }
        (room / per_step).to_f64().floor().min(u32::MAX as f64) as usize
    }

    /// The residual at step `n` of the sleepers whose largest key is `key`: each changes by
    /// `|x − c|·R^(n−1−since)·(1 − R)` in step `n`.
    fn sleeping_residual(&self, key: f64, n: usize) -> f64 {
        if key == f64::NEG_INFINITY {
            return 0.0;
        }
        let r = self.factor.to_f64();
        (key + (n as f64 - 1.0) * self.ln_factor).exp() * (1.0 - r) * self.inv_dt
    }
}

/// What a sweep saw: at each step of the block, the awake cells' largest change over `dt`
/// and the largest `|x − c|` of the cells that fell asleep in it; and how many cells are
/// left awake.
#[derive(Debug, Clone, Copy)]
struct Tally {
    residual: [f64; BLOCK],
    gaps: [f64; BLOCK],
    awake: usize,
}

impl Tally {
    fn new() -> Self {
        Tally {
            residual: [0.0; BLOCK],
            gaps: [0.0; BLOCK],
            awake: 0,
        }
    }

    #[cfg_attr(not(feature = "rayon"), allow(dead_code))]
    fn merge(mut self, other: Tally) -> Tally {
        for j in 0..BLOCK {
            self.residual[j] = max_residual(self.residual[j], other.residual[j]);
            self.gaps[j] = self.gaps[j].max(other.gaps[j]);
        }
        self.awake += other.awake;
        self
    }

    /// The key `ln|x − c| − since·ln R` of the cells that fell asleep at step `j` of a
    /// block that began after step `n0`.
    fn key(&self, j: usize, n0: usize, ln_factor: f64) -> f64 {
        self.gaps[j].ln() - (n0 + j + 1) as f64 * ln_factor
    }
}

impl<T: Real, D: Dimension> Network<T, D> {
    /// The uncoupled integrator of this network: [`Integrator::Euler`] or
    /// [`Integrator::Rk4`] with step `dt` (below 1 for Euler, at most 1 for RK4), taking
    /// each cell through many steps at a time (see the module's documentation). It stops at
    /// the step [`Network::continuous`] would, with the same outputs; a sleeping cell's state
    /// differs from the dense one by rounding. The network's output halos are dropped.
    ///
    /// # Errors
    /// [`CoreError::InvalidTimeStep`] for a `dt` outside those bounds;
    /// [`CoreError::Unsupported`] for a network it does not cover: more than one layer, a
    /// feedback template that reads a neighbour or has a weight map, nonlinear or delayed
    /// terms, an output other than the saturation, or another integrator.
    pub fn uncoupled(self, integrator: Integrator, dt: f64) -> Result<Uncoupled<T, D>, CoreError> {
        let unsupported = |reason| CoreError::Unsupported {
            what: "the uncoupled integrator",
            reason,
        };
        let Some(factor) = relaxation(integrator, dt) else {
            return Err(unsupported("it steps with Euler or RK4"));
        };
        let most = if integrator == Integrator::Euler {
            dt < 1.0
        } else {
            dt <= 1.0
        };
        if !(dt.is_finite() && dt > 0.0 && most) {
            return Err(CoreError::InvalidTimeStep { dt });
        }
        self.check_one_linear_layer(unsupported)?;
        let mut net = self;
        let layer = &mut net.layers[0];
        let weight = match layer.links.as_slice() {
            [] => T::zero(),
            [link] if link.from == 0 && link.pointwise() => match link.kernel.weights.as_slice() {
                [TapWeight::Scalar(w)] => *w,
                _ => return Err(unsupported("its feedback weight is one number")),
            },
            _ => return Err(unsupported("its cells read no neighbour")),
        };
        let x = std::mem::take(&mut layer.initial);
        let n = x.len();
        let bias = std::mem::take(&mut layer.bias);
        let fixed = layer.fixed.take();
        let (exec, dim) = (net.exec, net.dim.clone());
        // The rest of the network (the output halo, which no cell here reads) goes before
        // the integrator's own buffer is made: the two are never held together.
        drop(net);
        Ok(Uncoupled {
            x,
            since: vec![AWAKE; n],
            bias,
            fixed,
            kernel: Kernel {
                integrator,
                rk4: Rk4::new(real(dt)),
                dt: real(dt),
                weight,
                factor: real(factor),
                ln_factor: factor.ln(),
                inv_dt: 1.0 / dt,
                glide_above: f64::INFINITY,
            },
            steps: 0,
            sleepers: f64::NEG_INFINITY,
            awake: n,
            list: None,
            exec,
            dim,
        })
    }
}

/// Cells a walk takes through its steps side by side, so that their arithmetic overlaps
/// (and vectorises): one cell's stages depend on each other, and alone wait on latency.
const LANES: usize = 8;

/// Up to [`LANES`] awake cells taken side by side through a block.
struct Lanes<T> {
    /// The cells' lattice indices, states, biases and whether each is held; `len` in use.
    cell: [usize; LANES],
    x: [T; LANES],
    b: [T; LANES],
    held: [bool; LANES],
    len: usize,
}

impl<T: Real> Lanes<T> {
    fn new() -> Self {
        Lanes {
            cell: [0; LANES],
            x: [T::zero(); LANES],
            b: [T::zero(); LANES],
            held: [false; LANES],
            len: 0,
        }
    }

    fn push(&mut self, cell: usize, (x, b, held): (T, T, bool)) {
        let l = self.len;
        (self.cell[l], self.x[l], self.b[l], self.held[l]) = (cell, x, b, held);
        self.len += 1;
    }

    /// Takes the cells from step `n0` through at most `steps` steps, each until it falls
    /// asleep or comes to rest, recording their changes and keys in `tally`; then, if
    /// `write`, stores each one's state and `since` in `xs` and `out` (which begin at cell
    /// `first`), and empties the lanes.
    #[inline(always)]
    fn walk(
        &mut self,
        kernel: &Kernel<T>,
        (n0, steps): (usize, usize),
        tally: &mut Tally,
        write: bool,
        (first, xs, out): (usize, &mut [T], &mut [u32]),
    ) {
        let mut since = [AWAKE; LANES];
        // The step of the block each cell has reached: cells that glide start later.
        let mut at = [0; LANES];
        let mut live = [false; LANES];
        for l in 0..self.len {
            let glide = kernel.glide(self.x[l], self.b[l], self.held[l]).min(steps);
            if glide > 0 {
                let per_step = kernel.dt * self.b[l];
                self.x[l] = self.x[l] + real::<T>(glide as f64) * per_step;
                let change = per_step.abs().to_f64() * kernel.inv_dt;
                for r in &mut tally.residual[..glide] {
                    *r = max_residual(*r, change);
                }
            }
            at[l] = glide;
            live[l] = glide < steps;
        }
        let mut left = live.iter().filter(|&&l| l).count();
        while left > 0 {
            let new = kernel.step_lanes(&self.x, &self.b, &self.held);
            for l in 0..LANES {
                if !live[l] {
                    continue;
                }
                let (old, x, j) = (self.x[l], new[l], at[l]);
                self.x[l] = x;
                at[l] += 1;
                let change = if x == old {
                    0.0
                } else {
                    (x - old).abs().to_f64() * kernel.inv_dt
                };
                tally.residual[j] = max_residual(tally.residual[j], change);
                if change == 0.0 {
                    // The same state steps to itself again: the cell is at rest for good.
                    since[l] = REST;
                } else if let Some(c) = kernel.asleep_at(x, self.b[l]) {
                    tally.gaps[j] = tally.gaps[j].max((x - c).abs().to_f64());
                    since[l] = (n0 + j + 1) as u32;
                } else if at[l] < steps {
                    continue;
                }
                live[l] = false;
                left -= 1;
            }
        }
        tally.awake += since[..self.len].iter().filter(|&&s| s == AWAKE).count();
        if write {
            let lanes = self.cell.iter().zip(&self.x).zip(&since).take(self.len);
            for ((&cell, &x), &since) in lanes {
                (xs[cell - first], out[cell - first]) = (x, since);
            }
        }
        self.len = 0;
    }
}

impl<T: Real, D: Dimension> Uncoupled<T, D> {
    /// The residual at step `j` of a block that began after step `n0`, as `tally` saw it,
    /// `key` being the sleepers' largest key before that step (brought up to date for the
    /// next).
    fn block_residual(&self, tally: &Tally, n0: usize, j: usize, key: &mut f64) -> f64 {
        if j > 0 {
            *key = key.max(tally.key(j - 1, n0, self.kernel.ln_factor));
        }
        let sleeping = self.kernel.sleeping_residual(*key, n0 + j + 1);
        max_residual(tally.residual[j], sleeping)
    }

    /// Takes every awake cell through the next `len` steps (at most [`BLOCK`]), writing the
    /// new states only if `write`. With `above`, a worker stops early once its cells have
    /// changed by more than `above · dt` at every step of the block (its tally then holds
    /// lower bounds above `above`).
    fn sweep(&mut self, len: usize, write: bool, above: Option<f64>) -> Tally {
        let (kernel, n0) = (self.kernel, self.steps);
        let fixed = self.fixed.as_deref();
        let cell = |x: T, c: usize| (x, self.bias[c], fixed.is_some_and(|f| f[c]));
        if let Some(list) = &mut self.list {
            let mut tally = Tally::new();
            let mut lanes = Lanes::new();
            let (x, since) = (&mut self.x, &mut self.since);
            for &c in list.iter() {
                let c = c as usize;
                lanes.push(c, cell(x[c], c));
                if lanes.len == LANES {
                    lanes.walk(&kernel, (n0, len), &mut tally, write, (0, x, since));
                    if above.is_some_and(|a| tally.residual[..len].iter().all(|&r| r > a)) {
                        return tally;
                    }
                }
            }
            lanes.walk(&kernel, (n0, len), &mut tally, write, (0, x, since));
            if write {
                list.retain(|&c| since[c as usize] == AWAKE);
            }
            return tally;
        }
        let n = self.x.len();
        #[cfg_attr(not(feature = "rayon"), allow(unused_variables))]
        let chunk = n.div_ceil(crate::execution::workers(self.exec, n)).max(1);
        let run = |first: usize, xs: &mut [T], since: &mut [u32]| {
            crate::execution::vectorised(
                #[inline(always)]
                || {
                    let mut tally = Tally::new();
                    let mut lanes = Lanes::new();
                    for i in 0..since.len() {
                        if since[i] == AWAKE {
                            lanes.push(first + i, cell(xs[i], first + i));
                            if lanes.len == LANES {
                                let to = (first, &mut *xs, &mut *since);
                                lanes.walk(&kernel, (n0, len), &mut tally, write, to);
                                if above
                                    .is_some_and(|a| tally.residual[..len].iter().all(|&r| r > a))
                                {
                                    return tally;
                                }
                            }
                        }
                    }
                    lanes.walk(&kernel, (n0, len), &mut tally, write, (first, xs, since));
                    tally
                },
            )
        };
        #[cfg(feature = "rayon")]
        if chunk < n {
            use rayon::prelude::*;
            return self
                .x
                .par_chunks_mut(chunk)
                .zip(self.since.par_chunks_mut(chunk))
                .enumerate()
                .map(|(i, (xs, since))| run(i * chunk, xs, since))
                .reduce(Tally::new, Tally::merge);
        }
        run(0, &mut self.x, &mut self.since)
    }

    /// Steps until the residual is at most the stop rule's tolerance, or its time: the rule's
    /// output window is not watched.
    ///
    /// # Errors
    /// [`RunError::Diverged`] when the state becomes NaN or infinite, or
    /// [`RunError::NotSettled`] at the step limit.
    pub fn run_until_stable(&mut self, stop: &Stop) -> Result<Report, RunError> {
        self.run_observed(stop, |_, _| ControlFlow::Continue(()))
    }

    /// [`Uncoupled::run_until_stable`], calling `observer(self, residual)` after every block
    /// of up to 32 steps (the cells are taken through a block at a time), which can end the
    /// run there with `ControlFlow::Break(())`.
    ///
    /// # Errors
    /// As for [`Uncoupled::run_until_stable`].
    pub fn run_observed(
        &mut self,
        stop: &Stop,
        mut observer: impl FnMut(&Self, f64) -> ControlFlow<()>,
    ) -> Result<Report, RunError> {
        let report = |this: &Self, steps, residual, ended: Ended| {
            Report::unwatched(steps, residual, ended, this.time())
        };
        let dt = self.kernel.dt.to_f64();
        self.kernel.glide_above = 2.0 * stop.tolerance();
        let mut taken = 0;
        let mut residual = f64::INFINITY;
        while taken < stop.max_steps() {
            let len = BLOCK.min(stop.max_steps() - taken);
            let n0 = self.steps;
            // Where the sleepers alone hold the residual above the tolerance through the
            // block, the run cannot settle in it. Otherwise the block is read first without
            // writing, to find the step it settles at, each worker stopping once it has seen
            // every step of the block above the tolerance.
            let floor = self.kernel.sleeping_residual(self.sleepers, n0 + len);
            let seen = if self.awake > 0 && floor <= stop.tolerance() {
                self.sweep(len, false, Some(stop.tolerance()))
            } else {
                Tally::new()
            };
            // The residuals seen are exact, or above the tolerance: the step the run ends at.
            let mut key = self.sleepers;
            let mut end = None;
            for j in 0..len {
                let r = self.block_residual(&seen, n0, j, &mut key);
                let n = n0 + j + 1;
                let flow = ControlFlow::Continue(());
                if !r.is_finite() {
                    end = Some((j + 1, None));
                    break;
                } else if let Some(ended) = stop.ended(r, false, n as f64 * dt, taken + j + 1, flow)
                {
                    end = Some((j + 1, Some(ended)));
                    break;
                }
            }
            let done = end.map_or(len, |(j, _)| j);
            let tally = if self.awake > 0 {
                self.sweep(done, true, None)
            } else {
                Tally::new()
            };
            // The block's exact residuals, from the cells' own walks.
            let mut key = self.sleepers;
            for j in 0..done {
                residual = self.block_residual(&tally, n0, j, &mut key);
                if !residual.is_finite() {
                    // A cell diverged where the first read stopped short of it.
                    end = Some((j + 1, None));
                    break;
                }
            }
            self.sleepers = key.max(tally.key(done - 1, n0, self.kernel.ln_factor));
            self.awake = tally.awake;
            self.steps += done;
            taken += done;
            if self.list.is_none() && self.awake * 8 < self.x.len() {
                let awake = self.since.iter().enumerate().filter(|(_, s)| **s == AWAKE);
                self.list = Some(awake.map(|(c, _)| c as u32).collect());
            }
            match end {
                Some((j, None)) => {
                    let states = self.state();
                    return Err(crate::run::diverged(n0 + j, states.view().into_dyn()));
                }
                Some((_, Some(ended))) => return Ok(report(self, taken, residual, ended)),
                None => {}
            }
            let flow = observer(self, residual);
            if flow.is_break() {
                return Ok(report(self, taken, residual, Ended::Observer));
            }
        }
        Err(RunError::NotSettled {
            report: report(self, taken, residual, Ended::StepLimit),
            stop: *stop,
        })
    }

    /// Steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The simulated time, `steps · dt`.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.kernel.dt.to_f64()
    }

    /// How many cells are still integrated: neither asleep nor at rest.
    pub fn awake(&self) -> usize {
        self.awake
    }

    /// The output `y = f(x)` of every cell now (the standard saturation), shaped as the
    /// lattice.
    pub fn output(&self) -> ndarray::Array<T, D> {
        self.state()
            .mapv_into(|x| crate::output::Output::Saturation.apply(x))
    }

    /// The state of every cell now (the sleepers' brought up to date), shaped as the lattice.
    pub fn state(&self) -> ndarray::Array<T, D> {
        let mut state = self.x.clone();
        self.bring_up_to_date(&mut state);
        self.shaped(state)
    }

    /// [`Uncoupled::state`], taking the integrator: the state is made in the integrator's
    /// own buffer, so that no second copy of it is ever held.
    pub fn into_state(mut self) -> ndarray::Array<T, D> {
        let mut state = std::mem::take(&mut self.x);
        self.bring_up_to_date(&mut state);
        self.shaped(state)
    }

    /// Where the output is above 0 now (the state is, under the saturation), one bit a
    /// cell in lattice order, 64 to a word (bit k of word w is cell 64 w + k): each state
    /// brought up to date on the fly, with no copy of the lattice.
    pub fn positive(&self) -> Vec<u64> {
        let powers = powers(self.kernel.factor, self.steps);
        let now = self
            .x
            .iter()
            .enumerate()
            .map(|(c, &x)| self.now(c, x, &powers) > T::zero());
        crate::bits::pack_bits(now, self.x.len())
    }

    /// Brings the sleepers of `x` (the states as kept) up to date, in closed form.
    fn bring_up_to_date(&self, x: &mut [T]) {
        let powers = powers(self.kernel.factor, self.steps);
        let cols = self.dim.slice().last().copied().unwrap_or(1).max(1);
        crate::execution::for_each_row(self.exec, x, cols, |row, out| {
            for (c, v) in (row * cols..).zip(out) {
                *v = self.now(c, *v, &powers);
            }
            0.0
        });
    }

    /// Cell `c`'s state now, from `x`, its state as kept (`powers` the factor's powers up to
    /// the steps taken).
    #[inline]
    fn now(&self, c: usize, x: T, powers: &[T]) -> T {
        match self.since[c] {
            AWAKE | REST => x,
            since => {
                let target = self.kernel.asleep_at(x, self.bias[c]).unwrap_or(x);
                target + (x - target) * powers[self.steps - since as usize]
            }
        }
    }

    /// The cells in lattice order as an array shaped as the lattice.
    fn shaped(&self, cells: Vec<T>) -> ndarray::Array<T, D> {
        // The cells in turn are the flat cells of an array in standard order.
        ndarray::Array::from_shape_vec(self.dim.clone(), cells)
            .unwrap_or_else(|_| unreachable!("one value a cell"))
    }
}
