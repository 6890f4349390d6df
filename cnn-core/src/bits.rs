//! Binary automata as bits: a bit-packed 2-D lattice, 64 cells to a word, and bit-sliced
//! steppers that update 64 cells with a few dozen word operations — the outer-totalistic
//! two-state rules on the Moore neighbourhood (every Life-like `B…/S…` rule).
//!
//! The neighbour count of 64 cells at once is a sum of eight bit-planes, done with a bitwise
//! adder: each row's horizontal sums of three (and of two, without the cell itself) are
//! formed once per generation and added across the row above, the row and the row below.
//! Serial and parallel runs (bands of rows on rayon) compute the same bits.

use crate::boundary::Boundary;
use crate::error::CoreError;
use crate::execution::Execution;
use ndarray::{Array2, ArrayView2};
#[cfg(feature = "rayon")]
use rayon::prelude::*;

/// A 2-bit sum of bit-planes: (low bit, high bit).
type Sum2 = (u64, u64);

/// A 2-D lattice of bits, row-major, each row padded to whole 64-bit words (padding bits 0).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BitGrid {
    rows: usize,
    cols: usize,
    words: usize,
    data: Vec<u64>,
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
    fn last_mask(&self) -> u64 {
        match self.cols % 64 {
            0 => u64::MAX,
            r => (1u64 << r) - 1,
        }
    }
}

