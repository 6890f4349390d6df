//! Multi-agent path finding on the MAPF benchmark, beside a plain PIBT written as the peer
//! (`benches/common/pibt.rs`). First a table over the benchmark's instances — success, sum of
//! costs against the lower bound (the sum of shortest-path lengths), makespan, time — then
//! the criterion group `mapf_random32_200`.
//!
//! `cargo bench --bench mapf`

mod common;
#[path = "common/pibt.rs"]
mod pibt;

use cnn::planning::mapf::{Mapf, MapfConfig, MapfOutcome, Search};
use cnn::planning::{Coord, GridMap, read_scenarios};
use criterion::{Criterion, criterion_group, criterion_main};
use std::time::Instant;

struct Instance {
    map: GridMap,
    starts: Vec<Coord>,
    goals: Vec<Coord>,
}

fn instance(map: &str, scen: &str, agents: usize) -> Instance {
    let map = common::movingai(&format!("mapf/{map}.map"));
    let rows = read_scenarios(format!(
        "{}/../shared/data/movingai/mapf/{scen}.scen",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    Instance {
        map,
        starts: rows[..agents].iter().map(|r| r.start).collect(),
        goals: rows[..agents].iter().map(|r| r.goal).collect(),
    }
}

fn ours(i: &Instance, search: Search) -> (bool, usize, usize, usize) {
    let mapf = Mapf::new(
        &i.map,
        &i.starts,
        &i.goals,
        cnn::planning::mapf::Moves::Four,
        cnn::Execution::Parallel,
    )
    .unwrap();
    let plan = mapf.solve(
        &MapfConfig::default()
            .with_search(search)
            .with_max_ticks(2000),
        |_| {},
    );
    (
        plan.outcome == MapfOutcome::Solved,
        plan.sum_of_costs().unwrap_or(0),
        plan.makespan().unwrap_or(0),
        mapf.lower_bound(),
    )
}

fn peer(i: &Instance) -> (bool, usize, usize) {
    let free: Vec<bool> = i.map.free().iter().copied().collect();
    let run = pibt::plain_pibt(&free, i.map.cols(), &i.starts, &i.goals, 2000, 1);
    let (soc, makespan) = pibt::sum_of_costs(&run.configs, &i.goals);
    (run.solved, soc, makespan)
}

const INSTANCES: [(&str, &str, usize); 9] = [
    ("random-32-32-10", "random-32-32-10-random-1", 50),
    ("random-32-32-10", "random-32-32-10-random-1", 100),
    ("random-32-32-10", "random-32-32-10-random-1", 200),
    ("random-32-32-10", "random-32-32-10-random-1", 400),
    ("random-32-32-20", "random-32-32-20-random-1", 100),
    ("maze-32-32-2", "maze-32-32-2-even-1", 30),
    ("maze-32-32-2", "maze-32-32-2-even-1", 60),
    (
        "warehouse-10-20-10-2-1",
        "warehouse-10-20-10-2-1-even-1",
        50,
    ),
    (
        "warehouse-10-20-10-2-1",
        "warehouse-10-20-10-2-1-even-1",
        100,
    ),
];

/// The table of BENCHMARKS.md: the best of 5 runs' times.
fn table() {
    println!(
        "| instance | agents | lower bound | cnn (LaCAM) SOC / makespan / ms | cnn local PIBT SOC / makespan | plain PIBT SOC / makespan / ms |"
    );
    println!("|---|---|---|---|---|---|");
    for (map, scen, n) in INSTANCES {
        let i = instance(map, scen, n);
        let time = |f: &dyn Fn()| {
            (0..5)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64() * 1e3
                })
                .fold(f64::INFINITY, f64::min)
        };
        let (ok, soc, mk, lb) = ours(&i, Search::Lacam);
        let ms = time(&|| {
            ours(&i, Search::Lacam);
        });
        let (lok, lsoc, lmk, _) = ours(&i, Search::Local);
        let (pok, psoc, pmk) = peer(&i);
        let pms = time(&|| {
            peer(&i);
        });
        let cell = |ok: bool, soc: usize, mk: usize| {
            if ok {
                format!("{soc} / {mk}")
            } else {
                "not solved in 2000 ticks".to_string()
            }
        };
        println!(
            "| {map} | {n} | {lb} | {} / {ms:.1} | {} | {} / {pms:.1} |",
            cell(ok, soc, mk),
            cell(lok, lsoc, lmk),
            cell(pok, psoc, pmk),
        );
    }
}

fn mapf_random32_200(c: &mut Criterion) {
    table();
    let i = instance("random-32-32-10", "random-32-32-10-random-1", 200);
    let mut g = c.benchmark_group("mapf_random32_200");
    g.sample_size(20);
    g.bench_function("cnn_lacam", |b| {
        b.iter(|| {
            let (ok, ..) = ours(&i, Search::Lacam);
            assert!(ok);
        })
    });
    g.bench_function("plain_pibt", |b| {
        b.iter(|| {
            let (ok, ..) = peer(&i);
            assert!(ok);
        })
    });
    g.finish();
}

criterion_group!(benches, mapf_random32_200);
criterion_main!(benches);
