//! Every behaviour on Moving AI maps (maze512-32-9, 8room_000, random-64-64-20), checked from
//! the outside: the run's CSV trajectories are read back and checked against the `.map` file's
//! own characters by a checker that shares nothing with the simulator (no GridMap, no
//! collision counter): free cells only, 8-connected unit moves without corner cutting, no two
//! robots on a cell, no swaps. What the report says of the robots (reached, in a slot, walled
//! off) is checked against their final cells, and walled-off claims against a breadth-first
//! search of the `pathfinding` crate over the map's characters.
//!
//! A workspace test: it reads `../shared/data/movingai` beside the checkout and fails, naming
//! the file, when it is absent.

use cnn_planning::{
    Behaviour, CommonGoal, Ending, FieldMode, FollowerFate, Formation, GoalMotion, GridMap,
    InFormation, RunReport, SimConfig, Simulator, Surround, Swarm, random_starts,
};
use std::collections::{HashMap, HashSet};
use std::time::Instant;

fn path(name: &str) -> String {
    format!(
        "{}/../../shared/data/movingai/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// The map as its file says: `true` where the character is passable (`.`, `G`, `S`).
fn passable(name: &str) -> Vec<Vec<bool>> {
    let text = std::fs::read_to_string(path(name)).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (the shared data must be beside the checkout)",
            path(name)
        )
    });
    let lines: Vec<&str> = text.lines().collect();
    let start = lines.iter().position(|l| l.trim() == "map").unwrap() + 1;
    lines[start..]
        .iter()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.trim_end()
                .chars()
                .map(|c| matches!(c, '.' | 'G' | 'S'))
                .collect()
        })
        .collect()
}

/// Reads the CSV back and checks every rule of the benchmark; returns every robot's cell at
/// every tick.
fn check(
    csv: &str,
    free: &[Vec<bool>],
    robots: usize,
    starts: &[(usize, usize)],
) -> Vec<Vec<(usize, usize)>> {
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("tick,robot,row,col"));
    let mut ticks: Vec<Vec<(usize, usize)>> = Vec::new();
    for (n, line) in lines.enumerate() {
        let f: Vec<usize> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(f.len(), 4, "line {}: {line}", n + 2);
        let (t, r, cell) = (f[0], f[1], (f[2], f[3]));
        assert_eq!(
            (t, r),
            (n / robots, n % robots),
            "line {}: rows out of order",
            n + 2
        );
        if r == 0 {
            ticks.push(Vec::with_capacity(robots));
        }
        ticks[t].push(cell);
    }
    assert!(!ticks.is_empty() && ticks.iter().all(|t| t.len() == robots));
    assert_eq!(ticks[0], starts, "tick 0 must be the starts");
    let open =
        |(i, j): (usize, usize)| free.get(i).and_then(|row| row.get(j)).copied() == Some(true);
    for (t, cells) in ticks.iter().enumerate() {
        let mut seen = HashSet::new();
        for (r, &c) in cells.iter().enumerate() {
            assert!(open(c), "tick {t}: robot {r} on a blocked cell {c:?}");
            assert!(seen.insert(c), "tick {t}: two robots on {c:?}");
        }
        if t == 0 {
            continue;
        }
        let before: HashMap<(usize, usize), usize> = ticks[t - 1]
            .iter()
            .enumerate()
            .map(|(r, &c)| (c, r))
            .collect();
        for (r, (&a, &b)) in ticks[t - 1].iter().zip(cells).enumerate() {
            let (di, dj) = (a.0.abs_diff(b.0), a.1.abs_diff(b.1));
            assert!(
                di <= 1 && dj <= 1,
                "tick {t}: robot {r} jumps {a:?} -> {b:?}"
            );
            if di == 1 && dj == 1 {
                assert!(
                    open((a.0, b.1)) && open((b.0, a.1)),
                    "tick {t}: robot {r} cuts a corner {a:?} -> {b:?}"
                );
            }
            if a != b
                && let Some(&s) = before.get(&b)
            {
                assert!(
                    cells[s] != a,
                    "tick {t}: robots {r} and {s} swap {a:?} <-> {b:?}"
                );
            }
        }
    }
    ticks
}

/// The goal: the free cell nearest the centre.
fn centre(free: &[Vec<bool>]) -> (usize, usize) {
    let (ci, cj) = (free.len() / 2, free[0].len() / 2);
    (0..free.len())
        .flat_map(|i| (0..free[0].len()).map(move |j| (i, j)))
        .filter(|&(i, j)| free[i][j])
        .min_by_key(|&(i, j)| (i.abs_diff(ci).pow(2) + j.abs_diff(cj).pow(2), i, j))
        .unwrap()
}

/// A finished run: the simulator, its report, the trajectories read back, the goal.
type Run = (
    Simulator,
    RunReport,
    Vec<Vec<(usize, usize)>>,
    (usize, usize),
);

