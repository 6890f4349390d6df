//! One field per goal, from the engine's exact schedule, kept as compact distance tables.

use super::Moves;
use crate::error::{Coord, PlanningError};
use crate::field::{Diagonals, Diffusion};
use crate::map::GridMap;
use cnn_core::{Execution, MemoryLimit, Moore, VonNeumann};
use cnn_templates::{CellSize, DistanceTemplate, Metric};
#[cfg(feature = "rayon")]
use rayon::prelude::*;

/// Marks a cell from which the goal cannot be reached.
pub(crate) const UNREACHABLE: u32 = u32::MAX;

/// The moves of a map: for every free cell, the free cells one move away (CSR layout).
#[derive(Debug, Clone)]
pub(crate) struct Graph {
    pub cols: usize,
    start: Vec<u32>,
    next: Vec<u32>,
}

impl Graph {
    pub fn new(map: &GridMap, moves: Moves) -> Self {
        let (rows, cols) = (map.rows(), map.cols());
        let steps: &[(isize, isize)] = match moves {
            Moves::Four => &[(-1, 0), (0, -1), (0, 1), (1, 0)],
            Moves::Eight => &[
                (-1, -1),
                (-1, 0),
                (-1, 1),
                (0, -1),
                (0, 1),
                (1, -1),
                (1, 0),
                (1, 1),
            ],
        };
        let mut start = Vec::with_capacity(rows * cols + 1);
        let mut next = Vec::new();
        for i in 0..rows {
            for j in 0..cols {
                start.push(next.len() as u32);
                if !map.is_free((i, j)) {
                    continue;
                }
                for &(di, dj) in steps {
                    let (p, q) = (i as isize + di, j as isize + dj);
                    if p >= 0 && q >= 0 && map.is_free((p as usize, q as usize)) {
                        next.push((p as usize * cols + q as usize) as u32);
                    }
                }
            }
        }
        start.push(next.len() as u32);
        Graph { cols, start, next }
    }

