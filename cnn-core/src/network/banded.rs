//! The classical RK4 step blocked across its four stages (temporal blocking).
//!
//! Stage by stage over the whole lattice, a step streams its states, slopes and halos
//! through memory: 34 lattice-sized arrays for one layer. Here the lattice is cut into bands
//! of axis-0 slabs (rows, for a 2-D lattice), and all four stages of one band are computed
//! in scratch buffers that stay in cache. Stage `s` reads its stage state `R` slabs beyond
//! the slabs it evaluates, `R` being the largest axis-0 radius of a template, so the band
//! evaluates stage 1 on `3R` slabs beyond its own on either side, stage 2 on `2R`, stage 3
//! on `R` and stage 4 on its own: the slabs its neighbours also compute are computed twice,
//! and in exchange the step reads the state and the bias from memory and writes the new
//! state, about three lattice arrays instead of 34. Every cell is computed by the same
//! functions, in the same order, as in the stage-by-stage step, so the two give the same
//! bits (the tests below compare them), and bands are independent, so workers take them in
//! parallel.
//!
//! Where every template reads only the cell itself (centre-only A, as in EDGE), the cells
//! are uncoupled: a band is then a run of cells, computed stage by stage in L1 with no halo,
//! and a one-layer network with at most one such weight takes all four stages of a cell in
//! registers, in one loop over a worker's cells ([`Fused`]).
//!
//! It runs networks whose every term is a linear template on outputs (with any bias and
//! fixed cells): uncoupled on any lattice, coupled on lattices of two or more axes whose
//! layers are either all periodic or none. Nonlinear and delayed terms, and bands too thin
//! to pay for the slabs computed twice, take the stage-by-stage step.

use super::update::{Rk4, update_row};
use super::{Mode, Network, Rows, settle};
use crate::boundary::Boundary;
use crate::cell::Real;
#[cfg(feature = "rayon")]
use crate::execution::Execution;
use crate::execution::{max_residual, vectorised, workers};
use crate::grid::fill_ghost_slab;
use crate::semiring::{Semiring, SumProduct};
use ndarray::Dimension;
#[cfg(feature = "rayon")]
use rayon::prelude::*;

/// The scratch a band may take, in bytes: its halos, stage states and stored slopes, so
/// that they stay in a core's L2 cache.
const BAND_BYTES: usize = 1 << 20;

/// Slabs per band, per slab of reach: the slabs a band's stages compute twice (12 per slab
/// of reach) are then an eighth of the four times the band's own that it keeps. A band may
/// be half as deep where a deeper one would not fit [`BAND_BYTES`]; without reach, a band is
/// one slab, so that each stage's rows stay in L1.
const DEPTH: usize = 24;

/// Cells per run of a network whose cells are uncoupled: a run's outputs, stage states and
/// slopes (six arrays of it per layer) stay in L1.
const POINT_CHUNK: usize = 256;

/// How a network's RK4 step is cut into bands.
#[derive(Debug, Clone)]
struct Plan {
    /// Slabs per band.
    band: usize,
    /// How far a stage reads beyond the slabs it evaluates: the largest axis-0 radius of a
    /// halo that a link reads.
    reach: usize,
    /// Whether the layers are periodic along axis 0 (all of them, or none is).
    periodic: bool,
    /// Whether some link reads each layer's outputs (only those halos are filled).
    read: Vec<bool>,
    /// Bands per worker.
    per_worker: usize,
    /// Whether every link reads only the cell itself: the cells are then uncoupled, a
    /// band is a run of cells rather than of slabs, and no halo is needed.
    pointwise: bool,
}

impl Plan {
    /// Lattice cells per unit of a band: a slab, or one cell when the cells are uncoupled.
    fn unit<T: Real, D: Dimension>(&self, net: &Network<T, D>) -> usize {
        if self.pointwise {
            1
        } else {
            net.n / net.shape()[0]
        }
    }

    /// Units in a layer.
    fn extent<T: Real, D: Dimension>(&self, net: &Network<T, D>) -> usize {
        net.n / self.unit(net)
    }
}

/// The banded RK4 step of one network: its plan, and one scratch per worker.
#[derive(Debug, Clone)]
pub(super) struct Bands<T> {
    plan: Plan,
    workers: Vec<Scratch<T>>,
}

