//! The simulator: robots moving on the fields of a behaviour, by the paper's readout rule.

use crate::behaviour::{Behaviour, Layers};
use crate::error::{Coord, PlanningError};
use crate::field::{Diagonals, Diffusion, Field, FieldMode, dilate};
use crate::inputs::Inputs;
use crate::layer::{Layer, LayerUpdate, Reach};
use crate::map::{GridMap, MapOrigin};
use crate::report::{Ending, RobotReport, RunReport};
use crate::world::World;
use cnn_core::{MemoryBudget, MemoryLimit, Moore};
use cnn_templates::{CellSize, DistanceTemplate, Metric};
use ndarray::Array2;
use std::collections::HashMap;
use std::ops::ControlFlow;

/// How the world is discretised and the fields are run.
///
/// [`SimConfig::default`] is the paper's setting (every diagonal, 1 000 ticks at most), for
/// the small ASCII maps of its figures; [`SimConfig::moving_ai`] is the benchmark's;
/// [`SimConfig::for_map`] picks by where the map came from.
///
/// The struct may grow: build it from a constructor and the `with_` methods,
/// `SimConfig::moving_ai(&map).with_max_ticks(500)`.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SimConfig {
    /// The distance between areas (eq. 3).
    pub metric: Metric,
    /// The size of one area.
    pub cell: CellSize,
    /// The diagonal rule.
    pub diagonals: Diagonals,
    /// Converge before every move, or diffuse continually.
    pub mode: FieldMode,
    /// The robots' width in cells; obstacles are dilated by it before planning.
    pub robot_width: usize,
    /// The longest run, in ticks. Reaching it ends the run with [`Ending::TickLimit`].
    pub max_ticks: usize,
    /// The most bytes the trajectories may hold (16 bytes a robot a tick, and the goal's
    /// track): a tick that would pass it is not taken, and the run ends with
    /// [`Ending::MemoryLimit`]. The fields are fixed by the map and not counted here.
    pub memory: MemoryLimit,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            metric: Metric::Euclidean,
            cell: CellSize::UNIT,
            diagonals: Diagonals::All,
            mode: FieldMode::Converge,
            robot_width: 1,
            max_ticks: 1000,
            memory: MemoryLimit::DEFAULT,
        }
    }
}

impl SimConfig {
    /// The distance between areas (eq. 3).
    pub fn with_metric(mut self, metric: Metric) -> Self {
        self.metric = metric;
        self
    }

    /// The size of one area.
    pub fn with_cell(mut self, cell: CellSize) -> Self {
        self.cell = cell;
        self
    }

    /// The diagonal rule.
    pub fn with_diagonals(mut self, diagonals: Diagonals) -> Self {
        self.diagonals = diagonals;
        self
    }

    /// Converge before every move, or diffuse continually.
    pub fn with_mode(mut self, mode: FieldMode) -> Self {
        self.mode = mode;
        self
    }

    /// The robots' width in cells.
    pub fn with_robot_width(mut self, robot_width: usize) -> Self {
        self.robot_width = robot_width;
        self
    }

    /// The longest run, in ticks.
    pub fn with_max_ticks(mut self, max_ticks: usize) -> Self {
        self.max_ticks = max_ticks;
        self
    }

    /// At most `limit` bytes held by the trajectories.
    pub fn with_memory_limit(mut self, limit: MemoryLimit) -> Self {
        self.memory = limit;
        self
    }

    /// The paper's setting: [`SimConfig::default`].
    pub fn paper() -> Self {
        SimConfig::default()
    }

    /// The Moving AI benchmark's rule on `map`: octile distances (Euclidean on the Moore
    /// neighbourhood), no corner cutting, and a tick limit no run that makes progress
    /// reaches: one tick per free cell (no shortest path is longer), at least 1 000.
    pub fn moving_ai(map: &GridMap) -> Self {
        SimConfig {
            diagonals: Diagonals::NoCornerCutting,
            max_ticks: map.free_count().max(1000),
            ..SimConfig::default()
        }
    }

    /// [`SimConfig::moving_ai`] for a map read from a Moving AI `.map` file, the paper's
    /// [`SimConfig::default`] for any other.
    pub fn for_map(map: &GridMap) -> Self {
        match map.origin() {
            MapOrigin::MovingAi => SimConfig::moving_ai(map),
            _ => SimConfig::default(),
        }
    }
}

const TRAJECTORIES: &str = "the trajectories";

