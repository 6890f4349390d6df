//! Serial or parallel execution: the public [`Execution`] choice, the row passes that
//! honour it (`rows`), and the run-time choice of vector instructions (`simd`).

mod rows;
mod simd;

#[cfg(feature = "rayon")]
pub(crate) use rows::min_items;
pub(crate) use rows::{for_each_row, for_each_row_pair, max_residual, workers};
pub(crate) use simd::vectorised;
#[cfg(all(feature = "simd", test))]
pub(crate) use simd::{LEVEL, Level};

/// How a step spreads over the machine's cores.
///
/// Every parallel path has a serial twin. Each cell is computed by the same arithmetic in
/// both, so the results are bitwise equal; only the wall time differs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Execution {
    /// One thread.
    Serial,
    /// Rayon, split into bands of rows (serial when the crate is built without its default
    /// `rayon` feature).
    #[default]
    Parallel,
}