/// What one RK4 step reads and never writes: the network, its plan, the state `x` of every
/// layer and the step `dt`.
struct Sweep<'a, T, D> {
    net: &'a Network<T, D>,
    plan: &'a Plan,
    x: &'a [T],
    dt: T,
}

// By hand: a derive would ask `D: Copy`, which `IxDyn` is not, though only a reference is kept.
impl<T: Copy, D> Clone for Sweep<'_, T, D> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T: Copy, D> Copy for Sweep<'_, T, D> {}

/// One worker's buffers, reused by every band it takes and every step.
#[derive(Debug, Clone)]
struct Scratch<T> {
    /// Per layer, the outputs of the stage being evaluated, laid out as the layer's halo
    /// over the band's slabs and `4R` beyond on either side (empty for a layer no link
    /// reads).
    halos: Vec<Vec<T>>,
    /// Per layer, the stage state, over the band's slabs and `3R` beyond.
    states: Vec<Vec<T>>,
    /// Per layer, k1, k2 and k3 over the band's own slabs, for the final update.
    slopes: Vec<[Vec<T>; 3]>,
    /// One row of a slope that is not kept (outside the band, and k4).
    row: Vec<T>,
}

/// A one-layer network of uncoupled cells whose feedback is at most one weight on the
/// cell's own output (centre-only A, as in EDGE): all four stages of a cell in registers,
/// one loop over a worker's cells, with the arithmetic of the general step term by term.
#[derive(Clone, Copy)]
struct Fused<T> {
    output: crate::Output,
    /// The feedback weight, if there is a link.
    w: Option<T>,
}

impl<T: Real> Fused<T> {
    /// The fused step of `net`, if it has that form.
    fn of<D: Dimension>(net: &Network<T, D>) -> Option<Self> {
        let [layer] = net.layers.as_slice() else {
            return None;
        };
        let w = match layer.links.as_slice() {
            [] => None,
            [link] => match link.kernel.weights.as_slice() {
                [crate::kernel::TapWeight::Scalar(w)] => Some(*w),
                _ => return None,
            },
            _ => return None,
        };
        Some(Fused {
            output: layer.output,
            w,
        })
    }

    /// The cells `c0..c1` of `x` into `share` (from its start); returns their largest
    /// change.
    #[inline(always)]
    fn run<D: Dimension>(
        self,
        net: &Network<T, D>,
        x: &[T],
        share: &mut [&mut [T]],
        (c0, c1): (usize, usize),
        dt: T,
    ) -> f64 {
        let layer = &net.layers[0];
        let cells = Cells {
            x: &x[c0..c1],
            bias: &layer.bias[c0..c1],
            fixed: layer.fixed.as_deref().map(|f| &f[c0..c1]),
            w: self.w,
            dt,
        };
        let out = &mut share[0][..c1 - c0];
        match self.output {
            crate::Output::Saturation => cells.run(out, crate::output::saturate),
            crate::Output::Identity => cells.run(out, |v| v),
            crate::Output::Abs => cells.run(out, |v: T| v.abs()),
            other => cells.run(out, |v| other.apply(v)),
        }
    }
}

/// The cells a [`Fused`] step takes.
struct Cells<'a, T> {
    x: &'a [T],
    bias: &'a [T],
    fixed: Option<&'a [bool]>,
    w: Option<T>,
    dt: T,
}

impl<T: Real> Cells<'_, T> {
    /// The new states into `out`, the outputs through `f`; returns the largest change.
    #[inline(always)]
    fn run(&self, out: &mut [T], f: impl Fn(T) -> T) -> f64 {
        // Each case its own loop, so that none tests per cell what holds for all.
        match (self.w, self.fixed) {
            (Some(w), None) => self.cells(out, std::iter::repeat(&false), |b, s| {
                SumProduct::add(b, SumProduct::mul(w, f(s)))
            }),
            (Some(w), Some(fixed)) => self.cells(out, fixed.iter(), |b, s| {
                SumProduct::add(b, SumProduct::mul(w, f(s)))
            }),
            (None, None) => self.cells(out, std::iter::repeat(&false), |b, _| b),
            (None, Some(fixed)) => self.cells(out, fixed.iter(), |b, _| b),
        }
    }

    /// [`Cells::run`] with `sum(b, s)`, the bias and the link's term at the state `s`, and
    /// `held`, whether each cell is fixed.
    #[inline(always)]
    fn cells<'h>(
        &self,
        out: &mut [T],
        held: impl Iterator<Item = &'h bool>,
        sum: impl Fn(T, T) -> T,
    ) -> f64 {
        let rk4 = Rk4::new(self.dt);
        let (h1, h2, h3) = (rk4.step(0), rk4.step(1), rk4.step(2));
        let zero = T::zero();
        let cells = out.iter_mut().zip(self.x).zip(self.bias).zip(held);
        for (((y, &x), &b), &held) in cells {
            // dx/dt at the stage state `s`: the sum minus the state, 0 where the cell is held.
            let slope = |s: T| if held { zero } else { sum(b, s) - s };
            let k1 = slope(x);
            let k2 = slope(x + h1 * k1);
            let k3 = slope(x + h2 * k2);
            let k4 = slope(x + h3 * k3);
            *y = rk4.combine(x, k1, k2, k3, k4);
        }
        T::max_distance(self.x, out)
    }
}

