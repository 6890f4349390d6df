#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used)]

mod behaviour;
mod error;
mod field;
mod formation;
mod inputs;
mod layer;
mod map;
pub mod mapf;
mod random;
mod report;
mod sim;
#[cfg(feature = "proptest")]
pub mod strategy;
mod trajectory;
mod world;

pub use behaviour::{
    Behaviour, CommonGoal, Extras, GoalMotion, InFormation, Layers, Motion, Surround, Swarm,
};
pub use error::{Coord, MapError, PlanningError, Result};
pub use field::{
    ContinualField, Diagonals, Diffusion, Field, FieldMode, GoalDistances, GoalFields, dilate,
};
pub use formation::{Formation, assignment_error, check_epsilon};
pub use inputs::{Inputs, Occupancy};
pub use layer::{LayerUpdate, Reach};
pub use map::{
    AsciiMap, GridMap, MAX_CELLS, MapOrigin, ScenarioRow, check_scenario_map, parse_scenarios,
    read_scenarios,
};
pub use report::{
    Ending, FollowerFate, FormationReport, Regrouping, RobotReport, RunReport, SlotProblem,
    SlotReport,
};
pub use sim::{SimConfig, Simulator, TickStats, count_collisions};
pub use trajectory::{random_starts, scenario_starts, write_trajectories};
pub use world::World;
