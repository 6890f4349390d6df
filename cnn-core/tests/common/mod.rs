//! What the engine's test files share.

use cnn_core::{Boundaries, Boundary, ChuaYang, CloningTemplate, CoreError, Execution, Output};
use ndarray::Array2;

/// The Chua–Yang network of `a`, `b`, `z` on input `u` from `x0`, serial, with the state
/// boundary `state` and a zero input boundary.
pub fn network(
    a: &CloningTemplate<f64>,
    b: &CloningTemplate<f64>,
    z: f64,
    u: &Array2<f64>,
    x0: Array2<f64>,
    state: Boundary<f64>,
    output: Output,
) -> cnn_core::Network<f64, ndarray::Ix2> {
    ChuaYang {
        a: a.clone(),
        b: b.clone(),
        z,
    }
    .network(
        u.view(),
        x0,
        Boundaries {
            state,
            input: Boundary::Fixed(0.0),
        },
        output,
        Execution::Serial,
    )
    .unwrap()
}

/// Asserts that `r` is [`CoreError::Unsupported`] and that its message says `reason`.
#[allow(dead_code)] // only the files of the sparse integrators refuse networks
pub fn assert_unsupported<S>(r: Result<S, CoreError>, reason: &str) {
    match r {
        Err(e @ CoreError::Unsupported { .. }) => {
            assert!(e.to_string().contains(reason), "{e}")
        }
        Err(e) => panic!("expected Unsupported, got {e}"),
        Ok(_) => panic!("expected Unsupported"),
    }
}
