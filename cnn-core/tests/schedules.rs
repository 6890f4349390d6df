//! The dense, parallel and active-set schedules agree bit for bit at every step.

use cnn_testkit as common;

use cnn_core::{
    ActiveSet, Boundary, CloningTemplate, CoreError, DtCnnRule, Execution, FnRule, LocalRule,
    MaxPlusRule, Moore, Neighbourhood, Output, Stepper, Synchronous, VonNeumann, Window,
};
use ndarray::{ArrayD, IxDyn};
use proptest::prelude::*;

/// Steps the three schedules side by side and checks they never differ.
fn assert_schedules_agree<T, R>(
    rule: R,
    initial: ArrayD<T>,
    boundary: Boundary<T>,
    steps: usize,
) -> Result<(), TestCaseError>
where
    T: cnn_core::Cell,
    R: LocalRule<T> + Clone,
{
    let serial = Synchronous::new(rule.clone(), initial.clone(), boundary, Execution::Serial);
    let (mut serial, mut parallel, mut active) = match serial {
        Err(CoreError::NeighbourhoodTooWide { .. }) => return Ok(()),
        other => (
            other.unwrap(),
            Synchronous::new(rule.clone(), initial.clone(), boundary, Execution::Parallel).unwrap(),
            ActiveSet::new(rule, initial, boundary).unwrap(),
        ),
    };
    for step in 1..=steps {
        let (rs, rp, ra) = (serial.step(), parallel.step(), active.step());
        prop_assert_eq!(
            serial.view(),
            parallel.view(),
            "serial vs parallel at step {}",
            step
        );
        prop_assert_eq!(
            serial.view(),
            active.view(),
            "dense vs active set at step {}",
            step
        );
        prop_assert_eq!(rs.to_bits(), rp.to_bits());
        prop_assert_eq!(rs.to_bits(), ra.to_bits());
    }
    Ok(())
}

fn boundary_strategy() -> impl Strategy<Value = Boundary<f64>> {
    prop_oneof![
        (-2.0f64..2.0).prop_map(Boundary::Fixed),
        Just(Boundary::ZeroFlux),
        Just(Boundary::Periodic)
    ]
}

