//! Guide paths that spread the agents out (space-utilisation optimisation, Han and Yu, ICRA
//! 2022, as LaCAM3 uses it): every agent gets a path at most [`MARGIN`] moves longer than
//! its shortest, chosen to meet the other agents' paths as seldom as possible, and PIBT then
//! prefers the next cell of an agent's guide path to the cell nearest its goal.
//!
//! Plain PIBT sends every agent down its own shortest path, so agents crowd the same
//! corridors and pass over each other's goals, and each such meeting costs waits. The guide
//! paths are found one agent at a time, in random order, by A* over the cells ordered first
//! by the meetings with the other paths (a cell held at the same tick, an edge crossed the
//! other way at the same tick, or a goal where an agent already rests) and then by the
//! length; rounds over all agents go on while they lower the meetings. Each cell is closed
//! at its first visit, as in LaCAM3, although its meetings depend on the tick it is reached:
//! a heuristic that keeps the search as cheap as one A*, not a path proved to meet the
//! others least. Nothing here is a plan: the
//! paths take no waits and may collide; PIBT and LaCAM still make every move.

use super::table::{GoalTable, Graph};
use crate::random::mix;
use cnn_core::{MemoryBudget, MemoryExceeded};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::mem::size_of;
use std::time::Instant;

/// How many moves longer than its shortest a guide path may be: LaCAM3's default.
const MARGIN: u32 = 10;

const NONE: u32 = u32::MAX;
/// The parent mark of the start of a search.
const ROOT: u32 = u32::MAX - 1;

const WHAT: &str = "the guide paths";

/// Each agent's guide path, as the next cell from each cell on it.
#[derive(Debug, Clone, Default)]
pub(crate) struct Guide {
    /// Per agent, the (cell, next cell) pairs of its path, sorted by cell.
    next: Vec<Vec<(u32, u32)>>,
    /// The bytes charged for the guide, which its owner releases.
    charged: usize,
}

impl Guide {
    /// The cell after `v` on agent `k`'s guide path, if `v` is on it (and is not its end).
    #[inline]
    pub fn next(&self, k: usize, v: u32) -> Option<u32> {
        let steps = self.next.get(k)?;
        let i = steps.binary_search_by_key(&v, |&(c, _)| c).ok()?;
        Some(steps[i].1)
    }

    /// The bytes charged to the budget of [`build`] for the guide (no fewer than it holds),
    /// to be released when it is dropped.
    pub fn charged(&self) -> usize {
        self.charged
    }

    /// The bytes the guide holds.
    fn bytes(&self) -> usize {
        self.next
            .iter()
            .map(|s| s.capacity() * size_of::<(u32, u32)>() + size_of::<Vec<(u32, u32)>>())
            .sum()
    }
}

/// Who holds each cell when, along the guide paths.
struct Meetings {
    /// Per cell, the (tick, agent) of the paths through it, by tick.
    visits: Vec<Vec<(u32, u32)>>,
    /// Per cell, the (tick, agent) of the path that ends there: from that tick on, the agent
    /// rests there. `(NONE, NONE)` for none.
    ends: Vec<(u32, u32)>,
}

impl Meetings {
    fn new(cells: usize) -> Self {
        Meetings {
            visits: vec![Vec::new(); cells],
            ends: vec![(NONE, NONE); cells],
        }
    }

    fn enroll(&mut self, k: usize, path: &[u32]) {
        for (t, &v) in path.iter().enumerate() {
            let list = &mut self.visits[v as usize];
            let i = list.partition_point(|&(s, _)| (s as usize) <= t);
            list.insert(i, (t as u32, k as u32));
        }
        if let Some(&last) = path.last() {
            self.ends[last as usize] = ((path.len() - 1) as u32, k as u32);
        }
    }

    fn clear(&mut self, k: usize, path: &[u32]) {
        for &v in path {
            self.visits[v as usize].retain(|&(_, a)| a as usize != k);
        }
        if let Some(&last) = path.last()
            && self.ends[last as usize].1 as usize == k
        {
            self.ends[last as usize] = (NONE, NONE);
        }
    }

