//! The planner at the scale of its users: 50 robots to a common goal on maze512-32-9 under the
//! Moving AI rule, whole runs and single ticks, beside a from-scratch solve and beside the same
//! plan built on `pathfinding::dijkstra_all`; every behaviour of the paper on the same map,
//! beside the same ticks with every field solved from nothing (`FieldMode::FromScratch`); and
//! the common goal and the triangle with 200 robots on a 1024 × 1024 rooms map.
//!
//! `cargo bench --bench planning`

mod common;

use cnn::planning::{
    Behaviour, CommonGoal, Diffusion, Ending, FieldMode, Formation, GoalMotion, GridMap,
    InFormation, SimConfig, Simulator, Surround, Swarm, count_collisions, random_starts,
};
use cnn::templates::{CellSize, DistanceTemplate, Metric};
use common::*;
use criterion::{Criterion, criterion_group, criterion_main};
use std::collections::HashSet;
use std::time::{Duration, Instant};

const MAZE: &str = "maze/maze512-32-9.map";

struct Setup {
    map: GridMap,
    goal: (usize, usize),
    robots: Vec<(usize, usize)>,
    config: SimConfig,
}

/// 50 robots on random cells that reach the goal (seed 1), the goal the first free cell of
/// the middle row, the Moving AI rule.
fn setup(robots: usize, within: f64) -> Setup {
    let map = movingai(MAZE);
    let goal = central_free_cell(map.free());
    team(map, goal, robots, within)
}

/// `robots` on random cells within path length `within` of `goal` (seed 1), the Moving AI
/// rule.
fn team(map: GridMap, goal: (usize, usize), robots: usize, within: f64) -> Setup {
    let config = SimConfig::moving_ai(&map);
    let distances =
        DistanceTemplate::new(cnn::Moore(1), Metric::Euclidean, CellSize::UNIT).unwrap();
    let field = Diffusion::new(&map, distances, config.diagonals)
        .unwrap()
        .solve_goal(goal)
        .unwrap();
    let robots = random_starts(&map, robots, 1, |c| {
        c != goal && field.path_length(c).is_some_and(|d| d <= within)
    })
    .unwrap();
    Setup {
        map,
        goal,
        robots,
        config,
    }
}

fn goal_run(s: &Setup) -> (Simulator, cnn::planning::RunReport) {
    let mut sim =
        Simulator::new(&s.map, &s.robots, CommonGoal::new(s.goal), s.config.clone()).unwrap();
    let report = sim.run().unwrap();
    (sim, report)
}

/// The same plan on `pathfinding`'s field: one `dijkstra_all` from the goal, then every tick
/// the robots, nearest first, step to the free neighbour nearest the goal if it is nearer than
/// their own cell. What a user of `pathfinding` would write for a common goal.
fn pathfinding_goal(s: &Setup) -> (usize, Vec<(usize, usize)>) {
    let free = s.map.free();
    let all = dijkstra_scaled(free, s.goal);
    let dist = |c: &(usize, usize)| {
        if *c == s.goal {
            Some(0)
        } else {
            all.get(c).map(|&(_, d)| d)
        }
    };
    let mut at = s.robots.clone();
    let mut taken: HashSet<(usize, usize)> = at.iter().copied().collect();
    let mut ticks = 0;
    loop {
        let mut order: Vec<usize> = (0..at.len()).collect();
        order.sort_by_key(|&i| (dist(&at[i]).unwrap_or(u64::MAX), i));
        let mut moved = 0;
        for i in order {
            let own = dist(&at[i]).unwrap_or(u64::MAX);
            let best = moves(free, at[i])
                .filter(|(c, _)| !taken.contains(c))
                .filter_map(|(c, _)| dist(&c).map(|d| (d, c)))
                .min();
            if let Some((d, c)) = best.filter(|&(d, _)| d < own) {
                let _ = d;
                taken.remove(&at[i]);
                taken.insert(c);
                at[i] = c;
                moved += 1;
            }
        }
        if moved == 0 {
            return (ticks, at);
        }
        ticks += 1;
    }
}

