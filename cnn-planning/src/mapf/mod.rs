//! Beyond the paper: every robot with a goal of its own, multi-agent path finding (MAPF) as
//! the benchmark of Stern et al. (SoCS 2019) poses it.
//!
//! The paper's object does the work: each distinct goal gets one diffusion field (eqs. 4–7),
//! solved once by the engine's exact schedule and kept as a compact distance table. What the
//! paper's greedy ascent cannot do — robots with different goals meeting head-on in a
//! corridor — a local rule on those fields settles: PIBT, priority inheritance with
//! backtracking (Okumura et al., 2022). Each robot wants the neighbour nearest its goal by its
//! own field; a robot that is pushed inherits the pusher's priority and must move or fail; a
//! robot's priority grows with the time it has not been on its goal.
//! Two robots that face each other in a corridor cannot pass by pushing; with the swap
//! ([`MapfConfig::swap`], on by default, after Okumura's LaCAM*, AAMAS 2024) one backs away
//! to the nearest branch, pulling the other after it, and they pass there.
//!
//! Alone, PIBT can cycle for ever on dense instances. [`Search::Lacam`] (the default) adds the
//! one centralised layer, LaCAM (Okumura, AAAI 2023): a search over the configurations PIBT
//! generates, which backtracks when one repeats. It is complete: every solvable instance is
//! solved, given the node budget. [`Search::Local`] runs the local rule alone, tick by tick.
//!
//! With a time limit ([`MapfConfig::time_limit`]) the search is anytime: the first solution
//! is kept as soon as it is found, and the rest of the time refines it
//! ([`MapfConfig::refiner`]). [`Refiner::Lns`] (the default) first spreads the agents out
//! (space-utilisation optimisation, Han and Yu, ICRA 2022, as LaCAM3 uses it): each agent
//! gets a guide path at most 10 moves longer than its shortest that meets the others' guide
//! paths as seldom as possible, and LaCAM runs again with PIBT trying each agent's next guide
//! cell first; the plan of the lower sum of costs is kept. Plain PIBT sends every agent down
//! its shortest path, over the others' goals and into the same corridors, so the guided plan
//! is often far cheaper (on a 1,000-agent warehouse, 0.5 % above the lower bound against
//! 35 %). The rest of the time is large-neighbourhood search (Li et al., IJCAI 2021): a few
//! agents at a time are planned again by SIPP (A* over the intervals in which each cell is
//! free) against the others' paths, and kept when their sum of costs is lower.
//! [`Refiner::Lacam`] is LaCAM* (Okumura, IJCAI 2023), the same search continued with
//! rewiring, which lowers the plan's sum of loss (the ticks in which an agent is not resting
//! on its goal) and, given the time, proves it optimal ([`MapfPlan::optimal`]): the choice
//! for small instances. The observer of [`Mapf::solve`] hears of every better plan.
//!
//! This module is the one place in the crate that searches: the behaviours of the paper
//! move their robots on fields alone.
//!
//! The rules are the benchmark's: 4-connected unit moves or waits, no two robots in one cell
//! (vertex conflict), no two robots swapping along an edge (edge conflict). [`Moves::Eight`]
//! is the paper's 8-connected rule (diagonals may pass between two blocked cells). A robot's
//! cost is the tick after which it stays on its goal for good; the sum of costs and the
//! makespan are their sum and maximum.
//!
//! ```
//! use cnn_planning::mapf::{Mapf, MapfConfig, Moves};
//! use cnn_planning::GridMap;
//! use cnn_core::Execution;
//! use ndarray::Array2;
//!
//! // A corridor with one passing place: two robots must pass each other.
//! let mut free = Array2::from_elem((2, 7), false);
//! free.row_mut(0).fill(true);
//! free[(1, 3)] = true;
//! let map = GridMap::new(free)?;
//! let (starts, goals) = ([(0, 0), (0, 6)], [(0, 6), (0, 0)]);
//! let mapf = Mapf::new(&map, &starts, &goals, Moves::Four, Execution::Serial)?;
//! let plan = mapf.solve(&MapfConfig::default(), |_| {});
//! assert_eq!(plan.solved(), 2);
//! assert!(plan.sum_of_costs().is_some_and(|c| c >= mapf.lower_bound()));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod guide;
mod lacam;
mod lns;
mod pibt;
mod table;

