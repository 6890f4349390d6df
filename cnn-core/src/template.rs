//! Templates: weights over a neighbourhood.

use crate::error::CoreError;
use crate::neighbourhood::{Neighbourhood, Offsets};
use ndarray::{Array, ArrayView, ArrayViewD, Dimension, IntoDimension};

/// The weights of one tap.
#[derive(Debug, Clone)]
pub enum Weights<'a, T> {
    /// The same weight at every cell (a cloning template).
    Cloning(T),
    /// One weight per cell, as an array over the lattice.
    SpaceVariant(ArrayViewD<'a, T>),
    /// One weight, switched on or off per cell: `weight` where `gate` is `true`, and the
    /// semiring's zero ("no link") where it is `false`. One bit per cell once compiled.
    Gated {
        /// The weight where the link exists.
        weight: T,
        /// Where the link exists, as an array over the lattice.
        gate: ArrayViewD<'a, bool>,
    },
}

/// Weights over a neighbourhood.
///
/// Required: [`Template::offsets`] and [`Template::weights`]. Tap `k` weighs the neighbour at
/// `cell + offsets().get(k)`: templates are *correlations*, not convolutions, so a 3×3 matrix
/// `a[k][l]` weighs the cell at `(i + k − 1, j + l − 1)`, and asymmetric templates are never
/// flipped.
pub trait Template<T> {
    /// The offsets of the taps.
    fn offsets(&self) -> &Offsets;

    /// The weights of tap `k`, for `k < self.offsets().len()`.
    ///
    /// # Panics
    /// The library's templates panic for `k` out of range, like slice indexing; the engine
    /// only asks for the taps that exist.
    fn weights(&self, k: usize) -> Weights<'_, T>;

    /// The number of taps.
    fn len(&self) -> usize {
        self.offsets().len()
    }

    /// Always `false`: a template has at least one tap.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl<T, P: Template<T> + ?Sized> Template<T> for &P {
    fn offsets(&self) -> &Offsets {
        (**self).offsets()
    }
    fn weights(&self, k: usize) -> Weights<'_, T> {
        (**self).weights(k)
    }
}

/// A space-invariant (cloning) template: one weight per offset.
#[derive(Debug, Clone, PartialEq)]
pub struct CloningTemplate<T> {
    offsets: Offsets,
    weights: Vec<T>,
}

impl<T: Copy> CloningTemplate<T> {
    /// Weights listed in the order of `offsets` (a neighbourhood laid out on its axes, as
    /// `Moore(1).offsets(2)?`, or an [`Offsets::new`] list).
    ///
    /// # Errors
    /// [`CoreError::WeightCount`] when the counts differ.
    pub fn new(offsets: Offsets, weights: Vec<T>) -> Result<Self, CoreError> {
        if offsets.len() != weights.len() {
            return Err(CoreError::WeightCount {
                expected: offsets.len(),
                found: weights.len(),
            });
        }
        Ok(CloningTemplate { offsets, weights })
    }

    /// One weight per offset of `offsets`, computed from the offset.
    pub fn from_fn(offsets: Offsets, mut weight: impl FnMut(&[isize]) -> T) -> Self {
        let weights = offsets.iter().map(&mut weight).collect();
        CloningTemplate { offsets, weights }
    }

    /// A template with the single weight `w` on the centre: `a_00 = w`.
    ///
    /// # Errors
    /// [`CoreError::EmptyTemplate`] when `ndim` is 0.
    pub fn centre(ndim: usize, w: T) -> Result<Self, CoreError> {
        Ok(CloningTemplate {
            offsets: Offsets::new(ndim, [vec![0; ndim]])?,
            weights: vec![w],
        })
    }

    /// The weights, in the order of the offsets.
    pub fn weight_values(&self) -> &[T] {
        &self.weights
    }

    /// The weight at an offset, if the template has that tap.
    pub fn weight_at(&self, offset: &[isize]) -> Option<T> {
        self.offsets
            .iter()
            .position(|o| o == offset)
            .map(|k| self.weights[k])
    }
}