/// The new states of one row or run into `out`, which holds x, from its four slopes;
/// returns its largest change (the stage-by-stage step's final update, chunk by chunk).
#[inline(always)]
fn combine_row<T: Real>(rk4: Rk4<T>, out: &mut [T], ks: [&[T]; 4]) -> f64 {
    let [k1, k2, k3, k4] = ks;
    update_row(out, |o, chunk| {
        let c = o..o + chunk.len();
        let ks = [&k1[c.clone()], &k2[c.clone()], &k3[c.clone()], &k4[c]];
        rk4.combine_into(chunk, ks);
    })
}

/// Whether some link reads each layer's outputs.
fn read_layers<T: Real, D: Dimension>(net: &Network<T, D>) -> Vec<bool> {
    let layers = &net.layers;
    (0..layers.len())
        .map(|m| layers.iter().any(|l| l.links.iter().any(|k| k.from == m)))
        .collect()
}

/// A zeroed buffer of `len` cells with 128 bytes of spare capacity, so that the next
/// allocation, which may be another worker's, starts on another cache line: the workers'
/// buffers are allocated one after the other, and two threads writing one line would
/// pass it back and forth.
fn padded<T: Real>(len: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(len + 128 / std::mem::size_of::<T>());
    v.resize(len, T::zero());
    v
}

impl<T: Real> Bands<T> {
    /// The banded step of `net`, or `None` where it does not apply or would not pay.
    /// `band` forces the slabs per band (the tests cut small lattices into many bands).
    pub(super) fn plan<D: Dimension>(net: &Network<T, D>, band: Option<usize>) -> Option<Self> {
        let shape = net.shape();
        let layers = &net.layers;
        if !net.delays.is_empty() || layers.iter().any(|l| !l.interactions.is_empty()) {
            return None;
        }
        if layers.iter().all(|l| l.links.iter().all(|k| k.pointwise())) {
            return Some(Self::pointwise(net, band));
        }
        if shape.len() < 2 {
            return None;
        }
        let periodic = matches!(layers[0].boundary, Boundary::Periodic);
        if layers
            .iter()
            .any(|l| matches!(l.boundary, Boundary::Periodic) != periodic)
        {
            return None;
        }
        let read = read_layers(net);
        let geoms = || {
            net.halos
                .iter()
                .zip(&read)
                .filter(|(_, r)| **r)
                .map(|(h, _)| &h.geom)
        };
        let reach = geoms().map(|g| g.radius[0]).max().unwrap_or(0);
        let (n0, lslab) = (shape[0], net.n / shape[0]);
        let layers_n = layers.len();
        // Cells of scratch a band of B slabs takes: B·per_slab + edges.
        let per_slab = geoms().map(|g| g.pstride[0]).sum::<usize>() + 4 * lslab * layers_n;
        let edges = geoms()
            .map(|g| (8 * reach + 2 * g.radius[0]) * g.pstride[0])
            .sum::<usize>()
            + 6 * reach * lslab * layers_n;
        let budget = BAND_BYTES / std::mem::size_of::<T>().max(1);
        let most = budget.saturating_sub(edges) / per_slab.max(1);
        let band = match band {
            Some(b) => b,
            None if reach == 0 => 1,
            None if most >= DEPTH / 2 * reach => most.min(DEPTH * reach),
            None => return None,
        }
        .clamp(1, n0);
        // Equal bands, as many per worker.
        let count = workers(net.exec, net.n).min(n0);
        let bands = n0.div_ceil(band).div_ceil(count) * count;
        let band = n0.div_ceil(bands.min(n0));
        let bands = n0.div_ceil(band);
        let per_worker = bands.div_ceil(count);
        let scratch = || Scratch {
            halos: net
                .halos
                .iter()
                .zip(&read)
                .map(|(h, &r)| {
                    let g = &h.geom;
                    let slabs = band + 8 * reach + 2 * g.radius[0];
                    padded(if r { slabs * g.pstride[0] } else { 0 })
                })
                .collect(),
            states: (0..layers_n)
                .map(|_| padded((band + 6 * reach) * lslab))
                .collect(),
            slopes: (0..layers_n)
                .map(|_| std::array::from_fn(|_| padded(band * lslab)))
                .collect(),
            row: padded(shape[shape.len() - 1]),
        };
        let workers = (0..bands.div_ceil(per_worker)).map(|_| scratch()).collect();
        Some(Bands {
            plan: Plan {
                band,
                reach,
                periodic,
                read,
                per_worker,
                pointwise: false,
            },
            workers,
        })
    }

