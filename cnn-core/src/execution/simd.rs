//! The run-time choice of vector instructions for the row kernels.

/// Runs `f` compiled for the widest vector instructions this CPU has (chosen at run time:
/// AVX-512 or AVX2 on x86-64; plain code without the `simd` feature). Only code inlined into
/// `f` is widened, so the row kernels it runs are `#[inline(always)]` down to their
/// arithmetic.
#[inline(always)]
pub(crate) fn vectorised<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(all(feature = "simd", test))]
    match LEVEL.get() {
        Level::Scalar => return f(),
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => {
            if let Some(avx2) = pulp::x86::V3::try_new() {
                return avx2.vectorize(f);
            }
        }
        _ => {}
    }
    #[cfg(feature = "simd")]
    {
        pulp::Arch::new().dispatch(f)
    }
    #[cfg(not(feature = "simd"))]
    {
        f()
    }
}

/// Which compiled copy of the kernels [`vectorised`] runs, for the tests that compare the
/// copies with each other.
#[cfg(all(feature = "simd", test))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    /// The widest the CPU has (what users get).
    Widest,
    /// The AVX2 copy, where the CPU has it (on an AVX-512 CPU, the copy others get).
    Avx2,
    /// The plain scalar copy.
    Scalar,
}

#[cfg(all(feature = "simd", test))]
thread_local! {
    /// Set by the tests that compare the vectorised kernels with their scalar twins.
    pub(crate) static LEVEL: std::cell::Cell<Level> = const { std::cell::Cell::new(Level::Widest) };
}
