//! The diffusion field (the paper's eqs. 3–7) against `pathfinding::dijkstra_all` and a plain
//! binary-heap Dijkstra over a `Vec`, and one dense (max, +) step.
//!
//! `cargo bench --bench diffusion`

mod common;

use cnn::planning::{Diagonals, Diffusion, GridMap};
use cnn::templates::{CellSize, DistanceTemplate, Metric};
use cnn::{
    ActiveSet, Boundary, CloningTemplate, Execution, MaxPlusRule, Moore, Stepper, StepperExt, Stop,
    Synchronous,
};
use common::*;
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use ndarray::Array2;
use std::time::Duration;

const G: f64 = 1.0e7;

fn random_1024(c: &mut Criterion) {
    let free = random_map(1024, 1024, 20, 20_261_213);
    let goal = (512, 512);
    let exact = oracle(&free, goal);
    let tol = 1e-9 * G;
    let mut group = c.benchmark_group("diffusion_random_1024_p20");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));

    // The planner's exact path: the ordered schedule, one reusable solver.
    let map = GridMap::new(free.clone()).unwrap();
    let distances = DistanceTemplate::new(Moore(1), Metric::Octile, CellSize::UNIT).unwrap();
    let diffusion = Diffusion::new(&map, distances, Diagonals::NoCornerCutting).unwrap();
    let mut fields = diffusion.goal_fields().unwrap();
    fields.solve(goal).unwrap();
    assert_matches("cnn_exact", &exact, tol, |cell| fields.path_length(cell));
    group.bench_function("cnn_exact", |b| b.iter(|| fields.solve(goal).unwrap()));

    let run = Stop::new(0.0, 100_000).unwrap();
    let rule = diffusion_rule::<f64>(&free, goal);
    let x0 = initial(&free, goal, G);
    let held_at = |x: &Array2<f64>, cell| (x[cell] > 0.0).then(|| G - x[cell]);

    let mut dense = Synchronous::new(
        rule.clone(),
        x0.clone(),
        Boundary::Fixed(0.0),
        Execution::Parallel,
    )
    .unwrap();
    let steps = dense.run_until_stable(&run).unwrap().steps;
    let x = dense.state().to_owned();
    assert_matches("cnn_synchronous", &exact, tol, |cell| held_at(&x, cell));
    println!("cnn_synchronous converges in {steps} steps");
    group.bench_function("cnn_synchronous", |b| {
        b.iter_batched(
            || {
                Synchronous::new(
                    rule.clone(),
                    x0.clone(),
                    Boundary::Fixed(0.0),
                    Execution::Parallel,
                )
                .unwrap()
            },
            |mut s| s.run_until_stable(&run).unwrap(),
            BatchSize::LargeInput,
        )
    });

    // Run once by hand to count its work: the cells it evaluates (the frontier of each step)
    // and the values that change, against the reachable cells, each of which the exact
    // schedule settles once.
    let mut active = ActiveSet::new(rule.clone(), x0.clone(), Boundary::Fixed(0.0)).unwrap();
    let (mut evaluations, mut changes, mut steps) = (0usize, 0usize, 0usize);
    let mut before = active.state().to_owned();
    while active.active() > 0 && steps < 100_000 {
        evaluations += active.active();
        active.step();
        steps += 1;
        let now = active.state();
        changes += before
            .iter()
            .zip(now.iter())
            .filter(|(a, b)| a != b)
            .count();
        before.assign(&now);
    }
    let x = active.state().to_owned();
    assert_matches("cnn_active_set", &exact, tol, |cell| held_at(&x, cell));
    let reachable = x.iter().filter(|&&v| v > 0.0).count();
    println!(
        "cnn_active_set: {steps} steps, {evaluations} cell evaluations ({:.2} per reachable cell), \
         {changes} value changes ({:.2} per reachable cell), {reachable} reachable cells",
        evaluations as f64 / reachable as f64,
        changes as f64 / reachable as f64
    );
    group.bench_function("cnn_active_set", |b| {
        b.iter_batched(
            || ActiveSet::new(rule.clone(), x0.clone(), Boundary::Fixed(0.0)).unwrap(),
            |mut s| s.run_until_stable(&run).unwrap(),
            BatchSize::LargeInput,
        )
    });

    let reached = dijkstra_scaled(&free, goal);
    assert_matches("pathfinding_dijkstra_all", &exact, 1e-3, |cell| {
        if cell == goal {
            Some(0.0)
        } else {
            reached.get(&cell).map(|&(_, d)| d as f64 / SCALE)
        }
    });
    group.bench_function("pathfinding_dijkstra_all", |b| {
        b.iter(|| dijkstra_scaled(&free, goal))
    });

    let cols = free.ncols();
    let heap = binary_heap_dijkstra(&free, goal);
    assert_matches("binary_heap_dijkstra", &exact, 1e-3, |(i, j)| {
        let d = heap[i * cols + j];
        (d != u64::MAX).then(|| d as f64 / SCALE)
    });
    group.bench_function("binary_heap_dijkstra", |b| {
        b.iter(|| binary_heap_dijkstra(&free, goal))
    });
    group.finish();
}

