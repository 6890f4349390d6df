//! Surrounding a moving goal (the paper's §4.2, eqs. 13–14).

use super::common::{check_free, check_reach, reach_or_default, walled_off};
use super::{Behaviour, Extras, Layers, Motion};
use crate::Result;
use crate::error::{Coord, PlanningError};
use crate::inputs::{Inputs, Occupancy};
use crate::report::Ending;
use crate::world::World;
use cnn_core::Moore;

/// How a moving goal moves (the paper's §4.2).
#[derive(Debug, Clone, PartialEq)]
pub enum GoalMotion {
    /// Along a scripted list of cells, one cell every `every` ticks, then it stays at the end.
    /// It waits while the next cell holds a robot.
    Scripted {
        /// The cells, each 8-adjacent to the one before (the first to the start).
        path: Vec<Coord>,
        /// Ticks per goal move (1 = as fast as the robots).
        every: usize,
    },
    /// Away from the robots: every `every` ticks the goal moves to the free neighbour farthest
    /// from the nearest robot, as a second field tells, with the robots as its sources.
    Evading {
        /// Ticks per goal move.
        every: usize,
    },
}

/// The robots surround a goal that moves:
///
/// - v = G on N_r(goal), the cells of the Moore neighbourhood of radius r around the goal,
///   taken from the engine's [`Moore`] offsets (eq. 13);
/// - u = 1 free, 0 on obstacles, robots and the goal itself (eq. 14).
///
/// An evading goal reads a field of its own (layer 0), with v = G on every robot, to find the
/// neighbour farthest from them; the robots then ascend the field of eqs. 13–14 (layer 1, or
/// layer 0 for a scripted goal). A robot has reached the goal when it is in N_r(goal).
///
/// **Gathering.** A robot farther than the *reach* from N_r(goal) (by path, through free cells
/// that hold no robot) ascends a gathering field instead (the last layer, which is also
/// [`Layers::goal_layer`]): eq. 13 around an *anchor*, the goal's cell when the field was
/// last moved, with the robots at u = −1 as in eq. 9. The anchor follows the goal once the
/// goal is more than a quarter of the reach from N_r(anchor). A far robot so heads for where
/// the goal was, a few cells from where it is, until it comes within reach. That is what makes
/// a tick cheap on a large map: the field of eqs. 13–14 moves with the goal and changes with
/// every robot's move, and it is solved each tick only down to the reach, not out to the
/// farthest robot ([`Inputs::reach`]); within the reach it is exact. The default reach is 32
/// steps; [`Surround::with_reach`] sets it (`f64::INFINITY`: the paper's rule everywhere).
///
/// # Cost of a tick
/// The evading goal's field is solved from the robots until the goal's neighbourhood is
/// final: the cells nearer to some robot than the goal is to the nearest, small once the
/// robots are near. The field of eqs. 13–14 is solved down to the reach: O(reach²) cells on
/// open ground. The gathering field is repaired where robots moved (sign flips, a few cells),
/// and solved again, once, when its anchor moves. So a tick grows with the team and the
/// reach, not with the map, apart from the rare moves of the anchor.
#[derive(Debug, Clone, PartialEq)]
pub struct Surround {
    goal: Coord,
    motion: GoalMotion,
    radius: usize,
    reach: Option<f64>,
    anchor: Coord,
    script: usize,
    moved: bool,
    /// The evading goal moves this tick: its field is read.
    evades: bool,
}

impl Surround {
    /// Robots surrounding `goal`, which moves by `motion`, within N_`radius`.
    pub fn new(goal: Coord, motion: GoalMotion, radius: usize) -> Self {
        Surround {
            goal,
            motion,
            radius,
            reach: None,
            anchor: goal,
            script: 0,
            moved: false,
            evades: false,
        }
    }

    /// The reach of the field of eqs. 13–14: how far from N_r(goal), by path, a robot ascends
    /// it rather than the gathering field. Checked with the behaviour: it must be > 0
    /// (`f64::INFINITY` for no gathering).
    pub fn with_reach(mut self, reach: f64) -> Self {
        self.reach = Some(reach);
        self
    }

    /// The field of eqs. 13–14.
    fn main(&self) -> usize {
        self.count() - 2
    }

    /// The gathering field.
    fn gather(&self) -> usize {
        self.count() - 1
    }

    /// The cells of N_r(centre) but the centre, from the engine's [`Moore`] offsets (cells off
    /// the map wrap to indices no map holds).
    fn ring_cells(&self, centre: Coord) -> Result<Vec<Coord>, PlanningError> {
        let offsets = Moore(self.radius).offsets(2)?;
        Ok(offsets
            .iter()
            .filter(|o| *o != [0, 0])
            .map(|o| {
                (
                    centre.0.wrapping_add_signed(o[0]),
                    centre.1.wrapping_add_signed(o[1]),
                )
            })
            .collect())
    }

    /// v = G on the free cells of N_r(centre) but the centre (eq. 13).
    fn ring(
        &self,
        world: &World<'_>,
        centre: Coord,
        inputs: &mut Inputs,
    ) -> Result<(), PlanningError> {
        for cell in self.ring_cells(centre)? {
            if world.map().is_free(cell) {
                inputs.floor(cell, world.g())?;
            }
        }
        Ok(())
    }

