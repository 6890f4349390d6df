//! Bad input gets a typed error that names the offending values, never a panic.

use cnn_core::{
    ActiveSet, Boundary, CloningTemplate, CoreError, Custom, DtCnnRule, Execution, FnRule,
    Integrator, MaxPlusRule, Moore, Neighbourhood, NetworkBuilder, Offsets, Output, RunError,
    SpaceVariantTemplate, Stepper, StepperExt, Stop, SumProduct, Synchronous, VonNeumann, Window,
    correlate,
};
use ndarray::{Array1, Array2, Array3, arr2};

fn unit() -> CloningTemplate<f64> {
    CloningTemplate::new(Moore(1).offsets(2).unwrap(), vec![1.0; 9]).unwrap()
}

#[test]
fn mismatched_shapes_name_both_shapes() {
    let rule = MaxPlusRule::new(&unit(), ndarray::Ix2(4, 5)).unwrap();
    let err = rule
        .clone()
        .with_gain(Array2::<f64>::zeros((5, 4)).view())
        .unwrap_err();
    assert_eq!(
        err,
        CoreError::ShapeMismatch {
            what: "gain u",
            expected: vec![4, 5],
            found: vec![5, 4]
        }
    );
    assert!(err.to_string().contains("[4, 5]") && err.to_string().contains("[5, 4]"));
    let err = Synchronous::new(
        rule,
        Array2::<f64>::zeros((3, 3)),
        Boundary::ZeroFlux,
        Execution::Serial,
    )
    .unwrap_err();
    assert_eq!(
        err,
        CoreError::ShapeMismatch {
            what: "rule",
            expected: vec![3, 3],
            found: vec![4, 5]
        }
    );

    let mut b = NetworkBuilder::new(ndarray::Ix2(2, 2), Execution::Serial).unwrap();
    let err = b
        .layer(
            Array2::zeros((2, 3)),
            Output::Saturation,
            Boundary::Fixed(0.0),
        )
        .unwrap_err();
    assert!(matches!(
        err,
        CoreError::ShapeMismatch {
            what: "initial state",
            ..
        }
    ));
    let l = b
        .layer(
            Array2::zeros((2, 2)),
            Output::Saturation,
            Boundary::Fixed(0.0),
        )
        .unwrap();
    let err = b
        .fixed(l, Array2::from_elem((1, 2), true).view())
        .unwrap_err();
    assert!(matches!(
        err,
        CoreError::ShapeMismatch {
            what: "fixed mask",
            ..
        }
    ));
    let err = b
        .control(
            l,
            &unit(),
            Array2::zeros((3, 3)).view(),
            Boundary::Fixed(0.0),
        )
        .unwrap_err();
    assert!(matches!(err, CoreError::ShapeMismatch { .. }));
    assert_eq!(
        b.feedback(l, 7, &unit()).unwrap_err(),
        CoreError::NoSuchLayer {
            index: 7,
            layers: 1
        }
    );

    let map = SpaceVariantTemplate::from_fn(Moore(1), ndarray::Ix2(3, 3), |_, _| 1.0).unwrap();
    let err = MaxPlusRule::new(&map, ndarray::Ix2(3, 4)).unwrap_err();
    assert_eq!(
        err,
        CoreError::ShapeMismatch {
            what: "space-variant weights",
            expected: vec![3, 4],
            found: vec![3, 3]
        }
    );
}

#[test]
fn even_and_empty_templates_are_rejected() {
    let err = CloningTemplate::from_dense(Array2::<f64>::zeros((2, 3)).view()).unwrap_err();
    assert_eq!(err, CoreError::EvenTemplate { shape: vec![2, 3] });
    assert_eq!(
        CloningTemplate::from_dense(Array2::<f64>::zeros((0, 3)).view()).unwrap_err(),
        CoreError::EmptyTemplate
    );
    assert_eq!(
        Offsets::new(2, Vec::<[isize; 2]>::new()).unwrap_err(),
        CoreError::EmptyTemplate
    );
    assert_eq!(
        CloningTemplate::new(Moore(1).offsets(2).unwrap(), vec![1.0; 8]).unwrap_err(),
        CoreError::WeightCount {
            expected: 9,
            found: 8
        }
    );
    assert!(matches!(
        Custom(&[[0isize, 1]]).offsets(3),
        Err(CoreError::DimensionMismatch {
            expected: 3,
            found: 2,
            ..
        })
    ));
}

#[test]
fn a_neighbourhood_wider_than_a_periodic_lattice_is_rejected() {
    let rule = DtCnnRule::new(
        &CloningTemplate::new(Moore(2).offsets(2).unwrap(), vec![0.1; 25]).unwrap(),
        Array2::zeros((8, 4)).view(),
        Output::Saturation,
    )
    .unwrap();
    let err = Synchronous::new(
        rule.clone(),
        Array2::zeros((8, 4)),
        Boundary::Periodic,
        Execution::Serial,
    )
    .unwrap_err();
    assert_eq!(
        err,
        CoreError::NeighbourhoodTooWide {
            axis: 1,
            width: 5,
            extent: 4
        }
    );
    // Other boundaries handle any width.
    assert!(
        Synchronous::new(
            rule,
            Array2::zeros((8, 4)),
            Boundary::ZeroFlux,
            Execution::Serial
        )
        .is_ok()
    );
}

