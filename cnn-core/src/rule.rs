//! Discrete-time local rules: `x(t+1) = rule(neighbourhood of x(t))`.

use crate::cell::{Cell, Real};
use crate::error::CoreError;
use crate::kernel::Kernel;
use crate::neighbourhood::{Neighbourhood, Offsets};
use crate::output::Output;
use crate::semiring::{MaxPlus, Semiring, SumProduct};
use crate::template::Template;
use crate::window::{RowWindow, Window};
use ndarray::{ArrayView, Dimension};

/// A synchronous local rule: the new value of a cell from the values around it.
///
/// Required: [`LocalRule::neighbourhood`] and [`LocalRule::next`]. A rule that vectorises
/// overrides [`LocalRule::next_row`], which must compute exactly what `next` computes, with the
/// same arithmetic in the same order: the dense schedule calls `next_row` and the active-set
/// schedule calls `next`, and the two are promised to agree bit for bit.
///
/// The rule sees `source(x)` of its neighbours (for example `|x|` in the paper's eq. 10) and its
/// own current state `x`.
pub trait LocalRule<T: Cell>: Sync {
    /// The offsets the rule reads, in the order of the window's taps.
    fn neighbourhood(&self) -> &Offsets;

    /// The next value of one cell.
    fn next(&self, current: T, window: &Window<'_, T>) -> T;

    /// The next values of a whole row: `out[j] = next(current[j], window.cell(j))`.
    #[inline(always)]
    fn next_row(&self, current: &[T], window: &RowWindow<'_, T>, out: &mut [T]) {
        for (j, (o, &c)) in out.iter_mut().zip(current).enumerate() {
            *o = self.next(c, &window.cell(j));
        }
    }

    /// The value neighbours read for a state `x`. Defaults to `x` itself.
    fn source(&self, x: T) -> T {
        x
    }

    /// [`LocalRule::source`] over a row: `out[i] = source(x[i])`.
    #[inline(always)]
    fn source_row(&self, x: &[T], out: &mut [T]) {
        for (o, &v) in out.iter_mut().zip(x) {
            *o = self.source(v);
        }
    }

    /// Whether [`LocalRule::source`] is the identity, so that a schedule may keep the state
    /// itself in its halo buffers. Defaults to `false`; return `true` only if `source` is
    /// not overridden (or is the identity).
    fn source_is_identity(&self) -> bool {
        false
    }

    /// Checks that `cell` is a state of the rule; by default every value is. The simulators
    /// call it on every cell of the initial state and on every `set_cell`, and report a
    /// refusal as [`CoreError::InvalidState`] naming the cell.
    ///
    /// # Errors
    /// The states the rule has, in words ("0 or 1").
    fn check_state(&self, cell: T) -> Result<(), String> {
        let _ = cell;
        Ok(())
    }

    /// Checks that the rule's per-cell data fits a lattice of this shape.
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] naming both shapes.
    fn check_shape(&self, shape: &[usize]) -> Result<(), CoreError> {
        let _ = shape;
        Ok(())
    }
}

impl<T: Cell, R: LocalRule<T> + ?Sized> LocalRule<T> for &R {
    fn neighbourhood(&self) -> &Offsets {
        (**self).neighbourhood()
    }
    fn next(&self, current: T, window: &Window<'_, T>) -> T {
        (**self).next(current, window)
    }
    #[inline(always)]
    fn next_row(&self, current: &[T], window: &RowWindow<'_, T>, out: &mut [T]) {
        (**self).next_row(current, window, out)
    }
    fn source(&self, x: T) -> T {
        (**self).source(x)
    }
    #[inline(always)]
    fn source_row(&self, x: &[T], out: &mut [T]) {
        (**self).source_row(x, out)
    }
    fn source_is_identity(&self) -> bool {
        (**self).source_is_identity()
    }
    fn check_shape(&self, shape: &[usize]) -> Result<(), CoreError> {
        (**self).check_shape(shape)
    }
    fn check_state(&self, cell: T) -> Result<(), String> {
        (**self).check_state(cell)
    }
}

