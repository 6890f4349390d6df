//! Passes over the rows of a lattice, serial or on rayon's threads, and how residuals
//! combine.

use super::Execution;
use super::simd::vectorised;
#[cfg(feature = "rayon")]
use rayon::prelude::*;

/// The larger of two residuals, with NaN sticky on either side so that divergence is never
/// hidden (`f64::max` drops a NaN, and so did a comparison that only guarded its left side).
#[inline]
pub(crate) fn max_residual(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() || b > a {
        if a.is_nan() { a } else { b }
    } else {
        a
    }
}

/// The fewest cells a parallel task takes: below this, waking threads costs more than the
/// work (a 24 × 24 image stepped in parallel spent most of its time in the scheduler).
#[cfg(feature = "rayon")]
const MIN_TASK_CELLS: usize = 4096;

/// How many items of `cells_per_item` cells a parallel task takes at least: enough for
/// [`MIN_TASK_CELLS`] cells, and never fewer than `floor` items.
#[cfg(feature = "rayon")]
pub(crate) fn min_items(cells_per_item: usize, floor: usize) -> usize {
    (MIN_TASK_CELLS / cells_per_item.max(1)).max(floor)
}

/// How many workers a pass over `cells` cells splits into: one serially (or without the
/// `rayon` feature), else one per thread, each with at least [`MIN_TASK_CELLS`] cells.
#[cfg_attr(not(feature = "rayon"), allow(unused_variables))]
pub(crate) fn workers(exec: Execution, cells: usize) -> usize {
    match exec {
        #[cfg(feature = "rayon")]
        Execution::Parallel => rayon::current_num_threads()
            .min(cells.div_ceil(MIN_TASK_CELLS))
            .max(1),
        _ => 1,
    }
}

/// Calls `f(row, chunk)` on every row-sized chunk of `out` and returns the largest value `f`
/// returns (NaN sticky). In parallel each task takes at least [`MIN_TASK_CELLS`] cells (and 4
/// rows), so a small lattice runs as one task; the arithmetic is the same either way.
pub(crate) fn for_each_row<T, F>(exec: Execution, out: &mut [T], cols: usize, f: F) -> f64
where
    T: Send,
    F: Fn(usize, &mut [T]) -> f64 + Sync + Send,
{
    match exec {
        #[cfg(feature = "rayon")]
        Execution::Parallel => out
            .par_chunks_mut(cols)
            .with_min_len(min_items(cols, 4))
            .enumerate()
            .map(|(i, row)| {
                vectorised(
                    #[inline(always)]
                    || f(i, row),
                )
            })
            .reduce(|| 0.0, max_residual),
        _ => out
            .chunks_mut(cols)
            .enumerate()
            .map(|(i, row)| {
                vectorised(
                    #[inline(always)]
                    || f(i, row),
                )
            })
            .fold(0.0, max_residual),
    }
}

/// [`for_each_row`] over two buffers of the same length at once: `f(row, a_row, b_row)`.
pub(crate) fn for_each_row_pair<T, F>(
    exec: Execution,
    a: &mut [T],
    b: &mut [T],
    cols: usize,
    f: F,
) -> f64
where
    T: Send,
    F: Fn(usize, &mut [T], &mut [T]) -> f64 + Sync + Send,
{
    let run = |(i, (a, b)): (usize, (&mut [T], &mut [T]))| {
        vectorised(
            #[inline(always)]
            || f(i, a, b),
        )
    };
    match exec {
        #[cfg(feature = "rayon")]
        Execution::Parallel => a
            .par_chunks_mut(cols)
            .zip(b.par_chunks_mut(cols))
            .with_min_len(min_items(cols, 4))
            .enumerate()
            .map(run)
            .reduce(|| 0.0, max_residual),
        _ => a
            .chunks_mut(cols)
            .zip(b.chunks_mut(cols))
            .enumerate()
            .map(run)
            .fold(0.0, max_residual),
    }
}

#[cfg(test)]
mod tests {
    use super::max_residual;

    #[test]
    fn a_nan_residual_is_never_dropped() {
        for (a, b) in [
            (0.0, f64::NAN),
            (f64::NAN, 0.0),
            (f64::NAN, f64::NAN),
            (1.0, f64::NAN),
        ] {
            assert!(max_residual(a, b).is_nan(), "{a} {b}");
        }
        assert_eq!(max_residual(1.0, f64::INFINITY), f64::INFINITY);
        assert_eq!(max_residual(2.0, 1.0), 2.0);
        assert_eq!(max_residual(1.0, 2.0), 2.0);
        let folded = [0.0, 3.0, f64::NAN, 1.0]
            .into_iter()
            .fold(0.0, max_residual);
        assert!(folded.is_nan());
    }
}
