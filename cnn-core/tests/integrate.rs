//! Continuous-time integration against analytic solutions, and Chua–Yang complete stability.

use cnn_core::{
    Boundaries, Boundary, ChuaYang, CloningTemplate, Execution, Integrator, Moore, NetworkBuilder,
    Output, Stepper, StepperExt, Stop,
};
use ndarray::{Array1, Array2};
use proptest::prelude::*;

/// Integrates uncoupled cells `dx/dt = −x + w` to t = 1 and returns the largest error
/// against `x(t) = w + (x0 − w)·e^(−t)`.
fn error_at_t1(integrator: Integrator, dt: f64, x0: &Array1<f64>, w: &Array1<f64>) -> f64 {
    let mut b = NetworkBuilder::new(x0.raw_dim(), Execution::Serial).unwrap();
    let l = b
        .layer(x0.clone(), Output::Saturation, Boundary::Fixed(0.0))
        .unwrap();
    b.bias_map(l, w.view()).unwrap();
    let mut sim = b.build().unwrap().continuous(integrator, dt).unwrap();
    let steps = (1.0 / dt).round() as usize;
    sim.run_for(steps, |_, _| {}).unwrap();
    assert!((sim.time() - 1.0).abs() < 1e-12);
    let x = sim.state(0).unwrap();
    let exact = |x0: f64, w: f64| w + (x0 - w) * (-1.0f64).exp();
    x.iter()
        .zip(x0)
        .zip(w)
        .map(|((&x, &x0), &w)| (x - exact(x0, w)).abs())
        .fold(0.0, f64::max)
}

fn measured_order(integrator: Integrator, x0: &Array1<f64>, w: &Array1<f64>) -> (f64, f64) {
    let e1 = error_at_t1(integrator, 0.1, x0, w);
    let e2 = error_at_t1(integrator, 0.05, x0, w);
    (e1 / e2, (e1 / e2).log2())
}

#[test]
fn rk4_error_falls_sixteenfold_when_dt_halves() {
    let x0 = Array1::from(vec![0.0, 1.0, -2.0, 3.0]);
    let w = Array1::from(vec![1.0, -1.0, 0.5, 0.0]);
    let (ratio, order) = measured_order(Integrator::Rk4, &x0, &w);
    assert!(order >= 3.8, "RK4 order {order} (ratio {ratio})");
    assert!((14.0..18.0).contains(&ratio), "ratio {ratio}");
}

#[test]
fn euler_error_falls_twofold_when_dt_halves() {
    let x0 = Array1::from(vec![0.0, 1.0, -2.0, 3.0]);
    let w = Array1::from(vec![1.0, -1.0, 0.5, 0.0]);
    let (ratio, order) = measured_order(Integrator::Euler, &x0, &w);
    assert!(
        (0.9..1.2).contains(&order),
        "Euler order {order} (ratio {ratio})"
    );
}

proptest! {
    #[test]
    fn rk4_is_fourth_order_for_any_start_and_bias(
        pairs in prop::collection::vec((-5.0f64..5.0, -5.0f64..5.0).prop_filter("x0 away from w", |(a, b)| (a - b).abs() > 0.5), 1..6)
    ) {
        let x0 = Array1::from_iter(pairs.iter().map(|p| p.0));
        let w = Array1::from_iter(pairs.iter().map(|p| p.1));
        let (_, order) = measured_order(Integrator::Rk4, &x0, &w);
        prop_assert!(order >= 3.8, "order {}", order);
        let (_, euler) = measured_order(Integrator::Euler, &x0, &w);
        prop_assert!((0.9..1.2).contains(&euler), "Euler order {}", euler);
    }
}

