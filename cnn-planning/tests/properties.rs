//! Properties over random maps, robot counts and behaviours: robots never enter obstacles,
//! never share a cell and never swap; the formation error is the optimal assignment.

use cnn_testkit as common;

use cnn_planning::{
    Behaviour, CommonGoal, Diagonals, FieldMode, Formation, GoalMotion, GridMap, InFormation,
    SimConfig, Simulator, Surround, Swarm, assignment_error, count_collisions,
};
use proptest::prelude::*;

fn behaviour(kind: u8, goal: (usize, usize), formation: u8) -> Box<dyn Behaviour> {
    let formation = match formation % 4 {
        0 => Formation::Chain,
        1 => Formation::Triangle,
        2 => Formation::Diamond,
        _ => Formation::Line,
    };
    match kind % 5 {
        0 => Box::new(CommonGoal::new(goal)),
        1 => Box::new(Swarm::new(goal, 2)),
        2 => Box::new(Surround::new(goal, GoalMotion::Evading { every: 2 }, 1)),
        3 => Box::new(Surround::new(
            goal,
            GoalMotion::Scripted {
                path: vec![goal],
                every: 1,
            },
            2,
        )),
        _ => Box::new(InFormation::new(goal, formation, 0.001)),
    }
}

type Cell = (usize, usize);

