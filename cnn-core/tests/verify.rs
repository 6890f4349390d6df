//! The convergence kit against independent facts: the energy is the potential of the
//! dynamics (checked by finite differences against the engine's own dx/dt), it never rises
//! along runs on symmetric couplings, the stability theorem's binary outputs, the diffusion's
//! step bound, and equilibria computed by hand.

use cnn_core::strategy::{
    binary_grid, boundary_covered, free_mask, grid, symmetric_template, template,
};
use cnn_core::verify::{
    DiffusionBound, Energy, NoGuarantee, binary_outputs, check_binary, complete_stability,
    diffusion_bound, symmetric,
};
use cnn_core::{
    ActiveSet, Boundary, CloningTemplate, Ended, Execution, Integrator, MaxPlusRule, Moore,
    NetworkBuilder, Output, RunError, Stepper, StepperExt, Stop, Synchronous,
};
use ndarray::{Array2, arr2};
use proptest::prelude::*;
use std::ops::ControlFlow;

mod common;
use common::network;

fn state_boundary() -> impl Strategy<Value = Boundary<f64>> {
    prop_oneof![
        (-1.0..=1.0f64).prop_map(Boundary::Fixed),
        Just(Boundary::Periodic),
        Just(Boundary::ZeroFlux),
    ]
}

