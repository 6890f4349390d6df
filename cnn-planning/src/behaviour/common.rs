//! What several behaviours share: the default reach, the leader and its election, the walls
//! between robots and their aims.

use super::Layers;
use crate::error::{Coord, PlanningError};
use crate::world::World;
use ndarray::Array2;

/// The default reach of a field whose sources move, in steps beyond its sources (see
/// [`Inputs::reach`](crate::Inputs::reach)).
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

/// Elects the leader of §4.1 and §5: the working robot with the shortest path in the
/// leader's field, layer 0 (the largest |x|); ties to the lowest index. `None` if no working
/// robot can reach the goal.
fn elect(world: &World<'_>) -> Option<usize> {
    (0..world.robots().len())
        .filter(|&i| world.working(i))
        .filter_map(|i| world.path_length(0, world.robots()[i]).map(|d| (i, d)))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(i, _)| i)
}

/// The leader of a behaviour that follows one (the swarm, the formations): elected by
/// [`elect`], and again when it stops working. Its field is layer 0; every other
/// robot's is layer 1.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Leader(Option<usize>);

impl Leader {
    /// The leader, elected anew when there is none or it stopped working, and whether it is
    /// new.
    pub(crate) fn keep(&mut self, world: &World<'_>) -> (Option<usize>, bool) {
        let new = self.0.is_none_or(|l| !world.working(l));
        if new {
            self.0 = elect(world);
        }
        (self.0, new)
    }

    /// The leader, if there is one.
    pub(crate) fn get(self) -> Option<usize> {
        self.0
    }

    /// Whether `robot` leads.
    pub(crate) fn is(self, robot: usize) -> bool {
        self.0 == Some(robot)
    }
}

impl Layers for Leader {
    fn count(&self) -> usize {
        2
    }

    fn layer_of(&self, robot: usize, _world: &World<'_>) -> Option<usize> {
        Some(if self.is(robot) { 0 } else { 1 })
    }

    fn leader(&self) -> Option<usize> {
        self.0
    }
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