    /// The cells one move from `cell` (flat index).
    #[inline]
    pub fn neighbours(&self, cell: u32) -> &[u32] {
        let c = cell as usize;
        &self.next[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// Bytes held by the lists of moves.
    pub fn bytes(&self) -> usize {
        (self.start.len() + self.next.len()) * std::mem::size_of::<u32>()
    }

    /// Cells of the lattice (free or not).
    pub fn cells(&self) -> usize {
        self.start.len() - 1
    }

    pub fn cell(&self, flat: u32) -> Coord {
        (flat as usize / self.cols, flat as usize % self.cols)
    }

    pub fn flat(&self, cell: Coord) -> u32 {
        (cell.0 * self.cols + cell.1) as u32
    }
}

/// The distance in moves from every cell to each distinct goal: one diffusion field per goal,
/// solved by the engine's exact schedule (paper eqs. 4–7 with a unit-cost template: von
/// Neumann for 4 moves, Moore with the Chebyshev metric for 8, so that `G − x` counts moves).
/// A distance is stored in 2 bytes a cell where the map has fewer than 65 535 free cells (no
/// path is longer), else in 4: one table takes `2 × rows × cols` bytes (or 4 ×), so 1 000
/// distinct goals on a 256² map take 125 MiB. Agents with the same goal share its table.
#[derive(Debug, Clone)]
pub(crate) struct GoalTable {
    cells: usize,
    /// Distinct goals (flat indices) and, per agent, the index of its goal's table.
    goals: Vec<u32>,
    of_agent: Vec<u32>,
    dist: Distances,
}

/// The tables, one after the other, in the narrowest width that holds every distance.
#[derive(Debug, Clone)]
enum Distances {
    /// `u16::MAX` marks a cell from which the goal cannot be reached.
    Short(Vec<u16>),
    Long(Vec<u32>),
}

impl GoalTable {
    /// The bytes one table takes on `map`.
    pub fn bytes_per_table(map: &GridMap) -> usize {
        let width = if map.free_count() < usize::from(u16::MAX) {
            2
        } else {
            4
        };
        width * map.rows() * map.cols()
    }

    /// The tables of `goals`, refused with [`PlanningError::MemoryLimit`] before they are
    /// built when they would take more than `limit`.
    pub fn new(
        map: &GridMap,
        goals: &[Coord],
        moves: Moves,
        exec: Execution,
        limit: MemoryLimit,
    ) -> Result<Self, PlanningError> {
        let template = match moves {
            Moves::Four => DistanceTemplate::new(VonNeumann(1), Metric::Manhattan, CellSize::UNIT)?,
            Moves::Eight => DistanceTemplate::new(Moore(1), Metric::Chebyshev, CellSize::UNIT)?,
        };
        let cols = map.cols();
        let cells = map.rows() * cols;
        let mut distinct: Vec<u32> = goals.iter().map(|g| (g.0 * cols + g.1) as u32).collect();
        distinct.sort_unstable();
        distinct.dedup();
        let needed = (Self::bytes_per_table(map) as u64).saturating_mul(distinct.len() as u64);
        if needed > limit.get() {
            return Err(PlanningError::MemoryLimit {
                what: format!(
                    "{} goal fields of {} × {} cells",
                    distinct.len(),
                    map.rows(),
                    cols
                ),
                needed,
                limit,
            });
        }
        // Each field is solved serially; distinct goals are spread over the threads.
        let diffusion =
            Diffusion::new(map, template, Diagonals::All)?.with_execution(Execution::Serial);
        let of_agent = goals
            .iter()
            .map(|g| {
                let flat = (g.0 * cols + g.1) as u32;
                distinct.binary_search(&flat).unwrap_or(0) as u32
            })
            .collect();
        let dist = if Self::bytes_per_table(map) == 2 * cells {
            Distances::Short(Self::fill(
                &diffusion,
                &distinct,
                cells,
                cols,
                exec,
                u16::MAX,
            )?)
        } else {
            Distances::Long(Self::fill(
                &diffusion,
                &distinct,
                cells,
                cols,
                exec,
                u32::MAX,
            )?)
        };
        Ok(GoalTable {
            cells,
            goals: distinct,
            of_agent,
            dist,
        })
    }

    /// Solves the field of every goal in `distinct` straight into its table, `none` where the
    /// goal cannot be reached.
    fn fill<T>(
        diffusion: &Diffusion,
        distinct: &[u32],
        cells: usize,
        cols: usize,
        exec: Execution,
        none: T,
    ) -> Result<Vec<T>, PlanningError>
    where
        T: Copy + Send + Sync + TryFrom<u32>,
    {
        let mut dist = vec![none; distinct.len() * cells];
        let solve = |fields: &mut crate::field::GoalFields<'_>,
                     goal: u32,
                     table: &mut [T]|
         -> Result<(), PlanningError> {
            let goal = (goal as usize / cols, goal as usize % cols);
            fields.solve(goal)?;
            for (c, d) in table.iter_mut().enumerate() {
                let cell = (c / cols, c % cols);
                *d = match fields.path_length(cell) {
                    Some(l) => T::try_from(l.round() as u32).unwrap_or(none),
                    None if cell == goal => T::try_from(0).unwrap_or(none),
                    None => none,
                };
            }
            Ok(())
        };
        match exec {
            #[cfg(feature = "rayon")]
            Execution::Parallel => dist
                .par_chunks_mut(cells)
                .zip(distinct.par_iter())
                .try_for_each_init(
                    || diffusion.goal_fields(),
                    |fields, (table, &g)| match fields {
                        Ok(f) => solve(f, g, table),
                        Err(e) => Err(e.clone()),
                    },
                )?,
            _ => {
                let mut fields = diffusion.goal_fields()?;
                for (table, &g) in dist.chunks_mut(cells).zip(distinct) {
                    solve(&mut fields, g, table)?;
                }
            }
        }
        Ok(dist)
    }

    /// Moves from `cell` to agent `agent`'s goal, or [`UNREACHABLE`].
    #[inline]
    pub fn dist(&self, agent: usize, cell: u32) -> u32 {
        let at = self.of_agent[agent] as usize * self.cells + cell as usize;
        match &self.dist {
            Distances::Short(d) => match d[at] {
                u16::MAX => UNREACHABLE,
                v => u32::from(v),
            },
            Distances::Long(d) => d[at],
        }
    }

    /// How many distinct goals (and tables) there are.
    pub fn tables(&self) -> usize {
        self.goals.len()
    }

    /// Bytes held by the tables.
    pub fn bytes(&self) -> usize {
        match &self.dist {
            Distances::Short(d) => 2 * d.len(),
            Distances::Long(d) => 4 * d.len(),
        }
    }
}