/// dx/dt at `x0` from the engine itself: one Euler step of dt = 1 is `x0 + dx/dt`.
fn derivative(net: &cnn_core::Network<f64, ndarray::Ix2>) -> Array2<f64> {
    let mut sim = net.clone().continuous(Integrator::Euler, 1.0).unwrap();
    let x0 = sim.state(0).unwrap().to_owned();
    sim.step();
    &sim.state(0).unwrap() - &x0
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Inside the linear region E is quadratic, so a central difference along dx/dt is exact:
    /// (E(x + h·ẋ) − E(x − h·ẋ)) / 2h = −Σ ẋ², whenever the coupling is symmetric. This ties
    /// the energy's coupling matrix, boundary folds included, to the engine's dynamics.
    #[test]
    fn the_energy_is_the_potential_of_the_dynamics(
        a in symmetric_template(2, 1..=2, -1.0..=1.0, -2.0..=2.0),
        b in template(2, 1..=1, -1.0..=1.0),
        z in -0.5..=0.5f64,
        u in grid(5..8, 5..8, -1.0..=1.0),
        seed in 0u64..1000,
        state in state_boundary(),
    ) {
        let (r, c) = u.dim();
        let x0 = Array2::from_shape_fn((r, c), |(i, j)| {
            (((i * 31 + j * 17) as u64 * 2654435761 + seed) % 1000) as f64 / 1000.0 - 0.5
        }) * 0.5;
        let net = network(&a, &b, z, &u, x0.clone(), state, Output::Saturation);
        let energy = Energy::of(&net, 0).unwrap();
        let xdot = derivative(&net);
        let h = 1e-3 / (1.0 + xdot.iter().fold(0.0f64, |m, v| m.max(v.abs())));
        let plus = energy.at((&x0 + &(&xdot * h)).view()).unwrap();
        let minus = energy.at((&x0 - &(&xdot * h)).view()).unwrap();
        let slope = (plus - minus) / (2.0 * h);
        let expected = -xdot.iter().map(|v| v * v).sum::<f64>();
        let close = (slope - expected).abs() <= 1e-6 * (1.0 + expected.abs());
        match energy.symmetric() {
            Ok(()) => prop_assert!(close, "dE/dt {slope} vs {expected}"),
            // An asymmetric coupling (a zero-flux fold) has no potential: the check must not
            // have passed a case where the identity fails.
            Err(e) => prop_assert!(matches!(e, NoGuarantee::AsymmetricCoupling { .. }), "{}", e),
        }
    }

    /// Along runs of every integrator the energy never rises on a symmetric coupling, and the
    /// run settles, as the theorem promises, on every boundary the theorem covers
    /// (`boundary_covered`: for each, the coupling of a symmetric template is symmetric).
    #[test]
    fn the_energy_never_rises_and_the_run_settles(
        a in symmetric_template(2, 1..=2, -0.6..=0.6, 0.0..=3.0),
        b in template(2, 1..=1, -1.0..=1.0),
        z in -0.5..=0.5f64,
        u in grid(5..8, 5..8, -1.0..=1.0),
        state in boundary_covered(-1.0..=1.0),
        tanh in any::<bool>(),
        integrator in prop_oneof![Just(Integrator::Euler), Just(Integrator::Rk4), Just(Integrator::Dopri5)],
    ) {
        let output = if tanh { Output::Tanh { gain: 2.0 } } else { Output::Saturation };
        let net = network(&a, &b, z, &u, u.clone(), state, output);
        let energy = complete_stability(&net, 0).unwrap();
        let mut watch = energy.watch(1e-9);
        let mut sim = net.continuous(integrator, 0.05).unwrap();
        let report = sim
            .run_observed(&Stop::new(1e-6, 200_000).unwrap(), |s, _| watch.observe(s))
            .unwrap();
        let energies = watch.finish().unwrap();
        prop_assert!(report.converged, "{report:?}");
        prop_assert_eq!(report.ended, Ended::Tolerance);
        prop_assert!(energies.last() <= energies.first());
    }

    /// Chua and Yang: a symmetric coupling with a00 > 1 settles to binary outputs.
    #[test]
    fn a_symmetric_template_with_a00_above_one_settles_binary(
        a in symmetric_template(2, 1..=2, -0.5..=0.5, 1.2..=3.0),
        b in template(2, 1..=1, -1.0..=1.0),
        z in -0.5..=0.5f64,
        u in binary_grid(5..9, 5..9),
        periodic in any::<bool>(),
    ) {
        let state = if periodic { Boundary::Periodic } else { Boundary::Fixed(0.0) };
        let net = network(&a, &b, z, &u, u.clone() * 0.3, state, Output::Saturation);
        binary_outputs(&net, 0).unwrap();
        let mut sim = net.continuous(Integrator::Rk4, 0.1).unwrap();
        sim.run_until_stable(&Stop::new(1e-7, 200_000).unwrap()).unwrap();
        check_binary(sim.output(0).unwrap().view(), 1e-6).unwrap();
    }

    /// Every integrator's "converged" on a periodic lattice (3 × 6 among them, where Dopri5
    /// once ran 200 000 steps) is within the stop tolerance of the equilibrium computed here
    /// by hand from the settled outputs: x* = A⊛y + B⊛u + z (the cells relax at rate 1, so
    /// |x − x*| ≤ |dx/dt|).
    #[test]
    fn converged_is_within_tolerance_of_the_equilibrium(
        a in symmetric_template(2, 1..=1, -0.3..=0.3, 1.5..=3.0),
        b in template(2, 1..=1, -1.0..=1.0),
        z in -0.5..=0.5f64,
        u in binary_grid(3..7, 3..7),
    ) {
        let tol = 1e-8;
        let net = network(&a, &b, z, &u, u.clone() * 0.1, Boundary::Periodic, Output::Saturation);
        for integrator in [Integrator::Euler, Integrator::Rk4, Integrator::Dopri5] {
            let mut sim = net.clone().continuous(integrator, 0.1).unwrap();
            let report = sim.run_until_stable(&Stop::new(tol, 100_000).unwrap()).unwrap();
            let x = sim.state(0).unwrap().to_owned();
            let y = x.mapv(|v| v.clamp(-1.0, 1.0));
            let star = correlate(&a, &y, true) + correlate(&b, &u, false) + z;
            let off = (&x - &star).iter().fold(0.0f64, |m, v| m.max(v.abs()));
            prop_assert!(off <= tol, "{integrator:?}: |x − x*| = {off}, {report:?}");
        }
    }

    /// The (max, +) diffusion settles within its bound from any start, outputs never falling
    /// after the first step, under both schedules, every boundary and both outputs.
    #[test]
    fn a_diffusion_settles_within_its_bound(
        free in free_mask(3..12, 3..12, 0.3),
        g in 1.0..100.0f64,
        x0 in 0.0..=5.0f64,
        abs in any::<bool>(),
        robots in proptest::collection::vec(any::<bool>(), 144),
        boundary in prop_oneof![Just(Boundary::Fixed(0.0)), Just(Boundary::ZeroFlux), Just(Boundary::Periodic)],
        weights in proptest::collection::vec(-3.0..=-0.1f64, 9),
    ) {
        let (r, c) = free.dim();
        let a = CloningTemplate::new(Moore(1).offsets(2).unwrap(), {
            let mut w = weights.clone();
            w[4] = 0.0;
            w
        }).unwrap();
        let gain = Array2::from_shape_fn((r, c), |(i, j)| match (free[(i, j)], abs && robots[i * c + j]) {
            (false, _) => 0.0,
            (true, true) => -1.0,
            (true, false) => 1.0,
        });
        let mut goal = Array2::from_elem((r, c), false);
        goal[(r / 2, c / 2)] = true;
        let mut start = Array2::from_elem((r, c), x0);
        start[(r / 2, c / 2)] = g;
        let output = if abs { Output::Abs } else { Output::Identity };
        let rule = MaxPlusRule::new(&a, free.raw_dim()).unwrap()
            .with_output(output)
            .with_gain(gain.view()).unwrap()
            .with_fixed(goal.view()).unwrap();
        let bound = diffusion_bound(&rule).unwrap();
        prop_assert_eq!(bound.changeable(), free.iter().filter(|&&f| f).count() - usize::from(free[(r / 2, c / 2)]));
        let stop = Stop::new(0.0, bound.max_steps()).unwrap();
        let mut watch = bound.watch();
        let mut sim = Synchronous::new(rule.clone(), start.clone(), boundary, Execution::Serial).unwrap();
        let report = sim.run_observed(&stop, |s, _| watch.observe(s)).unwrap();
        prop_assert!(report.converged);
        prop_assert!(watch.finish().unwrap() <= bound.max_steps());
        let mut watch = bound.watch();
        let mut active = ActiveSet::new(rule, start, boundary).unwrap();
        active.run_observed(&stop, |s, _| watch.observe(s)).unwrap();
        watch.finish().unwrap();
        prop_assert_eq!(active.state(), sim.state());
    }
}

