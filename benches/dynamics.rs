//! Continuous-time CNN dynamics: RK4 steps of the classic EDGE template on a 512² image, a
//! nonlinear template (CANDY's MEDIAN) beside a linear one (EDGE), both read from their
//! `.tem` files, and whole runs as `apply` makes them: EDGE on a 4096² image, and HOLE, which
//! propagates, with the dense integrator beside the wavefront one (checked equal first).
//!
//! `cargo bench --bench dynamics`

mod common;

use cnn::{
    Boundaries, Boundary, ChuaYang, CloningTemplate, Execution, Integrator, Output, Stepper,
    StepperExt, Stop,
};
use common::Rng;
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use ndarray::{Array2, arr2};

/// EDGE (CANDY library): A = 1 at the centre, B = 8 at the centre and −1 around, z = −1.
fn edge() -> ChuaYang<f32> {
    ChuaYang {
        a: CloningTemplate::centre(2, 1.0).unwrap(),
        b: CloningTemplate::from_dense(
            arr2(&[[-1.0, -1.0, -1.0], [-1.0, 8.0, -1.0], [-1.0, -1.0, -1.0]]).view(),
        )
        .unwrap(),
        z: -1.0,
    }
}

fn rk4_edge(c: &mut Criterion) {
    let n = 512;
    let mut rng = Rng::new(42);
    // Blobs: a coarse random pattern, so that edges are neither everywhere nor nowhere.
    let coarse = Array2::from_shape_fn((n / 8, n / 8), |_| rng.below(2) == 0);
    let image = Array2::from_shape_fn(
        (n, n),
        |(i, j)| if coarse[(i / 8, j / 8)] { 1.0f32 } else { -1.0 },
    );
    let boundaries = Boundaries::both(Boundary::ZeroFlux);
    let network = || {
        edge()
            .network(
                image.view(),
                Array2::zeros((n, n)),
                boundaries,
                Output::Saturation,
                Execution::Parallel,
            )
            .unwrap()
    };
    let stop = Stop::new(1e-3, 10_000).unwrap();

    // Correct once: the settled output is the set of black pixels with a white 8-neighbour.
    let mut sim = network().continuous(Integrator::Rk4, 0.1).unwrap();
    let report = sim.run_until_stable(&stop).unwrap();
    let y = sim.output(0).unwrap();
    for ((i, j), &v) in y.indexed_iter() {
        let black = image[(i, j)] > 0.0;
        let white_neighbour = (-1isize..=1).any(|di| {
            (-1isize..=1).any(|dj| {
                let (p, q) = (
                    (i as isize + di).clamp(0, n as isize - 1),
                    (j as isize + dj).clamp(0, n as isize - 1),
                );
                image[(p as usize, q as usize)] < 0.0
            })
        });
        assert_eq!(v > 0.0, black && white_neighbour, "pixel {:?}: {v}", (i, j));
        assert!(v.abs() > 0.99);
    }
    println!("EDGE settles in {} RK4 steps of 0.1", report.steps);

    let mut group = c.benchmark_group("rk4_edge_512");
    group.throughput(Throughput::Elements((n * n) as u64));
    let mut stepper = network().continuous(Integrator::Rk4, 0.1).unwrap();
    group.bench_function("cnn_rk4_step", |b| b.iter(|| stepper.step()));
    // The same step on one thread: what a second worker adds.
    let mut serial = edge()
        .network(
            image.view(),
            Array2::zeros((n, n)),
            boundaries,
            Output::Saturation,
            Execution::Serial,
        )
        .unwrap()
        .continuous(Integrator::Rk4, 0.1)
        .unwrap();
    group.bench_function("cnn_rk4_step_serial", |b| b.iter(|| serial.step()));
    group.sample_size(20);
    group.bench_function("cnn_settle", |b| {
        b.iter_batched(
            || network().continuous(Integrator::Rk4, 0.1).unwrap(),
            |mut s| s.run_until_stable(&stop).unwrap(),
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

/// A CANDY file from `../shared/data/candy` as a program.
fn tem(name: &str) -> cnn::templates::Program {
    let path = format!("{}/../shared/data/candy/{name}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).unwrap();
    cnn::templates::TemFile::parse(&cnn::templates::TemFile::text(&bytes))
        .unwrap()
        .program()
        .unwrap()
}

/// One Euler step of MEDIAN (eight staircase functions of x_ij − u_kl per cell) beside one of
/// EDGE (two linear templates), f64, 512², zero flux: the cost of the nonlinear taps.
fn nonlinear_tem(c: &mut Criterion) {
    let n = 512;
    let mut rng = Rng::new(7);
    // A gray ramp with 10 % impulse noise.
    let image = Array2::from_shape_fn((n, n), |(i, j)| match rng.below(20) {
        0 => 1.0,
        1 => -1.0,
        _ => (i + j) as f64 / (2 * n) as f64 - 0.5,
    });
    let median = tem("MEDIAN.tem");
    let edge = tem("EDGE.tem");
    let options = cnn::templates::RunOptions::default();
    let dt = 0.02;

    // Correct once: after 150 steps every cell lies between the 4th and the 5th smallest of
    // its 8 neighbours, within the chatter of a step (and the 0.01 of the file's breakpoint).
    let out = median
        .run_to(
            image.view(),
            None,
            &options.with_integrator(Integrator::Euler).with_dt(dt),
            3.0,
        )
        .unwrap();
    let slack = 4.0 * dt + 0.01 + 1e-9;
    for ((i, j), &v) in out.state.indexed_iter() {
        let mut around: Vec<f64> = (-1isize..=1)
            .flat_map(|di| (-1isize..=1).map(move |dj| (di, dj)))
            .filter(|&o| o != (0, 0))
            .map(|(di, dj)| {
                let p = (i as isize + di).clamp(0, n as isize - 1) as usize;
                let q = (j as isize + dj).clamp(0, n as isize - 1) as usize;
                image[(p, q)]
            })
            .collect();
        around.sort_by(f64::total_cmp);
        assert!(
            v >= around[3] - slack && v <= around[4] + slack,
            "pixel {:?}: {v} outside [{}, {}]",
            (i, j),
            around[3],
            around[4]
        );
    }

    let mut group = c.benchmark_group("tem_euler_step_512");
    group.throughput(Throughput::Elements((n * n) as u64));
    for (id, program) in [("median", &median), ("edge", &edge)] {
        let mut sim = program
            .network(image.view(), None, &options)
            .unwrap()
            .continuous(Integrator::Euler, dt)
            .unwrap();
        group.bench_function(id, |b| b.iter(|| sim.step()));
    }
    group.finish();
}

/// Black discs and rings on white, `n × n`, from a seeded generator.
fn blobs(n: usize, seed: u64) -> Array2<f64> {
    let mut rng = Rng::new(seed);
    let mut image = Array2::from_elem((n, n), -1.0);
    for _ in 0..(n * n / 20_000).max(4) {
        let (ci, cj) = (rng.below(n as u64) as isize, rng.below(n as u64) as isize);
        let r = 8 + rng.below(52) as isize;
        let ring = rng.below(2) == 0;
        for i in (ci - r).max(0)..(ci + r + 1).min(n as isize) {
            for j in (cj - r).max(0)..(cj + r + 1).min(n as isize) {
                let d2 = (i - ci).pow(2) + (j - cj).pow(2);
                if d2 <= r * r && (!ring || 25 * d2 >= 9 * r * r) {
                    image[(i as usize, j as usize)] = 1.0;
                }
            }
        }
    }
    image
}

fn whole_runs(c: &mut Criterion) {
    use cnn::templates::{Recipe, RunOptions, Schedule};
    // EDGE at 4096², every cell every step against each cell through blocks of steps (what
    // `Schedule::Auto` picks for it): the same outputs, checked before timing.
    let mut group = c.benchmark_group("image_4096");
    group.sample_size(10);
    let edge = Recipe::lookup("EDGE").unwrap();
    let big = blobs(4096, 7);
    let dense = RunOptions::default().with_schedule(Schedule::Dense);
    let cells = RunOptions::default().with_schedule(Schedule::Uncoupled);
    let d = edge.run_with(big.view(), None, &dense).unwrap();
    let u = edge.run_with(big.view(), None, &cells).unwrap();
    assert_eq!(d.output.mapv(|v| v > 0.0), u.output.mapv(|v| v > 0.0));
    assert_eq!(d.steps, u.steps);
    drop((d, u));
    for (id, options) in [("edge_dense", dense), ("edge_uncoupled", cells)] {
        group.bench_function(id, |b| {
            b.iter(|| edge.run_with(big.view(), None, &options).unwrap())
        });
    }
    group.finish();
    let mut group = c.benchmark_group("image_runs");
    group.sample_size(10);
    let hole = Recipe::lookup("HOLE").unwrap();
    let image = blobs(512, 8);
    let options = RunOptions::default();
    let dense = options.with_schedule(Schedule::Dense);
    let wave = options.with_schedule(Schedule::Wavefront);
    let d = hole.run_with(image.view(), None, &dense).unwrap();
    let w = hole.run_with(image.view(), None, &wave).unwrap();
    assert_eq!(d.output.mapv(|v| v > 0.0), w.output.mapv(|v| v > 0.0));
    for (id, options) in [("hole_512_dense", dense), ("hole_512_wavefront", wave)] {
        group.bench_function(id, |b| {
            b.iter(|| hole.run_with(image.view(), None, &options).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, rk4_edge, nonlinear_tem, whole_runs);
criterion_main!(benches);
