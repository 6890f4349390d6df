//! [proptest](https://docs.rs/proptest) strategies for the engine's inputs (the `proptest`
//! feature): templates (random, symmetric, sign-symmetric, of any radius), lattices of a
//! given shape, boundaries (all of them, or those Chua and Yang's theorem covers), output functions, obstacle masks, and the non-finite numbers that
//! every entry point must refuse.
//!
//! Like proptest's own, the template strategies panic on parameters that describe nothing
//! (no axes, or more than 2²⁴ taps).
//!
//! ```
//! use cnn_core::strategy::{grid, symmetric_template};
//! use cnn_core::verify::symmetric;
//! use proptest::prelude::*;
//!
//! proptest!(|(a in symmetric_template(2, 1..=2, -1.0..=1.0, 1.5..=3.0), u in grid(2..8, 2..8, -1.0..=1.0))| {
//!     prop_assert!(symmetric(&a).is_ok());
//!     prop_assert!(u.nrows() >= 2 && u.ncols() < 8);
//! });
//! ```

use crate::boundary::Boundary;
use crate::neighbourhood::{Moore, Offsets};
use crate::output::Output;
use crate::template::CloningTemplate;
use ndarray::{Array2, ArrayD, IxDyn};
use proptest::prelude::*;
use std::ops::{Range, RangeInclusive};

/// The taps of `Moore(r)` in `ndim` axes, and for each tap the index of its mirror.
///
/// # Panics
/// For `ndim = 0` or more than 2²⁴ taps: strategy parameters, like proptest's own ranges,
/// are the test author's to get right.
fn taps(ndim: usize, r: usize) -> (Offsets, Vec<usize>) {
    let offsets = match Moore(r).offsets(ndim) {
        Ok(o) => o,
        Err(e) => panic!("template strategy with {ndim} axes and radius {r}: {e}"),
    };
    // The C-order list of a box symmetric about the origin, read backwards, is the same list
    // negated: tap k's mirror is tap n − 1 − k.
    let mirror = (0..offsets.len()).rev().collect();
    (offsets, mirror)
}

/// The template of `weights` on `offsets`, or `None` (a rejected case) if a weight range
/// given to the strategy reaches a non-finite value.
fn template_of(offsets: Offsets, weights: Vec<f64>) -> Option<CloningTemplate<f64>> {
    CloningTemplate::new(offsets, weights).ok()
}

/// A cloning template on `Moore(r)` in `ndim` axes, `r` drawn from `radius`, every weight
/// drawn independently from `weights`.
pub fn template(
    ndim: usize,
    radius: RangeInclusive<usize>,
    weights: RangeInclusive<f64>,
) -> impl Strategy<Value = CloningTemplate<f64>> {
    radius.prop_flat_map(move |r| {
        let (offsets, _) = taps(ndim, r);
        proptest::collection::vec(weights.clone(), offsets.len())
            .prop_filter_map("finite weights", move |w| template_of(offsets.clone(), w))
    })
}

/// A symmetric template, `a(k) = a(−k)`, with the centre drawn from `centre` (draw it above 1
/// for the binary-output theorem) and the other weights from `weights`.
pub fn symmetric_template(
    ndim: usize,
    radius: RangeInclusive<usize>,
    weights: RangeInclusive<f64>,
    centre: RangeInclusive<f64>,
) -> impl Strategy<Value = CloningTemplate<f64>> {
    radius.prop_flat_map(move |r| {
        let (offsets, mirror) = taps(ndim, r);
        (
            proptest::collection::vec(weights.clone(), offsets.len()),
            centre.clone(),
        )
            .prop_filter_map("finite weights", move |(w, c)| {
                let centre_tap = offsets.centre().unwrap_or(0);
                let sym = (0..w.len())
                    .map(|k| match k {
                        k if k == centre_tap => c,
                        k => w[k.min(mirror[k])],
                    })
                    .collect();
                template_of(offsets.clone(), sym)
            })
    })
}

/// A sign-symmetric template: `a(k)` and `a(−k)` have the same sign (or are both 0), with
/// magnitudes drawn independently from `magnitudes` (which should be non-negative).
pub fn sign_symmetric_template(
    ndim: usize,
    radius: RangeInclusive<usize>,
    magnitudes: RangeInclusive<f64>,
) -> impl Strategy<Value = CloningTemplate<f64>> {
    radius.prop_flat_map(move |r| {
        let (offsets, mirror) = taps(ndim, r);
        let n = offsets.len();
        (
            proptest::collection::vec(magnitudes.clone(), n),
            proptest::collection::vec(any::<bool>(), n),
        )
            .prop_filter_map("finite weights", move |(m, negative)| {
                let w = (0..n)
                    .map(|k| {
                        let sign = if negative[k.min(mirror[k])] {
                            -1.0
                        } else {
                            1.0
                        };
                        sign * m[k].abs()
                    })
                    .collect();
                template_of(offsets.clone(), w)
            })
    })
}

