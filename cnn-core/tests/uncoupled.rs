//! The uncoupled integrator against the dense one it stands in for: the same steps, the same
//! outputs, the same states up to rounding, on random centre weights, control templates,
//! images and initial states; its serial and parallel runs bit for bit; its stops; and the
//! networks it does not cover refused by name.

use cnn_core::strategy::{grid, template};
use cnn_core::{
    Boundary, CloningTemplate, CoreError, Ended, Execution, Integrator, NetworkBuilder, Output,
    RunError, StepperExt, Stop,
};
use ndarray::Array2;
use proptest::prelude::*;
use std::ops::ControlFlow;

mod common;
use common::{assert_unsupported as unsupported, network};

/// EDGE (CANDY's edge detector): a centre weight of 1, a Laplacian control and bias −1.
fn edge() -> (CloningTemplate<f64>, CloningTemplate<f64>, f64) {
    let a = CloningTemplate::centre(2, 1.0).unwrap();
    let b = CloningTemplate::from_dense(
        ndarray::arr2(&[[-1.0, -1.0, -1.0], [-1.0, 8.0, -1.0], [-1.0, -1.0, -1.0]]).view(),
    )
    .unwrap();
    (a, b, -1.0)
}

/// Black discs on white, `n` × `n`.
fn discs(n: usize) -> Array2<f64> {
    Array2::from_shape_fn((n, n), |(i, j)| {
        let (di, dj) = ((i % 23) as f64 - 11.0, (j % 29) as f64 - 14.0);
        if di * di + dj * dj < 60.0 { 1.0 } else { -1.0 }
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Random centre weights (below 1 some cells settle inside the linear region and never
    /// sleep; at 1, as in EDGE, cells glide through it), any control, images with grey,
    /// initial states at zero, the image or beyond ±1, both integrators at random steps: the
    /// uncoupled run ends where the dense one does, with its outputs, and its states within
    /// rounding.
    #[test]
    fn the_uncoupled_run_is_the_dense_run(
        weight in prop_oneof![1 => Just(1.0), 2 => -1.0..=3.0f64],
        no_feedback in proptest::bool::weighted(0.15),
        b in template(2, 1..=1, -2.0..=2.0),
        z in -1.0..=1.0f64,
        u in grid(3..14, 3..14, -1.0..=1.0),
        start in 0..3usize,
        rk4 in any::<bool>(),
        dt in prop_oneof![Just(0.1), 0.02..0.9f64],
    ) {
        let integrator = if rk4 { Integrator::Rk4 } else { Integrator::Euler };
        let x0 = match start {
            0 => Array2::zeros(u.raw_dim()),
            1 => u.clone(),
            _ => u.mapv(|v| 1.5 * v),
        };
        let a = CloningTemplate::centre(2, if no_feedback { 0.0 } else { weight }).unwrap();
        let net = network(&a, &b, z, &u, x0, Boundary::ZeroFlux, Output::Saturation);
        let stop = Stop::new(1e-6, 20_000).unwrap();
        let mut dense = net.clone().continuous(integrator, dt).unwrap();
        let mut same = net.clone().continuous(integrator, dt).unwrap();
        let mut cells = net.uncoupled(integrator, dt).unwrap();
        let d = dense.run_until_stable(&stop);
        let c = cells.run_until_stable(&stop);
        let (d, c) = match (d, c) {
            (Ok(d), Ok(c)) => (d, c),
            (Err(_), Err(_)) => return Ok(()),
            (d, c) => return Err(TestCaseError::fail(format!("dense {d:?} but uncoupled {c:?}"))),
        };
        prop_assert_eq!(d.ended, Ended::Tolerance);
        prop_assert_eq!(c.ended, Ended::Tolerance);
        // The residuals agree to rounding, so the step that settles may differ by one where
        // the residual sits within rounding of the tolerance.
        prop_assert!(c.steps.abs_diff(d.steps) <= 1, "{} against {}", c.steps, d.steps);
        prop_assert!((c.residual - d.residual).abs() <= 1e-9 + 1e-6 * d.residual);
        let x = cells.state();
        same.run_for(c.steps, |_, _| {}).unwrap();
        for (p, q) in x.iter().zip(same.state(0).unwrap()) {
            prop_assert!((p - q).abs() <= 1e-12 * q.abs().max(1.0), "{} against {}", p, q);
            prop_assert_eq!(p.clamp(-1.0, 1.0), q.clamp(-1.0, 1.0), "an output differs");
        }
    }
}

/// The serial twin: a lattice large enough to be split between workers gives the same
/// states bit for bit, the same report and the same awake counts, serial and parallel.
#[test]
fn serial_and_parallel_runs_are_equal_bit_for_bit() {
    let (a, b, z) = edge();
    let u = discs(300);
    let run = |exec: Execution| {
        let mut net = NetworkBuilder::new(u.raw_dim(), exec).unwrap();
        let l = net
            .layer(
                Array2::zeros(u.raw_dim()),
                Output::Saturation,
                Boundary::ZeroFlux,
            )
            .unwrap();
        net.feedback(l, l, &a).unwrap();
        net.control(l, &b, u.view(), Boundary::Fixed(0.0)).unwrap();
        net.bias(l, z).unwrap();
        let mut cells = net
            .build()
            .unwrap()
            .uncoupled(Integrator::Rk4, 0.1)
            .unwrap();
        let mut awake = Vec::new();
        let report = cells
            .run_observed(&Stop::new(1e-4, 10_000).unwrap(), |s, r| {
                awake.push((s.steps(), s.awake(), r.to_bits()));
                ControlFlow::Continue(())
            })
            .unwrap();
        let state = cells.state();
        // The state made in the integrator's own buffer is the same.
        assert_eq!(
            state.mapv(f64::to_bits),
            cells.into_state().mapv(f64::to_bits)
        );
        (report, awake, state)
    };
    let (serial, parallel) = (run(Execution::Serial), run(Execution::Parallel));
    assert_eq!(serial.0, parallel.0);
    assert_eq!(serial.1, parallel.1);
    let bits = |x: &Array2<f64>| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&serial.2), bits(&parallel.2));
    // EDGE settles all its cells in a few blocks of steps: most of the run is closed form.
    assert!(
        serial.1.iter().any(|&(_, awake, _)| awake == 0),
        "{:?}",
        serial.1
    );
}

/// EDGE on input `u` from x(0) = 0, with a zero boundary.
fn edge_from_zero(u: &Array2<f64>) -> cnn_core::Network<f64, ndarray::Ix2> {
    let (a, b, z) = edge();
    network(
        &a,
        &b,
        z,
        u,
        Array2::zeros(u.raw_dim()),
        Boundary::Fixed(0.0),
        Output::Saturation,
    )
}

/// EDGE on discs: the dense run's outputs and its closed-form solution, every cell asleep.
#[test]
fn edge_marks_the_edges_of_the_discs_as_the_dense_run_does() {
    let u = discs(96);
    let net = edge_from_zero(&u);
    let stop = Stop::new(1e-4, 10_000).unwrap();
    let mut dense = net.clone().continuous(Integrator::Rk4, 0.1).unwrap();
    let d = dense.run_until_stable(&stop).unwrap();
    let mut cells = net.uncoupled(Integrator::Rk4, 0.1).unwrap();
    let c = cells.run_until_stable(&stop).unwrap();
    assert_eq!(c.steps, d.steps);
    assert_eq!(cells.awake(), 0);
    let y = cells.state().mapv(|v| v > 0.0);
    assert_eq!(y, dense.output(0).unwrap().mapv(|v| v > 0.0));
    // From x(0) = 0 with a centre weight of 1, a cell moves as dx/dt = w (its bias) until it
    // saturates, then stays on that side: its output is the sign of
    // w = 8·u − Σ u over its 8 neighbours (0 beyond the edge) − 1.
    for ((i, j), &black) in y.indexed_iter() {
        let mut w = 8.0 * u[(i, j)] - 1.0;
        for (di, dj) in (-1..=1isize).flat_map(|d| (-1..=1isize).map(move |e| (d, e))) {
            let (p, q) = (i as isize + di, j as isize + dj);
            if (di, dj) != (0, 0) && p >= 0 && q >= 0 && p < 96 && q < 96 {
                w -= u[(p as usize, q as usize)];
            }
        }
        assert_eq!(black, w > 0.0, "({i}, {j})");
    }
}

/// A set time, the step limit and the observer each end a run where they say, with the
/// dense run's states at that step.
#[test]
fn a_set_time_the_step_limit_and_the_observer_end_runs_where_they_say() {
    let u = discs(40);
    let net = edge_from_zero(&u);
    let dense_at = |steps: usize| {
        let mut dense = net.clone().continuous(Integrator::Rk4, 0.1).unwrap();
        dense.run_for(steps, |_, _| {}).unwrap();
        dense.state(0).unwrap().to_owned()
    };
    let close = |x: &Array2<f64>, steps: usize| {
        for (p, q) in x.iter().zip(&dense_at(steps)) {
            assert!((p - q).abs() <= 1e-12 * q.abs().max(1.0), "{p} against {q}");
        }
    };
    let timed = Stop::new(0.0, 10_000).unwrap().with_time(4.5).unwrap();
    let mut cells = net.clone().uncoupled(Integrator::Rk4, 0.1).unwrap();
    let r = cells.run_until_stable(&timed).unwrap();
    assert_eq!((r.ended, r.steps), (Ended::Time, 45));
    close(&cells.state(), 45);
    let mut cells = net.clone().uncoupled(Integrator::Rk4, 0.1).unwrap();
    match cells.run_until_stable(&Stop::new(0.0, 50).unwrap()) {
        Err(RunError::NotSettled { report, .. }) => {
            assert_eq!((report.ended, report.steps), (Ended::StepLimit, 50))
        }
        other => panic!("expected NotSettled, got {other:?}"),
    }
    close(&cells.state(), 50);
    let mut cells = net.clone().uncoupled(Integrator::Rk4, 0.1).unwrap();
    let mut calls = 0;
    let r = cells
        .run_observed(&Stop::new(0.0, 10_000).unwrap(), |_, _| {
            calls += 1;
            if calls == 2 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
    assert_eq!((r.ended, r.steps), (Ended::Observer, 64));
    close(&cells.state(), 64);
}

#[test]
fn networks_it_does_not_cover_are_refused_by_name() {
    let (a, b, z) = edge();
    let u = Array2::from_elem((4, 4), -1.0);
    let net = |a: &CloningTemplate<f64>, output| {
        network(a, &b, z, &u, u.clone(), Boundary::Fixed(0.0), output)
    };
    let edge = net(&a, Output::Saturation);
    unsupported(
        edge.clone().uncoupled(Integrator::Dopri5, 0.1).map(drop),
        "Euler or RK4",
    );
    for (integrator, dt) in [
        (Integrator::Rk4, 1.5),
        (Integrator::Euler, 1.0),
        (Integrator::Rk4, 0.0),
    ] {
        assert!(matches!(
            edge.clone().uncoupled(integrator, dt),
            Err(CoreError::InvalidTimeStep { .. })
        ));
    }
    let cross = CloningTemplate::from_dense(
        ndarray::arr2(&[[0.0, 1.0, 0.0], [1.0, 2.0, 1.0], [0.0, 1.0, 0.0]]).view(),
    )
    .unwrap();
    unsupported(
        net(&cross, Output::Saturation)
            .uncoupled(Integrator::Rk4, 0.1)
            .map(drop),
        "read no neighbour",
    );
    unsupported(
        net(&a, Output::Tanh { gain: 1.0 })
            .uncoupled(Integrator::Rk4, 0.1)
            .map(drop),
        "saturation",
    );
}
