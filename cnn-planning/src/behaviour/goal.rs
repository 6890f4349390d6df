//! A team with a common goal (the paper's §3 for one robot, §4 for a team: eqs. 8–10).

use super::Behaviour;
use super::common::check_free;
use crate::Result;
use crate::error::{Coord, PlanningError};
use crate::inputs::Inputs;
use crate::world::World;

/// Every robot heads for one goal, on one field:
///
/// - v = G at the goal, 0 elsewhere (eq. 8);
/// - u = 1 free, 0 obstacle, −1 robot (eq. 9), a robot that stopped working is an obstacle;
/// - `x = u · max(v, max_kl(|x_kl| − a_kl))` (eq. 10).
///
/// The team ends packed around the goal: a robot has reached it when it is on the goal or
/// joined to it through 8-adjacent robots.
///
/// # Cost of a tick
/// Under eq. 10 a robot's −1 only flips the sign of its own cell, so the field barely changes
/// from tick to tick: after one solve of the whole map at the start, a tick's repair costs
/// about as much as the robots' moves, O(R) for R robots, whatever the map's size (a robot
/// that stops working becomes an obstacle, and its repair reaches the cells whose best path
/// it cut).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CommonGoal {
    goal: Coord,
}

impl CommonGoal {
    /// The behaviour of a team heading for `goal`.
    pub fn new(goal: Coord) -> Self {
        CommonGoal { goal }
    }
}

impl Behaviour for CommonGoal {
    fn goal(&self) -> Coord {
        self.goal
    }

    fn check(&self, world: &World<'_>) -> Result<(), PlanningError> {
        check_free(world, "goal", self.goal)
    }

    fn inputs(&mut self, _layer: usize, world: &World<'_>, inputs: &mut Inputs) -> Result<()> {
        inputs.robots_as_minus_one(world)?;
        inputs.floor(self.goal, world.g())
    }

    fn reached(&self, world: &World<'_>) -> Vec<bool> {
        world.joined(|c| c == self.goal)
    }
}
