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
