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
            b: CloningTemplate::new(Moore(1).offsets(2).unwrap(), bweights).unwrap(),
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
            Moore(1).offsets(2).unwrap(),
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

/// The right-hand side of a two-layer Chua–Yang network, written apart from the engine:
/// `dx_k/dt = −x_k + Σ_m A_km ⊛ sat(x_m) + w_k` with outputs 0 beyond the edge, and 0 on the
/// fixed cells of `fixed[k]`.
fn coupled_rhs(
    x: &[Array2<f64>; 2],
    a: &[[Array2<f64>; 2]; 2],
    w: &[Array2<f64>; 2],
    fixed: &[Array2<bool>; 2],
) -> [Array2<f64>; 2] {
    let sat = |v: f64| v.clamp(-1.0, 1.0);
    let y = [x[0].mapv(sat), x[1].mapv(sat)];
    let (h, wd) = x[0].dim();
    std::array::from_fn(|k| {
        Array2::from_shape_fn((h, wd), |(i, j)| {
            if fixed[k][(i, j)] {
                return 0.0;
            }
            let mut s = w[k][(i, j)] - x[k][(i, j)];
            for (m, ym) in y.iter().enumerate() {
                for di in -1..=1isize {
                    for dj in -1..=1isize {
                        let v = cnn_testkit::at(
                            ym.view(),
                            i as isize + di,
                            j as isize + dj,
                            cnn_testkit::Edge::Fixed(0.0),
                        );
                        s += a[k][m][((di + 1) as usize, (dj + 1) as usize)] * v;
                    }
                }
            }
            s
        })
    })
}

/// A coupled two-layer problem: random initial states, 3 × 3 templates within and between
/// the layers, bias maps, and fixed cells on layer 0.
struct Coupled {
    x0: [Array2<f64>; 2],
    a: [[Array2<f64>; 2]; 2],
    w: [Array2<f64>; 2],
    fixed: [Array2<bool>; 2],
}

type Pair = [Array2<f64>; 2];

impl Coupled {
    fn new(h: usize, wd: usize) -> Self {
        let mut rng = cnn_testkit::Rng::new(99);
        let mut next = move || rng.uniform(-1.0, 1.0);
        Coupled {
            x0: std::array::from_fn(|_| Array2::from_shape_fn((h, wd), |_| 1.5 * next())),
            a: std::array::from_fn(|_| {
                std::array::from_fn(|_| Array2::from_shape_fn((3, 3), |_| next()))
            }),
            w: std::array::from_fn(|_| Array2::from_shape_fn((h, wd), |_| next())),
            fixed: [
                Array2::from_shape_fn((h, wd), |(i, j)| (i * 7 + j * 3) % 5 == 0),
                Array2::from_elem((h, wd), false),
            ],
        }
    }

    fn rhs(&self, x: &Pair) -> Pair {
        coupled_rhs(x, &self.a, &self.w, &self.fixed)
    }

    /// `x + Σ_j c_j·k_j`.
    fn add(x: &Pair, terms: &[(f64, &Pair)]) -> Pair {
        std::array::from_fn(|l| {
            let mut acc: Array2<f64> = Array2::zeros(x[l].raw_dim());
            for (c, k) in terms {
                acc = acc + &k[l] * *c;
            }
            &x[l] + &acc
        })
    }

    fn simulator(
        &self,
        integrator: Integrator,
        dt: f64,
        exec: Execution,
    ) -> cnn_core::Continuous<f64, ndarray::Ix2> {
        let (h, wd) = self.x0[0].dim();
        let mut b = NetworkBuilder::new(ndarray::Ix2(h, wd), exec).unwrap();
        let layers: Vec<usize> = self
            .x0
            .iter()
            .map(|x| {
                b.layer(x.clone(), Output::Saturation, Boundary::Fixed(0.0))
                    .unwrap()
            })
            .collect();
        for (k, &to) in layers.iter().enumerate() {
            for (m, &from) in layers.iter().enumerate() {
                let t = CloningTemplate::from_dense(self.a[k][m].view()).unwrap();
                b.feedback(to, from, &t).unwrap();
            }
            b.bias_map(to, self.w[k].view()).unwrap();
            b.fixed(to, self.fixed[k].view()).unwrap();
        }
        b.build().unwrap().continuous(integrator, dt).unwrap()
    }
}

