//! Cellular Neural Networks and cellular automata, and the multi-robot motion planner of
//! "Coordinating the motion of mobile robots using Cellular Neural Network" built on them.
//!
//! This facade re-exports the workspace's crates:
//!
//! - `cnn-core`, at the root (`cnn::Network`, `cnn::Ordered`, ...): lattices,
//!   neighbourhoods, boundaries, templates, continuous and discrete stepping, schedules and
//!   run control.
//! - [`templates`] (`cnn-templates`): template data, such as the paper's distance weights.
//! - [`planning`] (`cnn-planning`): the paper's robot behaviours as CNN configurations.
//! - [`render`]: pictures and animations of maps, fields and runs (PNG and GIF).
//! - [`life`]: RLE patterns on bounded grids, stepped as Golly steps them.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub use cnn_core::*;
pub use cnn_planning as planning;
pub use cnn_templates as templates;

pub mod life;
pub mod paper;
#[cfg(feature = "png")]
pub mod render;

#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
