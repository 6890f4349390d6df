//! Numbers never lie quietly: NaN and infinity are refused where they come in, and a state that
//! becomes non-finite ends every kind of run with an error, never with "converged".

use cnn_core::{
    ActiveSet, Boundary, CloningTemplate, CoreError, DtCnnRule, Execution, FnRule, Integrator,
    Moore, NetworkBuilder, Ordered, Output, RunError, StepperExt, Stop, Synchronous,
};
use ndarray::Array2;

const BAD: [f64; 3] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

fn centre(w: f64) -> CloningTemplate<f64> {
    CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        if o == [0, 0] { w } else { 0.0 }
    })
}

#[test]
fn non_finite_settings_are_refused_with_their_name() {
    for bad in BAD {
        let mut b = NetworkBuilder::new(ndarray::Ix2(3, 3), Execution::Serial).unwrap();
        for output in [Output::Tanh { gain: bad }, Output::Sigmoid { gain: bad }] {
            let e = b.layer(Array2::zeros((3, 3)), output, Boundary::Fixed(0.0));
            assert!(
                matches!(
                    e,
                    Err(CoreError::NonFiniteSetting {
                        what: "output gain",
                        ..
                    })
                ),
                "{e:?}"
            );
            let e = DtCnnRule::new(&centre(1.0), Array2::<f64>::zeros((3, 3)).view(), output);
            assert!(
                matches!(e, Err(CoreError::NonFiniteSetting { .. })),
                "{e:?}"
            );
        }
        let e = b.layer(
            Array2::zeros((3, 3)),
            Output::Saturation,
            Boundary::Fixed(bad),
        );
        assert!(
            matches!(
                e,
                Err(CoreError::NonFiniteSetting {
                    what: "fixed boundary value",
                    ..
                })
            ),
            "{e:?}"
        );
        let l = b
            .layer(
                Array2::zeros((3, 3)),
                Output::Saturation,
                Boundary::Fixed(0.0),
            )
            .unwrap();
        let e = b.bias(l, bad).map(|_| ());
        assert!(
            matches!(e, Err(CoreError::NonFiniteSetting { what: "bias z", .. })),
            "{e:?}"
        );
        assert!(!e.unwrap_err().to_string().contains("cell"));
        if bad == f64::NEG_INFINITY {
            continue; // −∞ is the (max, +) zero: a schedule's boundary may be "nothing outside".
        }
        let rule = DtCnnRule::new(
            &centre(1.0),
            Array2::<f64>::zeros((3, 3)).view(),
            Output::Sign,
        )
        .unwrap();
        let e = Synchronous::new(
            rule.clone(),
            Array2::zeros((3, 3)),
            Boundary::Fixed(bad),
            Execution::Serial,
        );
        assert!(
            matches!(e, Err(CoreError::NonFiniteSetting { .. })),
            "{e:?}"
        );
        let e = ActiveSet::new(rule, Array2::zeros((3, 3)), Boundary::Fixed(bad));
        assert!(
            matches!(e, Err(CoreError::NonFiniteSetting { .. })),
            "{e:?}"
        );
        let a = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
            if o == [0, 0] { 0.0 } else { -1.0 }
        });
        let mp = cnn_core::MaxPlusRule::new(&a, ndarray::Ix2(3, 3)).unwrap();
        let e = Ordered::new(
            mp,
            Array2::zeros((3, 3)),
            Boundary::Fixed(bad),
            Execution::Serial,
        );
        assert!(
            matches!(e, Err(CoreError::NonFiniteSetting { .. })),
            "{e:?}"
        );
    }
}

