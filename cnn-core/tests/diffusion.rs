//! The (max, +) diffusion of paper.md eq. 6 reaches a fixed point equal to an independent
//! Dijkstra (the `pathfinding` crate), under both diagonal rules.

use cnn_testkit as common;

use cnn_core::{
    ActiveSet, Boundary, CloningTemplate, Execution, GatedTemplate, MaxPlusRule, Moore,
    SpaceVariantTemplate, Stepper, StepperExt, Stop, Synchronous,
};
use ndarray::Array2;
use proptest::prelude::*;

const G: f64 = 1.0e4;

/// `w = −dist` (paper.md eq. 3) for unit square cells: 0, −1 and −√2.
fn distance_weight(o: &[isize]) -> f64 {
    -((o[0] * o[0] + o[1] * o[1]) as f64).sqrt()
}

fn rule_for(
    free: &Array2<bool>,
    goal: (usize, usize),
    corner_cutting: bool,
    gated: bool,
) -> MaxPlusRule<f64> {
    let dim = free.raw_dim();
    let blocked = |i: isize, j: isize| {
        i < 0
            || j < 0
            || i as usize >= free.nrows()
            || j as usize >= free.ncols()
            || !free[(i as usize, j as usize)]
    };
    let mut fixed = Array2::from_elem(dim, false);
    fixed[goal] = true;
    let u = free.mapv(|f| if f { 1.0 } else { 0.0 });
    let rule = if corner_cutting {
        MaxPlusRule::new(
            &CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), distance_weight),
            dim,
        )
    } else {
        // The Moving AI rule: a diagonal link exists only when both orthogonal cells beside it
        // are free: a template gated by u, either as weight maps or as one bit per cell.
        let cut = |o: &[isize], i: usize, j: usize| {
            let (i, j) = (i as isize, j as isize);
            o[0] != 0 && o[1] != 0 && (blocked(i + o[0], j) || blocked(i, j + o[1]))
        };
        if gated {
            let base = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), distance_weight);
            // The engine's own box rule, against the cut written out here (the weight maps).
            let t = GatedTemplate::box_free(base, free.view()).unwrap();
            MaxPlusRule::new(&t, dim)
        } else {
            let t = SpaceVariantTemplate::from_fn(Moore(1), dim, |o, (i, j)| {
                if cut(o, i, j) {
                    f64::NEG_INFINITY
                } else {
                    distance_weight(o)
                }
            })
            .unwrap();
            MaxPlusRule::new(&t, dim)
        }
    };
    rule.unwrap()
        .with_gain(u.view())
        .unwrap()
        .with_fixed(fixed.view())
        .unwrap()
}

fn initial(free: &Array2<bool>, goal: (usize, usize)) -> Array2<f64> {
    let mut x = Array2::zeros(free.raw_dim());
    x[goal] = G;
    x
}

fn check_against_dijkstra(
    x: &Array2<f64>,
    free: &Array2<bool>,
    goal: (usize, usize),
    corner_cutting: bool,
) -> Result<(), TestCaseError> {
    let oracle = common::dijkstra(free, goal, corner_cutting);
    for ((cell, &v), expected) in x.indexed_iter().zip(oracle.iter()) {
        match expected {
            Some(d) => prop_assert!(
                (G - v - d).abs() <= 1e-9 * G,
                "cell {:?}: G − x = {} but Dijkstra says {}",
                cell,
                G - v,
                d
            ),
            None => prop_assert_eq!(v, 0.0, "cell {:?} is unreachable but holds {}", cell, v),
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn fixed_point_equals_dijkstra(
        (free, pick) in (common::arbitrary_map(16, 16), any::<prop::sample::Index>()),
        corner_cutting in any::<bool>(),
        gated in any::<bool>(),
        active in any::<bool>(),
    ) {
        let free_cells: Vec<_> = free.indexed_iter().filter(|c| *c.1).map(|c| c.0).collect();
        prop_assume!(!free_cells.is_empty());
        let goal = free_cells[pick.index(free_cells.len())];
        let rule = rule_for(&free, goal, corner_cutting, gated);
        let stop = Stop::new(0.0, 10_000).unwrap();
        let x = if active {
            let mut sim = ActiveSet::new(rule, initial(&free, goal), Boundary::Fixed(0.0)).unwrap();
            sim.run_until_stable(&stop).unwrap();
            sim.state().to_owned()
        } else {
            let mut sim = Synchronous::new(rule, initial(&free, goal), Boundary::Fixed(0.0), Execution::Parallel).unwrap();
            sim.run_until_stable(&stop).unwrap();
            sim.state().to_owned()
        };
        check_against_dijkstra(&x, &free, goal, corner_cutting)?;
    }
}

#[test]
fn the_two_diagonal_rules_differ_where_a_corner_would_be_cut() {
    // . #
    // # .   the diagonal between the two free cells cuts two corners.
    let free = ndarray::arr2(&[[true, false], [false, true]]);
    for corner_cutting in [true, false] {
        let mut sim = Synchronous::new(
            rule_for(&free, (0, 0), corner_cutting, true),
            initial(&free, (0, 0)),
            Boundary::Fixed(0.0),
            Execution::Serial,
        )
        .unwrap();
        let report = sim.run_until_stable(&Stop::new(0.0, 100).unwrap()).unwrap();
        assert!(report.converged);
        let far = sim.state()[(1, 1)];
        if corner_cutting {
            assert!((G - far - std::f64::consts::SQRT_2).abs() < 1e-9);
        } else {
            assert_eq!(far, 0.0);
        }
    }
}

#[test]
fn steps_to_converge_track_the_longest_path() {
    // An empty 1×30 corridor with the goal at one end converges in 30 steps: 29 to carry the
    // wave and one to observe that nothing changed (paper.md eq. 7).
    let free = Array2::from_elem((1, 30), true);
    let mut sim = Synchronous::new(
        rule_for(&free, (0, 0), true, false),
        initial(&free, (0, 0)),
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap();
    let report = sim.run_until_stable(&Stop::new(0.0, 100).unwrap()).unwrap();
    assert_eq!(report.steps, 30);
    assert_eq!(sim.steps(), 30);
}