fn maze512_50(c: &mut Criterion) {
    let s = setup(50, f64::INFINITY);
    // Checked once, outside the timed part: the run settles with every robot packed around
    // the goal and no collision in the trajectories.
    let (sim, report) = goal_run(&s);
    assert_eq!(report.outcome, Ending::Settled);
    assert_eq!(count_collisions(sim.trajectories()), (0, 0));
    assert_eq!(report.reached(), 50);
    let (peer_ticks, _) = pathfinding_goal(&s);
    println!(
        "cnn_goal: {} ticks; pathfinding_goal: {peer_ticks} ticks",
        report.steps
    );

    let mut group = c.benchmark_group("plan_maze512_50");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("cnn_goal", |b| b.iter(|| goal_run(&s).1.steps));
    group.bench_function("pathfinding_goal", |b| b.iter(|| pathfinding_goal(&s).0));

    // One tick while the robots move (ticks 100 on), and one field from nothing.
    group.bench_function("cnn_goal_tick", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut sim: Option<Simulator> = None;
            for _ in 0..iters {
                if sim.as_ref().is_none_or(|s| s.tick() >= 1000) {
                    let mut fresh = Simulator::new(
                        &s.map,
                        &s.robots,
                        CommonGoal::new(s.goal),
                        s.config.clone(),
                    )
                    .unwrap();
                    for _ in 0..100 {
                        fresh.step().unwrap();
                    }
                    sim = Some(fresh);
                }
                let Some(sim) = sim.as_mut() else { continue };
                let t = Instant::now();
                let moved = sim.step().unwrap();
                total += t.elapsed();
                assert!(moved > 0);
            }
            total
        })
    });
    let distances =
        DistanceTemplate::new(cnn::Moore(1), Metric::Euclidean, CellSize::UNIT).unwrap();
    let diffusion = Diffusion::new(&s.map, distances, s.config.diagonals).unwrap();
    let mut fields = diffusion.goal_fields().unwrap();
    group.bench_function("cnn_field_from_scratch", |b| {
        b.iter(|| fields.solve(s.goal).unwrap())
    });
    group.finish();
}

/// A team as `plan` seeds it: `robots` on random cells that reach the goal (seed 1), the goal
/// the free cell nearest the centre, the Moving AI rule.
fn plan_setup(map: GridMap, robots: usize) -> Setup {
    let (rows, cols) = map.free().dim();
    let d = |c: &(usize, usize)| {
        (c.0 as f64 - rows as f64 / 2.0).powi(2) + (c.1 as f64 - cols as f64 / 2.0).powi(2)
    };
    let goal = map
        .free()
        .indexed_iter()
        .filter(|(_, f)| **f)
        .map(|(c, _)| c)
        .min_by(|a, b| d(a).total_cmp(&d(b)).then(a.cmp(b)))
        .unwrap();
    team(map, goal, robots, f64::INFINITY)
}

/// A behaviour as `plan --behaviour NAME` builds it for `robots` robots.
fn behaviour(name: &str, goal: (usize, usize), robots: usize) -> Box<dyn Behaviour> {
    let epsilon = 0.5 / robots as f64;
    match name {
        "goal" => Box::new(CommonGoal::new(goal)),
        "swarm" => Box::new(Swarm::new(goal, 3)),
        "surround" => {
            let radius = (1..).find(|r| (2 * r + 1) * (2 * r + 1) > robots).unwrap();
            Box::new(Surround::new(
                goal,
                GoalMotion::Evading { every: 2 },
                radius,
            ))
        }
        "triangle" => Box::new(InFormation::new(goal, Formation::Triangle, epsilon)),
        _ => Box::new(InFormation::new(goal, Formation::Line, epsilon)),
    }
}

