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
    let job = Correlation {
        kernel: &kernel,
        flat,
        shape: &shape,
        boundary,
        init,
    };
    let out = if shape.len() >= 2 && !matches!(boundary, Boundary::Periodic) {
        job.banded::<S>(exec, BAND_CELLS)?
    } else {
        job.whole::<S>(exec)?
    };
    Array::from_shape_vec(src.raw_dim(), out).map_err(|_| CoreError::TooLarge { shape })
}

/// About how many cells a band of [`Correlation::banded`] takes: enough for the row kernels
/// to run long, few enough that a band's halo is a small part of a large lattice.
const BAND_CELLS: usize = 1 << 16;

/// A correlation to make: `kernel` over the lattice `flat` of shape `shape`, reading
/// `boundary` beyond its edge, each sum starting from `init`.
struct Correlation<'a, T> {
    kernel: &'a Kernel<T>,
    flat: &'a [T],
    shape: &'a [usize],
    boundary: Boundary<T>,
    init: T,
}

impl<T: Real> Correlation<'_, T> {
    /// The correlation through one halo around the whole lattice: for a periodic boundary,
    /// which reads across the lattice, and for one axis.
    fn whole<S: Semiring<T>>(&self, exec: Execution) -> Result<Vec<T>, CoreError> {
        let (kernel, flat, shape, boundary) = (self.kernel, self.flat, self.shape, self.boundary);
        let mut halo = Halo::new(shape, &kernel.offsets.radius(), boundary, T::zero())?;
        halo.fill_from(flat, |x, out| out.copy_from_slice(x), exec);
        let taps = halo_taps(kernel, &halo);
        let mut out = vec![self.init; flat.len()];
        let cols = halo.geom.cols;
        for_each_row(
            exec,
            &mut out,
            cols,
            #[inline(always)]
            |row, acc| {
                sum_row::<S, T>(kernel, &halo, &taps, row, row * cols, shape, acc);
                0.0
            },
        );
        Ok(out)
    }

    /// The correlation of a lattice of at least two axes, with a boundary that does not wrap,
    /// a band of axis-0 slabs at a time, about `band_cells` cells each: each band
    /// reads a halo of its own slabs and the `r` slabs either side of them (`r` the
    /// template's reach along axis 0), so that no padded copy of the whole lattice is ever
    /// made. A band's edge rows past the lattice's are the lattice's own boundary; those within
    /// it are real slabs, and the band's halo reads past them only for slabs outside the band.
    /// The sums are the whole lattice's, cell for cell.
    fn banded<S: Semiring<T>>(
        &self,
        exec: Execution,
        band_cells: usize,
    ) -> Result<Vec<T>, CoreError> {
        let (kernel, flat, shape) = (self.kernel, self.flat, self.shape);
        let mut out = vec![self.init; flat.len()];
        let (slabs, cols) = (shape[0], shape[shape.len() - 1]);
        if flat.is_empty() {
            return Ok(out);
        }
        let lslab = flat.len() / slabs;
        let per = (band_cells / lslab).max(1);
        let radius = kernel.offsets.radius();
        let reach = radius[0];
        let band = |b: usize, out: &mut [T]| -> Result<(), CoreError> {
            let (first, last) = (b * per, ((b + 1) * per).min(slabs));
            let (lo, hi) = (first.saturating_sub(reach), (last + reach).min(slabs));
            let mut sub = shape.to_vec();
            sub[0] = hi - lo;
            let mut halo = Halo::new(&sub, &radius, self.boundary, T::zero())?;
            halo.fill_from(
                &flat[lo * lslab..hi * lslab],
                |x, out| out.copy_from_slice(x),
                Execution::Serial,
            );
            let taps = halo_taps(kernel, &halo);
            // The band's first row in its halo: past the slabs read only as neighbours.
            let skip = (first - lo) * (lslab / cols);
            for (i, acc) in out.chunks_mut(cols).enumerate() {
                let first_cell = first * lslab + i * cols;
                crate::execution::vectorised(
                    #[inline(always)]
                    || sum_row::<S, T>(kernel, &halo, &taps, skip + i, first_cell, shape, acc),
                );
            }
            Ok(())
        };
        let chunk = per * lslab;
        match exec {
            #[cfg(feature = "rayon")]
            Execution::Parallel => {
                use rayon::prelude::*;
                out.par_chunks_mut(chunk)
                    .enumerate()
                    .try_for_each(|(b, out)| band(b, out))?;
            }
            _ => {
                for (b, out) in out.chunks_mut(chunk).enumerate() {
                    band(b, out)?;
                }
            }
        }
        Ok(out)
    }
}

