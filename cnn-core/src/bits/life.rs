//! Life-like rules (`B…/S…`) as bits.

use super::grid::BitGrid;
use super::slice::{Band, Board, Counts, RowSums, any_chunk, band_rows, wraps};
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
    board: Board,
    birth: u16,
    survive: u16,
    torus: bool,
    exec: Execution,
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
        let board = Board::new(cells)?;
        let torus = wraps(boundary, &[(0, board.grid.rows), (1, board.grid.cols)])?;
        Ok(BitLife {
            board,
            birth: birth & 0x1ff,
            survive: survive & 0x1ff,
            torus,
            exec,
        })
    }

    /// One generation; returns whether any cell changed.
    pub fn step(&mut self) -> bool {
        let (exec, torus) = (self.exec, self.torus);
        let rule = Counts::new(self.birth, self.survive);
        self.board.advance(|g, next| {
            let row_sums = RowSums::of(g, torus);
            let shape = Band::of(g, torus);
            // Bands of rows: each keeps the horizontal sums of three rows as it slides down.
            let band_rows = band_rows(exec, g.rows);
            let run =
                |(b, out): (usize, &mut [u64])| shape.step(b * band_rows, out, &row_sums, &rule);
            any_chunk(exec, next, band_rows * g.words, 1, run)
        })
    }

    /// Generations so far.
    pub fn generation(&self) -> usize {
        self.board.generation
    }

    /// Live cells.
    pub fn population(&self) -> usize {
        self.board.grid.population()
    }

    /// The lattice as bytes: 1 alive, 0 dead.
    pub fn cells(&self) -> Array2<u8> {
        self.board.grid.to_cells()
    }

    /// The packed lattice.
    pub fn grid(&self) -> &BitGrid {
        &self.board.grid
    }
}