/// Every behaviour of the paper with 50 robots across maze512-32-9: whole runs, then the first
/// 300 ticks (while the leader moves and the team gathers) in the default mode beside the same
/// ticks with every field solved from nothing, the reference the fast fields are tested
/// against (the runs are identical).
fn maze512_behaviours(c: &mut Criterion) {
    let s = plan_setup(movingai(MAZE), 50);
    let run = |name: &str, mode: FieldMode, ticks: usize| {
        let config = s.config.clone().with_mode(mode).with_max_ticks(ticks);
        let mut sim =
            Simulator::new(&s.map, &s.robots, behaviour(name, s.goal, 50), config).unwrap();
        let report = sim.run().unwrap();
        (sim, report)
    };
    const NAMES: [&str; 5] = ["goal", "swarm", "surround", "triangle", "line"];
    for name in NAMES {
        let (sim, report) = run(name, FieldMode::Converge, s.config.max_ticks);
        assert_eq!(report.outcome, Ending::Settled, "{name}");
        assert_eq!(count_collisions(sim.trajectories()), (0, 0), "{name}");
        let (fast, _) = run(name, FieldMode::Converge, 300);
        let (exact, _) = run(name, FieldMode::FromScratch, 300);
        assert_eq!(fast.trajectories(), exact.trajectories(), "{name}");
        println!(
            "cnn_{name}: {} ticks, {} of 50 reached",
            report.steps,
            report.reached()
        );
    }
    let mut group = c.benchmark_group("plan_maze512_50_behaviours");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    for name in NAMES {
        group.bench_function(format!("cnn_{name}"), |b| {
            b.iter(|| run(name, FieldMode::Converge, s.config.max_ticks).1.steps)
        });
    }
    for name in NAMES {
        group.bench_function(format!("cnn_{name}_300_ticks"), |b| {
            b.iter(|| run(name, FieldMode::Converge, 300).1.steps)
        });
        group.bench_function(format!("from_scratch_{name}_300_ticks"), |b| {
            b.iter(|| run(name, FieldMode::FromScratch, 300).1.steps)
        });
    }
    group.finish();
}

/// 8room_000 (512 × 512) mirrored into a 1024 × 1024 rooms map: the map, its mirror image to
/// the right, and both mirrored below, so that the rooms join across the seams.
fn rooms1024() -> GridMap {
    let small = movingai("rooms/8room_000.map");
    let free = small.free();
    let (r, c) = free.dim();
    let big = ndarray::Array2::from_shape_fn((2 * r, 2 * c), |(i, j)| {
        let i = if i < r { i } else { 2 * r - 1 - i };
        let j = if j < c { j } else { 2 * c - 1 - j };
        free[(i, j)]
    });
    GridMap::new(big).unwrap()
}

/// The common goal and the triangle with 200 robots on the 1024 × 1024 rooms map.
fn rooms1024_200(c: &mut Criterion) {
    let s = plan_setup(rooms1024(), 200);
    let run = |name: &str| {
        let mut sim = Simulator::new(
            &s.map,
            &s.robots,
            behaviour(name, s.goal, 200),
            s.config.clone(),
        )
        .unwrap();
        let report = sim.run().unwrap();
        (sim, report)
    };
    for name in ["goal", "triangle"] {
        let (sim, report) = run(name);
        assert_eq!(report.outcome, Ending::Settled, "{name}");
        assert_eq!(count_collisions(sim.trajectories()), (0, 0), "{name}");
        println!(
            "cnn_{name}_200: {} ticks, {} of 200 reached",
            report.steps,
            report.reached()
        );
    }
    let mut group = c.benchmark_group("plan_rooms1024_200");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(15));
    for name in ["goal", "triangle"] {
        group.bench_function(format!("cnn_{name}"), |b| b.iter(|| run(name).1.steps));
    }
    group.finish();
}

fn maze512_formation(c: &mut Criterion) {
    let s = setup(12, 100.0);
    let run = || {
        let mut sim = Simulator::new(
            &s.map,
            &s.robots,
            InFormation::new(s.goal, Formation::Triangle, 0.02),
            s.config.clone(),
        )
        .unwrap();
        let report = sim.run().unwrap();
        (sim, report)
    };
    let (sim, report) = run();
    assert_eq!(report.outcome, Ending::Settled);
    assert_eq!(count_collisions(sim.trajectories()), (0, 0));
    println!(
        "cnn_triangle_12: {} ticks, {} of 12 reached, formation error {:?}",
        report.steps,
        report.reached(),
        report.formation_error
    );
    let mut group = c.benchmark_group("plan_maze512_formation");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("cnn_triangle_12", |b| b.iter(|| run().1.steps));
    group.finish();
}

criterion_group!(
    benches,
    maze512_50,
    maze512_formation,
    maze512_behaviours,
    rooms1024_200
);
criterion_main!(benches);
