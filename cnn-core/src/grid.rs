//! Lattice geometry and the padded ("halo") buffers that make boundary handling free in the
//! hot loops.
//!
//! A halo buffer is the lattice grown by `r_a` virtual cells on both sides of every axis a.
//! The boundary condition is applied once, when the ghost cells are filled, so a correlation
//! reads every neighbour at a fixed linear offset with no bounds checks or branches.

use crate::boundary::Boundary;
use crate::error::CoreError;
use crate::execution::Execution;
use crate::neighbourhood::Offsets;
#[cfg(feature = "rayon")]
use rayon::prelude::*;

/// Checks that a shape is non-empty and addressable, and returns its number of cells.
pub(crate) fn cell_count(shape: &[usize]) -> Result<usize, CoreError> {
    if shape.is_empty() || shape.contains(&0) {
        return Err(CoreError::EmptyLattice {
            shape: shape.to_vec(),
        });
    }
    shape
        .iter()
        .try_fold(1usize, |acc, &n| acc.checked_mul(n))
        .filter(|&n| isize::try_from(n).is_ok())
        .ok_or_else(|| CoreError::TooLarge {
            shape: shape.to_vec(),
        })
}

/// `data` viewed as a lattice of shape `shape` (with its strides, if it carries them).
///
/// Only for buffers the engine allocated for exactly that shape and never resizes: a state
/// and its shape are set together at construction, and every view of one goes through here.
/// ndarray has no infallible constructor for a view of a slice, so this is the one place
/// where that invariant is asserted rather than returned as an error.
pub(crate) fn view_of<'a, T, D: ndarray::Dimension>(
    shape: impl Into<ndarray::StrideShape<D>>,
    data: &'a [T],
) -> ndarray::ArrayView<'a, T, D> {
    ndarray::ArrayView::from_shape(shape, data)
        .unwrap_or_else(|e| unreachable!("a state buffer sized for its shape: {e}"))
}

/// The coordinates of flat C-order index `flat` in a lattice of shape `shape`.
pub(crate) fn unravel(mut flat: usize, shape: &[usize]) -> Vec<usize> {
    let mut out = vec![0; shape.len()];
    for (o, &n) in out.iter_mut().zip(shape).rev() {
        *o = flat % n.max(1);
        flat /= n.max(1);
    }
    out
}

/// The C-order position of the cell at coordinates `index` in a lattice of shape `shape`.
///
/// # Errors
/// [`CoreError::DimensionMismatch`] when `index` has the wrong number of coordinates, or
/// [`CoreError::OutOfBounds`] naming the coordinates when one is outside the shape.
pub(crate) fn ravel(index: &[usize], shape: &[usize]) -> Result<usize, CoreError> {
    if index.len() != shape.len() {
        return Err(CoreError::DimensionMismatch {
            what: "cell index",
            expected: shape.len(),
            found: index.len(),
        });
    }
    if index.iter().zip(shape).any(|(&i, &n)| i >= n) {
        return Err(CoreError::OutOfBounds {
            cell: index.to_vec(),
            shape: shape.to_vec(),
        });
    }
    Ok(index
        .iter()
        .zip(shape)
        .fold(0, |flat, (&i, &n)| flat * n + i))
}

/// C-order strides of a shape.
fn strides(shape: &[usize]) -> Vec<usize> {
    let mut s = vec![1; shape.len()];
    for a in (0..shape.len().saturating_sub(1)).rev() {
        s[a] = s[a + 1] * shape[a + 1];
    }
    s
}

/// Division by a divisor fixed at construction, by one multiplication (D. Lemire, O. Kaser
/// and N. Kurz, "Faster remainder by direct computation", 2019): exact for numerators below
/// 2³², with a plain division above.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct FastDiv {
    d: u64,
    m: u64,
}

impl FastDiv {
    pub fn new(d: usize) -> Self {
        let d = d.max(1) as u64;
        FastDiv {
            d,
            m: if d > 1 && d < 1 << 32 {
                u64::MAX / d + 1
            } else {
                0
            },
        }
    }

    /// `(n / d, n % d)`.
    #[inline(always)]
    pub fn div_rem(self, n: usize) -> (usize, usize) {
        let n64 = n as u64;
        let q = if self.m != 0 && n64 < 1 << 32 {
            ((u128::from(self.m) * u128::from(n64)) >> 64) as u64
        } else if self.d == 1 {
            n64
        } else {
            n64 / self.d
        };
        (q as usize, (n64 - q * self.d) as usize)
    }
}