/// A rule that writes NaN into one cell: no schedule may call that converged.
#[test]
fn a_nan_in_one_cell_is_divergence_under_every_schedule() {
    let poison = FnRule::new(
        Moore(1).offsets(2).unwrap(),
        |x: f64, w: &cnn_core::Window<'_, f64>| {
            if w.cell() == 7 { f64::NAN } else { x }
        },
    );
    let stop = Stop::new(0.0, 100).unwrap();
    for exec in [Execution::Serial, Execution::Parallel] {
        let mut s =
            Synchronous::new(&poison, Array2::zeros((4, 5)), Boundary::Fixed(0.0), exec).unwrap();
        match s.run_until_stable(&stop) {
            Err(RunError::Diverged { step: 1, cell, .. }) => assert_eq!(cell, vec![1, 2]),
            other => panic!("{exec:?}: {other:?}"),
        }
    }
    let mut s = ActiveSet::new(&poison, Array2::zeros((4, 5)), Boundary::Fixed(0.0)).unwrap();
    match s.run_until_stable(&stop) {
        Err(RunError::Diverged { step: 1, cell, .. }) => assert_eq!(cell, vec![1, 2]),
        other => panic!("active set: {other:?}"),
    }
}

/// dx/dt = −x + 2x + 0.5 grows without bound: every integrator and the discrete mode must end
/// in an error, never in a settled report.
#[test]
fn a_state_that_overflows_is_divergence_under_every_integrator() {
    let mut b = NetworkBuilder::new(ndarray::Ix2(3, 3), Execution::Serial).unwrap();
    let l = b
        .layer(
            Array2::zeros((3, 3)),
            Output::Identity,
            Boundary::Fixed(0.0),
        )
        .unwrap();
    b.feedback(l, l, &centre(2.0)).unwrap();
    b.bias(l, 0.5).unwrap();
    let net = b.build().unwrap();
    let stop = Stop::new(1e-9, 1_000_000).unwrap();
    for integrator in [Integrator::Euler, Integrator::Rk4, Integrator::Dopri5] {
        let mut sim = net.clone().continuous(integrator, 0.5).unwrap();
        let r = sim.run_until_stable(&stop);
        assert!(
            matches!(r, Err(RunError::Diverged { .. })),
            "{integrator:?}: {r:?}"
        );
    }
    let mut sim = net.clone().discrete();
    let r = sim.run_until_stable(&stop);
    assert!(
        matches!(r, Err(RunError::Diverged { .. })),
        "discrete: {r:?}"
    );
    let mut sim = net.continuous(Integrator::Rk4, 0.1).unwrap();
    for bad in BAD {
        assert!(matches!(
            sim.advance_to(bad),
            Err(RunError::Setting(CoreError::NonFiniteSetting { .. }))
        ));
    }
}

/// Messages that say what is wrong, not something near it.
#[test]
fn errors_name_what_is_wrong() {
    use cnn_core::{Boundaries, ChuaYang, Network, bias_map};
    // A dense template: NaN and +∞ are refused where the weight is given; −∞ is "no link".
    for bad in [f64::NAN, f64::INFINITY] {
        let dense = ndarray::arr2(&[[0.0, 1.0, 0.0], [1.0, bad, 1.0], [0.0, 1.0, 0.0]]);
        match CloningTemplate::from_dense(dense.view()) {
            Err(CoreError::NonFiniteWeight { tap: 4, offset, .. }) => {
                assert_eq!(offset, vec![0, 0])
            }
            other => panic!("{other:?}"),
        }
    }
    let dense = ndarray::arr2(&[[f64::NEG_INFINITY, 0.0, 0.0]]);
    assert!(CloningTemplate::from_dense(dense.view()).is_ok());
    // A network without layers.
    let b = NetworkBuilder::<f64, _>::new(ndarray::Ix2(3, 3), Execution::Serial).unwrap();
    let e: Result<Network<f64, _>, _> = b.build();
    assert_eq!(e.unwrap_err(), CoreError::NoLayers);
    // A zero integration tolerance is refused as "> 0", not ">= 0".
    let mut b = NetworkBuilder::new(ndarray::Ix2(3, 3), Execution::Serial).unwrap();
    b.layer(
        Array2::zeros((3, 3)),
        Output::Saturation,
        Boundary::Fixed(0.0),
    )
    .unwrap();
    let sim = b
        .build()
        .unwrap()
        .continuous(Integrator::Dopri5, 0.1)
        .unwrap();
    let e = sim.with_tolerance(0.0).unwrap_err();
    assert!(e.to_string().contains("> 0"), "{e}");
    // A wrong-shaped initial state is named as the initial state, not as the input u.
    let cy = ChuaYang {
        a: centre(2.0),
        b: centre(1.0),
        z: 0.0,
    };
    let e = cy
        .network(
            Array2::<f64>::zeros((4, 4)).view(),
            Array2::zeros((3, 3)),
            Boundaries::both(Boundary::Fixed(0.0)),
            Output::Saturation,
            Execution::Serial,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            CoreError::ShapeMismatch {
                what: "initial state",
                ..
            }
        ),
        "{e:?}"
    );
    // A non-finite input is named as the input u.
    let mut u = Array2::<f64>::zeros((3, 3));
    u[(1, 2)] = f64::NAN;
    let e = bias_map(
        &centre(1.0),
        u.view(),
        0.0,
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap_err();
    assert!(
        matches!(e, CoreError::NonFiniteValue { what: "input u", ref cell, .. } if cell == &vec![1, 2]),
        "{e:?}"
    );
}

