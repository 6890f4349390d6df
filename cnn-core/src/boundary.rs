//! Boundary conditions: what a template reads beyond the edge of the lattice.

/// The value of the virtual cells just outside the lattice.
///
/// The value a template reads there is the *output* (or input) value: `Fixed(v)` is read as
/// `v` as it is, without passing it through the output function.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Boundary<T> {
    /// Dirichlet: every virtual cell holds this value.
    Fixed(T),
    /// Neumann, zero flux: a virtual cell repeats the nearest edge cell.
    ZeroFlux,
    /// The lattice is a torus: a virtual cell is the cell on the opposite side.
    Periodic,
}

impl<T> Boundary<T> {
    /// Maps a coordinate `q` that may lie outside `0..n` to the lattice coordinate it reads,
    /// or `None` when it reads the fixed value.
    #[inline]
    pub(crate) fn resolve(&self, q: isize, n: usize) -> Option<usize> {
        let n_i = n as isize;
        if (0..n_i).contains(&q) {
            return Some(q as usize);
        }
        match self {
            Boundary::Fixed(_) => None,
            Boundary::ZeroFlux => Some(q.clamp(0, n_i - 1) as usize),
            Boundary::Periodic => Some(q.rem_euclid(n_i) as usize),
        }
    }
}

/// The boundaries of a CNN: one for the state/output (read by the feedback template A) and
/// one for the input (read by the control template B). They may differ, as in the classic
/// DILATION template, whose input boundary is `Fixed(-1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boundaries<T> {
    /// Read by feedback templates.
    pub state: Boundary<T>,
    /// Read by control templates.
    pub input: Boundary<T>,
}

impl<T: Copy> Boundaries<T> {
    /// The same boundary for the state and the input.
    pub const fn both(boundary: Boundary<T>) -> Self {
        Boundaries {
            state: boundary,
            input: boundary,
        }
    }
}

impl<T: crate::Cell> Boundary<T> {
    /// Checks that a fixed boundary value is finite.
    ///
    /// # Errors
    /// [`crate::CoreError::NonFiniteSetting`] naming the value.
    pub fn check(&self) -> Result<(), crate::CoreError> {
        match self {
            Boundary::Fixed(v) if !v.is_finite() => Err(crate::CoreError::NonFiniteSetting {
                what: "fixed boundary value",
                value: v.to_f64(),
            }),
            _ => Ok(()),
        }
    }
}
