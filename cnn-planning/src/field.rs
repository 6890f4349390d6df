//! The diffusion field of the paper's §3–5, as a (max, +) configuration of `cnn-core`.

use crate::error::{Coord, PlanningError};
use crate::map::GridMap;
use cnn_core::{
    ActiveSet, Boundary, Execution, GatedTemplate, MaxPlusRule, Ordered, Output, Stepper,
    StepperExt, Stop, Template,
};
use cnn_templates::DistanceTemplate;
use ndarray::{Array2, Ix2};

/// Which diagonal moves (and links of the diffusion) are allowed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Diagonals {
    /// Every diagonal, as the paper's 8-neighbour rule: a path may slip between two blocked
    /// cells that touch at a corner.
    #[default]
    All,
    /// The Moving AI rule: a diagonal step needs both orthogonal cells beside it free (more
    /// generally, the whole rectangle spanned by the step). Built as a template gated by u.
    NoCornerCutting,
}

/// How the field follows a changing world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FieldMode {
    /// Solve to the fixed point (the paper's eq. 7) before every move, with the exact ordered
    /// schedule of `cnn-core`, incrementally: a field whose sources stay put is repaired where
    /// its inputs changed ([`cnn_core::Ordered::repair`]); a field whose sources move is solved
    /// afresh only as far as the robots' cells and their neighbours
    /// ([`cnn_core::Ordered::repair_until`]), or, when its behaviour gave it a reach
    /// ([`crate::Inputs::reach`]), only down to the reach's level
    /// ([`cnn_core::Ordered::repair_until`] with a level), and not at all while every change
    /// lies below the level. What the robots read is exact either way: the runs equal
    /// [`FieldMode::FromScratch`]'s. A field read elsewhere (beyond the robots' cells and the
    /// behaviour's watched cells, as a formation places its slots where layer 0 reaches) is
    /// exact after every tick in which its sources stayed put and at most four of its cells
    /// opened or closed (robots that stop working); in a tick where more did, it is exact
    /// only where the robots read it.
    #[default]
    Converge,
    /// Every field solved from nothing before every move: the slow reference that the
    /// incremental [`FieldMode::Converge`] is tested against (the runs are identical).
    FromScratch,
    /// The paper's dynamic environment: the diffusion runs continually, this many synchronous
    /// steps per robot move (active-set schedule).
    Continual {
        /// Diffusion steps per move.
        steps_per_move: usize,
    },
}

/// The diffusion of one map: the distance template of eq. 3 laid over the free cells.
///
/// Every behaviour of the paper is a choice of inputs for it: the gain u (eqs. 5, 9, 12, 14),
/// the floor v (eqs. 8, 11, 13, 15) and, for eq. 6, the goal held at G.
///
/// The same three needs as [`cnn_core::Ordered`], in the planner's terms:
/// - solve everything: [`Diffusion::solve_goal`] for one goal (§3),
///   [`Diffusion::goal_fields`] for one goal after another, [`Diffusion::solve`] for the
///   inputs u and v of eq. 10;
/// - solve at cells: [`Diffusion::goal_distances`], the path lengths at a few cells without
///   solving the rest of the field;
/// - follow edits: the simulator repairs its fields tick by tick ([`FieldMode::Converge`]),
///   or runs them continually ([`Diffusion::continual`], the paper's dynamic mode).
#[derive(Debug, Clone)]
pub struct Diffusion {
    map: GridMap,
    distances: DistanceTemplate,
    diagonals: Diagonals,
    g: f64,
    /// With the centre tap (weight 0): monotone, for the exact schedule.
    steady: GatedTemplate<f64, Ix2>,
    /// Without the centre tap: stale values decay, for the continual mode.
    decaying: GatedTemplate<f64, Ix2>,
    /// Eq. 6 on this map with no goal yet: compiled once, cloned per goal.
    single_rule: MaxPlusRule<f64>,
    exec: Execution,
}