/// Runs `behaviour` with `n` robots seeded within path length `within` of the goal.
fn run(
    name: &str,
    n: usize,
    within: f64,
    behaviour: impl Fn((usize, usize)) -> Box<dyn Behaviour>,
) -> Run {
    let free = passable(name);
    let map = GridMap::from_file(path(name)).unwrap();
    let goal = centre(&free);
    let config = SimConfig::for_map(&map);
    let diffusion = cnn_planning::Diffusion::new(
        &map,
        cnn_templates::DistanceTemplate::new(
            cnn_core::Moore(1),
            cnn_templates::Metric::Euclidean,
            cnn_templates::CellSize::UNIT,
        )
        .unwrap(),
        config.diagonals,
    )
    .unwrap();
    let field = diffusion.solve_goal(goal).unwrap();
    let starts = random_starts(&map, n, 11, |c| {
        c != goal && field.path_length(c).is_some_and(|d| d <= within)
    })
    .unwrap();
    let mut sim = Simulator::new(&map, &starts, behaviour(goal), config).unwrap();
    let report = sim.run().unwrap();
    let mut csv = Vec::new();
    sim.write_csv(&mut csv).unwrap();
    let ticks = check(&String::from_utf8(csv).unwrap(), &free, n, &starts);
    assert_eq!(ticks.len(), report.steps + 1);
    (sim, report, ticks, goal)
}

/// The robots joined to the goal through 8-adjacent robots, from their final cells alone.
fn packed_around(cells: &[(usize, usize)], goal: (usize, usize)) -> usize {
    let set: HashSet<_> = cells.iter().copied().collect();
    if !set.contains(&goal) {
        return 0;
    }
    let mut seen = HashSet::from([goal]);
    let mut stack = vec![goal];
    while let Some((i, j)) = stack.pop() {
        for di in -1isize..=1 {
            for dj in -1isize..=1 {
                let c = (i.wrapping_add_signed(di), j.wrapping_add_signed(dj));
                if set.contains(&c) && seen.insert(c) {
                    stack.push(c);
                }
            }
        }
    }
    seen.len()
}

const MAPS: [&str; 3] = [
    "maze/maze512-32-9.map",
    "rooms/8room_000.map",
    "mapf/random-64-64-20.map",
];

#[test]
fn a_team_packs_around_a_common_goal_on_every_map() {
    for name in MAPS {
        let (_, report, ticks, goal) =
            run(name, 50, f64::INFINITY, |g| Box::new(CommonGoal::new(g)));
        assert_eq!(report.outcome, Ending::Settled, "{name}");
        let last = ticks.last().unwrap();
        assert_eq!(packed_around(last, goal), 50, "{name}: {last:?}");
    }
}

#[test]
fn a_swarm_gathers_behind_its_leader_on_every_map() {
    for name in MAPS {
        let (sim, report, ticks, goal) = run(name, 20, 150.0, |g| Box::new(Swarm::new(g, 3)));
        assert_eq!(report.outcome, Ending::Settled, "{name}");
        let last = ticks.last().unwrap();
        assert_eq!(last[sim.leader().unwrap()], goal, "{name}");
        assert_eq!(packed_around(last, goal), 20, "{name}: {last:?}");
    }
}

#[test]
fn robots_surround_an_evading_goal_on_every_map() {
    for name in MAPS {
        let (sim, report, ticks, _) = run(name, 12, 60.0, |g| {
            Box::new(Surround::new(g, GoalMotion::Evading { every: 3 }, 2))
        });
        let goal = sim.goal();
        eprintln!("{name}: {} ticks {:?}", report.steps, report.outcome);
        let last = ticks.last().unwrap();
        let near = last
            .iter()
            .filter(|c| c.0.abs_diff(goal.0).max(c.1.abs_diff(goal.1)) <= 2)
            .count();
        assert!(near >= 4, "{name}: {near} robots near {goal:?}: {report:?}");
        assert_eq!(near, report.reached(), "{name}");
        assert!(
            sim.goal_track().windows(2).any(|w| w[0] != w[1]),
            "{name}: the goal never moved"
        );
    }
}