    /// The plan of a network whose cells are uncoupled: runs of [`POINT_CHUNK`] cells (or
    /// `chunk`), each taken through its four stages in L1, with no halo.
    fn pointwise<D: Dimension>(net: &Network<T, D>, chunk: Option<usize>) -> Self {
        let n = net.n;
        let band = chunk.unwrap_or(POINT_CHUNK).clamp(1, n);
        let count = workers(net.exec, n).min(n);
        let bands = n.div_ceil(band);
        let per_worker = bands.div_ceil(count);
        let layers = net.layers.len();
        let read = read_layers(net);
        let scratch = || Scratch {
            halos: read
                .iter()
                .map(|&r| padded(if r { band } else { 0 }))
                .collect(),
            states: (0..layers).map(|_| padded(band)).collect(),
            slopes: (0..layers)
                .map(|_| std::array::from_fn(|_| padded(band)))
                .collect(),
            row: padded(band),
        };
        let workers = (0..bands.div_ceil(per_worker)).map(|_| scratch()).collect();
        Bands {
            plan: Plan {
                band,
                reach: 0,
                periodic: false,
                read,
                per_worker,
                pointwise: true,
            },
            workers,
        }
    }

    /// One RK4 step of `net` from `x` (all layers) into `next`, of step `dt`; returns the
    /// largest change of a cell, `max |next − x|`.
    pub(super) fn step<D: Dimension>(
        &mut self,
        net: &Network<T, D>,
        x: &[T],
        next: &mut [T],
        dt: T,
    ) -> f64 {
        let plan = &self.plan;
        let n = net.n;
        let span = plan.per_worker * plan.band * plan.unit(net);
        // Each worker's share of every layer of `next`.
        let mut shares: Vec<Vec<&mut [T]>> = self.workers.iter().map(|_| Vec::new()).collect();
        for layer in next.chunks_mut(n) {
            for (share, part) in shares.iter_mut().zip(layer.chunks_mut(span)) {
                share.push(part);
            }
        }
        let run = |(w, (scratch, mut share)): (usize, (&mut Scratch<T>, Vec<&mut [T]>))| {
            vectorised(
                #[inline(always)]
                || scratch.bands(Sweep { net, plan, x, dt }, &mut share, w),
            )
        };
        match net.exec {
            #[cfg(feature = "rayon")]
            Execution::Parallel => self
                .workers
                .par_iter_mut()
                .zip(shares)
                .enumerate()
                .map(run)
                .reduce(|| 0.0, max_residual),
            _ => self
                .workers
                .iter_mut()
                .zip(shares)
                .enumerate()
                .map(run)
                .fold(0.0, max_residual),
        }
    }
}