/// The largest difference between the simulator's layers and `expected`.
fn off_by(sim: &cnn_core::Continuous<f64, ndarray::Ix2>, expected: &Pair) -> f64 {
    (0..2)
        .flat_map(|k| {
            let got = sim.state(k).unwrap();
            got.iter()
                .zip(&expected[k])
                .map(|(g, e)| (g - e).abs())
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max)
}

/// Euler and RK4 steps of a coupled two-layer network with fixed cells, taken by the engine
/// (whose passes fuse each stage's update into the evaluation), against the textbook steps
/// over [`coupled_rhs`], serially and in parallel.
#[test]
fn coupled_steps_match_the_textbook_formulas() {
    let (h, wd, dt) = (9, 11, 0.07);
    let p = Coupled::new(h, wd);
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let mut expected = p.x0.clone();
        for _ in 0..6 {
            expected = match integrator {
                Integrator::Euler => Coupled::add(&expected, &[(dt, &p.rhs(&expected))]),
                _ => {
                    let k1 = p.rhs(&expected);
                    let k2 = p.rhs(&Coupled::add(&expected, &[(dt / 2.0, &k1)]));
                    let k3 = p.rhs(&Coupled::add(&expected, &[(dt / 2.0, &k2)]));
                    let k4 = p.rhs(&Coupled::add(&expected, &[(dt, &k3)]));
                    let s = dt / 6.0;
                    Coupled::add(
                        &expected,
                        &[(s, &k1), (2.0 * s, &k2), (2.0 * s, &k3), (s, &k4)],
                    )
                }
            };
        }
        for exec in [Execution::Serial, Execution::Parallel] {
            let mut sim = p.simulator(integrator, dt, exec);
            for _ in 0..6 {
                let before = [
                    sim.state(0).unwrap().to_owned(),
                    sim.state(1).unwrap().to_owned(),
                ];
                let residual = sim.step();
                // The step reports max |Δx| / dt: recomputed here from the states.
                let moved = (0..2)
                    .flat_map(|k| {
                        let now = sim.state(k).unwrap().to_owned();
                        (&now - &before[k]).into_iter().collect::<Vec<_>>()
                    })
                    .fold(0.0, |m: f64, d| m.max(d.abs()))
                    / dt;
                assert!(
                    (residual - moved).abs() <= 1e-9 * moved,
                    "{residual} against {moved}"
                );
            }
            let worst = off_by(&sim, &expected);
            assert!(worst < 1e-12, "{integrator:?} {exec:?}: off by {worst}");
        }
    }
}

/// One Dormand–Prince step of the coupled network (a tolerance loose enough that the first
/// attempt is accepted) against the fifth-order solution of the published tableau (Dormand
/// and Prince 1980), and the residual it reports against max |dx/dt| at the new state.
#[test]
fn a_coupled_dopri5_step_matches_the_tableau() {
    let (h, wd, dt) = (9, 11, 0.05);
    let p = Coupled::new(h, wd);
    // The tableau written out again on purpose, not taken from the engine: a wrong constant
    // there then fails here.
    let a: [&[f64]; 6] = [
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    let mut k = vec![p.rhs(&p.x0)];
    let mut stage = p.x0.clone();
    for row in a {
        let terms: Vec<(f64, &Pair)> = row.iter().zip(&k).map(|(&c, k)| (dt * c, k)).collect();
        stage = Coupled::add(&p.x0, &terms);
        k.push(p.rhs(&stage));
    }
    let slope = k[6]
        .iter()
        .flat_map(|l| l.iter().map(|v| v.abs()))
        .fold(0.0, f64::max);
    for exec in [Execution::Serial, Execution::Parallel] {
        let mut sim = p
            .simulator(Integrator::Dopri5, dt, exec)
            .with_tolerance(1e-2)
            .unwrap();
        let residual = sim.step();
        assert_eq!(sim.time(), dt, "the first attempt was not accepted");
        let worst = off_by(&sim, &stage);
        assert!(worst < 1e-12, "{exec:?}: off by {worst}");
        assert!(
            (residual - slope).abs() <= 1e-12 * slope.max(1.0),
            "{residual} against {slope}"
        );
    }
}