#[test]
fn every_formation_ends_with_every_follower_in_a_slot_or_reported() {
    let free_of = |name: &str| passable(name);
    for name in MAPS {
        let free = free_of(name);
        for formation in [
            Formation::Chain,
            Formation::Triangle,
            Formation::Diamond,
            Formation::Line,
        ] {
            let (sim, report, ticks, goal) = run(name, 12, 100.0, |g| {
                Box::new(InFormation::new(g, formation.clone(), 0.02))
            });
            let last = ticks.last().unwrap();
            let leader = report.leader.unwrap();
            assert_eq!(last[leader], goal, "{name} {formation:?}");
            let f = report.formation.as_ref().unwrap();
            assert_eq!(f.slots.len(), 11, "{name} {formation:?}");
            for s in &f.slots {
                if let Some((i, j)) = s.cell {
                    assert!(free[i][j], "{name} {formation:?}: slot on a wall {s:?}");
                }
                // A slot off its ideal cell says why.
                let ideal_ok = s.ideal.0 >= 0
                    && s.ideal.1 >= 0
                    && s.cell == Some((s.ideal.0 as usize, s.ideal.1 as usize));
                assert_eq!(ideal_ok, s.problem.is_none(), "{name} {formation:?}: {s:?}");
            }
            assert_eq!(f.followers.len(), 11);
            for &(robot, fate) in &f.followers {
                match fate {
                    FollowerFate::InSlot { slot } => {
                        assert_eq!(
                            Some(last[robot]),
                            f.slots[slot].cell,
                            "{name} {formation:?}"
                        )
                    }
                    other => assert!(
                        matches!(
                            other,
                            FollowerFate::Stuck | FollowerFate::NoSlot | FollowerFate::TimedOut
                        ),
                        "{name} {formation:?}: robot {robot} {other:?}"
                    ),
                }
            }
            let in_slot = f
                .followers
                .iter()
                .filter(|(_, fate)| matches!(fate, FollowerFate::InSlot { .. }))
                .count();
            assert!(
                in_slot >= 8,
                "{name} {formation:?}: only {in_slot} of 11 in a slot: {f:?}"
            );
            let _ = sim;
        }
    }
}

/// The incremental fields (repairs, bounded solves) give the very run that solving every field
/// from nothing gives.
#[test]
fn incremental_fields_give_the_same_runs_as_solving_from_scratch() {
    let name = "mapf/random-64-64-20.map";
    let map = GridMap::from_file(path(name)).unwrap();
    let free = passable(name);
    let goal = centre(&free);
    let starts = random_starts(&map, 16, 5, |c| c != goal).unwrap();
    let behaviours: Vec<Box<dyn Fn() -> Box<dyn Behaviour>>> = vec![
        Box::new(move || Box::new(CommonGoal::new(goal))),
        Box::new(move || Box::new(Swarm::new(goal, 3))),
        Box::new(move || Box::new(Surround::new(goal, GoalMotion::Evading { every: 2 }, 2))),
        Box::new(move || Box::new(InFormation::new(goal, Formation::Triangle, 0.02))),
    ];
    for make in &behaviours {
        let mut runs = Vec::new();
        for mode in [FieldMode::Converge, FieldMode::FromScratch] {
            let config = SimConfig::moving_ai(&map)
                .with_mode(mode)
                .with_max_ticks(400);
            let mut sim = Simulator::new(&map, &starts, make(), config).unwrap();
            sim.run().unwrap();
            runs.push(sim.trajectories().to_vec());
        }
        assert_eq!(runs[0], runs[1], "{:?}", make());
    }
}

/// The benchmark's moves from `(i, j)` (8-connected, no corner cutting) onto cells `open`
/// accepts.
fn moves(
    (i, j): (usize, usize),
    open: impl Fn((isize, isize)) -> bool,
) -> impl Iterator<Item = (usize, usize)> {
    let (i, j) = (i as isize, j as isize);
    (-1isize..=1)
        .flat_map(|di| (-1isize..=1).map(move |dj| (di, dj)))
        .filter(move |&(di, dj)| {
            let straight = di == 0 || dj == 0;
            (di, dj) != (0, 0)
                && open((i + di, j + dj))
                && (straight || (open((i + di, j)) && open((i, j + dj))))
        })
        .map(move |(di, dj)| ((i + di) as usize, (j + dj) as usize))
        .collect::<Vec<_>>()
        .into_iter()
}

/// Checks every walled-off claim of a report from the final cells: no move of a robot said to
/// be walled off from `aims` leads into the cells from which a free aim can be reached through
/// free cells that hold no robot (the moves are symmetric), found by `pathfinding`'s
/// breadth-first search over the map's characters.
fn check_walled_off(
    name: &str,
    free: &[Vec<bool>],
    last: &[(usize, usize)],
    report: &RunReport,
    aims: &[(usize, usize)],
) {
    let robots: HashSet<_> = last.iter().copied().collect();
    let open = |(i, j): (isize, isize)| {
        i >= 0
            && j >= 0
            && free.get(i as usize).and_then(|r| r.get(j as usize)) == Some(&true)
            && !robots.contains(&(i as usize, j as usize))
    };
    let sources: Vec<(usize, usize)> = aims
        .iter()
        .copied()
        .filter(|&(i, j)| open((i as isize, j as isize)))
        .collect();
    let joined: HashSet<(usize, usize)> =
        pathfinding::directed::bfs::bfs_reach(None, |c: &Option<(usize, usize)>| match c {
            None => sources.iter().map(|&s| Some(s)).collect::<Vec<_>>(),
            Some(c) => moves(*c, open).map(Some).collect(),
        })
        .flatten()
        .collect();
    for (i, r) in report.robots.iter().enumerate() {
        if r.walled_off {
            let mut way = moves(last[i], open).filter(|c| joined.contains(c));
            assert!(
                way.next().is_none(),
                "{name}: robot {i} at {:?} is said to be walled off but a free aim is reachable",
                last[i]
            );
        }
    }
}