impl<T: Real> Scratch<T> {
    /// The bands of worker `w`, whose share of each layer of the new state is `share`.
    #[inline(always)]
    fn bands<D: Dimension>(
        &mut self,
        sweep: Sweep<'_, T, D>,
        share: &mut [&mut [T]],
        w: usize,
    ) -> f64 {
        let Sweep { net, plan, x, dt } = sweep;
        let (extent, unit) = (plan.extent(net), plan.unit(net));
        let first = w * plan.per_worker;
        if let Some(fused) = plan.pointwise.then(|| Fused::of(net)).flatten() {
            // The whole share in one loop, with no scratch.
            let (c0, c1) = (
                first * plan.band,
                ((first + plan.per_worker) * plan.band).min(extent),
            );
            return fused.run(net, x, share, (c0, c1), dt);
        }
        let mut largest = 0.0;
        for b in first..first + plan.per_worker {
            let (b0, b1) = (b * plan.band, ((b + 1) * plan.band).min(extent));
            if b0 >= extent {
                break;
            }
            let at = (b - first) * plan.band * unit;
            let r = if plan.pointwise {
                self.cells(sweep, share, at, (b0, b1))
            } else {
                self.band(sweep, share, at, (b0, b1))
            };
            largest = max_residual(largest, r);
        }
        largest
    }

    /// All four stages of the uncoupled cells `c0..c1` of each layer, their new states
    /// written at `at` in each layer's share; returns their largest change. Stage by stage,
    /// layer by layer, each term a loop over the run, with the same arithmetic as the row
    /// kernels: the outputs, then the bias and each link's `w·y` in order, then `dx/dt`.
    #[inline(always)]
    fn cells<D: Dimension>(
        &mut self,
        sweep: Sweep<'_, T, D>,
        share: &mut [&mut [T]],
        at: usize,
        (c0, c1): (usize, usize),
    ) -> f64 {
        let Sweep { net, plan, x, dt } = sweep;
        let (n, len, shape) = (net.n, c1 - c0, net.shape());
        let rk4 = Rk4::new(dt);
        let Scratch {
            halos: outputs,
            states,
            slopes,
            row,
        } = self;
        let mut largest = 0.0;
        for stage in 0..4 {
            for (m, layer) in net.layers.iter().enumerate() {
                if plan.read[m] {
                    let state = if stage == 0 {
                        &x[m * n + c0..m * n + c1]
                    } else {
                        &states[m][..len]
                    };
                    layer.output.apply_slice(state, &mut outputs[m][..len]);
                }
            }
            for (k, layer) in net.layers.iter().enumerate() {
                let xr = &x[k * n + c0..k * n + c1];
                // dx/dt of layer k at the stage state.
                let slope = |state: &[T], acc: &mut [T]| {
                    let bias = &layer.bias[c0..c1];
                    match layer.links.split_first() {
                        Some((link, rest)) => {
                            let y = |m: usize| &outputs[m][..len];
                            link.pointwise_into(y(link.from), shape, c0, Some(bias), acc);
                            for link in rest {
                                link.pointwise_into(y(link.from), shape, c0, None, acc);
                            }
                        }
                        None => acc.copy_from_slice(bias),
                    }
                    let fixed = layer.fixed.as_deref().map(|f| &f[c0..c1]);
                    settle(acc, state, fixed, Mode::Continuous);
                };
                if stage < 3 {
                    let acc = &mut slopes[k][stage][..len];
                    slope(if stage == 0 { xr } else { &states[k][..len] }, acc);
                    Rk4::stage_input(&mut states[k][..len], xr, acc, rk4.step(stage));
                    continue;
                }
                let k4 = &mut row[..len];
                slope(&states[k][..len], k4);
                let out = &mut share[k][at..at + len];
                out.copy_from_slice(xr);
                let [k1, k2, k3] = &slopes[k];
                largest = max_residual(largest, combine_row(rk4, out, [k1, k2, k3, k4]));
            }
        }
        largest
    }

