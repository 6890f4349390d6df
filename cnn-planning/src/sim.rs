//! The simulator: robots moving on the diffusion fields of every behaviour of the paper.

use crate::error::{Cell, PlanningError};
use crate::field::{ContinualField, Diagonals, Diffusion, Field, FieldMode, dilate};
use crate::formation::{Formation, assignment_error, check_epsilon};
use crate::map::GridMap;
use cnn_core::Moore;
use cnn_templates::{CellSize, DistanceTemplate, Metric};
use ndarray::Array2;

/// How a moving goal moves (paper.md §4.2).
#[derive(Debug, Clone, PartialEq)]
pub enum GoalMotion {
    /// Along a scripted list of cells, one cell every `every` ticks, then it stays at the end.
    /// It waits while the next cell holds a robot.
    Scripted {
        /// The cells, each adjacent to the one before.
        path: Vec<Cell>,
        /// Ticks per goal move (1 = as fast as the robots).
        every: usize,
    },
    /// Away from the robots: every `every` ticks the goal moves to the free neighbour farthest
    /// from the nearest robot, itself found by a diffusion with the robots as sources.
    Evading {
        /// Ticks per goal move.
        every: usize,
    },
}

/// What the robots are asked to do. Each is a choice of u, v and x(0) for the diffusion.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Behaviour {
    /// Reach a common goal (§3 for one robot, §4 for a team, eqs. 8–10): v = G at the goal,
    /// u = 1 free, 0 obstacle, −1 robot. The team ends up surrounding the goal.
    Goal {
        /// The goal.
        goal: Cell,
    },
    /// Form a swarm behind a leader (§4.1, eqs. 11–12): the robot with the shortest path
    /// leads; for the others v = G on the cell behind the leader, and the cells ahead of it are
    /// blocked.
    Swarm {
        /// The leader's goal.
        goal: Cell,
        /// How many cells of the leader's path ahead of it count as "ahead" (u = 0).
        ahead: usize,
    },
    /// Surround a moving goal (§4.2, eqs. 13–14): v = G in N_r(goal), robots count as
    /// obstacles.
    Surround {
        /// Where the goal starts.
        goal: Cell,
        /// How it moves.
        motion: GoalMotion,
        /// The radius r of N_r (Chebyshev), at least 1.
        radius: usize,
    },
    /// Move in formation (§5, eqs. 15–16): the leader heads for the goal; for the others
    /// v = G − ε·dist_ij on the slot set S around the leader.
    Formation {
        /// The leader's goal.
        goal: Cell,
        /// The shape of S.
        formation: Formation,
        /// ε of eq. 15, checked against constraint (16).
        epsilon: f64,
    },
}

/// How the world is discretised and the fields are run.
#[derive(Debug, Clone, PartialEq)]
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
    /// The longest run, in ticks.
    pub max_ticks: usize,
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
        }
    }
}

/// What happened to one robot in a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotReport {
    /// The length of its path: the sum of its moves' distances.
    pub path_length: f64,
    /// How many moves it made.
    pub moves: usize,
    /// Whether it reached what its behaviour asks of it (see [`Simulator::reached`]).
    pub reached: bool,
    /// Whether it stopped working during the run.
    pub failed: bool,
    /// Whether its goal could not be reached from its start, so it never set off.
    pub unreachable: bool,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Ticks taken.
    pub steps: usize,
    /// Per robot.
    pub robots: Vec<RobotReport>,
    /// Ticks at which two robots shared a cell, counted per pair (must be 0).
    pub vertex_collisions: usize,
    /// Moves in which two robots swapped cells, counted per pair (must be 0).
    pub swap_collisions: usize,
    /// The leader, for behaviours that have one.
    pub leader: Option<usize>,
    /// For formations: the total distance between the followers and their slots under the best
    /// assignment, at the end.
    pub formation_error: Option<f64>,
    /// For formations: the first tick from which the formation error stayed 0 to the end.
    pub time_to_form: Option<usize>,
    /// Whether the run ended because nothing moved any more (rather than at `max_ticks`).
    pub settled: bool,
}

impl RunReport {
    /// Vertex plus swap collisions.
    pub fn collisions(&self) -> usize {
        self.vertex_collisions + self.swap_collisions
    }

    /// How many robots reached their aim.
    pub fn reached(&self) -> usize {
        self.robots.iter().filter(|r| r.reached).count()
    }
}

