//! Neighbourhoods: the sets of offsets a cell reads.

use crate::error::CoreError;

/// A list of offsets on a lattice of a given number of axes, in a fixed order.
///
/// The order matters: a template's weights are listed in the same order, and a local rule sees
/// its neighbours in that order. [`Moore`] and [`VonNeumann`] list their offsets in row-major
/// (C) order, so for a 2-D radius-1 Moore neighbourhood the order is that of a 3×3 matrix read
/// top to bottom, left to right, and tap 4 is the centre.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Offsets {
    ndim: usize,
    flat: Vec<isize>,
}

impl Offsets {
    /// Builds an offset list from offsets of `ndim` coordinates each.
    ///
    /// # Errors
    /// [`CoreError::EmptyTemplate`] for an empty list, [`CoreError::DimensionMismatch`] when
    /// an offset does not have `ndim` coordinates.
    pub fn new<I, O>(ndim: usize, offsets: I) -> Result<Self, CoreError>
    where
        I: IntoIterator<Item = O>,
        O: AsRef<[isize]>,
    {
        let mut flat = Vec::new();
        for offset in offsets {
            let offset = offset.as_ref();
            if offset.len() != ndim {
                return Err(CoreError::DimensionMismatch {
                    what: "offset",
                    expected: ndim,
                    found: offset.len(),
                });
            }
            flat.extend_from_slice(offset);
        }
        if flat.is_empty() || ndim == 0 {
            return Err(CoreError::EmptyTemplate);
        }
        Ok(Offsets { ndim, flat })
    }

    /// The 3 × 3 Moore neighbourhood of a 2-D lattice, centre included, in C order (the
    /// same list as `Moore(1).offsets(2)`, which cannot fail for it): the neighbourhood of
    /// Life-like automata.
    pub fn moore_3x3() -> Self {
        let flat = (-1..=1)
            .flat_map(|r| (-1..=1).flat_map(move |c| [r, c]))
            .collect();
        Offsets { ndim: 2, flat }
    }

    /// The number of axes of each offset.
    pub fn ndim(&self) -> usize {
        self.ndim
    }

    /// The number of offsets.
    pub fn len(&self) -> usize {
        self.flat.len() / self.ndim
    }

    /// Always `false`: an `Offsets` holds at least one offset.
    pub fn is_empty(&self) -> bool {
        self.flat.is_empty()
    }

    /// Offset number `k`.
    ///
    /// # Panics
    /// When `k >= self.len()`, like slice indexing.
    pub fn get(&self, k: usize) -> &[isize] {
        &self.flat[k * self.ndim..(k + 1) * self.ndim]
    }

    /// Iterates over the offsets in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &[isize]> + '_ {
        self.flat.chunks_exact(self.ndim)
    }

    /// The position of the zero offset, if the list contains it.
    pub fn centre(&self) -> Option<usize> {
        self.iter().position(|o| o.iter().all(|&c| c == 0))
    }

    /// The largest `|offset|` on each axis: the halo width the lattice needs.
    pub fn radius(&self) -> Vec<usize> {
        (0..self.ndim)
            .map(|a| self.iter().map(|o| o[a].unsigned_abs()).max().unwrap_or(0))
            .collect()
    }
}

/// A set of offsets that can be laid out on a lattice of any number of axes.
///
/// Required: [`Neighbourhood::offsets`]. Implemented by [`Moore`], [`VonNeumann`],
/// [`Custom`] and [`Offsets`] itself, and by references to any of them.
pub trait Neighbourhood {
    /// The offsets on a lattice with `ndim` axes.
    ///
    /// # Errors
    /// When the neighbourhood cannot be laid out on that many axes, or is empty.
    fn offsets(&self, ndim: usize) -> Result<Offsets, CoreError>;
}

impl<N: Neighbourhood + ?Sized> Neighbourhood for &N {
    fn offsets(&self, ndim: usize) -> Result<Offsets, CoreError> {
        (**self).offsets(ndim)
    }
}

impl Neighbourhood for Offsets {
    fn offsets(&self, ndim: usize) -> Result<Offsets, CoreError> {
        if ndim != self.ndim {
            return Err(CoreError::DimensionMismatch {
                what: "neighbourhood",
                expected: ndim,
                found: self.ndim,
            });
        }
        Ok(self.clone())
    }
}