/// `kernel`'s taps as offsets in `halo`.
fn halo_taps<T: Real>(kernel: &Kernel<T>, halo: &Halo<T>) -> Vec<isize> {
    kernel
        .offsets
        .iter()
        .map(|o| halo.geom.tap_offset(o))
        .collect()
}

/// Adds `kernel`'s sums over row `row` of `halo` (with `taps` its taps there) into `acc`:
/// the row whose first cell is `first_cell` of the lattice of shape `shape`, where the
/// kernel's weight maps are read.
#[inline(always)]
fn sum_row<S: Semiring<T>, T: Real>(
    kernel: &Kernel<T>,
    halo: &Halo<T>,
    taps: &[isize],
    row: usize,
    first_cell: usize,
    shape: &[usize],
    acc: &mut [T],
) {
    let window = RowWindow {
        halo: &halo.data,
        taps,
        base: halo.geom.row_base(row),
        first_cell,
        len: acc.len(),
        shape,
    };
    kernel.accumulate_row::<S>(acc, &window);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CloningTemplate, SumProduct};
    use proptest::prelude::*;

    /// The correlation cell by cell, straight from its definition: every tap's offset
    /// resolved through the boundary on each axis, the products summed in the taps' order.
    fn oracle(
        weights: &ndarray::ArrayD<f64>,
        src: &ndarray::ArrayD<f64>,
        boundary: Boundary<f64>,
    ) -> ndarray::ArrayD<f64> {
        let centre: Vec<isize> = weights.shape().iter().map(|&n| (n / 2) as isize).collect();
        ndarray::ArrayD::from_shape_fn(src.raw_dim(), |cell| {
            let mut sum = 0.0;
            for (tap, &w) in weights.indexed_iter() {
                let at: Option<Vec<usize>> = (0..src.ndim())
                    .map(|a| {
                        let q = cell[a] as isize + tap[a] as isize - centre[a];
                        boundary.resolve(q, src.shape()[a])
                    })
                    .collect();
                sum += w * match (at, boundary) {
                    (Some(at), _) => src[ndarray::IxDyn(&at)],
                    (None, Boundary::Fixed(v)) => v,
                    (None, _) => unreachable!("only a fixed boundary reads a value"),
                };
            }
            sum
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// In bands of every size, one slab up to the whole lattice, serially and in
        /// parallel, on two and three axes and every boundary, the correlation is the
        /// oracle's, exactly (small whole numbers, so no rounding can differ).
        #[test]
        fn bands_of_any_size_give_the_whole_correlation(
            three in any::<bool>(),
            shape in proptest::collection::vec(1usize..9, 3),
            reach in 0usize..3,
            seed in any::<u64>(),
            boundary in prop_oneof![
                Just(Boundary::ZeroFlux),
                Just(Boundary::Periodic),
                (-2i8..=2).prop_map(|v| Boundary::Fixed(f64::from(v))),
            ],
            band_cells in 1usize..200,
        ) {
            let shape = if three { shape } else { shape[..2].to_vec() };
            let mut rng = cnn_testkit::Rng::new(seed);
            let mut next = move || rng.below(7) as f64 - 3.0;
            let side = 2 * reach + 1;
            let weights = ndarray::ArrayD::from_shape_fn(vec![side; shape.len()], |_| next());
            let src = ndarray::ArrayD::from_shape_fn(shape.clone(), |_| next());
            let template = CloningTemplate::from_dense(weights.view()).unwrap();
            let kernel = Kernel::compile::<SumProduct>(&template, &shape).unwrap();
            let flat = src.as_slice().unwrap();
            let want = oracle(&weights, &src, boundary);
            // A periodic axis narrower than the template is refused by both.
            let job = Correlation { kernel: &kernel, flat, shape: &shape, boundary, init: 0.0 };
            let Ok(whole) = job.whole::<SumProduct>(Execution::Serial) else {
                return Ok(());
            };
            prop_assert_eq!(&whole, &want.as_slice().unwrap().to_vec());
            if matches!(boundary, Boundary::Periodic) {
                return Ok(());
            }
            for exec in [Execution::Serial, Execution::Parallel] {
                let got = job.banded::<SumProduct>(exec, band_cells).unwrap();
                prop_assert_eq!(&got, &whole, "{:?}, bands of {} cells", exec, band_cells);
            }
        }
    }
}