/// A behaviour of the paper with 50 robots across maze512-32-9, seeded anywhere on the map:
/// the trajectories are valid, and what the report says of each robot holds on its final cell.
fn fifty_across_maze512(what: &str) {
    let name = "maze/maze512-32-9.map";
    let free = passable(name);
    let make = |g| -> Box<dyn Behaviour> {
        match what {
            "goal" => Box::new(CommonGoal::new(g)),
            "swarm" => Box::new(Swarm::new(g, 3)),
            "surround" => Box::new(Surround::new(g, GoalMotion::Evading { every: 2 }, 4)),
            "chain" => Box::new(InFormation::new(g, Formation::Chain, 0.01)),
            "triangle" => Box::new(InFormation::new(g, Formation::Triangle, 0.01)),
            "diamond" => Box::new(InFormation::new(g, Formation::Diamond, 0.01)),
            _ => Box::new(InFormation::new(g, Formation::Line, 0.01)),
        }
    };
    {
        let started = Instant::now();
        let (sim, report, ticks, goal) = run(name, 50, f64::INFINITY, make);
        let last = ticks.last().unwrap();
        eprintln!(
            "{what}: {} ticks, reached {}, {:?}, {:.1} s",
            report.steps,
            report.reached(),
            report.outcome,
            started.elapsed().as_secs_f64()
        );
        assert_eq!(report.outcome, Ending::Settled, "{what}");
        match what {
            "goal" => assert_eq!(packed_around(last, goal), 50, "{what}"),
            "swarm" => {
                assert_eq!(last[sim.leader().unwrap()], goal, "{what}");
                assert_eq!(packed_around(last, goal), report.reached(), "{what}");
                assert_eq!(report.reached(), 50, "{what}");
            }
            "surround" => {
                let g = sim.goal();
                let near: Vec<(usize, usize)> = (0..9)
                    .flat_map(|i| (0..9).map(move |j| (i, j)))
                    .filter_map(|(i, j)| {
                        let c = ((g.0 + i).checked_sub(4)?, (g.1 + j).checked_sub(4)?);
                        (c != g).then_some(c)
                    })
                    .collect();
                let inside = last.iter().filter(|c| near.contains(c)).count();
                assert_eq!(inside, report.reached(), "{what}");
                assert!(inside >= 20, "{what}: only {inside} around the goal");
                check_walled_off(what, &free, last, &report, &near);
            }
            _ => {
                let f = report.formation.as_ref().unwrap();
                assert_eq!(last[report.leader.unwrap()], goal, "{what}");
                let mut in_slot = 0;
                for &(robot, fate) in &f.followers {
                    if let FollowerFate::InSlot { slot } = fate {
                        assert_eq!(
                            Some(last[robot]),
                            f.slots[slot].cell,
                            "{what}: robot {robot}"
                        );
                        in_slot += 1;
                    }
                }
                assert_eq!(in_slot + 1, report.reached(), "{what}");
                let slots: Vec<_> = f.slots.iter().filter_map(|s| s.cell).collect();
                for &c in &slots {
                    assert!(free[c.0][c.1], "{what}: a slot on a wall {c:?}");
                }
                check_walled_off(what, &free, last, &report, &slots);
                // Every follower is in a slot or walled off from every free one: none waits.
                for &(robot, fate) in &f.followers {
                    assert!(
                        matches!(fate, FollowerFate::InSlot { .. } | FollowerFate::WalledOff),
                        "{what}: robot {robot} {fate:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn fifty_robots_across_maze512_reach_a_common_goal() {
    fifty_across_maze512("goal");
}

#[test]
fn fifty_robots_across_maze512_swarm_behind_a_leader() {
    fifty_across_maze512("swarm");
}

#[test]
fn fifty_robots_across_maze512_surround_an_evading_goal() {
    fifty_across_maze512("surround");
}

#[test]
fn fifty_robots_across_maze512_move_in_a_chain() {
    fifty_across_maze512("chain");
}

#[test]
fn fifty_robots_across_maze512_move_in_a_triangle() {
    fifty_across_maze512("triangle");
}

#[test]
fn fifty_robots_across_maze512_move_in_a_diamond() {
    fifty_across_maze512("diamond");
}

#[test]
fn fifty_robots_across_maze512_move_in_a_line() {
    fifty_across_maze512("line");
}
