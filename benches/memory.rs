//! The machine's memory bandwidth, the yardstick of the bandwidth-bound kernels: a STREAM-style
//! triad `a = b + s·c` over f32 arrays the size of the lattices the other benches step
//! (512², as rk4_edge_512, and 2048², as step_maxplus_2048), serial and on 2 threads. And
//! the yardstick of the short parallel steps: what handing two tasks to rayon's pool from
//! the calling thread costs beside running them one after the other.
//!
//! `cargo bench --bench memory`
//!
//! Throughput counts 12 bytes per element (two reads, one write); a store that misses the
//! cache also reads its line first, so the traffic the memory sees is up to 16 bytes.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;

/// Elements per parallel task: 64 KiB of each array.
const TASK: usize = 16 * 1024;

fn triad(a: &mut [f32], b: &[f32], c: &[f32], s: f32) {
    for ((a, &b), &c) in a.iter_mut().zip(b).zip(c) {
        *a = b + s * c;
    }
}

fn bandwidth(criterion: &mut Criterion) {
    let mut group = criterion.benchmark_group("memory_triad");
    for n in [512usize, 2048] {
        let len = n * n;
        let b: Vec<f32> = (0..len).map(|i| (i % 1000) as f32).collect();
        let c: Vec<f32> = (0..len).map(|i| (i % 7) as f32).collect();
        let mut a = vec![0.0f32; len];
        // Correct once, outside the timed part: the serial and parallel triads agree with
        // the definition.
        triad(&mut a, &b, &c, 0.5);
        let mut p = vec![0.0f32; len];
        p.par_chunks_mut(TASK)
            .zip(b.par_chunks(TASK).zip(c.par_chunks(TASK)))
            .for_each(|(a, (b, c))| triad(a, b, c, 0.5));
        assert_eq!(a, p);
        assert!(
            a.iter()
                .zip(&b)
                .zip(&c)
                .all(|((&a, &b), &c)| a == b + 0.5 * c)
        );

        group.throughput(Throughput::Bytes(12 * len as u64));
        group.bench_function(format!("serial_{n}"), |bench| {
            bench.iter(|| triad(&mut a, &b, &c, 0.5))
        });
        group.bench_function(format!("parallel_{n}"), |bench| {
            bench.iter(|| {
                a.par_chunks_mut(TASK)
                    .zip(b.par_chunks(TASK).zip(c.par_chunks(TASK)))
                    .for_each(|(a, (b, c))| triad(a, b, c, 0.5))
            })
        });
    }
    group.finish();
}

/// `rounds` steps of a linear congruential generator from `seed`: a fixed amount of
/// arithmetic that the compiler cannot fold.
fn spin(seed: u64, rounds: u64) -> u64 {
    let mut x = seed;
    for _ in 0..rounds {
        x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
    }
    x
}

fn dispatch(criterion: &mut Criterion) {
    let mut group = criterion.benchmark_group("rayon_dispatch");
    // No work, and about half of one RK4 step of rk4_edge_512 per task on this machine.
    for rounds in [0u64, 800_000] {
        let serial = || spin(1, rounds).wrapping_add(spin(2, rounds));
        let parallel = || {
            (1..=2u64)
                .into_par_iter()
                .map(|s| spin(s, std::hint::black_box(rounds)))
                .reduce(|| 0, u64::wrapping_add)
        };
        assert_eq!(serial(), parallel());
        group.bench_function(format!("two_tasks_{rounds}/serial"), |b| {
            b.iter(|| spin(1, std::hint::black_box(rounds)).wrapping_add(spin(2, rounds)))
        });
        group.bench_function(format!("two_tasks_{rounds}/parallel"), |b| b.iter(parallel));
    }
    group.finish();
}

criterion_group!(benches, bandwidth, dispatch);
criterion_main!(benches);
