//! Boundary conditions against an independent index oracle, and a shift around a torus.

use cnn_testkit as common;

use cnn_core::{
    Boundary, CloningTemplate, DtCnnRule, Execution, Offsets, Output, Stepper, SumProduct,
    Synchronous, correlate,
};
use ndarray::{Array2, ArrayD, Dimension, IxDyn};
use proptest::prelude::*;

/// What the cell at `coords + offset` reads, written from the definitions, not the engine.
fn oracle(src: &ArrayD<f64>, coords: &[usize], offset: &[isize], boundary: Boundary<f64>) -> f64 {
    let mut at = Vec::new();
    for ((&c, &o), &n) in coords.iter().zip(offset).zip(src.shape()) {
        let q = c as isize + o;
        let n = n as isize;
        let mapped = if (0..n).contains(&q) {
            q
        } else {
            match boundary {
                Boundary::Fixed(v) => return v,
                Boundary::ZeroFlux => q.clamp(0, n - 1),
                Boundary::Periodic => ((q % n) + n) % n,
                _ => unreachable!(),
            }
        };
        at.push(mapped as usize);
    }
    src[IxDyn(&at)]
}

fn boundary_strategy() -> impl Strategy<Value = Boundary<f64>> {
    prop_oneof![
        (-3.0f64..3.0).prop_map(Boundary::Fixed),
        Just(Boundary::ZeroFlux),
        Just(Boundary::Periodic)
    ]
}

proptest! {
    /// A single-tap template reads exactly what the boundary says, on 1-, 2- and 3-D lattices.
    #[test]
    fn one_tap_reads_what_the_boundary_defines(
        (src, offset) in common::arbitrary_shape(3, 7).prop_flat_map(|shape| {
            let ndim = shape.len();
            (common::arbitrary_lattice(shape, -1.0, 1.0), prop::collection::vec(-2isize..=2, ndim))
        }),
        boundary in boundary_strategy(),
        parallel in any::<bool>(),
    ) {
        let ndim = src.ndim();
        let template = CloningTemplate::new(Offsets::new(ndim, [offset.clone()]).unwrap(), vec![1.0]).unwrap();
        let exec = if parallel { Execution::Parallel } else { Execution::Serial };
        let result = correlate::<SumProduct, _, _>(&template, src.view(), boundary, exec);
        let too_wide = matches!(boundary, Boundary::Periodic)
            && offset.iter().zip(src.shape()).any(|(o, &n)| 2 * o.unsigned_abs() + 1 > n);
        if too_wide {
            let is_too_wide = matches!(result, Err(cnn_core::CoreError::NeighbourhoodTooWide { .. }));
            prop_assert!(is_too_wide);
        } else {
            let out = result.unwrap();
            for (index, &v) in out.indexed_iter() {
                prop_assert_eq!(v, oracle(&src, index.slice(), &offset, boundary));
            }
        }
    }
}

#[test]
fn zero_flux_replicates_the_edge() {
    let src = Array2::from_shape_fn((3, 4), |(i, j)| (10 * i + j) as f64);
    let east = CloningTemplate::new(Offsets::new(2, [[0isize, 2]]).unwrap(), vec![1.0]).unwrap();
    let out =
        correlate::<SumProduct, _, _>(&east, src.view(), Boundary::ZeroFlux, Execution::Serial)
            .unwrap();
    // Columns 2 and 3 read beyond the east edge and see column 3.
    assert_eq!(out.row(1).to_vec(), vec![12.0, 13.0, 13.0, 13.0]);
}

#[test]
fn fixed_supplies_the_constant() {
    let src = Array2::from_elem((2, 2), 1.0);
    let box3 = CloningTemplate::new(cnn_core::Moore(1).offsets(2).unwrap(), vec![1.0; 9]).unwrap();
    let out =
        correlate::<SumProduct, _, _>(&box3, src.view(), Boundary::Fixed(-0.5), Execution::Serial)
            .unwrap();
    // Every cell of a 2×2 lattice sees its 4 lattice cells and 5 virtual ones.
    assert!(out.iter().all(|&v| v == 4.0 - 2.5));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    /// A shift template carries a pattern around the torus: after k steps it is the pattern
    /// rolled by k, and after one full turn it is back where it started.
    #[test]
    fn periodic_shift_goes_around_the_torus(
        pattern in (3usize..9, 3usize..9).prop_flat_map(|(r, c)| common::arbitrary_lattice(vec![r, c], -1.0, 1.0)),
        diagonal in any::<bool>(),
        parallel in any::<bool>(),
    ) {
        let (rows, cols) = (pattern.shape()[0], pattern.shape()[1]);
        let pattern = pattern.into_dimensionality::<ndarray::Ix2>().unwrap();
        // x'(i, j) = x(i − di, j − 1): the pattern moves east (and south when diagonal).
        let di = isize::from(diagonal);
        let a = CloningTemplate::new(Offsets::new(2, [[-di, -1]]).unwrap(), vec![1.0]).unwrap();
        let rule = DtCnnRule::new(&a, Array2::zeros((rows, cols)).view(), Output::Identity).unwrap();
        let exec = if parallel { Execution::Parallel } else { Execution::Serial };
        let mut sim = Synchronous::new(rule, pattern.clone(), Boundary::Periodic, exec).unwrap();
        let turn = if diagonal { num_integer_lcm(rows, cols) } else { cols };
        for k in 1..=turn {
            sim.step();
            let expected = Array2::from_shape_fn((rows, cols), |(i, j)| {
                pattern[((i + rows * k - di as usize * k) % rows, (j + cols * k - k) % cols)]
            });
            prop_assert_eq!(sim.state(), expected.view());
        }
        prop_assert_eq!(sim.state(), pattern.view());
    }
}

fn num_integer_lcm(a: usize, b: usize) -> usize {
    fn gcd(a: usize, b: usize) -> usize {
        if b == 0 { a } else { gcd(b, a % b) }
    }
    a / gcd(a, b) * b
}