/// The fields of the last tick, for pictures.
#[derive(Debug, Clone, Default)]
pub struct Fields {
    /// The field towards the goal (every robot's, or the leader's).
    pub goal: Option<Field>,
    /// The followers' field (swarm, formation).
    pub followers: Option<Field>,
}

/// Steps robots on a map under one behaviour and records what they do.
///
/// Each tick: the goal moves (if it does), the fields are computed from the robots' cells at
/// the start of the tick, then the robots move **one at a time**, each to the free neighbour
/// with the largest value if that is larger than its own value. The order is: the leader
/// first, then every other robot by its value in its field, largest (nearest to its aim)
/// first, ties by index. A robot never enters a cell that holds another robot at that
/// moment, so no two robots share a cell and no two swap.
///
/// ```
/// use cnn_planning::{AsciiMap, Behaviour, SimConfig, Simulator};
/// let world = AsciiMap::parse("
///     R.....
///     .####.
///     R...#G
/// ")?;
/// let goal = world.goal.unwrap();
/// let mut sim = Simulator::new(&world.map, &world.robots, Behaviour::Goal { goal }, SimConfig::default())?;
/// let report = sim.run()?;
/// assert_eq!(report.collisions(), 0);
/// assert_eq!(report.reached(), 2); // one on the goal, one beside it
/// # Ok::<(), cnn_planning::PlanningError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Simulator {
    diffusion: Diffusion,
    behaviour: Behaviour,
    config: SimConfig,
    positions: Vec<Cell>,
    failures: Vec<Option<usize>>,
    trajectories: Vec<Vec<Cell>>,
    goal_track: Vec<Cell>,
    path_lengths: Vec<f64>,
    moves: Vec<usize>,
    unreachable: Vec<bool>,
    tick: usize,
    leader: Option<usize>,
    behind: Cell,
    heading: (isize, isize),
    script: usize,
    continual: [Option<ContinualField>; 3],
    fields: Fields,
    formation_errors: Vec<f64>,
    quiet: bool,
}

impl Simulator {
    /// A simulation of `robots` (start cells) on `map` under `behaviour`.
    ///
    /// # Errors
    /// [`PlanningError`] for no robots, robots or goals outside the map or on obstacles, two
    /// robots on one cell, ε breaking constraint (16), or bad settings.
    pub fn new(
        map: &GridMap,
        robots: &[Cell],
        behaviour: Behaviour,
        config: SimConfig,
    ) -> Result<Self, PlanningError> {
        if robots.is_empty() {
            return Err(PlanningError::NoRobots);
        }
        if config.max_ticks == 0 {
            return Err(PlanningError::Setting {
                what: "max_ticks",
                value: 0.0,
                why: "a run needs at least one tick",
            });
        }
        let planning_map = dilate(map, config.robot_width)?;
        let distances = DistanceTemplate::new(Moore(1), config.metric, config.cell)?;
        let diffusion = Diffusion::new(&planning_map, distances, config.diagonals)?;
        for (i, &r) in robots.iter().enumerate() {
            diffusion.check_cell(&format!("robot {i}"), r)?;
            if let Some(j) = robots[..i].iter().position(|&q| q == r) {
                return Err(PlanningError::SharedStart {
                    first: j,
                    second: i,
                    cell: r,
                });
            }
        }
        let goal = match &behaviour {
            Behaviour::Goal { goal }
            | Behaviour::Swarm { goal, .. }
            | Behaviour::Surround { goal, .. }
            | Behaviour::Formation { goal, .. } => *goal,
        };
        diffusion.check_cell("goal", goal)?;
        match &behaviour {
            Behaviour::Formation {
                formation, epsilon, ..
            } => {
                let max_dist = formation
                    .offsets(robots.len().saturating_sub(1))
                    .iter()
                    .map(|&(r, c)| ((r * r + c * c) as f64).sqrt())
                    .fold(0.0, f64::max);
                check_epsilon(*epsilon, max_dist, diffusion.distances().min_step())?;
            }
            Behaviour::Surround { radius: 0, .. } => {
                return Err(PlanningError::Setting {
                    what: "radius",
                    value: 0.0,
                    why: "N_r(goal) needs r >= 1",
                });
            }
            Behaviour::Surround { motion, .. } => match motion {
                GoalMotion::Scripted { every: 0, .. } | GoalMotion::Evading { every: 0 } => {
                    return Err(PlanningError::Setting {
                        what: "every",
                        value: 0.0,
                        why: "the goal moves at most once per tick",
                    });
                }
                GoalMotion::Scripted { path, .. } => {
                    for (k, &c) in path.iter().enumerate() {
                        diffusion.check_cell(&format!("scripted goal cell {k}"), c)?;
                    }
                }
                GoalMotion::Evading { .. } => {}
            },
            _ => {}
        }
        let n = robots.len();
        let mut sim = Simulator {
            diffusion,
            behaviour,
            config,
            positions: robots.to_vec(),
            failures: vec![None; n],
            trajectories: robots.iter().map(|&r| vec![r]).collect(),
            goal_track: vec![goal],
            path_lengths: vec![0.0; n],
            moves: vec![0; n],
            unreachable: vec![false; n],
            tick: 0,
            leader: None,
            behind: robots[0],
            heading: (-1, 0),
            script: 0,
            continual: [None, None, None],
            fields: Fields::default(),
            formation_errors: Vec::new(),
            quiet: false,
        };
        sim.start()?;
        Ok(sim)
    }

