//! The ordered exact schedule for monotone (max, +) rules: the fixed point of the synchronous
//! diffusion in one pass, processing the wavefront in order of value.

use crate::boundary::Boundary;
use crate::cell::Real;
use crate::error::CoreError;
use crate::execution::{Execution, max_residual};
use crate::grid::Scratch;
use crate::kernel::TapWeight;
use crate::output::Output;
use crate::rule::{LocalRule, MaxPlusRule};
use crate::run::Stepper;
use crate::schedule::Lattice;
use crate::semiring::MaxPlus;
use ndarray::{Array, ArrayView, Dimension};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The most buckets the bucket queue may use before the solver switches to a binary heap.
const MAX_BUCKETS: f64 = 65_536.0;

/// The exact schedule of a monotone [`MaxPlusRule`]: it computes, in one step, the state that
/// the dense synchronous schedule reaches at its fixed point (paper.md eq. 7).
///
/// A rule is monotone when its output is [`Output::Identity`] with gains in {0, 1}, or
/// [`Output::Abs`] with gains in {−1, 0, 1} (paper.md eq. 10, robots as −1), every weight is
/// ≤ 0 (a cost) or −∞, and the centre tap has weight 0 at every cell, so that no value ever
/// falls. From the first synchronous step on, a value then only rises, by the best path
/// from a source, and the solver finds those paths in order of value as Dijkstra's
/// algorithm does, with the same floating-point sums as the synchronous schedule: the
/// result is equal bit for bit.
///
/// # Complexity
/// One dense step, then O(N + E) with a bucket queue whose buckets are as wide as the smallest
/// positive cost (when the cost range spans at most 65 536 buckets), or O(E log N) with a
/// binary heap otherwise. N cells, E = N × taps. No per-cell allocation.
///
/// ```
/// use cnn_core::{Boundary, CloningTemplate, Execution, MaxPlusRule, Moore, Ordered, Stepper, Synchronous, StepperExt, Stop};
/// use ndarray::Array2;
/// let a = CloningTemplate::from_fn(Moore(1), 2, |o| -((o[0] * o[0] + o[1] * o[1]) as f64).sqrt())?;
/// let mut held = Array2::from_elem((20, 30), false);
/// held[(3, 4)] = true;
/// let rule = MaxPlusRule::new(&a, ndarray::Ix2(20, 30))?.with_fixed(held.view())?;
/// let mut x0 = Array2::zeros((20, 30));
/// x0[(3, 4)] = 1000.0;
/// let mut exact = Ordered::new(rule.clone(), x0.clone(), Boundary::Fixed(0.0), Execution::Serial)?;
/// exact.step();
/// let mut dense = Synchronous::new(rule, x0, Boundary::Fixed(0.0), Execution::Serial)?;
/// dense.run_until_stable(&Stop::new(0.0, 1000)?)?;
/// assert_eq!(exact.state(), dense.state());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct Ordered<T, D> {
    lat: Lattice<T, D, MaxPlusRule<T>>,
    loffsets: Vec<isize>,
    scratch: Scratch,
    /// The value each cell had when it was last expanded is current: one bit per cell.
    expanded: Vec<u64>,
    /// Cells that accept propagation (not fixed, gain ≠ 0): one bit per cell.
    open: Vec<u64>,
    buckets: Vec<Vec<u32>>,
    heap: BinaryHeap<Entry<T>>,
    solved: bool,
}

/// A heap entry ordered by value, largest first.
#[derive(Debug, Clone, Copy)]
struct Entry<T>(T, u32);

impl<T: Real> PartialEq for Entry<T> {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl<T: Real> Eq for Entry<T> {}
impl<T: Real> PartialOrd for Entry<T> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl<T: Real> Ord for Entry<T> {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0
            .partial_cmp(&o.0)
            .unwrap_or(Ordering::Equal)
            .then(o.1.cmp(&self.1))
    }
}

fn not_monotone(what: &'static str, value: f64) -> CoreError {
    CoreError::NotMonotone { what, value }
}

