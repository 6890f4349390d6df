//! What the solve's queue holds, and the kinds of run it makes.

use crate::cell::Real;
use std::cmp::Ordering;

/// Queue runs: a full solve, a repair that records the cells it expands, a bounded solve that
/// records the cells it writes and stops once its settle set is done, and a query that stops
/// there too but records nothing.
pub(super) const FULL: u8 = 0;
pub(super) const TRACK: u8 = 1;
pub(super) const BOUNDED: u8 = 2;
pub(super) const QUERY: u8 = 3;

/// A heap entry ordered by value, largest first.
#[derive(Debug, Clone, Copy)]
pub(super) struct Entry<T>(pub(super) T, pub(super) u32);

impl<T: Real> PartialEq for Entry<T> {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl<T: Real> Eq for Entry<T> {}
impl<T: Real> PartialOrd for Entry<T> {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl<T: Real> Ord for Entry<T> {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0
            .partial_cmp(&o.0)
            .unwrap_or(Ordering::Equal)
            .then(o.1.cmp(&self.1))
    }
}
