//! The local rule trait, and the checks of per-cell inputs that the rules share.

use crate::cell::{Cell, Real};
use crate::error::CoreError;
use crate::neighbourhood::Offsets;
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

/// The four [`LocalRule`] methods of a rule whose neighbours read its `output` of the state
/// and whose per-cell data has the shape `shape` (two fields of that name): the same in every
/// such rule.
macro_rules! read_through_output {
    () => {
        fn source(&self, x: T) -> T {
            self.output.apply(x)
        }

        #[inline(always)]
        fn source_row(&self, x: &[T], out: &mut [T]) {
            self.output.apply_slice(x, out);
        }

        fn source_is_identity(&self) -> bool {
            self.output == crate::output::Output::Identity
        }

        fn check_shape(&self, shape: &[usize]) -> Result<(), crate::error::CoreError> {
            super::local::check_same(shape, &self.shape)
        }
    };
}
pub(crate) use read_through_output;

/// The `with_fixed` setter of a rule with a fixed-state mask (`fixed`) over per-cell data of
/// the shape `shape`.
macro_rules! with_fixed_mask {
    () => {
        /// The fixed-state mask: cells where it is `true` keep their value.
        ///
        /// # Errors
        /// [`CoreError::ShapeMismatch`](crate::CoreError::ShapeMismatch).
        pub fn with_fixed<D: ndarray::Dimension>(
            mut self,
            mask: ndarray::ArrayView<'_, bool, D>,
        ) -> Result<Self, crate::error::CoreError> {
            self.fixed = Some(super::local::per_cell("fixed mask", &self.shape, mask)?);
            Ok(self)
        }
    };
}
pub(crate) use with_fixed_mask;

/// Flattens a per-cell array into C order after checking its shape and values.
pub(crate) fn per_cell<T: Cell, D: Dimension>(
    what: &'static str,
    shape: &[usize],
    values: ArrayView<'_, T, D>,
) -> Result<Vec<T>, CoreError> {
    check_per_cell(what, shape, values.view())?;
    Ok(values.iter().copied().collect())
}

/// [`per_cell`] for an array given by value: its own buffer is taken when it holds the
/// cells in standard order and nothing else, so that no second copy is made (a buffer of
/// zeros fresh from the allocator then stays untouched until it is written).
pub(crate) fn per_cell_owned<T: Cell, D: Dimension>(
    what: &'static str,
    shape: &[usize],
    values: ndarray::Array<T, D>,
) -> Result<Vec<T>, CoreError> {
    check_per_cell(what, shape, values.view())?;
    if !values.is_standard_layout() {
        return Ok(values.iter().copied().collect());
    }
    let n = values.len();
    match values.into_raw_vec_and_offset() {
        (cells, Some(0) | None) if cells.len() == n => Ok(cells),
        (cells, offset) => {
            let first = offset.unwrap_or(0);
            Ok(cells[first..first + n].to_vec())
        }
    }
}

/// The checks of [`per_cell`] without the copy: the shape, and every value finite.
pub(crate) fn check_per_cell<T: Cell, D: Dimension>(
    what: &'static str,
    shape: &[usize],
    values: ArrayView<'_, T, D>,
) -> Result<(), CoreError> {
    if values.shape() != shape {
        return Err(CoreError::ShapeMismatch {
            what,
            expected: shape.to_vec(),
            found: values.shape().to_vec(),
        });
    }
    match values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((flat, v)) => Err(CoreError::NonFiniteValue {
            what,
            cell: crate::grid::unravel(flat, shape),
            value: v.to_f64(),
        }),
        None => Ok(()),
    }
}

/// Whether `v` can be a cell's floor: a number or −∞ ("no floor"), not NaN or +∞.
pub(crate) fn is_floor<T: Real>(v: T) -> bool {
    !v.is_nan() && v != T::infinity()
}

pub(crate) fn check_same(lattice: &[usize], rule: &[usize]) -> Result<(), CoreError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, Axis, Slice};

    /// An array given by value gives its cells in standard order however it lies: its own
    /// buffer, a slice of a larger one (an offset into it), or a transposed view made owned.
    #[test]
    fn owned_cells_come_in_standard_order() {
        let a = Array2::from_shape_fn((3, 4), |(i, j)| (10 * i + j) as f64);
        let want: Vec<f64> = a.iter().copied().collect();
        assert_eq!(per_cell_owned("a", &[3, 4], a.clone()).unwrap(), want);
        // Rows 1.. of a 4 × 4 array: standard layout, starting past the buffer's start.
        let big = Array2::from_shape_fn((4, 4), |(i, j)| (10 * i + j) as f64 - 10.0);
        let mut tail = big;
        tail.slice_axis_inplace(Axis(0), Slice::from(1..));
        let b = Array2::from_shape_fn((3, 4), |(i, j)| (10 * i + j) as f64);
        assert_eq!(
            per_cell_owned("b", &[3, 4], tail).unwrap(),
            b.iter().copied().collect::<Vec<_>>()
        );
        // A transposed array: not in standard layout, so copied in standard order.
        let t = Array2::from_shape_fn((4, 3), |(j, i)| (10 * i + j) as f64).reversed_axes();
        assert_eq!(per_cell_owned("t", &[3, 4], t).unwrap(), want);
        // The checks of per_cell still hold.
        assert!(per_cell_owned("bad", &[4, 3], a.clone()).is_err());
        let mut nan = a;
        nan[(1, 2)] = f64::NAN;
        assert!(per_cell_owned("nan", &[3, 4], nan).is_err());
    }
}
