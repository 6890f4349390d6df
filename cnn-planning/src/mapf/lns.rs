//! Large-neighbourhood search (Li, Chen, Harabor, Stuckey and Koenig, IJCAI 2021): a plan's
//! sum of costs lowered a few agents at a time. The paths of a small group of agents are
//! taken out, and each agent of the group is planned again, one after the other, by
//! SIPP, A* over the intervals in which each cell is free of the others (Phillips and
//! Likhachev, ICRA 2011); the new paths are kept when their sum of costs is lower, else the
//! old ones go back. Groups are drawn at random, or round an agent that is late (its cost
//! above its distance): the agents that pass its goal after it could have arrived, latest
//! first, then the agents its path meets.
//!
//! This is search, as the rest of `mapf` is: the distance tables of the goals' fields are its
//! heuristic, and nothing else of the paper's behaviours uses it.

use super::table::{GoalTable, Graph};
use super::{cost, plan_bytes};
use crate::random::mix;
use cnn_core::{MemoryBudget, MemoryExceeded};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::hash::{BuildHasherDefault, Hasher};
use std::mem::size_of;
use std::time::Instant;

/// The agents replanned together: 16 did better than 4, 8 or 32 after 10 s on most maps of
/// `benches/lacam3.py` (larger groups find the improvements that need several agents to
/// move aside at once; smaller ones cost less each).
const GROUP: usize = 16;
/// The most states the search of one agent makes before it gives up.
const MAX_STATES: usize = 100_000;

const WHAT: &str = "the refinement of the plan";

