//! Typed errors of the planner.

use cnn_core::{CoreError, RunError};
use cnn_templates::TemplateError;

/// The coordinates of a map cell, `(row, col)`. (Named so as not to clash with
/// `cnn_core::Cell`, the trait of a lattice's cell values.)
pub type Coord = (usize, usize);

/// Why a map or scenario file could not be read. Lines are 1-based.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MapError {
    /// A header line is missing or malformed.
    #[error("line {line}: expected {expected}, found {found:?}")]
    Header {
        /// The line.
        line: usize,
        /// What the header should hold.
        expected: &'static str,
        /// What the line holds.
        found: String,
    },
    /// A map character that is neither passable nor an obstacle.
    #[error("line {line}, column {column}: unknown map character {found:?}")]
    UnknownCharacter {
        /// The line.
        line: usize,
        /// The column (1-based).
        column: usize,
        /// The character.
        found: char,
    },
    /// A map row whose length is not the declared width.
    #[error("line {line}: map row has {found} cells but the width is {expected}")]
    WrongWidth {
        /// The line.
        line: usize,
        /// The declared width.
        expected: usize,
        /// The row's length.
        found: usize,
    },
    /// The file ends before the declared number of rows.
    #[error("line {line}: the map ends after {found} of {expected} rows")]
    Truncated {
        /// The line after the last one read.
        line: usize,
        /// The declared height.
        expected: usize,
        /// The rows present.
        found: usize,
    },
    /// Non-empty lines after the last map row.
    #[error("line {line}: text after the last map row")]
    TrailingText {
        /// The line.
        line: usize,
    },
    /// A map with no cells, or larger than the limit.
    #[error("a map of {rows} × {cols} cells is outside the allowed 1..={limit} cells")]
    Size {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
        /// The largest number of cells accepted.
        limit: usize,
    },
    /// A scenario row made for another map: another file name or another size.
    #[error(
        "scenario row {row} is for {scen_map} ({scen_cols} × {scen_rows}), not for {map} ({cols} × {rows})"
    )]
    OtherMap {
        /// The row (0 for the first after the version line).
        row: usize,
        /// The map the row names.
        scen_map: String,
        /// The height the row names.
        scen_rows: usize,
        /// The width the row names.
        scen_cols: usize,
        /// The map it was checked against.
        map: String,
        /// That map's height.
        rows: usize,
        /// That map's width.
        cols: usize,
    },
    /// A scenario line with the wrong fields.
    #[error("line {line}: {problem}")]
    Scenario {
        /// The line.
        line: usize,
        /// What is wrong.
        problem: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// What kind of failure.
        kind: std::io::ErrorKind,
        /// The system's message.
        message: String,
    },
    /// A marker that must appear exactly once (such as the goal `G`) is missing or repeated.
    #[error("marker {marker:?} appears {count} times; it must appear exactly once")]
    Marker {
        /// The marker.
        marker: char,
        /// How often it appears.
        count: usize,
    },
}

/// The result of the planner's fallible calls: [`PlanningError`] unless another error is
/// named, as `std::io::Result` is to `std::io::Error`.
pub type Result<T, E = PlanningError> = std::result::Result<T, E>;

/// Why a plan or a simulation could not be set up or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanningError {
    /// A map or scenario error.
    #[error(transparent)]
    Map(#[from] MapError),
    /// The engine rejected a configuration.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// A template could not be built.
    #[error(transparent)]
    Template(#[from] TemplateError),
    /// A diffusion run did not settle.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A cell outside the map.
    #[error("{what} {cell:?} is outside the {rows} × {cols} map")]
    OutsideMap {
        /// What the cell is (goal, robot 3, …).
        what: String,
        /// The cell.
        cell: Coord,
        /// Map rows.
        rows: usize,
        /// Map columns.
        cols: usize,
    },
    /// A goal or robot on an obstacle.
    #[error("{what} {cell:?} is on an obstacle")]
    OnObstacle {
        /// What the cell is.
        what: String,
        /// The cell.
        cell: Coord,
    },
    /// Two robots start on the same cell.
    #[error("robots {first} and {second} both start on {cell:?}")]
    SharedStart {
        /// One robot.
        first: usize,
        /// The other.
        second: usize,
        /// The cell.
        cell: Coord,
    },
    /// Two robots have the same goal: no plan can hold both on it.
    #[error("robots {first} and {second} both have the goal {cell:?}; no plan can hold both there")]
    SharedGoal {
        /// One robot.
        first: usize,
        /// The other.
        second: usize,
        /// The cell.
        cell: Coord,
    },
    /// A simulation without robots.
    #[error("the simulation has no robots")]
    NoRobots,
    /// A structure would take more memory than the run's limit allows; it was not built.
    #[error(
        "{what} would take {needed_text}, above the memory limit of {limit}: raise the limit, or ask for less",
        needed_text = cnn_core::show_bytes(*needed)
    )]
    MemoryLimit {
        /// What would take the memory (for example "1000 goal fields of 256 × 256 cells").
        what: String,
        /// The bytes it would take.
        needed: u64,
        /// The limit.
        limit: cnn_core::MemoryLimit,
    },
    /// The goal cannot be reached from the robot's cell.
    #[error("the goal {goal:?} cannot be reached from {from:?}")]
    Unreachable {
        /// Where the robot is.
        from: Coord,
        /// The goal.
        goal: Coord,
    },
    /// ε violates the paper's constraint (16), `ε · dist_ij ≪ a`.
    #[error(
        "epsilon {epsilon} breaks constraint (16): epsilon × the largest slot distance {max_dist} must stay below the smallest step cost {min_step}"
    )]
    Epsilon {
        /// The scaling factor.
        epsilon: f64,
        /// The largest leader-to-slot distance.
        max_dist: f64,
        /// The smallest step cost a.
        min_step: f64,
    },
    /// A setting out of its range.
    #[error("{what} = {value} is invalid: {why}")]
    Setting {
        /// The setting.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        why: &'static str,
    },
    /// A count setting out of its range.
    #[error("{what} = {value} is invalid: {why}")]
    Count {
        /// The setting.
        what: &'static str,
        /// Its value.
        value: usize,
        /// The rule it breaks.
        why: &'static str,
    },
    /// Two cells of a path that should be neighbours are not.
    #[error("{what} {to:?} is not next to the cell before it, {from:?}")]
    NotAdjacent {
        /// Which cell.
        what: String,
        /// The cell before.
        from: Coord,
        /// The cell.
        to: Coord,
    },
    /// A formation that cannot be laid out.
    #[error("bad formation: {why}")]
    Formation {
        /// What is wrong.
        why: String,
    },
    /// Fewer cells than robots to place.
    #[error("cannot place {wanted} robots: only {available} {what}")]
    TooFewCells {
        /// How many robots.
        wanted: usize,
        /// How many cells could take one.
        available: usize,
        /// Which cells.
        what: &'static str,
    },
    /// A robot index that does not exist.
    #[error("robot {index} does not exist; there are {robots}")]
    NoSuchRobot {
        /// The index.
        index: usize,
        /// How many robots there are.
        robots: usize,
    },
}