impl<T: crate::Cell> CloningTemplate<T> {
    /// A dense template: an array whose every side is odd, `2r + 1`, centred on the cell.
    ///
    /// ```
    /// use cnn_core::{CloningTemplate, Template};
    /// use ndarray::arr2;
    /// // The classic SHADOW feedback: the centre and the east neighbour.
    /// let a = CloningTemplate::from_dense(arr2(&[[0.0, 0.0, 0.0], [0.0, 2.0, 2.0], [0.0, 0.0, 0.0]]).view())?;
    /// assert_eq!(a.weight_at(&[0, 1]), Some(2.0));
    /// assert_eq!(a.len(), 9);
    /// # Ok::<(), cnn_core::CoreError>(())
    /// ```
    ///
    /// # Errors
    /// [`CoreError::NonFiniteWeight`] for a NaN or +∞ weight (−∞, the (max, +) "no link", is
    /// kept), [`CoreError::EmptyTemplate`] for an empty array, [`CoreError::EvenTemplate`] for an even
    /// side.
    pub fn from_dense<D: Dimension>(dense: ArrayView<'_, T, D>) -> Result<Self, CoreError> {
        let shape = dense.shape().to_vec();
        if dense.is_empty() || shape.is_empty() {
            return Err(CoreError::EmptyTemplate);
        }
        if shape.iter().any(|&n| n % 2 == 0) {
            return Err(CoreError::EvenTemplate { shape });
        }
        let ndim = shape.len();
        let mut offsets = Vec::with_capacity(dense.len());
        let mut weights = Vec::with_capacity(dense.len());
        for (flat, &w) in dense.iter().enumerate() {
            let index = crate::grid::unravel(flat, &shape);
            let offset = index
                .iter()
                .zip(&shape)
                .map(|(&i, &n)| i as isize - (n / 2) as isize)
                .collect::<Vec<_>>();
            // −∞ is kept: the (max, +) semiring reads it as "no link".
            let v = crate::Cell::to_f64(w);
            if v.is_nan() || v == f64::INFINITY {
                return Err(CoreError::NonFiniteWeight {
                    tap: flat,
                    offset,
                    value: v,
                });
            }
            offsets.push(offset);
            weights.push(w);
        }
        Ok(CloningTemplate {
            offsets: Offsets::new(ndim, offsets)?,
            weights,
        })
    }
}

impl<T: Copy> Template<T> for CloningTemplate<T> {
    fn offsets(&self) -> &Offsets {
        &self.offsets
    }
    fn weights(&self, k: usize) -> Weights<'_, T> {
        Weights::Cloning(self.weights[k])
    }
}

/// A space-variant template: one weight map over the lattice per offset.
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceVariantTemplate<T, D: Dimension> {
    offsets: Offsets,
    maps: Vec<Array<T, D>>,
}

impl<T: Copy, D: Dimension> SpaceVariantTemplate<T, D> {
    /// Builds the weight of every tap at every cell from `weight(offset, cell)`.
    ///
    /// # Errors
    /// The neighbourhood's error, or [`CoreError::EmptyLattice`].
    pub fn from_fn(
        neighbourhood: impl Neighbourhood,
        shape: D,
        mut weight: impl FnMut(&[isize], D::Pattern) -> T,
    ) -> Result<Self, CoreError> {
        crate::grid::cell_count(shape.slice())?;
        let offsets = neighbourhood.offsets(shape.ndim())?;
        let maps = offsets
            .iter()
            .map(|o| Array::from_shape_fn(shape.clone(), |cell| weight(o, cell)))
            .collect();
        Ok(SpaceVariantTemplate { offsets, maps })
    }

