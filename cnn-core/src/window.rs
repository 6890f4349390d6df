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

    /// The flat (C-order) lattice index of the cell, for space-variant data.
    #[inline]
    pub fn cell(&self) -> usize {
        self.cell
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

    /// The window of the row's cell `j`.
    #[inline]
    pub fn cell(&self, j: usize) -> Window<'a, T> {
        Window {
            halo: self.halo,
            taps: self.taps,
            centre: self.base + j,
            cell: self.first_cell + j,
        }
    }
}