#[test]
fn bad_time_steps_are_rejected() {
    for dt in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let mut b = NetworkBuilder::new(ndarray::Ix1(3), Execution::Serial).unwrap();
        b.layer(Array1::zeros(3), Output::Saturation, Boundary::Fixed(0.0))
            .unwrap();
        let err = b
            .build()
            .unwrap()
            .continuous(Integrator::Rk4, dt)
            .unwrap_err();
        assert!(matches!(err, CoreError::InvalidTimeStep { dt: d } if d.to_bits() == dt.to_bits()));
    }
    assert!(matches!(
        Stop::new(f64::NAN, 3),
        Err(CoreError::InvalidTolerance { .. })
    ));
    assert!(matches!(
        Stop::new(-1.0, 3),
        Err(CoreError::InvalidTolerance { .. })
    ));
}

#[test]
fn non_finite_weights_and_values_are_rejected() {
    // A NaN in a dense template is refused where it is given.
    let err = CloningTemplate::from_dense(
        arr2(&[[0.0, f64::NAN, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]).view(),
    )
    .unwrap_err();
    assert!(
        matches!(err, CoreError::NonFiniteWeight { tap: 1, ref offset, .. } if offset == &vec![-1, 0])
    );
    // +∞ is not the (max, +) zero, so it is rejected; −∞ means "no link" and is accepted.
    let plus = CloningTemplate::new(
        VonNeumann(1).offsets(2).unwrap(),
        vec![0.0, 0.0, f64::INFINITY, 0.0, 0.0],
    )
    .unwrap();
    assert!(matches!(
        MaxPlusRule::new(&plus, ndarray::Ix2(2, 2)),
        Err(CoreError::NonFiniteWeight { tap: 2, .. })
    ));
    let minus = CloningTemplate::new(
        VonNeumann(1).offsets(2).unwrap(),
        vec![0.0, 0.0, f64::NEG_INFINITY, 0.0, 0.0],
    )
    .unwrap();
    assert!(MaxPlusRule::new(&minus, ndarray::Ix2(2, 2)).is_ok());
    // −∞ is not the (+, ×) zero.
    assert!(matches!(
        DtCnnRule::new(&minus, Array2::zeros((2, 2)).view(), Output::Saturation),
        Err(CoreError::NonFiniteWeight { .. })
    ));

    let mut bias = Array2::zeros((2, 2));
    bias[(1, 0)] = f64::INFINITY;
    let err = DtCnnRule::new(&unit(), bias.view(), Output::Saturation).unwrap_err();
    assert_eq!(
        err,
        CoreError::NonFiniteValue {
            what: "bias map",
            cell: vec![1, 0],
            value: f64::INFINITY
        }
    );
}

#[test]
fn empty_lattices_are_rejected() {
    let err = Synchronous::new(
        DtCnnRule::new(&unit(), Array2::zeros((3, 3)).view(), Output::Saturation).unwrap(),
        Array2::<f64>::zeros((0, 3)),
        Boundary::ZeroFlux,
        Execution::Serial,
    )
    .unwrap_err();
    assert!(matches!(
        err,
        CoreError::ShapeMismatch { .. } | CoreError::EmptyLattice { .. }
    ));
    assert_eq!(
        NetworkBuilder::<f64, _>::new(ndarray::Ix3(2, 0, 2), Execution::Serial).unwrap_err(),
        CoreError::EmptyLattice {
            shape: vec![2, 0, 2]
        }
    );
    assert_eq!(
        MaxPlusRule::new(&unit(), ndarray::Ix2(0, 0)).unwrap_err(),
        CoreError::EmptyLattice { shape: vec![0, 0] }
    );
    assert!(
        NetworkBuilder::<f64, _>::new(ndarray::Ix2(2, 2), Execution::Serial)
            .unwrap()
            .build()
            .is_err()
    );
}

#[test]
fn divergence_names_the_step_and_the_cell() {
    // x(t+1) = 10·x: grows past f64::MAX after a few hundred steps, in the cell seeded largest.
    let t = CloningTemplate::centre(3, 10.0).unwrap();
    let rule = DtCnnRule::new(&t, Array3::zeros((2, 3, 4)).view(), Output::Identity).unwrap();
    let mut x = Array3::zeros((2, 3, 4));
    x[(1, 2, 3)] = 1.0;
    let mut sim = ActiveSet::new(rule, x, Boundary::Fixed(0.0)).unwrap();
    let err = sim
        .run_until_stable(&Stop::new(0.0, 1000).unwrap())
        .unwrap_err();
    assert_eq!(
        err,
        RunError::Diverged {
            step: 309,
            layer: 0,
            cell: vec![1, 2, 3],
            value: f64::INFINITY
        }
    );
    assert!(err.to_string().contains("step 309"));
}

#[test]
fn not_settling_carries_the_report() {
    // A blinker never settles.
    let life = cnn_core::FnRule::new(
        Moore(1).offsets(2).unwrap(),
        |alive: bool, w: &cnn_core::Window<'_, bool>| {
            let n = w.iter().filter(|&b| b).count() - usize::from(alive);
            n == 3 || (alive && n == 2)
        },
    );
    let mut board = Array2::from_elem((5, 5), false);
    board[(2, 1)] = true;
    board[(2, 2)] = true;
    board[(2, 3)] = true;
    let mut sim = Synchronous::new(life, board, Boundary::Fixed(false), Execution::Serial).unwrap();
    match sim.run_until_stable(&Stop::new(0.0, 7).unwrap()) {
        Err(RunError::NotSettled { report, stop }) => {
            assert_eq!(
                (report.steps, report.converged, stop.tolerance()),
                (7, false, 0.0)
            );
            assert_eq!(report.residual, 1.0);
        }
        other => panic!("expected NotSettled, got {other:?}"),
    }
    assert_eq!(sim.steps(), 7);
    // A blinker's picture changes every generation: it is never output-stable either, and
    // the error says when it last changed.
    let stop = Stop::new(0.0, 7).unwrap().with_output_stable(2.0).unwrap();
    match sim.run_until_stable(&stop) {
        Err(e @ RunError::NotSettled { .. }) => {
            let RunError::NotSettled { report, .. } = &e else {
                unreachable!()
            };
            assert_eq!((report.time, report.output_changed), (14.0, Some(14.0)));
            assert!(
                e.to_string()
                    .ends_with("the output changed at time 14 of 14 (window 2)"),
                "{e}"
            );
        }
        other => panic!("expected NotSettled, got {other:?}"),
    }
}