/// `Σ_k a_k · y[c + k]` over a 3 × 3 template, written out: on a torus, or with 0 outside.
fn correlate(t: &CloningTemplate<f64>, y: &Array2<f64>, torus: bool) -> Array2<f64> {
    let (r, c) = y.dim();
    let (rows, cols) = (r as isize, c as isize);
    Array2::from_shape_fn((r, c), |(i, j)| {
        (-1..=1isize)
            .flat_map(|di| (-1..=1isize).map(move |dj| (di, dj)))
            .filter_map(|(di, dj)| {
                let (mut p, mut q) = (i as isize + di, j as isize + dj);
                if torus {
                    (p, q) = (p.rem_euclid(rows), q.rem_euclid(cols));
                }
                let inside = (0..rows).contains(&p) && (0..cols).contains(&q);
                inside.then(|| t.weight_at(&[di, dj]).unwrap_or(0.0) * y[(p as usize, q as usize)])
            })
            .sum()
    })
}

#[test]
fn the_checks_name_what_breaks_the_guarantee() {
    let lopsided = CloningTemplate::from_dense(
        arr2(&[[0.0, 1.0, 0.0], [0.2, 2.0, 0.0], [0.0, 0.0, 0.0]]).view(),
    )
    .unwrap();
    match symmetric(&lopsided) {
        Err(NoGuarantee::Asymmetric {
            offset,
            weight,
            mirror,
            mirror_weight,
        }) => {
            assert_eq!((offset, mirror), (vec![-1, 0], vec![1, 0]));
            assert_eq!((weight, mirror_weight), (1.0, 0.0));
        }
        other => panic!("{other:?}"),
    }
    let u = Array2::zeros((5, 5));
    let b = CloningTemplate::centre(2, 1.0).unwrap();
    let net = network(
        &lopsided,
        &b,
        0.0,
        &u,
        u.clone(),
        Boundary::Fixed(0.0),
        Output::Saturation,
    );
    let e = complete_stability(&net, 0).unwrap_err();
    assert!(matches!(e, NoGuarantee::AsymmetricCoupling { .. }), "{e}");
    assert!(e.to_string().contains("reads cell"), "{e}");

    // A symmetric radius-2 template folds asymmetrically at a zero-flux edge: cell (1, j)
    // reads row 0 through the offsets −1 and −2, cell (0, j) reads row 1 through +1 only.
    let folded = CloningTemplate::from_fn(Moore(2).offsets(2).unwrap(), |o| {
        if o == [0, 0] { 2.0 } else { 0.1 }
    });
    symmetric(&folded).unwrap();
    let net = network(
        &folded,
        &b,
        0.0,
        &u,
        u.clone(),
        Boundary::ZeroFlux,
        Output::Saturation,
    );
    assert!(matches!(
        Energy::of(&net, 0).unwrap().symmetric(),
        Err(NoGuarantee::AsymmetricCoupling { .. })
    ));
    let net = network(
        &folded,
        &b,
        0.0,
        &u,
        u.clone(),
        Boundary::Periodic,
        Output::Saturation,
    );
    Energy::of(&net, 0).unwrap().symmetric().unwrap();

    // a00 = 0.5: settles, but need not be binary.
    let weak = CloningTemplate::centre(2, 0.5).unwrap();
    let net = network(
        &weak,
        &b,
        0.0,
        &u,
        u.clone(),
        Boundary::Fixed(0.0),
        Output::Saturation,
    );
    complete_stability(&net, 0).unwrap();
    match binary_outputs(&net, 0) {
        Err(NoGuarantee::WeakSelfFeedback { cell, a00 }) => {
            assert_eq!((cell, a00), (vec![0, 0], 0.5));
        }
        other => panic!("{other:?}"),
    }
    let net = network(
        &weak,
        &b,
        0.0,
        &u,
        u.clone(),
        Boundary::Fixed(0.0),
        Output::Abs,
    );
    assert!(matches!(
        Energy::of(&net, 0),
        Err(NoGuarantee::Output { .. })
    ));
    let net = network(
        &weak,
        &b,
        0.0,
        &u,
        u.clone(),
        Boundary::Fixed(0.0),
        Output::Identity,
    );
    assert!(matches!(
        complete_stability(&net, 0),
        Err(NoGuarantee::Output { .. })
    ));
    assert!(matches!(Energy::of(&net, 3), Err(NoGuarantee::Core(_))));

    let mut builder = NetworkBuilder::new(ndarray::Ix2(3, 3), Execution::Serial).unwrap();
    let l0 = builder
        .layer(
            Array2::zeros((3, 3)),
            Output::Saturation,
            Boundary::Fixed(0.0),
        )
        .unwrap();
    let l1 = builder
        .layer(
            Array2::zeros((3, 3)),
            Output::Saturation,
            Boundary::Fixed(0.0),
        )
        .unwrap();
    builder.feedback(l1, l0, &weak).unwrap();
    let net = builder.build().unwrap();
    assert!(matches!(
        Energy::of(&net, l1),
        Err(NoGuarantee::CrossLayer { layer: 1, from: 0 })
    ));
    Energy::of(&net, l0).unwrap();

    match check_binary(arr2(&[[1.0, -1.0], [0.5, 1.0]]).view(), 1e-9) {
        Err(NoGuarantee::NotBinary { cell, value }) => assert_eq!((cell, value), (vec![1, 0], 0.5)),
        other => panic!("{other:?}"),
    }
    assert!(check_binary(arr2(&[[f64::NAN]]).view(), 1e-9).is_err());

    let rising = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        if o == [0, 0] { 0.0 } else { 0.5 }
    });
    let rule = MaxPlusRule::new(&rising, ndarray::Ix2(3, 3)).unwrap();
    assert!(matches!(
        diffusion_bound(&rule),
        Err(NoGuarantee::NotMonotone { .. })
    ));
}

