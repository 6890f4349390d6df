//! Large-neighbourhood search (Li, Chen, Harabor, Stuckey and Koenig, IJCAI 2021): a plan's
//! sum of costs lowered a few agents at a time. The paths of a small group of agents are
//! taken out, and each agent of the group is planned again, one after the other, by
//! space-time A* against the paths of all the others; the new paths are kept when their sum
//! of costs is lower, else the old ones go back. Groups are drawn at random, or round an
//! agent that is late (its cost above its distance), with the agents its path meets.
//!
//! This is search, as the rest of `mapf` is: the distance tables of the goals' fields are its
//! heuristic, and nothing else of the paper's behaviours uses it.

use super::table::{GoalTable, Graph};
use crate::random::mix;
use cnn_core::{MemoryBudget, MemoryExceeded};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, HashSet};
use std::mem::size_of;
use std::time::Instant;

/// The agents replanned together.
const GROUP: usize = 8;
/// The most states one agent's space-time A* visits before it gives up.
const MAX_STATES: usize = 100_000;

const WHAT: &str = "the refinement of the plan";

/// The key of cell `v` at tick `t`.
fn key(t: usize, v: u32) -> u64 {
    (t as u64) << 32 | u64::from(v)
}

/// A plan as each agent's path up to its cost (the tick from which it rests on its goal),
/// with the cells the paths hold at every tick.
struct Paths<'a> {
    graph: &'a Graph,
    table: &'a GoalTable,
    goals: &'a [u32],
    paths: Vec<Vec<u32>>,
    /// The agent in each (tick, cell) of its path, the last cell included.
    held: HashMap<u64, u32>,
    /// For each vertex that is an agent's goal: that agent (it rests there from the end of
    /// its path on).
    goal_of: HashMap<u32, u32>,
}

impl<'a> Paths<'a> {
    fn new(graph: &'a Graph, table: &'a GoalTable, goals: &'a [u32], configs: &[Vec<u32>]) -> Self {
        let paths: Vec<Vec<u32>> = (0..goals.len())
            .map(|k| {
                let cost = configs
                    .iter()
                    .rposition(|c| c[k] != goals[k])
                    .map_or(0, |t| t + 1);
                configs[..=cost].iter().map(|c| c[k]).collect()
            })
            .collect();
        let goal_of = goals.iter().zip(0..).map(|(&g, k)| (g, k)).collect();
        let mut paths = Paths {
            graph,
            table,
            goals,
            paths,
            held: HashMap::new(),
            goal_of,
        };
        for k in 0..goals.len() {
            paths.hold(k);
        }
        paths
    }

    /// The entries the table of held cells takes for `configs`.
    fn entries(configs: &[Vec<u32>], goals: &[u32]) -> usize {
        (0..goals.len())
            .map(|k| {
                configs
                    .iter()
                    .rposition(|c| c[k] != goals[k])
                    .map_or(1, |t| t + 2)
            })
            .sum()
    }

    fn cost(&self, k: usize) -> usize {
        self.paths[k].len() - 1
    }

    fn at(&self, k: usize, t: usize) -> u32 {
        let p = &self.paths[k];
        p[t.min(p.len() - 1)]
    }

    fn hold(&mut self, k: usize) {
        for (t, &v) in self.paths[k].iter().enumerate() {
            self.held.insert(key(t, v), k as u32);
        }
    }

    fn release(&mut self, k: usize) {
        for (t, &v) in self.paths[k].iter().enumerate() {
            self.held.remove(&key(t, v));
        }
    }

    /// The agent (other than those taken out) in `v` at tick `t`.
    fn occupant(&self, v: u32, t: usize, out: &[bool]) -> Option<usize> {
        if let Some(&k) = self.held.get(&key(t, v)) {
            return Some(k as usize);
        }
        let &k = self.goal_of.get(&v)?;
        let k = k as usize;
        (!out[k] && t >= self.cost(k)).then_some(k)
    }

    /// Whether an agent may rest on `goal` from tick `t` on: no other agent passes it later.
    fn free_from(&self, goal: u32, t: usize, until: usize) -> bool {
        (t..=until).all(|s| !self.held.contains_key(&key(s, goal)))
    }

    /// The cheapest path of agent `k` against the others' (space-time A* on its goal's
    /// distances), or `None` when none arrives within `limit` ticks or `MAX_STATES` states.
    fn plan(&self, k: usize, out: &[bool], until: usize, limit: usize) -> Option<Vec<u32>> {
        let (start, goal) = (self.paths[k][0], self.goals[k]);
        // States: (cell, tick, parent).
        let mut states: Vec<(u32, u32, u32)> = vec![(start, 0, u32::MAX)];
        let mut seen: HashSet<u64> = HashSet::new();
        let mut open = BinaryHeap::new();
        let h = |v: u32| self.table.dist(k, v) as usize;
        open.push(Reverse((h(start), Reverse(0usize), 0u32)));
        seen.insert(key(0, start));
        while let Some(Reverse((_, Reverse(t), id))) = open.pop() {
            let (v, _, _) = states[id as usize];
            if v == goal && self.free_from(goal, t, until) {
                let mut path = vec![0; t + 1];
                let mut at = id;
                while at != u32::MAX {
                    let (v, t, parent) = states[at as usize];
                    path[t as usize] = v;
                    at = parent;
                }
                return Some(path);
            }
            if t >= limit || states.len() >= MAX_STATES {
                continue;
            }
            for &u in self.graph.neighbours(v).iter().chain(std::iter::once(&v)) {
                let next = t + 1;
                if self.occupant(u, next, out).is_some() || !seen.insert(key(next, u)) {
                    continue;
                }
                // No swap along the edge: the agent in u now must not be moving into v.
                if u != v
                    && self
                        .occupant(u, t, out)
                        .is_some_and(|b| self.at(b, next) == v)
                {
                    continue;
                }
                states.push((u, next as u32, id));
                open.push(Reverse((
                    next + h(u),
                    Reverse(next),
                    (states.len() - 1) as u32,
                )));
            }
        }
        None
    }
}

