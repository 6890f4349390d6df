//! Moving in formation (the paper's §5, eqs. 15–16), with slots that adapt to the map.

use super::common::{Leader, check_free, check_reach, reach_or_default, walled_off};
use super::{Behaviour, CommonGoal, Extras, Layers, Motion};
use crate::Result;
use crate::error::{Coord, PlanningError};
use crate::formation::{Formation, assignment_error, check_epsilon};
use crate::inputs::Inputs;
use crate::report::{Ending, FollowerFate, FormationReport, Regrouping, SlotProblem, SlotReport};
use crate::world::World;
use std::collections::HashSet;

/// The breaks in `missing` (index 0 is tick 1) after the first tick at 0.
fn regroupings(missing: &[usize]) -> Vec<Regrouping> {
    let mut out = Vec::new();
    let Some(first) = missing.iter().position(|&m| m == 0) else {
        return out;
    };
    let mut open: Option<usize> = None;
    for (k, &m) in missing.iter().enumerate().skip(first) {
        let tick = k + 1;
        match (m == 0, open) {
            (false, None) => open = Some(tick),
            (true, Some(broke)) => {
                out.push(Regrouping {
                    broke,
                    formed: Some(tick),
                });
                open = None;
            }
            _ => {}
        }
    }
    if let Some(broke) = open {
        out.push(Regrouping {
            broke,
            formed: None,
        });
    }
    out
}

/// The leader (the robot with the shortest path) heads for the goal on the field of eqs. 8–10
/// (layer 0); the followers ascend a second field (layer 1):
///
/// - v = G − ε·dist_ij on the slot set S around the leader, dist_ij the slot's distance from
///   the leader in the formation (eq. 15), with ε·dist ≪ a (constraint 16, checked);
/// - u = 1 free, 0 obstacle or robot (eq. 14).
///
/// Slots that fall off the map, on an obstacle, out of the goal's reach or out of the leader's
/// sight are moved to the nearest cell that can hold them (the robots change their
/// configuration where the formation cannot be kept, fig. 7c), or dropped if none within
/// 16 cells (and two beyond the formation's extent) can;
/// the report says which, per slot, and what became of every follower. Placing the slots is
/// the one thing here that is not a field: a look along lines of sight and a scan of the
/// cells around each slot, which grows with the formation, not with the map.
///
/// **Gathering.** A follower farther than the *reach* from every slot (by path, through free
/// cells that hold no robot) ascends the leader's field instead, towards the goal, until it
/// comes within reach ([`Inputs::reach`]): the formation's field is read only near the
/// formation. That is what makes a tick cheap on a large map: the slots move with the leader
/// every tick, and their field is solved each tick only down to the reach, not out to the
/// farthest follower. Within the reach the field is eq. 15's, exact. The default reach is
/// 32 steps (of the smallest cost) from the lowest slot's floor; [`InFormation::with_reach`] sets it, and
/// `f64::INFINITY` turns gathering off (the paper's rule everywhere, and a solve out to the
/// farthest follower every tick while the leader moves).
///
/// # Cost of a tick
/// The leader's field (eqs. 8–10) is repaired where robots moved: about the robots' moves.
/// The followers' field is solved from its slots down to the reach while the leader moves or
/// robots move: the cells within the reach of the formation, O(reach²) on open ground,
/// independent of the map's size; a tick where nothing moves costs nothing. Placing the slots
/// costs O(F · (extent + 2)²) for F followers. So a tick grows with the team and the reach,
/// not with the map.
#[derive(Debug, Clone, PartialEq)]
pub struct InFormation {
    goal: Coord,
    formation: Formation,
    epsilon: f64,
    reach: Option<f64>,
    leader: Leader,
    heading: (isize, isize),
    slots: Vec<SlotReport>,
    dists: Vec<f64>,
    /// The leader's cell, its heading and the number of followers the slots were placed for.
    placed_for: Option<(Coord, (isize, isize), usize)>,
    /// Per tick: how many slots that could be held were not (see [`FormationReport::missing`]).
    missing: Vec<usize>,
}

impl InFormation {
    /// A team moving to `goal` in `formation`, with ε = `epsilon` in eq. 15.
    pub fn new(goal: Coord, formation: Formation, epsilon: f64) -> Self {
        InFormation {
            goal,
            formation,
            epsilon,
            reach: None,
            leader: Leader::default(),
            heading: (-1, 0),
            slots: Vec::new(),
            dists: Vec::new(),
            placed_for: None,
            missing: Vec::new(),
        }
    }