    /// Moves the goal, at ticks ≥ 1, by its motion.
    fn step_goal(&mut self, world: &World<'_>) {
        self.moved = false;
        let t = world.tick();
        match &self.motion {
            GoalMotion::Scripted { path, every } => {
                if t > 0
                    && t.is_multiple_of(*every)
                    && let Some(&next) = path.get(self.script)
                    && world.robot_at(next).is_none()
                {
                    self.goal = next;
                    self.script += 1;
                    self.moved = true;
                }
            }
            GoalMotion::Evading { every } => {
                if t > 0 && t.is_multiple_of(*every) {
                    let danger = |c: Coord| world.value(0, c);
                    let here = self.goal;
                    let mut best = (here, danger(here));
                    for (to, _) in world.diffusion().moves(here) {
                        if world.robot_at(to).is_none() && danger(to) < best.1 {
                            best = (to, danger(to));
                        }
                    }
                    self.moved = best.0 != here;
                    self.goal = best.0;
                }
            }
        }
    }
}

impl Behaviour for Surround {
    fn goal(&self) -> Coord {
        self.goal
    }

    fn check(&self, world: &World<'_>) -> Result<(), PlanningError> {
        check_free(world, "goal", self.goal)?;
        check_reach(self.reach)?;
        if self.radius == 0 {
            return Err(PlanningError::Setting {
                what: "radius",
                value: 0.0,
                why: "N_r(goal) needs r >= 1",
            });
        }
        match &self.motion {
            GoalMotion::Scripted { every: 0, .. } | GoalMotion::Evading { every: 0 } => {
                Err(PlanningError::Setting {
                    what: "every",
                    value: 0.0,
                    why: "the goal moves at most once per tick",
                })
            }
            GoalMotion::Scripted { path, .. } => {
                let mut last = self.goal;
                for (k, &c) in path.iter().enumerate() {
                    check_free(world, &format!("scripted goal cell {k}"), c)?;
                    if c.0.abs_diff(last.0) > 1 || c.1.abs_diff(last.1) > 1 {
                        return Err(PlanningError::NotAdjacent {
                            what: format!("scripted goal cell {k}"),
                            from: last,
                            to: c,
                        });
                    }
                    last = c;
                }
                Ok(())
            }
            GoalMotion::Evading { .. } => Ok(()),
        }
    }

    fn inputs(&mut self, layer: usize, world: &World<'_>, inputs: &mut Inputs) -> Result<()> {
        if layer < self.main() {
            // The evading goal's field: distance to the nearest robot, read on the ticks the
            // goal moves.
            let t = world.tick();
            let every = match self.motion {
                GoalMotion::Evading { every } => every,
                GoalMotion::Scripted { .. } => return Ok(()),
            };
            self.evades = t > 0 && t.is_multiple_of(every);
            if !self.evades {
                // Not read this tick: no sources, and nothing to solve.
                return Ok(());
            }
            for &p in world.robots() {
                inputs.floor(p, world.g())?;
            }
            // The goal reads its field beside it.
            inputs.watch(self.goal);
            return Ok(());
        }
        let reach = reach_or_default(self.reach, world);
        if layer == self.main() {
            self.step_goal(world);
            inputs.robots_as_obstacles(world)?;
            inputs.occupy(self.goal, Occupancy::Obstacle)?;
            if reach.is_finite() {
                inputs.reach(world.g() - reach, self.gather())?;
            }
            return self.ring(world, self.goal, inputs);
        }
        // The gathering field, still as it was last tick: how far the goal is from N_r(anchor).
        let apart = world.path_length(self.gather(), self.goal);
        if world.tick() > 0 && apart.is_none_or(|d| d > reach / 4.0) {
            self.anchor = self.goal;
        }
        inputs.robots_as_minus_one(world)?;
        // The next tick's anchor check reads this field at the goal.
        inputs.watch(self.goal);
        self.ring(world, self.anchor, inputs)
    }

    fn reached(&self, world: &World<'_>) -> Vec<bool> {
        let g = self.goal;
        (0..world.robots().len())
            .map(|i| {
                let p = world.robots()[i];
                world.working(i) && p.0.abs_diff(g.0).max(p.1.abs_diff(g.1)) <= self.radius
            })
            .collect()
    }

    fn layers(&self) -> Option<&dyn Layers> {
        Some(self)
    }

    fn motion(&mut self) -> Option<&mut dyn Motion> {
        Some(self)
    }

    /// Which robots that are not in N_r(goal) are walled off from it (see
    /// [`crate::RobotReport::walled_off`]): under eq. 14 the first robots to reach N_r stop on
    /// its outer cells, and a ring of them seals the cells inside from the rest.
    fn extras(&self, world: &World<'_>, _outcome: Ending) -> Extras {
        let reached = self.reached(world);
        if reached.iter().all(|&r| r) {
            return Extras::default();
        }
        // The radius was checked with the behaviour, so its offsets exist.
        let ring = self.ring_cells(self.goal).unwrap_or_default();
        let walled = walled_off(world, &ring);
        let walled_off = (0..world.robots().len())
            .map(|i| walled[i] && !reached[i] && world.working(i))
            .collect();
        Extras {
            walled_off,
            ..Extras::default()
        }
    }
}

impl Layers for Surround {
    fn count(&self) -> usize {
        match self.motion {
            GoalMotion::Scripted { .. } => 2,
            GoalMotion::Evading { .. } => 3,
        }
    }

    fn goal_layer(&self) -> usize {
        self.gather()
    }

    fn layer_of(&self, _robot: usize, _world: &World<'_>) -> Option<usize> {
        Some(self.main())
    }
}

impl Motion for Surround {
    fn at_rest(&self) -> bool {
        match &self.motion {
            GoalMotion::Scripted { path, .. } => !self.moved && self.script >= path.len(),
            GoalMotion::Evading { .. } => !self.moved,
        }
    }
}