    /// All four stages of the band of slabs `b0..b1`, its new state written at `at` in each
    /// layer's share; returns the band's largest change.
    #[inline(always)]
    fn band<D: Dimension>(
        &mut self,
        sweep: Sweep<'_, T, D>,
        share: &mut [&mut [T]],
        at: usize,
        (b0, b1): (usize, usize),
    ) -> f64 {
        let Sweep { net, plan, x, dt } = sweep;
        let n = net.n;
        let shape = net.shape();
        let (n0, cols) = (shape[0] as isize, shape[shape.len() - 1]);
        let lslab = n / shape[0];
        let rows = lslab / cols;
        let reach = plan.reach as isize;
        let (b0, b1) = (b0 as isize, b1 as isize);
        // Slab q of the halos is at `q − origin + r0`, of the stage states at `q − inner`.
        let (origin, inner) = (b0 - 4 * reach, b0 - 3 * reach);
        // The slabs `d` stages' reach beyond the band, clipped to the lattice unless it is
        // a torus, where they wrap.
        let span = |d: isize| {
            let (lo, hi) = (b0 - d * reach, b1 + d * reach);
            if plan.periodic {
                (lo, hi)
            } else {
                (lo.max(0), hi.min(n0))
            }
        };
        let slab_of = |q: isize| q.rem_euclid(n0) as usize;
        let rk4 = Rk4::new(dt);
        let Scratch {
            halos,
            states,
            slopes,
            row,
        } = self;
        let mut largest = 0.0;
        for stage in 0..4isize {
            // The outputs of the stage state, on the slabs this stage reads.
            let (lo, hi) = span(4 - stage);
            for (m, layer) in net.layers.iter().enumerate() {
                if !plan.read[m] {
                    continue;
                }
                let g = &net.halos[m].geom;
                let (pslab, r0) = (g.pstride[0], g.radius[0] as isize);
                let halo = &mut halos[m];
                let slot = |q: isize| (q - origin + r0) as usize;
                for q in lo..hi {
                    let src = if stage == 0 {
                        &x[m * n + slab_of(q) * lslab..][..lslab]
                    } else {
                        &states[m][(q - inner) as usize * lslab..][..lslab]
                    };
                    let slab = &mut halo[slot(q) * pslab..][..pslab];
                    for &(l, p) in &g.inner {
                        layer
                            .output
                            .apply_slice(&src[l..l + cols], &mut slab[p..p + cols]);
                    }
                    g.fill_slab_ghosts(&layer.boundary, slab);
                }
                if !plan.periodic {
                    let ghosts = (lo == 0).then_some(-r0..0);
                    let ghosts = ghosts.into_iter().chain((hi == n0).then_some(n0..n0 + r0));
                    for q in ghosts.flatten() {
                        let source = layer.boundary.resolve(q, n0 as usize);
                        let source = source.map(|s| slot(s as isize));
                        fill_ghost_slab(halo, pslab, slot(q), source, &layer.boundary);
                    }
                }
            }
            // The stage's slopes on its slabs, and the next stage state (or, at the last
            // stage, the new state) from them.
            let (lo, hi) = span(3 - stage);
            let halos = &*halos;
            for q in lo..hi {
                let own = (b0..b1).contains(&q);
                let lattice_slab = slab_of(q);
                for k in 0..net.layers.len() {
                    for j in 0..rows {
                        let off = j * cols;
                        let lattice_row = lattice_slab * rows + j;
                        let xr = &x[k * n + lattice_slab * lslab + off..][..cols];
                        let state_at = (q - inner) as usize * lslab + off;
                        let outputs = |m: usize| {
                            let g = &net.halos[m].geom;
                            let slot = (q - origin + g.radius[0] as isize) as usize;
                            Rows {
                                data: &halos[m],
                                base: slot * g.pstride[0] + g.inner[j].1,
                                shape: &g.shape,
                            }
                        };
                        // Where a row of the band's own slabs is kept.
                        let kept = || (q - b0) as usize * lslab + off;
                        if stage < 3 {
                            let acc = if own {
                                let kept = kept();
                                &mut slopes[k][stage as usize][kept..kept + cols]
                            } else {
                                &mut row[..]
                            };
                            let state = if stage == 0 {
                                xr
                            } else {
                                &states[k][state_at..state_at + cols]
                            };
                            net.row_in(k, lattice_row, state, acc, Mode::Continuous, outputs);
                            let tr = &mut states[k][state_at..state_at + cols];
                            Rk4::stage_input(tr, xr, acc, rk4.step(stage as usize));
                            continue;
                        }
                        let state = &states[k][state_at..state_at + cols];
                        net.row_in(k, lattice_row, state, row, Mode::Continuous, outputs);
                        let (k4, kept) = (&*row, kept());
                        let out = &mut share[k][at + kept..at + kept + cols];
                        out.copy_from_slice(xr);
                        let [k1, k2, k3] = &slopes[k];
                        let cells = kept..kept + cols;
                        let ks = [&k1[cells.clone()], &k2[cells.clone()], &k3[cells], k4];
                        largest = max_residual(largest, combine_row(rk4, out, ks));
                    }
                }
            }
        }
        largest
    }
}

