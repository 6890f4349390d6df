//! Read-only views of the neighbourhood of a cell, or of a whole row of cells.

/// The neighbourhood of one cell as a local rule sees it.
///
/// Tap `k` is the value the rule's neighbourhood offset `k` points at, boundary applied.
#[derive(Debug, Clone, Copy)]
pub struct Window<'a, T> {
    pub(crate) halo: &'a [T],
    pub(crate) taps: &'a [isize],
    pub(crate) centre: usize,
    pub(crate) cell: usize,
    /// The lattice's shape.
    pub(crate) shape: &'a [usize],
}

impl<'a, T: Copy> Window<'a, T> {
    /// The number of taps.
    #[inline]
    pub fn len(&self) -> usize {
        self.taps.len()
    }

    /// Whether the neighbourhood has no taps (never, for a valid rule).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.taps.is_empty()
    }

    /// The value at tap `k`.
    ///
    /// # Panics
    /// When `k >= self.len()`.
    #[inline]
    pub fn get(&self, k: usize) -> T {
        self.halo[(self.centre as isize + self.taps[k]) as usize]
    }

    /// The values of all taps, in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = T> + '_ {
        self.taps
            .iter()
            .map(|&t| self.halo[(self.centre as isize + t) as usize])
    }

    /// The lattice's shape.
    #[inline]
    pub fn shape(&self) -> &'a [usize] {
        self.shape
    }

    /// The cell's coordinates.
    pub fn index(&self) -> Vec<usize> {
        crate::grid::unravel(self.cell, self.shape)
    }

    /// The flat (C-order) lattice index of the cell: its position in the lattice's
    /// standard-layout buffer. To read a space-variant map by it, [`Window::read`] does the
    /// indexing.
    #[inline]
    pub fn cell(&self) -> usize {
        self.cell
    }

    /// This cell's entry in `map`, a per-cell array of the lattice's shape (a rule's
    /// space-variant weights, say), in any memory layout; `None` when `map`'s shape is not
    /// the lattice's.
    ///
    /// ```
    /// use cnn_core::{Boundary, Execution, FnRule, Moore, Stepper, Synchronous, Window};
    /// use ndarray::{arr2, Array2};
    ///
    /// // Each cell adds its own rate, read from a map of the lattice's shape.
    /// let rate = arr2(&[[1.0, 2.0], [3.0, 4.0]]);
    /// let rule = FnRule::new(Moore(1).offsets(2)?, |x: f64, w: &Window<'_, f64>| {
    ///     x + w.read(&rate.view()).unwrap_or(0.0)
    /// });
    /// let mut sim = Synchronous::new(rule, Array2::zeros((2, 2)), Boundary::Fixed(0.0), Execution::Serial)?;
    /// sim.step();
    /// assert_eq!(sim.state(), rate.view());
    /// # Ok::<(), cnn_core::CoreError>(())
    /// ```
    pub fn read<U: Copy, D: ndarray::Dimension>(
        &self,
        map: &ndarray::ArrayView<'_, U, D>,
    ) -> Option<U> {
        if map.shape() != self.shape {
            return None;
        }
        if let Some(flat) = map.as_slice() {
            return flat.get(self.cell).copied();
        }
        map.view()
            .into_dyn()
            .get(ndarray::IxDyn(&self.index()))
            .copied()
    }
}

/// The neighbourhoods of a whole lattice row, for rules that vectorise over rows.
///
/// `tap(k)[j]` is tap `k` of the row's cell `j`.
#[derive(Debug, Clone, Copy)]
pub struct RowWindow<'a, T> {
    pub(crate) halo: &'a [T],
    pub(crate) taps: &'a [isize],
    pub(crate) base: usize,
    pub(crate) first_cell: usize,
    pub(crate) len: usize,
    /// The lattice's shape.
    pub(crate) shape: &'a [usize],
}

impl<'a, T: Copy> RowWindow<'a, T> {
    /// Tap `k` of every cell of the row, as one contiguous slice.
    ///
    /// # Panics
    /// When `k` is not a tap index.
    #[inline(always)]
    pub fn tap(&self, k: usize) -> &'a [T] {
        let start = (self.base as isize + self.taps[k]) as usize;
        &self.halo[start..start + self.len]
    }

    /// The number of taps.
    #[inline]
    pub fn taps(&self) -> usize {
        self.taps.len()
    }

    /// The number of cells in the row.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the row is empty (never, for a valid lattice).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The flat lattice index of the row's first cell.
    #[inline]
    pub fn first_cell(&self) -> usize {
        self.first_cell
    }

    /// The lattice's shape; the row's cells are the last axis at the coordinates of
    /// `self.cell(0).index()`, and each cell's [`Window`] reads per-cell maps
    /// ([`Window::read`]).
    #[inline]
    pub fn shape(&self) -> &'a [usize] {
        self.shape
    }

    /// The window of the row's cell `j`.
    #[inline]
    pub fn cell(&self, j: usize) -> Window<'a, T> {
        Window {
            halo: self.halo,
            taps: self.taps,
            centre: self.base + j,
            cell: self.first_cell + j,
            shape: self.shape,
        }
    }
}
