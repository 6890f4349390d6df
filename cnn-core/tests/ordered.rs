//! The ordered exact schedule reaches the dense synchronous fixed point, bit for bit.

use cnn_testkit as common;

use cnn_core::{
    Boundary, CloningTemplate, CoreError, Execution, GatedTemplate, MaxPlusRule, Moore, Ordered,
    Output, SpaceVariantTemplate, Stepper, StepperExt, Stop, Synchronous, VonNeumann,
};
use ndarray::{ArrayD, IxDyn};
use proptest::prelude::*;

fn boundary_strategy() -> impl Strategy<Value = Boundary<f64>> {
    prop_oneof![
        (0.0f64..5.0).prop_map(Boundary::Fixed),
        Just(Boundary::ZeroFlux),
        Just(Boundary::Periodic)
    ]
}

#[derive(Debug, Clone)]
struct Case {
    x0: ArrayD<f64>,
    u: ArrayD<f64>,
    v: ArrayD<f64>,
    fixed: ArrayD<bool>,
    cost_maps: Vec<f64>,
}

fn case(abs: bool) -> impl Strategy<Value = Case> {
    common::arbitrary_shape(3, 10).prop_flat_map(move |shape| {
        let n: usize = shape.iter().product();
        let gains = if abs {
            vec![-1.0, 0.0, 1.0, 1.0, 1.0]
        } else {
            vec![0.0, 1.0, 1.0, 1.0]
        };
        (
            prop::collection::vec(prop_oneof![3 => Just(0.0), 1 => 0.0f64..50.0], n),
            prop::collection::vec(prop::sample::select(gains), n),
            prop::collection::vec(prop_oneof![3 => Just(0.0), 1 => 0.0f64..30.0], n),
            prop::collection::vec(prop::bool::weighted(0.05), n),
            prop::collection::vec(
                prop_oneof![6 => 0.1f64..3.0, 1 => Just(0.0), 1 => Just(f64::INFINITY)],
                27 * n,
            ),
        )
            .prop_map(move |(x0, u, v, fixed, cost_maps)| {
                let d = IxDyn(&shape);
                Case {
                    x0: ArrayD::from_shape_vec(d.clone(), x0).unwrap(),
                    u: ArrayD::from_shape_vec(d.clone(), u).unwrap(),
                    v: ArrayD::from_shape_vec(d.clone(), v).unwrap(),
                    fixed: ArrayD::from_shape_vec(d, fixed).unwrap(),
                    cost_maps,
                }
            })
    })
}