    /// The reach of the formation's field: how far from the slots, by path, a follower ascends
    /// it rather than the leader's field (see the type's notes). Checked with the behaviour:
    /// it must be > 0 (`f64::INFINITY` for no gathering).
    pub fn with_reach(mut self, reach: f64) -> Self {
        self.reach = Some(reach);
        self
    }

    fn followers(&self, world: &World<'_>) -> Vec<usize> {
        (0..world.robots().len())
            .filter(|&i| !self.leader.is(i) && world.working(i))
            .collect()
    }

    /// Places the slots around the leader at `at`, unless they stand already for the same
    /// leader cell, heading and team (the map and the goal's field, which say where a slot can
    /// go, change only when a robot stops working, and that changes the team).
    fn place(&mut self, world: &World<'_>, at: Coord) {
        let count = self.followers(world).len();
        let key = (at, self.heading, count);
        if self.placed_for == Some(key) {
            return;
        }
        self.placed_for = Some(key);
        let ideal = self.formation.ideal_slots(at, self.heading, count);
        let map = world.map();
        let extent = ideal
            .iter()
            .map(|&((i, j), _)| (i - at.0 as isize).abs().max((j - at.1 as isize).abs()))
            .max()
            .unwrap_or(0);
        let mut taken: HashSet<Coord> = HashSet::with_capacity(ideal.len() + 1);
        taken.insert(at);
        // A slot that cannot stay on its cell moves at most this far (Chebyshev).
        let search = (extent + 2).min(SLOT_SEARCH);
        // Lines of sight from the leader, each looked along once: 0 not yet, 1 seen, 2 hidden,
        // over the cells of the map a slot may be given (at most the map, whatever the
        // formation's extent).
        let window = extent + search;
        let (top, left) = (
            (at.0 as isize - window).max(0) as usize,
            (at.1 as isize - window).max(0) as usize,
        );
        let bottom = (at.0 as isize + window + 1).min(map.rows() as isize) as usize;
        let right = (at.1 as isize + window + 1).min(map.cols() as isize) as usize;
        let side = right - left;
        let sight: Vec<std::cell::Cell<u8>> = vec![std::cell::Cell::new(0); (bottom - top) * side];
        let seen = |cell: Coord| {
            let Some(memo) = (cell.0 >= top && cell.1 >= left && cell.1 < right)
                .then(|| sight.get((cell.0 - top) * side + cell.1 - left))
                .flatten()
            else {
                return in_sight(world, at, cell);
            };
            if memo.get() == 0 {
                memo.set(if in_sight(world, at, cell) { 1 } else { 2 });
            }
            memo.get() == 1
        };
        // How far a cell lies ahead of the leader: of two cells equally near a slot's ideal
        // one, the slot takes the one farther behind, on the side the followers come from (a
        // slot ahead of a line abreast that spans a corridor is out of their way).
        let heading = self.heading;
        let ahead = |(i, j): (isize, isize)| {
            (i - at.0 as isize) * heading.0 + (j - at.1 as isize) * heading.1
        };
        let problem = |(i, j): (isize, isize)| -> Option<SlotProblem> {
            if i < 0 || j < 0 || i as usize >= map.rows() || j as usize >= map.cols() {
                return Some(SlotProblem::OffMap);
            }
            let cell = (i as usize, j as usize);
            if !map.is_free(cell) {
                Some(SlotProblem::Obstacle)
            } else if world.path_length(0, cell).is_none() {
                Some(SlotProblem::Unreachable)
            } else if !seen(cell) {
                Some(SlotProblem::Hidden)
            } else {
                None
            }
        };
        self.slots.clear();
        self.dists.clear();
        for (pos, dist) in ideal {
            let why = problem(pos);
            let cell = match why {
                None => Some((pos.0 as usize, pos.1 as usize)).filter(|c| !taken.contains(c)),
                Some(_) => None,
            };
            let cell = cell.or_else(|| {
                nearest(pos, search, ahead, |(i, j)| {
                    i >= 0
                        && j >= 0
                        && problem((i, j)).is_none()
                        && !taken.contains(&(i as usize, j as usize))
                })
            });
            if let Some(c) = cell {
                taken.insert(c);
            }
            self.slots.push(SlotReport {
                ideal: pos,
                cell,
                problem: why,
                robot: None,
            });
            self.dists.push(dist);
        }
    }

    /// Who holds which slot now.
    fn occupants(&self, world: &World<'_>) -> Vec<Option<usize>> {
        self.slots
            .iter()
            .map(|s| {
                s.cell
                    .and_then(|c| world.robot_at(c))
                    .filter(|&r| !self.leader.is(r) && world.working(r))
            })
            .collect()
    }
}