/// Up to three ranges of padded coordinates on one axis.
type Mirrors = [(usize, usize); 3];

/// The shape of a lattice, the shape of its halo buffer, and how one indexes the other.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Geometry {
    pub shape: Vec<usize>,
    pub radius: Vec<usize>,
    pub padded: Vec<usize>,
    pub pstride: Vec<usize>,
    pub lstride: Vec<usize>,
    /// Cells in the lattice.
    pub len: usize,
    /// Extent of the last axis: the length of one row.
    pub cols: usize,
    /// Number of lattice rows.
    pub rows: usize,
    /// Cells per axis-0 slab of the lattice, and of the halo buffer.
    pub lslab: usize,
    pub pslab: usize,
    /// Padded index of the first interior slab.
    pub pstart: usize,
    /// For each row within a slab: (lattice offset, padded offset) relative to the slab start.
    pub inner: Vec<(usize, usize)>,
    /// Division by `cols` and by the number of rows per slab.
    by_cols: FastDiv,
    by_slab_rows: FastDiv,
}

impl Geometry {
    pub fn new(shape: &[usize], radius: &[usize]) -> Result<Self, CoreError> {
        let len = cell_count(shape)?;
        if radius.len() != shape.len() {
            return Err(CoreError::DimensionMismatch {
                what: "neighbourhood",
                expected: shape.len(),
                found: radius.len(),
            });
        }
        let padded: Vec<usize> = shape
            .iter()
            .zip(radius)
            .map(|(&n, &r)| r.checked_mul(2).and_then(|w| w.checked_add(n)))
            .collect::<Option<_>>()
            .ok_or_else(|| CoreError::TooLarge {
                shape: shape.to_vec(),
            })?;
        cell_count(&padded)?;
        let d = shape.len();
        let pstride = strides(&padded);
        let lstride = strides(shape);
        let cols = shape[d - 1];
        let (lslab, pslab, pstart, inner) = if d == 1 {
            (len, padded[0], 0, vec![(0, radius[0])])
        } else {
            let inner_shape = &shape[1..d - 1];
            let count: usize = inner_shape.iter().product();
            let inner = (0..count)
                .map(|j| {
                    let mut rest = j;
                    let mut poff = radius[d - 1];
                    for a in (1..d - 1).rev() {
                        let c = rest % shape[a];
                        rest /= shape[a];
                        poff += (c + radius[a]) * pstride[a];
                    }
                    (j * cols, poff)
                })
                .collect();
            (lstride[0], pstride[0], radius[0] * pstride[0], inner)
        };
        Ok(Geometry {
            shape: shape.to_vec(),
            radius: radius.to_vec(),
            padded,
            pstride,
            lstride,
            len,
            cols,
            rows: len / cols,
            lslab,
            pslab,
            pstart,
            by_slab_rows: FastDiv::new(inner.len()),
            inner,
            by_cols: FastDiv::new(cols),
        })
    }

    /// Padded index of the first cell of lattice row `row`.
    #[inline]
    pub fn row_base(&self, row: usize) -> usize {
        let (slab, k) = self.by_slab_rows.div_rem(row);
        self.pstart + slab * self.pslab + self.inner[k].1
    }

    /// Padded index of lattice cell `cell`.
    #[inline]
    pub fn padded_index(&self, cell: usize) -> usize {
        let (row, col) = self.by_cols.div_rem(cell);
        self.row_base(row) + col
    }

    /// Linear offset in the halo buffer of a tap offset.
    pub fn tap_offset(&self, offset: &[isize]) -> isize {
        offset
            .iter()
            .zip(&self.pstride)
            .map(|(&o, &s)| o * s as isize)
            .sum()
    }

    /// Linear offset in the lattice of a tap offset (valid only away from the border).
    pub fn lattice_offset(&self, offset: &[isize]) -> isize {
        offset
            .iter()
            .zip(&self.lstride)
            .map(|(&o, &s)| o * s as isize)
            .sum()
    }