/// A lattice shape of `ndim` axes, each extent drawn from `extent`.
pub fn shape(ndim: usize, extent: Range<usize>) -> impl Strategy<Value = Vec<usize>> {
    proptest::collection::vec(extent, ndim)
}

/// A lattice of the given shape with values drawn from `values`.
pub fn lattice(
    shape: Vec<usize>,
    values: RangeInclusive<f64>,
) -> impl Strategy<Value = ArrayD<f64>> {
    let n: usize = shape.iter().product();
    proptest::collection::vec(values, n).prop_map(move |v| {
        // from_shape_fn visits the cells in C order: one drawn value each.
        let mut values = v.into_iter();
        ArrayD::from_shape_fn(IxDyn(&shape), |_| values.next().unwrap_or_default())
    })
}

/// A 2-D lattice of `rows × cols` cells (each drawn from its range) with values from `values`.
pub fn grid(
    rows: Range<usize>,
    cols: Range<usize>,
    values: RangeInclusive<f64>,
) -> impl Strategy<Value = Array2<f64>> {
    (rows, cols).prop_flat_map(move |(r, c)| {
        proptest::collection::vec(values.clone(), r * c)
            .prop_map(move |v| Array2::from_shape_fn((r, c), |(i, j)| v[i * c + j]))
    })
}

/// A binary image (black +1, white −1) of `rows × cols` cells.
pub fn binary_grid(rows: Range<usize>, cols: Range<usize>) -> impl Strategy<Value = Array2<f64>> {
    (rows, cols).prop_flat_map(|(r, c)| {
        proptest::collection::vec(any::<bool>(), r * c).prop_map(move |v| {
            Array2::from_shape_fn((r, c), |(i, j)| if v[i * c + j] { 1.0 } else { -1.0 })
        })
    })
}

/// An obstacle mask of `rows × cols` cells: `true` is free, each cell an obstacle with
/// probability `density`. Use it as the gain of a (max, +) rule.
pub fn free_mask(
    rows: Range<usize>,
    cols: Range<usize>,
    density: f64,
) -> impl Strategy<Value = Array2<bool>> {
    let p = density.clamp(0.0, 1.0);
    (rows, cols).prop_flat_map(move |(r, c)| {
        proptest::collection::vec(proptest::bool::weighted(1.0 - p), r * c)
            .prop_map(move |v| Array2::from_shape_fn((r, c), |(i, j)| v[i * c + j]))
    })
}

/// One of the three boundaries, a fixed value drawn from `values`.
pub fn boundary(values: RangeInclusive<f64>) -> impl Strategy<Value = Boundary<f64>> {
    prop_oneof![
        values.prop_map(Boundary::Fixed),
        Just(Boundary::ZeroFlux),
        Just(Boundary::Periodic),
    ]
}

/// A boundary under which Chua and Yang's theorem covers every symmetric template: a fixed
/// value drawn from `values`, or the torus. A zero-flux edge folds taps onto the edge cells,
/// and the coupling it makes stays symmetric only for some templates
/// ([`crate::verify::Energy::symmetric`] tells which), so a property that rests on the
/// theorem draws from here rather than from [`boundary`].
pub fn boundary_covered(values: RangeInclusive<f64>) -> impl Strategy<Value = Boundary<f64>> {
    prop_oneof![values.prop_map(Boundary::Fixed), Just(Boundary::Periodic)]
}

/// Any output function, gains drawn from 0.1..=10.
pub fn output() -> impl Strategy<Value = Output> {
    prop_oneof![
        Just(Output::Saturation),
        Just(Output::Identity),
        Just(Output::Abs),
        Just(Output::Sign),
        Just(Output::Step),
        (0.1..=10.0f64).prop_map(|gain| Output::Sigmoid { gain }),
        (0.1..=10.0f64).prop_map(|gain| Output::Tanh { gain }),
    ]
}

/// NaN, +∞ or −∞: what every float argument must refuse with a named error.
pub fn non_finite() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}
