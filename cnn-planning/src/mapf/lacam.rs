//! LaCAM (Okumura, AAAI 2023): a search over configurations that uses PIBT to generate each
//! successor, so that an instance where the local rule alone would cycle for ever is solved;
//! and LaCAM* (Okumura, IJCAI 2023), the same search continued after its first solution.
//!
//! This is the optional centralised layer of the MAPF planner: it keeps every configuration
//! it has seen and backtracks over them. The moves themselves still come from the local rule
//! on the distance fields; the search only constrains which agent goes where first when a
//! configuration repeats.
//!
//! On one revisit in a thousand (drawn from the seed) the search goes back to the starts
//! instead, as LaCAM3 does: a restart that leaves a tree of constraints stuck below a cycle.
//!
//! LaCAM* keeps, for every configuration, the cheapest way to it found so far (`g`, in the
//! sum of loss: an agent costs 1 a tick unless it is on its goal before and after the tick)
//! and the configurations it leads to. When a successor is one already seen, the costs below
//! it are lowered where the new edge is cheaper (rewiring). Once a solution is known,
//! configurations whose cost plus the sum of their agents' distances (`f = g + h`, a lower
//! bound of every plan through them) is no less than the solution's are dropped. When none is
//! left, the solution is optimal in the sum of loss.

use super::guide::Guide;
use super::pibt::Pibt;
use super::plan_bytes;
use super::table::{GoalTable, Graph};
use crate::random::mix;
use cnn_core::{MemoryBudget, MemoryExceeded};
use std::collections::HashMap;
use std::mem::{size_of, size_of_val};

/// A low-level node: agent `agent` must go to `cell`, besides what its parent imposes (the
/// root, at index 0, imposes nothing). `depth` is the number of agents constrained.
#[derive(Debug, Clone, Copy)]
struct Low {
    parent: u32,
    agent: u32,
    cell: u32,
    depth: u32,
}

#[derive(Debug)]
struct Node {
    config: Vec<u32>,
    parent: Option<usize>,
    /// The cheapest sum of loss from the starts found so far, and the sum of the agents'
    /// distances to their goals (a lower bound of the loss still to come).
    g: u64,
    h: u64,
    /// The configurations this one leads to, as they were found.
    successors: Vec<u32>,
    priorities: Vec<f64>,
    order: Vec<u32>,
    /// The low-level tree in the order it is searched (breadth first): `low[next..]` are
    /// still to be tried. Freed once every one has been.
    low: Vec<Low>,
    next: usize,
    depth: usize,
}

impl Node {
    fn new(
        config: Vec<u32>,
        parent: Option<usize>,
        (g, h): (u64, u64),
        priorities: Vec<f64>,
        depth: usize,
    ) -> Self {
        let order = order_of(&priorities);
        let root = Low {
            parent: 0,
            agent: 0,
            cell: 0,
            depth: 0,
        };
        Node {
            config,
            parent,
            g,
            h,
            successors: Vec::new(),
            priorities,
            order,
            low: vec![root],
            next: 0,
            depth,
        }
    }

    /// The bytes a new node of `n` agents holds outside the node list.
    fn heap_bytes(n: usize) -> usize {
        n * (2 * size_of::<u32>() + size_of::<f64>()) + size_of::<Low>()
    }
}

/// What a search did: the configurations it kept (and how many of them lie below the depth
/// limit, so that they may have successors) and the low-level nodes (constraints) it made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Work {
    pub configurations: usize,
    pub below_limit: usize,
    pub constraints: usize,
}

/// What the search tells its observer: the configurations kept, and the sum of costs of the
/// best solution so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Searched {
    pub configurations: usize,
    pub sum_of_costs: Option<usize>,
}

/// When the search stops: at its first solution; at its first solution or at a deadline,
/// whichever comes first; or once a deadline has passed (having found one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Until {
    First,
    FirstBefore(std::time::Instant),
    Deadline(std::time::Instant),
}

impl Until {
    /// Whether the search ends at its first solution (plain LaCAM, which keeps no costs).
    fn first(self) -> bool {
        matches!(self, Until::First | Until::FirstBefore(_))
    }
}

/// How a search ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Found {
    /// The configurations from the starts to the goals, and whether the search proved that no
    /// plan has a smaller sum of loss (within the depth limit).
    Solution(Vec<Vec<u32>>, bool),
    /// Every reachable configuration (within the depth limit) was tried.
    Exhausted,
    /// The node budget ran out.
    Budget,
    /// The deadline of [`Until::FirstBefore`] passed first.
    OutOfTime,
}

/// Priorities as PIBT updates them: +1 for an agent not on its goal, the fractional
/// tie-breaker alone for one that is.
pub(crate) fn next_priorities(old: &[f64], config: &[u32], goals: &[u32]) -> Vec<f64> {
    old.iter()
        .zip(config.iter().zip(goals))
        .map(|(&p, (&c, &g))| if c == g { p - p.floor() } else { p + 1.0 })
        .collect()
}