/// A hasher for the keys here, which are integers already well spread in their low bits
/// (cells) and high bits (the numbers of their safe intervals): one multiply, instead of
/// SipHash's rounds, which took a quarter of the refinement's time. The keys come from the
/// plan, not from outside, so they need no defence against chosen collisions.
#[derive(Debug, Default, Clone, Copy)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u32(&mut self, x: u32) {
        self.write_u64(u64::from(x));
    }

    fn write_u64(&mut self, x: u64) {
        let x = (self.0 ^ x ^ (x >> 29)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        self.0 = x ^ (x >> 32);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

type Fast = BuildHasherDefault<KeyHasher>;

/// The key of safe interval `id` of cell `v`.
fn key(id: u32, v: u32) -> u64 {
    u64::from(id) << 32 | u64::from(v)
}

const NONE: u32 = u32::MAX;

/// A plan as each agent's path up to its cost (the tick from which it rests on its goal),
/// with the ticks at which the paths hold each cell.
struct Paths<'a> {
    graph: &'a Graph,
    table: &'a GoalTable,
    goals: &'a [u32],
    paths: Vec<Vec<u32>>,
    /// For every vertex, the (tick, agent) of the paths through it, by tick; a path's last
    /// cell is included.
    visits: Vec<Vec<(u32, u32)>>,
    /// For every vertex, the agent whose goal it is (it rests there from the end of its path
    /// on), or `NONE`.
    goal_of: Vec<u32>,
}

/// A state of the search of one agent: a cell, the safe interval `lo..=hi` of ticks in which
/// it is free (its number `id` among the cell's intervals), the tick the agent arrives, and
/// the state it came from.
#[derive(Debug, Clone, Copy)]
struct State {
    v: u32,
    id: u32,
    hi: usize,
    t: usize,
    parent: u32,
}

impl<'a> Paths<'a> {
    /// The paths of `configs`, cut at the agents' `costs`.
    fn new(
        graph: &'a Graph,
        table: &'a GoalTable,
        goals: &'a [u32],
        configs: &[Vec<u32>],
        costs: &[usize],
    ) -> Self {
        let paths: Vec<Vec<u32>> = costs
            .iter()
            .enumerate()
            .map(|(k, &cost)| configs[..=cost].iter().map(|c| c[k]).collect())
            .collect();
        let mut goal_of = vec![NONE; graph.vertices()];
        for (k, &g) in goals.iter().enumerate() {
            goal_of[g as usize] = k as u32;
        }
        let mut paths = Paths {
            graph,
            table,
            goals,
            paths,
            visits: vec![Vec::new(); graph.vertices()],
            goal_of,
        };
        for k in 0..goals.len() {
            paths.hold(k);
        }
        paths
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
            let list = &mut self.visits[v as usize];
            let i = list.partition_point(|&(s, _)| (s as usize) < t);
            list.insert(i, (t as u32, k as u32));
        }
    }

    fn release(&mut self, k: usize) {
        for (t, &v) in self.paths[k].iter().enumerate() {
            let list = &mut self.visits[v as usize];
            let i = list.partition_point(|&(s, _)| (s as usize) < t);
            if let Some(j) = list[i..].iter().position(|&(_, a)| a as usize == k) {
                list.remove(i + j);
            }
        }
    }

    /// The tick from which an agent (other than those taken out) rests on `v` for good.
    fn rest(&self, v: u32, out: &[bool]) -> Option<usize> {
        let k = self.goal_of[v as usize];
        (k != NONE && !out[k as usize]).then(|| self.cost(k as usize))
    }

    /// The agent (other than those taken out) in `v` at tick `t`.
    fn occupant(&self, v: u32, t: usize, out: &[bool]) -> Option<usize> {
        let list = &self.visits[v as usize];
        let i = list.partition_point(|&(s, _)| (s as usize) < t);
        if let Some(&(s, k)) = list.get(i)
            && s as usize == t
        {
            return Some(k as usize);
        }
        self.rest(v, out)
            .filter(|&r| t >= r)
            .map(|_| self.goal_of[v as usize] as usize)
    }

    /// The safe intervals of `v` (maximal runs of ticks in which no other agent holds it)
    /// that reach `from..=to`, as `(lo, hi, id)`; `hi` is `usize::MAX` for the last one when
    /// no agent rests on `v`.
    fn safe(
        &self,
        v: u32,
        from: usize,
        to: usize,
        out: &[bool],
        into: &mut Vec<(usize, usize, u32)>,
    ) {
        into.clear();
        let list = &self.visits[v as usize];
        // Held for good from `rest` on.
        let rest = self.rest(v, out).unwrap_or(usize::MAX);
        let mut i = list.partition_point(|&(s, _)| (s as usize) < from);
        // The interval that holds `from` (or the first after it) begins after visit i - 1.
        let mut lo = if i == 0 {
            0
        } else {
            list[i - 1].0 as usize + 1
        };
        while lo <= to && lo < rest {
            // It ends before the next visit, or before the rest.
            let stop = list
                .get(i)
                .map_or(usize::MAX, |&(s, _)| s as usize)
                .min(rest);
            if stop > lo {
                let hi = if stop == usize::MAX { stop } else { stop - 1 };
                if hi >= from {
                    into.push((lo, hi, i as u32));
                }
            }
            if i >= list.len() || stop == rest {
                break;
            }
            lo = list[i].0 as usize + 1;
            i += 1;
        }
    }

    /// The cheapest path of agent `k` against the others' that costs at most `bound`, or
    /// `None` when none does (or the search passes `MAX_STATES` states): SIPP, A* over the
    /// cells' safe intervals (Phillips and Likhachev, 2011) on the agent's goal distances.
    /// The agent must reach its goal in the goal's last interval, so that it can rest there.
    ///
    /// The agent cannot rest on its goal before the goal's last interval opens, at `free`
    /// (after the others' last visit), so a state that arrives at tick t in a cell at
    /// distance h costs at least max(t + h, free). That bound is consistent (it never falls
    /// along a move), so the search stays optimal, and where the goal is visited late it
    /// explores the cells near the goal first instead of every state that could arrive
    /// early; a goal that opens only after `bound` ends the search before it starts.
    fn plan(&self, k: usize, out: &[bool], bound: usize) -> Option<Vec<u32>> {
        let (start, goal) = (self.paths[k][0], self.goals[k]);
        let mut segments = Vec::new();
        self.safe(goal, 0, usize::MAX - 1, out, &mut segments);
        let &(free, _, _) = segments.last().filter(|s| s.1 == usize::MAX)?;
        if free > bound {
            return None;
        }
        let h = |v: u32| self.table.dist(k, v) as usize;
        // The least cost of a state at `v` at tick `t`, and the tie-break: nearer the goal.
        let f = |v: u32, t: usize| (t + h(v)).max(free);
        self.safe(start, 0, 0, out, &mut segments);
        let &(_, hi, id) = segments.first()?;
        let mut states = vec![State {
            v: start,
            id,
            hi,
            t: 0,
            parent: NONE,
        }];
        let mut best: HashMap<u64, usize, Fast> = HashMap::default();
        best.insert(key(id, start), 0);
        let mut open = BinaryHeap::new();
        open.push(Reverse((f(start, 0), h(start), Reverse(0usize), 0u32)));
        while let Some(Reverse((_, _, Reverse(t), at))) = open.pop() {
            let s = states[at as usize];
            if best.get(&key(s.id, s.v)).is_some_and(|&b| b < t) {
                continue;
            }
            if s.v == goal && s.hi == usize::MAX {
                let mut path = vec![0; t + 1];
                let mut at = at;
                let mut end = t + 1;
                while at != NONE {
                    let s = states[at as usize];
                    path[s.t..end].fill(s.v);
                    end = s.t;
                    at = s.parent;
                }
                return Some(path);
            }
            // Leave v at a tick in t..=hi, so arrive next door in t + 1..=hi + 1.
            let last = s.hi.saturating_add(1);
            for &u in self.graph.neighbours(s.v) {
                self.safe(u, t + 1, last, out, &mut segments);
                for &(lo, hi, id) in &segments {
                    let mut arrive = lo.max(t + 1);
                    // No swap: the agent leaving u for v as we leave v for u.
                    while arrive <= hi.min(last)
                        && self
                            .occupant(u, arrive - 1, out)
                            .is_some_and(|x| self.at(x, arrive) == s.v)
                    {
                        arrive += 1;
                    }
                    if arrive > hi.min(last) || f(u, arrive) > bound {
                        continue;
                    }
                    let slot = best.entry(key(id, u)).or_insert(usize::MAX);
                    if *slot <= arrive {
                        continue;
                    }
                    *slot = arrive;
                    if states.len() >= MAX_STATES {
                        return None;
                    }
                    states.push(State {
                        v: u,
                        id,
                        hi,
                        t: arrive,
                        parent: at,
                    });
                    open.push(Reverse((
                        f(u, arrive),
                        h(u),
                        Reverse(arrive),
                        (states.len() - 1) as u32,
                    )));
                }
            }
        }
        None
    }
}

