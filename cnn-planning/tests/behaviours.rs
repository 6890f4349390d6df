//! Every behaviour of the paper, run end to end on small maps.

use cnn_planning::{
    AsciiMap, Behaviour, CommonGoal, Diagonals, FieldMode, Formation, GoalMotion, InFormation,
    PlanningError, RunReport, SimConfig, Simulator, SlotProblem, Surround, Swarm,
};

fn world(text: &str) -> AsciiMap {
    AsciiMap::parse(text).unwrap()
}

fn run(
    w: &AsciiMap,
    behaviour: impl Behaviour + 'static,
    config: SimConfig,
) -> (Simulator, RunReport) {
    let mut sim = Simulator::new(&w.map, &w.robots, behaviour, config).unwrap();
    let report = sim.run().unwrap();
    (sim, report)
}

/// No robot ever stands on an obstacle, and collisions are zero.
fn assert_clean(w: &AsciiMap, sim: &Simulator, report: &RunReport) {
    assert_eq!(report.collisions(), 0, "{report:?}");
    for t in sim.trajectories() {
        for &c in t {
            assert!(w.map.is_free(c), "robot on obstacle {c:?}");
        }
        for pair in t.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            assert!(
                a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1,
                "jump {a:?} -> {b:?}"
            );
        }
    }
}

/// From the positions and the map alone: robots on the goal, or unable to get closer to it
/// (every neighbour nearer the goal, by a Dijkstra written here over integer-scaled octile
/// costs, is taken by another robot). The count to hold the simulator's `reached` to.
fn packed(
    w: &AsciiMap,
    positions: &[(usize, usize)],
    goal: (usize, usize),
    no_cutting: bool,
) -> usize {
    let (rows, cols) = (w.map.rows(), w.map.cols());
    let free = |i: isize, j: isize| {
        i >= 0
            && j >= 0
            && (i as usize) < rows
            && (j as usize) < cols
            && w.map.is_free((i as usize, j as usize))
    };
    let next = |&(i, j): &(usize, usize)| {
        let mut out = Vec::new();
        for di in -1isize..=1 {
            for dj in -1isize..=1 {
                let (a, b) = (i as isize + di, j as isize + dj);
                let diagonal = di != 0 && dj != 0;
                let cut = diagonal
                    && !(free(i as isize + di, j as isize) && free(i as isize, j as isize + dj));
                if (di, dj) != (0, 0) && free(a, b) && !(no_cutting && cut) {
                    out.push((
                        (a as usize, b as usize),
                        if diagonal { 1_482_910u64 } else { 1_048_576 },
                    ));
                }
            }
        }
        out
    };
    let mut dist = pathfinding::prelude::dijkstra_all(&goal, next);
    dist.insert(goal, (goal, 0));
    positions
        .iter()
        .filter(|&&p| {
            p == goal
                || next(&p)
                    .iter()
                    .all(|&(q, _)| dist[&q].1 >= dist[&p].1 || positions.contains(&q))
        })
        .count()
}

const OPEN: &str = "
    0.........
    ..........
    1...##....
    ....##....
    2.........
    ....3....G
";

/// One robot in corridors, with a dead end on the way.
const CORRIDORS: &str = "
    0....#....
    .###.#.##.
    ...#...#G.
    .#.#####..
    .#........
";

#[test]
fn a_single_robot_follows_a_strictly_improving_path() {
    let w = world(CORRIDORS);
    let goal = w.goal.unwrap();
    let (sim, report) = run(&w, CommonGoal::new(goal), SimConfig::default());
    assert_clean(&w, &sim, &report);
    assert!(report.robots[0].reached);
    assert_eq!(sim.positions()[0], goal);
    let field = sim.diffusion().solve_goal(goal).unwrap();
    let lengths: Vec<f64> = sim.trajectories()[0]
        .iter()
        .map(|&c| field.path_length(c).unwrap())
        .collect();
    for pair in lengths.windows(2).filter(|p| p[0] != 0.0) {
        assert!(pair[1] < pair[0], "distance did not fall: {lengths:?}");
    }
    // On this map the largest-neighbour rule happens to find a shortest path.
    assert!((report.robots[0].path_length - lengths[0]).abs() < 1e-9);
}