use crate::error::{Coord, PlanningError};
use crate::map::GridMap;
use crate::random::mix;
use cnn_core::{Execution, MemoryBudget, MemoryExceeded, MemoryLimit};
use lacam::Found;
use pibt::Pibt;
use std::mem::size_of;
use std::time::{Duration, Instant};
use table::{GoalTable, Graph, UNREACHABLE};

/// Which moves a robot may make in a tick (besides waiting).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Moves {
    /// Up, down, left, right: the MAPF benchmark's rule.
    #[default]
    Four,
    /// The eight neighbours, as in the paper.
    Eight,
}

/// How the moves are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Search {
    /// PIBT inside LaCAM's search over configurations: complete (centralised).
    #[default]
    Lacam,
    /// PIBT alone, tick by tick: purely local, but it may cycle on dense instances.
    Local,
}

/// How a solution is refined in the time that is left ([`MapfConfig::time_limit`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Refiner {
    /// Guide paths that spread the agents out and LaCAM again along them (the cheaper plan
    /// is kept), then large-neighbourhood search: groups of 16 agents, drawn at random or
    /// round a late agent, planned again by SIPP (A* over safe intervals) and kept when
    /// their sum of costs is lower.
    #[default]
    Lns,
    /// LaCAM*: the search goes on with rewiring; eventually optimal in the sum of loss, and
    /// slow to improve on hundreds of agents. It lowers the sum of loss, and the sum of
    /// costs may rise with it (a robot that reaches its goal early and steps off it later
    /// costs less loss than one that arrives late).
    Lacam,
}

/// Settings of a MAPF run.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct MapfConfig {
    /// The search.
    pub search: Search,
    /// The longest plan, in ticks.
    pub max_ticks: usize,
    /// The most configurations LaCAM keeps (each holds one cell per robot).
    pub max_nodes: usize,
    /// Seed of the tie-breaking.
    pub seed: u64,
    /// PIBT with the swap (on by default): agents that face each other in a corridor back
    /// away to the nearest branch and pass there, instead of pushing each other for ever.
    pub swap: bool,
    /// The most bytes the instance's tables and the search hold together (see
    /// [`Mapf::solve`]).
    pub memory: MemoryLimit,
    /// How long the search may refine its plan, from the start of [`Mapf::solve`]: zero (the
    /// default) returns the first solution; a longer limit refines it with
    /// [`MapfConfig::refiner`] until it has passed. The first solution is always waited
    /// for, however long it takes (the node budget and the memory limit bound that), so a
    /// run may end later than the limit. The local rule takes no time limit.
    pub time_limit: Duration,
    /// How the time limit refines the first solution.
    pub refiner: Refiner,
}

impl Default for MapfConfig {
    fn default() -> Self {
        MapfConfig {
            search: Search::Lacam,
            max_ticks: 10_000,
            max_nodes: 200_000,
            seed: 0,
            swap: true,
            memory: MemoryLimit::DEFAULT,
            time_limit: Duration::ZERO,
            refiner: Refiner::Lns,
        }
    }
}

impl MapfConfig {
    /// With the search `search`.
    pub fn with_search(mut self, search: Search) -> Self {
        self.search = search;
        self
    }

    /// With at most `ticks` ticks.
    pub fn with_max_ticks(mut self, ticks: usize) -> Self {
        self.max_ticks = ticks;
        self
    }

    /// With at most `nodes` configurations kept by the search.
    pub fn with_max_nodes(mut self, nodes: usize) -> Self {
        self.max_nodes = nodes;
        self
    }

    /// With at most `limit` bytes held by the tables and the search together.
    pub fn with_memory_limit(mut self, limit: MemoryLimit) -> Self {
        self.memory = limit;
        self
    }

    /// With PIBT's swap on or off.
    pub fn with_swap(mut self, swap: bool) -> Self {
        self.swap = swap;
        self
    }

