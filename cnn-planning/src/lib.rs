#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used)]

mod error;
mod field;
mod formation;
mod map;
mod sim;

pub use error::{Cell, MapError, PlanningError};
pub use field::{ContinualField, Diagonals, Diffusion, Field, FieldMode, GoalFields, dilate};
pub use formation::{Formation, assignment_error, check_epsilon};
pub use map::{AsciiMap, GridMap, MAX_CELLS, ScenarioRow, parse_scenarios};
pub use sim::{
    Behaviour, Fields, GoalMotion, RobotReport, RunReport, SimConfig, Simulator, count_collisions,
};