#[test]
fn observers_see_every_step_and_can_stop_the_run() {
    let t = CloningTemplate::centre(1, 0.5).unwrap();
    let rule = DtCnnRule::new(&t, Array1::zeros(4).view(), Output::Identity).unwrap();
    let mut sim = Synchronous::new(
        rule,
        Array1::from_elem(4, 1.0),
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap();
    let mut seen = Vec::new();
    let report = sim
        .run_observed(&Stop::new(0.0, 100).unwrap(), |s, r| {
            seen.push((s.steps(), r));
            if s.steps() == 3 {
                std::ops::ControlFlow::Break(())
            } else {
                std::ops::ControlFlow::Continue(())
            }
        })
        .unwrap();
    assert_eq!(seen, vec![(1, 0.5), (2, 0.25), (3, 0.125)]);
    assert!(!report.converged);
}

#[test]
fn huge_neighbourhoods_are_refused() {
    assert!(matches!(
        Moore(5000).offsets(2),
        Err(CoreError::TooLarge { .. })
    ));
    assert!(matches!(
        VonNeumann(usize::MAX).offsets(3),
        Err(CoreError::TooLarge { .. })
    ));
    assert!(matches!(
        Moore(3).offsets(40),
        Err(CoreError::TooLarge { .. })
    ));
    assert_eq!(Moore(2).offsets(3).unwrap().len(), 125);
}

/// A template or rule with another number of axes than the lattice it meets is named, with
/// both counts, wherever the two meet: a rule's schedule, a (max, +) rule's maps, a
/// correlation, a network link.
#[test]
fn templates_meet_lattices_of_their_own_dimension_only() {
    let three_d = CloningTemplate::new(Moore(1).offsets(3).unwrap(), vec![0.1; 27]).unwrap();
    let lattice = Array2::<f64>::zeros((4, 5));
    let mismatch = |e: CoreError| matches!(e, CoreError::DimensionMismatch { .. });
    assert!(mismatch(
        MaxPlusRule::new(&three_d, lattice.raw_dim()).unwrap_err()
    ));
    assert!(mismatch(
        DtCnnRule::new(&three_d, lattice.view(), Output::Saturation).unwrap_err()
    ));
    assert!(mismatch(
        correlate::<SumProduct, _, _>(
            &three_d,
            lattice.view(),
            Boundary::Fixed(0.0),
            Execution::Serial
        )
        .unwrap_err()
    ));
    let mut builder = NetworkBuilder::new(lattice.raw_dim(), Execution::Serial).unwrap();
    let layer = builder
        .layer(lattice.clone(), Output::Saturation, Boundary::ZeroFlux)
        .unwrap();
    assert!(mismatch(
        builder.feedback(layer, layer, &three_d).unwrap_err()
    ));
    let rule = FnRule::new(
        Moore(1).offsets(3).unwrap(),
        |x: f64, _: &Window<'_, f64>| x,
    );
    assert!(mismatch(
        Synchronous::new(rule, lattice, Boundary::Fixed(0.0), Execution::Serial).unwrap_err()
    ));
}