    /// With the tie-breaking seed `seed`.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// With `limit` to refine the plan in (see [`MapfConfig::time_limit`]).
    pub fn with_time_limit(mut self, limit: Duration) -> Self {
        self.time_limit = limit;
        self
    }

    /// With the refiner `refiner`.
    pub fn with_refiner(mut self, refiner: Refiner) -> Self {
        self.refiner = refiner;
        self
    }
}

/// What [`Mapf::solve`] tells its observer, every 4 096 configurations (or 256 ticks of the
/// local rule) and at every better plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct MapfProgress {
    /// The time since the start of the run.
    pub elapsed: Duration,
    /// The configurations the search keeps, or the ticks the local rule has taken.
    pub work: usize,
    /// The sum of costs of the best plan so far, once the search has one.
    pub sum_of_costs: Option<usize>,
    /// The sum of the robots' shortest-path lengths ([`Mapf::lower_bound`]).
    pub lower_bound: usize,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum MapfOutcome {
    /// Every robot is on its goal.
    Solved,
    /// The tick limit was reached first (the local rule), or LaCAM found no plan within it.
    TickLimit,
    /// LaCAM kept `max_nodes` configurations without a plan.
    NodeBudget,
    /// LaCAM tried every configuration the robots can reach, none deeper than the tick limit,
    /// and none is the goals': no plan exists (two robots that must swap in a corridor, for
    /// one).
    Impossible,
    /// The search would have passed [`MapfConfig::memory`]: the configurations, the open
    /// list or the plan (the local rule's ticks) filled it. The plan holds the ticks kept so
    /// far (the local rule) or the starts (the search).
    MemoryLimit,
}

/// A MAPF instance on a map: starts, goals and one distance table per distinct goal.
#[derive(Debug, Clone)]
pub struct Mapf {
    graph: Graph,
    table: GoalTable,
    starts: Vec<u32>,
    goals: Vec<u32>,
}

impl Mapf {
    /// The instance of robots `k` going from `starts[k]` to `goals[k]` under `moves`; the
    /// goals' fields are solved here, spread over threads with [`Execution::Parallel`].
    ///
    /// # Errors
    /// [`PlanningError::NoRobots`], [`PlanningError::Count`] when the lists differ in length,
    /// [`PlanningError::OutsideMap`] / [`PlanningError::OnObstacle`] for a bad cell,
    /// [`PlanningError::SharedStart`], [`PlanningError::SharedGoal`], and
    /// [`PlanningError::Unreachable`] when a goal cannot be reached from its start.
    pub fn new(
        map: &GridMap,
        starts: &[Coord],
        goals: &[Coord],
        moves: Moves,
        exec: Execution,
    ) -> Result<Self, PlanningError> {
        Self::within(map, starts, goals, moves, exec, MemoryLimit::DEFAULT)
    }

    /// [`Mapf::new`] with the goals' tables bounded by `limit` bytes: a table takes 2 bytes a
    /// cell of the map (4 on a map of 65 535 free cells or more) per distinct goal, so
    /// `1000` goals on a 256 × 256 map take 125 MiB.
    ///
    /// # Errors
    /// Those of [`Mapf::new`], and [`PlanningError::MemoryLimit`] (before anything is built)
    /// when the tables would take more than `limit`.
    pub fn within(
        map: &GridMap,
        starts: &[Coord],
        goals: &[Coord],
        moves: Moves,
        exec: Execution,
        limit: MemoryLimit,
    ) -> Result<Self, PlanningError> {
        if starts.is_empty() {
            return Err(PlanningError::NoRobots);
        }
        if goals.len() != starts.len() {
            return Err(PlanningError::Count {
                what: "goals",
                value: goals.len(),
                why: "there must be one goal per start",
            });
        }
        for (k, (&s, &g)) in starts.iter().zip(goals).enumerate() {
            for (what, cell) in [("start", s), ("goal", g)] {
                map.check_free(&format!("robot {k}'s {what}"), cell)?;
            }
        }
        for (list, is_start) in [(starts, true), (goals, false)] {
            let mut sorted: Vec<(Coord, usize)> = list.iter().copied().zip(0..).collect();
            sorted.sort_unstable();
            if let Some(w) = sorted.windows(2).find(|w| w[0].0 == w[1].0) {
                let (first, second, cell) = (w[0].1, w[1].1, w[0].0);
                return Err(if is_start {
                    PlanningError::SharedStart {
                        first,
                        second,
                        cell,
                    }
                } else {
                    PlanningError::SharedGoal {
                        first,
                        second,
                        cell,
                    }
                });
            }
        }
        let graph = Graph::new(map, moves);
        // Every cell is free (checked above), so every one is a vertex.
        let vertices = |cells: &[Coord]| -> Vec<u32> {
            cells
                .iter()
                .map(|&c| graph.vertex(c).unwrap_or(u32::MAX))
                .collect()
        };
        let (starts, goals_flat) = (vertices(starts), vertices(goals));
        let table = GoalTable::new(map, &graph, &goals_flat, moves, exec, limit)?;
        for (k, &s) in starts.iter().enumerate() {
            if table.dist(k, s) == UNREACHABLE {
                return Err(PlanningError::Unreachable {
                    from: graph.cell(s),
                    goal: goals[k],
                });
            }
        }
        Ok(Mapf {
            graph,
            table,
            starts,
            goals: goals_flat,
        })
    }