#[test]
fn an_unreachable_goal_is_reported_not_wandered_towards() {
    let w = world(
        "
        0..#...
        ...#.G.
        ...#...
    ",
    );
    let (sim, report) = run(&w, CommonGoal::new(w.goal.unwrap()), SimConfig::default());
    assert!(report.robots[0].unreachable);
    assert!(!report.robots[0].reached);
    assert_eq!(report.robots[0].moves, 0);
    assert_eq!(sim.positions()[0], (0, 0));
}

#[test]
fn a_team_with_a_common_goal_surrounds_it() {
    let w = world(OPEN);
    let goal = w.goal.unwrap();
    for diagonals in [Diagonals::All, Diagonals::NoCornerCutting] {
        let (sim, report) = run(
            &w,
            CommonGoal::new(goal),
            SimConfig::default().with_diagonals(diagonals),
        );
        assert_clean(&w, &sim, &report);
        assert!(report.settled());
        let no_cutting = diagonals == Diagonals::NoCornerCutting;
        assert_eq!(
            packed(&w, sim.positions(), goal, no_cutting),
            4,
            "at {:?}",
            sim.positions()
        );
        assert_eq!(report.reached(), 4, "{report:?}");
        assert!(sim.positions().contains(&goal));
    }
}

#[test]
fn the_team_also_gets_there_with_a_continual_field() {
    let w = world(OPEN);
    let goal = w.goal.unwrap();
    let config = SimConfig::default().with_mode(FieldMode::Continual { steps_per_move: 3 });
    let (sim, report) = run(&w, CommonGoal::new(goal), config);
    assert_clean(&w, &sim, &report);
    assert_eq!(
        packed(&w, sim.positions(), goal, false),
        4,
        "at {:?}",
        sim.positions()
    );
    assert_eq!(report.reached(), 4, "{report:?}");
}

#[test]
fn a_swarm_forms_behind_the_leader() {
    let w = world(OPEN);
    let goal = w.goal.unwrap();
    let (sim, report) = run(&w, Swarm::new(goal, 3), SimConfig::default());
    assert_clean(&w, &sim, &report);
    // Robot 3 is nearest to the goal, so it leads.
    assert_eq!(report.leader, Some(3));
    assert_eq!(sim.positions()[3], goal);
    assert_eq!(report.reached(), 4, "{report:?} at {:?}", sim.positions());
}

#[test]
fn wide_robots_plan_on_dilated_obstacles() {
    let w = world(
        "
        ..........
        .0........
        ..........
        #####.####
        ..........
        ........G.
        ..........
    ",
    );
    let goal = w.goal.unwrap();
    // One cell wide, the robot passes the one-cell gap; three cells wide, it cannot.
    let (_, narrow) = run(&w, CommonGoal::new(goal), SimConfig::default());
    assert!(narrow.robots[0].reached);
    let (sim, wide) = run(
        &w,
        CommonGoal::new(goal),
        SimConfig::default().with_robot_width(3),
    );
    assert!(wide.robots[0].unreachable && !wide.robots[0].reached);
    assert_eq!(sim.positions()[0], (1, 1));
    // With a three-cell gap it passes, keeping clear of the walls.
    let w3 = world(&w_text_with_gap());
    let (sim, wide) = run(
        &w3,
        CommonGoal::new(goal),
        SimConfig::default().with_robot_width(3),
    );
    assert!(wide.robots[0].reached, "{wide:?}");
    // Every cell of its path keeps its 3 × 3 footprint clear of obstacles.
    for &(i, j) in &sim.trajectories()[0] {
        for (di, dj) in [
            (-1, -1),
            (-1, 0),
            (-1, 1),
            (0, -1),
            (0, 1),
            (1, -1),
            (1, 0),
            (1, 1),
        ] {
            assert!(
                w3.map
                    .is_free(((i as isize + di) as usize, (j as isize + dj) as usize)),
                "footprint at {:?}",
                (i, j)
            );
        }
    }
    // A robot that sticks out of the map is refused at once.
    assert!(matches!(
        Simulator::new(
            &w.map,
            &[(0, 0)],
            CommonGoal::new(goal),
            SimConfig::default().with_robot_width(3)
        ),
        Err(PlanningError::OnObstacle { .. })
    ));
}

fn w_text_with_gap() -> String {
    "
        ..........
        .0........
        ..........
        ####...###
        ..........
        ........G.
        ..........
    "
    .to_string()
}

