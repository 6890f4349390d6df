//! A swarm behind a leader (the paper's §4.1, eqs. 11–12).

use super::common::{Leader, check_free, check_reach, reach_or_default};
use super::{Behaviour, CommonGoal, Layers, Motion};
use crate::Result;
use crate::error::{Coord, PlanningError};
use crate::inputs::{Inputs, Occupancy};
use crate::world::World;

/// The robot with the shortest path leads and heads for the goal on the field of eqs. 8–10
/// (layer 0); the others follow on a second field (layer 1):
///
/// - v = G on the cell just behind the leader, the one it last left (eq. 11);
/// - u = 1 free, 0 obstacle and on the `ahead` cells of the leader's path ahead of it, −1
///   robot (eq. 12).
///
/// A robot has reached the swarm when the leader is on the goal and the robot is joined to the
/// leader through 8-adjacent robots. If the leader stops working, the next shortest path leads.
///
/// **Gathering.** A follower farther than the *reach* from the cell behind the leader (by
/// path) ascends the leader's field instead, towards the goal, until it comes within reach
/// ([`Inputs::reach`]), so that the followers' field, whose source moves with the leader, is
/// solved each tick only near the leader. The default reach is 32 steps;
/// [`Swarm::with_reach`] sets it (`f64::INFINITY`: the paper's rule everywhere).
///
/// # Cost of a tick
/// The leader's field is repaired where robots moved, about the robots' moves. While the
/// leader moves, the followers' field is solved down to the reach: O(reach²) cells on open
/// ground, whatever the map's size; after that it is solved again only in a tick where a
/// robot moves within the reach (a follower's move flips the sign of two cells, eq. 9), and
/// not at all otherwise. So a tick grows with the team and the reach, not with the map.
#[derive(Debug, Clone, PartialEq)]
pub struct Swarm {
    goal: Coord,
    /// The leader's field: the common goal's.
    towards: CommonGoal,
    ahead: usize,
    reach: Option<f64>,
    leader: Leader,
    behind: Option<Coord>,
}

impl Swarm {
    /// A swarm heading for `goal`, the cells `ahead` of the leader kept clear.
    pub fn new(goal: Coord, ahead: usize) -> Self {
        Swarm {
            goal,
            towards: CommonGoal::new(goal),
            ahead,
            reach: None,
            leader: Leader::default(),
            behind: None,
        }
    }

    /// The reach of the followers' field: how far from the cell behind the leader, by path, a
    /// follower ascends it rather than the leader's field. Checked with the behaviour: it
    /// must be > 0 (`f64::INFINITY` for no gathering).
    pub fn with_reach(mut self, reach: f64) -> Self {
        self.reach = Some(reach);
        self
    }
}

impl Behaviour for Swarm {
    fn goal(&self) -> Coord {
        self.goal
    }

    fn check(&self, world: &World<'_>) -> Result<(), PlanningError> {
        check_free(world, "goal", self.goal)?;
        check_reach(self.reach)
    }

    fn inputs(&mut self, layer: usize, world: &World<'_>, inputs: &mut Inputs) -> Result<()> {
        if layer == 0 {
            return self.towards.inputs(0, world, inputs);
        }
        inputs.robots_as_minus_one(world)?;
        let (leader, new) = self.leader.keep(world);
        if new {
            self.behind = None;
        }
        let Some(l) = leader else { return Ok(()) };
        let at = world.robots()[l];
        for &cell in world.ascent(0, at, self.ahead).iter().skip(1) {
            inputs.occupy(cell, Occupancy::Obstacle)?;
        }
        let reach = reach_or_default(self.reach, world);
        if reach.is_finite() {
            inputs.reach(world.g() - reach, 0)?;
        }
        inputs.floor(self.behind.unwrap_or(at), world.g())
    }

    fn reached(&self, world: &World<'_>) -> Vec<bool> {
        match self.leader.get() {
            Some(l) if world.robots()[l] == self.goal => world.joined(|c| c == self.goal),
            _ => vec![false; world.robots().len()],
        }
    }

    fn layers(&self) -> Option<&dyn Layers> {
        Some(&self.leader)
    }

    fn motion(&mut self) -> Option<&mut dyn Motion> {
        Some(self)
    }
}

impl Motion for Swarm {
    fn moved(&mut self, robot: usize, from: Coord, _to: Coord) {
        if self.leader.is(robot) {
            self.behind = Some(from);
        }
    }
}