    /// Elects the leader and marks robots whose goal is unreachable.
    fn start(&mut self) -> Result<(), PlanningError> {
        let goal = self.goal();
        let field = self
            .diffusion
            .solve(&self.team_gain(), &self.point_floor(goal))?;
        for (i, &p) in self.positions.iter().enumerate() {
            self.unreachable[i] = field.path_length(p).is_none();
        }
        if matches!(
            self.behaviour,
            Behaviour::Swarm { .. } | Behaviour::Formation { .. }
        ) {
            self.elect(&field);
            if let Some(l) = self.leader {
                self.behind = self.positions[l];
                if let Some(&next) = self.diffusion.ascent(&field, self.positions[l], 1).get(1) {
                    self.heading = quantise(self.positions[l], next);
                }
            }
        }
        self.fields.goal = Some(field);
        Ok(())
    }

    /// The robot with the shortest path (largest |x|) among the working ones; ties to the
    /// lowest index.
    fn elect(&mut self, field: &Field) {
        self.leader = (0..self.positions.len())
            .filter(|&i| self.working(i) && !self.unreachable[i])
            .min_by(|&a, &b| {
                let (la, lb) = (
                    field.path_length(self.positions[a]),
                    field.path_length(self.positions[b]),
                );
                la.unwrap_or(f64::INFINITY)
                    .total_cmp(&lb.unwrap_or(f64::INFINITY))
                    .then(a.cmp(&b))
            });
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
        Ok(())
    }

    /// Whether robot `i` still works at the current tick (`false` for a robot that does not
    /// exist).
    pub fn working(&self, i: usize) -> bool {
        self.failures
            .get(i)
            .is_some_and(|f| f.is_none_or(|at| self.tick < at))
    }

    /// The current goal.
    pub fn goal(&self) -> Cell {
        *self.goal_track.last().unwrap_or(&(0, 0))
    }

    /// The robots' cells now.
    pub fn positions(&self) -> &[Cell] {
        &self.positions
    }

    /// Every robot's cell at every tick so far (index 0 is the start).
    pub fn trajectories(&self) -> &[Vec<Cell>] {
        &self.trajectories
    }

    /// The goal's cell at every tick so far.
    pub fn goal_track(&self) -> &[Cell] {
        &self.goal_track
    }

    /// The fields of the last tick.
    pub fn fields(&self) -> &Fields {
        &self.fields
    }

    /// The diffusion (map, template, G).
    pub fn diffusion(&self) -> &Diffusion {
        &self.diffusion
    }

    /// The leader, if the behaviour has one.
    pub fn leader(&self) -> Option<usize> {
        self.leader
    }

    /// Ticks so far.
    pub fn tick(&self) -> usize {
        self.tick
    }

    /// The formation's slot cells around the leader now (empty for other behaviours).
    pub fn slots(&self) -> Vec<Cell> {
        self.slot_values().into_iter().map(|(c, _)| c).collect()
    }

    fn slot_values(&self) -> Vec<(Cell, f64)> {
        let Behaviour::Formation { formation, .. } = &self.behaviour else {
            return Vec::new();
        };
        let Some(l) = self.leader else {
            return Vec::new();
        };
        let followers = (0..self.positions.len())
            .filter(|&i| i != l && self.working(i))
            .count();
        let map = self.diffusion.map();
        formation.slots(
            self.positions[l],
            self.heading,
            followers,
            map.rows(),
            map.cols(),
        )
    }

