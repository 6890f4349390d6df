//! What a run produced: why it ended, what became of each robot, and a formation's slots
//! and followers.

use crate::error::Coord;

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Ending {
    /// It has not ended: the report was asked for between ticks.
    Running,
    /// Nothing moves any more and nothing will: no robot moved in the last tick, no field
    /// changed, and the behaviour is at rest.
    Settled,
    /// It reached [`SimConfig::max_ticks`](crate::SimConfig::max_ticks) while robots still moved.
    TickLimit,
    /// The observer of [`Simulator::run_with`](crate::Simulator::run_with) stopped it.
    Stopped,
    /// One more tick would have passed [`SimConfig::memory`](crate::SimConfig::memory) (robots still moved).
    MemoryLimit,
}

/// What happened to one robot in a run.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotReport {
    /// The length of its path: the sum of its moves' distances.
    pub path_length: f64,
    /// How many moves it made.
    pub moves: usize,
    /// Whether it reached what its behaviour asks of it ([`Behaviour::reached`](crate::Behaviour::reached)).
    pub reached: bool,
    /// Whether it stopped working during the run.
    pub failed: bool,
    /// Whether the goal could not be reached from its start (its
    /// behaviour's goal layer, [`Layers::goal_layer`](crate::Layers::goal_layer), read 0 there
    /// at tick 0), so it never set off towards it.
    pub unreachable: bool,
    /// Whether, at the end, it has not reached its aim and cannot: the other robots wall off
    /// every free cell of it (for behaviours whose robots are obstacles to each other, eqs.
    /// 12 and 14: the surrounded goal's N_r, a formation's free slots).
    pub walled_off: bool,
    /// Whether, in the last tick, it was beyond the reach of its field ([`crate::Inputs::reach`])
    /// and ascended the fallback field: a robot that has not reached its aim and is not walled
    /// off may find its way with a larger reach.
    pub beyond_reach: bool,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct RunReport {
    /// Ticks taken.
    pub steps: usize,
    /// Why the run ended.
    pub outcome: Ending,
    /// Per robot.
    pub robots: Vec<RobotReport>,
    /// Ticks at which two robots shared a cell, counted per pair (must be 0), recomputed from
    /// the trajectories.
    pub vertex_collisions: usize,
    /// Moves in which two robots swapped cells, counted per pair (must be 0).
    pub swap_collisions: usize,
    /// The leader, for behaviours that have one.
    pub leader: Option<usize>,
    /// For formations: the total distance between the working followers and the slots under
    /// the best assignment, at the end (`None` without a leader).
    pub formation_error: Option<f64>,
    /// For formations: the first tick from which every follower stood on a slot (or every slot
    /// held a follower) to the end.
    pub time_to_form: Option<usize>,
    /// For formations: every slot's fate and every follower's.
    pub formation: Option<FormationReport>,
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

    /// Whether the run ended because nothing moves any more.
    pub fn settled(&self) -> bool {
        self.outcome == Ending::Settled
    }
}

/// Why a slot of the formation could not stay where the formation puts it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SlotProblem {
    /// The slot falls outside the map.
    OffMap,
    /// The slot falls on an obstacle.
    Obstacle,
    /// The slot is free but the goal cannot be reached from it.
    Unreachable,
    /// The slot is free, but a wall stands between it and the leader (no straight line of
    /// free cells): a robot there would not be with the team.
    Hidden,
}

/// Where one slot of the formation is, and why it moved.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotReport {
    /// Where the formation puts it, relative to the map (it may lie outside).
    pub ideal: (isize, isize),
    /// The cell it was given: the ideal one, the nearest cell that can hold it, or `None`
    /// when no cell near enough could (the slot is dropped).
    pub cell: Option<Coord>,
    /// Why it is not on its ideal cell.
    pub problem: Option<SlotProblem>,
    /// The follower on it, if any.
    pub robot: Option<usize>,
}

/// What became of one follower at the end of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FollowerFate {
    /// On slot `slot` (an index into [`FormationReport::slots`]).
    InSlot {
        /// The slot.
        slot: usize,
    },
    /// It stopped working.
    Failed,
    /// The goal cannot be reached from where it is.
    Unreachable,
    /// Every slot that could be placed is held by another follower.
    NoSlot,
    /// A slot is free, but the other robots wall it off: every way there passes through
    /// cells that robots hold, and robots are obstacles in the followers' field (eq. 14). A
    /// line abreast as wide as a corridor, for one, seals it for the followers on the wrong
    /// side.
    WalledOff,
    /// A slot is free, but the run ended at its tick limit before the robot got there.
    TimedOut,
    /// A slot is free, but the robot is stuck: no neighbour is better (other robots block the
    /// way).
    Stuck,
}

/// The formation at the end of a run: every slot's fate and every follower's, and how the
/// formation held over time.
#[derive(Debug, Clone, PartialEq)]
pub struct FormationReport {
    /// The slots, nearest to the leader first.
    pub slots: Vec<SlotReport>,
    /// Every robot but the leader, with its fate.
    pub followers: Vec<(usize, FollowerFate)>,
    /// The formation's error over time: for every tick (index 0 is tick 1), how many of the
    /// slots that could be held were not, after the tick's moves (the placed slots or the
    /// working followers, whichever are fewer, less the followers on a slot). 0 when the
    /// formation stood.
    pub missing: Vec<usize>,
    /// Every time the formation broke after it had first stood (a passage too narrow for it,
    /// a turn), and when it stood again.
    pub regroupings: Vec<Regrouping>,
}

/// One break of a formation that had stood: from the first tick it did not stand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Regrouping {
    /// The first tick at which it did not stand.
    pub broke: usize,
    /// The first tick at which it stood again, `None` if it had not by the end.
    pub formed: Option<usize>,
}

impl Regrouping {
    /// How many ticks it took to form again, `None` if it had not by the end.
    pub fn ticks(&self) -> Option<usize> {
        self.formed.map(|f| f - self.broke)
    }
}