impl Diffusion {
    /// The diffusion of `map` with the template `distances` under `diagonals`, and a G larger
    /// than any path on the map.
    ///
    /// # Errors
    /// A template error.
    pub fn new(
        map: &GridMap,
        distances: DistanceTemplate,
        diagonals: Diagonals,
    ) -> Result<Self, PlanningError> {
        let free = map.free();
        // The Moving AI rule keeps a step only where the whole box it spans is free.
        let gate = |base: cnn_core::CloningTemplate<f64>| match diagonals {
            Diagonals::All => Ok(GatedTemplate::new(base)),
            Diagonals::NoCornerCutting => GatedTemplate::box_free(base, free.view()),
        };
        let steady_base = distances.max_plus::<f64>()?;
        let steady = gate(steady_base)?;
        let offsets: Vec<Vec<isize>> = distances
            .offsets()
            .iter()
            .filter(|o| o.iter().any(|&c| c != 0))
            .map(<[isize]>::to_vec)
            .collect();
        let costs: Vec<f64> = distances
            .offsets()
            .iter()
            .zip(distances.distances())
            .filter(|(o, _)| o.iter().any(|&c| c != 0))
            .map(|(_, &d)| -d)
            .collect();
        let decaying_base =
            cnn_core::CloningTemplate::new(cnn_core::Offsets::new(2, offsets)?, costs)?;
        let decaying = gate(decaying_base)?;
        let longest = distances.distances().iter().copied().fold(0.0, f64::max);
        let g = 2.0 * (map.free_count() as f64 + 1.0) * longest.max(1.0) + 1.0;
        let gain = map.free().mapv(|f| if f { 1.0 } else { 0.0 });
        let single_rule = MaxPlusRule::new(&steady, free.raw_dim())?.with_gain(gain.view())?;
        Ok(Diffusion {
            map: map.clone(),
            distances,
            diagonals,
            g,
            steady,
            decaying,
            single_rule,
            exec: Execution::Parallel,
        })
    }

    /// Sets G. It must exceed every path length on the map, or far cells read 0.
    ///
    /// # Errors
    /// [`PlanningError::Setting`] unless G is finite and positive.
    pub fn with_g(mut self, g: f64) -> Result<Self, PlanningError> {
        if !(g.is_finite() && g > 0.0) {
            return Err(PlanningError::Setting {
                what: "G",
                value: g,
                why: "G must be finite and > 0",
            });
        }
        self.g = g;
        Ok(self)
    }

    /// Serial or parallel execution of the dense steps.
    pub fn with_execution(mut self, exec: Execution) -> Self {
        self.exec = exec;
        self
    }

    /// G, the goal's value.
    pub fn g(&self) -> f64 {
        self.g
    }

    /// The map.
    pub fn map(&self) -> &GridMap {
        &self.map
    }

    /// The distance template (eq. 3).
    pub fn distances(&self) -> &DistanceTemplate {
        &self.distances
    }

    /// The diagonal rule.
    pub fn diagonals(&self) -> Diagonals {
        self.diagonals
    }

    /// u of eq. 5: 1 where the map is free, 0 where it is occupied.
    pub fn free_gain(&self) -> Array2<f64> {
        self.map.free().mapv(|f| if f { 1.0 } else { 0.0 })
    }