fn movingai_maps(c: &mut Criterion) {
    let mut group = c.benchmark_group("diffusion_movingai");
    group.sample_size(20);
    for (name, path) in [
        ("maze512-32-9", "maze/maze512-32-9.map"),
        ("8room_000", "rooms/8room_000.map"),
    ] {
        let map = movingai(path);
        let free = map.free().clone();
        let goal = central_free_cell(&free);
        let exact = oracle(&free, goal);
        let distances = DistanceTemplate::new(Moore(1), Metric::Octile, CellSize::UNIT).unwrap();
        let diffusion = Diffusion::new(&map, distances, Diagonals::NoCornerCutting).unwrap();
        let mut fields = diffusion.goal_fields().unwrap();
        fields.solve(goal).unwrap();
        assert_matches(name, &exact, 1e-9 * diffusion.g(), |cell| {
            fields.path_length(cell)
        });
        group.bench_function(format!("cnn_exact/{name}"), |b| {
            b.iter(|| fields.solve(goal).unwrap())
        });
        let reached = dijkstra_scaled(&free, goal);
        assert_matches(name, &exact, 1e-3, |cell| {
            if cell == goal {
                Some(0.0)
            } else {
                reached.get(&cell).map(|&(_, d)| d as f64 / SCALE)
            }
        });
        group.bench_function(format!("pathfinding_dijkstra_all/{name}"), |b| {
            b.iter(|| dijkstra_scaled(&free, goal))
        });
    }
    group.finish();
}

/// One dense (max, +) step on 2048² (another side with `CNN_BENCH_DENSE_N`, to compare a
/// lattice in cache with one that is not), with 2 threads and serially.
fn dense_step(c: &mut Criterion) {
    let n: usize = std::env::var("CNN_BENCH_DENSE_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n >= 16)
        .unwrap_or(2048);
    let free = random_map(n, n, 20, 7);
    let a = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        -((o[0] * o[0] + o[1] * o[1]) as f32).sqrt()
    });
    let u = free.mapv(|f| if f { 1.0f32 } else { 0.0 });
    let rule = MaxPlusRule::new(&a, ndarray::Ix2(n, n))
        .unwrap()
        .with_gain(u.view())
        .unwrap();
    let mut rng = Rng::new(3);
    let x0 = Array2::from_shape_fn((n, n), |_| rng.below(1000) as f32);
    let mut group = c.benchmark_group("step_maxplus_2048");
    group.throughput(Throughput::Elements((n * n) as u64));
    // Correct once: one step equals the definition, cell by cell, on a sample of cells.
    let mut sim = Synchronous::new(
        rule.clone(),
        x0.clone(),
        Boundary::Fixed(0.0),
        Execution::Parallel,
    )
    .unwrap();
    sim.step();
    let mut check = Rng::new(11);
    for _ in 0..10_000 {
        let (i, j) = (
            check.below(n as u64) as usize,
            check.below(n as u64) as usize,
        );
        let mut best = f32::NEG_INFINITY;
        for di in -1isize..=1 {
            for dj in -1isize..=1 {
                let (p, q) = (i as isize + di, j as isize + dj);
                let x = if p < 0 || q < 0 || p >= n as isize || q >= n as isize {
                    0.0
                } else {
                    x0[(p as usize, q as usize)]
                };
                let w = -((di * di + dj * dj) as f32).sqrt();
                best = best.max(x + w);
            }
        }
        assert_eq!(sim.state()[(i, j)], u[(i, j)] * best, "cell {:?}", (i, j));
    }
    let mut serial = Synchronous::new(rule, x0, Boundary::Fixed(0.0), Execution::Serial).unwrap();
    serial.step();
    assert_eq!(
        serial.state(),
        sim.state(),
        "the serial twin computes the same step"
    );
    group.bench_function("cnn_dense", |b| b.iter(|| sim.step()));
    group.bench_function("cnn_dense_serial", |b| b.iter(|| serial.step()));
    group.finish();
}

criterion_group!(benches, random_1024, movingai_maps, dense_step);
criterion_main!(benches);