    /// The number of robots.
    pub fn robots(&self) -> usize {
        self.starts.len()
    }

    /// Moves from `cell` to robot `robot`'s goal, or `None` when it cannot be reached.
    pub fn distance(&self, robot: usize, cell: Coord) -> Option<usize> {
        if robot >= self.robots() {
            return None;
        }
        let d = self.table.dist(robot, self.graph.vertex(cell)?);
        (d != UNREACHABLE).then_some(d as usize)
    }

    /// The sum of the robots' shortest-path lengths: a lower bound of every plan's sum of
    /// costs.
    pub fn lower_bound(&self) -> usize {
        (0..self.robots())
            .map(|k| self.table.dist(k, self.starts[k]) as usize)
            .sum()
    }

    /// The distinct goals, and the bytes their distance tables take.
    pub fn tables(&self) -> (usize, usize) {
        (self.table.tables(), self.table.bytes())
    }

    /// The bytes the instance holds: the map's moves and the goals' tables.
    pub fn bytes(&self) -> usize {
        self.graph.bytes() + self.table.bytes() + 8 * self.robots()
    }

    /// Plans the robots' moves. `progress` is called now and then with the work done so far
    /// and the best plan's sum of costs (see [`MapfProgress`]).
    ///
    /// Memory: the instance's own [`Mapf::bytes`] and what the run adds stay within
    /// [`MapfConfig::memory`]; past it the run ends as [`MapfOutcome::MemoryLimit`]. The local
    /// rule keeps `4 N` bytes a tick for N robots; the search about `20 N + 200` bytes a
    /// configuration, besides its low-level constraints (16 bytes each). Whatever the limit,
    /// a run holds the plan's frame, `16 N + 48` bytes: the starts, the goals and the
    /// priorities. The refinement's steps charge theirs too: the guide paths about 40 bytes
    /// a tick of every robot's path and 300 bytes a cell, LNS 20 bytes a tick and 28 a cell
    /// and about 19 MB for its search; a step that would pass the limit is skipped, and
    /// [`MapfPlan::exceeded`] says which.
    pub fn solve(&self, config: &MapfConfig, mut progress: impl FnMut(&MapfProgress)) -> MapfPlan {
        let started = Instant::now();
        // When a time limit ends the refinement of the first solution.
        let deadline = (!config.time_limit.is_zero()).then(|| started + config.time_limit);
        let lower_bound = self.lower_bound();
        let mut tell = |work: usize, sum_of_costs: Option<usize>| {
            progress(&MapfProgress {
                elapsed: started.elapsed(),
                work,
                sum_of_costs,
                lower_bound,
            })
        };
        let n = self.robots();
        let mut budget = MemoryBudget::new(config.memory.less(self.bytes() as u64));
        let mut work = lacam::Work::default();
        // The plan's frame: its goals and the starts, and the priorities.
        let mut exceeded = budget.charge(Self::frame_bytes(n), "the plan").err();
        let priorities = self.priorities(config.seed);
        let mut optimal = false;
        let (configs, outcome) = match config.search {
            _ if exceeded.is_some() => (vec![self.starts.clone()], MapfOutcome::MemoryLimit),
            Search::Local => {
                let (configs, full) =
                    self.local(config, priorities, &mut budget, &mut |t| tell(t, None));
                let outcome = match full {
                    Err(e) => {
                        exceeded = Some(e);
                        MapfOutcome::MemoryLimit
                    }
                    Ok(outcome) => outcome,
                };
                (configs, outcome)
            }
            Search::Lacam => {
                match lacam::search(
                    &self.graph,
                    &self.table,
                    &self.starts,
                    &self.goals,
                    priorities,
                    (config.seed, config.swap, None),
                    (config.max_ticks, config.max_nodes),
                    match (deadline, config.refiner) {
                        (Some(at), Refiner::Lacam) => lacam::Until::Deadline(at),
                        _ => lacam::Until::First,
                    },
                    &mut budget,
                    &mut |s| tell(s.configurations, s.sum_of_costs),
                    &mut work,
                ) {
                    Ok(Found::Solution(path, proved)) => {
                        optimal = proved;
                        let lns = deadline
                            .filter(|&at| config.refiner == Refiner::Lns && Instant::now() < at);
                        let path = if let Some(deadline) = lns {
                            let configurations = work.configurations;
                            // A guide that does not fit leaves the first solution to LNS,
                            // and the plan says what filled the limit.
                            let (path, full) =
                                self.guided(config, path, deadline, &mut budget, &mut |sum| {
                                    tell(configurations, Some(sum))
                                });
                            exceeded = exceeded.or(full);
                            if Instant::now() >= deadline {
                                path
                            } else {
                                match lns::refine(
                                    &self.graph,
                                    &self.table,
                                    &self.goals,
                                    &path,
                                    (config.seed, deadline),
                                    &mut budget,
                                    &mut |sum| tell(configurations, Some(sum)),
                                ) {
                                    Ok(better) => better,
                                    // LNS did not fit: the plan so far (guided or first) stands,
                                    // and the plan says what filled the limit.
                                    Err(e) => {
                                        exceeded = Some(e);
                                        path
                                    }
                                }
                            }
                        } else {
                            path
                        };
                        (path, MapfOutcome::Solved)
                    }
                    // Exhausted with no configuration at the limit: every reachable one was
                    // tried, so the tick limit did not decide it.
                    Ok(Found::Exhausted) if work.below_limit == work.configurations => {
                        (vec![self.starts.clone()], MapfOutcome::Impossible)
                    }
                    Ok(Found::Exhausted) => (vec![self.starts.clone()], MapfOutcome::TickLimit),
                    Ok(Found::Budget) => (vec![self.starts.clone()], MapfOutcome::NodeBudget),
                    // Only `Until::FirstBefore` ends so, and this search waits for its first
                    // solution.
                    Ok(Found::OutOfTime) => unreachable!("the first search has no deadline"),
                    Err(e) => {
                        exceeded = Some(e);
                        (vec![self.starts.clone()], MapfOutcome::MemoryLimit)
                    }
                }
            }
        };
        // The plan in flat cells, converted in place.
        let mut configs = configs;
        for v in configs.iter_mut().flatten() {
            *v = self.graph.flat(*v);
        }
        MapfPlan {
            configs,
            goals: self.goals.iter().map(|&v| self.graph.flat(v)).collect(),
            cols: self.graph.cols,
            outcome,
            optimal,
            memory: budget.peak() + self.bytes() as u64,
            exceeded,
        }
    }