    /// The field of the paper's §3 for one goal: x(0) = G at the goal (held), 0 elsewhere
    /// (eq. 4), u from the map (eq. 5), updated by eq. 6 until stable (eq. 7).
    ///
    /// ```
    /// use cnn_core::Moore;
    /// use cnn_planning::{AsciiMap, Diagonals, Diffusion};
    /// use cnn_templates::{CellSize, DistanceTemplate, Metric};
    /// let world = AsciiMap::parse(".#G\n...")?;
    /// let a = DistanceTemplate::new(Moore(1), Metric::Euclidean, CellSize::UNIT)?;
    /// // The Moving AI rule goes around the wall; the paper's rule slips past its corner.
    /// let strict = Diffusion::new(&world.map, a.clone(), Diagonals::NoCornerCutting)?.solve_goal((0, 2))?;
    /// assert_eq!(strict.path_length((0, 0)), Some(4.0));
    /// let paper = Diffusion::new(&world.map, a, Diagonals::All)?.solve_goal((0, 2))?;
    /// assert!((paper.path_length((0, 0)).unwrap() - 2.0 * 2f64.sqrt()).abs() < 1e-9);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`] or [`PlanningError::OnObstacle`] for a bad goal.
    pub fn solve_goal(&self, goal: Coord) -> Result<Field, PlanningError> {
        let mut fields = self.goal_fields()?;
        fields.solve(goal)?;
        Ok(fields.field())
    }

