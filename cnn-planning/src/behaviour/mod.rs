//! Behaviours as data: each equation group of the paper is one type that writes, every tick,
//! the inputs of the diffusion — the gain u, the floor v — from the world it is shown.
//!
//! The simulator owns the loop: it asks the behaviour for the inputs of each of its fields,
//! brings the fields up to date (repairing only what changed), and moves the robots by the
//! paper's readout rule.

mod formation;
mod goal;
mod surround;
mod swarm;

pub use formation::{
    FollowerFate, FormationReport, InFormation, Regrouping, SlotProblem, SlotReport,
};
pub use goal::CommonGoal;
pub use surround::{GoalMotion, Surround};
pub use swarm::Swarm;

use crate::error::{Coord, PlanningError};
use crate::field::Diffusion;
use crate::layer::Layer;
use crate::map::GridMap;
use crate::sim::RunReport;
use ndarray::Array2;

/// What a behaviour is told of the world: the map, the robots and the fields.
///
/// Fields are numbered as the behaviour numbers them ("layers"). While the simulator asks for
/// the inputs of layer `k`, the layers below `k` are already up to date for this tick and the
/// others still hold the previous tick's values.
#[derive(Debug, Clone, Copy)]
pub struct World<'a> {
    pub(crate) diffusion: &'a Diffusion,
    pub(crate) robots: &'a [Coord],
    pub(crate) working: &'a [bool],
    pub(crate) occupancy: &'a Array2<u32>,
    pub(crate) tick: usize,
    pub(crate) layers: &'a [Layer],
}

