//! Cell indices in every form ndarray users write them.

use crate::error::CoreError;

/// The index of one lattice cell, in any of the forms ndarray users write: `(i, j)`,
/// `[i, j]`, `&[i, j]` or `&[usize]`, a `Dim`, or a bare `usize` on a line. Every method of
/// the engine that names one cell takes one; a list of cells is a slice of `D::Pattern`
/// (`&[(i, j)]` on `Ix2`), one of these forms, so that an empty list needs no annotation.
///
/// ```
/// use cnn_core::CellIndex;
/// # fn main() -> Result<(), cnn_core::CoreError> {
/// let shape = [3, 4];
/// assert_eq!((1, 2).flat(&shape)?, 6);
/// assert_eq!([1, 2].flat(&shape)?, 6);
/// assert_eq!((&[1usize, 2][..]).flat(&shape)?, 6);
/// assert!((3, 0).flat(&shape).is_err());
/// # Ok(())
/// # }
/// ```
pub trait CellIndex {
    /// Calls `f` with the index's coordinates, one an axis.
    fn with_coords<R>(&self, f: impl FnOnce(&[usize]) -> R) -> R;

    /// The C-order position of the cell in a lattice of shape `shape`.
    ///
    /// # Errors
    /// [`CoreError::DimensionMismatch`] when the index has another number of coordinates
    /// than the shape has axes, or [`CoreError::OutOfBounds`] naming the coordinates when
    /// one is outside the shape.
    fn flat(&self, shape: &[usize]) -> Result<usize, CoreError> {
        self.with_coords(|index| crate::grid::ravel(index, shape))
    }
}

impl CellIndex for usize {
    fn with_coords<R>(&self, f: impl FnOnce(&[usize]) -> R) -> R {
        f(&[*self])
    }
}

/// `usize`, whatever the identifier: one coordinate type per name in [`tuple_index`].
macro_rules! coordinate {
    ($t:ident) => {
        usize
    };
}

/// [`CellIndex`] for a tuple of as many `usize`s as the names given.
macro_rules! tuple_index {
    ($(($($t:ident),+)),*) => {$(
        impl CellIndex for ($(coordinate!($t),)+) {
            fn with_coords<R>(&self, visit: impl FnOnce(&[usize]) -> R) -> R {
                let ($($t,)+) = *self;
                visit(&[$($t),+])
            }
        }
    )*};
}
// ndarray's index patterns for two to six axes (`usize` is the pattern of one).
tuple_index!(
    (a, b),
    (a, b, c),
    (a, b, c, d),
    (a, b, c, d, e),
    (a, b, c, d, e, f)
);

impl<const N: usize> CellIndex for [usize; N] {
    fn with_coords<R>(&self, f: impl FnOnce(&[usize]) -> R) -> R {
        f(self)
    }
}

impl CellIndex for [usize] {
    fn with_coords<R>(&self, f: impl FnOnce(&[usize]) -> R) -> R {
        f(self)
    }
}

impl CellIndex for Vec<usize> {
    fn with_coords<R>(&self, f: impl FnOnce(&[usize]) -> R) -> R {
        f(self)
    }
}

macro_rules! dim_index {
    ($($d:ty),*) => {$(
        impl CellIndex for $d {
            fn with_coords<R>(&self, f: impl FnOnce(&[usize]) -> R) -> R {
                f(ndarray::Dimension::slice(self))
            }
        }
    )*};
}
dim_index!(
    ndarray::Ix1,
    ndarray::Ix2,
    ndarray::Ix3,
    ndarray::Ix4,
    ndarray::Ix5,
    ndarray::Ix6,
    ndarray::IxDyn
);

impl<C: CellIndex + ?Sized> CellIndex for &C {
    fn with_coords<R>(&self, f: impl FnOnce(&[usize]) -> R) -> R {
        (**self).with_coords(f)
    }
}

#[cfg(test)]
// The borrowed forms are what is tested.
#[allow(clippy::needless_borrows_for_generic_args)]
mod tests {
    use super::CellIndex;
    use crate::error::CoreError;
    use proptest::prelude::*;

    proptest! {
        /// Every form of a 2-D index names the same cell, `i·cols + j`, and is refused alike
        /// outside the lattice.
        #[test]
        fn every_form_names_the_same_cell(
            rows in 1usize..50, cols in 1usize..50, i in 0usize..60, j in 0usize..60,
        ) {
            let shape = [rows, cols];
            let want = (i < rows && j < cols).then_some(i * cols + j);
            // Through a generic argument, as the engine's methods take them.
            fn flat(index: impl CellIndex, shape: &[usize]) -> Result<usize, CoreError> {
                index.flat(shape)
            }
            let forms = [
                flat((i, j), &shape),
                flat([i, j], &shape),
                flat(&[i, j], &shape),
                flat(&[i, j][..], &shape),
                flat(vec![i, j], &shape),
                flat(ndarray::Ix2(i, j), &shape),
                flat(ndarray::IxDyn(&[i, j]), &shape),
                flat(&(i, j), &shape),
            ];
            for got in forms {
                match want {
                    Some(flat) => prop_assert_eq!(got.ok(), Some(flat)),
                    None => {
                        let refused = matches!(
                            got,
                            Err(CoreError::OutOfBounds { ref cell, .. }) if cell == &vec![i, j]
                        );
                        prop_assert!(refused, "{:?}", got);
                    }
                }
            }
        }
    }

    #[test]
    fn an_index_of_another_dimension_is_refused() {
        for got in [
            3usize.flat(&[4, 4]),
            (1, 2, 3).flat(&[4, 4]),
            [0; 4].flat(&[4, 4, 4]),
        ] {
            assert!(
                matches!(got, Err(CoreError::DimensionMismatch { .. })),
                "{got:?}"
            );
        }
        assert_eq!(3usize.flat(&[4]).ok(), Some(3));
    }
}