/// The sum of loss of the tick from `from` to `to`: the agents not on their goal before or
/// after it.
fn loss(from: &[u32], to: &[u32], goals: &[u32]) -> u64 {
    from.iter()
        .zip(to)
        .zip(goals)
        .filter(|&((a, b), g)| a != g || b != g)
        .count() as u64
}

/// The sum of the agents' distances to their goals.
fn distances(table: &GoalTable, config: &[u32]) -> u64 {
    config
        .iter()
        .enumerate()
        .map(|(k, &v)| u64::from(table.dist(k, v)))
        .sum()
}

/// The sum of costs of the plan that ends at node `id`: each agent's tick after which it
/// stays on its goal, read from the end back (`off`, one flag an agent, is scratch).
fn sum_of_costs(nodes: &[Node], id: usize, goals: &[u32], off: &mut [bool]) -> usize {
    off.fill(false);
    let mut left = goals.len();
    let mut sum = 0;
    let mut at = Some(id);
    let mut tick = path_len(nodes, id);
    while let (Some(i), true) = (at, left > 0) {
        tick -= 1;
        for (k, (&v, &g)) in nodes[i].config.iter().zip(goals).enumerate() {
            if v != g && !off[k] {
                off[k] = true;
                left -= 1;
                sum += tick + 1;
            }
        }
        at = nodes[i].parent;
    }
    sum
}

/// Reports the solution at node `gid` to `progress` when it is cheaper than `best`, the best
/// so far (its sum of loss and sum of costs), and makes it the best.
fn improved(
    nodes: &[Node],
    gid: usize,
    goals: &[u32],
    off: &mut [bool],
    best: &mut Option<(u64, usize)>,
    progress: &mut dyn FnMut(Searched),
) {
    if best.is_none_or(|(loss, _)| nodes[gid].g < loss) {
        let sum_of_costs = sum_of_costs(nodes, gid, goals, off);
        *best = Some((nodes[gid].g, sum_of_costs));
        progress(Searched {
            configurations: nodes.len(),
            sum_of_costs: Some(sum_of_costs),
        });
    }
}

/// Agents by decreasing priority.
pub(crate) fn order_of(priorities: &[f64]) -> Vec<u32> {
    let mut order: Vec<u32> = (0..priorities.len() as u32).collect();
    order.sort_by(|&a, &b| priorities[b as usize].total_cmp(&priorities[a as usize]));
    order
}

const NODES: &str = "LaCAM's configurations";
const LOW: &str = "LaCAM's low-level constraints";

/// An upper bound of the bytes of a hash table that can hold `capacity` entries of
/// `entry` bytes (std's tables keep 1 control byte per slot and at least 1/8 of them free).
fn table_bytes(capacity: usize, entry: usize) -> usize {
    let slots = match capacity {
        0 => return 0,
        1..=3 => 4,
        4..=7 => 8,
        c => (c * 8 / 7).next_power_of_two(),
    };
    slots * (entry + 1) + 16
}

