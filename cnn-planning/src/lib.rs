#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used)]

mod behaviour;
mod error;
mod field;
mod formation;
mod layer;
mod map;
pub mod mapf;
mod random;
mod sim;
#[cfg(feature = "proptest")]
pub mod strategy;
mod trajectory;

pub use behaviour::{
    Behaviour, CommonGoal, FollowerFate, FormationReport, GoalMotion, InFormation, Inputs,
    Occupancy, Reach, Regrouping, SlotProblem, SlotReport, Surround, Swarm, World,
};
pub use error::{Coord, MapError, PlanningError};
pub use field::{
    ContinualField, Diagonals, Diffusion, Field, FieldMode, GoalDistances, GoalFields, dilate,
};
pub use formation::{Formation, assignment_error, check_epsilon};
pub use layer::LayerUpdate;
pub use map::{
    AsciiMap, GridMap, MAX_CELLS, MapOrigin, ScenarioRow, check_scenario_map, parse_scenarios,
    read_scenarios,
};
pub use sim::{Outcome, RobotReport, RunReport, SimConfig, Simulator, TickStats, count_collisions};
pub use trajectory::{random_starts, scenario_starts, write_trajectories};