/// Lowers the sum of costs of the solution `configs` (every agent ends on its goal) until
/// `deadline`, and returns the plan as configurations again. `progress` hears of every lower
/// sum of costs.
///
/// Memory: the visits of the cells, 8 bytes a tick of every agent's path (twice, for the
/// lists' growth) and 28 bytes a cell, and one search's states are charged to `budget`
/// first.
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
) -> Result<Vec<Vec<u32>>, MemoryExceeded> {
    let n = goals.len();
    let costs: Vec<usize> = (0..n).map(|k| cost(configs, goals, k)).collect();
    // A path holds its cells from tick 0 to its cost.
    let entries: usize = costs.iter().map(|c| c + 1).sum();
    // The visits (doubled for the lists' growth) and the lists themselves, the goals of the
    // cells, the paths, and one search's states, best arrivals (a hash table's entry and
    // control byte, at most 8/7 full, doubled as it grows) and heap, doubled again for the
    // growth of the lists; and the old paths of a group, kept while it is planned.
    let bytes = 2 * entries * size_of::<(u32, u32)>()
        + graph.vertices() * (size_of::<Vec<(u32, u32)>>() + size_of::<u32>())
        + entries * size_of::<u32>()
        + 2 * MAX_STATES * (size_of::<State>() + 2 * (size_of::<(u64, usize)>() + 1) * 8 / 7 + 24)
        + GROUP * configs.len() * size_of::<u32>()
        + costs.len() * size_of::<usize>();
    budget.charge(bytes, WHAT)?;
    let mut sum: usize = costs.iter().sum();
    let mut paths = Paths::new(graph, table, goals, configs, &costs);
    drop(costs);
    let mut out = vec![false; n];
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
            around(&paths, a, &out, &mut random)
        } else {
            let mut group = Vec::with_capacity(GROUP);
            fill_at_random(&mut group, n, &mut random);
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
        // The least the agents still to plan can cost: their distances.
        let mut rest: usize = order
            .iter()
            .map(|&k| table.dist(k, paths.paths[k][0]) as usize)
            .sum();
        for &k in &order {
            let least = table.dist(k, paths.paths[k][0]) as usize;
            rest -= least;
            // The group must cost less than before: k at most what the others leave.
            let Some(bound) = before.checked_sub(after + rest + 1) else {
                ok = false;
                break;
            };
            match paths.plan(k, &out, bound) {
                Some(path) => {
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
    budget.charge(plan_bytes(makespan + 1, n), "the plan")?;
    let configs = (0..=makespan)
        .map(|t| (0..n).map(|k| paths.at(k, t)).collect())
        .collect();
    Ok(configs)
}

/// Adds distinct agents of `0..n`, drawn at random, until `group` holds `GROUP` of them (or
/// all `n`).
fn fill_at_random(group: &mut Vec<usize>, n: usize, random: &mut dyn FnMut(usize) -> usize) {
    while group.len() < GROUP.min(n) {
        let k = random(n);
        if !group.contains(&k) {
            group.push(k);
        }
    }
}

/// A group round the late agent `a`: `a`; the agents that pass its goal after it could have
/// arrived there, latest first (they keep it from resting, the commonest delay where goals
/// lie in corridors); the agents beside its path (one move away, at the same tick); and random
/// ones to make up the number. `out` marks no agent (none is taken out between groups).
fn around(
    paths: &Paths<'_>,
    a: usize,
    out: &[bool],
    random: &mut dyn FnMut(usize) -> usize,
) -> Vec<usize> {
    let n = paths.goals.len();
    let mut group = vec![a];
    let goal = paths.goals[a];
    let arrive = paths.table.dist(a, paths.paths[a][0]);
    // The latest first: the last to pass is the one that keeps it from resting sooner.
    for &(t, b) in paths.visits[goal as usize].iter().rev() {
        let b = b as usize;
        if t >= arrive && !group.contains(&b) {
            group.push(b);
            if group.len() == GROUP.min(n) {
                return group;
            }
        }
    }
    'walk: for (t, &v) in paths.paths[a].iter().enumerate() {
        for &u in paths.graph.neighbours(v) {
            if let Some(b) = paths.occupant(u, t, out)
                && !group.contains(&b)
            {
                group.push(b);
                if group.len() == GROUP.min(n) {
                    break 'walk;
                }
            }
        }
    }
    fill_at_random(&mut group, n, random);
    group
}