/// Energy values by hand: one cell, a = 2, z = 0.5, x = 0.5 (y = 0.5):
/// E = −½·2·0.25 + 0.25/2 − 0.5·0.5 = −0.375. A fixed boundary of 1 read by a weight of 0.25
/// on each of the 4 neighbours adds −0.25·4·1·y = −0.5.
#[test]
fn the_energy_by_hand() {
    let u = Array2::zeros((1, 1));
    let a = CloningTemplate::centre(2, 2.0).unwrap();
    let b = CloningTemplate::centre(2, 0.0).unwrap();
    let x0 = Array2::from_elem((1, 1), 0.5);
    let net = network(
        &a,
        &b,
        0.5,
        &u,
        x0.clone(),
        Boundary::Fixed(1.0),
        Output::Saturation,
    );
    let energy = Energy::of(&net, 0).unwrap();
    assert!(
        (energy.initial() + 0.375).abs() < 1e-15,
        "{}",
        energy.initial()
    );
    let cross = CloningTemplate::from_dense(
        arr2(&[[0.0, 0.25, 0.0], [0.25, 2.0, 0.25], [0.0, 0.25, 0.0]]).view(),
    )
    .unwrap();
    let net = network(
        &cross,
        &b,
        0.5,
        &u,
        x0,
        Boundary::Fixed(1.0),
        Output::Saturation,
    );
    let energy = Energy::of(&net, 0).unwrap();
    assert!(
        (energy.initial() + 0.875).abs() < 1e-15,
        "{}",
        energy.initial()
    );
}