/// What the last tick cost.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TickStats {
    /// Robots that moved.
    pub moved: usize,
    /// Per field: what its update did (cells reset and expanded by the repair).
    pub layers: Vec<LayerUpdate>,
}

/// Steps robots on a map under one behaviour and records what they do.
///
/// Each tick:
/// 1. the behaviour writes the inputs of each of its fields, from the robots' cells at the
///    start of the tick (a moving goal moves first);
/// 2. each field is brought up to date: the exact fields are repaired where their inputs
///    changed ([`cnn_core::Ordered::repair`]), the continual ones take their steps;
/// 3. the robots move **one at a time**, each to the free neighbour with the largest value in
///    its field if that is larger than the value the engine's rule gives its own cell. The
///    order is: the leader first, then the others by that value, largest (nearest to its aim)
///    first, ties by index. A robot never enters a cell that holds another robot at that
///    moment, so no two robots share a cell and no two swap.
///
/// The fields and buffers are built once, in [`Simulator::new`], which also solves them for
/// tick 0.
///
/// ```
/// use cnn_planning::{AsciiMap, CommonGoal, SimConfig, Simulator};
/// let world = AsciiMap::parse("
///     R.....
///     .####.
///     R...#G
/// ")?;
/// let goal = world.goal.unwrap();
/// let mut sim = Simulator::new(&world.map, &world.robots, CommonGoal::new(goal), SimConfig::default())?;
/// let report = sim.run()?;
/// assert_eq!(report.collisions(), 0);
/// assert_eq!(report.reached(), 2); // one on the goal, one beside it
/// # Ok::<(), cnn_planning::PlanningError>(())
/// ```
#[derive(Debug)]
pub struct Simulator {
    diffusion: Diffusion,
    behaviour: Box<dyn Behaviour>,
    config: SimConfig,
    positions: Vec<Coord>,
    /// Robot index + 1 on every occupied cell, 0 elsewhere.
    occupancy: Array2<u32>,
    failures: Vec<Option<usize>>,
    working: Vec<bool>,
    trajectories: Vec<Vec<Coord>>,
    /// What the trajectories and the goal's track hold, against [`SimConfig::memory`].
    memory: MemoryBudget,
    goal_track: Vec<Coord>,
    path_lengths: Vec<f64>,
    moves: Vec<usize>,
    unreachable: Vec<bool>,
    tick: usize,
    layers: Vec<Layer>,
    inputs: Inputs,
    potentials: Vec<f64>,
    layer_of: Vec<usize>,
    /// Per robot: it ascended the fallback of a field with a reach in the last tick.
    beyond_reach: Vec<bool>,
    order: Vec<usize>,
    settle: Vec<usize>,
    stats: TickStats,
    quiet: bool,
    outcome: Ending,
}

/// The world a behaviour sees, from the simulator's fields.
macro_rules! world {
    ($s:ident) => {
        World {
            diffusion: &$s.diffusion,
            robots: &$s.positions,
            working: &$s.working,
            occupancy: &$s.occupancy,
            tick: $s.tick,
            layers: &$s.layers,
        }
    };
}