    /// A solver for the fields of §3 of many goals in turn, which reuses its buffers.
    ///
    /// # Errors
    /// Engine errors (none for a valid map).
    pub fn goal_fields(&self) -> Result<GoalFields<'_>, PlanningError> {
        Ok(GoalFields {
            diffusion: self,
            basal: Basal::new(self)?,
        })
    }

    /// A solver for path lengths to many goals in turn, each field solved only as far as the
    /// cells asked for; it reuses its buffers.
    ///
    /// # Errors
    /// Engine errors (none for a valid map).
    pub fn goal_distances(&self) -> Result<GoalDistances<'_>, PlanningError> {
        Ok(GoalDistances {
            diffusion: self,
            basal: Basal::new(self)?,
        })
    }

    /// The field of eq. 10, `x = u · max(v, max_kl(|x_kl| − a_kl))`, solved to its fixed point.
    ///
    /// # Errors
    /// Shape errors, or gains outside {−1, 0, 1}.
    pub fn solve(&self, u: &Array2<f64>, v: &Array2<f64>) -> Result<Field, PlanningError> {
        let rule = self.rule(&self.steady, u, v)?;
        let mut solver = Ordered::new(
            rule,
            Array2::zeros(u.raw_dim()),
            Boundary::Fixed(0.0),
            self.exec,
        )?;
        solver.step();
        Ok(Field::new(solver.state().to_owned(), self.g))
    }

    /// A field of eq. 10 that runs continually, for a dynamic world: it starts from 0 and
    /// takes steps only when asked.
    ///
    /// # Errors
    /// Shape errors.
    pub fn continual(
        &self,
        u: &Array2<f64>,
        v: &Array2<f64>,
    ) -> Result<ContinualField, PlanningError> {
        let rule = self.rule(&self.decaying, u, v)?;
        let sim = ActiveSet::new(rule, Array2::zeros(u.raw_dim()), Boundary::Fixed(0.0))?;
        Ok(ContinualField {
            sim,
            u: u.clone(),
            v: v.clone(),
            g: self.g,
        })
    }

    fn rule(
        &self,
        template: &GatedTemplate<f64, Ix2>,
        u: &Array2<f64>,
        v: &Array2<f64>,
    ) -> Result<MaxPlusRule<f64>, PlanningError> {
        Ok(MaxPlusRule::new(template, u.raw_dim())?
            .with_output(Output::Abs)
            .with_gain(u.view())?
            .with_floor(v.view())?)
    }

    /// Checks that `cell` is inside the map and free.
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`] or [`PlanningError::OnObstacle`].
    pub fn check_cell(&self, what: &str, cell: Coord) -> Result<(), PlanningError> {
        self.map.check_free(what, cell)
    }

    /// The moves a robot at `from` may make: `(target, cost)` for every tap of the template
    /// that is open at `from` and lands on a free cell. The order is the template's. None from
    /// a cell outside the map.
    pub fn moves(&self, from: Coord) -> impl Iterator<Item = (Coord, f64)> + '_ {
        let base = self.steady.base();
        let (rows, cols) = (self.map.rows(), self.map.cols());
        let inside = self.map.contains(from);
        let flat = from.0.wrapping_mul(cols).wrapping_add(from.1);
        base.offsets().iter().enumerate().filter_map(move |(k, o)| {
            if !inside || (o[0] == 0 && o[1] == 0) {
                return None;
            }
            if let Some(gate) = self.steady.gate(k)
                && !gate.as_slice().is_some_and(|g| g[flat])
            {
                return None;
            }
            let (i, j) = (from.0 as isize + o[0], from.1 as isize + o[1]);
            if i < 0 || j < 0 || i as usize >= rows || j as usize >= cols {
                return None;
            }
            let to = (i as usize, j as usize);
            self.map.is_free(to).then(|| (to, -base.weight_values()[k]))
        })
    }

    /// The best move from `from` by the paper's readout: to the neighbour (a tap of the
    /// template open at `from`, on a free cell, not `blocked`) with the largest `value`; ties
    /// go to the cheaper move, then to the first in the template's order. Returns the target
    /// and the move's cost; whether the move is taken (the target must beat the robot's own
    /// value) is the caller's rule.
    pub fn best_move(
        &self,
        from: Coord,
        value: impl Fn(Coord) -> f64,
        blocked: impl Fn(Coord) -> bool,
    ) -> Option<(Coord, f64)> {
        let mut best: Option<(Coord, f64, f64)> = None;
        for (to, cost) in self.moves(from) {
            if blocked(to) {
                continue;
            }
            let v = value(to);
            let better = match best {
                None => true,
                Some((_, bv, bc)) => v > bv || (v == bv && cost < bc),
            };
            if better {
                best = Some((to, v, cost));
            }
        }
        best.map(|(to, _, cost)| (to, cost))
    }

    /// The path of greedy ascent from `from` in `field`, ignoring robots, up to `limit` moves:
    /// each move goes to the best neighbour if its value is larger than `|x|` where the path
    /// is.
    pub fn ascent(&self, field: &Field, from: Coord, limit: usize) -> Vec<Coord> {
        self.ascent_by(|c| field.value(c), from, limit)
    }

    /// [`Diffusion::ascent`] on any field given by its values x.
    pub(crate) fn ascent_by(
        &self,
        value: impl Fn(Coord) -> f64,
        from: Coord,
        limit: usize,
    ) -> Vec<Coord> {
        let mut path = vec![from];
        let mut at = from;
        while path.len() <= limit {
            let own = value(at).abs();
            match self
                .best_move(at, &value, |_| false)
                .filter(|&(to, _)| value(to) > own)
            {
                Some((to, _)) => {
                    path.push(to);
                    at = to;
                }
                None => break,
            }
        }
        path
    }

    /// The exact field of eq. 10 on this map, for the simulator: u from the map, v = 0, the
    /// abs output, the least fixed point kept by [`Ordered::repair`].
    pub(crate) fn exact_solver(&self) -> Result<Ordered<f64, Ix2>, PlanningError> {
        let dim = self.map.free().raw_dim();
        let rule = self.rule(&self.steady, &self.free_gain(), &Array2::zeros(dim))?;
        Ok(Ordered::new(
            rule,
            Array2::zeros(dim),
            Boundary::Fixed(0.0),
            self.exec,
        )?)
    }

    /// The continual field of eq. 10 on this map (the decaying template), from 0.
    pub(crate) fn continual_solver(
        &self,
    ) -> Result<ActiveSet<f64, Ix2, MaxPlusRule<f64>>, PlanningError> {
        let dim = self.map.free().raw_dim();
        let rule = self.rule(&self.decaying, &self.free_gain(), &Array2::zeros(dim))?;
        Ok(ActiveSet::new(
            rule,
            Array2::zeros(dim),
            Boundary::Fixed(0.0),
        )?)
    }
}

/// The exact solver of eq. 6 with its state brought back to the basal state of a goal
/// (G held at the goal, 0 elsewhere) through the solver's cell editors, which keep its
/// bookkeeping instead of rebuilding it.
#[derive(Debug, Clone)]
struct Basal {
    solver: Ordered<f64, Ix2>,
    goal: Option<Coord>,
    /// The basal state of `goal`.
    x0: Array2<f64>,
    /// Whether the solver's state is a solved field rather than the basal state.
    stepped: bool,
}

impl Basal {
    fn new(diffusion: &Diffusion) -> Result<Self, PlanningError> {
        let dim = diffusion.map.free().raw_dim();
        let rule = diffusion
            .single_rule
            .clone()
            .with_fixed(Array2::from_elem(dim, false).view())?;
        let solver = Ordered::new(
            rule,
            Array2::zeros(dim),
            Boundary::Fixed(0.0),
            diffusion.exec,
        )?;
        Ok(Basal {
            solver,
            goal: None,
            x0: Array2::zeros(dim),
            stepped: false,
        })
    }

    /// The basal state of `goal`, which the caller has checked: a copy of the whole state
    /// after a solved field, two cell edits after a query.
    fn hold(&mut self, goal: Coord, g: f64) -> Result<(), PlanningError> {
        if self.stepped {
            self.solver.reset(self.x0.view())?;
            self.stepped = false;
        }
        if self.goal == Some(goal) {
            return Ok(());
        }
        // The solver first, then the record of it, so that an error leaves them agreeing.
        if let Some(old) = self.goal {
            self.solver.set_held(old, None)?;
            self.solver.set_cell(old, 0.0)?;
            self.x0[old] = 0.0;
            self.goal = None;
        }
        self.solver.set_held(goal, Some(g))?;
        self.x0[goal] = g;
        self.goal = Some(goal);
        Ok(())
    }
}

/// `G − y` for a solved value, or `None` where the field did not reach (y = 0).
fn length(g: f64, x: f64) -> Option<f64> {
    let y = x.abs();
    (y > 0.0).then_some(g - y)
}

/// Solves the field of the paper's §3 for one goal after another on the same map, without
/// allocating per goal. Made by [`Diffusion::goal_fields`].
#[derive(Debug, Clone)]
pub struct GoalFields<'a> {
    diffusion: &'a Diffusion,
    basal: Basal,
}

impl GoalFields<'_> {
    /// Solves the field of `goal` (eqs. 4–7).
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`] or [`PlanningError::OnObstacle`] for a bad goal.
    pub fn solve(&mut self, goal: Coord) -> Result<(), PlanningError> {
        self.diffusion.check_cell("goal", goal)?;
        self.basal.hold(goal, self.diffusion.g)?;
        self.basal.solver.step();
        self.basal.stepped = true;
        Ok(())
    }

    /// The values x of the last solved field (before the first solve, all 0).
    pub fn values(&self) -> ndarray::ArrayView2<'_, f64> {
        self.basal.solver.state()
    }

    /// `G − x` at `cell` for the last solved goal, or `None` when it is unreachable.
    pub fn path_length(&self, cell: Coord) -> Option<f64> {
        let x = self.basal.solver.state().get(cell).copied().unwrap_or(0.0);
        length(self.diffusion.g, x)
    }

    /// The last solved field, copied out.
    pub fn field(&self) -> Field {
        Field::new(self.basal.solver.state().to_owned(), self.diffusion.g)
    }
}