fn lattice_and_masks()
-> impl Strategy<Value = (ArrayD<f64>, ArrayD<f64>, ArrayD<f64>, ArrayD<bool>)> {
    common::arbitrary_shape(3, 11).prop_flat_map(|shape| {
        let n: usize = shape.iter().product();
        let s = shape.clone();
        (
            common::arbitrary_lattice(shape, -5.0, 5.0),
            prop::collection::vec(prop_oneof![Just(-1.0), Just(0.0), Just(1.0), Just(1.0)], n),
            prop::collection::vec(-4.0f64..4.0, n),
            prop::collection::vec(prop::bool::weighted(0.1), n),
        )
            .prop_map(move |(x, u, v, fixed)| {
                let d = IxDyn(&s);
                (
                    x,
                    ArrayD::from_shape_vec(d.clone(), u).unwrap(),
                    ArrayD::from_shape_vec(d.clone(), v).unwrap(),
                    ArrayD::from_shape_vec(d, fixed).unwrap(),
                )
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn max_plus_schedules_agree(
        (x, u, v, fixed) in lattice_and_masks(),
        weights in prop::collection::vec(prop_oneof![4 => -3.0f64..0.0, 1 => Just(f64::NEG_INFINITY)], 25),
        von_neumann in any::<bool>(),
        abs in any::<bool>(),
        use_floor in any::<bool>(),
        boundary in boundary_strategy(),
    ) {
        let ndim = x.ndim();
        let neighbourhood: Box<dyn Neighbourhood> = if von_neumann { Box::new(VonNeumann(2)) } else { Box::new(Moore(1)) };
        let mut k = 0;
        let template = CloningTemplate::from_fn(neighbourhood.offsets(ndim).unwrap(), |_| { k += 1; weights[k % weights.len()] });
        let mut j = 0;
        let gated = cnn_core::GatedTemplate::from_fn(template, x.raw_dim(), |_, _| {
            j += 7;
            weights[j % weights.len()] > -2.5
        })
        .unwrap();
        let mut rule = MaxPlusRule::new(&gated, x.raw_dim()).unwrap()
            .with_output(if abs { Output::Abs } else { Output::Identity })
            .with_gain(u.view()).unwrap()
            .with_fixed(fixed.view()).unwrap();
        if use_floor {
            rule = rule.with_floor(v.view()).unwrap();
        }
        assert_schedules_agree(rule, x, boundary, 12)?;
    }

    #[test]
    fn dt_cnn_schedules_agree(
        (x, _, w, fixed) in lattice_and_masks(),
        weights in prop::collection::vec(-1.0f64..1.0, 27),
        sign in any::<bool>(),
        boundary in boundary_strategy(),
    ) {
        let ndim = x.ndim();
        let mut k = 0;
        let a = CloningTemplate::from_fn(Moore(1).offsets(ndim).unwrap(), |_| { k += 1; weights[k % weights.len()] });
        let output = if sign { Output::Sign } else { Output::Saturation };
        let rule = DtCnnRule::new(&a, w.view(), output).unwrap().with_fixed(fixed.view()).unwrap();
        assert_schedules_agree(rule, x, boundary, 12)?;
    }

    #[test]
    fn automaton_schedules_agree(
        shape in common::arbitrary_shape(3, 11),
        seed in prop::collection::vec(0u8..5, 1331),
        coefficients in prop::collection::vec(0u32..5, 27),
        fixed_value in 0u8..5,
        boundary_kind in 0u8..3,
    ) {
        let n: usize = shape.iter().product();
        let initial = ArrayD::from_shape_vec(IxDyn(&shape), seed[..n].to_vec()).unwrap();
        // A random 5-state rule: a weighted sum of the window, mod 5.
        let rule = FnRule::new(Moore(1).offsets(shape.len()).unwrap(), move |_: u8, w: &Window<'_, u8>| {
            (w.iter().zip(&coefficients).map(|(s, &c)| u32::from(s) * c).sum::<u32>() % 5) as u8
        });
        let boundary = match boundary_kind {
            0 => Boundary::Fixed(fixed_value),
            1 => Boundary::ZeroFlux,
            _ => Boundary::Periodic,
        };
        assert_schedules_agree(rule, initial, boundary, 10)?;
    }
}

/// Work in the active set follows the activity: a single changed cell in a still lattice
/// schedules only its neighbourhood.
#[test]
fn active_set_work_is_proportional_to_activity() {
    let rule = FnRule::new(Moore(1).offsets(2).unwrap(), |c: u8, w: &Window<'_, u8>| {
        c.max(w.iter().max().unwrap_or(0))
    });
    let mut sim = ActiveSet::new(
        rule,
        ndarray::Array2::<u8>::zeros((200, 200)),
        Boundary::Fixed(0),
    )
    .unwrap();
    assert_eq!(sim.active(), 40_000);
    assert_eq!(sim.step(), 0.0);
    assert_eq!(sim.active(), 0);
    sim.set_cell((100, 100), 1).unwrap();
    assert_eq!(sim.active(), 9);
    // Indices are coordinates, checked: an error names them and schedules nothing.
    assert!(matches!(
        sim.touch((200, 3)),
        Err(cnn_core::CoreError::OutOfBounds { cell, shape }) if cell == vec![200, 3] && shape == vec![200, 200]
    ));
    assert!(sim.set_cell((3, 200), 1).is_err());
    assert_eq!(sim.active(), 9);
    sim.step();
    // The 3×3 block lit up; the next frontier is the 5×5 block around it.
    assert_eq!(sim.active(), 25);
}
