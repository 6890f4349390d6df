//! The bit-sliced arithmetic the engines share: row sums, neighbour counts, bands of rows,
//! and the checks of their settings.

use super::grid::BitGrid;
use crate::boundary::Boundary;
use crate::error::CoreError;
use crate::execution::Execution;
use ndarray::ArrayView2;
#[cfg(feature = "rayon")]
use rayon::prelude::*;

/// A 2-bit sum of bit-planes: (low bit, high bit).
pub(super) type Sum2 = (u64, u64);

/// Whether a bit stepper on `grid` wraps around (`Periodic`) or has dead cells outside
/// (`Fixed(0)`); a wrapped axis needs 3 cells. `axes` pairs each lattice axis with its extent.
pub(super) fn wraps(boundary: Boundary<u8>, axes: &[(usize, usize)]) -> Result<bool, CoreError> {
    let torus = match boundary {
        Boundary::Periodic => true,
        Boundary::Fixed(0) => false,
        other => {
            return Err(CoreError::UnsupportedBoundary {
                boundary: format!("{other:?}"),
                reason: "bit-packed automata run on a torus or ring (Periodic) or with dead cells outside (Fixed(0))",
            });
        }
    };
    if torus && let Some(&(axis, extent)) = axes.iter().find(|&&(_, extent)| extent < 3) {
        return Err(CoreError::NeighbourhoodTooWide {
            axis,
            width: 3,
            extent,
        });
    }
    Ok(torus)
}

/// The counts that give birth and survival, as a list the word loop walks.
pub(super) struct Counts {
    /// (n, born with n, survives with n) for every n that does either.
    pub(super) used: Vec<(u32, bool, bool)>,
    /// B3/S23, by far the most common rule, with its own formula.
    pub(super) conway: bool,
}

impl Counts {
    pub(super) fn new(birth: u16, survive: u16) -> Self {
        Counts {
            used: (0..9)
                .map(|n| (n, (birth >> n) & 1 == 1, (survive >> n) & 1 == 1))
                .filter(|&(_, b, s)| b || s)
                .collect(),
            conway: birth == 1 << 3 && survive == (1 << 2 | 1 << 3),
        }
    }

    /// The next state of 64 cells `x` from their neighbour counts (bit-planes of 1, 2, 4, 8).
    #[inline(always)]
    pub(super) fn apply(&self, x: u64, ones: u64, twos: u64, fours: u64, eights: u64) -> u64 {
        if self.conway {
            // Alive next with exactly 3, or with 2 when alive now: the 2s bit set, 4s and 8s
            // clear, and the 1s bit set or the cell alive.
            return twos & !fours & !eights & (ones | x);
        }
        let (mut born, mut stays) = (0u64, 0u64);
        for &(n, b, s) in &self.used {
            let eq = if n == 8 {
                eights
            } else {
                let pick = |v: u64, bit: u32| if (n >> bit) & 1 == 1 { v } else { !v };
                !eights & pick(ones, 0) & pick(twos, 1) & pick(fours, 2)
            };
            if b {
                born |= eq;
            }
            if s {
                stays |= eq;
            }
        }
        (!x & born) | (x & stays)
    }
}

/// The horizontal sums of a row: west + cell + east, and west + east, as 2-bit planes.
pub(super) struct RowSums<'a> {
    pub(super) data: &'a [u64],
    pub(super) words: usize,
    pub(super) last_bit: usize,
    pub(super) torus: bool,
}

impl<'a> RowSums<'a> {
    /// The row sums of `grid`'s bits, on a torus or with dead cells outside.
    pub(super) fn of(grid: &'a BitGrid, torus: bool) -> Self {
        RowSums {
            data: &grid.data,
            words: grid.words,
            last_bit: (grid.cols - 1) % 64,
            torus,
        }
    }

