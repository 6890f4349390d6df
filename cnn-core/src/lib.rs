#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used)]

mod bits;
mod boundary;
mod cell;
mod correlate;
mod error;
mod execution;
mod grid;
mod index;
mod kernel;
mod memory;
mod neighbourhood;
mod network;
mod nonlinear;
mod ordered;
mod output;
mod rule;
mod run;
mod schedule;
mod semiring;
#[cfg(all(test, feature = "simd"))]
mod simd_twin;
#[cfg(feature = "proptest")]
pub mod strategy;
mod template;
pub mod verify;
mod window;

pub use bits::{BitElementary, BitGenerations, BitGrid, BitLife, pack_bits};
pub use boundary::{Boundaries, Boundary};
pub use cell::{Cell, Real};
pub use correlate::{bias_map, correlate};
pub use error::CoreError;
pub use execution::Execution;
pub use index::CellIndex;
pub use memory::{MemoryBudget, MemoryExceeded, MemoryLimit, ParseMemoryLimitError, show_bytes};
pub use neighbourhood::{Custom, Moore, Neighbourhood, Offsets, VonNeumann};
pub use network::{
    ChuaYang, Continuous, Discrete, Integrator, Network, NetworkBuilder, Uncoupled, Wavefront,
};
pub use nonlinear::{Argument, Interaction, Interpolation, Operand, Piecewise};
pub use ordered::{Ordered, Repair};
pub use output::Output;
pub use rule::{DtCnnRule, FnRule, LocalRule, MaxPlusRule};
pub use run::{Ended, Report, RunError, Stepper, StepperExt, Stop};
pub use schedule::{ActiveSet, Synchronous};
pub use semiring::{MaxPlus, Semiring, SumProduct};
pub use template::{CloningTemplate, GatedTemplate, SpaceVariantTemplate, Template, Weights};
pub use window::{RowWindow, Window};

/// Re-exported so that users name the same ndarray version as the engine.
pub use ndarray;
