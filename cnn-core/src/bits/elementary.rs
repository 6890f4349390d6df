//! Wolfram's elementary rules as bits.

use super::slice::{Board, RowSums, any_chunk, wraps};
use crate::boundary::Boundary;
use crate::error::CoreError;
use crate::execution::Execution;

/// A Wolfram elementary rule (0–255) on a 1-D lattice of bits: the new cell is bit
/// `4·left + 2·centre + right` of the rule's number, 64 cells a word.
///
/// ```
/// use cnn_core::{BitElementary, Boundary, Execution};
/// use ndarray::arr1;
/// // Rule 90 from one live cell draws Sierpinski's triangle.
/// let mut ca = BitElementary::new(arr1(&[0u8, 0, 0, 1, 0, 0, 0]).view(), 90, Boundary::Fixed(0), Execution::Serial)?;
/// ca.step();
/// assert_eq!(ca.cells().to_vec(), vec![0, 0, 1, 0, 1, 0, 0]);
/// ca.step();
/// assert_eq!(ca.cells().to_vec(), vec![0, 1, 0, 0, 0, 1, 0]);
/// # Ok::<(), cnn_core::CoreError>(())
/// ```
#[derive(Debug, Clone)]
pub struct BitElementary {
    board: Board,
    number: u8,
    torus: bool,
    exec: Execution,
}

impl BitElementary {
    /// Rule `number` on `cells` (each 0 or 1), on a ring (`Boundary::Periodic`) or with
    /// dead cells outside (`Boundary::Fixed(0)`).
    ///
    /// # Errors
    /// [`CoreError::InvalidState`] for a cell that is not 0 or 1; [`CoreError::EmptyLattice`];
    /// [`CoreError::NeighbourhoodTooWide`] for a ring of fewer
    /// than 3 cells; [`CoreError::UnsupportedBoundary`] for any other boundary.
    pub fn new(
        cells: ndarray::ArrayView1<'_, u8>,
        number: u8,
        boundary: Boundary<u8>,
        exec: Execution,
    ) -> Result<Self, CoreError> {
        let board = Board::new(cells.insert_axis(ndarray::Axis(0)))?;
        let torus = wraps(boundary, &[(0, board.grid.cols)])?;
        Ok(BitElementary {
            board,
            number,
            torus,
            exec,
        })
    }

    /// One generation; returns whether any cell changed.
    pub fn step(&mut self) -> bool {
        let (exec, torus) = (self.exec, self.torus);
        let patterns: Vec<u32> = (0..8).filter(|p| (self.number >> p) & 1 == 1).collect();
        self.board.advance(|g, next| {
            let (words, last_mask) = (g.words, g.last_mask());
            let sums = RowSums::of(g, torus);
            let one = |w: usize, out: &mut u64| -> bool {
                let (west, x, east) = sums.neighbours(0, w);
                let pick = |v: u64, set: bool| if set { v } else { !v };
                let mut new = patterns.iter().fold(0u64, |acc, &p| {
                    acc | (pick(west, p & 4 != 0) & pick(x, p & 2 != 0) & pick(east, p & 1 != 0))
                });
                if w + 1 == words {
                    new &= last_mask;
                }
                let changed = new != x;
                *out = new;
                changed
            };
            any_chunk(exec, next, 1, 1024, |(w, o)| one(w, &mut o[0]))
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
    pub fn cells(&self) -> ndarray::Array1<u8> {
        self.board.grid.to_cells().row(0).to_owned()
    }
}