impl Simulator {
    /// A simulation of `robots` (start cells) on `map` under `behaviour`.
    ///
    /// # Errors
    /// [`PlanningError`] for no robots, robots outside the map or on obstacles (of the map
    /// dilated by the robots' width), two robots on one cell, a behaviour that fails its
    /// [`Behaviour::check`], or bad settings.
    pub fn new(
        map: &GridMap,
        robots: &[Coord],
        behaviour: impl Behaviour + 'static,
        config: SimConfig,
    ) -> Result<Self, PlanningError> {
        if robots.is_empty() {
            return Err(PlanningError::NoRobots);
        }
        if config.max_ticks == 0 {
            return Err(PlanningError::Count {
                what: "max_ticks",
                value: 0,
                why: "a run needs at least one tick",
            });
        }
        if let FieldMode::Continual { steps_per_move: 0 } = config.mode {
            return Err(PlanningError::Count {
                what: "steps_per_move",
                value: 0,
                why: "a continual field needs at least one step per move",
            });
        }
        let fields = behaviour.layers().map_or(1, Layers::count);
        if fields == 0 {
            return Err(PlanningError::Count {
                what: "behaviour layers",
                value: 0,
                why: "a behaviour needs at least one field",
            });
        }
        let planning_map = dilate(map, config.robot_width)?;
        let distances = DistanceTemplate::new(Moore(1), config.metric, config.cell)?;
        let diffusion = Diffusion::new(&planning_map, distances, config.diagonals)?;
        let mut occupancy = Array2::zeros((map.rows(), map.cols()));
        for (i, &r) in robots.iter().enumerate() {
            let what = if config.robot_width > 1 && map.is_free(r) {
                format!(
                    "robot {i} (too near an obstacle for a robot {} cells wide: obstacles are dilated by its width)",
                    config.robot_width
                )
            } else {
                format!("robot {i}")
            };
            diffusion.check_cell(&what, r)?;
            let slot: &mut u32 = &mut occupancy[r];
            if *slot != 0 {
                return Err(PlanningError::SharedStart {
                    first: *slot as usize - 1,
                    second: i,
                    cell: r,
                });
            }
            *slot = i as u32 + 1;
        }
        let layers = (0..fields)
            .map(|_| Layer::new(&diffusion, config.mode))
            .collect::<Result<Vec<_>, _>>()?;
        let n = robots.len();
        // The trajectories and the goal's track start with one cell each. A limit too small
        // even for them is left uncharged here: the first tick's growth, which needs more,
        // is refused then.
        let mut memory = MemoryBudget::new(config.memory);
        let _ = memory.charge((n + 1) * std::mem::size_of::<Coord>(), TRAJECTORIES);
        let mut sim = Simulator {
            inputs: Inputs::new(diffusion.map()),
            diffusion,
            goal_track: vec![behaviour.goal()],
            behaviour: Box::new(behaviour),
            config,
            positions: robots.to_vec(),
            occupancy,
            failures: vec![None; n],
            working: vec![true; n],
            trajectories: robots.iter().map(|&r| vec![r]).collect(),
            memory,
            path_lengths: vec![0.0; n],
            moves: vec![0; n],
            unreachable: vec![false; n],
            tick: 0,
            layers,
            potentials: vec![0.0; n],
            layer_of: vec![usize::MAX; n],
            beyond_reach: vec![false; n],
            order: Vec::with_capacity(n),
            settle: Vec::new(),
            stats: TickStats::default(),
            quiet: false,
            outcome: Ending::Running,
        };
        sim.behaviour.check(&world!(sim))?;
        sim.update_fields()?;
        let goal_layer = sim.goal_layer();
        let world = world!(sim);
        for (i, &p) in sim.positions.iter().enumerate() {
            sim.unreachable[i] = world.path_length(goal_layer, p).is_none();
        }
        Ok(sim)
    }

    /// Asks the behaviour for every field's inputs and brings the fields up to date; returns
    /// whether any field changed.
    fn update_fields(&mut self) -> Result<bool, PlanningError> {
        let mut changed = false;
        self.stats.layers.clear();
        for k in 0..self.layers.len() {
            self.inputs.clear();
            self.behaviour.inputs(k, &world!(self), &mut self.inputs)?;
            self.layers[k].apply(self.inputs.wanted(), &self.diffusion)?;
            self.settle_set(k);
            let update = self.layers[k].update(&self.settle)?;
            changed |= update.changed;
            self.stats.layers.push(update);
        }
        for layer in &self.layers {
            if let Some(r) = layer.reach() {
                let read_everywhere = self
                    .layers
                    .get(r.fallback)
                    .is_some_and(|f| f.reach().is_none());
                if !read_everywhere {
                    return Err(PlanningError::Count {
                        what: "reach fallback layer",
                        value: r.fallback,
                        why: "a reach falls back on another layer of the behaviour, one without a reach",
                    });
                }
            }
        }
        Ok(changed)
    }

    /// The cells of layer `k` the readout needs: every working robot's cell and its
    /// neighbours (unless the layer has a reach: its level bounds what is read), and the
    /// behaviour's watched cells and theirs.
    fn settle_set(&mut self, k: usize) {
        let map = self.diffusion.map();
        let cols = map.cols();
        let offsets = self.diffusion.distances().offsets();
        self.settle.clear();
        let watched = self.inputs.watched();
        let every = self.layers[k].reach().is_none();
        let robots = self
            .positions
            .iter()
            .zip(&self.working)
            .filter(|(_, w)| every && **w)
            .map(|(p, _)| p);
        for &(i, j) in robots.chain(watched) {
            for o in offsets.iter() {
                let (r, c) = (i.wrapping_add_signed(o[0]), j.wrapping_add_signed(o[1]));
                if map.contains((r, c)) {
                    self.settle.push(r * cols + c);
                }
            }
        }
        self.settle.sort_unstable();
        self.settle.dedup();
    }