/// The Moore neighbourhood of radius r: every offset with `max_a |o_a| <= r`, centre included.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Moore(pub usize);

/// The von Neumann neighbourhood of radius r: every offset with `Σ_a |o_a| <= r`, centre
/// included.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct VonNeumann(pub usize);

/// A neighbourhood given as a constant list of offsets of `N` coordinates each: the literal
/// syntax for an offset list (`N` is checked against the lattice's number of axes where the
/// two meet).
///
/// ```
/// use cnn_core::{Custom, Neighbourhood};
/// const EAST_WEST: Custom<'static, 2> = Custom(&[[0, -1], [0, 0], [0, 1]]);
/// assert_eq!(EAST_WEST.offsets(2).unwrap().len(), 3);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Custom<'a, const N: usize>(pub &'a [[isize; N]]);

impl<const N: usize> Neighbourhood for Custom<'_, N> {
    fn offsets(&self, ndim: usize) -> Result<Offsets, CoreError> {
        if ndim != N {
            return Err(CoreError::DimensionMismatch {
                what: "neighbourhood",
                expected: ndim,
                found: N,
            });
        }
        Offsets::new(N, self.0.iter())
    }
}

/// Every offset of the box `[-r, r]^ndim` that `keep` accepts, in row-major order.
fn box_offsets(
    ndim: usize,
    r: usize,
    keep: impl Fn(&[isize]) -> bool,
) -> Result<Offsets, CoreError> {
    if ndim == 0 {
        return Err(CoreError::EmptyTemplate);
    }
    // At most 2²⁴ offsets: a neighbourhood that large is a mistake, not a template.
    let side = r.checked_mul(2).and_then(|s| s.checked_add(1));
    let too_large = || CoreError::TooLarge {
        shape: vec![side.unwrap_or(usize::MAX); ndim],
    };
    let count = side.and_then(|s| u32::try_from(ndim).ok().and_then(|d| s.checked_pow(d)));
    if count.is_none_or(|c| c > 1 << 24) {
        return Err(too_large());
    }
    let r = isize::try_from(r).map_err(|_| too_large())?;
    let mut current = vec![-r; ndim];
    let mut all = Vec::new();
    loop {
        if keep(&current) {
            all.push(current.clone());
        }
        // Odometer increment, last axis fastest.
        let mut axis = ndim;
        loop {
            if axis == 0 {
                return Offsets::new(ndim, all);
            }
            axis -= 1;
            if current[axis] < r {
                current[axis] += 1;
                break;
            }
            current[axis] = -r;
        }
    }
}

impl Moore {
    /// The offsets on a lattice with `ndim` axes, in C order: `(2r + 1)^ndim` of them.
    /// (The same as [`Neighbourhood::offsets`], callable without importing the trait.)
    ///
    /// # Errors
    /// [`CoreError::EmptyTemplate`] for 0 axes, [`CoreError::TooLarge`] beyond 2²⁴ offsets.
    pub fn offsets(&self, ndim: usize) -> Result<Offsets, CoreError> {
        box_offsets(ndim, self.0, |_| true)
    }
}

impl VonNeumann {
    /// The offsets on a lattice with `ndim` axes, in C order. (The same as
    /// [`Neighbourhood::offsets`], callable without importing the trait.)
    ///
    /// # Errors
    /// [`CoreError::EmptyTemplate`] for 0 axes, [`CoreError::TooLarge`] beyond 2²⁴ offsets.
    pub fn offsets(&self, ndim: usize) -> Result<Offsets, CoreError> {
        let r = self.0;
        box_offsets(ndim, r, |o| {
            o.iter().map(|c| c.unsigned_abs()).sum::<usize>() <= r
        })
    }
}

impl Neighbourhood for Moore {
    fn offsets(&self, ndim: usize) -> Result<Offsets, CoreError> {
        Moore::offsets(self, ndim)
    }
}

impl Neighbourhood for VonNeumann {
    fn offsets(&self, ndim: usize) -> Result<Offsets, CoreError> {
        VonNeumann::offsets(self, ndim)
    }
}