mod runs {
    use super::*;
    use proptest::prelude::*;

    fn weight() -> impl Strategy<Value = f64> {
        prop_oneof![
            6 => -3.0f64..3.0,
            1 => Just(1e200),
            1 => Just(-1e200),
            1 => Just(1e300),
        ]
    }

    fn output() -> impl Strategy<Value = Output> {
        prop_oneof![
            Just(Output::Saturation),
            Just(Output::Identity),
            Just(Output::Abs),
            (0.5f64..5.0).prop_map(|gain| Output::Tanh { gain }),
            (0.5f64..5.0).prop_map(|gain| Output::Sigmoid { gain }),
        ]
    }

    fn boundary() -> impl Strategy<Value = Boundary<f64>> {
        prop_oneof![
            (-2.0f64..2.0).prop_map(Boundary::Fixed),
            Just(Boundary::ZeroFlux),
            Just(Boundary::Periodic)
        ]
    }

    /// Ok (or "did not settle") only with a finite state; a report that says converged has
    /// its residual within the tolerance.
    fn honest<'a>(
        r: Result<cnn_core::Report, RunError>,
        mut state: impl Iterator<Item = &'a f64>,
        what: &str,
    ) -> Result<(), TestCaseError> {
        match r {
            Ok(rep) => {
                prop_assert!(
                    state.all(|x| x.is_finite()),
                    "{}: Ok with a non-finite state",
                    what
                );
                prop_assert!(
                    !rep.converged || rep.residual <= 1e-9,
                    "{}: {:?}",
                    what,
                    rep
                );
            }
            Err(RunError::NotSettled { .. }) => {
                prop_assert!(
                    state.all(|x| x.is_finite()),
                    "{}: NotSettled with a non-finite state",
                    what
                )
            }
            Err(_) => {}
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(60))]

        /// Templates with weights that overflow: every integrator, the discrete mode, both
        /// executions and both dense schedules either settle on a finite state or say they
        /// diverged.
        #[test]
        fn no_run_returns_ok_with_a_non_finite_state(
            weights in prop::collection::vec(weight(), 9),
            bias in -2.0f64..2.0,
            x0 in prop::collection::vec(-2.0f64..2.0, 16),
            output in output(),
            boundary in boundary(),
        ) {
            let a = CloningTemplate::new(Moore(1).offsets(2).unwrap(), weights).unwrap();
            let x0 = Array2::from_shape_vec((4, 4), x0).unwrap();
            let stop = Stop::new(1e-9, 300).unwrap();
            for exec in [Execution::Serial, Execution::Parallel] {
                let mut b = NetworkBuilder::new(ndarray::Ix2(4, 4), exec).unwrap();
                let l = b.layer(x0.clone(), output, boundary).unwrap();
                b.feedback(l, l, &a).unwrap();
                b.bias(l, bias).unwrap();
                let net = b.build().unwrap();
                for integrator in [Integrator::Euler, Integrator::Rk4, Integrator::Dopri5] {
                    let mut sim = net.clone().continuous(integrator, 0.1).unwrap();
                    let r = sim.run_until_stable(&stop);
                    honest(r, sim.state(0).unwrap().iter(), &format!("{integrator:?} {exec:?}"))?;
                }
                let mut sim = net.discrete();
                let r = sim.run_until_stable(&stop);
                honest(r, sim.state(0).unwrap().iter(), &format!("discrete {exec:?}"))?;
                let rule = DtCnnRule::new(&a, Array2::from_elem((4, 4), bias).view(), output).unwrap();
                let mut s = Synchronous::new(rule.clone(), x0.clone(), boundary, exec).unwrap();
                let r = s.run_until_stable(&stop);
                honest(r, s.state().iter(), &format!("synchronous {exec:?}"))?;
                let mut s = ActiveSet::new(rule, x0.clone(), boundary).unwrap();
                let r = s.run_until_stable(&stop);
                honest(r, s.state().iter(), "active set")?;
            }
        }
    }
}