    /// Word `w` of row `r` with its west and east neighbours: `(west, cell, east)`, bit j of
    /// `west` holding cell j − 1 and of `east` cell j + 1. Padding bits are 0 in the cell
    /// word; `west` may carry a real bit into the padding, which the stepper's mask clears.
    #[inline(always)]
    pub(super) fn neighbours(&self, r: usize, w: usize) -> (u64, u64, u64) {
        let words = self.words;
        let row = &self.data[r * words..(r + 1) * words];
        let x = row[w];
        let west_carry = if w > 0 {
            row[w - 1] >> 63
        } else if self.torus {
            (row[words - 1] >> self.last_bit) & 1
        } else {
            0
        };
        let east = if w + 1 < words {
            (x >> 1) | (row[w + 1] << 63)
        } else if self.torus {
            (x >> 1) | ((row[0] & 1) << self.last_bit)
        } else {
            x >> 1
        };
        ((x << 1) | west_carry, x, east)
    }

    /// Fills `three` and `two` for row `r`.
    #[inline]
    pub(super) fn fill(&self, r: usize, three: &mut [Sum2], two: &mut [Sum2]) {
        for w in 0..self.words {
            let (west, x, east) = self.neighbours(r, w);
            let (s2, c2) = (west ^ east, west & east);
            two[w] = (s2, c2);
            three[w] = (s2 ^ x, c2 | (s2 & x));
        }
    }
}

/// The lattice's shape, for stepping a band of rows.
pub(super) struct Band {
    pub(super) rows: usize,
    pub(super) words: usize,
    pub(super) torus: bool,
    pub(super) last_mask: u64,
}

impl Band {
    /// The shape of `grid`, for stepping its bands of rows.
    pub(super) fn of(grid: &BitGrid, torus: bool) -> Self {
        Band {
            rows: grid.rows,
            words: grid.words,
            torus,
            last_mask: grid.last_mask(),
        }
    }

    /// Steps the rows from `first` into `out` (whole rows); returns whether any changed.
    pub(super) fn step(
        &self,
        first: usize,
        out: &mut [u64],
        sums: &RowSums<'_>,
        rule: &Counts,
    ) -> bool {
        let (rows, words) = (self.rows, self.words);
        let neighbour = |r: isize| -> Option<usize> {
            if (0..rows as isize).contains(&r) {
                Some(r as usize)
            } else if self.torus {
                Some(r.rem_euclid(rows as isize) as usize)
            } else {
                None
            }
        };
        // Sliding window: the three-sums of rows r − 1, r, r + 1 and the two-sums of row r.
        let mut above = vec![(0u64, 0u64); words];
        let mut here3 = vec![(0u64, 0u64); words];
        let mut below = vec![(0u64, 0u64); words];
        let mut here2 = vec![(0u64, 0u64); words];
        let mut below2 = vec![(0u64, 0u64); words];
        let mut scratch = vec![(0u64, 0u64); words];
        if let Some(a) = neighbour(first as isize - 1) {
            sums.fill(a, &mut above, &mut scratch);
        }
        sums.fill(first, &mut here3, &mut here2);
        let mut changed = false;
        for (k, out_row) in out.chunks_mut(words).enumerate() {
            let r = first + k;
            match neighbour(r as isize + 1) {
                Some(b) => sums.fill(b, &mut below, &mut below2),
                None => {
                    below.fill((0, 0));
                    below2.fill((0, 0));
                }
            }
            let x_row = &sums.data[r * words..(r + 1) * words];
            for w in 0..words {
                let ((a_lo, a_hi), (b_lo, b_hi), (m_lo, m_hi)) = (above[w], below[w], here2[w]);
                // Ones: a_lo + b_lo + m_lo.
                let ones = a_lo ^ b_lo ^ m_lo;
                let carry = (a_lo & b_lo) | (m_lo & (a_lo ^ b_lo));
                // Twos: a_hi + b_hi + m_hi + carry, each of weight 2.
                let t = a_hi ^ b_hi ^ m_hi;
                let t_carry = (a_hi & b_hi) | (m_hi & (a_hi ^ b_hi));
                let twos = t ^ carry;
                let t_carry2 = t & carry;
                let fours = t_carry ^ t_carry2;
                let eights = t_carry & t_carry2;
                let x = x_row[w];
                let mut new = rule.apply(x, ones, twos, fours, eights);
                if w + 1 == words {
                    new &= self.last_mask;
                }
                changed |= new != x;
                out_row[w] = new;
            }
            // Slide: the row becomes the one above, the one below becomes the row.
            std::mem::swap(&mut above, &mut here3);
            std::mem::swap(&mut here3, &mut below);
            std::mem::swap(&mut here2, &mut below2);
        }
        changed
    }
}