/// A local rule given by a closure: the general finite-state automaton.
///
/// ```
/// use cnn_core::{FnRule, Moore};
/// // Conway's Life on booleans; tap 4 of the 3×3 Moore neighbourhood is the centre.
/// let life = FnRule::new(Moore(1), 2, |alive: bool, w: &cnn_core::Window<'_, bool>| {
///     let n = w.iter().filter(|&b| b).count() - usize::from(alive);
///     n == 3 || (alive && n == 2)
/// })?;
/// # Ok::<(), cnn_core::CoreError>(())
/// ```
#[derive(Clone)]
pub struct FnRule<F> {
    offsets: Offsets,
    f: F,
}

impl<F> FnRule<F> {
    /// A rule over `neighbourhood` on `ndim` axes.
    ///
    /// # Errors
    /// The neighbourhood's error.
    pub fn new(neighbourhood: impl Neighbourhood, ndim: usize, f: F) -> Result<Self, CoreError> {
        Ok(FnRule {
            offsets: neighbourhood.offsets(ndim)?,
            f,
        })
    }
}

impl<F> std::fmt::Debug for FnRule<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FnRule")
            .field("offsets", &self.offsets)
            .finish_non_exhaustive()
    }
}

impl<T: Cell, F: Fn(T, &Window<'_, T>) -> T + Sync> LocalRule<T> for FnRule<F> {
    fn neighbourhood(&self) -> &Offsets {
        &self.offsets
    }
    fn next(&self, current: T, window: &Window<'_, T>) -> T {
        (self.f)(current, window)
    }
    fn source_is_identity(&self) -> bool {
        true
    }
}

/// Flattens a per-cell array into C order after checking its shape and values.
pub(crate) fn per_cell<T: Cell, D: Dimension>(
    what: &'static str,
    shape: &[usize],
    values: ArrayView<'_, T, D>,
) -> Result<Vec<T>, CoreError> {
    if values.shape() != shape {
        return Err(CoreError::ShapeMismatch {
            what,
            expected: shape.to_vec(),
            found: values.shape().to_vec(),
        });
    }
    if let Some((flat, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(CoreError::NonFiniteValue {
            what,
            cell: crate::grid::unravel(flat, shape),
            value: v.to_f64(),
        });
    }
    Ok(values.iter().copied().collect())
}

/// Whether `v` can be a cell's floor: a number or −∞ ("no floor"), not NaN or +∞.
pub(crate) fn is_floor<T: Real>(v: T) -> bool {
    !v.is_nan() && v != T::infinity()
}

/// The (max, +) diffusion rule of the paper, with its inputs:
///
/// `x_ij(t+1) = u_ij · max(v_ij, max_kl (w_kl + f(x_kl)))`, except on fixed cells, which keep
/// their value.
///
/// - With `f` = identity, `w = −dist` (the paper's eq. 3), `u ∈ {0, 1}`, no `v` and the goal fixed
///   at G, this is eq. 6.
/// - With `f = |·|` ([`Output::Abs`]), `u ∈ {1, 0, −1}` and `v = G` at the goal, it is eq. 10.
///
/// Without a gain `u` is 1 everywhere; without a floor `v` is −∞. A cell whose gain is 0 is 0.
///
/// ```
/// use cnn_core::{CloningTemplate, MaxPlusRule, Moore, Synchronous, Stepper, StepperExt, Stop, Execution};
/// use ndarray::Array1;
/// // A 1-D corridor: unit steps, the goal held at 10 in cell 0.
/// let a = CloningTemplate::from_fn(Moore(1), 1, |o| if o[0] == 0 { 0.0 } else { -1.0 })?;
/// let mut fixed = Array1::from_elem(5, false);
/// fixed[0] = true;
/// let rule = MaxPlusRule::new(&a, ndarray::Ix1(5))?.with_fixed(fixed.view())?;
/// let mut x0 = Array1::<f64>::zeros(5);
/// x0[0] = 10.0;
/// let mut sim = Synchronous::new(rule, x0, cnn_core::Boundary::Fixed(0.0), Execution::Serial)?;
/// sim.run_until_stable(&Stop::new(0.0, 100)?)?;
/// assert_eq!(sim.state().to_vec(), vec![10.0, 9.0, 8.0, 7.0, 6.0]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MaxPlusRule<T> {
    pub(crate) kernel: Kernel<T>,
    shape: Vec<usize>,
    output: Output,
    pub(crate) gain: Option<Vec<T>>,
    pub(crate) floor: Option<Vec<T>>,
    pub(crate) fixed: Option<Vec<bool>>,
}