    /// u of eq. 9: 1 free, 0 obstacle, −1 working robot; a robot that stopped is an obstacle.
    fn team_gain(&self) -> Array2<f64> {
        let mut u = self.diffusion.free_gain();
        for (i, &p) in self.positions.iter().enumerate() {
            u[p] = if self.working(i) { -1.0 } else { 0.0 };
        }
        u
    }

    /// u of eq. 14: 1 free, 0 obstacle or robot.
    fn blocking_gain(&self) -> Array2<f64> {
        let mut u = self.diffusion.free_gain();
        for &p in &self.positions {
            u[p] = 0.0;
        }
        u
    }

    /// v of eq. 8 (or 11): G on one cell, 0 elsewhere.
    fn point_floor(&self, cell: Cell) -> Array2<f64> {
        let mut v = Array2::zeros(self.diffusion.free_gain().raw_dim());
        v[cell] = self.diffusion.g();
        v
    }

    /// Solves (or advances) the field of role `role` for inputs u, v.
    fn field(
        &mut self,
        role: usize,
        u: &Array2<f64>,
        v: &Array2<f64>,
    ) -> Result<(Field, bool), PlanningError> {
        match self.config.mode {
            FieldMode::Converge => Ok((self.diffusion.solve(u, v)?, false)),
            FieldMode::Continual { steps_per_move } => {
                let slot = &mut self.continual[role];
                let cf = match slot {
                    Some(cf) => {
                        cf.set_inputs(u, v)?;
                        cf
                    }
                    None => slot.insert(self.diffusion.continual(u, v)?),
                };
                let before = cf.field();
                cf.advance(steps_per_move)?;
                let after = cf.field();
                let changed = before != after;
                Ok((after, changed))
            }
        }
    }

    /// One tick. Returns how many robots moved.
    ///
    /// # Errors
    /// A [`PlanningError`] from the engine (it does not happen with valid inputs).
    pub fn step(&mut self) -> Result<usize, PlanningError> {
        self.tick += 1;
        let n = self.positions.len();
        if self.leader.is_some_and(|l| !self.working(l)) {
            if let Some(f) = self.fields.goal.clone() {
                self.elect(&f);
            }
        }
        let goal_moved = self.move_goal()?;
        let goal = self.goal();
        let g = self.diffusion.g();
        // The fields, from the robots' cells at the start of the tick.
        let mut changed = false;
        let (goal_field, follower_field) = match self.behaviour.clone() {
            Behaviour::Goal { goal } => {
                let (f, c) = self.field(0, &self.team_gain(), &self.point_floor(goal))?;
                changed |= c;
                (Some(f), None)
            }
            Behaviour::Swarm { goal, ahead } => {
                let (lf, c1) = self.field(0, &self.team_gain(), &self.point_floor(goal))?;
                let mut u = self.team_gain();
                if let Some(l) = self.leader {
                    for &cell in self
                        .diffusion
                        .ascent(&lf, self.positions[l], ahead)
                        .iter()
                        .skip(1)
                    {
                        u[cell] = 0.0;
                    }
                }
                let (ff, c2) = self.field(1, &u, &self.point_floor(self.behind))?;
                changed |= c1 | c2;
                (Some(lf), Some(ff))
            }
            Behaviour::Surround { radius, .. } => {
                let mut u = self.blocking_gain();
                u[goal] = 0.0;
                let mut v = Array2::zeros(u.raw_dim());
                let r = radius as isize;
                for di in -r..=r {
                    for dj in -r..=r {
                        let (i, j) = (goal.0 as isize + di, goal.1 as isize + dj);
                        if (di, dj) != (0, 0)
                            && i >= 0
                            && j >= 0
                            && (i as usize) < v.nrows()
                            && (j as usize) < v.ncols()
                        {
                            v[(i as usize, j as usize)] = g;
                        }
                    }
                }
                let (f, c) = self.field(0, &u, &v)?;
                changed |= c;
                (Some(f), None)
            }
            Behaviour::Formation { goal, epsilon, .. } => {
                let (lf, c1) = self.field(0, &self.team_gain(), &self.point_floor(goal))?;
                let u = self.blocking_gain();
                let mut v = Array2::zeros(u.raw_dim());
                for (cell, d) in self.slot_values() {
                    v[cell] = g - epsilon * d;
                }
                let (ff, c2) = self.field(1, &u, &v)?;
                changed |= c1 | c2;
                (Some(lf), Some(ff))
            }
        };
        // The moves, one robot at a time.
        let field_of = |i: usize| -> Option<&Field> {
            if Some(i) == self.leader || follower_field.is_none() {
                goal_field.as_ref()
            } else {
                follower_field.as_ref()
            }
        };
        let mut order: Vec<(usize, f64)> = (0..n)
            .filter(|&i| self.working(i) && !self.unreachable_now(i))
            .map(|i| {
                (
                    i,
                    field_of(i).map_or(0.0, |f| self.diffusion.own_value(f, self.positions[i])),
                )
            })
            .collect();
        order.sort_by(|a, b| {
            let lead = |i: usize| Some(i) == self.leader;
            lead(b.0)
                .cmp(&lead(a.0))
                .then(b.1.total_cmp(&a.1))
                .then(a.0.cmp(&b.0))
        });
        let mut moved = 0;
        for (i, _) in order {
            let Some(field) = field_of(i) else { continue };
            let from = self.positions[i];
            let positions = &self.positions;
            let target = goal;
            let surround = matches!(self.behaviour, Behaviour::Surround { .. });
            let blocked = |c: Cell| positions.contains(&c) || (surround && c == target);
            if let Some((to, cost)) = self.diffusion.best_move(field, from, blocked) {
                self.positions[i] = to;
                self.path_lengths[i] += cost;
                self.moves[i] += 1;
                moved += 1;
                if Some(i) == self.leader {
                    self.behind = from;
                    self.heading = quantise(from, to);
                }
            }
        }
        for (t, &p) in self.trajectories.iter_mut().zip(&self.positions) {
            t.push(p);
        }
        self.fields = Fields {
            goal: goal_field,
            followers: follower_field,
        };
        if matches!(self.behaviour, Behaviour::Formation { .. }) {
            let error = self.formation_error();
            self.formation_errors.push(error);
        }
        self.quiet = moved == 0 && !goal_moved && !changed;
        Ok(moved)
    }