    /// The robots' first priorities: farther from their goals first (as LaCAM3 starts), ties
    /// broken by `seed`; every priority below 1, so that the fractional part is a pure
    /// tie-breaker.
    fn priorities(&self, seed: u64) -> Vec<f64> {
        let n = self.robots();
        let far = (0..n)
            .map(|k| self.table.dist(k, self.starts[k]))
            .max()
            .unwrap_or(0);
        (0..n)
            .map(|k| {
                let tie = (mix(seed, k as u64) >> 11) as f64 / (1u64 << 53) as f64;
                (f64::from(self.table.dist(k, self.starts[k])) + tie) / (f64::from(far) + 1.0)
            })
            .collect()
    }

    /// The first refinement of the solution `first`: guide paths that spread the robots out
    /// (see `guide`), built in at most half the time left before `deadline`, and LaCAM again
    /// with PIBT preferring them, until its first solution or half the time then left (the
    /// rest is LNS's whatever happens here). Returns the solution of the lower sum of costs
    /// (told to `progress` when it is the new one), and
    /// what filled the memory limit when the guide or its search would have passed it (the
    /// solution is then `first`).
    fn guided(
        &self,
        config: &MapfConfig,
        first: Vec<Vec<u32>>,
        deadline: Instant,
        budget: &mut MemoryBudget,
        progress: &mut dyn FnMut(usize),
    ) -> (Vec<Vec<u32>>, Option<MemoryExceeded>) {
        let half = || {
            let now = Instant::now();
            now + deadline.saturating_duration_since(now) / 2
        };
        let built = half();
        let guide = match guide::build(
            &self.graph,
            &self.table,
            (&self.starts, &self.goals),
            config.seed,
            built,
            budget,
        ) {
            Ok(guide) => guide,
            Err(e) => return (first, Some(e)),
        };
        // A search that fails hands back what it held (its error leaves it charged).
        let held = budget.used();
        let found = lacam::search(
            &self.graph,
            &self.table,
            &self.starts,
            &self.goals,
            self.priorities(config.seed),
            (config.seed, config.swap, Some(&guide)),
            (config.max_ticks, config.max_nodes),
            lacam::Until::FirstBefore(half()),
            budget,
            &mut |_| {},
            &mut lacam::Work::default(),
        );
        budget.release(guide.charged());
        let sum = |configs: &[Vec<u32>]| -> usize {
            (0..self.robots())
                .map(|k| cost(configs, &self.goals, k))
                .sum()
        };
        match found {
            Ok(Found::Solution(guided, _)) => {
                let plan = plan_bytes(guided.len(), self.robots());
                let (old, new) = (sum(&first), sum(&guided));
                if new < old {
                    progress(new);
                    budget.release(plan_bytes(first.len(), self.robots()));
                    (guided, None)
                } else {
                    budget.release(plan);
                    (first, None)
                }
            }
            Ok(_) => (first, None),
            Err(e) => {
                budget.release((budget.used() - held) as usize);
                (first, Some(e))
            }
        }
    }

