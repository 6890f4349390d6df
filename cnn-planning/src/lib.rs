//! The multi-robot planner of "Coordinating the motion of mobile robots using Cellular Neural
//! Network", expressed as template and input configurations of `cnn-core`.
//!
//! Work in progress: the behaviours land with the planning issue. Until then the diffusion
//! field of paper.md §3 can be built directly on `cnn-core`, as `examples/diffuse.rs` shows.
#![deny(missing_docs)]
#![forbid(unsafe_code)]