    /// Makes robot `index` stop working from tick `at` on: it stays where it is, an obstacle
    /// to the others.
    ///
    /// # Errors
    /// [`PlanningError::NoSuchRobot`].
    pub fn fail(&mut self, index: usize, at: usize) -> Result<(), PlanningError> {
        let robots = self.positions.len();
        let slot = self
            .failures
            .get_mut(index)
            .ok_or(PlanningError::NoSuchRobot { index, robots })?;
        *slot = Some(at);
        self.working[index] = self.tick < at;
        Ok(())
    }

    /// Whether robot `i` still works at the current tick (`false` for a robot that does not
    /// exist).
    pub fn working(&self, i: usize) -> bool {
        self.working.get(i).copied().unwrap_or(false)
    }

    /// The current goal.
    pub fn goal(&self) -> Coord {
        self.behaviour.goal()
    }

    /// The robots' cells now.
    pub fn positions(&self) -> &[Coord] {
        &self.positions
    }

    /// Every robot's cell at every tick so far (index 0 is the start).
    pub fn trajectories(&self) -> &[Vec<Coord>] {
        &self.trajectories
    }

    /// The goal's cell at every tick so far.
    pub fn goal_track(&self) -> &[Coord] {
        &self.goal_track
    }

    /// How many fields the behaviour diffuses (its [`Layers::count`], 1 without).
    pub fn layers(&self) -> usize {
        self.layers.len()
    }

    /// Field `layer` as it stands, copied out (`None` for a layer the behaviour does not
    /// have).
    pub fn field(&self, layer: usize) -> Option<Field> {
        self.layers.get(layer).map(|l| l.field(self.diffusion.g()))
    }

    /// Where field `layer` is read, as its behaviour set it for the last tick
    /// ([`crate::Inputs::reach`]): values at or above the level are exact, robots below it
    /// ascend the fallback. `None` for a field read everywhere, or a layer the behaviour does
    /// not have.
    pub fn reach(&self, layer: usize) -> Option<Reach> {
        self.layers.get(layer).and_then(Layer::reach)
    }

    /// The field towards the goal ([`Layers::goal_layer`]), copied out.
    pub fn goal_field(&self) -> Option<Field> {
        self.field(self.goal_layer())
    }

    /// The behaviour's field towards the goal: layer 0 unless its [`Layers`] name another.
    fn goal_layer(&self) -> usize {
        self.behaviour.layers().map_or(0, Layers::goal_layer)
    }

    /// The diffusion (map, template, G).
    pub fn diffusion(&self) -> &Diffusion {
        &self.diffusion
    }

