//! Life-like rules (`B…/S…`) as bits.

use super::grid::BitGrid;
use super::slice::{Band, Counts, RowSums, any_chunk, band_rows, check_states, wraps};
use crate::boundary::Boundary;
use crate::error::CoreError;
use crate::execution::Execution;
use ndarray::{Array2, ArrayView2};

/// An outer-totalistic two-state rule on the Moore neighbourhood, stepped as bits: a dead
/// cell with `n` live neighbours is born when bit `n` of `birth` is set, a live one survives
/// when bit `n` of `survive` is set (Conway's Life: birth `1 << 3`, survive `1 << 2 | 1 << 3`).
///
/// ```
/// use cnn_core::{BitLife, Boundary, Execution};
/// use ndarray::arr2;
/// // A blinker on a 5 × 5 torus.
/// let cells = arr2(&[[0u8, 0, 0, 0, 0], [0, 0, 1, 0, 0], [0, 0, 1, 0, 0], [0, 0, 1, 0, 0], [0, 0, 0, 0, 0]]);
/// let mut life = BitLife::new(cells.view(), 1 << 3, 1 << 2 | 1 << 3, Boundary::Periodic, Execution::Serial)?;
/// life.step();
/// assert_eq!(life.cells().row(2).to_vec(), vec![0, 1, 1, 1, 0]);
/// life.step();
/// assert_eq!(life.cells(), cells);
/// # Ok::<(), cnn_core::CoreError>(())
/// ```
#[derive(Debug, Clone)]
pub struct BitLife {
    grid: BitGrid,
    next: Vec<u64>,
    /// Per row: the horizontal sum of three (low, high bit) and of two (low, high bit).
    birth: u16,
    survive: u16,
    torus: bool,
    exec: Execution,
    generation: usize,
}

impl BitLife {
    /// The rule `birth`/`survive` (bits 0–8) on `cells`, on a torus (`Boundary::Periodic`)
    /// or with dead cells outside (`Boundary::Fixed(0)`).
    ///
    /// # Errors
    /// [`CoreError::InvalidState`] for a cell that is not 0 or 1; [`CoreError::EmptyLattice`];
    /// [`CoreError::NeighbourhoodTooWide`] for a torus narrower
    /// than 3 cells; [`CoreError::UnsupportedBoundary`] for any other boundary.
    pub fn new(
        cells: ArrayView2<'_, u8>,
        birth: u16,
        survive: u16,
        boundary: Boundary<u8>,
        exec: Execution,
    ) -> Result<Self, CoreError> {
        check_states(cells, 1)?;
        let grid = BitGrid::from_cells(cells)?;
        let torus = wraps(boundary, &[(0, grid.rows), (1, grid.cols)])?;
        let n = grid.data.len();
        Ok(BitLife {
            grid,
            next: vec![0; n],
            birth: birth & 0x1ff,
            survive: survive & 0x1ff,
            torus,
            exec,
            generation: 0,
        })
    }

    /// One generation; returns whether any cell changed.
    pub fn step(&mut self) -> bool {
        let g = &self.grid;
        let words = g.words;
        let rows = g.rows;
        let rule = Counts::new(self.birth, self.survive);
        let row_sums = RowSums::of(g, self.torus);
        let shape = Band::of(g, self.torus);
        // Bands of rows: each keeps the horizontal sums of three rows as it slides down.
        let band_rows = band_rows(self.exec, rows);
        let run = |(b, out): (usize, &mut [u64])| shape.step(b * band_rows, out, &row_sums, &rule);
        let changed = any_chunk(self.exec, &mut self.next, band_rows * words, 1, run);
        std::mem::swap(&mut self.grid.data, &mut self.next);
        self.generation += 1;
        changed
    }

    /// Generations so far.
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// Live cells.
    pub fn population(&self) -> usize {
        self.grid.population()
    }

    /// The lattice as bytes: 1 alive, 0 dead.
    pub fn cells(&self) -> Array2<u8> {
        self.grid.to_cells()
    }

    /// The packed lattice.
    pub fn grid(&self) -> &BitGrid {
        &self.grid
    }
}