    /// The agents other than `me` in `v` at tick `t`.
    fn at(&self, v: u32, t: u32, me: u32) -> impl Iterator<Item = u32> + '_ {
        let list = &self.visits[v as usize];
        let i = list.partition_point(|&(s, _)| s < t);
        list[i..]
            .iter()
            .take_while(move |&&(s, _)| s == t)
            .map(|&(_, a)| a)
            .filter(move |&a| a != me)
    }

    /// The meetings of agent `me` moving from `v` at tick `t` to `u` at `t + 1`: the agents
    /// in `u` then, those crossing the edge the other way, and the agent resting on `u`.
    fn cost(&self, v: u32, u: u32, t: u32, me: u32) -> u32 {
        let vertex = self.at(u, t + 1, me).count() as u32;
        let edge = self
            .at(v, t + 1, me)
            .filter(|&j| self.at(u, t, me).any(|a| a == j))
            .count() as u32;
        let (end, a) = self.ends[u as usize];
        let rest = u32::from(a != me && end != NONE && end < t + 1);
        vertex + edge + rest
    }

    /// The meetings of agent `me`'s whole path, and the agents that pass its end after it
    /// rests there.
    fn of_path(&self, me: u32, path: &[u32]) -> u64 {
        let moves: u64 = path
            .windows(2)
            .enumerate()
            .map(|(t, w)| u64::from(self.cost(w[0], w[1], t as u32, me)))
            .sum();
        let passing = path.last().map_or(0, |&g| {
            let end = (path.len() - 1) as u32;
            self.visits[g as usize]
                .iter()
                .filter(|&&(s, a)| s > end && a != me)
                .count() as u64
        });
        moves + passing
    }
}

/// Builds the guide paths of the agents from `starts` to `goals`, round after round until a
/// round no longer lowers the meetings (at least two rounds) or `deadline` passes; the paths
/// of the round with the fewest meetings are kept.
///
/// Memory: every agent's path at most [`MARGIN`] moves longer than its shortest, held as the
/// paths, the best round's and its copy (4 bytes a tick each), in the cells' lists (8 bytes
/// a tick, doubled for their growth) and as the guide (8 bytes a tick); 40 bytes a cell, the
/// order of the agents, and one search's open list (at most 8 entries a cell); charged to
/// `budget` first, and all but the guide's [`Guide::charged`] released at the end.
///
/// # Errors
/// [`MemoryExceeded`] when they would not fit.
pub(crate) fn build(
    graph: &Graph,
    table: &GoalTable,
    (starts, goals): (&[u32], &[u32]),
    seed: u64,
    deadline: Instant,
    budget: &mut MemoryBudget,
) -> Result<Guide, MemoryExceeded> {
    let n = starts.len();
    let cells = graph.vertices();
    let ticks: usize = (0..n)
        .map(|k| table.dist(k, starts[k]) as usize + MARGIN as usize + 1)
        .sum();
    let scratch = 3 * (ticks * size_of::<u32>() + n * size_of::<Vec<u32>>())
        + 2 * ticks * size_of::<(u32, u32)>()
        + cells * (size_of::<Vec<(u32, u32)>>() + size_of::<(u32, u32)>() + 2 * size_of::<u32>())
        + n * size_of::<usize>()
        + 8 * cells * size_of::<(u32, u32, Reverse<u32>, u64, u32, u32)>();
    let kept = ticks * size_of::<(u32, u32)>() + n * size_of::<Vec<(u32, u32)>>();
    budget.charge(scratch + kept, WHAT)?;
    let mut meetings = Meetings::new(cells);
    let mut paths: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut best: Option<(u64, Vec<Vec<u32>>)> = None;
    let mut search = Search::new(cells);
    let mut order: Vec<usize> = (0..n).collect();
    'rounds: for round in 0u64.. {
        for i in (1..n).rev() {
            let j = (mix(seed ^ 0x6d1d_e5ca, round << 32 | i as u64) % (i as u64 + 1)) as usize;
            order.swap(i, j);
        }
        for &k in &order {
            if Instant::now() >= deadline {
                break 'rounds;
            }
            meetings.clear(k, &paths[k]);
            if let Some(path) = search.path(graph, table, &meetings, (k, starts[k], goals[k]), seed)
            {
                paths[k] = path;
            }
            meetings.enroll(k, &paths[k]);
        }
        let total: u64 = (0..n).map(|k| meetings.of_path(k as u32, &paths[k])).sum();
        let better = best.as_ref().is_none_or(|(b, _)| total < *b);
        if better {
            best = Some((total, paths.clone()));
        }
        if total == 0 || (round >= 1 && !better) {
            break;
        }
    }
    // A deadline before the first round ended leaves the paths found so far.
    let paths = best.map_or(paths, |(_, p)| p);
    let next = paths
        .iter()
        .map(|p| {
            let mut steps: Vec<(u32, u32)> = p.windows(2).map(|w| (w[0], w[1])).collect();
            steps.sort_unstable();
            steps
        })
        .collect();
    let mut guide = Guide { next, charged: 0 };
    // The guide's lists are collected to their length, within its bound.
    guide.charged = guide.bytes().min(kept);
    budget.release(scratch + kept - guide.charged);
    Ok(guide)
}