/// Lowers the sum of costs of the solution `configs` (every agent ends on its goal) until
/// `deadline`, and returns the plan as configurations again, with the number of groups whose
/// new paths were kept. `progress` hears of every lower sum of costs.
///
/// Memory: the table of held cells, about 17 bytes a tick of every agent's path, and one A*
/// search's states are charged to `budget` first.
///
/// # Errors
/// [`MemoryExceeded`] when they would not fit; the plan is then left as it was.
pub(crate) fn refine(
    graph: &Graph,
    table: &GoalTable,
    goals: &[u32],
    configs: &[Vec<u32>],
    (seed, deadline): (u64, Instant),
    budget: &mut MemoryBudget,
    progress: &mut dyn FnMut(usize),
) -> Result<(Vec<Vec<u32>>, usize), MemoryExceeded> {
    let n = goals.len();
    let entries = Paths::entries(configs, goals);
    // The held cells (a hash table's entry and control byte, at most 8/7 full, doubled as it
    // grows), the paths, and one search's states, seen set and heap.
    let bytes = 2 * entries * (size_of::<(u64, u32)>() + 1) * 8 / 7
        + entries * size_of::<u32>()
        + MAX_STATES * (size_of::<(u32, u32, u32)>() + 2 * (size_of::<u64>() + 1) + 24);
    budget.charge(bytes, WHAT)?;
    let mut paths = Paths::new(graph, table, goals, configs);
    let mut out = vec![false; n];
    let mut kept = 0;
    let mut sum: usize = (0..n).map(|k| paths.cost(k)).sum();
    let mut draw = 0u64;
    let mut random = |bound: usize| -> usize {
        draw += 1;
        (mix(seed, draw) % bound.max(1) as u64) as usize
    };
    let mut round = 0usize;
    while Instant::now() < deadline && n > 1 {
        round += 1;
        let group = if round.is_multiple_of(2) {
            let late: Vec<usize> = (0..n)
                .filter(|&k| paths.cost(k) > table.dist(k, paths.paths[k][0]) as usize)
                .collect();
            if late.is_empty() {
                break;
            }
            let a = late[random(late.len())];
            around(&paths, a, &mut random)
        } else {
            let mut group: Vec<usize> = Vec::with_capacity(GROUP);
            while group.len() < GROUP.min(n) {
                let k = random(n);
                if !group.contains(&k) {
                    group.push(k);
                }
            }
            group
        };
        let before: usize = group.iter().map(|&k| paths.cost(k)).sum();
        let old: Vec<Vec<u32>> = group.iter().map(|&k| paths.paths[k].clone()).collect();
        for &k in &group {
            paths.release(k);
            out[k] = true;
        }
        // The order in which the group is planned, at random.
        let mut order = group.clone();
        for i in (1..order.len()).rev() {
            order.swap(i, random(i + 1));
        }
        let mut after = 0;
        let mut planned = Vec::with_capacity(order.len());
        let mut ok = true;
        for &k in &order {
            let until = (0..n)
                .filter(|&j| !out[j])
                .map(|j| paths.cost(j))
                .max()
                .unwrap_or(0);
            let limit = until + table.dist(k, paths.paths[k][0]) as usize + 64;
            match paths.plan(k, &out, until, limit) {
                Some(path) if after + path.len() - 1 < before => {
                    after += path.len() - 1;
                    paths.paths[k] = path;
                    paths.hold(k);
                    out[k] = false;
                    planned.push(k);
                }
                _ => {
                    ok = false;
                    break;
                }
            }
        }
        if ok {
            kept += 1;
            sum = sum - before + after;
            progress(sum);
        } else {
            for &k in &planned {
                paths.release(k);
            }
            for (&k, path) in group.iter().zip(old) {
                paths.paths[k] = path;
                paths.hold(k);
            }
        }
        for &k in &group {
            out[k] = false;
        }
    }
    let makespan = (0..n).map(|k| paths.cost(k)).max().unwrap_or(0);
    budget.charge(
        (makespan + 1) * (std::mem::size_of_val(goals) + size_of::<Vec<u32>>()),
        "the plan",
    )?;
    let configs = (0..=makespan)
        .map(|t| (0..n).map(|k| paths.at(k, t)).collect())
        .collect();
    Ok((configs, kept))
}

/// A group round the late agent `a`: `a`, the agents beside its path (one move away, at the
/// same tick), and random ones to make up the number.
fn around(paths: &Paths<'_>, a: usize, random: &mut dyn FnMut(usize) -> usize) -> Vec<usize> {
    let n = paths.goals.len();
    let none = vec![false; n];
    let mut group = vec![a];
    'walk: for (t, &v) in paths.paths[a].iter().enumerate() {
        for &u in paths.graph.neighbours(v) {
            if let Some(b) = paths.occupant(u, t, &none)
                && !group.contains(&b)
            {
                group.push(b);
                if group.len() == GROUP.min(n) {
                    break 'walk;
                }
            }
        }
    }
    while group.len() < GROUP.min(n) {
        let k = random(n);
        if !group.contains(&k) {
            group.push(k);
        }
    }
    group
}