#[cfg(test)]
mod tests {
    use crate::{
        Boundary, CloningTemplate, Execution, Integrator, Moore, NetworkBuilder, Output,
        SpaceVariantTemplate, Stepper, VonNeumann,
    };
    use cnn_testkit::Rng;
    use ndarray::{Array, IxDyn};
    use proptest::prelude::*;

    /// A random network of `layers` layers on `shape`: linear links between random pairs of
    /// layers (Moore or von Neumann, radius 0–2, some space-variant), inputs, biases, fixed
    /// cells, any output function; the layers all periodic or each zero-flux or fixed. `None`
    /// when the builder refuses it (a torus narrower than a template).
    fn network(
        shape: &[usize],
        layers: usize,
        periodic: bool,
        seed: u64,
        exec: Execution,
    ) -> Option<crate::Network<f32, IxDyn>> {
        network_within(shape, layers, periodic, 2, seed, exec)
    }

    /// [`network`] with templates of radius at most `radius` (0: uncoupled cells).
    fn network_within(
        shape: &[usize],
        layers: usize,
        periodic: bool,
        radius: u64,
        seed: u64,
        exec: Execution,
    ) -> Option<crate::Network<f32, IxDyn>> {
        let mut rng = Rng::new(seed);
        let dim = IxDyn(shape);
        let ndim = shape.len();
        let random =
            |rng: &mut Rng| Array::from_shape_fn(dim.clone(), |_| rng.uniform_f32(-1.5, 1.5));
        let mut b = NetworkBuilder::new(dim.clone(), exec).ok()?;
        for _ in 0..layers {
            let boundary = match (periodic, rng.below(2)) {
                (true, _) => Boundary::Periodic,
                (false, 0) => Boundary::ZeroFlux,
                _ => Boundary::Fixed(rng.uniform_f32(-1.0, 1.0)),
            };
            let output = [
                Output::Saturation,
                Output::Identity,
                Output::Abs,
                Output::Sign,
            ][rng.below(4) as usize];
            let initial = random(&mut rng);
            b.layer(initial, output, boundary).ok()?;
        }
        for to in 0..layers {
            for from in 0..layers {
                if rng.below(3) == 0 {
                    continue;
                }
                let r = rng.below(radius + 1) as usize;
                let kind = rng.below(3);
                let mut w = |_: &[isize]| rng.uniform_f32(-1.0, 1.0);
                match kind {
                    0 => b.feedback(
                        to,
                        from,
                        &CloningTemplate::from_fn(Moore(r).offsets(ndim).ok()?, &mut w),
                    ),
                    1 => b.feedback(
                        to,
                        from,
                        &CloningTemplate::from_fn(VonNeumann(r).offsets(ndim).ok()?, &mut w),
                    ),
                    _ => {
                        let t = SpaceVariantTemplate::from_fn(Moore(r), dim.clone(), |_, _| w(&[]))
                            .ok()?;
                        b.feedback(to, from, &t)
                    }
                }
                .ok()?;
            }
            if rng.below(2) == 0 {
                let u = random(&mut rng);
                let t = CloningTemplate::from_fn(Moore(1).offsets(ndim).ok()?, |_| {
                    rng.uniform_f32(-1.0, 1.0)
                });
                b.control(to, &t, u.view(), Boundary::ZeroFlux).ok()?;
            }
            b.bias(to, rng.uniform_f32(-1.0, 1.0)).ok()?;
            if rng.below(3) == 0 {
                let mask = Array::from_shape_fn(dim.clone(), |_| rng.below(4) == 0);
                b.fixed(to, mask.view()).ok()?;
            }
        }
        b.build().ok()
    }

    /// The states (as bits) and residuals of `steps` steps; NaN residuals compare equal.
    fn trace(mut s: impl Stepper<Cell = f32>, steps: usize) -> Vec<(Vec<u32>, Option<u64>)> {
        (0..steps)
            .map(|_| {
                let r = s.step();
                let bits = s.view().iter().map(|v| v.to_bits()).collect();
                (bits, (!r.is_nan()).then(|| r.to_bits()))
            })
            .collect()
    }

    fn shape() -> impl Strategy<Value = Vec<usize>> {
        prop_oneof![
            (1usize..16, 1usize..12).prop_map(|(a, b)| vec![a, b]),
            (1usize..8, 1usize..5, 1usize..5).prop_map(|(a, b, c)| vec![a, b, c]),
        ]
    }