/// A corridor of N changeable cells takes N + 1 steps: the bound N + 2 is one step from tight.
#[test]
fn the_diffusion_bound_is_nearly_tight_on_a_corridor() {
    let n = 9;
    let a = CloningTemplate::from_fn(Moore(1).offsets(1).unwrap(), |o| {
        if o[0] == 0 { 0.0 } else { -1.0 }
    });
    let mut goal = ndarray::Array1::from_elem(n + 1, false);
    goal[0] = true;
    let rule = MaxPlusRule::new(&a, ndarray::Ix1(n + 1))
        .unwrap()
        .with_fixed(goal.view())
        .unwrap();
    let bound: DiffusionBound = diffusion_bound(&rule).unwrap();
    assert_eq!((bound.changeable(), bound.max_steps()), (n, n + 2));
    let mut x0 = ndarray::Array1::zeros(n + 1);
    x0[0] = 50.0;
    let mut sim = Synchronous::new(rule, x0, Boundary::Fixed(0.0), Execution::Serial).unwrap();
    let report = sim
        .run_until_stable(&Stop::new(0.0, bound.max_steps()).unwrap())
        .unwrap();
    assert_eq!(report.steps, n + 1);
    // A watch whose bound is too small reports the overrun.
    let small = diffusion_bound(
        &MaxPlusRule::new(&a, ndarray::Ix1(3))
            .unwrap()
            .with_fixed(goal.slice(ndarray::s![..3]).view())
            .unwrap(),
    )
    .unwrap();
    let mut watch = small.watch();
    let mut x0 = ndarray::Array1::zeros(n + 1);
    x0[0] = 50.0;
    let rule = MaxPlusRule::new(&a, ndarray::Ix1(n + 1))
        .unwrap()
        .with_fixed(goal.view())
        .unwrap();
    let mut sim = Synchronous::new(rule, x0, Boundary::Fixed(0.0), Execution::Serial).unwrap();
    let report = sim
        .run_observed(&Stop::new(0.0, 100).unwrap(), |s, _| watch.observe(s))
        .unwrap();
    assert_eq!(report.ended, Ended::Observer);
    assert!(matches!(
        watch.finish(),
        Err(NoGuarantee::Overran { steps: 5, bound: 4 })
    ));
}

