#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used)]

mod distance;
mod error;

pub use distance::{CellSize, DistanceTemplate, Metric};
pub use error::TemplateError;