impl<'a> World<'a> {
    /// The diffusion: the (dilated) map, the distance template of eq. 3, G, the moves.
    pub fn diffusion(&self) -> &'a Diffusion {
        self.diffusion
    }

    /// The map the robots plan on (obstacles dilated by the robots' width).
    pub fn map(&self) -> &'a GridMap {
        self.diffusion.map()
    }

    /// G, the goal's value (eq. 4).
    pub fn g(&self) -> f64 {
        self.diffusion.g()
    }

    /// Every robot's cell.
    pub fn robots(&self) -> &'a [Coord] {
        self.robots
    }

    /// Whether robot `i` still works (`false` for a robot that does not exist).
    pub fn working(&self, i: usize) -> bool {
        self.working.get(i).copied().unwrap_or(false)
    }

    /// The robot on `cell`, if any.
    pub fn robot_at(&self, cell: Coord) -> Option<usize> {
        match self.occupancy.get(cell) {
            Some(&k) if k > 0 => Some(k as usize - 1),
            _ => None,
        }
    }

    /// The tick: 0 while the simulator is being set up, then 1, 2, …
    pub fn tick(&self) -> usize {
        self.tick
    }

    /// x of field `layer` at `cell` (0 outside the map or for a layer that does not exist).
    pub fn value(&self, layer: usize, cell: Coord) -> f64 {
        self.layers.get(layer).map_or(0.0, |l| l.value(cell))
    }

    /// `G − |x|` of field `layer` at `cell`: the length of the shortest path from `cell` to
    /// the field's sources, or `None` when they cannot be reached from it.
    pub fn path_length(&self, layer: usize, cell: Coord) -> Option<f64> {
        let y = self.value(layer, cell).abs();
        (y > 0.0).then(|| self.g() - y)
    }

    /// The path of greedy ascent from `from` in field `layer`, ignoring robots, at most
    /// `limit` moves long: each move goes to the neighbour with the largest value if it is
    /// larger than `|x|` of the cell the path is on.
    pub fn ascent(&self, layer: usize, from: Coord, limit: usize) -> Vec<Coord> {
        self.diffusion
            .ascent_by(|c| self.value(layer, c), from, limit)
    }

    /// For every robot, whether it is joined, through 8-adjacent working robots, to a working
    /// robot whose cell satisfies `anchor`.
    pub fn joined(&self, anchor: impl Fn(Coord) -> bool) -> Vec<bool> {
        let n = self.robots.len();
        let mut seen = vec![false; n];
        let mut stack: Vec<usize> = (0..n)
            .filter(|&i| self.working(i) && anchor(self.robots[i]))
            .collect();
        for &i in &stack {
            seen[i] = true;
        }
        while let Some(k) = stack.pop() {
            let (r, c) = self.robots[k];
            for dr in -1isize..=1 {
                for dc in -1isize..=1 {
                    let cell = (r.wrapping_add_signed(dr), c.wrapping_add_signed(dc));
                    if let Some(j) = self.robot_at(cell)
                        && !seen[j]
                        && self.working(j)
                    {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        seen
    }
}

/// What a cell holds in u (the paper's eqs. 5, 9, 12, 14).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Occupancy {
    /// u = 1: the diffusion passes (the map's own value on a free cell).
    Free,
    /// u = 0: the cell holds 0 and passes nothing (an obstacle, or a robot in eq. 14).
    Obstacle,
    /// u = −1: a robot in eq. 9: the cell passes the field on but holds its negative, so that
    /// no other robot is drawn to it.
    Robot,
}

impl Occupancy {
    fn gain(self) -> f64 {
        match self {
            Occupancy::Free => 1.0,
            Occupancy::Obstacle => 0.0,
            Occupancy::Robot => -1.0,
        }
    }
}

/// The inputs of one field for one tick, written by a behaviour: the cells where u differs
/// from eq. 5 (1 free, 0 obstacle), the cells where v differs from 0, and the cells held at a
/// value (eqs. 4 and 6).
///
/// A later write to the same cell wins. The simulator compares the inputs with the previous
/// tick's and edits only the cells that changed, so a behaviour simply writes what holds now.
#[derive(Debug, Clone)]
pub struct Inputs {
    rows: usize,
    cols: usize,
    free: Array2<bool>,
    gain: Vec<(Coord, f64)>,
    floor: Vec<(Coord, f64)>,
    held: Vec<(Coord, f64)>,
    reach: Option<Reach>,
}

/// How far a field is read: robots ascend it where their own value is at least `level`,
/// and ascend layer `fallback` elsewhere (see [`Inputs::reach`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// The lowest value read.
    pub level: f64,
    /// The layer robots below it ascend.
    pub fallback: usize,
}

impl Inputs {
    pub(crate) fn new(map: &GridMap) -> Self {
        Inputs {
            rows: map.rows(),
            cols: map.cols(),
            free: map.free().clone(),
            gain: Vec::new(),
            floor: Vec::new(),
            held: Vec::new(),
            reach: None,
        }
    }

    pub(crate) fn clear(&mut self) {
        self.gain.clear();
        self.floor.clear();
        self.held.clear();
        self.reach = None;
    }

    pub(crate) fn reach_set(&self) -> Option<Reach> {
        self.reach
    }

    pub(crate) fn helds(&self) -> &[(Coord, f64)] {
        &self.held
    }

    pub(crate) fn gains(&self) -> &[(Coord, f64)] {
        &self.gain
    }

    pub(crate) fn floors(&self) -> &[(Coord, f64)] {
        &self.floor
    }

    fn inside(&self, what: &str, cell: Coord) -> Result<(), PlanningError> {
        if cell.0 < self.rows && cell.1 < self.cols {
            Ok(())
        } else {
            Err(PlanningError::OutsideMap {
                what: what.to_string(),
                cell,
                rows: self.rows,
                cols: self.cols,
            })
        }
    }

    /// Sets u at `cell`.
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`], or [`PlanningError::OnObstacle`] for a map obstacle set
    /// to anything but [`Occupancy::Obstacle`]: a behaviour cannot open a wall.
    pub fn occupy(&mut self, cell: Coord, what: Occupancy) -> Result<(), PlanningError> {
        self.inside("input u", cell)?;
        let free = self.free[cell];
        if !free && what != Occupancy::Obstacle {
            return Err(PlanningError::OnObstacle {
                what: format!("input u = {}", what.gain()),
                cell,
            });
        }
        self.gain.push((cell, what.gain()));
        Ok(())
    }

    /// Sets v at `cell` (eqs. 8, 11, 13, 15).
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`], or [`PlanningError::Setting`] for a v that is not finite
    /// and ≥ 0.
    pub fn floor(&mut self, cell: Coord, v: f64) -> Result<(), PlanningError> {
        self.inside("input v", cell)?;
        if !(v.is_finite() && v >= 0.0) {
            return Err(PlanningError::Setting {
                what: "input v",
                value: v,
                why: "v must be finite and >= 0",
            });
        }
        self.floor.push((cell, v));
        Ok(())
    }

    /// Holds `cell` at `value`: the goal of eqs. 4 and 6, held at G while the diffusion runs
    /// (`x = u·G if x = G`). A held cell is also where x(0) differs from 0: the fields start
    /// from the basal state, held cells at their values and every other cell at 0 (eq. 4).
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`], [`PlanningError::OnObstacle`], or
    /// [`PlanningError::Setting`] for a value that is not finite and ≥ 0.
    pub fn hold(&mut self, cell: Coord, value: f64) -> Result<(), PlanningError> {
        self.inside("held cell", cell)?;
        if !self.free[cell] {
            return Err(PlanningError::OnObstacle {
                what: "held cell".to_string(),
                cell,
            });
        }
        if !(value.is_finite() && value >= 0.0) {
            return Err(PlanningError::Setting {
                what: "held value",
                value,
                why: "a held value must be finite and >= 0",
            });
        }
        self.held.push((cell, value));
        Ok(())
    }

    /// Limits where the field is read: a robot ascends it only where its own value (what the
    /// engine's rule gives its cell) is at least `level`; a robot below `level` ascends layer
    /// `fallback` instead, which must be another layer, read everywhere (one without a reach
    /// of its own). The rule is the behaviour's: it holds alike in every
    /// [`crate::FieldMode`].
    ///
    /// What it buys is speed. A field whose sources move every tick (a formation's slots, a
    /// moving goal) is then solved each tick only down to `level`
    /// ([`cnn_core::Ordered::solve_above`]): the cells near its sources, not the whole
    /// region out to the farthest robot, and not at all in a tick whose edits all lie below
    /// `level` with no neighbour above it. Every value at or above `level` is exact, every
    /// value below it stays below it, and a robot's own value is at or above `level` in the
    /// bounded field exactly when it is in the exact one, so the runs are identical to
    /// [`crate::FieldMode::FromScratch`]'s.
    ///
    /// # Errors
    /// [`PlanningError::Setting`] for a `level` that is NaN.
    pub fn reach(&mut self, level: f64, fallback: usize) -> Result<(), PlanningError> {
        if level.is_nan() {
            return Err(PlanningError::Setting {
                what: "reach level",
                value: level,
                why: "the level of a reach must be a number",
            });
        }
        self.reach = Some(Reach { level, fallback });
        Ok(())
    }

    /// u of eq. 9 for every robot: −1 for a working robot, 0 for one that stopped (it is an
    /// obstacle now).
    ///
    /// # Errors
    /// As for [`Inputs::occupy`].
    pub fn robots_as_minus_one(&mut self, world: &World<'_>) -> Result<(), PlanningError> {
        for (i, &p) in world.robots().iter().enumerate() {
            let what = if world.working(i) {
                Occupancy::Robot
            } else {
                Occupancy::Obstacle
            };
            self.occupy(p, what)?;
        }
        Ok(())
    }

    /// u of eq. 14 for every robot: 0, every robot is an obstacle.
    ///
    /// # Errors
    /// As for [`Inputs::occupy`].
    pub fn robots_as_obstacles(&mut self, world: &World<'_>) -> Result<(), PlanningError> {
        for &p in world.robots() {
            self.occupy(p, Occupancy::Obstacle)?;
        }
        Ok(())
    }
}

/// A behaviour of the robots: for each of its fields, the inputs of every tick.
///
/// Required: [`Behaviour::goal`], [`Behaviour::inputs`] and [`Behaviour::reached`].
/// Everything else has a default for a one-field behaviour that every robot ascends.
///
/// Layer 0 is, by convention, the field towards the goal: the report's `unreachable` flags and
/// the pictures read it.
///
/// A behaviour of your own is a type that implements this trait; the simulator needs nothing
/// else:
///
/// ```
/// use cnn_planning::{AsciiMap, Behaviour, Inputs, PlanningError, SimConfig, Simulator, World};
///
/// /// Every robot heads for the nearer of two goals: two sources in one field.
/// #[derive(Debug)]
/// struct NearerOf([(usize, usize); 2]);
///
/// impl Behaviour for NearerOf {
///     fn goal(&self) -> (usize, usize) {
///         self.0[0]
///     }
///     fn inputs(&mut self, _layer: usize, world: &World<'_>, inputs: &mut Inputs) -> Result<(), PlanningError> {
///         inputs.robots_as_minus_one(world)?; // eq. 9
///         for goal in self.0 {
///             inputs.floor(goal, world.g())?; // eq. 8, twice
///         }
///         Ok(())
///     }
///     fn reached(&self, world: &World<'_>) -> Vec<bool> {
///         world.robots().iter().map(|p| self.0.contains(p)).collect()
///     }
/// }
///
/// let world = AsciiMap::parse("...0....1...")?;
/// let goals = [(0, 0), (0, 11)];
/// let mut sim = Simulator::new(&world.map, &world.robots, NearerOf(goals), SimConfig::default())?;
/// let report = sim.run()?;
/// assert_eq!(sim.positions(), &[(0, 0), (0, 11)]);
/// assert_eq!(report.reached(), 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait Behaviour: std::fmt::Debug {
    /// How many fields the behaviour diffuses each tick.
    fn layers(&self) -> usize {
        1
    }

    /// The goal now.
    fn goal(&self) -> Coord;

    /// The field towards the goal, read for the report's `unreachable` flags and for
    /// pictures. Defaults to layer 0.
    fn goal_layer(&self) -> usize {
        0
    }

    /// Checks the behaviour against the world before the first tick (cells on the map,
    /// settings in range).
    ///
    /// # Errors
    /// A [`PlanningError`] naming what is wrong.
    fn check(&self, world: &World<'_>) -> Result<(), PlanningError> {
        let _ = world;
        Ok(())
    }

    /// Writes the inputs of field `layer` for this tick. A behaviour whose goal moves by
    /// itself moves it here, at ticks ≥ 1, in the call for the first layer that depends on
    /// the goal ([`Surround`]: the field of eqs. 13–14, after the evading goal has read its
    /// own field).
    ///
    /// # Errors
    /// A [`PlanningError`] from [`Inputs`].
    fn inputs(
        &mut self,
        layer: usize,
        world: &World<'_>,
        inputs: &mut Inputs,
    ) -> Result<(), PlanningError>;

    /// Cells of field `layer` whose values (and their neighbours') the behaviour reads beyond
    /// the robots' own: an evading goal's cell in its field. A field whose sources move is
    /// exact only around the robots and these cells.
    fn watched(&self, layer: usize) -> Vec<Coord> {
        let _ = layer;
        Vec::new()
    }

    /// The field robot `robot` ascends, or `None` if it stays where it is.
    fn layer_of(&self, robot: usize, world: &World<'_>) -> Option<usize> {
        let _ = (robot, world);
        Some(0)
    }

    /// The robot that moves first, before the others, if the behaviour has a leader.
    fn leader(&self) -> Option<usize> {
        None
    }

    /// Told of every move as it happens.
    fn moved(&mut self, robot: usize, from: Coord, to: Coord) {
        let _ = (robot, from, to);
    }

    /// Told when a tick's moves are done.
    fn end_tick(&mut self, world: &World<'_>) {
        let _ = world;
    }

    /// Whether the behaviour itself is at rest (a moving goal that has stopped). A run settles
    /// only when no robot moves, no field changes and the behaviour is at rest.
    fn at_rest(&self) -> bool {
        true
    }

    /// For every robot, whether it has reached what the behaviour asks of it.
    fn reached(&self, world: &World<'_>) -> Vec<bool>;

    /// The cells to mark in pictures (a formation's slots).
    fn marks(&self) -> Vec<Coord> {
        Vec::new()
    }

    /// Adds what is particular to the behaviour to the report (leader, formation).
    fn report(&self, world: &World<'_>, report: &mut RunReport) {
        let _ = (world, report);
    }
}

impl<B: Behaviour + ?Sized> Behaviour for Box<B> {
    fn layers(&self) -> usize {
        (**self).layers()
    }
    fn goal(&self) -> Coord {
        (**self).goal()
    }
    fn goal_layer(&self) -> usize {
        (**self).goal_layer()
    }
    fn check(&self, world: &World<'_>) -> Result<(), PlanningError> {
        (**self).check(world)
    }
    fn inputs(
        &mut self,
        layer: usize,
        world: &World<'_>,
        inputs: &mut Inputs,
    ) -> Result<(), PlanningError> {
        (**self).inputs(layer, world, inputs)
    }
    fn watched(&self, layer: usize) -> Vec<Coord> {
        (**self).watched(layer)
    }
    fn layer_of(&self, robot: usize, world: &World<'_>) -> Option<usize> {
        (**self).layer_of(robot, world)
    }
    fn leader(&self) -> Option<usize> {
        (**self).leader()
    }
    fn moved(&mut self, robot: usize, from: Coord, to: Coord) {
        (**self).moved(robot, from, to)
    }
    fn end_tick(&mut self, world: &World<'_>) {
        (**self).end_tick(world)
    }
    fn at_rest(&self) -> bool {
        (**self).at_rest()
    }
    fn reached(&self, world: &World<'_>) -> Vec<bool> {
        (**self).reached(world)
    }
    fn marks(&self) -> Vec<Coord> {
        (**self).marks()
    }
    fn report(&self, world: &World<'_>, report: &mut RunReport) {
        (**self).report(world, report)
    }
}

/// The default reach of a field whose sources move, in steps beyond its sources (see
/// [`Inputs::reach`]).
const GATHER_STEPS: f64 = 32.0;

/// A behaviour's reach: the one set, or [`GATHER_STEPS`] of the world's smallest step.
pub(crate) fn reach_or_default(reach: Option<f64>, world: &World<'_>) -> f64 {
    reach.unwrap_or_else(|| world.diffusion().distances().min_step() * GATHER_STEPS)
}

/// Checks a behaviour's reach setting: > 0, or +∞ for none.
pub(crate) fn check_reach(reach: Option<f64>) -> Result<(), PlanningError> {
    match reach {
        Some(r) if r.is_nan() || r <= 0.0 => Err(PlanningError::Setting {
            what: "reach",
            value: r,
            why: "the reach must be > 0 (infinity for none)",
        }),
        _ => Ok(()),
    }
}

/// Elects the leader of §4.1 and §5: the working robot with the shortest path in field
/// `layer` (the largest |x|); ties to the lowest index. `None` if no working robot can reach
/// the goal.
pub(crate) fn elect(world: &World<'_>, layer: usize) -> Option<usize> {
    (0..world.robots().len())
        .filter(|&i| world.working(i))
        .filter_map(|i| world.path_length(layer, world.robots()[i]).map(|d| (i, d)))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(i, _)| i)
}