    /// The behaviour.
    pub fn behaviour(&self) -> &dyn Behaviour {
        &*self.behaviour
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The leader, if the behaviour has one.
    pub fn leader(&self) -> Option<usize> {
        self.behaviour.layers().and_then(Layers::leader)
    }

    /// Ticks so far.
    pub fn tick(&self) -> usize {
        self.tick
    }

    /// The cells the behaviour marks now (a formation's slots).
    pub fn slots(&self) -> Vec<Coord> {
        self.behaviour.marks()
    }

    /// What the last tick cost.
    pub fn last_tick(&self) -> &TickStats {
        &self.stats
    }

    /// One tick. Returns how many robots moved.
    ///
    /// # Errors
    /// A [`PlanningError`] from the behaviour's inputs, or [`PlanningError::MemoryLimit`]
    /// (the tick is not taken) when the trajectories would pass [`SimConfig::memory`].
    pub fn step(&mut self) -> Result<usize, PlanningError> {
        self.room_for_a_tick()?;
        self.tick += 1;
        for (w, f) in self.working.iter_mut().zip(&self.failures) {
            *w = f.is_none_or(|at| self.tick < at);
        }
        let changed = self.update_fields()?;
        // Each robot's own value, from the engine's rule at its cell, and the order of moves.
        self.order.clear();
        for i in 0..self.positions.len() {
            self.layer_of[i] = usize::MAX;
            self.beyond_reach[i] = false;
            if !self.working[i] {
                continue;
            }
            let layer = match self.behaviour.layers() {
                Some(layers) => layers.layer_of(i, &world!(self)),
                None => Some(0),
            };
            let Some(l) = layer.filter(|&l| l < self.layers.len()) else {
                continue;
            };
            let mut potential = self.layers[l].open_value(self.positions[i]);
            // Below its reach a field is not read: the robot ascends the fallback layer.
            let l = match self.layers[l].reach() {
                Some(r) if potential < r.level => {
                    potential = self.layers[r.fallback].open_value(self.positions[i]);
                    self.beyond_reach[i] = true;
                    r.fallback
                }
                _ => l,
            };
            self.layer_of[i] = l;
            self.potentials[i] = potential;
            self.order.push(i);
        }
        let leader = self.leader();
        let potentials = &self.potentials;
        self.order.sort_by(|&a, &b| {
            (Some(b) == leader)
                .cmp(&(Some(a) == leader))
                .then(potentials[b].total_cmp(&potentials[a]))
                .then(a.cmp(&b))
        });
        let mut moved = 0;
        for k in 0..self.order.len() {
            let i = self.order[k];
            let layer = &self.layers[self.layer_of[i]];
            let from = self.positions[i];
            let occupancy = &self.occupancy;
            let best = self.diffusion.best_move(
                from,
                |c| layer.value(c),
                |c| occupancy.get(c).is_none_or(|&r| r != 0),
            );
            let Some((to, cost)) = best.filter(|&(to, _)| layer.value(to) > self.potentials[i])
            else {
                continue;
            };
            self.occupancy[from] = 0;
            self.occupancy[to] = i as u32 + 1;
            self.positions[i] = to;
            self.path_lengths[i] += cost;
            self.moves[i] += 1;
            moved += 1;
            if let Some(motion) = self.behaviour.motion() {
                motion.moved(i, from, to);
            }
        }
        for (t, &p) in self.trajectories.iter_mut().zip(&self.positions) {
            t.push(p);
        }
        self.goal_track.push(self.behaviour.goal());
        if let Some(motion) = self.behaviour.motion() {
            motion.end_tick(&world!(self));
        }
        self.stats.moved = moved;
        let continual = matches!(self.config.mode, FieldMode::Continual { .. });
        let at_rest = self.behaviour.motion().is_none_or(|m| m.at_rest());
        self.quiet = moved == 0 && at_rest && !(continual && changed);
        Ok(moved)
    }

    /// Makes room in the trajectories (and the goal's track) for one more tick, charging
    /// the growth to the budget: every list is as long as the others, so all of them grow
    /// at once, holding the old buffer and the new for a moment.
    fn room_for_a_tick(&mut self) -> Result<(), PlanningError> {
        let len = self.goal_track.len();
        let cap = self
            .trajectories
            .iter()
            .map(Vec::capacity)
            .chain([self.goal_track.capacity()])
            .min()
            .unwrap_or(0);
        if len < cap {
            return Ok(());
        }
        let lists = self.trajectories.len() + 1;
        let size = std::mem::size_of::<Coord>();
        let (old, new) = (len * size * lists, 2 * len * size * lists);
        let full = |e: cnn_core::MemoryExceeded| PlanningError::MemoryLimit {
            what: format!(
                "{} robots' trajectories of {} ticks (tick {})",
                lists - 1,
                2 * len,
                self.tick
            ),
            needed: e.used + e.wanted,
            limit: e.limit,
        };
        self.memory.charge(new, TRAJECTORIES).map_err(full)?;
        for t in &mut self.trajectories {
            t.reserve_exact(len);
        }
        self.goal_track.reserve_exact(len);
        self.memory.release(old);
        Ok(())
    }

    /// Runs until nothing moves any more, or [`SimConfig::max_ticks`].
    ///
    /// # Errors
    /// A [`PlanningError`] from [`Simulator::step`].
    pub fn run(&mut self) -> Result<RunReport, PlanningError> {
        self.run_with(|_| ControlFlow::Continue(()))
    }

    /// Runs like [`Simulator::run`], calling `observe` after every tick; it may stop the run
    /// with [`ControlFlow::Break`] (the outcome is then [`Ending::Stopped`]). Use it for
    /// progress, pictures or your own stop rule.
    ///
    /// ```
    /// use cnn_planning::{AsciiMap, CommonGoal, Ending, SimConfig, Simulator};
    /// use std::ops::ControlFlow;
    /// let world = AsciiMap::parse("0.........G")?;
    /// let mut sim = Simulator::new(&world.map, &world.robots, CommonGoal::new((0, 10)), SimConfig::default())?;
    /// let report = sim.run_with(|s| if s.tick() == 3 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) })?;
    /// assert_eq!((report.steps, report.outcome), (3, Ending::Stopped));
    /// assert_eq!(sim.run()?.outcome, Ending::Settled);
    /// # Ok::<(), cnn_planning::PlanningError>(())
    /// ```
    ///
    /// # Errors
    /// A [`PlanningError`] from [`Simulator::step`].
    pub fn run_with(
        &mut self,
        mut observe: impl FnMut(&Simulator) -> ControlFlow<()>,
    ) -> Result<RunReport, PlanningError> {
        self.outcome = loop {
            if self.quiet {
                break Ending::Settled;
            }
            if self.tick >= self.config.max_ticks {
                break Ending::TickLimit;
            }
            match self.step() {
                Err(PlanningError::MemoryLimit { .. }) => break Ending::MemoryLimit,
                other => other?,
            };
            if self.quiet {
                break Ending::Settled;
            }
            if observe(self).is_break() {
                break Ending::Stopped;
            }
        };
        Ok(self.report())
    }

    /// The report of the run so far.
    pub fn report(&self) -> RunReport {
        let world = world!(self);
        let reached = self.behaviour.reached(&world);
        let (vertex, swap) = count_collisions(&self.trajectories);
        let outcome = match self.outcome {
            Ending::Running if self.quiet => Ending::Settled,
            Ending::Running if self.tick >= self.config.max_ticks => Ending::TickLimit,
            o => o,
        };
        let extras = self.behaviour.extras(&world, outcome);
        let robots: Vec<RobotReport> = (0..self.positions.len())
            .map(|i| RobotReport {
                path_length: self.path_lengths[i],
                moves: self.moves[i],
                reached: reached.get(i).copied().unwrap_or(false),
                failed: self.failures[i].is_some_and(|at| at <= self.tick),
                unreachable: self.unreachable[i],
                walled_off: extras.walled_off.get(i).copied().unwrap_or(false),
                beyond_reach: self.beyond_reach[i],
            })
            .collect();
        RunReport {
            steps: self.tick,
            outcome,
            robots,
            vertex_collisions: vertex,
            swap_collisions: swap,
            leader: self.leader(),
            formation_error: extras.formation_error,
            time_to_form: extras.time_to_form,
            formation: extras.formation,
        }
    }

    /// Writes every robot's cell at every tick as CSV, `tick,robot,row,col`, tick 0 being the
    /// start (see [`crate::write_trajectories`]).
    ///
    /// # Errors
    /// The writer's I/O error.
    pub fn write_csv(&self, out: impl std::io::Write) -> std::io::Result<()> {
        crate::write_trajectories(out, &self.trajectories)
    }
}

/// Counts vertex collisions (two robots on one cell at one tick) and swaps (two robots
/// exchanging cells in one tick) in a set of trajectories, pair by pair, also where several
/// robots crowd one cell. O(ticks × robots) expected time on trajectories without vertex
/// collisions.
pub fn count_collisions(trajectories: &[Vec<Coord>]) -> (usize, usize) {
    let ticks = trajectories.iter().map(Vec::len).min().unwrap_or(0);
    let (mut vertex, mut swap) = (0, 0);
    // The robots on each cell at tick t, as a chain: `first[cell]`, then `next[robot]`.
    let mut first: HashMap<Coord, usize> = HashMap::with_capacity(trajectories.len());
    let mut next = vec![usize::MAX; trajectories.len()];
    let mut count: HashMap<Coord, usize> = HashMap::with_capacity(trajectories.len());
    for t in 0..ticks {
        count.clear();
        for tr in trajectories {
            *count.entry(tr[t]).or_insert(0) += 1;
        }
        vertex += count.values().map(|&k| k * (k - 1) / 2).sum::<usize>();
        if t + 1 < ticks {
            first.clear();
            for (r, tr) in trajectories.iter().enumerate() {
                next[r] = first.insert(tr[t], r).unwrap_or(usize::MAX);
            }
            for (a, ta) in trajectories.iter().enumerate() {
                let (from, to) = (ta[t], ta[t + 1]);
                if from == to {
                    continue;
                }
                let mut b = first.get(&to).copied().unwrap_or(usize::MAX);
                while b != usize::MAX {
                    swap += usize::from(b > a && trajectories[b][t + 1] == from);
                    b = next[b];
                }
            }
        }
    }
    (vertex, swap)
}