/// How far, at most, a slot that cannot stay on its cell moves (in cells, Chebyshev): within
/// two cells beyond the formation's extent, and never more than this.
const SLOT_SEARCH: isize = 16;

/// Whether a straight line from `a` to `b` (Bresenham's) crosses only free cells.
fn in_sight(world: &World<'_>, a: Coord, b: Coord) -> bool {
    let map = world.map();
    let (mut x, mut y) = (a.1 as isize, a.0 as isize);
    let (x1, y1) = (b.1 as isize, b.0 as isize);
    let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
    let (sx, sy) = ((x1 - x).signum(), (y1 - y).signum());
    let mut err = dx + dy;
    loop {
        if !map.is_free((y as usize, x as usize)) {
            return false;
        }
        if (x, y) == (x1, y1) {
            return true;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// The cell nearest to `centre` (Euclidean) within Chebyshev distance `radius` for which `ok`
/// holds; of cells equally near, the one with the smallest `ahead`, then by row and column.
fn nearest(
    centre: (isize, isize),
    radius: isize,
    ahead: impl Fn((isize, isize)) -> isize,
    ok: impl Fn((isize, isize)) -> bool,
) -> Option<Coord> {
    let mut best: Option<((isize, isize), isize)> = None;
    for r in 1..=radius {
        // Nothing in ring r or beyond is nearer than r.
        if best.is_some_and(|(_, d2)| d2 < r * r) {
            break;
        }
        for di in -r..=r {
            for dj in -r..=r {
                if di.abs() != r && dj.abs() != r {
                    continue;
                }
                let c = (centre.0 + di, centre.1 + dj);
                let d2 = di * di + dj * dj;
                let better = best.is_none_or(|(b, bd)| (d2, ahead(c), c) < (bd, ahead(b), b));
                if better && ok(c) {
                    best = Some((c, d2));
                }
            }
        }
    }
    best.map(|((i, j), _)| (i as usize, j as usize))
}

impl Behaviour for InFormation {
    fn goal(&self) -> Coord {
        self.goal
    }

    fn check(&self, world: &World<'_>) -> Result<(), PlanningError> {
        check_free(world, "goal", self.goal)?;
        let followers = world.robots().len().saturating_sub(1);
        check_reach(self.reach)?;
        if let Formation::Custom(offsets) = &self.formation {
            if offsets.is_empty() && followers > 0 {
                return Err(PlanningError::Formation {
                    why: format!("a custom formation without offsets for {followers} followers"),
                });
            }
            for (k, o) in offsets.iter().enumerate() {
                if *o == (0, 0) {
                    return Err(PlanningError::Formation {
                        why: format!("custom offset {k} is (0, 0), the leader's own cell"),
                    });
                }
                if offsets[..k].contains(o) {
                    return Err(PlanningError::Formation {
                        why: format!("custom offset {k} {o:?} is repeated"),
                    });
                }
            }
        }
        let max_dist = self
            .formation
            .offsets(followers)
            .iter()
            .map(|&(r, c)| ((r * r + c * c) as f64).sqrt())
            .fold(0.0, f64::max);
        check_epsilon(
            self.epsilon,
            max_dist,
            world.diffusion().distances().min_step(),
        )
    }

    fn inputs(&mut self, layer: usize, world: &World<'_>, inputs: &mut Inputs) -> Result<()> {
        if layer == 0 {
            return CommonGoal::new(self.goal).inputs(0, world, inputs);
        }
        inputs.robots_as_obstacles(world)?;
        let (leader, new) = self.leader.keep(world);
        if new && let Some(l) = leader {
            let at = world.robots()[l];
            if let Some(&next) = world.ascent(0, at, 1).get(1) {
                self.heading = quantise(at, next);
            }
        }
        let Some(l) = leader else {
            self.slots.clear();
            self.placed_for = None;
            return Ok(());
        };
        self.place(world, world.robots()[l]);
        let g = world.g();
        let mut lowest = g;
        for (slot, &d) in self.slots.iter().zip(&self.dists) {
            if let Some(c) = slot.cell {
                let v = g - self.epsilon * d;
                inputs.floor(c, v)?;
                lowest = lowest.min(v);
            }
        }
        let reach = reach_or_default(self.reach, world);
        if reach.is_finite() {
            inputs.reach(lowest - reach, 0)?;
        }
        Ok(())
    }

    fn reached(&self, world: &World<'_>) -> Vec<bool> {
        let n = world.robots().len();
        let Some(l) = self
            .leader
            .get()
            .filter(|&l| world.robots()[l] == self.goal)
        else {
            return vec![false; n];
        };
        let mut out = vec![false; n];
        out[l] = world.working(l);
        for r in self.occupants(world).into_iter().flatten() {
            out[r] = true;
        }
        out
    }

    fn layers(&self) -> Option<&dyn Layers> {
        Some(&self.leader)
    }

    fn motion(&mut self) -> Option<&mut dyn Motion> {
        Some(self)
    }

    fn extras(&self, world: &World<'_>, outcome: Ending) -> Extras {
        let occupants = self.occupants(world);
        let mut slots = self.slots.clone();
        for (s, &r) in slots.iter_mut().zip(&occupants) {
            s.robot = r;
        }
        let free_cells: Vec<Coord> = occupants
            .iter()
            .zip(&slots)
            .filter(|(r, _)| r.is_none())
            .filter_map(|(_, s)| s.cell)
            .collect();
        let free_slot = !free_cells.is_empty();
        let walled = walled_off(world, &free_cells);
        let followers: Vec<(usize, FollowerFate)> = (0..world.robots().len())
            .filter(|&i| !self.leader.is(i))
            .map(|i| {
                let fate = if let Some(k) = occupants.iter().position(|&r| r == Some(i)) {
                    FollowerFate::InSlot { slot: k }
                } else if !world.working(i) {
                    FollowerFate::Failed
                } else if world.path_length(0, world.robots()[i]).is_none() {
                    FollowerFate::Unreachable
                } else if !free_slot {
                    FollowerFate::NoSlot
                } else if walled[i] {
                    FollowerFate::WalledOff
                } else if outcome == Ending::TickLimit {
                    FollowerFate::TimedOut
                } else {
                    FollowerFate::Stuck
                };
                (i, fate)
            })
            .collect();
        let at = |c: Coord| (c.0 as isize, c.1 as isize);
        let robots: Vec<_> = self
            .followers(world)
            .into_iter()
            .map(|i| at(world.robots()[i]))
            .collect();
        let cells: Vec<_> = slots.iter().filter_map(|s| s.cell).map(at).collect();
        let time_to_form = match self.missing.iter().rposition(|&m| m > 0) {
            None if !self.missing.is_empty() => Some(1),
            Some(k) if k + 1 < self.missing.len() => Some(k + 2),
            _ => None,
        };
        let mut walled_off = vec![false; world.robots().len()];
        for &(i, fate) in &followers {
            walled_off[i] = fate == FollowerFate::WalledOff;
        }
        Extras {
            walled_off,
            formation_error: self.leader.get().map(|_| assignment_error(&robots, &cells)),
            time_to_form,
            formation: Some(FormationReport {
                slots,
                followers,
                missing: self.missing.clone(),
                regroupings: regroupings(&self.missing),
            }),
        }
    }

    fn marks(&self) -> Vec<Coord> {
        self.slots.iter().filter_map(|s| s.cell).collect()
    }
}

impl Motion for InFormation {
    fn moved(&mut self, robot: usize, from: Coord, to: Coord) {
        if self.leader.is(robot) {
            self.heading = quantise(from, to);
        }
    }

    fn end_tick(&mut self, world: &World<'_>) {
        let held = self.occupants(world).iter().flatten().count();
        let placed = self.slots.iter().filter(|s| s.cell.is_some()).count();
        let followers = self.followers(world).len();
        self.missing
            .push(placed.min(followers).saturating_sub(held));
    }
}

/// The unit direction of the move `from → to`, quantised to the four axes (a diagonal move
/// counts as vertical).
fn quantise(from: Coord, to: Coord) -> (isize, isize) {
    let dr = (to.0 as isize - from.0 as isize).signum();
    let dc = (to.1 as isize - from.1 as isize).signum();
    if dr != 0 { (dr, 0) } else { (0, dc) }
}

#[cfg(test)]
mod tests {
    use super::regroupings;
    use crate::report::Regrouping;

    #[test]
    fn breaks_count_only_after_the_formation_first_stood() {
        let r = |broke, formed| Regrouping { broke, formed };
        assert_eq!(regroupings(&[]), vec![]);
        assert_eq!(regroupings(&[3, 2, 1]), vec![]);
        // Tick 3 stands first; it breaks at tick 4, stands at 6, breaks at 8 for good.
        let missing = [2, 1, 0, 1, 2, 0, 0, 1, 1];
        assert_eq!(regroupings(&missing), vec![r(4, Some(6)), r(8, None)]);
        assert_eq!(regroupings(&missing)[0].ticks(), Some(2));
        assert_eq!(regroupings(&missing)[1].ticks(), None);
    }
}