    /// The cells at least `r_a` from every edge (as a bitset), whose mirrors and readers need
    /// no coordinates, and the list of the others.
    pub fn deep_cells(&self) -> (Vec<u64>, Vec<u32>) {
        let mut deep = vec![0u64; self.len.div_ceil(64)];
        let mut border = Vec::new();
        let mut coords = vec![0; self.shape.len()];
        for c in 0..self.len {
            self.unravel(c, &mut coords);
            if coords
                .iter()
                .zip(self.shape.iter().zip(&self.radius))
                .all(|(&q, (&n, &r))| q >= r && q + r < n)
            {
                deep[c / 64] |= 1 << (c % 64);
            } else {
                border.push(c as u32);
            }
        }
        (deep, border)
    }

    /// Coordinates of a flat lattice index, written into `out`.
    #[inline]
    pub fn unravel(&self, mut cell: usize, out: &mut [usize]) {
        if let [rows_out, cols_out] = out {
            // The common case, with one multiplication.
            (*rows_out, *cols_out) = self.by_cols.div_rem(cell);
            return;
        }
        for a in (0..self.shape.len()).rev() {
            out[a] = cell % self.shape[a];
            cell /= self.shape[a];
        }
    }

    /// Refills the ghost cells of one padded axis-0 slab (`pstride[0]` cells) whose interior
    /// holds values, along every axis but the first: the side ghosts of its interior rows,
    /// then its ghost rows, copied whole from the row they mirror. A one-dimensional
    /// lattice's slabs are single cells, with nothing to fill.
    pub fn fill_slab_ghosts<T: Copy>(&self, boundary: &Boundary<T>, slab: &mut [T]) {
        let d = self.shape.len();
        if d == 1 {
            return;
        }
        let plast = self.padded[d - 1];
        let (n_last, r_last) = (self.shape[d - 1], self.radius[d - 1]);
        let prows = slab.len() / plast;
        let fixed = match boundary {
            Boundary::Fixed(v) => Some(*v),
            _ => None,
        };
        // The interior row of the slab that padded row `p` copies (itself for an interior
        // row), or `None` where it reads the fixed value.
        let source_row = |p: usize| -> Option<usize> {
            let mut rest = p;
            let mut src = 0;
            for a in (1..d - 1).rev() {
                let c = rest % self.padded[a];
                rest /= self.padded[a];
                let q = boundary.resolve(c as isize - self.radius[a] as isize, self.shape[a])?;
                src += (q + self.radius[a]) * self.pstride[a];
            }
            Some(src / plast)
        };
        if r_last > 0 {
            for p in (0..prows).filter(|&p| source_row(p) == Some(p)) {
                let row = p * plast;
                for c in (0..r_last).chain(n_last + r_last..plast) {
                    slab[row + c] = match boundary.resolve(c as isize - r_last as isize, n_last) {
                        Some(q) => slab[row + r_last + q],
                        None => fixed.unwrap_or(slab[row + c]),
                    };
                }
            }
        }
        for p in 0..prows {
            match source_row(p) {
                Some(s) if s == p => {}
                Some(s) => slab.copy_within(s * plast..(s + 1) * plast, p * plast),
                None => {
                    if let Some(v) = fixed {
                        slab[p * plast..(p + 1) * plast].fill(v);
                    }
                }
            }
        }
    }

    /// The padded coordinates on axis `a` that hold (copies of) lattice coordinate `q`.
    fn mirrors<T>(&self, a: usize, q: usize, boundary: &Boundary<T>) -> Mirrors {
        let (n, r) = (self.shape[a], self.radius[a]);
        let main = (q + r, q + r + 1);
        let mut m = [main, (0, 0), (0, 0)];
        match boundary {
            Boundary::Fixed(_) => {}
            Boundary::ZeroFlux => {
                if q == 0 {
                    m[1] = (0, r);
                }
                if q == n - 1 {
                    m[2] = (n + r, n + 2 * r);
                }
            }
            Boundary::Periodic => {
                if q < r {
                    m[1] = (q + r + n, q + r + n + 1);
                }
                if q + r >= n {
                    m[2] = (q + r - n, q + r - n + 1);
                }
            }
        }
        m
    }
}

/// A halo buffer: the values a template reads, with the ghost cells filled from a boundary.
#[derive(Debug, Clone)]
pub(crate) struct Halo<T> {
    pub geom: Geometry,
    pub data: Vec<T>,
    pub boundary: Boundary<T>,
}

