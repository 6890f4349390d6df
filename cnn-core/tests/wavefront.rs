//! The wavefront integrator against the dense one it stands in for: the same steps, the same
//! outputs, the same states up to rounding, on random templates, images, initial states and
//! boundaries; and the networks it does not cover refused by name.

use cnn_core::strategy::{binary_grid, boundary, symmetric_template, template};
use cnn_core::{
    Boundary, CloningTemplate, CoreError, Ended, Execution, Integrator, NetworkBuilder, Output,
    StepperExt, Stop,
};
use ndarray::Array2;
use proptest::prelude::*;

mod common;
use common::{assert_unsupported as unsupported, network};

/// HOLE (Chua and Yang's hole filler): everything black at the start, white spreading in
/// from a white edge through the white of the input.
fn hole() -> (CloningTemplate<f64>, CloningTemplate<f64>, f64) {
    let a = CloningTemplate::from_dense(
        ndarray::arr2(&[[0.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 0.0]]).view(),
    )
    .unwrap();
    (a, CloningTemplate::centre(2, 4.0).unwrap(), -1.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random propagating templates (symmetric feedback with a strong centre, any control),
    /// binary images, initial states all black or the image, every boundary, both
    /// integrators: the wavefront run ends at the dense run's step with its outputs, and its
    /// states within rounding.
    #[test]
    fn the_wavefront_run_is_the_dense_run(
        a in symmetric_template(2, 1..=1, -1.0..=1.0, 1.5..=3.0),
        b in template(2, 1..=1, -2.0..=2.0),
        z in -1.0..=1.0f64,
        // Tall lattices too: a step sweeps its stages down the rows, a block of them at a
        // time, and only a lattice of several blocks tells a wrong lag between them.
        u in prop_oneof![binary_grid(3..14, 3..14), binary_grid(17..70, 3..6)],
        black in any::<bool>(),
        state in boundary(-1.0..=1.0),
        rk4 in any::<bool>(),
    ) {
        let integrator = if rk4 { Integrator::Rk4 } else { Integrator::Euler };
        let x0 = if black { Array2::ones(u.raw_dim()) } else { u.clone() };
        let net = network(&a, &b, z, &u, x0, state, Output::Saturation);
        let stop = Stop::new(1e-6, 20_000).unwrap();
        let mut dense = net.clone().continuous(integrator, 0.1).unwrap();
        let mut same = net.clone().continuous(integrator, 0.1).unwrap();
        let mut wave = net.wavefront(integrator, 0.1).unwrap();
        let d = dense.run_until_stable(&stop);
        let w = wave.run_until_stable(&stop);
        let (d, w) = match (d, w) {
            (Ok(d), Ok(w)) => (d, w),
            (Err(_), Err(_)) => return Ok(()),
            (d, w) => return Err(TestCaseError::fail(format!("dense {d:?} but wavefront {w:?}"))),
        };
        prop_assert_eq!(d.ended, Ended::Tolerance);
        prop_assert_eq!(w.ended, Ended::Tolerance);
        // The sleepers' residual is bounded from above, so the wavefront may settle a few
        // steps later, never earlier.
        prop_assert!(w.steps >= d.steps && w.steps <= d.steps + 5, "{} against {}", w.steps, d.steps);
        let x = wave.state();
        // The outputs the cells read are the saturation of their states, sleepers and all.
        prop_assert_eq!(wave.output(), x.mapv(|v| Output::Saturation.apply(v)));
        for (p, q) in x.iter().zip(dense.state(0).unwrap()) {
            prop_assert_eq!(*p > 0.0, *q > 0.0, "an output differs: {} against {}", p, q);
        }
        // After as many steps, the states agree to rounding: the sleepers' closed form is the
        // integrator's own map, not the exact exponential.
        same.run_for(w.steps, |_, _| {}).unwrap();
        for (p, q) in x.iter().zip(same.state(0).unwrap()) {
            prop_assert!((p - q).abs() <= 1e-12 * q.abs().max(1.0), "{} against {}", p, q);
        }
    }
}

/// On a lattice larger than its wave's reach, HOLE fills the holes and keeps only a few cells
/// awake at a time.
#[test]
fn hole_fills_holes_waking_only_its_front() {
    let (a, b, z) = hole();
    let n = 64;
    // Black rings on white: the inside of a ring is a hole.
    let u = Array2::from_shape_fn((n, n), |(i, j)| {
        let (di, dj) = ((i % 16) as f64 - 7.5, (j % 16) as f64 - 7.5);
        let r = (di * di + dj * dj).sqrt();
        if (3.0..5.5).contains(&r) { 1.0 } else { -1.0 }
    });
    let net = network(
        &a,
        &b,
        z,
        &u,
        Array2::ones((n, n)),
        Boundary::Fixed(-1.0),
        Output::Saturation,
    );
    let stop = Stop::new(1e-4, 100_000).unwrap();
    let mut dense = net.clone().continuous(Integrator::Rk4, 0.1).unwrap();
    let d = dense.run_until_stable(&stop).unwrap();
    let mut wave = net.wavefront(Integrator::Rk4, 0.1).unwrap();
    let mut most = 0;
    let w = wave
        .run_observed(&stop, |s, _| {
            most = most.max(s.awake());
            std::ops::ControlFlow::Continue(())
        })
        .unwrap();
    assert!(
        w.steps >= d.steps && w.steps <= d.steps + 5,
        "{} against {}",
        w.steps,
        d.steps
    );
    let y = wave.state();
    let yd = dense.output(0).unwrap();
    for ((i, j), &v) in y.indexed_iter() {
        assert_eq!(v > 0.0, yd[(i, j)] > 0.0, "({i}, {j})");
        // Black exactly on the rings and their insides.
        let (di, dj) = ((i % 16) as f64 - 7.5, (j % 16) as f64 - 7.5);
        assert_eq!(v > 0.0, (di * di + dj * dj).sqrt() < 5.5, "({i}, {j})");
    }
    assert!(most < n * n / 2, "{most} of {} cells awake at once", n * n);
    assert_eq!(wave.awake(), 0);
}

/// The states formed row by row on two threads are the serial twin's, bit for bit, midway
/// through a run (sleepers brought up to date, awake cells as they are) and at its end.
#[test]
fn the_parallel_state_is_the_serial_one() {
    let (a, b, z) = hole();
    let n = 48;
    let u = Array2::from_shape_fn(
        (n, n),
        |(i, j)| if (i / 6 + j / 5) % 3 == 0 { 1.0 } else { -1.0 },
    );
    let wave = |exec| {
        cnn_core::ChuaYang {
            a: a.clone(),
            b: b.clone(),
            z,
        }
        .network(
            u.view(),
            Array2::ones((n, n)),
            cnn_core::Boundaries {
                state: Boundary::Fixed(-1.0),
                input: Boundary::Fixed(0.0),
            },
            Output::Saturation,
            exec,
        )
        .unwrap()
        .wavefront(Integrator::Rk4, 0.1)
        .unwrap()
    };
    let (mut serial, mut parallel) = (wave(Execution::Serial), wave(Execution::Parallel));
    for _ in 0..40 {
        serial.step();
        parallel.step();
    }
    assert!(serial.awake() > 0, "the wave is still moving");
    let bits = |x: ndarray::Array2<f64>| x.mapv(f64::to_bits);
    assert_eq!(bits(serial.state()), bits(parallel.state()));
    // The state made in the integrator's own buffer is the same, midway and at the end.
    assert_eq!(bits(serial.state()), bits(parallel.clone().into_state()));
    let stop = Stop::new(1e-6, 100_000).unwrap();
    serial.run_until_stable(&stop).unwrap();
    parallel.run_until_stable(&stop).unwrap();
    assert_eq!(bits(serial.state()), bits(parallel.state()));
    assert_eq!(serial.output(), parallel.output());
    assert_eq!(bits(serial.state()), bits(serial.into_state()));
}

#[test]
fn networks_it_does_not_cover_are_refused_by_name() {
    let (a, b, z) = hole();
    let u = Array2::from_elem((4, 4), -1.0);
    let net = network(
        &a,
        &b,
        z,
        &u,
        u.clone(),
        Boundary::Fixed(0.0),
        Output::Saturation,
    );
    unsupported(
        net.clone().wavefront(Integrator::Dopri5, 0.1).map(drop),
        "Euler or RK4",
    );
    assert!(matches!(
        net.clone().wavefront(Integrator::Rk4, 1.5),
        Err(CoreError::InvalidTimeStep { .. })
    ));
    let tanh = network(
        &a,
        &b,
        z,
        &u,
        u.clone(),
        Boundary::Fixed(0.0),
        Output::Tanh { gain: 1.0 },
    );
    unsupported(tanh.wavefront(Integrator::Rk4, 0.1).map(drop), "saturation");
    let mut two = NetworkBuilder::new(ndarray::Ix2(4, 4), Execution::Serial).unwrap();
    let l0 = two
        .layer(u.clone(), Output::Saturation, Boundary::Fixed(0.0))
        .unwrap();
    let l1 = two
        .layer(u.clone(), Output::Saturation, Boundary::Fixed(0.0))
        .unwrap();
    two.feedback(l1, l0, &a).unwrap();
    unsupported(
        two.build()
            .unwrap()
            .wavefront(Integrator::Rk4, 0.1)
            .map(drop),
        "one layer",
    );
}

/// A layer that reads itself through two feedback templates (HOLE's A split into its centre
/// and its cross): the readers of a border cell through either are found, and the run is the
/// dense one.
#[test]
fn a_layer_read_through_two_templates_is_the_dense_run() {
    let (_, b, z) = hole();
    let centre = CloningTemplate::centre(2, 3.0).unwrap();
    let cross = CloningTemplate::from_dense(
        ndarray::arr2(&[[0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]]).view(),
    )
    .unwrap();
    let n = 20;
    let u = Array2::from_shape_fn((n, n), |(i, j)| {
        if (i % 7 == 2 || j % 7 == 2) && i > 0 && j > 0 {
            1.0
        } else {
            -1.0
        }
    });
    for state in [
        Boundary::Fixed(-1.0),
        Boundary::ZeroFlux,
        Boundary::Periodic,
    ] {
        let mut net = NetworkBuilder::new(ndarray::Ix2(n, n), Execution::Serial).unwrap();
        let l = net
            .layer(Array2::ones((n, n)), Output::Saturation, state)
            .unwrap();
        net.feedback(l, l, &centre).unwrap();
        net.feedback(l, l, &cross).unwrap();
        net.control(l, &b, u.view(), Boundary::Fixed(0.0)).unwrap();
        net.bias(l, z).unwrap();
        let net = net.build().unwrap();
        let stop = Stop::new(1e-6, 50_000).unwrap();
        let mut dense = net.clone().continuous(Integrator::Rk4, 0.1).unwrap();
        let d = dense.run_until_stable(&stop).unwrap();
        let mut same = net.clone().continuous(Integrator::Rk4, 0.1).unwrap();
        let mut wave = net.wavefront(Integrator::Rk4, 0.1).unwrap();
        let w = wave.run_until_stable(&stop).unwrap();
        assert!(
            w.steps >= d.steps && w.steps <= d.steps + 5,
            "{state:?}: {} against {}",
            w.steps,
            d.steps
        );
        same.run_for(w.steps, |_, _| {}).unwrap();
        for (p, q) in wave.state().iter().zip(same.state(0).unwrap()) {
            assert!(
                (p - q).abs() <= 1e-12 * q.abs().max(1.0),
                "{state:?}: {p} against {q}"
            );
        }
    }
}

/// Weights so large that the slopes overflow: the states turn infinite, then NaN, and the
/// run ends in divergence, never in a settled state.
#[test]
fn an_overflowing_run_diverges() {
    let big = f64::MAX / 4.0;
    let a = CloningTemplate::from_dense(
        ndarray::arr2(&[[0.0, big, 0.0], [big, big, big], [0.0, big, 0.0]]).view(),
    )
    .unwrap();
    let b = CloningTemplate::centre(2, 1.0).unwrap();
    let u = Array2::from_shape_fn((20, 20), |(i, j)| if (i + j) % 3 == 0 { 1.0 } else { -1.0 });
    assert_diverges(&a, &b, &u, &u);
}

/// One awake cell whose target overflows (its state turns NaN in the first step) among
/// sleepers whose residual bound stays finite: the run ends in divergence, never settled. The
/// step's residual once took the larger of the two by `f64::max`, which drops the NaN.
#[test]
fn a_nan_among_sleepers_diverges() {
    let big = f64::MAX;
    let a = CloningTemplate::centre(2, big).unwrap();
    let b = CloningTemplate::centre(2, big).unwrap();
    let n = 8;
    let u = Array2::from_shape_fn((n, n), |(i, j)| if (i, j) == (3, 4) { 1.0 } else { 0.0 });
    let x0 = Array2::from_shape_fn((n, n), |(i, j)| if (i, j) == (3, 4) { 0.5 } else { 1.0 });
    assert_diverges(&a, &b, &u, &x0);
}

/// With either integrator, the network of feedback `a`, control `b` on `u` and initial state
/// `x0` ends its wavefront run in divergence.
fn assert_diverges(
    a: &CloningTemplate<f64>,
    b: &CloningTemplate<f64>,
    u: &Array2<f64>,
    x0: &Array2<f64>,
) {
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let net = network(
            a,
            b,
            0.0,
            u,
            x0.clone(),
            Boundary::Fixed(-1.0),
            Output::Saturation,
        );
        let mut wave = net.wavefront(integrator, 0.1).unwrap();
        let run = wave.run_until_stable(&Stop::new(1e-6, 1_000).unwrap());
        assert!(
            matches!(run, Err(cnn_core::RunError::Diverged { .. })),
            "{integrator:?}: {run:?}"
        );
    }
}
