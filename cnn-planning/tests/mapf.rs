//! MAPF from outside: distance tables against `pathfinding`'s BFS, serial and parallel
//! tables giving the same plans, plans replayed by a checker written here (both move rules),
//! costs by their definition, and errors that name the robot.

use cnn_core::Execution;
use cnn_planning::mapf::{Mapf, MapfConfig, MapfOutcome, MapfPlan, Moves, Refiner, Search};
use cnn_planning::strategy::map_with_free_cells;
use cnn_planning::{Coord, GridMap, PlanningError};
use ndarray::Array2;
use proptest::prelude::*;
use std::time::Duration;

fn steps(moves: Moves) -> Vec<(isize, isize)> {
    let mut s = vec![(-1, 0), (1, 0), (0, -1), (0, 1)];
    if moves == Moves::Eight {
        s.extend([(-1, -1), (-1, 1), (1, -1), (1, 1)]);
    }
    s
}

/// Every move is a wait or one of `moves` onto a free cell; no two robots share a cell or
/// swap; the plan starts at `starts`.
fn check(plan: &MapfPlan, map: &GridMap, starts: &[Coord], moves: Moves) {
    assert_eq!(plan.positions(0).unwrap(), starts);
    for t in 1..=plan.ticks() {
        let (a, b) = (plan.positions(t - 1).unwrap(), plan.positions(t).unwrap());
        let mut seen = std::collections::HashSet::new();
        for k in 0..a.len() {
            let d = (
                b[k].0 as isize - a[k].0 as isize,
                b[k].1 as isize - a[k].1 as isize,
            );
            assert!(
                d == (0, 0) || steps(moves).contains(&d),
                "robot {k} jumps at tick {t}"
            );
            assert!(map.is_free(b[k]), "robot {k} on an obstacle at tick {t}");
            assert!(seen.insert(b[k]), "two robots on {:?} at tick {t}", b[k]);
            for j in 0..a.len() {
                assert!(
                    !(j != k && b[k] == a[j] && b[j] == a[k]),
                    "robots {j} and {k} swap at tick {t}"
                );
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The engine's fields give BFS distances, the same serially and in parallel, and the
    /// plans are valid, reach every goal, and cost at least the lower bound.
    #[test]
    fn plans_are_valid_on_random_maps(
        (map, cells) in map_with_free_cells(4..14, 4..14, 0.2, 12),
        eight in any::<bool>(),
        local in any::<bool>(),
    ) {
        let moves = if eight { Moves::Eight } else { Moves::Four };
        let (starts, goals) = cells.split_at(6);
        let build = |exec| Mapf::new(&map, starts, goals, moves, exec);
        let Ok(mapf) = build(Execution::Parallel) else {
            // A goal cut off from its start: both executions must say so.
            let serial = build(Execution::Serial);
            prop_assert!(matches!(serial, Err(PlanningError::Unreachable { .. })), "{:?}", serial);
            return Ok(());
        };
        let serial = build(Execution::Serial).unwrap();
        for (k, &goal) in goals.iter().enumerate() {
            let next = |&(i, j): &Coord| {
                steps(moves).into_iter()
                    .map(move |(di, dj)| ((i as isize + di) as usize, (j as isize + dj) as usize))
                    .filter(|&c| map.contains(c) && map.is_free(c))
                    .collect::<Vec<_>>()
            };
            let oracle = pathfinding::prelude::bfs_reach(goal, next).collect::<Vec<_>>();
            for c in map.free().indexed_iter().filter(|(_, f)| **f).map(|(c, _)| c) {
                let want = pathfinding::prelude::bfs(&goal, |&x| next(&x), |&x| x == c).map(|p| p.len() - 1);
                prop_assert_eq!(mapf.distance(k, c), want, "robot {} cell {:?}", k, c);
                prop_assert_eq!(serial.distance(k, c), want);
            }
            prop_assert!(!oracle.is_empty());
        }
        let search = if local { Search::Local } else { Search::Lacam };
        let config = MapfConfig::default().with_search(search).with_max_ticks(500);
        let plan = mapf.solve(&config, |_| {});
        prop_assert_eq!(&plan, &serial.solve(&config, |_| {}));
        check(&plan, &map, starts, moves);
        if !local {
            // LaCAM is complete only given the configurations it needs: with its budget of
            // 200 000 it can run out first (the saved regression case needs 2 million with
            // seed 0, and solves in 26 ticks with seed 2; see the test below). Running out
            // is reported, and the plan is then the start, unmoved.
            prop_assert!(
                matches!(plan.outcome, MapfOutcome::Solved | MapfOutcome::NodeBudget),
                "{:?}",
                plan.outcome
            );
            if plan.outcome == MapfOutcome::NodeBudget {
                prop_assert_eq!(plan.ticks(), 0);
            }
        }
        if plan.outcome == MapfOutcome::Solved {
            prop_assert_eq!(plan.solved(), 6);
            prop_assert!(plan.sum_of_costs().unwrap() >= mapf.lower_bound());
            prop_assert_eq!(plan.positions(plan.ticks()).unwrap(), goals);
        }
    }
}

/// The sum of loss of a plan, from its positions: for each tick and robot, 1 unless the
/// robot is on its goal before and after the tick.
fn sum_of_loss(plan: &MapfPlan, goals: &[Coord]) -> usize {
    (1..=plan.ticks())
        .map(|t| {
            let (a, b) = (plan.positions(t - 1).unwrap(), plan.positions(t).unwrap());
            (0..goals.len())
                .filter(|&k| a[k] != goals[k] || b[k] != goals[k])
                .count()
        })
        .sum()
}

/// The least sum of loss of any plan, by Dijkstra over the joint configurations (every
/// combination of waits and 4-moves without a shared cell or a swap): the oracle of LaCAM*.
fn optimal_loss(map: &GridMap, starts: &[Coord], goals: &[Coord]) -> Option<usize> {
    let moves = |&(i, j): &Coord| -> Vec<Coord> {
        [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)]
            .into_iter()
            .map(|(di, dj): (isize, isize)| {
                ((i as isize + di) as usize, (j as isize + dj) as usize)
            })
            .filter(|&c| map.contains(c) && map.is_free(c))
            .collect()
    };
    let successors = |now: &Vec<Coord>| -> Vec<(Vec<Coord>, usize)> {
        let mut out = vec![Vec::new()];
        for k in 0..now.len() {
            out = out
                .into_iter()
                .flat_map(|partial: Vec<Coord>| {
                    moves(&now[k]).into_iter().filter_map(move |c| {
                        let clash = partial
                            .iter()
                            .enumerate()
                            .any(|(j, &d)| d == c || (d == now[k] && c == now[j]));
                        (!clash).then(|| [partial.clone(), vec![c]].concat())
                    })
                })
                .collect();
        }
        out.into_iter()
            .map(|next| {
                let loss = (0..now.len())
                    .filter(|&k| now[k] != goals[k] || next[k] != goals[k])
                    .count();
                (next, loss)
            })
            .collect()
    };
    pathfinding::prelude::dijkstra(&starts.to_vec(), successors, |c| c == goals).map(|(_, c)| c)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Given the time, LaCAM* ends by proving its plan optimal in the sum of loss, and the
    /// plan's loss (recomputed from its positions) is the joint-space Dijkstra's.
    #[test]
    fn lacam_star_finds_the_optimal_sum_of_loss(
        (map, cells) in map_with_free_cells(3..6, 3..6, 0.2, 6),
    ) {
        let (starts, goals) = cells.split_at(3);
        let Ok(mapf) = Mapf::new(&map, starts, goals, Moves::Four, Execution::Serial) else {
            return Ok(());
        };
        let config = MapfConfig::default()
            .with_time_limit(Duration::from_secs(120))
            .with_refiner(Refiner::Lacam)
            // Deeper than any path of configurations (3 robots on at most 36 cells): the
            // depth limit never cuts the search, so an empty open list is a proof.
            .with_max_ticks(50_000);
        let plan = mapf.solve(&config, |_| {});
        let oracle = optimal_loss(&map, starts, goals);
        if plan.outcome != MapfOutcome::Solved {
            prop_assert!(oracle.is_none(), "{:?} with an optimum {:?}", plan.outcome, oracle);
            return Ok(());
        }
        check(&plan, &map, starts, Moves::Four);
        prop_assert!(plan.optimal);
        prop_assert_eq!(Some(sum_of_loss(&plan, goals)), oracle);
    }

    /// Refined plans are valid, reach every goal, and cost no more than the first solution
    /// in what their refiner optimises; the observer of the default refiner (the guided
    /// search, then LNS) hears of every lower sum of costs, ending with the plan's own.
    #[test]
    fn refined_plans_are_valid_and_no_worse(
        (map, cells) in map_with_free_cells(6..14, 6..14, 0.2, 24),
        lns in any::<bool>(),
    ) {
        let (starts, goals) = cells.split_at(12);
        let Ok(mapf) = Mapf::new(&map, starts, goals, Moves::Four, Execution::Serial) else {
            return Ok(());
        };
        let first = mapf.solve(&MapfConfig::default(), |_| {});
        if first.outcome != MapfOutcome::Solved {
            return Ok(());
        }
        let refiner = if lns { Refiner::Lns } else { Refiner::Lacam };
        let config = MapfConfig::default()
            .with_time_limit(Duration::from_millis(150))
            .with_refiner(refiner);
        let mut heard = Vec::new();
        let plan = mapf.solve(&config, |p| {
            if let Some(c) = p.sum_of_costs {
                heard.push(c);
            }
        });
        prop_assert_eq!(plan.outcome, MapfOutcome::Solved);
        check(&plan, &map, starts, Moves::Four);
        prop_assert_eq!(plan.positions(plan.ticks()).unwrap(), goals);
        let soc = plan.sum_of_costs().unwrap();
        prop_assert!(soc >= mapf.lower_bound());
        // Each refiner lowers what it optimises, and only that: LaCAM* the sum of loss (its
        // sum of costs may then rise: a robot on its goal early that steps off later costs
        // less loss than one that arrives late), LNS the sum of costs (its sum of loss may
        // then rise, for the same reason the other way round).
        if !lns {
            prop_assert!(sum_of_loss(&plan, goals) <= sum_of_loss(&first, goals));
            return Ok(());
        }
        prop_assert!(soc <= first.sum_of_costs().unwrap());
        {
            // The guided search and LNS lower the sum of costs itself, and say so each time.
            prop_assert_eq!(heard.first().copied(), first.sum_of_costs());
            prop_assert_eq!(heard.last(), Some(&soc));
            prop_assert!(heard.windows(2).all(|w| w[1] < w[0]), "{:?}", heard);
        }
    }
}

/// Two robots meet head-on in a corridor with one passing place: greedy ascent deadlocks
/// there, the planner does not.
#[test]
fn robots_pass_each_other_in_a_corridor() {
    let mut free = Array2::from_elem((2, 9), false);
    free.row_mut(0).fill(true);
    free[(1, 4)] = true;
    let map = GridMap::new(free).unwrap();
    let (starts, goals) = ([(0, 0), (0, 8)], [(0, 8), (0, 0)]);
    let mapf = Mapf::new(&map, &starts, &goals, Moves::Four, Execution::Serial).unwrap();
    let plan = mapf.solve(&MapfConfig::default(), |_| {});
    assert_eq!(plan.outcome, MapfOutcome::Solved);
    check(&plan, &map, &starts, Moves::Four);
    assert!(plan.path(0).contains(&(1, 4)) || plan.path(1).contains(&(1, 4)));
    assert_eq!(mapf.lower_bound(), 16);
    assert!(
        plan.sum_of_costs().unwrap() >= 18,
        "one of them must step aside and back"
    );
    // PIBT with the swap passes them alone: one backs away to the passing place, pulling the
    // other after it.
    let config = MapfConfig::default()
        .with_search(Search::Local)
        .with_max_ticks(200);
    let swapped = mapf.solve(&config, |_| {});
    assert_eq!(swapped.outcome, MapfOutcome::Solved);
    check(&swapped, &map, &starts, Moves::Four);
    assert_eq!(swapped.positions(swapped.ticks()).unwrap(), goals);
    // Without it, PIBT pushes the other robot to the corridor's end and cycles there: a
    // reached limit is reported, never a plan that is not one.
    let config = config.with_swap(false);
    let local = mapf.solve(&config, |_| {});
    check(&local, &map, &starts, Moves::Four);
    assert_eq!(local.ticks(), 200);
    assert_eq!(local.outcome, MapfOutcome::TickLimit);
    assert!(local.solved() < 2);
    // A plan that failed has no figures that look like results.
    assert_eq!((local.makespan(), local.sum_of_costs()), (None, None));
}

/// Two robots that must swap places in a corridor with no room to pass: the search tries every
/// configuration they can reach and says that no plan exists; with a tick limit too small to
/// try them all, it says the limit was reached instead.
#[test]
fn an_impossible_instance_is_proved_so() {
    let map = GridMap::new(Array2::from_elem((1, 5), true)).unwrap();
    let (starts, goals) = ([(0, 1), (0, 3)], [(0, 3), (0, 1)]);
    let mapf = Mapf::new(&map, &starts, &goals, Moves::Four, Execution::Serial).unwrap();
    let plan = mapf.solve(&MapfConfig::default(), |_| {});
    assert_eq!(plan.outcome, MapfOutcome::Impossible);
    assert_eq!(plan.ticks(), 0);
    assert_eq!((plan.makespan(), plan.sum_of_costs()), (None, None));
    let short = mapf.solve(&MapfConfig::default().with_max_ticks(1), |_| {});
    assert_eq!(short.outcome, MapfOutcome::TickLimit);
}

/// A robot that passes over its goal and comes back costs the tick of its last arrival.
#[test]
fn a_cost_is_the_tick_after_which_the_robot_stays_on_its_goal() {
    // Robot 0 sits on its goal in the corridor's only passing cell's way; robot 1 must pass.
    let mut free = Array2::from_elem((2, 5), false);
    free.row_mut(0).fill(true);
    free[(1, 1)] = true;
    let map = GridMap::new(free).unwrap();
    let mapf = Mapf::new(
        &map,
        &[(0, 2), (0, 0)],
        &[(0, 2), (0, 4)],
        Moves::Four,
        Execution::Serial,
    )
    .unwrap();
    let plan = mapf.solve(&MapfConfig::default(), |_| {});
    assert_eq!(plan.outcome, MapfOutcome::Solved);
    check(&plan, &map, &[(0, 2), (0, 0)], Moves::Four);
    let costs = plan.costs();
    let path = plan.path(0);
    let stays_from = (0..path.len())
        .rev()
        .take_while(|&t| path[t] == (0, 2))
        .last()
        .unwrap();
    assert_eq!(costs[0], stays_from);
    assert!(costs[0] > 0, "robot 0 had to leave its goal: {path:?}");
    assert_eq!(plan.sum_of_costs(), Some(costs.iter().sum::<usize>()));
    assert_eq!(plan.makespan(), Some(*costs.iter().max().unwrap()));
    let mut csv = Vec::new();
    plan.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 2 * (plan.ticks() + 1));
    assert!(text.starts_with("tick,robot,row,col\n0,0,0,2\n0,1,0,0\n"));
}

#[test]
fn bad_instances_name_the_robot() {
    let mut free = Array2::from_elem((3, 3), true);
    free[(1, 1)] = false;
    free[(0, 2)] = false;
    free[(1, 2)] = false;
    free[(2, 1)] = false;
    let map = GridMap::new(free).unwrap();
    let mapf = |s: &[Coord], g: &[Coord]| Mapf::new(&map, s, g, Moves::Four, Execution::Serial);
    assert!(matches!(mapf(&[], &[]), Err(PlanningError::NoRobots)));
    assert!(matches!(
        mapf(&[(0, 0)], &[]),
        Err(PlanningError::Count { .. })
    ));
    let e = mapf(&[(0, 0), (1, 1)], &[(1, 0), (2, 0)]).unwrap_err();
    assert!(e.to_string().contains("robot 1's start"), "{e}");
    let e = mapf(&[(0, 0)], &[(5, 0)]).unwrap_err();
    assert!(e.to_string().contains("robot 0's goal"), "{e}");
    assert!(matches!(
        mapf(&[(0, 0), (0, 0)], &[(1, 0), (2, 0)]),
        Err(PlanningError::SharedStart {
            first: 0,
            second: 1,
            ..
        })
    ));
    assert!(matches!(
        mapf(&[(0, 0), (1, 0)], &[(2, 0), (2, 0)]),
        Err(PlanningError::SharedGoal {
            first: 0,
            second: 1,
            cell: (2, 0)
        })
    ));
    // (2, 2) is walled off.
    assert!(matches!(
        mapf(&[(0, 0)], &[(2, 2)]),
        Err(PlanningError::Unreachable {
            from: (0, 0),
            goal: (2, 2)
        })
    ));
}

/// An instance proptest found, solved with and without the swap and with other seeds; a
/// node budget smaller than any plan's length (robot 2 is 13 moves from its goal, so every
/// plan passes 14 configurations) ends as such, never as a plan.
#[test]
fn lacam_reports_its_budget_and_solves_with_another_seed() {
    let rows = [
        "##.######",
        "#.#####.#",
        "######..#",
        "#####.##.",
        "###..####",
        "#.#####.#",
        "#.#####.#",
        "######..#",
        "#.##.####",
        ".#####.#.",
        "#####.###",
    ];
    let free = Array2::from_shape_fn((11, 9), |(i, j)| rows[i].as_bytes()[j] == b'#');
    let map = GridMap::new(free).unwrap();
    let starts = [(1, 5), (6, 2), (9, 7), (4, 1), (8, 0), (5, 8)];
    let goals = [(0, 8), (6, 5), (0, 3), (2, 8), (1, 4), (0, 1)];
    let mapf = Mapf::new(&map, &starts, &goals, Moves::Four, Execution::Serial).unwrap();
    let swapped = mapf.solve(&MapfConfig::default().with_max_ticks(500), |_| {});
    assert_eq!(swapped.outcome, MapfOutcome::Solved);
    check(&swapped, &map, &starts, Moves::Four);
    assert!(mapf.distance(2, starts[2]).unwrap() >= 13);
    let config = MapfConfig::default().with_max_ticks(500).with_swap(false);
    let stuck = mapf.solve(&config.with_max_nodes(13), |_| {});
    assert_eq!(stuck.outcome, MapfOutcome::NodeBudget);
    assert_eq!(stuck.ticks(), 0);
    assert_eq!(stuck.sum_of_costs(), None);
    for seed in [0, 2] {
        let plan = mapf.solve(&config.with_seed(seed), |_| {});
        assert_eq!(plan.outcome, MapfOutcome::Solved, "seed {seed}");
        check(&plan, &map, &starts, Moves::Four);
        assert_eq!(plan.positions(plan.ticks()).unwrap(), goals);
    }
}
