//! Neighbourhoods and templates: their offsets, orders and trait defaults.

use cnn_core::{
    Boundary, CloningTemplate, Custom, Execution, MaxPlus, Moore, Neighbourhood, Offsets,
    SumProduct, Template, VonNeumann, Weights, correlate,
};
use ndarray::{Array2, arr2};

const CROSS: Custom<'static, 2> = Custom(&[[-1, 0], [0, -1], [0, 0], [0, 1], [1, 0]]);
const MOORE1: Moore = Moore(1);
const DIAMOND2: VonNeumann = VonNeumann(2);

#[test]
fn constant_neighbourhoods_list_their_offsets_in_row_major_order() {
    assert_eq!(CROSS.offsets(2).unwrap(), VonNeumann(1).offsets(2).unwrap());
    let m = MOORE1.offsets(2).unwrap();
    assert_eq!(m.len(), 9);
    assert_eq!(m.get(0), &[-1, -1]);
    assert_eq!(m.get(1), &[-1, 0]);
    assert_eq!(m.centre(), Some(4));
    assert_eq!(Offsets::moore_3x3(), m);
    assert_eq!(Moore(2).offsets(3).unwrap().len(), 125);
    assert_eq!(DIAMOND2.offsets(2).unwrap().len(), 13);
    assert_eq!(VonNeumann(1).offsets(3).unwrap().len(), 7);
    assert_eq!(Moore(1).offsets(1).unwrap().radius(), vec![1]);
    assert_eq!(
        Custom(&[[0isize, 3], [-1, 0]]).offsets(2).unwrap().radius(),
        vec![1, 3]
    );
}

#[test]
fn dense_templates_are_correlations_read_top_to_bottom() {
    let t = CloningTemplate::from_dense(
        arr2(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]).view(),
    )
    .unwrap();
    assert_eq!(t.weight_at(&[-1, -1]), Some(1.0));
    assert_eq!(t.weight_at(&[-1, 1]), Some(3.0));
    assert_eq!(t.weight_at(&[1, 0]), Some(8.0));
    // A weight on the north tap reads the north neighbour: an impulse at (2, 2) shows up one
    // row *below* it, at (3, 2), in the output.
    let north = CloningTemplate::from_dense(
        arr2(&[[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]).view(),
    )
    .unwrap();
    let mut impulse = Array2::zeros((5, 5));
    impulse[(2, 2)] = 1.0;
    let out = correlate::<SumProduct, _, _>(
        &north,
        impulse.view(),
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap();
    assert_eq!(out[(3, 2)], 1.0);
    assert_eq!(out.sum(), 1.0);
}

#[test]
fn max_plus_correlation_takes_the_best_neighbour() {
    let t = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        -((o[0].abs() + o[1].abs()) as f64)
    });
    let src = arr2(&[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 9.0]]);
    let out = correlate::<MaxPlus, _, _>(
        &t,
        src.view(),
        Boundary::Fixed(f64::NEG_INFINITY),
        Execution::Serial,
    )
    .unwrap();
    assert_eq!(
        out,
        arr2(&[[0.0, 0.0, 0.0], [0.0, 7.0, 8.0], [0.0, 8.0, 9.0]])
    );
}

/// A minimal template written by a user: only the two required methods.
struct EastOnly(Offsets);

impl Template<f64> for EastOnly {
    fn offsets(&self) -> &Offsets {
        &self.0
    }
    fn weights(&self, _: usize) -> Weights<'_, f64> {
        Weights::Cloning(1.0)
    }
}

#[test]
fn a_minimal_template_gets_the_defaults_and_works_by_reference() {
    let t = EastOnly(Custom(&[[0isize, 1]]).offsets(2).unwrap());
    assert_eq!(t.len(), 1);
    assert!(!t.is_empty());
    let by_ref: &dyn Template<f64> = &t;
    assert_eq!(Template::len(&by_ref), 1);
    let src = arr2(&[[1.0, 2.0]]);
    let out = correlate::<SumProduct, _, _>(&&t, src.view(), Boundary::ZeroFlux, Execution::Serial)
        .unwrap();
    assert_eq!(out, arr2(&[[2.0, 2.0]]));
}

mod strategies {
    use cnn_core::Template;
    use cnn_core::strategy::{sign_symmetric_template, symmetric_template};
    use proptest::prelude::*;

    proptest! {
        /// The mirror of each tap is found by negating its offset, independently of the
        /// strategy's own index arithmetic.
        #[test]
        fn symmetric_strategies_are_symmetric(
            a in symmetric_template(3, 1..=2, -1.0..=1.0, 1.0..=2.0),
            s in sign_symmetric_template(2, 1..=2, 0.0..=1.0),
        ) {
            for (t, sign_only) in [(&a, false), (&s, true)] {
                let offsets = t.offsets();
                for o in offsets.iter() {
                    let m: Vec<isize> = o.iter().map(|v| -v).collect();
                    let (w, wm) = (t.weight_at(o).unwrap(), t.weight_at(&m).unwrap());
                    if sign_only {
                        prop_assert_eq!(w.signum() * wm.signum() >= 0.0, true, "{:?}", o);
                    } else {
                        prop_assert_eq!(w, wm, "{:?}", o);
                    }
                }
            }
        }
    }
}
