//! A local rule given by a closure.

use super::local::LocalRule;
use crate::cell::Cell;
use crate::neighbourhood::Offsets;
use crate::window::Window;

/// A local rule given by a closure: the general finite-state automaton.
///
/// ```
/// use cnn_core::{FnRule, Moore};
/// // Conway's Life on booleans; tap 4 of the 3×3 Moore neighbourhood is the centre.
/// let life = FnRule::new(Moore(1).offsets(2)?, |alive: bool, w: &cnn_core::Window<'_, bool>| {
///     let n = w.iter().filter(|&b| b).count() - usize::from(alive);
///     n == 3 || (alive && n == 2)
/// });
/// # Ok::<(), cnn_core::CoreError>(())
/// ```
#[derive(Clone)]
pub struct FnRule<F> {
    offsets: Offsets,
    f: F,
}

impl<F> FnRule<F> {
    /// A rule that reads `offsets` (a neighbourhood laid out on its axes, as
    /// `Moore(1).offsets(2)?`).
    pub fn new(offsets: Offsets, f: F) -> Self {
        FnRule { offsets, f }
    }
}

impl<F> std::fmt::Debug for FnRule<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FnRule")
            .field("offsets", &self.offsets)
            .finish_non_exhaustive()
    }
}

impl<T: Cell, F: Fn(T, &Window<'_, T>) -> T + Sync> LocalRule<T> for FnRule<F> {
    fn neighbourhood(&self) -> &Offsets {
        &self.offsets
    }
    fn next(&self, current: T, window: &Window<'_, T>) -> T {
        (self.f)(current, window)
    }
    fn source_is_identity(&self) -> bool {
        true
    }
}
