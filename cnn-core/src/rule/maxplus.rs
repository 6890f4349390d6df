//! The paper's (max, +) diffusion rule.

use super::local::{LocalRule, is_floor, per_cell};
use crate::cell::Real;
use crate::error::CoreError;
use crate::index::CellIndex;
use crate::kernel::Kernel;
use crate::neighbourhood::Offsets;
use crate::output::Output;
use crate::semiring::{MaxPlus, Semiring};
use crate::template::Template;
use crate::window::{RowWindow, Window};
use ndarray::{ArrayView, Dimension};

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
/// let a = CloningTemplate::from_fn(Moore(1).offsets(1)?, |o| if o[0] == 0 { 0.0 } else { -1.0 });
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

    super::local::with_fixed_mask!();

    /// Sets the gain u of the cell at `index` (a [`CellIndex`]: `(i, j)` on a 2-D lattice),
    /// for a dynamic world. Then tell an active-set schedule that the cell changed
    /// ([`crate::ActiveSet::touch`]); [`crate::Ordered::set_gain`] does both.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] or [`CoreError::DimensionMismatch`] for a bad index,
    /// [`CoreError::NonFiniteValue`] for a NaN or infinite gain.
    pub fn set_gain(&mut self, index: impl CellIndex, u: T) -> Result<(), CoreError> {
        let cell = self.checked("gain u", index, u, crate::Cell::is_finite(u))?;
        self.gain_mut()[cell] = u;
        Ok(())
    }

    /// Sets the floor v of the cell at `index`; −∞ means no floor.
    ///
    /// # Errors
    /// As for [`MaxPlusRule::set_gain`]; NaN and +∞ are refused.
    pub fn set_floor(&mut self, index: impl CellIndex, v: T) -> Result<(), CoreError> {
        let cell = self.checked("floor v", index, v, is_floor(v))?;
        self.floor_mut()[cell] = v;
        Ok(())
    }

    /// Fixes the cell at `index` (it keeps its value) or frees it.
    ///
    /// # Errors
    /// [`CoreError::OutOfBounds`] or [`CoreError::DimensionMismatch`] for a bad index.
    pub fn set_fixed(&mut self, index: impl CellIndex, fixed: bool) -> Result<(), CoreError> {
        let cell = index.flat(&self.shape)?;
        self.fixed_mut()[cell] = fixed;
        Ok(())
    }

    /// The C-order position of `index`, once `value` has passed its check.
    fn checked(
        &self,
        what: &'static str,
        index: impl CellIndex,
        value: T,
        ok: bool,
    ) -> Result<usize, CoreError> {
        let cell = index.flat(&self.shape)?;
        if ok {
            Ok(cell)
        } else {
            Err(CoreError::NonFiniteValue {
                what,
                cell: index.with_coords(<[usize]>::to_vec),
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

    super::local::read_through_output!();
}