#[test]
fn robots_surround_a_scripted_moving_goal() {
    let w = world(
        "
        0.........
        ..........
        1.........
        ..........
        2.......3.
        ..........
    ",
    );
    let path: Vec<_> = (2..=8).map(|j| (3, j)).chain([(4, 8), (5, 8)]).collect();
    let behaviour = Surround::new((3, 1), GoalMotion::Scripted { path, every: 2 }, 1);
    let (sim, report) = run(&w, behaviour, SimConfig::default());
    assert_clean(&w, &sim, &report);
    assert_eq!(
        report.reached(),
        4,
        "{report:?} at {:?}, goal {:?}",
        sim.positions(),
        sim.goal()
    );
    // The goal followed its script until the robots boxed it in.
    let moves = sim.goal_track().windows(2).filter(|p| p[0] != p[1]).count();
    assert!(moves >= 5, "the goal moved {moves} times");
}

#[test]
fn robots_corner_an_evading_goal() {
    let w = world(
        "
        0........
        .........
        ....G....
        .........
        1.......2
    ",
    );
    let behaviour = Surround::new(w.goal.unwrap(), GoalMotion::Evading { every: 2 }, 1);
    let config = SimConfig::default().with_max_ticks(200);
    let (sim, report) = run(&w, behaviour, config);
    assert_clean(&w, &sim, &report);
    assert_eq!(
        report.reached(),
        3,
        "{report:?} at {:?}, goal {:?}",
        sim.positions(),
        sim.goal()
    );
    assert!(
        sim.goal_track().len() > 2 && sim.goal_track().windows(2).any(|p| p[0] != p[1]),
        "the goal never moved"
    );
}

fn formation_world() -> AsciiMap {
    world(
        "
        ..............
        .0.1..........
        ..2.3.5.......
        ..........6...
        ..............
        ..............
        ..............
        ..............
        ..........G...
        ..............
        ..............
        ..............
    ",
    )
}

#[test]
fn every_formation_forms_at_the_goal() {
    let w = formation_world();
    let goal = w.goal.unwrap();
    for formation in [
        Formation::Chain,
        Formation::Triangle,
        Formation::Diamond,
        Formation::Line,
        Formation::Custom(vec![(1, 1), (1, -1), (2, 2), (2, -2), (3, 0), (2, 0)]),
    ] {
        let behaviour = InFormation::new(goal, formation.clone(), 0.01);
        let (sim, report) = run(&w, behaviour, SimConfig::default());
        assert_clean(&w, &sim, &report);
        assert_eq!(
            report.formation_error,
            Some(0.0),
            "{formation:?}: {report:?} at {:?}, slots {:?}",
            sim.positions(),
            sim.slots()
        );
        assert!(report.time_to_form.is_some());
        assert_eq!(report.reached(), 6, "{formation:?}");
        // From the positions alone: the leader on the goal and the followers exactly on the
        // formation's cells behind it, for one of the four headings.
        let positions = sim.positions();
        assert!(positions.contains(&goal), "{formation:?}: {positions:?}");
        let mut followers: Vec<_> = positions.iter().copied().filter(|&p| p != goal).collect();
        followers.sort_unstable();
        let formed = [(-1, 0), (1, 0), (0, -1), (0, 1)]
            .into_iter()
            .any(|heading| {
                let mut cells: Vec<_> = formation
                    .slots(goal, heading, followers.len(), w.map.rows(), w.map.cols())
                    .into_iter()
                    .map(|(c, _)| c)
                    .collect();
                cells.sort_unstable();
                cells == followers
            });
        assert!(formed, "{formation:?}: followers at {followers:?}");
    }
}

