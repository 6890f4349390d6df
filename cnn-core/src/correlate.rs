//! One-shot correlations and bias maps.

use crate::boundary::Boundary;
use crate::cell::Real;
use crate::error::CoreError;
use crate::execution::{Execution, for_each_row};
use crate::grid::Halo;
use crate::kernel::Kernel;
use crate::semiring::{Semiring, SumProduct};
use crate::template::Template;
use crate::window::RowWindow;
use ndarray::{Array, ArrayView, Dimension};

/// The correlation `out_c = ⊕_k w_k ⊗ src_{c + o_k}` of `src` with `template` over the
/// semiring `S`, reading `boundary` beyond the edge.
///
/// ```
/// use cnn_core::{correlate, Boundary, CloningTemplate, Execution, SumProduct};
/// use ndarray::arr1;
/// // Correlation, not convolution: weight on the east tap reads the east neighbour.
/// let east = CloningTemplate::from_dense(arr1(&[0.0, 0.0, 1.0]).view())?;
/// let out = correlate::<SumProduct, _, _>(&east, arr1(&[1.0, 2.0, 3.0]).view(), Boundary::Fixed(0.0), Execution::Serial)?;
/// assert_eq!(out, arr1(&[2.0, 3.0, 0.0]));
/// # Ok::<(), cnn_core::CoreError>(())
/// ```
///
/// # Errors
/// Shape, dimension and non-finite weight errors, or a periodic axis narrower than the template.
pub fn correlate<S: Semiring<T>, T: Real, D: Dimension>(
    template: &impl Template<T>,
    src: ArrayView<'_, T, D>,
    boundary: Boundary<T>,
    exec: Execution,
) -> Result<Array<T, D>, CoreError> {
    correlate_from::<S, T, D>(template, src, boundary, exec, S::zero(), "correlated array")
}

/// The bias map `w = B⊛u + z` of a Chua–Yang CNN: constant in time, so computed once.
///
/// # Errors
/// As for [`correlate`].
pub fn bias_map<T: Real, D: Dimension>(
    b: &impl Template<T>,
    u: ArrayView<'_, T, D>,
    z: T,
    input_boundary: Boundary<T>,
    exec: Execution,
) -> Result<Array<T, D>, CoreError> {
    correlate_from::<SumProduct, T, D>(b, u, input_boundary, exec, z, "input u")
}

fn correlate_from<S: Semiring<T>, T: Real, D: Dimension>(
    template: &impl Template<T>,
    src: ArrayView<'_, T, D>,
    boundary: Boundary<T>,
    exec: Execution,
    init: T,
    what: &'static str,
) -> Result<Array<T, D>, CoreError> {
    let shape = src.shape().to_vec();
    let kernel = Kernel::compile::<S>(template, &shape)?;
    // A source in standard order is read where it lies; any other is copied first.
    let copy;
    let flat: &[T] = match src.as_slice() {
        Some(flat) => {
            crate::rule::check_per_cell(what, &shape, src.view())?;
            flat
        }
        None => {
            copy = crate::rule::per_cell(what, &shape, src.view())?;
            &copy
        }
    };
    let mut halo = Halo::new(&shape, &kernel.offsets.radius(), boundary, T::zero())?;
    halo.fill_from(flat, |x, out| out.copy_from_slice(x), exec);
    let taps: Vec<isize> = kernel
        .offsets
        .iter()
        .map(|o| halo.geom.tap_offset(o))
        .collect();
    let mut out = vec![init; flat.len()];
    let geom = &halo.geom;
    for_each_row(
        exec,
        &mut out,
        geom.cols,
        #[inline(always)]
        |row, acc| {
            let window = RowWindow {
                halo: &halo.data,
                taps: &taps,
                base: geom.row_base(row),
                first_cell: row * geom.cols,
                len: geom.cols,
                shape: &geom.shape,
            };
            kernel.accumulate_row::<S>(acc, &window);
            0.0
        },
    );
    Array::from_shape_vec(src.raw_dim(), out).map_err(|_| CoreError::TooLarge { shape })
}
