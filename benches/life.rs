//! 100 generations of Life on a seeded 1024 × 1024 torus soup (density 0.3): the bit-sliced
//! engine that `Board` uses for Life-like rules, beside the byte-per-cell engine.
//!
//! `cargo bench --bench life` also writes the soup to `target/life_1024_soup.rle`, so that
//! `bgolly -m 100 target/life_1024_soup.rle` runs the same pattern for comparison.

mod common;

use cnn::life::Board;
use cnn::templates::{Pattern, Rule, Topology};
use cnn::{Boundary, Execution, FnRule, Moore, Stepper, Synchronous, Window};
use common::Rng;
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use ndarray::Array2;

fn life_1024(c: &mut Criterion) {
    let n = 1024;
    let mut rng = Rng::new(1024);
    let soup = Array2::from_shape_fn((n, n), |_| u8::from(rng.below(10) < 3));
    let pattern = Pattern {
        comments: vec![
            "C seeded soup of benches/life.rs".into(),
            format!("CXRLE Pos={},{}", -(n as i64 / 2), -(n as i64 / 2)),
        ],
        rule: Some("B3/S23".into()),
        topology: Some(Topology::Torus {
            width: n,
            height: n,
        }),
        cells: soup.clone(),
    };
    let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/life_1024_soup.rle");
    std::fs::write(&out, pattern.write()).unwrap();
    let rule = Rule::parse("B3/S23").unwrap();
    let topology = Topology::Torus {
        width: n,
        height: n,
    };

    // Correct once: the rule as data agrees with Life written out by hand.
    let mut board = Board::new(&pattern, rule.clone(), topology, Execution::Parallel).unwrap();
    let by_hand = FnRule::new(Moore(1).offsets(2).unwrap(), |c: u8, w: &Window<'_, u8>| {
        let alive = w.iter().map(u32::from).sum::<u32>() - u32::from(c);
        u8::from(alive == 3 || (c == 1 && alive == 2))
    });
    let mut oracle = Synchronous::new(
        by_hand,
        board.cells().to_owned(),
        Boundary::Periodic,
        Execution::Parallel,
    )
    .unwrap();
    for _ in 0..100 {
        board.step();
        oracle.step();
    }
    assert_eq!(board.cells(), oracle.state());
    println!("population after 100 generations: {}", board.population());

    let mut group = c.benchmark_group("life_1024");
    group
        .sample_size(10)
        .throughput(Throughput::Elements((n * n * 100) as u64));
    group.bench_function("cnn_life_100", |b| {
        b.iter_batched(
            || Board::new(&pattern, rule.clone(), topology, Execution::Parallel).unwrap(),
            |mut board| {
                for _ in 0..100 {
                    board.step();
                }
                board.population()
            },
            BatchSize::LargeInput,
        )
    });
    group.bench_function("byte_engine_life_100", |b| {
        b.iter_batched(
            || {
                Synchronous::new(
                    rule.clone(),
                    soup.clone(),
                    Boundary::Periodic,
                    Execution::Parallel,
                )
                .unwrap()
            },
            |mut sim| {
                for _ in 0..100 {
                    sim.step();
                }
                sim.state().iter().filter(|&&c| c == 1).count()
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, life_1024);
criterion_main!(benches);