#[test]
fn a_triangle_squeezes_through_a_passage_and_forms_again() {
    let w = world(
        "
        ..................
        .0.1..............
        ..2.3.............
        ######.###########
        ######.###########
        ..................
        ..................
        ..................
        ..................
        ..................
        ........G.........
    ",
    );
    let goal = w.goal.unwrap();
    let behaviour = InFormation::new(goal, Formation::Triangle, 0.01);
    let mut sim = Simulator::new(&w.map, &w.robots, behaviour, SimConfig::default()).unwrap();
    let mut broken = false;
    while sim.tick() < 300 {
        sim.step().unwrap();
        let report = sim.report();
        let slots = report.formation.as_ref().unwrap().slots.clone();
        // The formation cannot be kept in the passage (fig. 7c): slots fall on the walls and
        // are moved to the nearest cells that can hold them.
        if sim.positions().iter().any(|p| p.0 == 4)
            && slots
                .iter()
                .any(|s| s.problem == Some(SlotProblem::Obstacle) && s.cell.is_some())
        {
            broken = true;
        }
        assert!(sim.slots().iter().all(|&c| w.map.is_free(c)), "{slots:?}");
        if report.settled() {
            break;
        }
    }
    let report = sim.report();
    assert!(broken, "the passage never broke the formation");
    assert_clean(&w, &sim, &report);
    assert_eq!(
        report.formation_error,
        Some(0.0),
        "{report:?} at {:?}",
        sim.positions()
    );
}

#[test]
fn epsilon_must_keep_constraint_16() {
    let w = formation_world();
    let behaviour = InFormation::new(w.goal.unwrap(), Formation::Chain, 0.5);
    match Simulator::new(&w.map, &w.robots, behaviour, SimConfig::default()) {
        Err(PlanningError::Epsilon {
            epsilon,
            max_dist,
            min_step,
        }) => {
            assert_eq!((epsilon, max_dist, min_step), (0.5, 5.0, 1.0));
        }
        other => panic!("expected an epsilon error, got {other:?}"),
    }
    let behaviour = InFormation::new(w.goal.unwrap(), Formation::Chain, f64::NAN);
    assert!(matches!(
        Simulator::new(&w.map, &w.robots, behaviour, SimConfig::default()),
        Err(PlanningError::Setting { .. })
    ));
}

/// A robot that stops working stays put as an obstacle; the others still complete.
#[test]
fn a_robot_that_stops_working_does_not_stop_the_others() {
    let w = formation_world();
    let goal = w.goal.unwrap();
    let behaviours: [Box<dyn Behaviour>; 4] = [
        Box::new(CommonGoal::new(goal)),
        Box::new(Swarm::new(goal, 3)),
        Box::new(Surround::new(
            (5, 7),
            GoalMotion::Scripted {
                path: vec![(5, 8), (5, 9)],
                every: 3,
            },
            1,
        )),
        Box::new(InFormation::new(goal, Formation::Chain, 0.01)),
    ];
    for behaviour in behaviours {
        let mut sim = Simulator::new(&w.map, &w.robots, behaviour, SimConfig::default()).unwrap();
        sim.fail(2, 3).unwrap();
        let report = sim.run().unwrap();
        assert_clean(&w, &sim, &report);
        assert!(report.robots[2].failed);
        let stuck = sim.trajectories()[2][3];
        assert!(
            sim.trajectories()[2][3..].iter().all(|&c| c == stuck),
            "the failed robot moved"
        );
        let others = (0..6)
            .filter(|&i| i != 2)
            .filter(|&i| report.robots[i].reached)
            .count();
        assert_eq!(
            others,
            5,
            "{:?}: {report:?} at {:?}",
            sim.behaviour(),
            sim.positions()
        );
        if let Some(e) = report.formation_error {
            assert_eq!(e, 0.0);
        }
    }
    let mut sim = Simulator::new(
        &w.map,
        &w.robots,
        CommonGoal::new(goal),
        SimConfig::default(),
    )
    .unwrap();
    assert!(matches!(
        sim.fail(9, 0),
        Err(PlanningError::NoSuchRobot {
            index: 9,
            robots: 6
        })
    ));
}

#[test]
fn bad_setups_are_refused() {
    let w = world(OPEN);
    let goal = w.goal.unwrap();
    assert!(matches!(
        Simulator::new(&w.map, &[], CommonGoal::new(goal), SimConfig::default()),
        Err(PlanningError::NoRobots)
    ));
    assert!(matches!(
        Simulator::new(
            &w.map,
            &[(0, 0), (0, 0)],
            CommonGoal::new(goal),
            SimConfig::default()
        ),
        Err(PlanningError::SharedStart {
            first: 0,
            second: 1,
            ..
        })
    ));
    assert!(matches!(
        Simulator::new(
            &w.map,
            &[(2, 4)],
            CommonGoal::new(goal),
            SimConfig::default()
        ),
        Err(PlanningError::OnObstacle { .. })
    ));
    assert!(matches!(
        Simulator::new(
            &w.map,
            &[(0, 0)],
            CommonGoal::new((9, 99)),
            SimConfig::default()
        ),
        Err(PlanningError::OutsideMap { .. })
    ));
    let zero = Surround::new(goal, GoalMotion::Evading { every: 1 }, 0);
    assert!(matches!(
        Simulator::new(&w.map, &[(0, 0)], zero, SimConfig::default()),
        Err(PlanningError::Setting { what: "radius", .. })
    ));
}