    /// The bytes of a plan of `n` robots that holds only the starts, and of the priorities:
    /// a run holds them whatever its limit.
    fn frame_bytes(n: usize) -> usize {
        n * (2 * size_of::<u32>() + size_of::<f64>()) + 2 * size_of::<Vec<u32>>()
    }

    /// PIBT alone, one tick after another.
    fn local(
        &self,
        config: &MapfConfig,
        mut priorities: Vec<f64>,
        budget: &mut MemoryBudget,
        progress: &mut dyn FnMut(usize),
    ) -> (Vec<Vec<u32>>, Result<MapfOutcome, MemoryExceeded>) {
        let n = self.robots();
        let mut configs = vec![self.starts.clone()];
        // PIBT's buffers and one tick's scratch: priorities, order, the next configuration.
        let scratch = Pibt::bytes(self.graph.vertices(), n) + 20 * n;
        if let Err(e) = budget.charge(scratch + 4 * n, "the local rule's ticks") {
            return (configs, Err(e));
        }
        let mut pibt = Pibt::new(self.graph.vertices(), n, config.seed, config.swap);
        for tick in 0..config.max_ticks {
            let now = &configs[tick];
            if *now == self.goals {
                return (configs, Ok(MapfOutcome::Solved));
            }
            let order = lacam::order_of(&priorities);
            let next = pibt
                .step(
                    &self.graph,
                    &self.table,
                    None,
                    now,
                    &order,
                    &[],
                    tick as u64,
                )
                .unwrap_or_else(|| now.clone());
            priorities = lacam::next_priorities(&priorities, &next, &self.goals);
            let kept = budget
                .charge(4 * n, "the local rule's ticks")
                .and_then(|()| budget.reserve_one(&mut configs, "the local rule's ticks"));
            if let Err(e) = kept {
                return (configs, Err(e));
            }
            configs.push(next);
            if tick % 256 == 255 {
                progress(tick + 1);
            }
        }
        let solved = configs.last() == Some(&self.goals);
        let outcome = if solved {
            MapfOutcome::Solved
        } else {
            MapfOutcome::TickLimit
        };
        (configs, Ok(outcome))
    }
}

