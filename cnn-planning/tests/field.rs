//! The planner's fields against an independent Dijkstra, and the CNN dilation against plain
//! morphology.

use cnn_testkit as common;

use cnn_core::Moore;
use cnn_planning::{Diagonals, Diffusion, GridMap, PlanningError, dilate};
use cnn_templates::{CellSize, DistanceTemplate, Metric};
use ndarray::Array2;
use proptest::prelude::*;

fn diffusion(free: &Array2<bool>, diagonals: Diagonals) -> Diffusion {
    let map = GridMap::new(free.clone()).unwrap();
    Diffusion::new(
        &map,
        DistanceTemplate::new(Moore(1), Metric::Euclidean, CellSize::UNIT).unwrap(),
        diagonals,
    )
    .unwrap()
}

fn free_cell(free: &Array2<bool>, pick: prop::sample::Index) -> Option<(usize, usize)> {
    let cells: Vec<_> = free.indexed_iter().filter(|c| *c.1).map(|c| c.0).collect();
    (!cells.is_empty()).then(|| cells[pick.index(cells.len())])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Eq. 6 (goal held at G) and eq. 10 (v = G at the goal) give the same field, and G − x
    /// equals Dijkstra's distance under either diagonal rule.
    #[test]
    fn fields_equal_dijkstra_under_both_diagonal_rules(
        free in common::arbitrary_map(20, 20),
        pick in any::<prop::sample::Index>(),
        no_cutting in any::<bool>(),
    ) {
        let Some(goal) = free_cell(&free, pick) else { return Ok(()) };
        let rule = if no_cutting { Diagonals::NoCornerCutting } else { Diagonals::All };
        let d = diffusion(&free, rule);
        let single = d.solve_goal(goal).unwrap();
        let mut v = Array2::zeros(free.raw_dim());
        v[goal] = d.g();
        let team = d.solve(&d.free_gain(), &v).unwrap();
        let oracle = common::dijkstra(&free, goal, !no_cutting);
        for (cell, expected) in oracle.indexed_iter() {
            let (a, b) = (single.path_length(cell), team.path_length(cell));
            match expected {
                Some(e) => {
                    prop_assert!((a.unwrap() - e).abs() < 1e-9, "{:?}: {:?} vs {}", cell, a, e);
                    prop_assert!((b.unwrap() - e).abs() < 1e-9);
                }
                None => prop_assert!(a.is_none() && b.is_none()),
            }
        }
    }

    /// One `GoalDistances` answering goal after goal (some goals again, so that the solver
    /// goes back to a goal it left) gives the whole field's lengths bit for bit, and
    /// Dijkstra's distances, at every cell asked for, obstacles included.
    #[test]
    fn bounded_path_lengths_equal_the_whole_field_and_dijkstra(
        free in common::arbitrary_map(20, 20),
        goals in prop::collection::vec(any::<prop::sample::Index>(), 1..5),
        asks in prop::collection::vec(prop::collection::vec(any::<prop::sample::Index>(), 0..5), 5),
        no_cutting in any::<bool>(),
    ) {
        let rule = if no_cutting { Diagonals::NoCornerCutting } else { Diagonals::All };
        let d = diffusion(&free, rule);
        let mut distances = d.goal_distances().unwrap();
        let mut fields = d.goal_fields().unwrap();
        let n = free.len();
        let cols = free.ncols();
        let mut sequence: Vec<_> = goals.iter().filter_map(|&g| free_cell(&free, g)).collect();
        if let Some(&first) = sequence.first() {
            sequence.push(first);
        }
        for (k, &goal) in sequence.iter().enumerate() {
            let cells: Vec<(usize, usize)> = asks[k % asks.len()]
                .iter()
                .map(|i| {
                    let q = i.index(n);
                    (q / cols, q % cols)
                })
                .collect();
            let lengths = distances.path_lengths(goal, &cells).unwrap();
            prop_assert_eq!(lengths.len(), cells.len());
            fields.solve(goal).unwrap();
            let oracle = common::dijkstra(&free, goal, !no_cutting);
            for (&cell, length) in cells.iter().zip(&lengths) {
                let whole = fields.path_length(cell);
                prop_assert_eq!(
                    length.map(f64::to_bits),
                    whole.map(f64::to_bits),
                    "goal {:?} cell {:?}: bounded {:?}, whole {:?}", goal, cell, length, whole
                );
                match oracle[cell] {
                    Some(e) => prop_assert!((length.unwrap() - e).abs() < 1e-9),
                    None => prop_assert!(length.is_none()),
                }
            }
        }
    }

    /// Robots (u = −1) change the sign of their cells, not the diffusion (paper.md §4).
    #[test]
    fn robots_do_not_change_the_field_under_abs(
        free in common::arbitrary_map(14, 14),
        pick in any::<prop::sample::Index>(),
        robots in prop::collection::vec(any::<prop::sample::Index>(), 0..6),
    ) {
        let Some(goal) = free_cell(&free, pick) else { return Ok(()) };
        let d = diffusion(&free, Diagonals::All);
        let mut v = Array2::zeros(free.raw_dim());
        v[goal] = d.g();
        let plain = d.solve(&d.free_gain(), &v).unwrap();
        let mut u = d.free_gain();
        for r in robots {
            if let Some(c) = free_cell(&free, r) {
                u[c] = -1.0;
            }
        }
        let with_robots = d.solve(&u, &v).unwrap();
        for ((c, &x), &y) in with_robots.values().indexed_iter().zip(plain.values()) {
            prop_assert_eq!(x.abs(), y);
            if u[c] < 0.0 && y > 0.0 { prop_assert!(x < 0.0); }
        }
    }

    /// The continual field (no centre tap, a few steps per move) settles on the same fixed
    /// point as the exact solve.
    #[test]
    fn continual_field_settles_on_the_exact_field(
        free in common::arbitrary_map(12, 12),
        pick in any::<prop::sample::Index>(),
        pick2 in any::<prop::sample::Index>(),
        no_cutting in any::<bool>(),
    ) {
        let Some(goal) = free_cell(&free, pick) else { return Ok(()) };
        let d = diffusion(&free, if no_cutting { Diagonals::NoCornerCutting } else { Diagonals::All });
        let mut v = Array2::zeros(free.raw_dim());
        v[goal] = d.g();
        let exact = d.solve(&d.free_gain(), &v).unwrap();
        let mut continual = d.continual(&d.free_gain(), &v).unwrap();
        continual.settle(10_000).unwrap();
        for (a, b) in continual.field().values().iter().zip(exact.values()) {
            prop_assert!((a - b).abs() < 1e-9, "{} vs {}", a, b);
        }
        // Move the goal: the stale peak decays and the field settles on the new exact one.
        let Some(next) = free_cell(&free, pick2) else { return Ok(()) };
        let mut v2 = Array2::zeros(free.raw_dim());
        v2[next] = d.g();
        continual.set_inputs(&d.free_gain(), &v2).unwrap();
        continual.settle(100_000).unwrap();
        let exact2 = d.solve(&d.free_gain(), &v2).unwrap();
        for (a, b) in continual.field().values().iter().zip(exact2.values()) {
            prop_assert!((a - b).abs() < 1e-9, "after the move: {} vs {}", a, b);
        }
    }

    /// The CNN dilation equals the plain morphological dilation by the robot's footprint, with
    /// obstacles outside the map.
    #[test]
    fn dilation_equals_morphology(free in common::arbitrary_map(14, 14), width in 1usize..5) {
        let map = GridMap::new(free.clone()).unwrap();
        let grown = dilate(&map, width).unwrap();
        let (rows, cols) = free.dim();
        let lo = -((width as isize - 1) / 2);
        for i in 0..rows {
            for j in 0..cols {
                let touches = (lo..lo + width as isize).any(|di| (lo..lo + width as isize).any(|dj| {
                    let (p, q) = (i as isize + di, j as isize + dj);
                    p < 0 || q < 0 || p as usize >= rows || q as usize >= cols || !free[(p as usize, q as usize)]
                }));
                prop_assert_eq!(grown.is_free((i, j)), !touches, "cell {:?} width {}", (i, j), width);
            }
        }
    }
}

