//! Output functions `y = f(x)`.

use crate::cell::{Real, real};

/// The output nonlinearity of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub enum Output {
    /// The standard piecewise-linear saturation `f(x) = ½(|x+1| − |x−1|)`: x clamped to [−1, 1].
    #[default]
    Saturation,
    /// `f(x) = x`.
    Identity,
    /// `f(x) = |x|`, as in the paper's eq. 10.
    Abs,
    /// The hard limiter: +1 for `x > 0`, −1 for `x < 0`, and 0 at 0.
    Sign,
    /// The hard limiter with `f(0) = +1`, as DT-CNNs such as CANDY's `LIFE_DT` assume.
    Step,
    /// The logistic sigmoid rescaled to (−1, 1): `2/(1 + e^(−gain·x)) − 1`.
    Sigmoid {
        /// The slope parameter (1 gives slope ½ at 0).
        gain: f64,
    },
    /// `tanh(gain·x)`.
    Tanh {
        /// The slope at 0.
        gain: f64,
    },
}

impl Output {
    /// Checks that the gain of a sigmoid or tanh output is finite.
    ///
    /// # Errors
    /// [`crate::CoreError::NonFiniteSetting`] naming the gain.
    pub fn check(self) -> Result<(), crate::CoreError> {
        match self {
            Output::Sigmoid { gain } | Output::Tanh { gain } if !gain.is_finite() => {
                Err(crate::CoreError::NonFiniteSetting {
                    what: "output gain",
                    value: gain,
                })
            }
            _ => Ok(()),
        }
    }

    /// Applies the output function to one value.
    #[inline]
    pub fn apply<T: Real>(self, x: T) -> T {
        let one = T::one();
        match self {
            Output::Saturation => {
                // clamp without branches on NaN semantics: NaN stays NaN.
                if x > one {
                    one
                } else if x < -one {
                    -one
                } else {
                    x
                }
            }
            Output::Identity => x,
            Output::Abs => x.abs(),
            Output::Sign => {
                if x > T::zero() {
                    one
                } else if x < T::zero() {
                    -one
                } else {
                    x
                }
            }
            Output::Step => {
                if x >= T::zero() {
                    one
                } else if x < T::zero() {
                    -one
                } else {
                    x
                }
            }
            Output::Sigmoid { gain } => {
                let two = one + one;
                two / (one + (-real::<T>(gain) * x).exp()) - one
            }
            Output::Tanh { gain } => (real::<T>(gain) * x).tanh(),
        }
    }

    /// Applies the output function to a whole slice, `out[i] = f(x[i])`.
    ///
    /// The loop is specialised per variant so that it vectorises.
    #[inline(always)]
    pub fn apply_slice<T: Real>(self, x: &[T], out: &mut [T]) {
        // Generic, not `&dyn Fn`, so that the variant's function is inlined into the loop
        // (Sign and Step then vectorise; Sigmoid and Tanh call libm per cell either way).
        #[inline(always)]
        fn each<T: Copy>(x: &[T], out: &mut [T], f: impl Fn(T) -> T) {
            for (o, &v) in out.iter_mut().zip(x) {
                *o = f(v);
            }
        }
        match self {
            Output::Identity => out.copy_from_slice(x),
            Output::Abs => {
                for (o, &v) in out.iter_mut().zip(x) {
                    *o = v.abs();
                }
            }
            Output::Saturation => {
                for (o, &v) in out.iter_mut().zip(x) {
                    *o = saturate(v);
                }
            }
            other => each(x, out, |v| other.apply(v)),
        }
    }
}

/// [`Output::Saturation`]: `apply`'s clamp as two independent selects, each of which is one
/// vector min or max whose NaN operand is the one it returns, so that NaN passes through
/// (the nested form took compares and blends, the largest share of a banded RK4 step).
#[inline(always)]
pub(crate) fn saturate<T: Real>(v: T) -> T {
    let one = T::one();
    let low = if one < v { one } else { v };
    if -one > low { -one } else { low }
}
