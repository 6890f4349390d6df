//! Generations rules (`B…/S…/C…`) as bit-planes.

use super::grid::BitGrid;
use super::slice::{Band, Counts, RowSums, any_chunk, band_rows, check_states, wraps};
use crate::boundary::Boundary;
use crate::error::CoreError;
use crate::execution::Execution;
use ndarray::{Array2, ArrayView2};

/// A Generations rule (`B…/S…/C…`, Brian's Brain is B2/S/C3) on a 2-D lattice of bits: the
/// states 0 (dead), 1 (alive) and 2…C−1 (dying, counted as dead neighbours, ageing by one a
/// step, back to 0 after C−1) kept as ⌈log₂ C⌉ bit-planes, 64 cells a word. The live
/// neighbour count comes from the alive plane with the same adder as [`BitLife`](crate::BitLife).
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
    /// As for [`BitLife::new`](crate::BitLife::new) ([`CoreError::InvalidState`] for a cell of `states` or more),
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
        let sums = RowSums::of(g, self.torus);
        let shape = Band::of(g, self.torus);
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