impl<T: Real, D: Dimension> Ordered<T, D> {
    /// The exact schedule of `rule` from `initial`, with `boundary` around the lattice.
    ///
    /// # Errors
    /// [`CoreError::NotMonotone`] naming the first offending setting, the lattice errors of
    /// [`crate::Synchronous::new`], or [`CoreError::TooLarge`] beyond 2³² cells.
    pub fn new(
        rule: MaxPlusRule<T>,
        initial: Array<T, D>,
        boundary: Boundary<T>,
        exec: Execution,
    ) -> Result<Self, CoreError> {
        check_monotone(&rule)?;
        if u32::try_from(initial.len()).is_err() {
            return Err(CoreError::TooLarge {
                shape: initial.shape().to_vec(),
            });
        }
        let lat = Lattice::new(rule, initial, boundary, exec)?;
        let loffsets = lat
            .rule
            .neighbourhood()
            .iter()
            .map(|o| lat.halo.geom.lattice_offset(o))
            .collect();
        let words = lat.state.len().div_ceil(64);
        Ok(Ordered {
            lat,
            loffsets,
            scratch: Scratch::default(),
            expanded: vec![0; words],
            open: vec![0; words],
            buckets: Vec::new(),
            heap: BinaryHeap::new(),
            solved: false,
        })
    }