/// One cell, a = 2, z = 0.5, x(0) = 0.5, equilibrium 2.5. Whatever an
/// integrator reports as converged is within the stop tolerance of the equilibrium (the cell
/// relaxes at rate 1 there, so |x − 2.5| = |dx/dt|).
#[test]
fn converged_means_at_the_equilibrium_for_every_integrator() {
    let mut b = NetworkBuilder::new(ndarray::Ix2(1, 1), Execution::Serial).unwrap();
    let l = b
        .layer(
            Array2::from_elem((1, 1), 0.5),
            Output::Saturation,
            Boundary::Fixed(0.0),
        )
        .unwrap();
    b.feedback(l, l, &centre(2.0)).unwrap();
    b.bias(l, 0.5).unwrap();
    let net = b.build().unwrap();
    let tol = 1e-9;
    for integrator in [Integrator::Euler, Integrator::Rk4, Integrator::Dopri5] {
        let mut sim = net.clone().continuous(integrator, 0.1).unwrap();
        let report = sim
            .run_until_stable(&Stop::new(tol, 100_000).unwrap())
            .unwrap();
        let x = sim.state(0).unwrap()[(0, 0)];
        assert!(report.converged, "{integrator:?}: {report:?}");
        assert!(
            (x - 2.5).abs() <= tol,
            "{integrator:?}: x = {x}, {report:?}"
        );
    }
    // Without a bound on the step, Dopri5 stretches its steps to t ≈ 2 000 and calls a
    // state 2.8·10⁻⁶ away converged; the bound keeps the step at most 1.
    let mut sim = net.clone().continuous(Integrator::Dopri5, 0.1).unwrap();
    sim.run_until_stable(&Stop::new(tol, 100_000).unwrap())
        .unwrap();
    assert!(sim.dt() <= 1.0 && sim.time() < 100.0, "t = {}", sim.time());
    assert!(matches!(
        net.clone()
            .continuous(Integrator::Dopri5, 0.1)
            .unwrap()
            .with_max_step(f64::NAN),
        Err(CoreError::InvalidTolerance {
            what: "max_step",
            ..
        })
    ));
    // A tolerance no step can meet is a step-size failure, not a divergence.
    let mut sim = net
        .continuous(Integrator::Dopri5, 0.1)
        .unwrap()
        .with_tolerance(1e-300)
        .unwrap();
    let r = sim.run_until_stable(&Stop::new(tol, 1000).unwrap());
    assert!(
        matches!(r, Err(RunError::StepSize { step: 1, .. })),
        "{r:?}"
    );
}