/// Every cell of `cells` is at most `top`: 0 or 1 for Life and the elementary rules.
///
/// # Errors
/// [`CoreError::InvalidState`] naming the first cell that is not.
pub(super) fn check_states(cells: ArrayView2<'_, u8>, top: u8) -> Result<(), CoreError> {
    match cells.indexed_iter().find(|&(_, &c)| c > top) {
        Some(((i, j), &c)) => Err(CoreError::InvalidState {
            cell: vec![i, j],
            value: f64::from(c),
            rule: if top == 1 {
                "0 or 1".to_string()
            } else {
                format!("0 to {top}")
            },
        }),
        None => Ok(()),
    }
}

/// A two-state lattice of bits, the buffer its next generation is written into, and the
/// generations so far: what the two-state engines share.
#[derive(Debug, Clone)]
pub(super) struct Board {
    pub(super) grid: BitGrid,
    next: Vec<u64>,
    pub(super) generation: usize,
}

impl Board {
    /// `cells` (each 0 or 1) as bits, at generation 0.
    pub(super) fn new(cells: ArrayView2<'_, u8>) -> Result<Self, CoreError> {
        check_states(cells, 1)?;
        let grid = BitGrid::from_cells(cells)?;
        let next = vec![0; grid.data.len()];
        Ok(Board {
            grid,
            next,
            generation: 0,
        })
    }

    /// One generation: `rule` writes the next words from the current grid and says whether
    /// any cell changed, which this returns.
    pub(super) fn advance(&mut self, rule: impl FnOnce(&BitGrid, &mut [u64]) -> bool) -> bool {
        let changed = rule(&self.grid, &mut self.next);
        std::mem::swap(&mut self.grid.data, &mut self.next);
        self.generation += 1;
        changed
    }
}

/// Rows per band: the whole lattice in one band serially, about four bands per thread in
/// parallel (at least 8 rows each, so that a band's sliding sums pay off).
pub(super) fn band_rows(exec: Execution, rows: usize) -> usize {
    match exec {
        #[cfg(feature = "rayon")]
        Execution::Parallel => rows
            .div_ceil(4 * rayon::current_num_threads().max(1))
            .max(8),
        _ => rows,
    }
}

/// Runs `f((index, chunk))` on every `chunk`-word piece of `data`, serially or on rayon's
/// threads (at least `min_len` pieces a task), and returns whether any call returned true.
pub(super) fn any_chunk(
    exec: Execution,
    data: &mut [u64],
    chunk: usize,
    #[cfg_attr(not(feature = "rayon"), allow(unused_variables))] min_len: usize,
    f: impl Fn((usize, &mut [u64])) -> bool + Sync + Send,
) -> bool {
    match exec {
        #[cfg(feature = "rayon")]
        Execution::Parallel => data
            .par_chunks_mut(chunk)
            .with_min_len(min_len)
            .enumerate()
            .map(f)
            .reduce(|| false, |a, b| a | b),
        _ => data
            .chunks_mut(chunk)
            .enumerate()
            .map(f)
            .fold(false, |a, b| a | b),
    }
}