    fn unreachable_now(&self, i: usize) -> bool {
        self.unreachable[i] && matches!(self.behaviour, Behaviour::Goal { .. })
    }

    /// Moves a moving goal; returns whether it moved or will still move.
    fn move_goal(&mut self) -> Result<bool, PlanningError> {
        let Behaviour::Surround { motion, .. } = self.behaviour.clone() else {
            return Ok(false);
        };
        let goal = self.goal();
        let (next, pending) = match motion {
            GoalMotion::Scripted { path, every } => {
                let mut next = goal;
                if self.tick % every == 0 && self.script < path.len() {
                    let candidate = path[self.script];
                    if !self.positions.contains(&candidate) {
                        next = candidate;
                        self.script += 1;
                    }
                }
                (next, self.script < path.len())
            }
            GoalMotion::Evading { every } => {
                let mut next = goal;
                if self.tick % every == 0 {
                    // A diffusion with the robots as sources: x = G − distance to the nearest.
                    let u = self.diffusion.free_gain();
                    let mut v = Array2::zeros(u.raw_dim());
                    for &p in &self.positions {
                        v[p] = self.diffusion.g();
                    }
                    let danger = self.diffusion.solve(&u, &v)?;
                    let mut best = danger.value(goal);
                    for (to, _) in self.diffusion.moves(goal) {
                        if !self.positions.contains(&to) && danger.value(to) < best {
                            best = danger.value(to);
                            next = to;
                        }
                    }
                }
                (next, false)
            }
        };
        self.goal_track.push(next);
        Ok(next != goal || pending)
    }

    /// The distance of the working followers from the formation's slots around the leader
    /// (all of them, even those the map cannot hold), under the best assignment.
    fn formation_error(&self) -> f64 {
        let Behaviour::Formation { formation, .. } = &self.behaviour else {
            return 0.0;
        };
        let Some(l) = self.leader else { return 0.0 };
        let at = |c: Cell| (c.0 as isize, c.1 as isize);
        let followers: Vec<_> = (0..self.positions.len())
            .filter(|&i| i != l && self.working(i))
            .map(|i| at(self.positions[i]))
            .collect();
        let slots: Vec<_> = formation
            .ideal_slots(self.positions[l], self.heading, followers.len())
            .into_iter()
            .map(|(c, _)| c)
            .collect();
        assignment_error(&followers, &slots)
    }