/// For every robot, whether it is walled off from `aims` by the others: no free cell of `aims`
/// that holds no robot can be reached from it through free cells that hold no robot, so that
/// under eqs. 12 and 14 (robots are obstacles) no field leads it there. A robot standing on
/// an aim is not walled off. One solve of eq. 10 over the whole map, with v = G on the free
/// aims and u = 0 on every robot: a robot is walled off when none of its moves reaches a
/// cell the field reached.
///
/// The solve can fail only on arrays of another shape than the map's, which these are not;
/// should it fail, no robot is said to be walled off.
pub(crate) fn walled_off(world: &World<'_>, aims: &[Coord]) -> Vec<bool> {
    let map = world.map();
    let mut u = map.free().mapv(|f| if f { 1.0 } else { 0.0 });
    let mut v = Array2::zeros(u.raw_dim());
    for &p in world.robots() {
        u[p] = 0.0;
    }
    let mut open = false;
    for &a in aims {
        if map.is_free(a) && world.robot_at(a).is_none() {
            v[a] = world.g();
            open = true;
        }
    }
    let none = vec![false; world.robots().len()];
    let Some(field) = open.then(|| world.diffusion().solve(&u, &v).ok()).flatten() else {
        return none;
    };
    world
        .robots()
        .iter()
        .map(|&p| {
            !aims.contains(&p)
                && world
                    .diffusion()
                    .moves(p)
                    .all(|(to, _)| field.value(to).abs() <= 0.0)
        })
        .collect()
}

/// Checks that `cell` is inside the map and free.
pub(crate) fn check_free(world: &World<'_>, what: &str, cell: Coord) -> Result<(), PlanningError> {
    world.diffusion().check_cell(what, cell)
}
