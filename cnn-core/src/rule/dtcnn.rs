//! The discrete-time CNN rule.

use super::local::{LocalRule, per_cell};
use crate::cell::Real;
use crate::error::CoreError;
use crate::kernel::Kernel;
use crate::neighbourhood::Offsets;
use crate::output::Output;
use crate::semiring::SumProduct;
use crate::template::Template;
use crate::window::{RowWindow, Window};
use ndarray::{ArrayView, Dimension};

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

    super::local::with_fixed_mask!();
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

    super::local::read_through_output!();
}