impl<T: Real> MaxPlusRule<T> {
    /// The rule for `template` on a lattice of shape `shape`, with `f` = identity, `u = 1`,
    /// no floor and no fixed cells. Weights of −∞ mean "no link".
    ///
    /// # Errors
    /// Shape, dimension or non-finite weight errors.
    pub fn new<D: Dimension>(template: &impl Template<T>, shape: D) -> Result<Self, CoreError> {
        let shape = shape.slice().to_vec();
        crate::grid::cell_count(&shape)?;
        Ok(MaxPlusRule {
            kernel: Kernel::compile::<MaxPlus>(template, &shape)?,
            shape,
            output: Output::Identity,
            gain: None,
            floor: None,
            fixed: None,
        })
    }

    /// The output function `f` applied to the neighbours' states.
    pub fn with_output(mut self, output: Output) -> Self {
        self.output = output;
        self
    }

    /// The gain `u` (the paper's eqs. 5, 9, 12, 14).
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] or [`CoreError::NonFiniteValue`].
    pub fn with_gain<D: Dimension>(mut self, u: ArrayView<'_, T, D>) -> Result<Self, CoreError> {
        self.gain = Some(per_cell("gain u", &self.shape, u)?);
        Ok(self)
    }

    /// The floor `v` (the paper's eqs. 8, 11, 13, 15).
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] or [`CoreError::NonFiniteValue`].
    pub fn with_floor<D: Dimension>(mut self, v: ArrayView<'_, T, D>) -> Result<Self, CoreError> {
        self.floor = Some(per_cell("floor v", &self.shape, v)?);
        Ok(self)
    }

    /// The fixed-state mask: cells where it is `true` keep their value.
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`].
    pub fn with_fixed<D: Dimension>(
        mut self,
        mask: ArrayView<'_, bool, D>,
    ) -> Result<Self, CoreError> {
        self.fixed = Some(per_cell("fixed mask", &self.shape, mask)?);
        Ok(self)
    }

    /// Sets the gain u of the cell at `index` (`&[i, j]` on a 2-D lattice), for a dynamic
    /// world. Then tell an active-set schedule that the cell changed
    /// ([`crate::ActiveSet::touch`]); [`crate::Ordered::set_gain`] does both.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] or [`CoreError::DimensionMismatch`] for a bad index,
    /// [`CoreError::NonFiniteValue`] for a NaN or infinite gain.
    pub fn set_gain(&mut self, index: &[usize], u: T) -> Result<(), CoreError> {
        let cell = self.checked("gain u", index, u, crate::Cell::is_finite(u))?;
        self.gain_mut()[cell] = u;
        Ok(())
    }

    /// Sets the floor v of the cell at `index`; −∞ means no floor.
    ///
    /// # Errors
    /// As for [`MaxPlusRule::set_gain`]; NaN and +∞ are refused.
    pub fn set_floor(&mut self, index: &[usize], v: T) -> Result<(), CoreError> {
        let cell = self.checked("floor v", index, v, is_floor(v))?;
        self.floor_mut()[cell] = v;
        Ok(())
    }

    /// Fixes the cell at `index` (it keeps its value) or frees it.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] or [`CoreError::DimensionMismatch`] for a bad index.
    pub fn set_fixed(&mut self, index: &[usize], fixed: bool) -> Result<(), CoreError> {
        let cell = crate::grid::ravel(index, &self.shape)?;
        self.fixed_mut()[cell] = fixed;
        Ok(())
    }

    /// The C-order position of `index`, once `value` has passed its check.
    fn checked(
        &self,
        what: &'static str,
        index: &[usize],
        value: T,
        ok: bool,
    ) -> Result<usize, CoreError> {
        let cell = crate::grid::ravel(index, &self.shape)?;
        if ok {
            Ok(cell)
        } else {
            Err(CoreError::NonFiniteValue {
                what,
                cell: index.to_vec(),
                value: value.to_f64(),
            })
        }
    }

    /// The gain of every cell in C order (created as all ones if there was none).
    pub(crate) fn gain_mut(&mut self) -> &mut [T] {
        let n = self.kernel_len();
        self.gain.get_or_insert_with(|| vec![T::one(); n])
    }

    /// The floor of every cell in C order (created as all −∞ if there was none).
    pub(crate) fn floor_mut(&mut self) -> &mut [T] {
        let n = self.kernel_len();
        self.floor.get_or_insert_with(|| vec![T::neg_infinity(); n])
    }

    /// The fixed-state mask in C order (created as all `false` if there was none).
    pub(crate) fn fixed_mut(&mut self) -> &mut [bool] {
        let n = self.kernel_len();
        self.fixed.get_or_insert_with(|| vec![false; n])
    }

    /// The output function applied to the neighbours.
    pub fn output(&self) -> Output {
        self.output
    }

    /// The lattice shape the rule was built for.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// What the rule gives the cell of `window` if the cell were open (gain 1):
    /// `max(v, max_kl (w_kl + f(x_kl)))`, the floor and every tap, centre included; a fixed
    /// cell keeps its value, `f(current)` as its neighbours read it.
    pub(crate) fn open_value(&self, current: T, window: &Window<'_, T>) -> T {
        if self.fixed.as_ref().is_some_and(|f| f[window.cell]) {
            return self.output.apply(current);
        }
        let acc = self
            .kernel
            .accumulate_cell::<MaxPlus>(T::neg_infinity(), window);
        match &self.floor {
            Some(v) => <MaxPlus as Semiring<T>>::add(v[window.cell], acc),
            None => acc,
        }
    }

    fn kernel_len(&self) -> usize {
        self.shape.iter().product()
    }

    #[inline(always)]
    fn finish(&self, cell: usize, current: T, acc: T) -> T {
        let m = match &self.floor {
            Some(v) => <MaxPlus as Semiring<T>>::add(v[cell], acc),
            None => acc,
        };
        let y = match &self.gain {
            Some(u) => {
                let u = u[cell];
                if u == T::zero() { T::zero() } else { u * m }
            }
            None => m,
        };
        match &self.fixed {
            Some(f) if f[cell] => current,
            _ => y,
        }
    }

    /// [`MaxPlusRule::finish`] over the block `out` of a row whose first cell is `first`,
    /// starting `start` cells in: one loop per step, so that every loop vectorises.
    #[inline(always)]
    fn finish_block(&self, first: usize, current: &[T], start: usize, out: &mut [T]) {
        let at = first + start;
        let len = out.len();
        if let Some(v) = &self.floor {
            for (o, &v) in out.iter_mut().zip(&v[at..at + len]) {
                *o = <MaxPlus as Semiring<T>>::add(v, *o);
            }
        }
        if let Some(u) = &self.gain {
            for (o, &u) in out.iter_mut().zip(&u[at..at + len]) {
                *o = if u == T::zero() { T::zero() } else { u * *o };
            }
        }
        if let Some(f) = &self.fixed {
            for ((o, &c), &f) in out
                .iter_mut()
                .zip(&current[start..start + len])
                .zip(&f[at..at + len])
            {
                if f {
                    *o = c;
                }
            }
        }
    }
}

impl<T: Real> LocalRule<T> for MaxPlusRule<T> {
    fn neighbourhood(&self) -> &Offsets {
        &self.kernel.offsets
    }

    #[inline]
    fn next(&self, current: T, window: &Window<'_, T>) -> T {
        let acc = self
            .kernel
            .accumulate_cell::<MaxPlus>(T::neg_infinity(), window);
        self.finish(window.cell, current, acc)
    }

    #[inline(always)]
    fn next_row(&self, current: &[T], window: &RowWindow<'_, T>, out: &mut [T]) {
        let first = window.first_cell;
        if self.kernel.can_block() {
            // Fused: each block is computed and finished in registers, and stored once.
            self.kernel.blocked::<MaxPlus>(
                out,
                window,
                Some(T::neg_infinity()),
                #[inline(always)]
                |start, out| self.finish_block(first, current, start, out),
            );
        } else {
            out.fill(T::neg_infinity());
            self.kernel.accumulate_row::<MaxPlus>(out, window);
            self.finish_block(first, current, 0, out);
        }
    }

    fn source(&self, x: T) -> T {
        self.output.apply(x)
    }

    #[inline(always)]
    fn source_row(&self, x: &[T], out: &mut [T]) {
        self.output.apply_slice(x, out);
    }

    fn source_is_identity(&self) -> bool {
        self.output == Output::Identity
    }

    fn check_shape(&self, shape: &[usize]) -> Result<(), CoreError> {
        check_same(shape, &self.shape)
    }
}

fn check_same(lattice: &[usize], rule: &[usize]) -> Result<(), CoreError> {
    if lattice == rule {
        Ok(())
    } else {
        Err(CoreError::ShapeMismatch {
            what: "rule",
            expected: lattice.to_vec(),
            found: rule.to_vec(),
        })
    }
}

/// A single-layer discrete-time CNN: `x(t+1) = Σ_kl a_kl·f(x_kl) + w`, where `w = B⊛u + z`
/// is a bias map (see [`crate::bias_map`]). Fixed cells keep their value.
#[derive(Debug, Clone, PartialEq)]
pub struct DtCnnRule<T> {
    kernel: Kernel<T>,
    shape: Vec<usize>,
    output: Output,
    bias: Vec<T>,
    fixed: Option<Vec<bool>>,
}

impl<T: Real> DtCnnRule<T> {
    /// The rule for feedback template `a` and bias map `w` (whose shape is the lattice's).
    ///
    /// # Errors
    /// Shape, dimension or non-finite errors.
    pub fn new<D: Dimension>(
        a: &impl Template<T>,
        bias: ArrayView<'_, T, D>,
        output: Output,
    ) -> Result<Self, CoreError> {
        let shape = bias.shape().to_vec();
        crate::grid::cell_count(&shape)?;
        output.check()?;
        Ok(DtCnnRule {
            kernel: Kernel::compile::<SumProduct>(a, &shape)?,
            bias: per_cell("bias map", &shape, bias)?,
            shape,
            output,
            fixed: None,
        })
    }

    /// The fixed-state mask: cells where it is `true` keep their value.
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`].
    pub fn with_fixed<D: Dimension>(
        mut self,
        mask: ArrayView<'_, bool, D>,
    ) -> Result<Self, CoreError> {
        self.fixed = Some(per_cell("fixed mask", &self.shape, mask)?);
        Ok(self)
    }
}

