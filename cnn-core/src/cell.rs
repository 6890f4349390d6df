//! What a lattice cell can hold.

use std::fmt::Debug;

/// A value stored in one cell of a lattice.
///
/// Required: [`Cell::distance`]. Floats (CNN states), integers and `bool` (automata) implement
/// it. The distance is what run control calls the *residual*: the largest distance between a
/// cell's old and new value in one step.
pub trait Cell: Copy + PartialEq + Debug + Send + Sync + 'static {
    /// How far apart two values are, as an `f64`. Equal values are at distance 0, including
    /// equal infinities.
    fn distance(self, other: Self) -> f64;

    /// The value as an `f64`, used in error messages. Defaults to 0 for non-numeric cells.
    fn to_f64(self) -> f64 {
        0.0
    }

    /// Whether the value is finite. Only floats can be anything else.
    fn is_finite(self) -> bool {
        true
    }

    /// The largest [`Cell::distance`] between `a[i]` and `b[i]`, NaN if any distance is NaN.
    /// Floats override it with a loop that vectorises, taking each difference in their own
    /// precision (within one rounding of `distance`, and never infinite between finite
    /// values).
    fn max_distance(a: &[Self], b: &[Self]) -> f64 {
        largest_distance(a, b)
    }
}

/// The largest [`Cell::distance`] between `a[i]` and `b[i]`, cell by cell, NaN sticky: the
/// default [`Cell::max_distance`], and the floats' exact fallback.
#[inline]
fn largest_distance<C: Cell>(a: &[C], b: &[C]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (&x, &y)| {
        crate::execution::max_residual(m, x.distance(y))
    })
}

macro_rules! float_cell {
    ($($t:ty),*) => {$(
        impl Cell for $t {
            #[inline]
            fn distance(self, other: Self) -> f64 {
                if self == other { 0.0 } else { (self as f64 - other as f64).abs() }
            }
            #[inline]
            fn to_f64(self) -> f64 { self as f64 }
            #[inline]
            fn is_finite(self) -> bool { <$t>::is_finite(self) }
            #[inline(always)]
            fn max_distance(a: &[Self], b: &[Self]) -> f64 {
                // Eight lanes, so that the loop vectorises; NaN is counted apart because a
                // vector max drops it. The differences are taken in the float's own
                // precision (so within one rounding of `distance`); where two finite values
                // are further apart than the type can say, the whole is taken again in f64,
                // so that finite states never differ by an infinity.
                const L: usize = 8;
                let mut m = [0.0 as $t; L];
                let mut nan = [0u32; L];
                let (ca, cb) = (a.chunks_exact(L), b.chunks_exact(L));
                let (ra, rb) = (ca.remainder(), cb.remainder());
                let d = |x: $t, y: $t| if x == y { 0.0 } else { (x - y).abs() };
                for (xa, xb) in ca.zip(cb) {
                    for l in 0..L {
                        let d = d(xa[l], xb[l]);
                        m[l] = if d > m[l] { d } else { m[l] };
                        nan[l] |= u32::from(d != d);
                    }
                }
                let mut best = m.iter().fold(0.0 as $t, |acc, &v| if v > acc { v } else { acc });
                let mut any_nan = nan.iter().any(|&n| n != 0);
                for (&x, &y) in ra.iter().zip(rb) {
                    let d = d(x, y);
                    best = if d > best { d } else { best };
                    any_nan |= d != d;
                }
                if any_nan {
                    f64::NAN
                } else if best == <$t>::INFINITY {
                    largest_distance(a, b)
                } else {
                    best as f64
                }
            }
        }
    )*};
}
float_cell!(f32, f64);

macro_rules! int_cell {
    ($($t:ty),*) => {$(
        impl Cell for $t {
            #[inline]
            fn distance(self, other: Self) -> f64 {
                (self as f64 - other as f64).abs()
            }
            #[inline]
            fn to_f64(self) -> f64 { self as f64 }
        }
    )*};
}
int_cell!(i8, i16, i32, i64, u8, u16, u32, u64, usize, isize);

impl Cell for bool {
    #[inline]
    fn distance(self, other: Self) -> f64 {
        f64::from(u8::from(self != other))
    }
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(u8::from(self))
    }
}

/// A floating-point CNN state: `f32` (the fast default) or `f64` (for accuracy tests).
///
/// Blanket-implemented for every [`num_traits::Float`] that is also a [`Cell`].
pub trait Real: num_traits::Float + num_traits::FromPrimitive + Cell + Default {}

impl<T: num_traits::Float + num_traits::FromPrimitive + Cell + Default> Real for T {}

/// Converts an `f64` constant into `T`.
///
/// Every `Real` represents every finite `f64` approximately (`f32` rounds), so this cannot
/// fail for the constants the engine uses.
#[inline]
pub(crate) fn real<T: Real>(x: f64) -> T {
    T::from_f64(x).unwrap_or_else(T::nan)
}