/// Distinct free cells drawn by `picks`: the robots' starts and, last, the goal; `None` with
/// fewer than two.
fn robots_and_goal(
    free: &ndarray::Array2<bool>,
    picks: &[prop::sample::Index],
) -> Option<(Vec<Cell>, Cell)> {
    let cells: Vec<_> = free.indexed_iter().filter(|c| *c.1).map(|c| c.0).collect();
    if cells.len() <= picks.len() {
        return None;
    }
    let mut chosen: Vec<Cell> = Vec::new();
    for p in picks {
        let c = cells[p.index(cells.len())];
        if !chosen.contains(&c) {
            chosen.push(c);
        }
    }
    let goal = chosen.pop().filter(|_| !chosen.is_empty())?;
    Some((chosen, goal))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]
    #[test]
    fn robots_never_collide_swap_or_enter_obstacles(
        free in common::arbitrary_map(14, 14),
        picks in prop::collection::vec(any::<prop::sample::Index>(), 2..8),
        kind in any::<u8>(),
        formation in any::<u8>(),
        no_cutting in any::<bool>(),
        continual in any::<bool>(),
        failure in prop::option::of((any::<prop::sample::Index>(), 0usize..10)),
    ) {
        let Some((chosen, goal)) = robots_and_goal(&free, &picks) else {
            return Err(TestCaseError::reject("too few free cells"));
        };
        let config = SimConfig::default().with_diagonals(if no_cutting { Diagonals::NoCornerCutting } else { Diagonals::All }).with_mode(if continual { FieldMode::Continual { steps_per_move: 2 } } else { FieldMode::Converge }).with_max_ticks(120);
        let map = GridMap::new(free.clone()).unwrap();
        let mut sim = Simulator::new(&map, &chosen, behaviour(kind, goal, formation), config).unwrap();
        if let Some((who, at)) = failure {
            sim.fail(who.index(chosen.len()), at).unwrap();
        }
        let report = sim.run().unwrap();
        prop_assert_eq!(report.collisions(), 0);
        // Everything below is checked from the raw trajectories and the map alone.
        let paths = sim.trajectories();
        prop_assert_eq!(paths.len(), chosen.len());
        for (path, &start) in paths.iter().zip(&chosen) {
            prop_assert_eq!(path[0], start);
            prop_assert_eq!(path.len(), report.steps + 1);
            for &c in path {
                prop_assert!(free[c], "robot on obstacle {:?}", c);
            }
            for w in path.windows(2) {
                let (a, b) = (w[0], w[1]);
                prop_assert!(a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1, "jump {:?} -> {:?}", a, b);
                if no_cutting && a.0 != b.0 && a.1 != b.1 {
                    prop_assert!(free[(a.0, b.1)] && free[(b.0, a.1)], "corner cut {:?} -> {:?}", a, b);
                }
            }
        }
        for t in 0..report.steps {
            for (a, pa) in paths.iter().enumerate() {
                for pb in &paths[a + 1..] {
                    prop_assert_ne!(pa[t + 1], pb[t + 1], "two robots in one cell at tick {}", t + 1);
                    prop_assert!(!(pa[t] == pb[t + 1] && pb[t] == pa[t + 1]), "a swap at tick {}", t + 1);
                }
            }
        }
        // The simulator's own counter agrees with what the trajectories show.
        prop_assert_eq!(count_collisions(paths), (0, 0));
    }

    /// A field with a reach, solved only down to its level (and not at all while nothing near
    /// it changes), gives the very run that solving every field from nothing gives, and the
    /// same value at every cell at or above the level, tick by tick, also when a robot stops
    /// working on the way.
    #[test]
    fn fields_with_a_reach_give_the_runs_of_solving_from_scratch(
        free in common::arbitrary_map(16, 16),
        picks in prop::collection::vec(any::<prop::sample::Index>(), 2..9),
        kind in 1u8..5,
        formation in any::<u8>(),
        reach in prop_oneof![3 => 0.5f64..6.0, 1 => Just(f64::INFINITY)],
        no_cutting in any::<bool>(),
        failure in prop::option::of((any::<prop::sample::Index>(), 0usize..12)),
    ) {
        let Some((chosen, goal)) = robots_and_goal(&free, &picks) else {
            return Err(TestCaseError::reject("too few free cells"));
        };
        let make = || -> Box<dyn Behaviour> {
            let shape = match formation % 4 {
                0 => Formation::Chain,
                1 => Formation::Triangle,
                2 => Formation::Diamond,
                _ => Formation::Line,
            };
            match kind {
                1 => Box::new(Swarm::new(goal, 2).with_reach(reach)),
                2 => Box::new(Surround::new(goal, GoalMotion::Evading { every: 2 }, 1).with_reach(reach)),
                3 => Box::new(Surround::new(goal, GoalMotion::Scripted { path: vec![goal], every: 1 }, 2).with_reach(reach)),
                _ => Box::new(InFormation::new(goal, shape, 0.001).with_reach(reach)),
            }
        };
        let map = GridMap::new(free.clone()).unwrap();
        let diagonals = if no_cutting { Diagonals::NoCornerCutting } else { Diagonals::All };
        let sim = |mode| {
            let config = SimConfig::default().with_diagonals(diagonals).with_mode(mode).with_max_ticks(80);
            Simulator::new(&map, &chosen, make(), config).unwrap()
        };
        let (mut fast, mut exact) = (sim(FieldMode::Converge), sim(FieldMode::FromScratch));
        // A robot that stops working becomes an obstacle in every field.
        if let Some((who, at)) = failure {
            let who = who.index(chosen.len());
            fast.fail(who, at).unwrap();
            exact.fail(who, at).unwrap();
        }
        for tick in 1..=60 {
            fast.step().unwrap();
            exact.step().unwrap();
            prop_assert_eq!(fast.positions(), exact.positions(), "tick {}", tick);
            for layer in 0..fast.layers() {
                prop_assert_eq!(fast.reach(layer), exact.reach(layer));
                let Some(r) = fast.reach(layer) else { continue };
                let (a, b) = (fast.field(layer).unwrap(), exact.field(layer).unwrap());
                for ((cell, x), y) in a.values().indexed_iter().zip(b.values().iter()) {
                    if x.abs() >= r.level || y.abs() >= r.level {
                        prop_assert!(x.abs() == y.abs(), "tick {}, layer {}, cell {:?}: {} against {}", tick, layer, cell, x, y);
                    }
                }
            }
        }
    }

    #[test]
    fn formation_error_is_the_optimal_assignment(
        robots in prop::collection::vec((0isize..8, 0isize..8), 0..6),
        slots in prop::collection::vec((0isize..8, 0isize..8), 0..6),
    ) {
        let d = |a: (isize, isize), b: (isize, isize)| (((a.0 - b.0).pow(2) + (a.1 - b.1).pow(2)) as f64).sqrt();
        // Brute force over every injection of the smaller side into the larger.
        fn best(small: &[(isize, isize)], large: &[(isize, isize)], used: &mut Vec<bool>, d: &dyn Fn((isize, isize), (isize, isize)) -> f64) -> f64 {
            let Some((&first, rest)) = small.split_first() else { return 0.0 };
            let mut out = f64::INFINITY;
            for j in 0..large.len() {
                if !used[j] {
                    used[j] = true;
                    out = out.min(d(first, large[j]) + best(rest, large, used, d));
                    used[j] = false;
                }
            }
            out
        }
        let (small, large) = if robots.len() <= slots.len() { (&robots, &slots) } else { (&slots, &robots) };
        let expected = if small.is_empty() { 0.0 } else { best(small, large, &mut vec![false; large.len()], &d) };
        prop_assert!((assignment_error(&robots, &slots) - expected).abs() < 1e-9);
    }
}

