//! Typed errors of the template library.

use cnn_core::CoreError;

/// Why a template could not be built or read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TemplateError {
    /// A cell side that is zero, negative or not finite.
    #[error("cell size {width} × {height} is invalid: both sides must be finite and > 0")]
    InvalidCellSize {
        /// The width (along columns).
        width: f64,
        /// The height (along rows).
        height: f64,
    },
    /// No recipe has this name.
    #[error("unknown template {name:?}; known templates: {known}")]
    UnknownTemplate {
        /// The name asked for.
        name: String,
        /// The names there are.
        known: String,
    },
    /// A recipe that starts from a second image (P2 or a marker) was run without one.
    #[error(
        "template {template} needs a second image (P2, or the marker image) for its initial state"
    )]
    MissingSecondImage {
        /// The recipe or program.
        template: String,
    },
    /// A NaN or infinite value.
    #[error("{what} = {value} is not finite")]
    NonFinite {
        /// Which value.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// [`crate::tem::TemFile::program`] on a file that is a sequence of templates (CENTER.tem):
    /// run it with [`crate::tem::TemFile::sequence`].
    #[error(
        "the file is a sequence of {stages} timed template{}, not one program: run it with TemFile::sequence",
        if *stages == 1 { "" } else { "s" }
    )]
    IsSequence {
        /// How many templates the sequence runs.
        stages: usize,
    },
    /// A feature of a template file that cannot run here.
    #[error("not supported: {feature}")]
    Unsupported {
        /// What it is.
        feature: String,
    },
    /// A `.tem` file that reads but says something that cannot be meant: a loop to a label
    /// that is not there, a function line whose count and points disagree, a delayed matrix
    /// before any delay, ...; the message names it.
    #[error("invalid template file: {problem}")]
    InvalidFile {
        /// What is wrong, with the values.
        problem: String,
    },
    /// A `.tem` file that could not be read.
    #[error(transparent)]
    Tem(#[from] TemError),
    /// The engine rejected the template.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// A run did not settle.
    #[error(transparent)]
    Run(#[from] cnn_core::RunError),
    /// A program's run reached its step limit before its stop rule held.
    #[error(
        "{template} did not settle within {} steps ({} time units): {}; a template whose \
         state never settles is run until its output holds (Until::OutputStable, apply \
         --until output:W) or for a set time (Program::run_to, apply --time T), or its \
         state taken where it stopped (RunOptions::partial, apply --max-steps N)",
        report.steps,
        report.time,
        report.unmet(stop)
    )]
    NotSettled {
        /// The program's name ([`crate::Program::with_name`]).
        template: String,
        /// Where the run stopped.
        report: cnn_core::Report,
        /// The rule that did not hold.
        stop: cnn_core::Stop,
    },
    /// An image value outside [−1, 1], where the images of a CNN lie (white −1, black +1):
    /// a lattice of raw values (all 1e6) would otherwise run and come back saturated.
    #[error(
        "{template}: the {image} holds {value} at row {row}, column {col}, outside [-1, 1]; \
         scale it, or clamp it (RunOptions::with_clamp, apply --clamp)"
    )]
    OutOfRange {
        /// The program's name.
        template: String,
        /// Which image: "input" or "second image".
        image: &'static str,
        /// The first such pixel's row.
        row: usize,
        /// Its column.
        col: usize,
        /// Its value.
        value: f64,
    },
    /// A `.tem` file that could not be read from disk, or whose text is not a `.tem` file.
    #[error("{}: {reason}", path.display())]
    TemFile {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
}

/// Why a `.tem` file could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: expected {expected}, found {found:?}")]
pub struct TemError {
    /// The 1-based line.
    pub line: usize,
    /// What the parser expected there.
    pub expected: String,
    /// What it found.
    pub found: String,
}
