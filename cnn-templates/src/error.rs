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
    /// The engine rejected the template.
    #[error(transparent)]
    Core(#[from] CoreError),
}
