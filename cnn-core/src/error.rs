//! Typed errors of the engine.

/// Why a lattice, template or simulator could not be built.
///
/// Every variant names the offending values, so that a message alone tells the caller what
/// to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// Two arrays that must cover the same lattice have different shapes.
    #[error("shape mismatch for {what}: the lattice is {expected:?} but {what} is {found:?}")]
    ShapeMismatch {
        /// What was being matched against the lattice (for example "input u").
        what: &'static str,
        /// The lattice shape.
        expected: Vec<usize>,
        /// The shape that was supplied.
        found: Vec<usize>,
    },
    /// An offset, template or array has the wrong number of axes.
    #[error("dimension mismatch for {what}: expected {expected} axes, found {found}")]
    DimensionMismatch {
        /// What was being matched.
        what: &'static str,
        /// The number of axes of the lattice.
        expected: usize,
        /// The number of axes that was supplied.
        found: usize,
    },
    /// A lattice or array has no cells.
    #[error("empty lattice: shape {shape:?} has no cells")]
    EmptyLattice {
        /// The shape with a zero extent.
        shape: Vec<usize>,
    },
    /// The product of the extents does not fit in memory addressing, or a neighbourhood has
    /// more than 2²⁴ offsets.
    #[error("shape {shape:?} is too large")]
    TooLarge {
        /// The shape that overflowed.
        shape: Vec<usize>,
    },
    /// A dense template has an even extent, so it has no centre.
    #[error("template of shape {shape:?} has an even side; every side must be odd (2r+1)")]
    EvenTemplate {
        /// The template shape.
        shape: Vec<usize>,
    },
    /// A template or neighbourhood has no taps at all.
    #[error("template or neighbourhood has no taps")]
    EmptyTemplate,
    /// The number of weights does not match the number of neighbourhood offsets.
    #[error("{found} weights were given for a neighbourhood of {expected} offsets")]
    WeightCount {
        /// The number of offsets.
        expected: usize,
        /// The number of weights.
        found: usize,
    },
    /// A weight is NaN or infinite (other than the semiring's zero, which means "no link").
    #[error("weight {value} of tap {tap} (offset {offset:?}) is not finite")]
    NonFiniteWeight {
        /// Index of the tap.
        tap: usize,
        /// Offset of the tap.
        offset: Vec<isize>,
        /// The weight, as f64.
        value: f64,
    },
    /// A value (bias, input, initial state) is NaN or infinite.
    #[error("{what} holds the non-finite value {value} at cell {cell:?}")]
    NonFiniteValue {
        /// Which array.
        what: &'static str,
        /// Coordinates of the cell.
        cell: Vec<usize>,
        /// The value, as f64.
        value: f64,
    },
    /// A setting that must be a finite number is NaN or infinite: an output gain, a boundary
    /// value, a bias, a time.
    #[error("{what} = {value} must be finite")]
    NonFiniteSetting {
        /// Which setting.
        what: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A neighbourhood does not fit on a periodic axis: it would see a cell twice.
    #[error(
        "neighbourhood of width {width} is wider than the periodic lattice's extent {extent} on axis {axis}"
    )]
    NeighbourhoodTooWide {
        /// The axis.
        axis: usize,
        /// The neighbourhood width on that axis, 2r+1.
        width: usize,
        /// The lattice extent on that axis.
        extent: usize,
    },
    /// A time step that is zero, negative or not finite.
    #[error("time step dt = {dt} must be finite and > 0")]
    InvalidTimeStep {
        /// The rejected step.
        dt: f64,
    },
    /// A tolerance out of its range.
    #[error("{what} = {value} is invalid: it must be {rule}")]
    InvalidTolerance {
        /// Which setting.
        what: &'static str,
        /// The rejected value.
        value: f64,
        /// The range it must lie in ("finite and >= 0", "finite and > 0").
        rule: &'static str,
    },
    /// A piecewise function with bad breakpoints.
    #[error("invalid piecewise function{}: {reason}", point.map_or(String::new(), |p| format!(" at point {p}")))]
    InvalidFunction {
        /// The offending point's index, if one point is to blame.
        point: Option<usize>,
        /// What is wrong, with the values.
        reason: String,
    },
    /// An input index that was never registered.
    #[error("input {index} does not exist; the network has {inputs} inputs")]
    NoSuchInput {
        /// The index asked for.
        index: usize,
        /// How many inputs there are.
        inputs: usize,
    },
    /// A network without layers.
    #[error("a network needs at least one layer; none was added")]
    NoLayers,
    /// A layer index that does not exist.
    #[error("layer {index} does not exist; the network has {layers} layers")]
    NoSuchLayer {
        /// The requested layer.
        index: usize,
        /// How many layers there are.
        layers: usize,
    },
    /// A (max, +) rule that the ordered exact schedule cannot solve, because values could fall.
    #[error("rule is not monotone: {what} = {value}")]
    NotMonotone {
        /// The offending setting.
        what: &'static str,
        /// Its value (NaN when it has none).
        value: f64,
    },
    /// A count setting out of its range.
    #[error("{what} = {value} is invalid: it must be {rule}")]
    InvalidCount {
        /// Which setting.
        what: &'static str,
        /// The rejected value.
        value: usize,
        /// The range it must lie in.
        rule: &'static str,
    },
    /// A boundary that a schedule cannot run with.
    #[error("boundary {boundary} is not supported here: {reason}")]
    UnsupportedBoundary {
        /// The boundary given.
        boundary: String,
        /// What the schedule supports.
        reason: &'static str,
    },
    /// A simulator that does not cover this network or rule.
    #[error("{what} cannot run this: {reason}")]
    Unsupported {
        /// The simulator.
        what: &'static str,
        /// What it needs.
        reason: &'static str,
    },
    /// A cell value that is not a state of the rule (a 2 on a Life board).
    #[error("cell {cell:?} is {value}, which is not a state of the rule: it must be {rule}")]
    InvalidState {
        /// The first such cell's coordinates.
        cell: Vec<usize>,
        /// Its value.
        value: f64,
        /// The states the rule has ("0 or 1", "0 to 2").
        rule: String,
    },
    /// A cell index outside the lattice.
    #[error("cell {cell:?} is outside the lattice of shape {shape:?}")]
    OutOfBounds {
        /// The requested coordinates.
        cell: Vec<usize>,
        /// The lattice shape.
        shape: Vec<usize>,
    },
}