    /// The current state: the initial state before the first step, the fixed point after.
    pub fn state(&self) -> ArrayView<'_, T, D> {
        self.lat.view()
    }

    /// The rule.
    pub fn rule(&self) -> &MaxPlusRule<T> {
        &self.lat.rule
    }

    /// The rule, for editing its inputs; the next step solves again from the current state.
    pub fn rule_mut(&mut self) -> &mut MaxPlusRule<T> {
        self.solved = false;
        &mut self.lat.rule
    }

    /// Overwrites the state of one cell; the next step solves again.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] when the index is outside the lattice.
    pub fn set_cell(&mut self, cell: usize, value: T) -> Result<(), CoreError> {
        let geom = &self.lat.halo.geom;
        if cell >= geom.len {
            return Err(CoreError::OutOfBounds {
                cell: vec![cell],
                shape: geom.shape.clone(),
            });
        }
        self.lat.state[cell] = value;
        let src = self.lat.rule.source(value);
        self.lat.halo.set(cell, src, &mut self.scratch);
        self.solved = false;
        Ok(())
    }

    /// Solves for the fixed point and returns the largest change from the state before.
    fn solve(&mut self) -> f64 {
        let before = self.lat.state.clone();
        let mut next = Vec::new();
        next.resize(before.len(), T::zero());
        self.lat.dense_step(&mut next);
        drop(next);
        let abs = self.lat.rule.output() == Output::Abs;
        // y = f(x): the values neighbours read. Work in place in the halo-free state vector.
        if abs {
            self.lat.state.iter_mut().for_each(|v| *v = v.abs());
        }
        self.expanded.iter_mut().for_each(|w| *w = 0);
        self.open.iter_mut().for_each(|w| *w = 0);
        for q in 0..self.lat.state.len() {
            if Self::accepts(&self.lat.rule, q) {
                self.open[q / 64] |= 1 << (q % 64);
            }
        }
        let (min_cost, max_cost) = cost_range(&self.lat.rule);
        let top = self
            .lat
            .state
            .iter()
            .copied()
            .fold(T::neg_infinity(), |m, v| if v > m { v } else { m });
        let buckets =
            if min_cost > 0.0 && max_cost.is_finite() && max_cost / min_cost <= MAX_BUCKETS {
                Some(((max_cost / min_cost).ceil() as usize + 2, min_cost))
            } else {
                None
            };
        match buckets {
            Some((count, width)) => self.run_buckets(top, count, width),
            None => self.run_heap(),
        }
        // Back from y to x: robots (u = −1) hold −y; fixed cells and u = 0 cells are as after
        // the first step.
        let rule = &self.lat.rule;
        let state = &mut self.lat.state;
        if abs {
            if let Some(gain) = &rule.gain {
                for (x, &u) in state.iter_mut().zip(gain) {
                    if u < T::zero() {
                        *x = u * *x;
                    }
                }
            }
        }
        if let Some(fixed) = &rule.fixed {
            for ((x, &f), &b) in state.iter_mut().zip(fixed).zip(&before) {
                if f {
                    *x = b;
                }
            }
        }
        let exec = self.lat.exec;
        let lat = &mut self.lat;
        lat.halo.fill_from(&lat.state, |x| lat.rule.source(x), exec);
        before.iter().zip(&self.lat.state).fold(0.0, |m, (&a, &b)| {
            max_residual(m, crate::Cell::distance(a, b))
        })
    }

    /// Whether cell `q` accepts propagation: not fixed and with a non-zero gain.
    #[inline]
    fn accepts(rule: &MaxPlusRule<T>, q: usize) -> bool {
        !rule.fixed.as_ref().is_some_and(|f| f[q])
            && rule.gain.as_ref().is_none_or(|g| g[q] != T::zero())
    }

    /// Relaxes every reader of `c`, calling `push` on each that improved.
    #[inline]
    fn relax(
        &mut self,
        c: usize,
        mut push: impl FnMut(&mut Vec<Vec<u32>>, &mut BinaryHeap<Entry<T>>, usize, T),
    ) {
        let yc = self.lat.state[c];
        let Ordered {
            lat,
            loffsets,
            scratch,
            expanded,
            open,
            buckets,
            heap,
            ..
        } = self;
        let rule = &lat.rule;
        let state = &mut lat.state;
        let offsets = rule.neighbourhood();
        lat.halo
            .for_each_reader(c, offsets, loffsets, scratch, &mut |q, k| {
                if !crate::kernel::bit(open, q) {
                    return;
                }
                let w = rule.kernel.weight_at::<MaxPlus>(k, q);
                let candidate = w + yc;
                if candidate > state[q] {
                    state[q] = candidate;
                    expanded[q / 64] &= !(1u64 << (q % 64));
                    push(buckets, heap, q, candidate);
                }
            });
    }

    /// Cells at or below this value cannot improve any reader with their first-step value:
    /// every value is at least the smallest one, `L`, and a link adds at most the largest
    /// non-centre weight, so a cell below `L − w_max` only matters once it has improved, when
    /// it is queued anyway.
    fn seed_threshold(&self) -> T {
        let low = self
            .lat
            .state
            .iter()
            .copied()
            .fold(T::infinity(), |m, v| if v < m { v } else { m });
        let (min_cost, _) = cost_range(&self.lat.rule);
        let w_max = if min_cost.is_finite() {
            crate::cell::real::<T>(-min_cost)
        } else {
            T::zero()
        };
        let zero_links = has_zero_cost(&self.lat.rule);
        let w_max = if zero_links { T::zero() } else { w_max };
        // Rounding in `low − w_max` must never make the threshold too high: step one ulp down.
        let t = low - w_max;
        if crate::Cell::is_finite(t) {
            t - t.abs() * T::epsilon() - T::min_positive_value()
        } else {
            T::neg_infinity()
        }
    }

    #[inline]
    fn take(&mut self, c: usize) -> bool {
        let (word, bit) = (c / 64, 1u64 << (c % 64));
        let fresh = self.expanded[word] & bit == 0;
        self.expanded[word] |= bit;
        fresh
    }

    fn run_buckets(&mut self, top: T, count: usize, width: f64) {
        // A power of two, so that the circular index is a mask.
        let count = count.next_power_of_two();
        let mask = count as u64 - 1;
        let inv = 1.0 / width;
        let top = crate::Cell::to_f64(top);
        let index = move |v: T| -> u64 { ((top - crate::Cell::to_f64(v)) * inv).max(0.0) as u64 };
        self.buckets.resize_with(count, Vec::new);
        self.buckets.iter_mut().for_each(Vec::clear);
        let mut live = 0usize;
        let seed = self.seed_threshold();
        for (c, &v) in self.lat.state.iter().enumerate() {
            if v > seed {
                self.buckets[(index(v) & mask) as usize].push(c as u32);
                live += 1;
            }
        }
        let mut current = 0u64;
        while live > 0 {
            let slot = (current & mask) as usize;
            while let Some(c) = self.buckets[slot].pop() {
                live -= 1;
                let c = c as usize;
                if !self.take(c) {
                    continue;
                }
                let mut pushed = 0;
                self.relax(c, |buckets, _, q, v| {
                    // A child never lands before the current bucket; rounding or a zero cost
                    // can put it in the current one, which is still being drained.
                    let b = index(v).max(current);
                    buckets[(b & mask) as usize].push(q as u32);
                    pushed += 1;
                });
                live += pushed;
            }
            current += 1;
        }
    }

    fn run_heap(&mut self) {
        self.heap.clear();
        let seed = self.seed_threshold();
        for (c, &v) in self.lat.state.iter().enumerate() {
            if v > seed {
                self.heap.push(Entry(v, c as u32));
            }
        }
        while let Some(Entry(_, c)) = self.heap.pop() {
            let c = c as usize;
            if !self.take(c) {
                continue;
            }
            self.relax(c, |_, heap, q, v| heap.push(Entry(v, q as u32)));
        }
    }
}