fn compare(
    rule: MaxPlusRule<f64>,
    x0: ArrayD<f64>,
    boundary: Boundary<f64>,
) -> Result<(), TestCaseError> {
    let dense = Synchronous::new(rule.clone(), x0.clone(), boundary, Execution::Serial);
    let mut dense = match dense {
        Err(CoreError::NeighbourhoodTooWide { .. }) => return Ok(()),
        other => other.unwrap(),
    };
    let report = dense
        .run_until_stable(&Stop::new(0.0, 100_000).unwrap())
        .unwrap();
    prop_assert!(report.converged);
    for exec in [Execution::Serial, Execution::Parallel] {
        let mut exact = Ordered::new(rule.clone(), x0.clone(), boundary, exec).unwrap();
        exact.step();
        let bits =
            |s: ndarray::ArrayViewD<'_, f64>| s.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(exact.view()), bits(dense.view()));
        prop_assert_eq!(exact.step(), 0.0);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn exact_equals_synchronous_with_cloning_costs(
        c in prop::bool::ANY.prop_flat_map(case),
        costs in prop::collection::vec(prop_oneof![6 => 0.05f64..4.0, 1 => Just(0.0), 1 => Just(f64::INFINITY), 1 => Just(1e-7)], 13),
        von_neumann in any::<bool>(),
        abs in any::<bool>(),
        use_floor in any::<bool>(),
        integer in any::<bool>(),
        boundary in boundary_strategy(),
    ) {
        let ndim = c.x0.ndim();
        let mut k = 0;
        let weight = |o: &[isize]| {
            if o.iter().all(|&q| q == 0) { return 0.0; }
            k += 1;
            let cost = costs[k % costs.len()];
            -(if integer { cost.ceil() } else { cost })
        };
        let template = if von_neumann {
            CloningTemplate::from_fn(VonNeumann(2).offsets(ndim).unwrap(), weight)
        } else {
            CloningTemplate::from_fn(Moore(1).offsets(ndim).unwrap(), weight)
        };
        let gain = if abs { c.u.clone() } else { c.u.mapv(f64::abs) };
        let mut rule = MaxPlusRule::new(&template, c.x0.raw_dim()).unwrap()
            .with_output(if abs { Output::Abs } else { Output::Identity })
            .with_gain(gain.view()).unwrap()
            .with_fixed(c.fixed.view()).unwrap();
        if use_floor {
            rule = rule.with_floor(c.v.view()).unwrap();
        }
        compare(rule, c.x0, boundary)?;
    }

    #[test]
    fn exact_equals_synchronous_with_space_variant_costs(
        c in case(true),
        boundary in boundary_strategy(),
    ) {
        let mut k = 0;
        let template = SpaceVariantTemplate::from_fn(Moore(1), c.x0.raw_dim(), |o, _| {
            if o.iter().all(|&q| q == 0) { return 0.0; }
            k += 1;
            -c.cost_maps[k % c.cost_maps.len()]
        }).unwrap();
        let rule = MaxPlusRule::new(&template, c.x0.raw_dim()).unwrap()
            .with_output(Output::Abs)
            .with_gain(c.u.view()).unwrap()
            .with_fixed(c.fixed.view()).unwrap();
        compare(rule, c.x0, boundary)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn exact_equals_synchronous_with_gated_links(
        c in case(true),
        gates in prop::collection::vec(prop::bool::weighted(0.8), 997),
        boundary in boundary_strategy(),
    ) {
        let ndim = c.x0.ndim();
        let base = CloningTemplate::from_fn(Moore(1).offsets(ndim).unwrap(), |o| -(o.iter().map(|q| q * q).sum::<isize>() as f64).sqrt());
        let mut k = 0;
        let template = GatedTemplate::from_fn(base, c.x0.raw_dim(), |o, _| {
            k += 1;
            o.iter().all(|&q| q == 0) || gates[k % gates.len()]
        }).unwrap();
        let rule = MaxPlusRule::new(&template, c.x0.raw_dim()).unwrap()
            .with_output(Output::Abs)
            .with_gain(c.u.view()).unwrap()
            .with_fixed(c.fixed.view()).unwrap();
        compare(rule, c.x0, boundary)?;
    }
}

#[test]
fn non_monotone_rules_are_refused() {
    let dim = IxDyn(&[4, 4]);
    let cost = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        -((o[0].abs() + o[1].abs()) as f64)
    });
    let x0 = ArrayD::zeros(dim.clone());
    let refuse = |rule: MaxPlusRule<f64>| match Ordered::new(
        rule,
        x0.clone(),
        Boundary::Fixed(0.0),
        Execution::Serial,
    ) {
        Err(CoreError::NotMonotone { what, .. }) => what,
        other => panic!("expected NotMonotone, got {other:?}"),
    };
    let base = MaxPlusRule::new(&cost, dim.clone()).unwrap();
    assert!(refuse(base.clone().with_output(Output::Saturation)).starts_with("output"));
    let robots = ArrayD::from_elem(dim.clone(), -1.0);
    assert!(refuse(base.clone().with_gain(robots.view()).unwrap()).starts_with("gain"));
    let half = ArrayD::from_elem(dim.clone(), 0.5);
    assert!(
        refuse(
            base.clone()
                .with_output(Output::Abs)
                .with_gain(half.view())
                .unwrap()
        )
        .starts_with("gain")
    );
    let up = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        if o == [0, 1] { 1.0 } else { 0.0 }
    });
    assert!(refuse(MaxPlusRule::new(&up, dim.clone()).unwrap()).starts_with("weight"));
    let no_centre = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        if o == [0, 0] { -1.0 } else { -2.0 }
    });
    assert!(refuse(MaxPlusRule::new(&no_centre, dim.clone()).unwrap()).starts_with("centre"));
}

/// A solver reused across goals and edits gives what a fresh dense run gives.
#[test]
fn a_reused_solver_matches_fresh_runs() {
    let dim = IxDyn(&[9, 11]);
    let cost = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        -((o[0] * o[0] + o[1] * o[1]) as f64).sqrt()
    });
    let mut u = ArrayD::from_elem(dim.clone(), 1.0);
    for j in 2..9 {
        u[[4, j]] = 0.0;
    }
    let rule = MaxPlusRule::new(&cost, dim.clone())
        .unwrap()
        .with_gain(u.view())
        .unwrap();
    let mut exact = Ordered::new(
        rule.clone(),
        ArrayD::zeros(dim.clone()),
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap();
    for (goal, edit) in [
        ([0usize, 0usize], None),
        ([8, 10], Some(([2usize, 3usize], 5.0))),
        ([4, 0], Some(([7, 7], 40.0))),
    ] {
        let mut x0 = ArrayD::zeros(dim.clone());
        x0[goal] = 100.0;
        exact.reset(x0.view()).unwrap();
        exact.step();
        if let Some((cell, value)) = edit {
            // Raise one cell after the solve, then solve again from there.
            exact.set_cell(IxDyn(&cell), value).unwrap();
            x0 = exact.state().to_owned();
            exact.step();
        }
        let mut dense =
            Synchronous::new(rule.clone(), x0, Boundary::Fixed(0.0), Execution::Serial).unwrap();
        dense
            .run_until_stable(&Stop::new(0.0, 10_000).unwrap())
            .unwrap();
        assert_eq!(exact.state(), dense.state(), "goal {goal:?}");
    }
    let wrong = ArrayD::<f64>::zeros(IxDyn(&[3, 3]));
    assert!(matches!(
        exact.reset(wrong.view()),
        Err(CoreError::ShapeMismatch { .. })
    ));
}
