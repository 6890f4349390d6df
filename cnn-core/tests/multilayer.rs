//! A multi-layer DT-CNN: the 3-layer Game of Life of CANDY's `LIFE_DT.tem` (its template values
//! are restated here) agrees with B3/S23 generation by generation (the test kit's plain loops,
//! not the engine's automata).

use cnn_core::{
    Boundary, CloningTemplate, Execution, Moore, NetworkBuilder, Output, Stepper, Synchronous,
};
use ndarray::{Array2, arr2};
use proptest::prelude::*;

fn life_network(board: &Array2<bool>, exec: Execution) -> cnn_core::Discrete<f64, ndarray::Ix2> {
    let dim = board.raw_dim();
    let dead = Boundary::Fixed(-1.0);
    let mut b = NetworkBuilder::new(dim, exec).unwrap();
    let l1 = b
        .layer(Array2::from_elem(dim, -1.0), Output::Sign, dead)
        .unwrap();
    let l2 = b
        .layer(Array2::from_elem(dim, -1.0), Output::Sign, dead)
        .unwrap();
    let l3 = b
        .layer(
            board.mapv(|a| if a { 1.0 } else { -1.0 }),
            Output::Sign,
            dead,
        )
        .unwrap();
    let all = |v: f64| CloningTemplate::new(Moore(1).offsets(2).unwrap(), vec![v; 9]).unwrap();
    let mut ring = vec![-0.6; 9];
    ring[4] = 0.0;
    let centre = CloningTemplate::from_dense(
        arr2(&[[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]).view(),
    )
    .unwrap();
    b.feedback(l1, l3, &all(0.3))
        .unwrap()
        .bias(l1, 1.0)
        .unwrap();
    b.feedback(
        l2,
        l3,
        &CloningTemplate::new(Moore(1).offsets(2).unwrap(), ring).unwrap(),
    )
    .unwrap()
    .bias(l2, -0.8)
    .unwrap();
    b.feedback(l3, l1, &centre)
        .unwrap()
        .feedback(l3, l2, &centre)
        .unwrap()
        .bias(l3, -1.5)
        .unwrap();
    b.build().unwrap().discrete()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn three_layer_dt_cnn_plays_life(
        (rows, cols, cells) in (3usize..20, 3usize..20).prop_flat_map(|(r, c)| (Just(r), Just(c), prop::collection::vec(prop::bool::weighted(0.35), r * c))),
        parallel in any::<bool>(),
    ) {
        let board = Array2::from_shape_vec((rows, cols), cells).unwrap();
        let exec = if parallel { Execution::Parallel } else { Execution::Serial };
        let mut cnn = life_network(&board, exec);
        let mut expected = board;
        for generation in 1..=12 {
            cnn.step();
            cnn.step();
            expected = cnn_testkit::life_generation(expected.view());
            let cnn_board = cnn.output(2).unwrap().mapv(|y| y > 0.0);
            prop_assert_eq!(cnn_board, expected.clone(), "generation {}", generation);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    /// A discrete network whose feedback is the centre tap alone (a halo of radius 0)
    /// computes what the DT-CNN rule on the synchronous schedule computes, bit for bit.
    #[test]
    fn centre_only_feedback_matches_the_dt_cnn_rule(
        a in -3.0f64..3.0,
        seed in prop::collection::vec(-2.0f64..2.0, 60),
        bias in prop::collection::vec(-1.0f64..1.0, 60),
    ) {
        use cnn_core::DtCnnRule;
        let x0 = Array2::from_shape_vec((6, 10), seed).unwrap();
        let w = Array2::from_shape_vec((6, 10), bias).unwrap();
        let centre = CloningTemplate::centre(2, a).unwrap();
        let mut b = NetworkBuilder::new(x0.raw_dim(), Execution::Serial).unwrap();
        let l = b.layer(x0.clone(), Output::Saturation, Boundary::ZeroFlux).unwrap();
        b.feedback(l, l, &centre).unwrap().bias_map(l, w.view()).unwrap();
        let mut net = b.build().unwrap().discrete();
        let rule = DtCnnRule::new(&centre, w.view(), Output::Saturation).unwrap();
        let mut dt = Synchronous::new(rule, x0, Boundary::ZeroFlux, Execution::Serial).unwrap();
        for _ in 0..5 {
            net.step();
            dt.step();
            let (p, q) = (net.state(0).unwrap().mapv(f64::to_bits), dt.state().mapv(f64::to_bits));
            prop_assert_eq!(p, q);
        }
    }
}