impl<T: crate::Cell> Halo<T> {
    /// A halo of radius `radius` around a lattice of shape `shape`, all cells set to `fill`.
    ///
    /// # Errors
    /// When the shape is empty or too large, or when a periodic axis is narrower than the
    /// neighbourhood.
    pub fn new(
        shape: &[usize],
        radius: &[usize],
        boundary: Boundary<T>,
        fill: T,
    ) -> Result<Self, CoreError> {
        // −∞ is the (max, +) semiring's zero, "nothing outside"; NaN and +∞ are never values.
        if let Boundary::Fixed(v) = boundary
            && (v.to_f64().is_nan() || v.to_f64() == f64::INFINITY)
        {
            return Err(CoreError::NonFiniteSetting {
                what: "fixed boundary value",
                value: v.to_f64(),
            });
        }
        let geom = Geometry::new(shape, radius)?;
        if matches!(boundary, Boundary::Periodic) {
            for (axis, (&n, &r)) in shape.iter().zip(radius).enumerate() {
                if 2 * r + 1 > n {
                    return Err(CoreError::NeighbourhoodTooWide {
                        axis,
                        width: 2 * r + 1,
                        extent: n,
                    });
                }
            }
        }
        let plen = geom.padded.iter().product();
        Ok(Halo {
            geom,
            data: vec![fill; plen],
            boundary,
        })
    }

    /// Writes `f(src)` into the interior, row by row (`f(row, out)`), and refills the ghost
    /// cells.
    pub fn fill_from(&mut self, src: &[T], f: impl Fn(&[T], &mut [T]) + Sync, exec: Execution) {
        let g = &self.geom;
        let (cols, inner) = (g.cols, &g.inner);
        let fill_slab = |slab: &mut [T], src: &[T]| {
            crate::execution::vectorised(
                #[inline(always)]
                || {
                    for &(lo, po) in inner {
                        f(&src[lo..lo + cols], &mut slab[po..po + cols]);
                    }
                },
            );
        };
        let end = g.pstart + g.pslab * (g.len / g.lslab);
        let region = &mut self.data[g.pstart..end];
        match exec {
            #[cfg(feature = "rayon")]
            Execution::Parallel => region
                .par_chunks_mut(g.pslab)
                .zip(src.par_chunks(g.lslab))
                .with_min_len(crate::execution::min_items(g.lslab, 1))
                .for_each(|(slab, s)| fill_slab(slab, s)),
            _ => region
                .chunks_mut(g.pslab)
                .zip(src.chunks(g.lslab))
                .for_each(|(slab, s)| fill_slab(slab, s)),
        }
        self.fill_ghosts();
    }

    /// Refills every ghost cell from the interior, according to the boundary: within each
    /// interior axis-0 slab first, then the ghost slabs, each copied whole from the slab it
    /// mirrors (or set to the fixed value).
    pub fn fill_ghosts(&mut self) {
        let Halo {
            geom: g,
            data,
            boundary,
        } = self;
        let slab = g.pstride[0];
        let (n0, r0) = (g.shape[0], g.radius[0]);
        for chunk in data[r0 * slab..(n0 + r0) * slab].chunks_mut(slab) {
            g.fill_slab_ghosts(boundary, chunk);
        }
        for p in (0..r0).chain(n0 + r0..g.padded[0]) {
            let source = boundary.resolve(p as isize - r0 as isize, n0);
            fill_ghost_slab(data, slab, p, source.map(|q| q + r0), boundary);
        }
    }

    /// Whether `coords` lies at least `r_a` cells away from every edge, so that neither the
    /// cell nor any cell reading it touches the ghost region.
    fn is_deep(&self, coords: &[usize]) -> bool {
        let g = &self.geom;
        coords
            .iter()
            .zip(g.shape.iter().zip(&g.radius))
            .all(|(&q, (&n, &r))| q >= r && q + r < n)
    }

    /// Puts the coordinates of `cell` in `scratch` and returns whether it is deep (see
    /// [`Halo::is_deep`]); when it is not, also the halo positions that hold it on every axis
    /// (`scratch.mirrors`).
    fn locate(&self, cell: usize, scratch: &mut Scratch) -> bool {
        let g = &self.geom;
        scratch.coords.resize(g.shape.len(), 0);
        g.unravel(cell, &mut scratch.coords);
        if self.is_deep(&scratch.coords) {
            return true;
        }
        scratch.mirrors.clear();
        scratch.mirrors.extend(
            scratch
                .coords
                .iter()
                .enumerate()
                .map(|(a, &q)| g.mirrors(a, q, &self.boundary)),
        );
        false
    }