/// Robot `k`'s cost in the plan `configs`: the tick after which it stays on its goal for
/// good (one more than the last tick for a robot that does not end on it).
fn cost(configs: &[Vec<u32>], goals: &[u32], k: usize) -> usize {
    configs
        .iter()
        .rposition(|c| c[k] != goals[k])
        .map_or(0, |t| t + 1)
}

/// The bytes of a plan of `configs` configurations of `n` robots.
fn plan_bytes(configs: usize, n: usize) -> usize {
    configs * (n * size_of::<u32>() + size_of::<Vec<u32>>())
}

/// A plan: every robot's cell at every tick, tick 0 the starts.
#[derive(Debug, Clone, PartialEq)]
pub struct MapfPlan {
    /// Flat cells (`row × cols + col`), one list per tick.
    configs: Vec<Vec<u32>>,
    goals: Vec<u32>,
    cols: usize,
    /// How the run ended.
    pub outcome: MapfOutcome,
    /// Whether the search proved the plan optimal in the sum of loss (the ticks in which a
    /// robot is not resting on its goal; no longer than the sum of costs): LaCAM* ran out of
    /// configurations that could lead to a cheaper plan before its time limit, and
    /// [`MapfConfig::max_ticks`] never cut its search short (no configuration was left at the
    /// depth limit, and no cheaper way was refused for its length).
    pub optimal: bool,
    /// The most bytes the instance and the run held at once, as charged against
    /// [`MapfConfig::memory`].
    pub memory: u64,
    /// For a run that ended as [`MapfOutcome::MemoryLimit`]: what filled the limit, what it
    /// held and what more it asked for. For a solved run, what kept a step of the refinement
    /// of [`MapfConfig::time_limit`] from running (the guide paths or LNS; the plan is then
    /// the best one before that step).
    pub exceeded: Option<MemoryExceeded>,
}

impl MapfPlan {
    /// The last tick of the plan (its length in moves).
    pub fn ticks(&self) -> usize {
        self.configs.len() - 1
    }

    fn coord(&self, flat: u32) -> Coord {
        (flat as usize / self.cols, flat as usize % self.cols)
    }

    /// Every robot's cell at `tick`, or `None` past the end.
    pub fn positions(&self, tick: usize) -> Option<Vec<Coord>> {
        let config = self.configs.get(tick)?;
        Some(config.iter().map(|&v| self.coord(v)).collect())
    }

    /// Robot `robot`'s cell at every tick (empty for a robot the plan does not have).
    pub fn path(&self, robot: usize) -> Vec<Coord> {
        self.configs
            .iter()
            .filter_map(|c| c.get(robot).map(|&v| self.coord(v)))
            .collect()
    }

    /// Each robot's cost: the tick after which it stays on its goal for good (one more than
    /// the plan's last tick for a robot that does not end on it).
    pub fn costs(&self) -> Vec<usize> {
        (0..self.goals.len())
            .map(|k| cost(&self.configs, &self.goals, k))
            .collect()
    }

    /// Robots on their goal at the last tick.
    pub fn solved(&self) -> usize {
        self.configs.last().map_or(0, |c| {
            c.iter().zip(&self.goals).filter(|(a, b)| a == b).count()
        })
    }

    /// The largest cost, for a plan that brings every robot to its goal; `None` otherwise
    /// (a plan that failed has no makespan).
    pub fn makespan(&self) -> Option<usize> {
        self.complete()
            .then(|| self.costs().into_iter().max().unwrap_or(0))
    }

    /// The sum of the costs, for a plan that brings every robot to its goal; `None` otherwise.
    pub fn sum_of_costs(&self) -> Option<usize> {
        self.complete().then(|| self.costs().into_iter().sum())
    }