/// A random symmetric 3×3 template (`a[o] = a[−o]`) with the given centre.
fn symmetric(centre: f64, ring: [f64; 4]) -> CloningTemplate<f64> {
    let a = Array2::from_shape_fn((3, 3), |(i, j)| match (i, j) {
        (1, 1) => centre,
        (0, 0) | (2, 2) => ring[0],
        (0, 1) | (2, 1) => ring[1],
        (0, 2) | (2, 0) => ring[2],
        _ => ring[3],
    });
    CloningTemplate::from_dense(a.view()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn symmetric_feedback_with_strong_self_loop_settles_to_binary_outputs(
        centre in 1.2f64..3.0,
        ring in prop::array::uniform4(-1.0f64..1.0),
        bweights in prop::collection::vec(-1.0f64..1.0, 9),
        z in -1.0f64..1.0,
        u in prop::collection::vec(-1.0f64..1.0, 36),
        periodic in any::<bool>(),
    ) {
        let template = ChuaYang {
            a: symmetric(centre, ring),
            b: CloningTemplate::new(Moore(1), 2, bweights).unwrap(),
            z,
        };
        let u = Array2::from_shape_vec((6, 6), u).unwrap();
        let boundary = if periodic { Boundary::Periodic } else { Boundary::Fixed(0.0) };
        let net = template
            .network(u.view(), Array2::zeros((6, 6)), Boundaries::both(boundary), Output::Saturation, Execution::Serial)
            .unwrap();
        let mut sim = net.continuous(Integrator::Rk4, 0.1).unwrap();
        let report = sim.run_until_stable(&Stop::new(1e-7, 200_000).unwrap()).unwrap();
        prop_assert!(report.converged);
        let y = sim.output(0).unwrap();
        for &v in y.iter() {
            prop_assert!((v.abs() - 1.0).abs() < 1e-6, "output {} is not binary (steps {})", v, sim.steps());
        }
    }
}

/// Adaptive Dormand–Prince: lands on t = 1 exactly, keeps the error near its tolerance, and
/// takes fewer steps for a looser one.
#[test]
fn dopri5_meets_its_tolerance_against_the_analytic_solution() {
    let x0 = Array1::from(vec![0.0, 1.0, -2.0, 3.0, 0.25]);
    let w = Array1::from(vec![1.0, -1.0, 0.5, 0.0, -0.75]);
    let mut steps = Vec::new();
    for tol in [1e-4, 1e-7, 1e-10] {
        let mut b = NetworkBuilder::new(x0.raw_dim(), Execution::Serial).unwrap();
        let l = b
            .layer(x0.clone(), Output::Saturation, Boundary::Fixed(0.0))
            .unwrap();
        b.bias_map(l, w.view()).unwrap();
        let mut sim = b
            .build()
            .unwrap()
            .continuous(Integrator::Dopri5, 0.01)
            .unwrap()
            .with_tolerance(tol)
            .unwrap();
        sim.advance_to(1.0).unwrap();
        assert!((sim.time() - 1.0).abs() < 1e-12, "time {}", sim.time());
        let x = sim.state(0).unwrap();
        let worst = x
            .iter()
            .zip(&x0)
            .zip(&w)
            .map(|((&x, &x0), &w)| (x - (w + (x0 - w) * (-1.0f64).exp())).abs())
            .fold(0.0, f64::max);
        assert!(worst < 50.0 * tol, "tolerance {tol}: error {worst}");
        steps.push(sim.steps());
    }
    assert!(steps[0] < steps[1] && steps[1] < steps[2], "{steps:?}");
    assert!(matches!(
        NetworkBuilder::<f64, _>::new(ndarray::Ix1(2), Execution::Serial).map(|mut b| {
            b.layer(Array1::zeros(2), Output::Saturation, Boundary::Fixed(0.0))
                .unwrap();
            b.build()
                .unwrap()
                .continuous(Integrator::Dopri5, 0.1)
                .unwrap()
                .with_tolerance(0.0)
        }),
        Ok(Err(cnn_core::CoreError::InvalidTolerance { .. }))
    ));
}

#[test]
fn dopri5_settles_a_coupled_network_the_same_serially_and_in_parallel() {
    let template = ChuaYang {
        a: symmetric(2.0, [0.3, -0.2, 0.1, 0.4]),
        b: CloningTemplate::new(
            Moore(1),
            2,
            vec![0.5, -0.25, 0.1, 0.2, 1.0, -0.3, 0.0, 0.2, -0.1],
        )
        .unwrap(),
        z: 0.1,
    };
    let u = Array2::from_shape_fn((12, 9), |(i, j)| ((i * 7 + j * 3) % 5) as f64 / 2.0 - 1.0);
    let run = |exec| {
        let net = template
            .network(
                u.view(),
                Array2::zeros((12, 9)),
                Boundaries::both(Boundary::ZeroFlux),
                Output::Saturation,
                exec,
            )
            .unwrap();
        let mut sim = net.continuous(Integrator::Dopri5, 0.05).unwrap();
        let report = sim
            .run_until_stable(&Stop::new(1e-8, 100_000).unwrap())
            .unwrap();
        assert!(report.converged);
        let y = sim.output(0).unwrap();
        assert!(y.iter().all(|v| (v.abs() - 1.0).abs() < 1e-6));
        (
            sim.view().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            sim.steps(),
        )
    };
    assert_eq!(run(Execution::Serial), run(Execution::Parallel));
}