    /// One map per offset, in the neighbourhood's order.
    ///
    /// # Errors
    /// [`CoreError::WeightCount`] or [`CoreError::ShapeMismatch`] (naming both shapes).
    pub fn from_maps(
        neighbourhood: impl Neighbourhood,
        maps: Vec<Array<T, D>>,
    ) -> Result<Self, CoreError> {
        let first = maps.first().ok_or(CoreError::EmptyTemplate)?;
        let ndim = first.ndim();
        let offsets = neighbourhood.offsets(ndim)?;
        if offsets.len() != maps.len() {
            return Err(CoreError::WeightCount {
                expected: offsets.len(),
                found: maps.len(),
            });
        }
        for m in &maps {
            if m.shape() != first.shape() {
                return Err(CoreError::ShapeMismatch {
                    what: "weight map",
                    expected: first.shape().to_vec(),
                    found: m.shape().to_vec(),
                });
            }
        }
        Ok(SpaceVariantTemplate { offsets, maps })
    }

    /// The weight map of tap `k`, for editing.
    ///
    /// # Panics
    /// When `k` is not a tap index.
    pub fn map_mut(&mut self, k: usize) -> &mut Array<T, D> {
        &mut self.maps[k]
    }

    /// The weight map of tap `k`.
    ///
    /// # Panics
    /// When `k` is not a tap index.
    pub fn map(&self, k: usize) -> &Array<T, D> {
        &self.maps[k]
    }
}

impl<T: Copy, D: Dimension> Template<T> for SpaceVariantTemplate<T, D> {
    fn offsets(&self) -> &Offsets {
        &self.offsets
    }
    fn weights(&self, k: usize) -> Weights<'_, T> {
        Weights::SpaceVariant(self.maps[k].view().into_dyn())
    }
}

/// A cloning template whose taps can be switched off cell by cell: a space-variant template
/// that costs one bit per cell and gated tap once compiled.
///
/// This is how the planner forbids corner cutting (the Moving AI rule): a diagonal tap exists
/// at a cell only when both orthogonal cells beside it are free, a gate computed from u.
#[derive(Debug, Clone, PartialEq)]
pub struct GatedTemplate<T, D: Dimension> {
    base: CloningTemplate<T>,
    gates: Vec<Option<Array<bool, D>>>,
}

impl<T: Copy, D: Dimension> GatedTemplate<T, D> {
    /// `base` with every tap open everywhere.
    pub fn new(base: CloningTemplate<T>) -> Self {
        let gates = vec![None; base.len()];
        GatedTemplate { base, gates }
    }

    /// `base` with tap `k` open at `cell` where `open(offset, cell)` holds. Taps open at every
    /// cell keep no gate at all.
    ///
    /// # Errors
    /// [`CoreError::EmptyLattice`] or [`CoreError::DimensionMismatch`].
    pub fn from_fn(
        base: CloningTemplate<T>,
        shape: D,
        mut open: impl FnMut(&[isize], D::Pattern) -> bool,
    ) -> Result<Self, CoreError> {
        crate::grid::cell_count(shape.slice())?;
        if base.offsets().ndim() != shape.ndim() {
            return Err(CoreError::DimensionMismatch {
                what: "gated template",
                expected: shape.ndim(),
                found: base.offsets().ndim(),
            });
        }
        let gates = base
            .offsets()
            .iter()
            .map(|o| {
                let gate = Array::from_shape_fn(shape.clone(), |cell| open(o, cell));
                if gate.iter().all(|&g| g) {
                    None
                } else {
                    Some(gate)
                }
            })
            .collect();
        Ok(GatedTemplate { base, gates })
    }

