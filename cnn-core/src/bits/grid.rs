//! The bit-packed 2-D lattice.

use crate::error::CoreError;
use ndarray::{Array2, ArrayView2};

/// A 2-D lattice of bits, row-major, each row padded to whole 64-bit words (padding bits 0).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BitGrid {
    pub(super) rows: usize,
    pub(super) cols: usize,
    pub(super) words: usize,
    pub(super) data: Vec<u64>,
}

impl BitGrid {
    /// The live cells of `cells` (any non-zero value is alive).
    ///
    /// # Errors
    /// [`CoreError::EmptyLattice`] for a lattice without cells.
    pub fn from_cells<T: Copy + PartialEq + Default>(
        cells: ArrayView2<'_, T>,
    ) -> Result<Self, CoreError> {
        let (rows, cols) = cells.dim();
        if rows == 0 || cols == 0 {
            return Err(CoreError::EmptyLattice {
                shape: vec![rows, cols],
            });
        }
        let words = cols.div_ceil(64);
        let mut data = vec![0u64; rows * words];
        let zero = T::default();
        for ((i, j), &c) in cells.indexed_iter() {
            if c != zero {
                data[i * words + j / 64] |= 1 << (j % 64);
            }
        }
        Ok(BitGrid {
            rows,
            cols,
            words,
            data,
        })
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Whether the cell at `(row, col)` is alive; `false` outside the lattice.
    pub fn get(&self, row: usize, col: usize) -> bool {
        row < self.rows
            && col < self.cols
            && (self.data[row * self.words + col / 64] >> (col % 64)) & 1 == 1
    }

    /// Live cells.
    pub fn population(&self) -> usize {
        self.data.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// The lattice as bytes: 1 alive, 0 dead.
    pub fn to_cells(&self) -> Array2<u8> {
        Array2::from_shape_fn((self.rows, self.cols), |(i, j)| u8::from(self.get(i, j)))
    }

    /// The packed words, `words_per_row` to a row.
    pub fn words(&self) -> &[u64] {
        &self.data
    }

    /// Words per row.
    pub fn words_per_row(&self) -> usize {
        self.words
    }

    /// The mask of the real (not padding) bits of a row's last word.
    pub(super) fn last_mask(&self) -> u64 {
        match self.cols % 64 {
            0 => u64::MAX,
            r => (1u64 << r) - 1,
        }
    }
}