    /// The networks it can run take the banded step; the others the stage by stage one.
    #[test]
    fn the_banded_step_runs_where_it_applies() {
        let rk4 = |net: crate::Network<f32, IxDyn>| {
            net.continuous(Integrator::Rk4, 0.1).unwrap().is_banded()
        };
        let shape = [64, 48];
        assert!(rk4(
            network(&shape, 2, false, 1, Execution::Parallel).unwrap()
        ));
        assert!(rk4(network(&shape, 3, true, 2, Execution::Serial).unwrap()));
        // A line of coupled cells, a delayed link, a nonlinear interaction, a torus beside
        // a plane; uncoupled cells on a line take runs of cells.
        let line = |r: usize| {
            let dim = IxDyn(&[200]);
            let mut b = NetworkBuilder::new(dim.clone(), Execution::Serial).unwrap();
            b.layer(Array::zeros(dim), Output::Saturation, Boundary::Periodic)
                .unwrap();
            let a = CloningTemplate::from_fn(Moore(r).offsets(1).unwrap(), |_| 0.1);
            b.feedback(0, 0, &a).unwrap();
            b.build().unwrap()
        };
        assert!(!rk4(line(1)));
        assert!(rk4(line(0)));
        let lattice = |shape: &[usize], extra: &dyn Fn(&mut NetworkBuilder<f32, IxDyn>)| {
            let dim = IxDyn(shape);
            let mut b = NetworkBuilder::new(dim.clone(), Execution::Serial).unwrap();
            b.layer(
                Array::zeros(dim.clone()),
                Output::Saturation,
                Boundary::ZeroFlux,
            )
            .unwrap();
            let a = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |_| 0.1);
            b.feedback(0, 0, &a).unwrap();
            extra(&mut b);
            b.build().unwrap()
        };
        let plane = |extra: &dyn Fn(&mut NetworkBuilder<f32, IxDyn>)| lattice(&shape, extra);
        assert!(rk4(plane(&|_| {})));
        let a = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |_| 0.1);
        assert!(!rk4(plane(&|b| {
            b.delayed_feedback(0, 0, &a, 0.5).unwrap();
        })));
        assert!(!rk4(plane(&|b| {
            let f = crate::Piecewise::constant(0.5);
            let argument = crate::Argument::Value(crate::Operand::Output(0));
            let i = crate::Interaction::new(argument, [(vec![0, 1], f)]);
            b.interaction(0, i).unwrap();
        })));
        assert!(!rk4(plane(&|b| {
            let dim = IxDyn(&shape);
            b.layer(Array::zeros(dim), Output::Saturation, Boundary::Periodic)
                .unwrap();
        })));
        // Rows so long that no band of 12 fits the cache budget.
        assert!(!rk4(lattice(&[64, 40_000], &|_| {})));
        assert!(rk4(lattice(&[64, 2_000], &|_| {})));
        // Euler and Dormand–Prince keep their own steps.
        let net = network(&shape, 1, false, 5, Execution::Serial).unwrap();
        assert!(!net.continuous(Integrator::Euler, 0.1).unwrap().is_banded());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// The banded step, serial and parallel, cut into bands of 1 to 6 slabs, gives the
        /// stage-by-stage step's states and residuals bit for bit.
        #[test]
        fn banded_rk4_steps_match_the_stage_by_stage_steps(
            shape in shape(),
            layers in 1usize..4,
            periodic in any::<bool>(),
            uncoupled in any::<bool>(),
            seed in any::<u64>(),
            band in 1usize..7,
            dt in 0.02f64..0.4,
        ) {
            // Uncoupled cells (every template of radius 0) take runs of cells, not bands.
            let radius = if uncoupled { 0 } else { 2 };
            let net = |exec| network_within(&shape, layers, periodic, radius, seed, exec);
            let Some(serial) = net(Execution::Serial) else {
                return Ok(());
            };
            let stages = trace(serial.continuous(Integrator::Rk4, dt).unwrap().unbanded(), 3);
            for exec in [Execution::Serial, Execution::Parallel] {
                let banded = net(exec).unwrap().continuous(Integrator::Rk4, dt).unwrap();
                let banded = banded.banded(band).expect("a linear network runs banded");
                prop_assert_eq!(&trace(banded, 3), &stages, "{:?}", exec);
            }
        }
    }
}
