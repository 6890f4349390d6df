//! Nonlinear interactions and delayed feedback against references written here: a
//! derivative computed cell by cell with explicit boundary handling, the order statistics
//! of a neighbourhood (the median template), the global maximum, and the method of steps for
//! a delay differential equation.

use cnn_core::verify::{Energy, NoGuarantee};
use cnn_core::{
    Argument, Boundary, CloningTemplate, CoreError, Execution, Integrator, Interaction,
    Interpolation, NetworkBuilder, Operand, Output, Piecewise, Stepper, StepperExt, Stop,
};
use cnn_testkit::{Edge, Rng, at};
use ndarray::{Array2, Ix2};
use proptest::prelude::*;

/// The value of `a` at `(r, c)`, or what the boundary puts there (the test kit's reading).
fn read(a: &Array2<f64>, r: isize, c: isize, boundary: Boundary<f64>) -> f64 {
    let edge = match boundary {
        Boundary::Fixed(v) => Edge::Fixed(v),
        Boundary::ZeroFlux => Edge::Clamp,
        _ => Edge::Wrap,
    };
    at(a.view(), r, c, edge)
}

/// A builder with one layer of initial state `x0`, and that layer's index.
fn one_layer(
    x0: Array2<f64>,
    output: Output,
    boundary: Boundary<f64>,
    exec: Execution,
) -> (NetworkBuilder<f64, Ix2>, usize) {
    let mut b = NetworkBuilder::new(x0.raw_dim(), exec).unwrap();
    let l = b.layer(x0, output, boundary).unwrap();
    (b, l)
}

fn sat(v: f64) -> f64 {
    v.clamp(-1.0, 1.0)
}

fn ring() -> Vec<Vec<isize>> {
    (-1..=1)
        .flat_map(|r| (-1..=1).map(move |c| vec![r, c]))
        .filter(|o| o != &vec![0, 0])
        .collect()
}

fn function() -> impl Strategy<Value = (Interpolation, Vec<(f64, f64)>)> {
    (
        prop_oneof![Just(Interpolation::Linear), Just(Interpolation::Step)],
        prop::collection::vec((0.05f64..0.8, -1.0f64..1.0), 1..5),
    )
        .prop_map(|(kind, steps)| {
            let mut x = -2.0;
            let points = steps
                .into_iter()
                .map(|(dx, y)| {
                    x += dx;
                    (x, y)
                })
                .collect();
            (kind, points)
        })
}

fn boundary() -> impl Strategy<Value = Boundary<f64>> {
    prop_oneof![
        (-1.0f64..1.0).prop_map(Boundary::Fixed),
        Just(Boundary::ZeroFlux),
        Just(Boundary::Periodic)
    ]
}