    /// `base` with tap `k` open at a cell only where every cell the step passes over is inside
    /// the lattice and free: the box spanned by the cell and its neighbour at the tap's
    /// offset, without those two. A diagonal step needs both cells beside it (the Moving AI
    /// rule, "no corner cutting"), a longer step the rest of the rectangle it crosses; a step
    /// to an adjacent cell along an axis, and the centre tap, stay open everywhere (whether the
    /// cells themselves are free is the gain's business). Any dimension.
    ///
    /// ```
    /// use cnn_core::{CloningTemplate, GatedTemplate, Moore, Template, Weights};
    /// use ndarray::arr2;
    /// let free = arr2(&[[true, false], [true, true]]);
    /// let base = CloningTemplate::from_fn(Moore(1).offsets(2)?, |_| -1.0);
    /// let t = GatedTemplate::box_free(base, free.view())?;
    /// let tap = |o: [isize; 2]| t.offsets().iter().position(|p| p == o).unwrap();
    /// let open = |k: usize, cell: (usize, usize)| match t.weights(k) {
    ///     Weights::Gated { gate, .. } => gate[[cell.0, cell.1]],
    ///     _ => true,
    /// };
    /// // From (0, 0) the diagonal to (1, 1) passes the blocked (0, 1): closed. From (1, 1) the
    /// // diagonal to (0, 0) passes it too; the step up from (1, 0) passes over nothing.
    /// assert!(!open(tap([1, 1]), (0, 0)));
    /// assert!(!open(tap([-1, -1]), (1, 1)));
    /// assert!(open(tap([-1, 0]), (1, 0)));
    /// # Ok::<(), cnn_core::CoreError>(())
    /// ```
    ///
    /// # Errors
    /// [`CoreError::EmptyLattice`] or [`CoreError::DimensionMismatch`].
    pub fn box_free(
        base: CloningTemplate<T>,
        free: ArrayView<'_, bool, D>,
    ) -> Result<Self, CoreError> {
        let shape = free.shape().to_vec();
        crate::grid::cell_count(&shape)?;
        if base.offsets().ndim() != shape.len() {
            return Err(CoreError::DimensionMismatch {
                what: "gated template",
                expected: shape.len(),
                found: base.offsets().ndim(),
            });
        }
        let dim = free.raw_dim();
        let n = shape.len();
        let gates = base
            .offsets()
            .iter()
            .map(|o| {
                // The cells passed over: offsets p with p_a between 0 and o_a on every axis,
                // other than 0 and o themselves.
                let mut passed: Vec<Vec<isize>> = Vec::new();
                let mut p: Vec<isize> = o.iter().map(|&d| d.min(0)).collect();
                'walk: loop {
                    if p.iter().any(|&c| c != 0) && p.as_slice() != o {
                        passed.push(p.clone());
                    }
                    let mut axis = n;
                    loop {
                        if axis == 0 {
                            break 'walk;
                        }
                        axis -= 1;
                        if p[axis] < o[axis].max(0) {
                            p[axis] += 1;
                            break;
                        }
                        p[axis] = o[axis].min(0);
                    }
                }
                if passed.is_empty() {
                    return None;
                }
                let gate = Array::from_shape_fn(dim.clone(), |cell| {
                    let cell = cell.into_dimension();
                    let cell = cell.slice();
                    passed.iter().all(|p| {
                        let mut q = D::zeros(n);
                        for (a, (&x, &d)) in cell.iter().zip(p).enumerate() {
                            let v = x as isize + d;
                            if v < 0 || v >= shape[a] as isize {
                                return false;
                            }
                            q[a] = v as usize;
                        }
                        free[q]
                    })
                });
                (!gate.iter().all(|&g| g)).then_some(gate)
            })
            .collect();
        Ok(GatedTemplate { base, gates })
    }

    /// The underlying cloning template.
    pub fn base(&self) -> &CloningTemplate<T> {
        &self.base
    }

    /// The gate of tap `k`, if it has one.
    ///
    /// # Panics
    /// When `k` is not a tap index.
    pub fn gate(&self, k: usize) -> Option<&Array<bool, D>> {
        self.gates[k].as_ref()
    }
}

impl<T: Copy, D: Dimension> Template<T> for GatedTemplate<T, D> {
    fn offsets(&self) -> &Offsets {
        self.base.offsets()
    }
    fn weights(&self, k: usize) -> Weights<'_, T> {
        let weight = self.base.weight_values()[k];
        match &self.gates[k] {
            None => Weights::Cloning(weight),
            Some(gate) => Weights::Gated {
                weight,
                gate: gate.view().into_dyn(),
            },
        }
    }
}