/// Path lengths to one goal after another on the same map, each field solved only as far as
/// the cells asked for ([`cnn_core::Ordered::fixed_point_at`]): the values of the whole
/// field, bit for bit, at a fraction of its cost when the cells are near the goal. Made by
/// [`Diffusion::goal_distances`]; the `movingai` example validates the field this way.
///
/// ```
/// use cnn_core::Moore;
/// use cnn_planning::{Diagonals, Diffusion, GridMap};
/// use cnn_templates::{CellSize, DistanceTemplate, Metric};
/// let map = GridMap::parse_movingai("type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n")?;
/// let a = DistanceTemplate::new(Moore(1), Metric::Octile, CellSize::UNIT)?;
/// let diffusion = Diffusion::new(&map, a, Diagonals::NoCornerCutting)?;
/// let mut distances = diffusion.goal_distances()?;
/// // Up, three across and down (a diagonal would cut a corner of the wall); none in it.
/// assert_eq!(distances.path_lengths((1, 0), &[(1, 3), (1, 1)])?, vec![Some(5.0), None]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct GoalDistances<'a> {
    diffusion: &'a Diffusion,
    basal: Basal,
}

impl GoalDistances<'_> {
    /// `G − x` at each of `cells` in the field of `goal`, or `None` where a cell is not
    /// reached (an obstacle, or free but walled off): what [`GoalFields::solve`] and
    /// [`GoalFields::path_length`] give, bit for bit.
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`] or [`PlanningError::OnObstacle`] for a bad goal,
    /// [`PlanningError::OutsideMap`] for the first cell outside the map.
    pub fn path_lengths(
        &mut self,
        goal: Coord,
        cells: &[Coord],
    ) -> Result<Vec<Option<f64>>, PlanningError> {
        let map = self.diffusion.map();
        map.check_free("goal", goal)?;
        for &cell in cells {
            map.check_inside("cell", cell)?;
        }
        let g = self.diffusion.g;
        self.basal.hold(goal, g)?;
        let x = self.basal.solver.fixed_point_at(cells)?;
        Ok(x.into_iter().map(|x| length(g, x)).collect())
    }
}

/// A solved (or running) diffusion field.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    x: Array2<f64>,
    g: f64,
}

impl Field {
    pub(crate) fn new(x: Array2<f64>, g: f64) -> Self {
        Field { x, g }
    }

    /// The cell values x.
    pub fn values(&self) -> &Array2<f64> {
        &self.x
    }

    /// The value of one cell (0 outside the map).
    pub fn value(&self, cell: Coord) -> f64 {
        self.x.get(cell).copied().unwrap_or(0.0)
    }

    /// G.
    pub fn g(&self) -> f64 {
        self.g
    }

    /// `G − |x|`: the length of the shortest path from `cell` to the goal, or `None` when
    /// the goal cannot be reached from it (the value is 0).
    pub fn path_length(&self, cell: Coord) -> Option<f64> {
        length(self.g, self.value(cell))
    }
}

/// A field of eq. 10 that is stepped a few times per move (the paper's dynamic environment).
///
/// Its template has no centre tap, so a value that is no longer supported decays by at least
/// one step cost per step instead of lingering; in a static world it reaches the same fixed
/// point as [`Diffusion::solve`].
#[derive(Debug, Clone)]
pub struct ContinualField {
    sim: ActiveSet<f64, Ix2, MaxPlusRule<f64>>,
    u: Array2<f64>,
    v: Array2<f64>,
    g: f64,
}

impl ContinualField {
    /// Replaces the inputs u and v, scheduling only the cells whose inputs changed.
    ///
    /// # Errors
    /// [`cnn_core::CoreError::ShapeMismatch`] for arrays of another shape, or
    /// [`cnn_core::CoreError::NonFiniteValue`] naming the first cell whose gain or floor is
    /// not finite; nothing changes then.
    pub fn set_inputs(&mut self, u: &Array2<f64>, v: &Array2<f64>) -> Result<(), PlanningError> {
        for (what, new, old) in [("gain u", u, &self.u), ("floor v", v, &self.v)] {
            if new.dim() != old.dim() {
                return Err(cnn_core::CoreError::ShapeMismatch {
                    what,
                    expected: old.shape().to_vec(),
                    found: new.shape().to_vec(),
                }
                .into());
            }
        }
        let bad_gain = u.indexed_iter().find(|(_, x)| !x.is_finite());
        // The same values `Diffusion::continual` takes: finite ones.
        let bad_floor = || v.indexed_iter().find(|(_, x)| !x.is_finite());
        if let Some((what, (at, &value))) = bad_gain
            .map(|b| ("gain u", b))
            .or_else(|| bad_floor().map(|b| ("floor v", b)))
        {
            return Err(cnn_core::CoreError::NonFiniteValue {
                what,
                cell: vec![at.0, at.1],
                value,
            }
            .into());
        }
        for ((at, &nu), &old) in u.indexed_iter().zip(self.u.iter()) {
            if nu != old {
                self.sim.rule_mut().set_gain([at.0, at.1], nu)?;
                self.sim.touch(at)?;
            }
        }
        for ((at, &nv), &old) in v.indexed_iter().zip(self.v.iter()) {
            if nv != old {
                self.sim.rule_mut().set_floor([at.0, at.1], nv)?;
                self.sim.touch(at)?;
            }
        }
        self.u.assign(u);
        self.v.assign(v);
        Ok(())
    }

    /// Takes `steps` diffusion steps.
    ///
    /// # Errors
    /// [`cnn_core::RunError::Diverged`] if the state became non-finite.
    pub fn advance(&mut self, steps: usize) -> Result<(), PlanningError> {
        self.sim.run_for(steps, |_, _| {})?;
        Ok(())
    }

    /// Steps until nothing changes.
    ///
    /// # Errors
    /// [`cnn_core::RunError`] if it does not settle within `max_steps`.
    pub fn settle(&mut self, max_steps: usize) -> Result<usize, PlanningError> {
        Ok(self
            .sim
            .run_until_stable(&Stop::new(0.0, max_steps)?)?
            .steps)
    }

    /// The field as it stands.
    pub fn field(&self) -> Field {
        Field::new(self.sim.state().to_owned(), self.g)
    }

    /// Diffusion steps taken so far.
    pub fn steps(&self) -> usize {
        self.sim.steps()
    }
}

/// The map a robot `width` cells wide plans on: every obstacle grown by the robot's
/// footprint, computed by a CNN template (a binary dilation, with obstacles outside the map).
///
/// The footprint is the `width × width` square whose reference cell is its centre for odd
/// widths, and the cell just above and left of the centre for even widths. The dilation is the
/// classic control template: `B = 1` over the footprint (reflected), `z = n − 1`, with the
/// input black (+1) on obstacles and outside the map, so `w = B⊛u + z > 0` exactly where the
/// footprint meets an obstacle.
///
/// # Errors
/// [`PlanningError::Count`] for a width of 0.
pub fn dilate(map: &GridMap, width: usize) -> Result<GridMap, PlanningError> {
    if width == 0 {
        return Err(PlanningError::Count {
            what: "robot width",
            value: 0,
            why: "a robot is at least 1 cell wide",
        });
    }
    if width == 1 {
        return Ok(map.clone());
    }
    let w = width as isize;
    let lo = -(w - 1) / 2;
    let offsets: Vec<[isize; 2]> = (lo..lo + w)
        .flat_map(|i| (lo..lo + w).map(move |j| [i, j]))
        .collect();
    let n = offsets.len();
    let b = cnn_core::CloningTemplate::new(cnn_core::Offsets::new(2, offsets)?, vec![1.0; n])?;
    let u = map.free().mapv(|f| if f { -1.0 } else { 1.0 });
    let bias = cnn_core::bias_map(
        &b,
        u.view(),
        n as f64 - 1.0,
        Boundary::Fixed(1.0),
        Execution::Parallel,
    )?;
    Ok(GridMap::new(bias.mapv(|w| w < 0.0))?.with_origin(map.origin()))
}