#[test]
fn the_settle_report_says_which_criterion_ended_the_run() {
    let mut b = NetworkBuilder::new(ndarray::Ix2(2, 2), Execution::Serial).unwrap();
    let l = b
        .layer(
            Array2::zeros((2, 2)),
            Output::Saturation,
            Boundary::Fixed(0.0),
        )
        .unwrap();
    b.bias(l, 0.5).unwrap();
    let net = b.build().unwrap();
    let mut sim = net.clone().continuous(Integrator::Rk4, 0.1).unwrap();
    let r = sim
        .run_until_stable(&Stop::new(1e-6, 10_000).unwrap())
        .unwrap();
    assert_eq!((r.ended, r.converged), (Ended::Tolerance, true));
    let mut sim = net.clone().continuous(Integrator::Rk4, 0.1).unwrap();
    let r = sim
        .run_observed(&Stop::new(1e-6, 10_000).unwrap(), |s, _| {
            if s.steps() == 3 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
    assert_eq!((r.ended, r.steps, r.converged), (Ended::Observer, 3, false));
    let mut sim = net.continuous(Integrator::Rk4, 0.1).unwrap();
    match sim.run_until_stable(&Stop::new(1e-6, 5).unwrap()) {
        Err(RunError::NotSettled { report, .. }) => assert_eq!(report.ended, Ended::StepLimit),
        other => panic!("{other:?}"),
    }
}

/// One cell `x' = −x + z` from `x(0) = −1` with `z = 2` (a 1 × 1 lattice, no feedback):
/// `x(t) = 2 − 3e^(−t)`, whose output `sat(x)` rises until x reaches 1 at `t = ln 3`.
fn relaxing_cell() -> cnn_core::Continuous<f64, ndarray::Ix2> {
    let mut b = NetworkBuilder::new(ndarray::Ix2(1, 1), Execution::Serial).unwrap();
    let l = b
        .layer(
            Array2::from_elem((1, 1), -1.0),
            Output::Saturation,
            Boundary::Fixed(0.0),
        )
        .unwrap();
    b.bias(l, 2.0).unwrap();
    b.build().unwrap().continuous(Integrator::Rk4, 0.1).unwrap()
}

#[test]
fn an_output_stable_rule_ends_a_window_after_the_output_saturates() {
    let mut sim = relaxing_cell();
    let stop = Stop::new(1e-9, 10_000)
        .unwrap()
        .with_output_stable(1.5)
        .unwrap();
    let r = sim.run_until_stable(&stop).unwrap();
    // The last step that moves the output is the first at or after ln 3 = 1.0986.
    let crossing = (3f64.ln() / 0.1).ceil() * 0.1;
    assert_eq!((r.ended, r.converged), (Ended::OutputStable, false));
    let changed = r.output_changed.unwrap();
    assert!(
        (changed - crossing).abs() < 1e-9,
        "{changed} against {crossing}"
    );
    assert!((r.time - (crossing + 1.5)).abs() < 1e-9, "{}", r.time);
    // The state is the analytic one then: the residual, the last step's change over dt, is
    // 3e^(−t)·(e^dt − 1)/dt.
    let secant = 3.0 * (-r.time).exp() * (0.1f64.exp() - 1.0) / 0.1;
    assert!((r.residual - secant).abs() < 1e-6, "{}", r.residual);
    // A band as wide as the output range: no change counts, and the window runs from 0.
    let mut sim = relaxing_cell();
    let stop = Stop::new(1e-9, 10_000)
        .unwrap()
        .with_output_stable(1.5)
        .unwrap()
        .with_output_band(2.0)
        .unwrap();
    let r = sim.run_until_stable(&stop).unwrap();
    assert_eq!(
        (r.ended, r.output_changed, r.steps),
        (Ended::OutputStable, Some(0.0), 15)
    );
    // A window longer than the run reports when the output last changed.
    let mut sim = relaxing_cell();
    let stop = Stop::new(1e-9, 20)
        .unwrap()
        .with_output_stable(5.0)
        .unwrap();
    match sim.run_until_stable(&stop) {
        Err(RunError::NotSettled { report, .. }) => {
            assert_eq!(report.ended, Ended::StepLimit);
            assert!((report.output_changed.unwrap() - crossing).abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_timed_rule_ends_at_its_time_with_the_analytic_state() {
    let mut sim = relaxing_cell();
    let stop = Stop::new(0.0, 10_000).unwrap().with_time(2.5).unwrap();
    let r = sim.run_until_stable(&stop).unwrap();
    assert_eq!((r.ended, r.steps, r.converged), (Ended::Time, 25, false));
    assert!((r.time - 2.5).abs() < 1e-12);
    let x = sim.state(0).unwrap()[(0, 0)];
    assert!((x - (2.0 - 3.0 * (-2.5f64).exp())).abs() < 1e-6, "{x}");
    // Either rule may come first: a time before the output's window ends the run by time.
    let mut sim = relaxing_cell();
    let stop = Stop::new(0.0, 10_000)
        .unwrap()
        .with_output_stable(10.0)
        .unwrap()
        .with_time(3.0)
        .unwrap();
    assert_eq!(sim.run_until_stable(&stop).unwrap().ended, Ended::Time);
    for bad in [f64::NAN, -1.0, f64::INFINITY] {
        assert!(Stop::new(0.0, 1).unwrap().with_time(bad).is_err());
        assert!(Stop::new(0.0, 1).unwrap().with_output_stable(bad).is_err());
    }
    assert!(Stop::new(0.0, 1).unwrap().with_output_stable(0.0).is_err());
}