mod max_plus {
    use super::*;
    use cnn_core::strategy::non_finite;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// The editing setters (`rule_mut().set_floor`, `set_gain`) refuse a NaN or an
        /// infinity, naming the cell, and leave the rule as it was (a floor of −∞ is "no
        /// floor", and is taken); under every (max, +) schedule the run then settles finite.
        #[test]
        fn a_non_finite_edit_is_refused_and_never_settles(
            bad in non_finite(),
            cell in 0usize..25,
            floor in any::<bool>(),
            boundary in prop_oneof![Just(Boundary::Fixed(0.0)), Just(Boundary::ZeroFlux), Just(Boundary::Periodic)],
        ) {
            let a = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| if o == [0, 0] { 0.0 } else { -1.0 });
            let mut goal = Array2::from_elem((5, 5), false);
            goal[(0, 0)] = true;
            let rule = cnn_core::MaxPlusRule::new(&a, ndarray::Ix2(5, 5)).unwrap().with_fixed(goal.view()).unwrap();
            let mut x0 = Array2::zeros((5, 5));
            x0[(0, 0)] = 10.0;
            let index = [cell / 5, cell % 5];
            let mut r = rule.clone();
            let wrong_dimension = matches!(r.set_gain([cell], 1.0), Err(cnn_core::CoreError::DimensionMismatch { .. }));
            let outside = matches!(r.set_fixed([5, cell % 5], true), Err(cnn_core::CoreError::OutOfBounds { .. }));
            prop_assert!(wrong_dimension && outside);
            prop_assert_eq!(&r, &rule);
            let poison = |r: &mut cnn_core::MaxPlusRule<f64>| {
                let before = r.clone();
                let e = if floor { r.set_floor(index, bad) } else { r.set_gain(index, bad) };
                if floor && bad == f64::NEG_INFINITY {
                    assert!(e.is_ok(), "{e:?}");
                } else {
                    match e {
                        Err(cnn_core::CoreError::NonFiniteValue { cell, .. }) => assert_eq!(cell, index.to_vec()),
                        other => panic!("{other:?}"),
                    }
                    assert_eq!(*r, before);
                }
            };
            let stop = Stop::new(0.0, 100).unwrap();
            let settled = |r: Result<cnn_core::Report, RunError>, state: ndarray::ArrayView2<'_, f64>| {
                r.is_err() || state.iter().all(|v| v.is_finite())
            };
            let mut s = Synchronous::new(rule.clone(), x0.clone(), boundary, Execution::Serial).unwrap();
            poison(s.rule_mut());
            let r = s.run_until_stable(&stop);
            prop_assert!(settled(r.clone(), s.state()), "synchronous: {:?}", r);
            let mut s = ActiveSet::new(rule.clone(), x0.clone(), boundary).unwrap();
            poison(s.rule_mut());
            s.touch_all();
            let r = s.run_until_stable(&stop);
            prop_assert!(settled(r.clone(), s.state()), "active set: {:?}", r);
            let mut s = Ordered::new(rule, x0, boundary, Execution::Serial).unwrap();
            poison(s.rule_mut());
            let r = s.run_until_stable(&stop);
            prop_assert!(settled(r.clone(), s.state()), "ordered: {:?}", r);
        }
    }
}

mod max_distance {
    use cnn_core::Cell;
    use proptest::prelude::*;

    /// Any f32, the extremes, the infinities and NaN included.
    fn any_f32() -> impl Strategy<Value = f32> {
        prop_oneof![
            4 => -10.0f32..10.0,
            1 => Just(f32::MAX),
            1 => Just(f32::MIN),
            1 => Just(f32::INFINITY),
            1 => Just(f32::NEG_INFINITY),
            1 => Just(f32::NAN),
            1 => any::<f32>(),
        ]
    }

    proptest! {
        /// The vectorised residual is the largest `Cell::distance` within one f32 rounding,
        /// NaN sticky, infinite only where a value is, never between finite values.
        #[test]
        fn the_float_residual_is_the_largest_distance(
            pairs in prop::collection::vec((any_f32(), any_f32()), 0..40),
        ) {
            let (a, b): (Vec<f32>, Vec<f32>) = pairs.into_iter().unzip();
            let expected = a.iter().zip(&b).fold(0.0f64, |m, (&x, &y)| {
                let d = x.distance(y);
                if m.is_nan() || d.is_nan() { f64::NAN } else { m.max(d) }
            });
            let found = f32::max_distance(&a, &b);
            if expected.is_nan() {
                prop_assert!(found.is_nan(), "{found}");
            } else if expected.is_infinite() {
                prop_assert_eq!(found, expected);
            } else {
                // One rounding to f32 of the exact difference, or the exact f64 value.
                let rounded = expected as f32 as f64;
                prop_assert!(found == rounded || found == expected, "{found} against {expected}");
            }
        }
    }

    #[test]
    fn the_extremes_of_f32_are_a_finite_distance_apart() {
        let d = f32::max_distance(&[f32::MAX; 9], &[f32::MIN; 9]);
        assert!(d.is_finite() && d > 6e38, "{d}");
    }
}