#[test]
fn moves_from_outside_the_map_are_none() {
    let w = world(OPEN);
    let sim = Simulator::new(
        &w.map,
        &w.robots,
        CommonGoal::new(w.goal.unwrap()),
        SimConfig::default(),
    )
    .unwrap();
    let d = sim.diffusion();
    assert_eq!(d.moves((99, 99)).count(), 0);
    let field = sim.goal_field().unwrap();
    assert!(
        d.best_move((99, 99), |c| field.value(c), |_| false)
            .is_none()
    );
    assert_eq!(d.ascent(&field, (99, 99), 10), vec![(99, 99)]);
    assert!(!sim.working(42));
}

/// Eqs. 4–6 as a behaviour of one's own: the goal held at G instead of a floor v. Its field is
/// the field of §3, and its robot walks the same path as under eqs. 8–10.
#[test]
fn a_goal_held_at_g_gives_the_field_of_section_3() {
    #[derive(Debug)]
    struct HeldGoal((usize, usize));
    impl Behaviour for HeldGoal {
        fn goal(&self) -> (usize, usize) {
            self.0
        }
        fn inputs(
            &mut self,
            _layer: usize,
            world: &cnn_planning::World<'_>,
            inputs: &mut cnn_planning::Inputs,
        ) -> Result<(), PlanningError> {
            inputs.hold(self.0, world.g())
        }
        fn reached(&self, world: &cnn_planning::World<'_>) -> Vec<bool> {
            world.robots().iter().map(|&p| p == self.0).collect()
        }
    }
    let w = world(CORRIDORS);
    let goal = w.goal.unwrap();
    let (held, report) = run(&w, HeldGoal(goal), SimConfig::default());
    assert_eq!(report.reached(), 1);
    let (floored, _) = run(&w, CommonGoal::new(goal), SimConfig::default());
    assert_eq!(held.trajectories(), floored.trajectories());
    // The continual field holds the goal too (its fixed mask), and gets the robot there.
    let continual = SimConfig::default().with_mode(FieldMode::Continual { steps_per_move: 3 });
    let (_, report) = run(&w, HeldGoal(goal), continual);
    assert_eq!(report.reached(), 1, "{report:?}");
    let section3 = held.diffusion().solve_goal(goal).unwrap();
    let field = held.goal_field().unwrap();
    for (a, b) in field.values().iter().zip(section3.values()) {
        assert_eq!(a.abs(), *b);
    }
    // Bad held cells are refused when the simulator first asks for the inputs.
    for (cell, value) in [
        (goal, f64::NAN),
        (goal, f64::INFINITY),
        (goal, -1.0),
        ((1, 1), 5.0),
        ((9, 99), 5.0),
    ] {
        #[derive(Debug)]
        struct Bad((usize, usize), f64);
        impl Behaviour for Bad {
            fn goal(&self) -> (usize, usize) {
                self.0
            }
            fn inputs(
                &mut self,
                _layer: usize,
                _world: &cnn_planning::World<'_>,
                inputs: &mut cnn_planning::Inputs,
            ) -> Result<(), PlanningError> {
                inputs.hold(self.0, self.1)
            }
            fn reached(&self, world: &cnn_planning::World<'_>) -> Vec<bool> {
                vec![false; world.robots().len()]
            }
        }
        let err =
            Simulator::new(&w.map, &w.robots, Bad(cell, value), SimConfig::default()).unwrap_err();
        assert!(
            matches!(
                err,
                PlanningError::Setting { .. }
                    | PlanningError::OnObstacle { .. }
                    | PlanningError::OutsideMap { .. }
            ),
            "{cell:?} {value}: {err}"
        );
    }
}