#[test]
fn a_single_robot_gets_strictly_closer_with_every_move() {
    let mut runner = proptest::test_runner::TestRunner::default();
    runner
        .run(
            &(
                common::arbitrary_map(16, 16),
                any::<prop::sample::Index>(),
                any::<prop::sample::Index>(),
                any::<bool>(),
            ),
            |(free, a, b, no_cutting)| {
                let cells: Vec<_> = free.indexed_iter().filter(|c| *c.1).map(|c| c.0).collect();
                prop_assume!(cells.len() >= 2);
                let (start, goal) = (cells[a.index(cells.len())], cells[b.index(cells.len())]);
                prop_assume!(start != goal);
                let map = GridMap::new(free.clone()).unwrap();
                let config = SimConfig::default().with_diagonals(if no_cutting {
                    Diagonals::NoCornerCutting
                } else {
                    Diagonals::All
                });
                let mut sim =
                    Simulator::new(&map, &[start], CommonGoal::new(goal), config).unwrap();
                let report = sim.run().unwrap();
                let field = sim.diffusion().solve_goal(goal).unwrap();
                let oracle = common::dijkstra(&free, goal, !no_cutting);
                match oracle[start] {
                    None => {
                        prop_assert!(report.robots[0].unreachable && report.robots[0].moves == 0)
                    }
                    Some(optimal) => {
                        let lengths: Vec<f64> = sim.trajectories()[0]
                            .iter()
                            .map(|&c| field.path_length(c).unwrap())
                            .collect();
                        for w in lengths.windows(2).take(report.robots[0].moves) {
                            prop_assert!(w[1] < w[0], "{:?}", lengths);
                        }
                        prop_assert_eq!(sim.positions()[0], goal);
                        // The paper's rule (the largest neighbour) is not always the cheapest step,
                        // so the path is at least the optimum, and never longer than the moves allow.
                        prop_assert!(report.robots[0].path_length >= optimal - 1e-9);
                        prop_assert!(
                            report.robots[0].path_length
                                <= optimal * std::f64::consts::SQRT_2 + 1e-9
                        );
                    }
                }
                Ok(())
            },
        )
        .unwrap();
}

/// Vertex conflicts and swaps counted pair by pair, the plain way: every pair of robots at
/// every tick.
fn collisions_by_pairs(paths: &[Vec<(usize, usize)>]) -> (usize, usize) {
    let ticks = paths.iter().map(Vec::len).min().unwrap_or(0);
    let (mut vertex, mut swap) = (0, 0);
    for t in 0..ticks {
        for (a, pa) in paths.iter().enumerate() {
            for pb in &paths[a + 1..] {
                vertex += usize::from(pa[t] == pb[t]);
                if t + 1 < ticks && pa[t] != pa[t + 1] {
                    swap += usize::from(pa[t] == pb[t + 1] && pb[t] == pa[t + 1]);
                }
            }
        }
    }
    (vertex, swap)
}

#[test]
fn collisions_are_counted_where_trajectories_meet() {
    // Robots 0 and 1 swap between ticks 0 and 1; robots 1 and 2 share a cell at tick 2;
    // at tick 3 all three stand on one cell, three pairs.
    let paths = vec![
        vec![(0, 0), (0, 1), (0, 1), (1, 1)],
        vec![(0, 1), (0, 0), (1, 0), (1, 1)],
        vec![(2, 0), (1, 0), (1, 0), (1, 1)],
    ];
    assert_eq!(count_collisions(&paths), (4, 1));
    assert_eq!(collisions_by_pairs(&paths), (4, 1));
    // Standing still beside each other is neither.
    assert_eq!(
        count_collisions(&[vec![(0, 0); 3], vec![(0, 1); 3]]),
        (0, 0)
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// On trajectories crowded onto a 2 × 2 grid, where conflicts are common, the counter
    /// agrees with the pair-by-pair count.
    #[test]
    fn collision_counter_agrees_with_pairs(
        paths in proptest::collection::vec(
            proptest::collection::vec((0usize..2, 0usize..2), 5),
            1..6,
        )
    ) {
        prop_assert_eq!(count_collisions(&paths), collisions_by_pairs(&paths));
    }
}