impl<T: Real> LocalRule<T> for DtCnnRule<T> {
    fn neighbourhood(&self) -> &Offsets {
        &self.kernel.offsets
    }

    #[inline]
    fn next(&self, current: T, window: &Window<'_, T>) -> T {
        if self.fixed.as_ref().is_some_and(|f| f[window.cell]) {
            return current;
        }
        self.kernel
            .accumulate_cell::<SumProduct>(self.bias[window.cell], window)
    }

    #[inline(always)]
    fn next_row(&self, current: &[T], window: &RowWindow<'_, T>, out: &mut [T]) {
        let first = window.first_cell;
        let bias = &self.bias[first..first + out.len()];
        self.kernel
            .accumulate_row_from::<SumProduct>(out, bias, window);
        if let Some(f) = &self.fixed {
            for ((o, &c), &fixed) in out.iter_mut().zip(current).zip(&f[first..]) {
                if fixed {
                    *o = c;
                }
            }
        }
    }

    fn source(&self, x: T) -> T {
        self.output.apply(x)
    }

    #[inline(always)]
    fn source_row(&self, x: &[T], out: &mut [T]) {
        self.output.apply_slice(x, out);
    }

    fn source_is_identity(&self) -> bool {
        self.output == Output::Identity
    }

    fn check_shape(&self, shape: &[usize]) -> Result<(), CoreError> {
        check_same(shape, &self.shape)
    }
}
