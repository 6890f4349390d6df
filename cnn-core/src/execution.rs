//! Serial or parallel execution.

use rayon::prelude::*;

/// How a step spreads over the machine's cores.
///
/// Every parallel path has a serial twin. Each cell is computed by the same arithmetic in
/// both, so the results are bitwise equal; only the wall time differs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Execution {
    /// One thread.
    Serial,
    /// Rayon, split into bands of rows.
    #[default]
    Parallel,
}

/// The larger of two residuals, with NaN sticky so that divergence is never hidden.
#[inline]
pub(crate) fn max_residual(a: f64, b: f64) -> f64 {
    if a.is_nan() || b > a { b } else { a }
}

/// Calls `f(row, chunk)` on every row-sized chunk of `out` and returns the largest value `f`
/// returns (NaN sticky).
pub(crate) fn for_each_row<T, F>(exec: Execution, out: &mut [T], cols: usize, f: F) -> f64
where
    T: Send,
    F: Fn(usize, &mut [T]) -> f64 + Sync + Send,
{
    match exec {
        Execution::Serial => out
            .chunks_mut(cols)
            .enumerate()
            .map(|(i, row)| f(i, row))
            .fold(0.0, max_residual),
        Execution::Parallel => out
            .par_chunks_mut(cols)
            .with_min_len(4)
            .enumerate()
            .map(|(i, row)| f(i, row))
            .reduce(|| 0.0, max_residual),
    }
}
