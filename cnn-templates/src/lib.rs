#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used)]

mod distance;
mod error;
mod library;
mod tem;

pub use distance::{CellSize, DistanceTemplate, Metric};
pub use error::TemplateError;
pub use library::{Initial, LIBRARY, Outcome, Recipe, RunOptions};
pub use tem::{Block, Entry, LinearLayer, Setting, TemError, TemFile, network, parse_boundary};