/// The smallest positive and the largest finite cost (−weight) over all taps except the centre.
fn cost_range<T: Real>(rule: &MaxPlusRule<T>) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi: f64 = 0.0;
    let mut see = |w: T| {
        let c = -crate::Cell::to_f64(w);
        if c.is_finite() {
            hi = hi.max(c);
            if c > 0.0 {
                lo = lo.min(c);
            }
        }
    };
    for k in 0..rule.kernel.weights.len() {
        if rule.kernel.offsets.get(k).iter().all(|&o| o == 0) {
            continue;
        }
        rule.kernel.tap_values(k).for_each(&mut see);
    }
    (lo, hi)
}

/// Whether some non-centre tap has weight exactly 0 somewhere.
fn has_zero_cost<T: Real>(rule: &MaxPlusRule<T>) -> bool {
    (0..rule.kernel.weights.len()).any(|k| {
        !rule.kernel.offsets.get(k).iter().all(|&o| o == 0)
            && rule.kernel.tap_values(k).any(|w| w == T::zero())
    })
}

fn check_monotone<T: Real>(rule: &MaxPlusRule<T>) -> Result<(), CoreError> {
    let abs = match rule.output() {
        Output::Identity => false,
        Output::Abs => true,
        _ => {
            return Err(not_monotone(
                "output function (only identity or abs)",
                f64::NAN,
            ));
        }
    };
    if let Some(gain) = &rule.gain {
        for &u in gain {
            let ok = u == T::zero() || u == T::one() || (abs && u == -T::one());
            if !ok {
                return Err(not_monotone(
                    "gain u (must be 0 or 1, or -1 with the abs output)",
                    crate::Cell::to_f64(u),
                ));
            }
        }
    }
    let centre = rule
        .kernel
        .offsets
        .centre()
        .ok_or_else(|| not_monotone("centre tap (missing)", f64::NAN))?;
    for k in 0..rule.kernel.weights.len() {
        let check = |w: T| {
            if k == centre {
                if w != T::zero() {
                    return Err(not_monotone(
                        "centre weight (must be 0)",
                        crate::Cell::to_f64(w),
                    ));
                }
            } else if w > T::zero() {
                return Err(not_monotone(
                    "weight (must be <= 0)",
                    crate::Cell::to_f64(w),
                ));
            }
            Ok(())
        };
        // A gated-off centre is a centre of weight −∞: values could fall there.
        if k == centre && matches!(rule.kernel.weights[k], TapWeight::Gated { .. }) {
            return Err(not_monotone("centre tap (gated)", f64::NAN));
        }
        rule.kernel.tap_values(k).try_for_each(check)?;
    }
    Ok(())
}

impl<T: Real, D: Dimension> Stepper for Ordered<T, D> {
    type Cell = T;

    /// Solves to the fixed point. A second step, with nothing changed, has residual 0.
    fn step(&mut self) -> f64 {
        let residual = if self.solved { 0.0 } else { self.solve() };
        self.solved = true;
        residual
    }

    fn steps(&self) -> usize {
        self.lat.steps
    }

    fn cells(&self) -> &[T] {
        &self.lat.state
    }

    fn shape(&self) -> &[usize] {
        &self.lat.halo.geom.shape
    }
}