/// New inputs with a NaN or an infinity are refused, naming the cell, and change nothing:
/// the field then settles exactly as it would have without the call.
#[test]
fn continual_inputs_that_are_not_finite_are_refused_whole() {
    let free = Array2::from_elem((6, 7), true);
    let d = diffusion(&free, Diagonals::NoCornerCutting);
    let mut v = Array2::zeros(free.raw_dim());
    v[(1, 1)] = d.g();
    let mut reference = d.continual(&d.free_gain(), &v).unwrap();
    reference.settle(10_000).unwrap();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut field = d.continual(&d.free_gain(), &v).unwrap();
        let mut moved = Array2::zeros(free.raw_dim());
        moved[(4, 5)] = d.g();
        let mut u = d.free_gain();
        u[(2, 3)] = bad;
        let mut v_bad = moved.clone();
        v_bad[(3, 2)] = bad;
        for (u, v, what, cell) in [
            (&u, &moved, "gain u", vec![2, 3]),
            (&d.free_gain(), &v_bad, "floor v", vec![3, 2]),
        ] {
            match field.set_inputs(u, v) {
                Err(cnn_planning::PlanningError::Core(cnn_core::CoreError::NonFiniteValue {
                    what: w,
                    cell: c,
                    ..
                })) => assert_eq!((w, c), (what, cell), "{bad}"),
                other => panic!("{bad}: {other:?}"),
            }
        }
        field.settle(10_000).unwrap();
        assert_eq!(field.field().values(), reference.field().values(), "{bad}");
    }
}

/// A bad goal or a cell outside the map is named, and the solver still answers afterwards.
#[test]
fn bounded_path_lengths_refuse_bad_cells() {
    let map = GridMap::parse_movingai("type octile\nheight 2\nwidth 3\nmap\n.@.\n...\n").unwrap();
    let a = DistanceTemplate::new(Moore(1), Metric::Octile, CellSize::UNIT).unwrap();
    let d = Diffusion::new(&map, a, Diagonals::NoCornerCutting).unwrap();
    let mut distances = d.goal_distances().unwrap();
    assert!(matches!(
        distances.path_lengths((0, 1), &[(0, 0)]),
        Err(PlanningError::OnObstacle { cell: (0, 1), .. })
    ));
    assert!(matches!(
        distances.path_lengths((2, 0), &[(0, 0)]),
        Err(PlanningError::OutsideMap {
            cell: (2, 0),
            rows: 2,
            cols: 3,
            ..
        })
    ));
    assert!(matches!(
        distances.path_lengths((0, 0), &[(1, 1), (0, 3), (5, 5)]),
        Err(PlanningError::OutsideMap { cell: (0, 3), .. })
    ));
    // Around the obstacle: down, two across and up; every diagonal would cut its corner.
    assert_eq!(
        distances
            .path_lengths((0, 0), &[(0, 2), (0, 1), (0, 0)])
            .unwrap(),
        vec![Some(4.0), None, Some(0.0)]
    );
}