fn image(h: usize, w: usize) -> impl Strategy<Value = Array2<f64>> {
    prop::collection::vec(-1.5f64..1.5, h * w)
        .prop_map(move |v| Array2::from_shape_vec((h, w), v).unwrap_or_else(|_| unreachable!()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// One Euler step of dt = 1 from x is x + dx/dt: the derivative, compared with
    /// −x + z + Σ f(y_ij − y_kl) + Σ g(x_kl) · (x_ij − u_kl) + Σ h(u_ij − u_kl) computed
    /// cell by cell. The last term reads only the input and is folded into the bias.
    #[test]
    fn the_derivative_is_the_sum_of_the_terms(
        (x, u) in (3usize..7, 3usize..7).prop_flat_map(|(h, w)| (image(h, w), image(h, w))),
        f in function(), g in function(), h in function(),
        state_boundary in boundary(), input_boundary in boundary(),
        z in -1.0f64..1.0,
        parallel in any::<bool>(),
    ) {
        let pw = |(kind, points): &(Interpolation, Vec<(f64, f64)>)| Piecewise::<f64>::new(*kind, points).unwrap();
        let (f, g, h) = (pw(&f), pw(&g), pw(&h));
        let exec = if parallel { Execution::Parallel } else { Execution::Serial };
        let (mut b, l) = one_layer(x.clone(), Output::Saturation, state_boundary, exec);
        let input = b.input(u.view(), input_boundary).unwrap();
        b.bias(l, z).unwrap();
        b.interaction(l, Interaction::new(Argument::difference(Operand::Output(l)), ring().into_iter().map(|o| (o, f.clone())))).unwrap();
        b.interaction(l, Interaction::new(Argument::Value(Operand::State(l)), [(vec![0, 1], g.clone()), (vec![-1, 0], g.clone())])
            .with_factor(Argument::Difference { centre: Operand::State(l), neighbour: Operand::Input(input) })).unwrap();
        b.interaction(l, Interaction::new(Argument::difference(Operand::Input(input)), [(vec![1, -1], h.clone())])).unwrap();
        let mut sim = b.build().unwrap().continuous(Integrator::Euler, 1.0).unwrap();
        sim.step();
        let y = x.mapv(sat);
        for ((r, c), &xv) in x.indexed_iter() {
            let (ri, ci) = (r as isize, c as isize);
            let mut d = -xv + z;
            for o in ring() {
                d += f.eval(y[(r, c)] - read(&y, ri + o[0], ci + o[1], state_boundary));
            }
            for (dr, dc) in [(0, 1), (-1, 0)] {
                let xn = read(&x, ri + dr, ci + dc, state_boundary);
                let un = read(&u, ri + dr, ci + dc, input_boundary);
                d += g.eval(xn) * (xv - un);
            }
            d += h.eval(u[(r, c)] - read(&u, ri + 1, ci - 1, input_boundary));
            let got = sim.state(0).unwrap()[(r, c)] - xv;
            prop_assert!((got - d).abs() < 1e-12, "cell ({r}, {c}): engine {got}, reference {d}");
        }
    }

    /// Serial and parallel runs of a network with interactions and a delay agree bitwise.
    #[test]
    fn serial_and_parallel_agree(x in image(9, 11), f in function(), delay in 0.05f64..1.0) {
        let run = |exec| {
            let f = Piecewise::<f64>::new(f.0, &f.1).unwrap();
            let (mut b, l) = one_layer(x.clone(), Output::Saturation, Boundary::ZeroFlux, exec);
            b.interaction(l, Interaction::new(Argument::difference(Operand::Output(l)), ring().into_iter().map(|o| (o, f.clone())))).unwrap();
            b.delayed_feedback(l, l, &CloningTemplate::from_dense(ndarray::array![[0.1, 0.2, 0.1], [0.2, 0.5, 0.2], [0.1, 0.2, 0.1]].view()).unwrap(), delay).unwrap();
            let mut sim = b.build().unwrap().continuous(Integrator::Rk4, 0.1).unwrap();
            for _ in 0..20 {
                sim.step();
            }
            sim.state(0).unwrap().to_owned()
        };
        prop_assert_eq!(run(Execution::Serial), run(Execution::Parallel));
    }
}

/// The CANDY median template: `dx/dt = −x + y + Σ_kl d(x_ij − u_kl)` over the 8 neighbours,
/// d = +½ below 0 and −½ above. A cell settles where as many neighbours lie above it as
/// below: between the 4th and the 5th smallest of its 8 neighbours.
#[test]
fn the_median_template_settles_between_the_middle_order_statistics() {
    let (h, w) = (12, 15);
    // Distinct grey levels, a few of them impulses.
    let mut rng = Rng::new(12345);
    let u = Array2::from_shape_fn((h, w), |_| {
        let v = rng.uniform(-0.8, 0.8);
        if rng.below(7) == 0 { 0.999 } else { v }
    });
    let d = Piecewise::new(Interpolation::Step, &[(0.0, 0.5), (2.5, -0.5)]).unwrap();
    let (mut b, l) = one_layer(
        Array2::zeros((h, w)),
        Output::Saturation,
        Boundary::ZeroFlux,
        Execution::Serial,
    );
    let input = b.input(u.view(), Boundary::ZeroFlux).unwrap();
    b.feedback(l, l, &CloningTemplate::centre(2, 1.0).unwrap())
        .unwrap();
    b.interaction(
        l,
        Interaction::new(
            Argument::Difference {
                centre: Operand::State(l),
                neighbour: Operand::Input(input),
            },
            ring().into_iter().map(|o| (o, d.clone())),
        ),
    )
    .unwrap();
    let dt = 0.002;
    let mut sim = b
        .build()
        .unwrap()
        .continuous(Integrator::Euler, dt)
        .unwrap();
    sim.advance_to(4.0).unwrap();
    let x = sim.state(0).unwrap();
    // Where a cell crosses a neighbour's value the derivative jumps by 1 and Euler chatters
    // within one step of the settling interval.
    let slack = 4.0 * dt + 1e-12;
    for r in 0..h {
        for c in 0..w {
            let mut n: Vec<f64> = ring()
                .iter()
                .map(|o| read(&u, r as isize + o[0], c as isize + o[1], Boundary::ZeroFlux))
                .collect();
            n.sort_by(f64::total_cmp);
            let v = x[(r, c)];
            assert!(
                v >= n[3] - slack && v <= n[4] + slack,
                "cell ({r}, {c}) = {v}, not within [{}, {}]",
                n[3],
                n[4]
            );
        }
    }
}

/// CANDY's GLOBMAX: `dx/dt = −x + y + Σ_kl a(y_ij − y_kl)`, a(Δ) = −Δ/8 for Δ in [−1, 0], so
/// every cell rises towards a larger neighbour: all settle at the global maximum.
#[test]
fn the_global_maximum_template_fills_the_image_with_the_maximum() {
    let (h, w) = (7, 9);
    let x0 = Array2::from_shape_fn((h, w), |(r, c)| {
        ((r * 31 + c * 17) % 23) as f64 / 23.0 * 1.2 - 0.7
    });
    let max = x0.iter().copied().fold(f64::MIN, f64::max);
    let a = Piecewise::new(
        Interpolation::Linear,
        &[(-1.0, 0.125), (0.0, 0.0), (1.0, 0.0)],
    )
    .unwrap();
    let (mut b, l) = one_layer(
        x0.clone(),
        Output::Saturation,
        Boundary::ZeroFlux,
        Execution::Parallel,
    );
    b.feedback(l, l, &CloningTemplate::centre(2, 1.0).unwrap())
        .unwrap();
    b.interaction(
        l,
        Interaction::new(
            Argument::difference(Operand::Output(l)),
            ring().into_iter().map(|o| (o, a.clone())),
        ),
    )
    .unwrap();
    let net = b.build().unwrap();
    assert!(matches!(
        Energy::of(&net, 0),
        Err(NoGuarantee::Nonlinear { layer: 0 })
    ));
    let mut sim = net.continuous(Integrator::Rk4, 0.1).unwrap();
    sim.run_until_stable(&Stop::new(1e-9, 1_000_000).unwrap())
        .unwrap();
    for v in sim.state(0).unwrap() {
        assert!((v - max).abs() < 1e-6, "{v} is not the maximum {max}");
    }
}

/// `dx/dt = −x + a·y(t − τ)` with y(t) = y(x0) for t ≤ 0, solved by the method of steps:
/// on [0, τ], x = ac + (x0 − ac)e^{−t} with c = y(x0); on [τ, 2τ], with s = t − τ,
/// x = a²c + (a(x0 − ac)s + x(τ) − a²c)e^{−s}. Every value stays in the linear region. The
/// delayed outputs between steps are interpolated linearly, an O(h²) error: the adaptive
/// integrator's steps are bounded to keep it below the tolerance.
#[test]
fn a_delayed_feedback_follows_the_method_of_steps() {
    let (a, x0, tau) = (0.5, 0.8, 1.5);
    let c = x0;
    let first = |t: f64| a * c + (x0 - a * c) * (-t).exp();
    let x_tau = first(tau);
    let second = |s: f64| a * a * c + (a * (x0 - a * c) * s + x_tau - a * a * c) * (-s).exp();
    for (integrator, dt, tol) in [
        (Integrator::Euler, 1e-3, 1e-3),
        (Integrator::Rk4, 0.01, 1e-5),
        (Integrator::Dopri5, 0.01, 1e-5),
    ] {
        let (mut b, l) = one_layer(
            Array2::from_elem((2, 3), x0),
            Output::Saturation,
            Boundary::Fixed(0.0),
            Execution::Serial,
        );
        b.delayed_feedback(l, l, &CloningTemplate::centre(2, a).unwrap(), tau)
            .unwrap();
        let sim = b.build().unwrap().continuous(integrator, dt).unwrap();
        let mut sim = if integrator == Integrator::Dopri5 {
            sim.with_max_step(0.01)
                .unwrap()
                .with_tolerance(1e-9)
                .unwrap()
        } else {
            sim
        };
        sim.advance_to(tau).unwrap();
        let got = sim.state(0).unwrap()[(1, 2)];
        assert!(
            (got - x_tau).abs() < tol,
            "{integrator:?} at τ: {got} vs {x_tau}"
        );
        sim.advance_to(2.0 * tau).unwrap();
        let got = sim.state(0).unwrap()[(0, 0)];
        let want = second(tau);
        assert!(
            (got - want).abs() < tol,
            "{integrator:?} at 2τ: {got} vs {want}"
        );
    }
}

/// In discrete time the delay counts steps: x(t+1) = a·y(t) + b·y(t − 2), written out.
#[test]
fn a_discrete_delay_counts_steps() {
    let (a, bw) = (0.6, -0.3);
    let (mut b, l) = one_layer(
        Array2::from_elem((1, 1), 0.9),
        Output::Identity,
        Boundary::Fixed(0.0),
        Execution::Serial,
    );
    b.feedback(l, l, &CloningTemplate::centre(2, a).unwrap())
        .unwrap();
    b.delayed_feedback(l, l, &CloningTemplate::centre(2, bw).unwrap(), 2.0)
        .unwrap();
    let mut sim = b.build().unwrap().discrete();
    let mut history = vec![0.9f64];
    for t in 0..8usize {
        let delayed = history[t.saturating_sub(2)];
        history.push(a * history[t] + bw * delayed);
        sim.step();
        let got = sim.state(0).unwrap()[(0, 0)];
        assert!(
            (got - history[t + 1]).abs() < 1e-15,
            "step {}: {got} vs {}",
            t + 1,
            history[t + 1]
        );
    }
}

#[test]
fn bad_operands_and_delays_are_refused_by_name() {
    let (mut b, l) = one_layer(
        Array2::zeros((3, 3)),
        Output::Saturation,
        Boundary::Fixed(0.0),
        Execution::Serial,
    );
    let f = Piecewise::constant(1.0);
    let e = b
        .interaction(
            l,
            Interaction::new(
                Argument::Value(Operand::Input(0)),
                [(vec![0, 0], f.clone())],
            ),
        )
        .unwrap_err();
    assert_eq!(
        e,
        CoreError::NoSuchInput {
            index: 0,
            inputs: 0
        }
    );
    let e = b
        .interaction(
            l,
            Interaction::new(
                Argument::Value(Operand::Output(3)),
                [(vec![0, 0], f.clone())],
            ),
        )
        .unwrap_err();
    assert!(matches!(e, CoreError::NoSuchLayer { index: 3, .. }));
    let e = b
        .interaction(
            l,
            Interaction::new(Argument::Value(Operand::Output(0)), [(vec![0], f.clone())]),
        )
        .unwrap_err();
    assert!(matches!(e, CoreError::DimensionMismatch { .. }));
    let e = b
        .interaction(l, Interaction::new(Argument::Value(Operand::Output(0)), []))
        .unwrap_err();
    assert_eq!(e, CoreError::EmptyTemplate);
    let a = CloningTemplate::centre(2, 1.0).unwrap();
    for delay in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let e = b.delayed_feedback(l, l, &a, delay).unwrap_err();
        assert!(e.to_string().contains("delay"), "{e}");
    }
    let mut nan = Array2::zeros((3, 3));
    nan[(1, 2)] = f64::NAN;
    let e = b.input(nan.view(), Boundary::Fixed(0.0)).unwrap_err();
    assert!(e.to_string().contains("[1, 2]"), "{e}");
}

/// A state that diverges through a nonlinear term is reported, never "settled".
#[test]
fn divergence_through_an_interaction_is_an_error() {
    let (mut b, l) = one_layer(
        Array2::from_elem((3, 3), 0.5),
        Output::Identity,
        Boundary::ZeroFlux,
        Execution::Serial,
    );
    let grow = Piecewise::new(Interpolation::Linear, &[(0.0, 0.0), (1.0, 3.0)]).unwrap();
    let grow = Interaction::new(Argument::Value(Operand::State(l)), [(vec![0, 0], grow)])
        .with_factor(Argument::Value(Operand::State(l)));
    b.interaction(l, grow).unwrap();
    let mut sim = b.build().unwrap().continuous(Integrator::Rk4, 0.5).unwrap();
    let e = sim
        .run_until_stable(&Stop::new(1e-9, 100_000).unwrap())
        .unwrap_err();
    assert!(matches!(e, cnn_core::RunError::Diverged { .. }), "{e}");
}

/// `f(v)` from the definition of a piecewise function, point by point: a step takes the
/// value of the first breakpoint at or above `v` (the last one's above them all); a line
/// holds its end values outside the breakpoints and runs straight between them.
fn piecewise_reference(interpolation: Interpolation, points: &[(f64, f64)], v: f64) -> f64 {
    if v.is_nan() {
        return v;
    }
    let last = points[points.len() - 1];
    match interpolation {
        Interpolation::Step => points.iter().find(|p| p.0 >= v).unwrap_or(&last).1,
        Interpolation::Linear => {
            if v < points[0].0 {
                return points[0].1;
            }
            match points.windows(2).find(|w| v < w[1].0) {
                Some(w) => w[0].1 + (w[1].1 - w[0].1) / (w[1].0 - w[0].0) * (v - w[0].0),
                None => last.1,
            }
        }
    }
}

proptest! {
    /// Functions of one to twelve points (scanned up to eight, searched above), at random
    /// arguments, at the breakpoints themselves and at NaN: `eval` and the slice-wide
    /// `eval_into` both give the definition's values.
    #[test]
    fn piecewise_functions_take_their_defined_values(
        steps in proptest::collection::vec((0.01..2.0f64, -3.0..3.0f64), 1..=12),
        start in -3.0..3.0f64,
        linear in any::<bool>(),
        mut args in proptest::collection::vec(-6.0..6.0f64, 0..40),
    ) {
        let mut x = start;
        let points: Vec<(f64, f64)> = steps.iter().map(|&(dx, y)| { x += dx; (x, y) }).collect();
        let interpolation = if linear { Interpolation::Linear } else { Interpolation::Step };
        let f = Piecewise::new(interpolation, &points).unwrap();
        args.extend(points.iter().map(|p| p.0));
        args.push(f64::NAN);
        let mut values = vec![0.0; args.len()];
        f.eval_into(&args, &mut values);
        for (&v, &y) in args.iter().zip(&values) {
            let want = piecewise_reference(interpolation, &points, v);
            let close = |a: f64| a == want || (a.is_nan() && want.is_nan()) || (a - want).abs() <= 1e-12;
            prop_assert!(close(f.eval(v)), "f({}) = {} against {}", v, f.eval(v), want);
            prop_assert!(close(y), "eval_into at {}: {} against {}", v, y, want);
            prop_assert_eq!(y.to_bits(), f.eval(v).to_bits(), "eval_into and eval differ at {}", v);
        }
    }
}