/// One agent's A* over the cells, with its buffers.
struct Search {
    /// Each cell's parent once it is closed, or [`NONE`].
    parent: Vec<u32>,
    closed: Vec<u32>,
}

impl Search {
    fn new(cells: usize) -> Self {
        Search {
            parent: vec![NONE; cells],
            closed: Vec::new(),
        }
    }

    /// Agent `k`'s path from `start` to `goal` of at most its distance and [`MARGIN`] moves
    /// with the fewest meetings, then the fewest moves; `None` when the bound closes it off.
    fn path(
        &mut self,
        graph: &Graph,
        table: &GoalTable,
        meetings: &Meetings,
        (k, start, goal): (usize, u32, u32),
        seed: u64,
    ) -> Option<Vec<u32>> {
        let h = |v: u32| table.dist(k, v);
        let bound = h(start).saturating_add(MARGIN);
        let tie = |v: u32| mix(seed, (k as u64) << 32 | u64::from(graph.flat(v)));
        // (meetings, f, deeper first, tie, cell, parent)
        let mut open = BinaryHeap::new();
        open.push(Reverse((
            0u32,
            h(start),
            Reverse(0u32),
            tie(start),
            start,
            ROOT,
        )));
        let mut found = false;
        while let Some(Reverse((c, _, Reverse(g), _, v, p))) = open.pop() {
            if self.parent[v as usize] != NONE {
                continue;
            }
            self.parent[v as usize] = p;
            self.closed.push(v);
            if v == goal {
                found = true;
                break;
            }
            for &u in graph.neighbours(v) {
                let f = (g + 1).saturating_add(h(u));
                if u == start || self.parent[u as usize] != NONE || f > bound {
                    continue;
                }
                let c = c + meetings.cost(v, u, g, k as u32);
                open.push(Reverse((c, f, Reverse(g + 1), tie(u), u, v)));
            }
        }
        let path = found.then(|| {
            let mut path = vec![goal];
            let mut v = goal;
            while self.parent[v as usize] != ROOT {
                v = self.parent[v as usize];
                path.push(v);
            }
            path.reverse();
            path
        });
        for &v in &self.closed {
            self.parent[v as usize] = NONE;
        }
        self.closed.clear();
        path
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::GridMap;
    use crate::mapf::Moves;
    use cnn_core::{Execution, MemoryLimit};
    use std::time::Duration;

    /// The guide path of agent `k`, followed from its start.
    fn walk(guide: &Guide, k: usize, start: u32) -> Vec<u32> {
        let mut path = vec![start];
        while let Some(next) = guide.next(k, *path.last().unwrap()) {
            assert!(path.len() <= guide.next[k].len(), "agent {k}'s guide loops");
            path.push(next);
        }
        path
    }

    fn guide_of(
        free: ndarray::Array2<bool>,
        starts: &[(usize, usize)],
        goals: &[(usize, usize)],
    ) -> (Graph, GoalTable, Vec<u32>, Vec<u32>, Guide) {
        let map = GridMap::new(free).unwrap();
        let graph = Graph::new(&map, Moves::Four);
        let v = |cells: &[(usize, usize)]| -> Vec<u32> {
            cells.iter().map(|&c| graph.vertex(c).unwrap()).collect()
        };
        let (starts, goals) = (v(starts), v(goals));
        let table = GoalTable::new(
            &map,
            &graph,
            &goals,
            Moves::Four,
            Execution::Serial,
            MemoryLimit::DEFAULT,
        )
        .unwrap();
        let mut budget = MemoryBudget::new(MemoryLimit::DEFAULT);
        let deadline = Instant::now() + Duration::from_secs(60);
        let guide = build(&graph, &table, (&starts, &goals), 7, deadline, &mut budget).unwrap();
        assert_eq!(
            budget.used() as usize,
            guide.charged(),
            "all but the guide is released"
        );
        assert_eq!(
            guide.charged(),
            guide.bytes(),
            "the guide is charged what it holds"
        );
        (graph, table, starts, goals, guide)
    }

    /// Two agents crossing a 3 × 7 room along its middle row would meet head-on; their guide
    /// paths lead from start to goal in single moves, at most `MARGIN` longer than the
    /// shortest, and never hold a cell at the same tick nor cross an edge at the same tick
    /// (counted here from the paths alone).
    #[test]
    fn crossing_agents_are_guided_apart() {
        let free = ndarray::Array2::from_elem((3, 7), true);
        let (graph, table, starts, goals, guide) =
            guide_of(free, &[(1, 0), (1, 6)], &[(1, 6), (1, 0)]);
        let paths: Vec<Vec<u32>> = (0..2).map(|k| walk(&guide, k, starts[k])).collect();
        for (k, path) in paths.iter().enumerate() {
            assert_eq!(path.last(), Some(&goals[k]), "agent {k}");
            assert!(
                path.windows(2)
                    .all(|w| graph.neighbours(w[0]).contains(&w[1]))
            );
            assert!(path.len() - 1 <= (table.dist(k, starts[k]) + MARGIN) as usize);
        }
        let at = |k: usize, t: usize| paths[k][t.min(paths[k].len() - 1)];
        let end = paths[0].len().max(paths[1].len());
        for t in 0..end {
            assert_ne!(at(0, t), at(1, t), "both in one cell at tick {t}");
            if t > 0 {
                assert!(
                    !(at(0, t) == at(1, t - 1) && at(1, t) == at(0, t - 1)),
                    "a swap at tick {t}"
                );
            }
        }
    }

    /// PIBT takes an agent's next guide cell first, even a step away from its goal, and the
    /// cell nearest the goal without a guide.
    #[test]
    fn pibt_follows_the_guide() {
        let free = ndarray::Array2::from_elem((3, 3), true);
        let (graph, table, starts, _, _) = guide_of(free, &[(1, 0)], &[(1, 2)]);
        let cell = |c| graph.vertex(c).unwrap();
        let detour = Guide {
            next: vec![vec![(cell((1, 0)), cell((0, 0)))]],
            charged: 0,
        };
        let mut pibt = super::super::pibt::Pibt::new(graph.vertices(), 1, 3, true);
        for (guide, want) in [(Some(&detour), (0, 0)), (None, (1, 1))] {
            let next = pibt.step(&graph, &table, guide, &starts, &[0], &[], 1);
            assert_eq!(next, Some(vec![cell(want)]), "guided: {}", guide.is_some());
        }
    }

    /// Without meetings to avoid, a guide path is a shortest path.
    #[test]
    fn a_lone_agent_is_guided_along_a_shortest_path() {
        let mut free = ndarray::Array2::from_elem((6, 9), true);
        for r in 0..5 {
            free[(r, 4)] = false;
        }
        let (_, table, starts, goals, guide) = guide_of(free, &[(0, 0)], &[(0, 8)]);
        let path = walk(&guide, 0, starts[0]);
        assert_eq!(path.last(), Some(&goals[0]));
        assert_eq!(path.len() - 1, table.dist(0, starts[0]) as usize);
        assert_eq!(path.len() - 1, 18);
    }
}