    /// Whether every robot ends on its goal.
    fn complete(&self) -> bool {
        self.solved() == self.goals.len()
    }

    /// Writes `tick,robot,row,col` for every robot at every tick, tick 0 being the start: the
    /// same columns as [`crate::Simulator::write_csv`].
    ///
    /// # Errors
    /// The writer's I/O error.
    pub fn write_csv(&self, mut out: impl std::io::Write) -> std::io::Result<()> {
        writeln!(out, "tick,robot,row,col")?;
        for (t, config) in self.configs.iter().enumerate() {
            for (k, &v) in config.iter().enumerate() {
                let c = self.coord(v);
                writeln!(out, "{t},{k},{},{}", c.0, c.1)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::lacam::{self, Found, Work};
    use super::*;

    /// A search with [`lacam::Until::FirstBefore`] whose deadline passes before its first
    /// solution ends as `OutOfTime`, holding nothing more than before it began; without the
    /// deadline the same search is solved.
    #[test]
    fn a_search_past_its_deadline_ends_out_of_time() {
        // One robot 599 moves from its goal: 599 configurations, one PIBT call each.
        let map = GridMap::new(ndarray::Array2::from_elem((1, 600), true)).unwrap();
        let mapf = Mapf::new(&map, &[(0, 0)], &[(0, 599)], Moves::Four, Execution::Serial).unwrap();
        let past = std::time::Instant::now();
        for (until, solved) in [
            (lacam::Until::FirstBefore(past), false),
            (lacam::Until::First, true),
        ] {
            let mut budget = MemoryBudget::new(MemoryLimit::DEFAULT);
            let found = lacam::search(
                &mapf.graph,
                &mapf.table,
                &mapf.starts,
                &mapf.goals,
                vec![0.5],
                (1, true, None),
                (10_000, 100_000),
                until,
                &mut budget,
                &mut |_| {},
                &mut Work::default(),
            );
            if solved {
                assert!(matches!(found, Ok(Found::Solution(..))), "{found:?}");
            } else {
                assert_eq!(found, Ok(Found::OutOfTime));
                assert_eq!(budget.used(), 0);
            }
        }
    }

    /// A depth limit too small for a solution bounds the low-level search by the configurations
    /// below the limit: the low-level tree of a configuration at the limit, up to 5^N
    /// constraints for N agents, is never built (it was, and with a hundred agents a small
    /// `max_ticks` filled the memory).
    #[test]
    fn a_depth_limit_bounds_the_low_level_search() {
        // Four robots in a row on open ground, each going to the far end of the row: at least
        // five ticks, so a limit of one or two ticks cannot be met.
        let map = GridMap::new(ndarray::Array2::from_elem((3, 7), true)).unwrap();
        let starts: Vec<Coord> = (0..4).map(|k| (1, k)).collect();
        let goals: Vec<Coord> = (0..4).map(|k| (1, 6 - k)).collect();
        let mapf = Mapf::new(&map, &starts, &goals, Moves::Four, Execution::Serial).unwrap();
        for depth in [1, 2] {
            let mut work = Work::default();
            let found = lacam::search(
                &mapf.graph,
                &mapf.table,
                &mapf.starts,
                &mapf.goals,
                vec![0.5; 4],
                (1, true, None),
                (depth, 100_000),
                lacam::Until::First,
                &mut MemoryBudget::new(MemoryLimit::DEFAULT),
                &mut |_| {},
                &mut work,
            );
            assert!(
                matches!(found, Ok(Found::Exhausted | Found::Budget)),
                "depth {depth}: {found:?}"
            );
            // Only a configuration below the limit grows a low-level tree: each of its nodes
            // constrains one more agent to one of 5 cells (four moves and a wait), so a tree
            // holds at most 1 + 5 + … + 5^4 constraints.
            let tree: usize = (0..=4).map(|k| 5usize.pow(k)).sum();
            assert!(
                work.below_limit < work.configurations,
                "depth {depth}: {work:?}"
            );
            assert!(
                work.constraints <= tree * work.below_limit,
                "depth {depth}: {work:?}"
            );
        }
    }
}
