//! LaCAM (Okumura, AAAI 2023): a search over configurations that uses PIBT to generate each
//! successor, so that an instance where the local rule alone would cycle for ever is solved.
//!
//! This is the optional centralised layer of the MAPF planner: it keeps every configuration
//! it has seen and backtracks over them. The moves themselves still come from the local rule
//! on the distance fields; the search only constrains which agent goes where first when a
//! configuration repeats.

use super::pibt::Pibt;
use super::table::{GoalTable, Graph};
use crate::random::mix;
use std::collections::{HashMap, VecDeque};

/// A low-level node: agents `who[k]` must go to `cell[k]`.
#[derive(Debug, Clone, Default)]
struct Constraint {
    pairs: Vec<(u32, u32)>,
}

#[derive(Debug)]
struct Node {
    config: Vec<u32>,
    parent: Option<usize>,
    priorities: Vec<f64>,
    order: Vec<u32>,
    pending: VecDeque<Constraint>,
    depth: usize,
}

/// What a search did: the configurations it kept (and how many of them lie below the depth
/// limit, so that they may have successors) and the low-level nodes (constraints) it made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Work {
    pub configurations: usize,
    pub below_limit: usize,
    pub constraints: usize,
}

/// How a search ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Found {
    /// The configurations from the starts to the goals.
    Solution(Vec<Vec<u32>>),
    /// Every reachable configuration (within the depth limit) was tried.
    Exhausted,
    /// The node budget ran out.
    Budget,
}

/// Priorities as PIBT updates them: +1 for an agent not on its goal, the fractional
/// tie-breaker alone for one that is.
pub(crate) fn next_priorities(old: &[f64], config: &[u32], goals: &[u32]) -> Vec<f64> {
    old.iter()
        .zip(config.iter().zip(goals))
        .map(|(&p, (&c, &g))| if c == g { p - p.floor() } else { p + 1.0 })
        .collect()
}

/// Agents by decreasing priority.
pub(crate) fn order_of(priorities: &[f64]) -> Vec<u32> {
    let mut order: Vec<u32> = (0..priorities.len() as u32).collect();
    order.sort_by(|&a, &b| priorities[b as usize].total_cmp(&priorities[a as usize]));
    order
}

/// Runs the search from `starts` to `goals` (flat cells). `max_depth` bounds the length of a
/// solution in ticks; `max_nodes` the configurations kept. `progress` is called with the
/// number of configurations every 4 096 of them.
///
/// A configuration at the depth limit has no successor to keep, so it is a dead end: its
/// low-level nodes are never made. (They were, once: each visit of such a configuration
/// queued up to 9 more constraints and kept none, so a small depth limit let the low-level
/// tree, up to 9^N constraints for N agents, fill the memory while the node budget, which
/// counts configurations only, never ran out.) The low-level trees of the configurations
/// below the limit are not budgeted yet: on an instance with no plan and many agents in a
/// small space they can still grow large before the search ends.
#[allow(clippy::too_many_arguments)]
pub(crate) fn search(
    graph: &Graph,
    table: &GoalTable,
    starts: &[u32],
    goals: &[u32],
    initial_priorities: Vec<f64>,
    seed: u64,
    max_depth: usize,
    max_nodes: usize,
    progress: &mut dyn FnMut(usize),
    work: &mut Work,
) -> Found {
    let n = starts.len();
    let mut pibt = Pibt::new(graph.cells(), n, seed);
    let mut nodes: Vec<Node> = Vec::new();
    let mut seen: HashMap<Vec<u32>, usize> = HashMap::new();
    let order = order_of(&initial_priorities);
    nodes.push(Node {
        config: starts.to_vec(),
        parent: None,
        priorities: initial_priorities,
        order,
        pending: VecDeque::from([Constraint::default()]),
        depth: 0,
    });
    seen.insert(starts.to_vec(), 0);
    work.configurations = 1;
    work.below_limit = usize::from(max_depth > 0);
    work.constraints = 1;
    let mut open = vec![0usize];
    let mut calls: u64 = 0;
    while let Some(&top) = open.last() {
        if nodes[top].config == goals {
            return Found::Solution(path_to(&nodes, top));
        }
        if nodes[top].depth >= max_depth {
            nodes[top].pending = VecDeque::new();
            open.pop();
            continue;
        }
        let Some(low) = nodes[top].pending.pop_front() else {
            open.pop();
            continue;
        };
        // Expand the low-level node: constrain the next agent in order to each of its moves.
        let node = &nodes[top];
        if low.pairs.len() < n {
            let agent = node.order[low.pairs.len()];
            let here = node.config[agent as usize];
            let mut cells: Vec<u32> = graph.neighbours(here).to_vec();
            cells.push(here);
            cells.sort_by_key(|&c| mix(seed ^ calls, u64::from(c)));
            work.constraints += cells.len();
            for c in cells {
                let mut pairs = low.pairs.clone();
                pairs.push((agent, c));
                nodes[top].pending.push_back(Constraint { pairs });
            }
        }
        calls += 1;
        let node = &nodes[top];
        let Some(config) = pibt.step(graph, table, &node.config, &node.order, &low.pairs, calls)
        else {
            continue;
        };
        if let Some(&known) = seen.get(&config) {
            open.push(known);
            continue;
        }
        if nodes.len() >= max_nodes {
            return Found::Budget;
        }
        let priorities = next_priorities(&node.priorities, &config, goals);
        let order = order_of(&priorities);
        let depth = node.depth + 1;
        let id = nodes.len();
        seen.insert(config.clone(), id);
        work.configurations += 1;
        work.below_limit += usize::from(depth < max_depth);
        nodes.push(Node {
            config,
            parent: Some(top),
            priorities,
            order,
            pending: VecDeque::from([Constraint::default()]),
            depth,
        });
        open.push(id);
        if nodes.len().is_multiple_of(4096) {
            progress(nodes.len());
        }
    }
    Found::Exhausted
}

fn path_to(nodes: &[Node], mut id: usize) -> Vec<Vec<u32>> {
    let mut path = vec![nodes[id].config.clone()];
    while let Some(p) = nodes[id].parent {
        path.push(nodes[p].config.clone());
        id = p;
    }
    path.reverse();
    path
}