/// Runs the search from `starts` to `goals` (flat cells). `max_depth` bounds the length of a
/// solution in ticks; `max_nodes` the configurations kept; `budget` the bytes held; `until`
/// when to stop (the first solution is waited for, except by [`Until::FirstBefore`]).
/// `progress` is called every 4 096 configurations and at every better solution.
///
/// After the first solution the search goes on as LaCAM* (see the module's docs) until the
/// deadline, the node budget or the end of the configurations; the best solution found is
/// returned in each case. Every configuration is then charged 4 bytes more for each of its
/// successors. Stopping at the first solution, the search is plain LaCAM: it keeps no
/// successors and rewires nothing.
///
/// A configuration at the depth limit has no successor to keep, so it is a dead end: its
/// low-level nodes are never made. (They were, once: each visit of such a configuration
/// queued up to 9 more constraints and kept none, so a small depth limit let the low-level
/// tree, up to 9^N constraints for N agents, fill the memory while the node budget, which
/// counts configurations only, never ran out.)
///
/// Memory: a configuration of N agents holds its cells twice (in its node and as the key of
/// the table of those seen), its priorities and its order, `20 N` bytes, plus about 200 bytes
/// of bookkeeping; each low-level node adds 16 bytes. All of it is charged to `budget` before
/// it is allocated, and the growth of the lists (which hold the old buffer and the new for a
/// moment) too.
///
/// # Errors
/// [`MemoryExceeded`] when the next allocation would pass the budget's limit.
#[allow(clippy::too_many_arguments)]
pub(crate) fn search(
    graph: &Graph,
    table: &GoalTable,
    starts: &[u32],
    goals: &[u32],
    initial_priorities: Vec<f64>,
    (seed, swap, guide): (u64, bool, Option<&Guide>),
    (max_depth, max_nodes): (usize, usize),
    until: Until,
    budget: &mut MemoryBudget,
    progress: &mut dyn FnMut(Searched),
    work: &mut Work,
) -> Result<Found, MemoryExceeded> {
    let n = starts.len();
    let held_before = budget.used();
    // PIBT's buffers, and the scratch of one step: a configuration, its priorities and order,
    // and the constraints of one low-level node.
    budget.charge(
        Pibt::bytes(graph.vertices(), n) + Node::heap_bytes(n) + 9 * n,
        NODES,
    )?;
    let mut off = vec![false; n];
    let mut pibt = Pibt::new(graph.vertices(), n, seed, swap);
    let mut nodes: Vec<Node> = Vec::new();
    let mut seen: HashMap<Vec<u32>, usize> = HashMap::new();
    let entry = size_of::<(Vec<u32>, usize)>();
    let mut open: Vec<usize> = Vec::new();
    let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(n);
    let mut cells: Vec<u32> = Vec::new();
    let mut calls: u64 = 0;
    // Adds a configuration, charging everything it holds before it is allocated.
    let add = |nodes: &mut Vec<Node>,
               seen: &mut HashMap<Vec<u32>, usize>,
               budget: &mut MemoryBudget,
               node: Node|
     -> Result<usize, MemoryExceeded> {
        budget.charge(Node::heap_bytes(n) + size_of_val(starts), NODES)?;
        budget.reserve_one(nodes, NODES)?;
        if seen.len() == seen.capacity() {
            let old = table_bytes(seen.capacity(), entry);
            let wanted = (2 * seen.capacity()).max(4);
            budget.charge(table_bytes(wanted, entry), NODES)?;
            seen.reserve(wanted - seen.len());
            budget.release(old);
            let more =
                table_bytes(seen.capacity(), entry).saturating_sub(table_bytes(wanted, entry));
            budget.charge(more, NODES)?;
        }
        let id = nodes.len();
        seen.insert(node.config.clone(), id);
        nodes.push(node);
        Ok(id)
    };
    let h0 = distances(table, starts);
    let root = Node::new(starts.to_vec(), None, (0, h0), initial_priorities, 0);
    add(&mut nodes, &mut seen, budget, root)?;
    budget.reserve_one(&mut open, NODES)?;
    open.push(0);
    work.configurations = 1;
    work.below_limit = usize::from(max_depth > 0);
    work.constraints = 1;
    // The configuration of the goals once it is found, and the loss of the best solution
    // reported.
    let mut goal: Option<usize> = None;
    let mut best: Option<(u64, usize)> = None;
    let mut rewire: Vec<usize> = Vec::new();
    let mut ended = false;
    let mut late = false;
    // Whether the depth limit cut the search, so that an empty open list proves nothing.
    let mut cut = false;
    while let Some(&top) = open.last() {
        if goal.is_none() && nodes[top].config == goals {
            goal = Some(top);
        }
        if let Some(gid) = goal {
            improved(&nodes, gid, goals, &mut off, &mut best, progress);
            match until {
                Until::First | Until::FirstBefore(_) => break,
                Until::Deadline(at) if std::time::Instant::now() >= at => break,
                Until::Deadline(_) => {}
            }
            // No plan through this configuration can be cheaper than the one known.
            if nodes[top].g + nodes[top].h >= nodes[gid].g {
                open.pop();
                continue;
            }
        }
        let node = &mut nodes[top];
        // A configuration left unexpanded at the depth limit may have led to a cheaper plan
        // (within the limit, had a rewiring made it shallower): the proof is lost.
        cut |= node.depth >= max_depth && node.next < node.low.len();
        if node.depth >= max_depth || node.next == node.low.len() {
            budget.release(node.low.capacity() * size_of::<Low>());
            node.low = Vec::new();
            node.next = 0;
            open.pop();
            continue;
        }
        let id = node.next;
        node.next += 1;
        let low = node.low[id];
        // Expand the low-level node: constrain the next agent in order to each of its moves.
        if (low.depth as usize) < n {
            let agent = node.order[low.depth as usize];
            let here = node.config[agent as usize];
            cells.clear();
            cells.extend_from_slice(graph.neighbours(here));
            cells.push(here);
            cells.sort_by_key(|&c| mix(seed ^ calls, u64::from(graph.flat(c))));
            work.constraints += cells.len();
            for &cell in &cells {
                budget.reserve_one(&mut node.low, LOW)?;
                node.low.push(Low {
                    parent: id as u32,
                    agent,
                    cell,
                    depth: low.depth + 1,
                });
            }
        }
        // The constraints of the low-level node, the root's side first.
        pairs.clear();
        let mut at = id;
        while at != 0 {
            let l = node.low[at];
            pairs.push((l.agent, l.cell));
            at = l.parent as usize;
        }
        pairs.reverse();
        calls += 1;
        if let Until::FirstBefore(at) = until
            && calls.is_multiple_of(256)
            && std::time::Instant::now() >= at
        {
            late = true;
            break;
        }
        let node = &nodes[top];
        let Some(config) = pibt.step(
            graph,
            table,
            guide,
            &node.config,
            &node.order,
            &pairs,
            calls,
        ) else {
            continue;
        };
        if let Some(&known) = seen.get(&config) {
            // Now and then the search starts again from the starts (LaCAM3 does so on one
            // revisit in a thousand): a tree of constraints stuck deep below a cycle is left.
            let next = if mix(seed ^ 0x5eed, calls).is_multiple_of(1000) {
                0
            } else {
                known
            };
            // Plain LaCAM, stopping at its first solution, needs no costs.
            if until.first() {
                budget.reserve_one(&mut open, NODES)?;
                open.push(next);
                continue;
            }
            if !nodes[top].successors.contains(&(known as u32)) {
                budget.reserve_one(&mut nodes[top].successors, NODES)?;
                nodes[top].successors.push(known as u32);
            }
            // Lower the costs below `top` where the new edge gives a cheaper way; with a
            // solution known, a configuration made cheaper than it is searched again.
            rewire.clear();
            rewire.push(top);
            let mut k = 0;
            while k < rewire.len() {
                let from = rewire[k];
                k += 1;
                for s in 0..nodes[from].successors.len() {
                    let to = nodes[from].successors[s] as usize;
                    let g = nodes[from].g + loss(&nodes[from].config, &nodes[to].config, goals);
                    let depth = nodes[from].depth + 1;
                    if g < nodes[to].g && depth > max_depth {
                        // A cheaper way, but too long: the proof of optimality is lost.
                        cut = true;
                    } else if g < nodes[to].g {
                        let node = &mut nodes[to];
                        (node.g, node.parent, node.depth) = (g, Some(from), depth);
                        let f = g + node.h;
                        budget.reserve_one(&mut rewire, NODES)?;
                        rewire.push(to);
                        if goal.is_some_and(|gid| f < nodes[gid].g) {
                            budget.reserve_one(&mut open, NODES)?;
                            open.push(to);
                        }
                    }
                }
            }
            budget.reserve_one(&mut open, NODES)?;
            open.push(next);
            continue;
        }
        if nodes.len() >= max_nodes {
            ended = true;
            break;
        }
        let priorities = next_priorities(&node.priorities, &config, goals);
        let depth = node.depth + 1;
        let g = node.g + loss(&node.config, &config, goals);
        let h = distances(table, &config);
        let id = add(
            &mut nodes,
            &mut seen,
            budget,
            Node::new(config, Some(top), (g, h), priorities, depth),
        )?;
        if !until.first() {
            budget.reserve_one(&mut nodes[top].successors, NODES)?;
            nodes[top].successors.push(id as u32);
        }
        work.configurations += 1;
        work.below_limit += usize::from(depth < max_depth);
        budget.reserve_one(&mut open, NODES)?;
        open.push(id);
        if nodes.len().is_multiple_of(4096) {
            progress(Searched {
                configurations: nodes.len(),
                sum_of_costs: best.map(|b| b.1),
            });
        }
    }
    let found = match goal {
        Some(gid) => {
            let plan = plan_bytes(path_len(&nodes, gid), n);
            budget.charge(plan, "the plan")?;
            // A last improvement, by a rewiring just before the open list ran out.
            improved(&nodes, gid, goals, &mut off, &mut best, progress);
            // Optimal when every configuration that might lead to a cheaper plan was tried.
            let optimal = open.is_empty() && !ended && !cut;
            (Found::Solution(path_to(&nodes, gid), optimal), plan)
        }
        None if ended => (Found::Budget, 0),
        None if late => (Found::OutOfTime, 0),
        None => (Found::Exhausted, 0),
    };
    // The configurations, their table and the open list go as the search returns: only the
    // plan stays charged.
    budget.release((budget.used() - held_before) as usize - found.1);
    Ok(found.0)
}

fn path_len(nodes: &[Node], mut id: usize) -> usize {
    let mut len = 1;
    while let Some(p) = nodes[id].parent {
        len += 1;
        id = p;
    }
    len
}

fn path_to(nodes: &[Node], mut id: usize) -> Vec<Vec<u32>> {
    let mut path = Vec::with_capacity(path_len(nodes, id));
    path.push(nodes[id].config.clone());
    while let Some(p) = nodes[id].parent {
        path.push(nodes[p].config.clone());
        id = p;
    }
    path.reverse();
    path
}
