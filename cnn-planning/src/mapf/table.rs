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

/// The moves of a map between its free cells, the vertices (numbered in row-major order):
/// for every vertex, the vertices one move away (CSR layout).
#[derive(Debug, Clone)]
pub(crate) struct Graph {
    pub cols: usize,
    /// Each vertex's flat cell (`row × cols + col`), and each flat cell's vertex (or
    /// `u32::MAX` for an obstacle).
    cell_of: Vec<u32>,
    vertex_of: Vec<u32>,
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
        let mut vertex_of = vec![u32::MAX; rows * cols];
        let mut cell_of = Vec::with_capacity(map.free_count());
        for (flat, v) in vertex_of.iter_mut().enumerate() {
            if map.is_free((flat / cols, flat % cols)) {
                *v = cell_of.len() as u32;
                cell_of.push(flat as u32);
            }
        }
        let mut start = Vec::with_capacity(cell_of.len() + 1);
        let mut next = Vec::new();
        for &flat in &cell_of {
            start.push(next.len() as u32);
            let (i, j) = (flat as usize / cols, flat as usize % cols);
            for &(di, dj) in steps {
                let (p, q) = (i as isize + di, j as isize + dj);
                if p >= 0 && q >= 0 && map.is_free((p as usize, q as usize)) {
                    next.push(vertex_of[p as usize * cols + q as usize]);
                }
            }
        }
        start.push(next.len() as u32);
        Graph {
            cols,
            cell_of,
            vertex_of,
            start,
            next,
        }
    }

    /// The vertices one move from `v`.
    #[inline]
    pub fn neighbours(&self, v: u32) -> &[u32] {
        let v = v as usize;
        &self.next[self.start[v] as usize..self.start[v + 1] as usize]
    }

    /// Bytes held by the lists of moves and the numbering.
    pub fn bytes(&self) -> usize {
        (self.cell_of.len() + self.vertex_of.len() + self.start.len() + self.next.len())
            * std::mem::size_of::<u32>()
    }

    /// The vertices (free cells).
    pub fn vertices(&self) -> usize {
        self.cell_of.len()
    }

    /// The flat cell of vertex `v`.
    pub fn flat(&self, v: u32) -> u32 {
        self.cell_of[v as usize]
    }

    /// The cell of vertex `v`.
    pub fn cell(&self, v: u32) -> Coord {
        let flat = self.flat(v) as usize;
        (flat / self.cols, flat % self.cols)
    }

    /// The vertex of `cell`, or `None` for an obstacle or a cell outside the map.
    pub fn vertex(&self, cell: Coord) -> Option<u32> {
        if cell.1 >= self.cols {
            return None;
        }
        let v = *self.vertex_of.get(cell.0 * self.cols + cell.1)?;
        (v != u32::MAX).then_some(v)
    }
}

/// The distance in moves from every cell to each distinct goal: one diffusion field per goal,
/// solved by the engine's exact schedule (paper eqs. 4–7 with a unit-cost template: von
/// Neumann for 4 moves, Moore with the Chebyshev metric for 8, so that `G − x` counts moves).
/// A distance is stored for each free cell, in 2 bytes where the map has fewer than 65 535
/// free cells (no path is longer), else in 4: one table takes `2 × free cells` bytes (or
/// 4 ×), so 1 000 distinct goals on a 256² map with 47 540 free cells take 91 MiB. Agents
/// with the same goal share its table.
#[derive(Debug, Clone)]
pub(crate) struct GoalTable {
    vertices: usize,
    /// Distinct goals (vertices) and, per agent, the index of its goal's table.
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
        let width = if Self::narrow(map.free_count()) { 2 } else { 4 };
        width * map.free_count()
    }

    /// Whether the distances on a map of `free` free cells fit 2 bytes (no path is longer
    /// than the free cells, and `u16::MAX` marks the unreachable).
    fn narrow(free: usize) -> bool {
        free < usize::from(u16::MAX)
    }

    /// The tables of `goals` (vertices of `graph`, the graph of `map`), refused with
    /// [`PlanningError::MemoryLimit`] before they are built when they would take more than
    /// `limit`.
    pub fn new(
        map: &GridMap,
        graph: &Graph,
        goals: &[u32],
        moves: Moves,
        exec: Execution,
        limit: MemoryLimit,
    ) -> Result<Self, PlanningError> {
        let template = match moves {
            Moves::Four => DistanceTemplate::new(VonNeumann(1), Metric::Manhattan, CellSize::UNIT)?,
            Moves::Eight => DistanceTemplate::new(Moore(1), Metric::Chebyshev, CellSize::UNIT)?,
        };
        let vertices = graph.vertices();
        let mut distinct: Vec<u32> = goals.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        let needed = (Self::bytes_per_table(map) as u64).saturating_mul(distinct.len() as u64);
        if needed > limit.get() {
            return Err(PlanningError::MemoryLimit {
                what: format!(
                    "{} goal fields of {vertices} free cells ({} × {})",
                    distinct.len(),
                    map.rows(),
                    map.cols()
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
            .map(|g| distinct.binary_search(g).unwrap_or(0) as u32)
            .collect();
        let dist = if Self::narrow(vertices) {
            Distances::Short(Self::fill(&diffusion, graph, &distinct, exec, u16::MAX)?)
        } else {
            Distances::Long(Self::fill(&diffusion, graph, &distinct, exec, u32::MAX)?)
        };
        Ok(GoalTable {
            vertices,
            goals: distinct,
            of_agent,
            dist,
        })
    }

    /// Solves the field of every goal in `distinct` straight into its table, `none` where the
    /// goal cannot be reached.
    fn fill<T>(
        diffusion: &Diffusion,
        graph: &Graph,
        distinct: &[u32],
        exec: Execution,
        none: T,
    ) -> Result<Vec<T>, PlanningError>
    where
        T: Copy + Send + Sync + TryFrom<u32>,
    {
        let vertices = graph.vertices();
        let mut dist = vec![none; distinct.len() * vertices];
        let solve = |fields: &mut crate::field::GoalFields<'_>,
                     goal: u32,
                     table: &mut [T]|
         -> Result<(), PlanningError> {
            let goal = graph.cell(goal);
            fields.solve(goal)?;
            for (v, d) in table.iter_mut().enumerate() {
                let cell = graph.cell(v as u32);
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
                .par_chunks_mut(vertices)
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
                for (table, &g) in dist.chunks_mut(vertices).zip(distinct) {
                    solve(&mut fields, g, table)?;
                }
            }
        }
        Ok(dist)
    }

    /// Moves from vertex `v` to agent `agent`'s goal, or [`UNREACHABLE`].
    #[inline]
    pub fn dist(&self, agent: usize, v: u32) -> u32 {
        let at = self.of_agent[agent] as usize * self.vertices + v as usize;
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