    /// Runs until nothing moves any more, or `max_ticks`.
    ///
    /// # Errors
    /// A [`PlanningError`] from the engine.
    pub fn run(&mut self) -> Result<RunReport, PlanningError> {
        while self.tick < self.config.max_ticks {
            self.step()?;
            if self.quiet {
                break;
            }
        }
        Ok(self.report())
    }

    /// Whether robot `i` has reached what its behaviour asks of it now:
    /// - goal: it is on the goal, or joined through robots (8-adjacent) to the one that is;
    /// - swarm: the leader is on the goal, and the robot is joined through robots to it;
    /// - surround: it is within N_r(goal);
    /// - formation: the leader is on the goal and the robot is on a slot.
    pub fn reached(&self, i: usize) -> bool {
        if !self.working(i) {
            return false;
        }
        let goal = self.goal();
        match &self.behaviour {
            Behaviour::Goal { .. } => self.joined(i, |c| c == goal),
            Behaviour::Swarm { .. } => self
                .leader
                .is_some_and(|l| self.positions[l] == goal && self.joined(i, |c| c == goal)),
            Behaviour::Surround { radius, .. } => {
                let p = self.positions[i];
                p.0.abs_diff(goal.0).max(p.1.abs_diff(goal.1)) <= *radius
            }
            Behaviour::Formation { .. } => self.leader.is_some_and(|l| {
                self.positions[l] == goal && (i == l || self.slots().contains(&self.positions[i]))
            }),
        }
    }

    /// Whether robot `i` is connected, through 8-adjacent working robots, to a robot on a cell
    /// that satisfies `anchor`.
    fn joined(&self, i: usize, anchor: impl Fn(Cell) -> bool) -> bool {
        let n = self.positions.len();
        let mut seen = vec![false; n];
        let mut stack = vec![i];
        seen[i] = true;
        while let Some(k) = stack.pop() {
            if anchor(self.positions[k]) {
                return true;
            }
            let a = self.positions[k];
            for (j, seen_j) in seen.iter_mut().enumerate() {
                let b = self.positions[j];
                if !*seen_j && self.working(j) && a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1 {
                    *seen_j = true;
                    stack.push(j);
                }
            }
        }
        false
    }

    /// The report of the run so far.
    pub fn report(&self) -> RunReport {
        let (vertex, swap) = count_collisions(&self.trajectories);
        let robots = (0..self.positions.len())
            .map(|i| RobotReport {
                path_length: self.path_lengths[i],
                moves: self.moves[i],
                reached: self.reached(i),
                failed: self.failures[i].is_some_and(|at| at <= self.tick),
                unreachable: self.unreachable[i],
            })
            .collect();
        let formation = matches!(self.behaviour, Behaviour::Formation { .. });
        let time_to_form = if formation {
            let last_bad = self.formation_errors.iter().rposition(|&e| e > 0.0);
            match last_bad {
                None if !self.formation_errors.is_empty() => Some(1),
                Some(k) if k + 1 < self.formation_errors.len() => Some(k + 2),
                _ => None,
            }
        } else {
            None
        };
        RunReport {
            steps: self.tick,
            robots,
            vertex_collisions: vertex,
            swap_collisions: swap,
            leader: self.leader,
            formation_error: formation.then(|| self.formation_error()),
            time_to_form,
            settled: self.quiet,
        }
    }
}

/// The unit direction of the move `from → to`, quantised to the four axes (a diagonal move
/// counts as vertical).
fn quantise(from: Cell, to: Cell) -> (isize, isize) {
    let dr = (to.0 as isize - from.0 as isize).signum();
    let dc = (to.1 as isize - from.1 as isize).signum();
    if dr != 0 { (dr, 0) } else { (0, dc) }
}

/// Counts vertex collisions (two robots on one cell at one tick) and swaps (two robots
/// exchanging cells in one tick) in a set of trajectories, pair by pair.
pub fn count_collisions(trajectories: &[Vec<Cell>]) -> (usize, usize) {
    let ticks = trajectories.iter().map(Vec::len).min().unwrap_or(0);
    let (mut vertex, mut swap) = (0, 0);
    for t in 0..ticks {
        for a in 0..trajectories.len() {
            for b in a + 1..trajectories.len() {
                let (ta, tb) = (&trajectories[a], &trajectories[b]);
                if ta[t] == tb[t] {
                    vertex += 1;
                }
                if t + 1 < ticks && ta[t] == tb[t + 1] && tb[t] == ta[t + 1] && ta[t] != ta[t + 1] {
                    swap += 1;
                }
            }
        }
    }
    (vertex, swap)
}
