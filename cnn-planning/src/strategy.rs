//! [proptest](https://docs.rs/proptest) strategies for planning inputs (the `proptest`
//! feature): grid maps with obstacles, with free cells to put goals and robots on.
//!
//! ```
//! use cnn_planning::strategy::map_with_free_cells;
//! use proptest::prelude::*;
//! proptest!(|((map, cells) in map_with_free_cells(4..12, 4..12, 0.3, 3))| {
//!     prop_assert_eq!(cells.len(), 3);
//!     prop_assert!(cells.iter().all(|&c| map.is_free(c)));
//! });
//! ```

use crate::error::Coord;
use crate::map::GridMap;
use ndarray::Array2;
use proptest::prelude::*;
use std::ops::Range;

/// A map of `rows × cols` cells (drawn from the ranges, which must start at 1 or more), each
/// cell an obstacle with probability `density`.
pub fn grid_map(
    rows: Range<usize>,
    cols: Range<usize>,
    density: f64,
) -> impl Strategy<Value = GridMap> {
    // A non-empty mask within the size limit: the filter never rejects.
    cnn_core::strategy::free_mask(rows, cols, density)
        .prop_filter_map("a valid map", |free| GridMap::new(free).ok())
}

/// A map as [`grid_map`], with `count` distinct cells made free (for goals and robots), in
/// random order. The map must have at least `count` cells.
pub fn map_with_free_cells(
    rows: Range<usize>,
    cols: Range<usize>,
    density: f64,
    count: usize,
) -> impl Strategy<Value = (GridMap, Vec<Coord>)> {
    cnn_core::strategy::free_mask(rows, cols, density).prop_flat_map(move |free| {
        let (r, c) = free.dim();
        let picks = proptest::sample::subsequence((0..r * c).collect::<Vec<_>>(), count.min(r * c))
            .prop_shuffle();
        (Just(free), picks).prop_filter_map(
            "a valid map",
            move |(mut free, picks): (Array2<bool>, Vec<usize>)| {
                let cells: Vec<Coord> = picks.iter().map(|&i| (i / c, i % c)).collect();
                for &cell in &cells {
                    free[cell] = true;
                }
                Some((GridMap::new(free).ok()?, cells))
            },
        )
    })
}