    /// Sets the value of one lattice cell and of every ghost cell that mirrors it.
    pub fn set(&mut self, cell: usize, value: T, scratch: &mut Scratch) {
        if matches!(self.boundary, Boundary::Fixed(_)) || self.locate(cell, scratch) {
            let p = self.geom.padded_index(cell);
            self.data[p] = value;
            return;
        }
        let g = &self.geom;
        let data = &mut self.data;
        visit_product(&scratch.mirrors, &g.pstride, 0, 0, &mut |p| data[p] = value);
    }

    /// Calls `f(reader, tap)` for every lattice cell whose window reads `cell` through tap
    /// `tap` of `offsets` (`loffsets` are the same offsets as flat lattice offsets). A reader
    /// may be reported more than once.
    pub fn for_each_reader(
        &self,
        cell: usize,
        offsets: &Offsets,
        loffsets: &[isize],
        scratch: &mut Scratch,
        f: &mut impl FnMut(usize, usize),
    ) {
        if self.locate(cell, scratch) {
            for (k, &lo) in loffsets.iter().enumerate() {
                f((cell as isize - lo) as usize, k);
            }
            return;
        }
        // Near the border: a reader q satisfies, on every axis, q_a + r_a + o_a ∈ mirrors_a.
        let g = &self.geom;
        let d = g.shape.len();
        scratch.ranges.resize(d, [(0, 0); 3]);
        for (k, o) in offsets.iter().enumerate() {
            for (a, (ranges, mirrors)) in
                scratch.ranges.iter_mut().zip(&scratch.mirrors).enumerate()
            {
                let (n, r) = (g.shape[a] as isize, g.radius[a] as isize);
                for (range, &(s, e)) in ranges.iter_mut().zip(mirrors) {
                    // Readers on this axis: q = p − r − o for p in s..e, clipped to 0..n.
                    let lo = (s as isize - r - o[a]).clamp(0, n);
                    let hi = (e as isize - r - o[a]).clamp(0, n);
                    *range = if s < e {
                        (lo as usize, hi as usize)
                    } else {
                        (0, 0)
                    };
                }
            }
            visit_product(&scratch.ranges, &g.lstride, 0, 0, &mut |q| f(q, k));
        }
    }
}

/// Fills padded axis-0 slab `dst` of `data` (slabs of `len` cells) with a copy of slab `src`,
/// or, where the boundary gives it no source, with the fixed value.
pub(crate) fn fill_ghost_slab<T: Copy>(
    data: &mut [T],
    len: usize,
    dst: usize,
    src: Option<usize>,
    boundary: &Boundary<T>,
) {
    match (src, boundary) {
        (Some(s), _) => data.copy_within(s * len..(s + 1) * len, dst * len),
        (None, Boundary::Fixed(v)) => data[dst * len..(dst + 1) * len].fill(*v),
        // Only a fixed boundary reads no cell.
        (None, _) => {}
    }
}

/// Reusable buffers for the per-cell border paths, so that they never allocate.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    coords: Vec<usize>,
    mirrors: Vec<Mirrors>,
    ranges: Vec<Mirrors>,
}

/// Calls `f` with `Σ_a c_a·stride_a` for every coordinate tuple in the product of the ranges.
fn visit_product(
    ranges: &[Mirrors],
    stride: &[usize],
    axis: usize,
    base: usize,
    f: &mut impl FnMut(usize),
) {
    if axis == ranges.len() {
        f(base);
        return;
    }
    for &(s, e) in &ranges[axis] {
        for c in s..e {
            visit_product(ranges, stride, axis + 1, base + c * stride[axis], f);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::FastDiv;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn fast_division_is_exact(d in 1usize..100_000, n in 0usize..(1 << 32), big in 0usize..usize::MAX) {
            for n in [n, big, (1 << 32) - 1, 0, d - 1, d, d + 1] {
                prop_assert_eq!(FastDiv::new(d).div_rem(n), (n / d, n % d));
            }
        }
    }

    #[test]
    fn fast_division_at_the_edges() {
        for d in [1usize, 2, 3, 7, 1 << 16, (1 << 32) - 1, 1 << 32, usize::MAX] {
            for n in [
                0usize,
                1,
                d.saturating_sub(1),
                d,
                (1 << 32) - 1,
                1 << 32,
                usize::MAX,
            ] {
                assert_eq!(FastDiv::new(d).div_rem(n), (n / d, n % d), "{n} / {d}");
            }
        }
    }
}