/// Whether a bit stepper on `grid` wraps around (`Periodic`) or has dead cells outside
/// (`Fixed(0)`); a wrapped axis needs 3 cells. `axes` pairs each lattice axis with its extent.
fn wraps(boundary: Boundary<u8>, axes: &[(usize, usize)]) -> Result<bool, CoreError> {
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
        let row_sums = RowSums {
            data: &g.data,
            words,
            last_bit: (g.cols - 1) % 64,
            torus: self.torus,
        };
        let shape = Band {
            rows,
            words,
            torus: self.torus,
            last_mask: g.last_mask(),
        };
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

/// The counts that give birth and survival, as a list the word loop walks.
struct Counts {
    /// (n, born with n, survives with n) for every n that does either.
    used: Vec<(u32, bool, bool)>,
    /// B3/S23, by far the most common rule, with its own formula.
    conway: bool,
}

impl Counts {
    fn new(birth: u16, survive: u16) -> Self {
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
    fn apply(&self, x: u64, ones: u64, twos: u64, fours: u64, eights: u64) -> u64 {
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
struct RowSums<'a> {
    data: &'a [u64],
    words: usize,
    last_bit: usize,
    torus: bool,
}

impl RowSums<'_> {
    /// Word `w` of row `r` with its west and east neighbours: `(west, cell, east)`, bit j of
    /// `west` holding cell j − 1 and of `east` cell j + 1. Padding bits are 0 in the cell
    /// word; `west` may carry a real bit into the padding, which the stepper's mask clears.
    #[inline(always)]
    fn neighbours(&self, r: usize, w: usize) -> (u64, u64, u64) {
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
    fn fill(&self, r: usize, three: &mut [Sum2], two: &mut [Sum2]) {
        for w in 0..self.words {
            let (west, x, east) = self.neighbours(r, w);
            let (s2, c2) = (west ^ east, west & east);
            two[w] = (s2, c2);
            three[w] = (s2 ^ x, c2 | (s2 & x));
        }
    }
}

/// The lattice's shape, for stepping a band of rows.
struct Band {
    rows: usize,
    words: usize,
    torus: bool,
    last_mask: u64,
}

impl Band {
    /// Steps the rows from `first` into `out` (whole rows); returns whether any changed.
    fn step(&self, first: usize, out: &mut [u64], sums: &RowSums<'_>, rule: &Counts) -> bool {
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
    grid: BitGrid,
    next: Vec<u64>,
    number: u8,
    torus: bool,
    exec: Execution,
    generation: usize,
}

/// Every cell of `cells` is at most `top`: 0 or 1 for Life and the elementary rules.
///
/// # Errors
/// [`CoreError::InvalidState`] naming the first cell that is not.
fn check_states(cells: ArrayView2<'_, u8>, top: u8) -> Result<(), CoreError> {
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
        check_states(cells.insert_axis(ndarray::Axis(0)), 1)?;
        let grid = BitGrid::from_cells(cells.insert_axis(ndarray::Axis(0)))?;
        let torus = wraps(boundary, &[(0, grid.cols)])?;
        let n = grid.data.len();
        Ok(BitElementary {
            grid,
            next: vec![0; n],
            number,
            torus,
            exec,
            generation: 0,
        })
    }

    /// One generation; returns whether any cell changed.
    pub fn step(&mut self) -> bool {
        let g = &self.grid;
        let words = g.words;
        let sums = RowSums {
            data: &g.data,
            words,
            last_bit: (g.cols - 1) % 64,
            torus: self.torus,
        };
        let (number, last_mask) = (self.number, g.last_mask());
        let patterns: Vec<u32> = (0..8).filter(|p| (number >> p) & 1 == 1).collect();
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
        let changed = any_chunk(self.exec, &mut self.next, 1, 1024, |(w, o)| {
            one(w, &mut o[0])
        });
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
    pub fn cells(&self) -> ndarray::Array1<u8> {
        self.grid.to_cells().row(0).to_owned()
    }
}

/// A Generations rule (`B…/S…/C…`, Brian's Brain is B2/S/C3) on a 2-D lattice of bits: the
/// states 0 (dead), 1 (alive) and 2…C−1 (dying, counted as dead neighbours, ageing by one a
/// step, back to 0 after C−1) kept as ⌈log₂ C⌉ bit-planes, 64 cells a word. The live
/// neighbour count comes from the alive plane with the same adder as [`BitLife`].
#[derive(Debug, Clone)]
pub struct BitGenerations {
    /// Bit-plane `p` of every cell's state, one [`BitGrid`] each.
    planes: Vec<BitGrid>,
    alive: BitGrid,
    next: Vec<Vec<u64>>,
    birth: u16,
    survive: u16,
    states: u8,
    torus: bool,
    exec: Execution,
    generation: usize,
}

impl BitGenerations {
    /// The rule `birth`/`survive` with `states` states (2–255) on `cells` (each below
    /// `states`), on a torus or with dead cells outside.
    ///
    /// # Errors
    /// As for [`BitLife::new`] ([`CoreError::InvalidState`] for a cell of `states` or more),
    /// and [`CoreError::InvalidCount`] for fewer than 2 states.
    pub fn new(
        cells: ArrayView2<'_, u8>,
        birth: u16,
        survive: u16,
        states: u8,
        boundary: Boundary<u8>,
        exec: Execution,
    ) -> Result<Self, CoreError> {
        if states < 2 {
            return Err(CoreError::InvalidCount {
                what: "states of a Generations rule",
                value: usize::from(states),
                rule: "at least 2",
            });
        }
        check_states(cells, states - 1)?;
        let bits = (u32::from(states) - 1).max(1).ilog2() as usize + 1;
        let planes = (0..bits)
            .map(|p| BitGrid::from_cells(cells.mapv(|c| (c >> p) & 1).view()))
            .collect::<Result<Vec<_>, _>>()?;
        let alive = BitGrid::from_cells(cells.mapv(|c| u8::from(c == 1)).view())?;
        let torus = wraps(boundary, &[(0, alive.rows), (1, alive.cols)])?;
        let n = alive.data.len();
        Ok(BitGenerations {
            planes,
            alive,
            next: vec![vec![0; n]; bits],
            birth: birth & 0x1ff,
            survive: survive & 0x1ff,
            states,
            torus,
            exec,
            generation: 0,
        })
    }

    /// One generation; returns whether any cell changed.
    pub fn step(&mut self) -> bool {
        let g = &self.alive;
        let (words, rows) = (g.words, g.rows);
        let sums = RowSums {
            data: &g.data,
            words,
            last_bit: (g.cols - 1) % 64,
            torus: self.torus,
        };
        let shape = Band {
            rows,
            words,
            torus: self.torus,
            last_mask: g.last_mask(),
        };
        // One pass over the alive plane: for a live cell the rule gives whether it survives,
        // for any other cell whether it would be born.
        let rule = Counts::new(self.birth, self.survive);
        let (planes, states) = (&self.planes, u32::from(self.states));
        let bits = planes.len();
        let mut counts = vec![0u64; g.data.len()];
        let band_rows = band_rows(self.exec, rows);
        let fill = |(b, out): (usize, &mut [u64])| {
            shape.step(b * band_rows, out, &sums, &rule);
        };
        any_chunk(self.exec, &mut counts, band_rows * words, 1, |band| {
            fill(band);
            false
        });
        let last_mask = g.last_mask();
        let mut changed = false;
        let mut alive_next = vec![0u64; g.data.len()];
        for (w, &r) in counts.iter().enumerate() {
            let plane = |p: usize| planes[p].data[w];
            let is = |v: u32| {
                (0..bits).fold(u64::MAX, |m, p| {
                    m & if (v >> p) & 1 == 1 {
                        plane(p)
                    } else {
                        !plane(p)
                    }
                })
            };
            let (dead, alive) = (is(0), is(1));
            let last = is(states - 1);
            let dying = !dead & !alive;
            let to_one = (dead | alive) & r;
            let to_two = if states > 2 { alive & !r } else { 0 };
            let ageing = dying & !last;
            // state + 1 on the ageing cells, bit-sliced: a ripple carry.
            let mut carry = ageing;
            let mut new = [0u64; 8];
            for (p, out) in new.iter_mut().enumerate().take(bits) {
                let x = plane(p);
                let sum = (x & ageing) ^ carry;
                carry &= x;
                let one = u64::from(p == 0) * u64::MAX;
                let two = u64::from(p == 1) * u64::MAX;
                *out = sum | (to_one & one) | (to_two & two);
                if (w + 1) % words == 0 {
                    *out &= last_mask;
                }
            }
            for (p, &v) in new.iter().enumerate().take(bits) {
                changed |= v != plane(p);
                self.next[p][w] = v;
            }
            alive_next[w] = to_one
                & if (w + 1) % words == 0 {
                    last_mask
                } else {
                    u64::MAX
                };
        }
        for (plane, next) in self.planes.iter_mut().zip(self.next.iter_mut()) {
            std::mem::swap(&mut plane.data, next);
        }
        self.alive.data = alive_next;
        self.generation += 1;
        changed
    }

    /// Generations so far.
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// Cells in state 1.
    pub fn population(&self) -> usize {
        self.alive.population()
    }

    /// The states as bytes.
    pub fn cells(&self) -> Array2<u8> {
        let (rows, cols) = (self.alive.rows, self.alive.cols);
        Array2::from_shape_fn((rows, cols), |(i, j)| {
            self.planes
                .iter()
                .enumerate()
                .map(|(p, g)| u8::from(g.get(i, j)) << p)
                .sum()
        })
    }
}

/// Rows per band: the whole lattice in one band serially, about four bands per thread in
/// parallel (at least 8 rows each, so that a band's sliding sums pay off).
fn band_rows(exec: Execution, rows: usize) -> usize {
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
fn any_chunk(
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
