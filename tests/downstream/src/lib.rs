//! A crate that depends on `cnn` the way a user's crate does (by its facade, with the
//! `proptest` feature on), so that the convergence kit is tested from outside the workspace's
//! own crates. Its tests are in `tests/convergence.rs`; it has no code of its own.
