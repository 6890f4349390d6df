//! Incremental repair of the ordered schedule: after any sequence of edits of u, v and the
//! held cells, the repaired state equals a solve from nothing, bit for bit, and equals the
//! dense synchronous schedule run from the basal state (an oracle that shares no code with
//! the queue).

use cnn_core::{
    Boundary, CloningTemplate, CoreError, Execution, MaxPlusRule, Moore, Ordered, Output, Stepper,
    StepperExt, Stop, Synchronous,
};
use ndarray::{ArrayD, IxDyn};
use proptest::prelude::*;

#[derive(Debug, Clone)]
enum Edit {
    Gain(usize, f64),
    Floor(usize, f64),
    Hold(usize, Option<f64>),
}

#[derive(Debug, Clone)]
struct Case {
    shape: Vec<usize>,
    abs: bool,
    boundary: Boundary<f64>,
    costs: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    batches: Vec<Vec<Edit>>,
}

fn edit(n: usize, abs: bool) -> impl Strategy<Value = Edit> {
    let gains = if abs {
        vec![-1.0, 0.0, 1.0]
    } else {
        vec![0.0, 1.0]
    };
    prop_oneof![
        4 => (0..n, prop::sample::select(gains)).prop_map(|(c, u)| Edit::Gain(c, u)),
        2 => (0..n, prop_oneof![Just(0.0), 0.0f64..40.0, Just(f64::NEG_INFINITY)])
            .prop_map(|(c, v)| Edit::Floor(c, v)),
        1 => (0..n, prop_oneof![Just(None), (0.0f64..40.0).prop_map(Some)])
            .prop_map(|(c, h)| Edit::Hold(c, h)),
    ]
}

fn case() -> impl Strategy<Value = Case> {
    case_with(false)
}

/// A case whose costs are positive, or, with `zero_costs`, sometimes 0 (a link that passes a
/// value on unchanged).
fn case_with(zero_costs: bool) -> impl Strategy<Value = Case> {
    let zero = if zero_costs { 2 } else { 0 };
    (prop::collection::vec(3usize..9, 1..=3), any::<bool>()).prop_flat_map(move |(shape, abs)| {
        let n: usize = shape.iter().product();
        let taps = 3usize.pow(shape.len() as u32);
        (
            Just(shape),
            Just(abs),
            prop_oneof![
                (0.0f64..3.0).prop_map(Boundary::Fixed),
                Just(Boundary::ZeroFlux),
                Just(Boundary::Periodic)
            ],
            prop::collection::vec(
                prop_oneof![5 => 0.2f64..3.0, 1 => Just(1.0), zero => Just(0.0)],
                taps,
            ),
            prop::collection::vec(
                prop::sample::select(if abs {
                    vec![-1.0, 0.0, 1.0, 1.0, 1.0]
                } else {
                    vec![0.0, 1.0, 1.0, 1.0]
                }),
                n,
            ),
            prop::collection::vec(prop_oneof![6 => Just(0.0), 1 => 0.0f64..40.0], n),
            prop::collection::vec(prop::collection::vec(edit(n, abs), 1..6), 1..8),
        )
            .prop_map(|(shape, abs, boundary, costs, u, v, batches)| Case {
                shape,
                abs,
                boundary,
                costs,
                u,
                v,
                batches,
            })
    })
}

fn rule(case: &Case, u: &[f64], v: &[f64], held: &[Option<f64>]) -> MaxPlusRule<f64> {
    let d = IxDyn(&case.shape);
    let ndim = case.shape.len();
    let mut k = 0;
    let a = CloningTemplate::from_fn(Moore(1).offsets(ndim).unwrap(), |o| {
        k += 1;
        if o.iter().all(|&c| c == 0) {
            0.0
        } else {
            -case.costs[k - 1]
        }
    });
    let arr = |x: &[f64]| ArrayD::from_shape_vec(d.clone(), x.to_vec()).unwrap();
    let fixed =
        ArrayD::from_shape_vec(d.clone(), held.iter().map(Option::is_some).collect()).unwrap();
    let output = if case.abs {
        Output::Abs
    } else {
        Output::Identity
    };
    let mut rule = MaxPlusRule::new(&a, d.clone())
        .unwrap()
        .with_output(output)
        .with_gain(arr(u).view())
        .unwrap()
        .with_fixed(fixed.view())
        .unwrap();
    // Cell by cell: `with_floor` takes finite values only, and −∞ is "no floor".
    for (c, &f) in v.iter().enumerate() {
        rule.set_floor(unravel(c, &case.shape), f).unwrap();
    }
    rule
}

/// The coordinates of the C-order position `c` in `shape`.
fn unravel(mut c: usize, shape: &[usize]) -> Vec<usize> {
    let mut at = vec![0; shape.len()];
    for (a, &n) in at.iter_mut().zip(shape).rev() {
        *a = c % n;
        c /= n;
    }
    at
}

/// The basal state: held cells at their values, 0 elsewhere.
fn basal(shape: &[usize], held: &[Option<f64>]) -> ArrayD<f64> {
    ArrayD::from_shape_vec(
        IxDyn(shape),
        held.iter().map(|h| h.unwrap_or(0.0)).collect(),
    )
    .unwrap()
}

/// The inputs as the test keeps them, beside the solver.
struct Inputs {
    u: Vec<f64>,
    v: Vec<f64>,
    held: Vec<Option<f64>>,
}

impl Inputs {
    fn new(case: &Case) -> Self {
        let n = case.u.len();
        Inputs {
            u: case.u.clone(),
            v: case.v.clone(),
            held: vec![None; n],
        }
    }

    /// Applies one edit to the solver and to the kept inputs.
    fn edit(&mut self, field: &mut Ordered<f64, IxDyn>, e: &Edit) {
        let at = |c: usize| IxDyn(&unravel(c, field.state().shape()));
        match *e {
            Edit::Gain(c, g) => {
                field.set_gain(at(c), g).unwrap();
                self.u[c] = g;
            }
            Edit::Floor(c, f) => {
                field.set_floor(at(c), f).unwrap();
                self.v[c] = f;
            }
            Edit::Hold(c, h) => {
                field.set_held(at(c), h).unwrap();
                self.held[c] = h;
            }
        }
    }

    /// A solver of these inputs from the basal state, not yet stepped.
    fn solver(&self, case: &Case) -> Ordered<f64, IxDyn> {
        Ordered::new(
            rule(case, &self.u, &self.v, &self.held),
            basal(&case.shape, &self.held),
            case.boundary,
            Execution::Serial,
        )
        .unwrap()
    }

    /// The fixed point from nothing.
    fn fresh(&self, case: &Case) -> Ordered<f64, IxDyn> {
        let mut fresh = self.solver(case);
        fresh.step();
        fresh
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn repairs_equal_solves_from_nothing(case in case()) {
        let n: usize = case.shape.iter().product();
        let mut inputs = Inputs::new(&case);
        let mut field = inputs.solver(&case);
        prop_assert!(field.repair().from_scratch);
        for batch in &case.batches {
            for e in batch {
                inputs.edit(&mut field, e);
            }
            let report = field.repair();
            // Only a change that reaches more than an eighth of the lattice (plus 64 cells)
            // is solved from scratch instead.
            prop_assert!(!report.from_scratch || n > 64, "{:?}", report);
            let fresh = inputs.fresh(&case);
            let mut dense = Synchronous::new(
                rule(&case, &inputs.u, &inputs.v, &inputs.held),
                basal(&case.shape, &inputs.held),
                case.boundary,
                Execution::Serial,
            )
            .unwrap();
            dense.run_until_stable(&Stop::new(0.0, 10_000).unwrap()).unwrap();
            for (q, ((a, b), c)) in field
                .state()
                .iter()
                .zip(fresh.state().iter())
                .zip(dense.state().iter())
                .enumerate()
            {
                prop_assert_eq!(a.to_bits(), b.to_bits(), "cell {}: repaired {} fresh {}", q, a, b);
                prop_assert_eq!(a.to_bits(), c.to_bits(), "cell {}: repaired {} dense {}", q, a, c);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    /// Edits through the cell editors, then a whole solve from a reset state (the way the
    /// planner's goal fields are solved), equal a solver built afresh from the same inputs:
    /// the editors keep the solver's record of which cells accept propagation.
    #[test]
    fn edits_then_a_full_solve_equal_a_fresh_solver(case in case()) {
        let mut inputs = Inputs::new(&case);
        let mut field = inputs.solver(&case);
        field.step();
        for batch in &case.batches {
            for e in batch {
                inputs.edit(&mut field, e);
            }
            field.reset(basal(&case.shape, &inputs.held).view()).unwrap();
            field.step();
            let fresh = inputs.fresh(&case);
            for (q, (a, b)) in field.state().iter().zip(fresh.state().iter()).enumerate() {
                prop_assert_eq!(a.to_bits(), b.to_bits(), "cell {}: {} against {}", q, a, b);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    /// Bounded solves, repairs and their mix: the cells asked for, and the cells whose value
    /// reaches the level, hold their final values, every other cell a lower bound below the
    /// level, and a repair afterwards is exact again.
    #[test]
    fn bounded_solves_settle_what_they_are_asked_for(
        case in case_with(true),
        picks in prop::collection::vec(prop::collection::vec(any::<prop::sample::Index>(), 0..6), 8),
        levels in prop::collection::vec(
            prop_oneof![2 => Just(f64::INFINITY), 1 => Just(f64::NEG_INFINITY), 3 => 0.0f64..45.0],
            8,
        ),
    ) {
        let n: usize = case.shape.iter().product();
        let mut inputs = Inputs::new(&case);
        let mut field = inputs.solver(&case);
        for (k, batch) in case.batches.iter().enumerate() {
            for e in batch {
                inputs.edit(&mut field, e);
            }
            let mut fresh = inputs.fresh(&case);
            let settle: Vec<usize> = picks[k % picks.len()].iter().map(|i| i.index(n)).collect();
            if k % 3 == 2 {
                field.repair();
                prop_assert_eq!(field.state(), fresh.state());
                continue;
            }
            let shape = field.state().shape().to_vec();
            let settle_at: Vec<IxDyn> = settle.iter().map(|&q| IxDyn(&unravel(q, &shape))).collect();
            let level = levels[k % levels.len()];
            if level == f64::INFINITY {
                field.repair_until(&settle_at, f64::INFINITY).unwrap();
            } else {
                field.repair_until(&settle_at, level).unwrap();
            }
            for (q, (a, b)) in field.state().iter().zip(fresh.state().iter()).enumerate() {
                if b.abs() >= level || a.abs() >= level {
                    prop_assert!(a == b, "cell {} at or above level {}: {} vs {}", q, level, a, b);
                } else if settle.contains(&q) {
                    // Equal values (a robot's unreached cell may read 0 where a full solve
                    // writes −0).
                    prop_assert!(a == b, "settled cell {}: {} vs {}", q, a, b);
                } else {
                    prop_assert!(a.abs() <= b.abs(), "cell {}: {} above the fixed point {}", q, a, b);
                }
            }
            // An open cell's own value comes from neighbours with larger values, all settled
            // before it, and a held cell's is its held value: the readout there is exact too.
            let (u, held) = (&inputs.u, &inputs.held);
            for &q in settle.iter().filter(|&&q| u[q] != 0.0 || held[q].is_some()) {
                let at = IxDyn(&unravel(q, &shape));
                prop_assert_eq!(field.open_value(at.clone()).unwrap(), fresh.open_value(at).unwrap(), "open value at {}", q);
            }
        }
        field.repair();
        let fresh = inputs.fresh(&case);
        prop_assert_eq!(field.state(), fresh.state());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Queries between edits, repairs, bounded solves and steps: each answers what the dense
    /// synchronous schedule reaches from the same state, bit for bit, and changes nothing,
    /// so that what follows it (an incremental repair of the edits pending, a bounded solve
    /// that resets only the cells the last one wrote) is as exact as without it. Zero-cost
    /// links are in half the cases: they can raise a cell again from its own bucket.
    #[test]
    fn queries_answer_what_a_step_would_and_change_nothing(
        case in any::<bool>().prop_flat_map(case_with),
        actions in prop::collection::vec(0u8..4, 8),
        picks in prop::collection::vec(prop::collection::vec(any::<prop::sample::Index>(), 0..6), 8),
    ) {
        let n: usize = case.shape.iter().product();
        let at = |q: usize| IxDyn(&unravel(q, &case.shape));
        let mut inputs = Inputs::new(&case);
        let mut field = inputs.solver(&case);
        for (k, batch) in case.batches.iter().enumerate() {
            // What comes before the query (after the last one): nothing, a repair, a bounded
            // solve or a step; then this batch's edits, pending.
            match actions[k % actions.len()] {
                1 => {
                    field.repair();
                    let fresh = inputs.fresh(&case);
                    prop_assert_eq!(field.state(), fresh.state());
                }
                2 => {
                    let q = at(k % n);
                    field.repair_until(std::slice::from_ref(&q), f64::INFINITY).unwrap();
                    let fresh = inputs.fresh(&case);
                    prop_assert!(field.state()[&q] == fresh.state()[&q], "settled cell {:?}", q);
                }
                3 => {
                    field.step();
                }
                _ => {}
            }
            for e in batch {
                inputs.edit(&mut field, e);
            }
            let before = field.state().to_owned();
            let mut dense = Synchronous::new(
                field.rule().clone(),
                before.clone(),
                case.boundary,
                Execution::Serial,
            )
            .unwrap();
            dense.run_until_stable(&Stop::new(0.0, 10_000).unwrap()).unwrap();
            let cells: Vec<IxDyn> = picks[k % picks.len()].iter().map(|i| at(i.index(n))).collect();
            let values = field.fixed_point_at(&cells).unwrap();
            prop_assert_eq!(values.len(), cells.len());
            for (x, i) in values.iter().zip(&cells) {
                let want = dense.state()[i];
                prop_assert_eq!(
                    x.to_bits(), want.to_bits(), "cell {:?}: query {} dense {}", i, x, want
                );
            }
            for (q, (a, b)) in field.state().iter().zip(before.iter()).enumerate() {
                prop_assert_eq!(
                    a.to_bits(), b.to_bits(), "cell {}: the query changed {} to {}", q, b, a
                );
            }
        }
        field.repair();
        let fresh = inputs.fresh(&case);
        prop_assert_eq!(field.state(), fresh.state());
    }
}

/// A cell asked for that nothing can raise, far below the top (10¹² buckets of the ring
/// away): the query and the bounded solve go straight to its bucket instead of lapping the
/// ring to it.
#[test]
fn a_cell_far_below_the_rest_is_reached_without_lapping_the_ring() {
    let a = CloningTemplate::from_fn(Moore(1).offsets(1).unwrap(), |o| {
        if o[0] == 0 { 0.0 } else { -0.001 }
    });
    let gain = ndarray::Array1::from(vec![1.0, 0.0, 1.0]);
    let floor = ndarray::Array1::from(vec![1e9, 0.0, 5.0]);
    let rule = MaxPlusRule::new(&a, ndarray::Ix1(3))
        .unwrap()
        .with_gain(gain.view())
        .unwrap()
        .with_floor(floor.view())
        .unwrap();
    let mut field = Ordered::new(
        rule,
        ndarray::Array1::zeros(3),
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap();
    assert_eq!(field.fixed_point_at(&[2]).unwrap(), vec![5.0]);
    assert_eq!(field.fixed_point_at(&[2, 0]).unwrap(), vec![5.0, 1e9]);
    field.repair_until(&[2], f64::INFINITY).unwrap();
    assert_eq!(field.state()[2], 5.0);
}

/// A line of `n` cells with unit costs and cell 0 held at 10, and its initial state.
fn held_line(n: usize) -> (Ordered<f64, ndarray::Ix1>, ndarray::Array1<f64>) {
    let a = CloningTemplate::from_fn(Moore(1).offsets(1).unwrap(), |o| {
        if o[0] == 0 { 0.0 } else { -1.0 }
    });
    let mut held = ndarray::Array1::from_elem(n, false);
    held[0] = true;
    let rule = MaxPlusRule::new(&a, ndarray::Ix1(n))
        .unwrap()
        .with_fixed(held.view())
        .unwrap();
    let mut x0 = ndarray::Array1::zeros(n);
    x0[0] = 10.0;
    let field = Ordered::new(rule, x0.clone(), Boundary::Fixed(0.0), Execution::Serial).unwrap();
    (field, x0)
}

/// A query names the first index outside the lattice and changes nothing.
#[test]
fn a_query_outside_the_lattice_is_refused() {
    let (mut field, x0) = held_line(5);
    assert!(matches!(
        field.fixed_point_at(&[3, 5, 7]),
        Err(CoreError::OutOfBounds { cell, .. }) if cell == vec![5]
    ));
    assert_eq!(field.state(), x0);
    assert_eq!(
        field.fixed_point_at(&[4, 0, 4]).unwrap(),
        vec![6.0, 10.0, 6.0]
    );
    assert_eq!(field.fixed_point_at(&[]).unwrap(), Vec::<f64>::new());
    assert_eq!(field.state(), x0);
    assert_eq!(field.steps(), 0, "a query is not a step");
}

#[test]
fn a_robot_that_moves_costs_a_few_cells() {
    // Eq. 10 on a 200 × 200 open lattice: a −1 gain moving about flips signs only.
    let (rows, cols) = (200, 200);
    let a = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        -((o[0] * o[0] + o[1] * o[1]) as f64).sqrt()
    });
    let mut v = ndarray::Array2::<f64>::zeros((rows, cols));
    v[(100, 100)] = 1e4;
    let rule = MaxPlusRule::new(&a, ndarray::Ix2(rows, cols))
        .unwrap()
        .with_output(Output::Abs)
        .with_gain(ndarray::Array2::<f64>::ones((rows, cols)).view())
        .unwrap()
        .with_floor(v.view())
        .unwrap();
    let mut field = Ordered::new(
        rule,
        ndarray::Array2::zeros((rows, cols)),
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap();
    assert!(field.repair().from_scratch);
    let before: Vec<f64> = field.state().iter().map(|x| x.abs()).collect();
    let mut at = (5, 5);
    field.set_gain(at, -1.0).unwrap();
    for _ in 0..50 {
        field.set_gain(at, 1.0).unwrap();
        at = (at.0 + 1, at.1 + 1);
        field.set_gain(at, -1.0).unwrap();
        let r = field.repair();
        assert!(!r.from_scratch);
        assert_eq!((r.edited, r.reset, r.expanded), (2, 0, 0), "{r:?}");
    }
    let after: Vec<f64> = field.state().iter().map(|x| x.abs()).collect();
    assert_eq!(before, after);
    assert!(field.state().iter().filter(|&&x| x < 0.0).count() == 1);
    assert_eq!(field.open_value(at).unwrap(), before[at.0 * cols + at.1]);
    assert!(matches!(
        field.open_value((rows, 0)),
        Err(CoreError::OutOfBounds { cell, .. }) if cell == vec![rows, 0]
    ));
    assert!(matches!(
        field.repair_until(&[(0, 0), (0, cols)], f64::INFINITY),
        Err(CoreError::OutOfBounds { cell, .. }) if cell == vec![0, cols]
    ));
    assert!(matches!(
        field.repair_until(&[], f64::NAN),
        Err(CoreError::InvalidTolerance { what: "level", value, .. }) if value.is_nan()
    ));
    assert_eq!(
        before,
        field.state().iter().map(|x| x.abs()).collect::<Vec<_>>()
    );
}

#[test]
fn edits_are_checked() {
    let a = CloningTemplate::from_fn(Moore(1).offsets(1).unwrap(), |o| {
        if o[0] == 0 { 0.0 } else { -1.0 }
    });
    let rule = MaxPlusRule::new(&a, ndarray::Ix1(4)).unwrap();
    let mut field = Ordered::new(
        rule,
        ndarray::Array1::zeros(4),
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap();
    assert!(matches!(
        field.set_gain(4, 1.0),
        Err(CoreError::OutOfBounds { .. })
    ));
    // −1 needs the abs output.
    assert!(matches!(
        field.set_gain(0, -1.0),
        Err(CoreError::NotMonotone { .. })
    ));
    assert!(matches!(
        field.set_gain(0, 0.5),
        Err(CoreError::NotMonotone { .. })
    ));
    assert!(matches!(
        field.set_gain(0, f64::NAN),
        Err(CoreError::NotMonotone { .. })
    ));
    for bad in [f64::NAN, f64::INFINITY] {
        assert!(matches!(
            field.set_floor(1, bad),
            Err(CoreError::NonFiniteValue { .. })
        ));
        assert!(matches!(
            field.set_held(1, Some(bad)),
            Err(CoreError::NonFiniteValue { .. })
        ));
    }
    field.set_floor(1, f64::NEG_INFINITY).unwrap();
    field.set_held(0, Some(10.0)).unwrap();
    field.repair();
    assert_eq!(field.state().to_vec(), vec![10.0, 9.0, 8.0, 7.0]);
    assert!(field.is_repaired());
}

/// An edit through `rule_mut` after a solve is seen by the next one: the solver rebuilds
/// what it knows of which cells accept propagation.
#[test]
fn an_edit_through_rule_mut_is_seen_by_the_next_solve() {
    let (mut field, x0) = held_line(6);
    field.step();
    assert_eq!(field.state().to_vec(), vec![10.0, 9.0, 8.0, 7.0, 6.0, 5.0]);
    // Close cell 3: nothing beyond it is reached any more.
    field.rule_mut().set_gain([3], 0.0).unwrap();
    field.reset(x0.view()).unwrap();
    field.step();
    assert_eq!(field.state().to_vec(), vec![10.0, 9.0, 8.0, 0.0, 0.0, 0.0]);
}

/// `reset` from a view that is not in C order (a transposed one) reads it by index.
#[test]
fn reset_reads_a_transposed_view_by_index() {
    let a = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        if o == [0, 0] { 0.0 } else { -1.0 }
    });
    let rule = MaxPlusRule::new(&a, ndarray::Ix2(3, 3)).unwrap();
    let mut field = Ordered::new(
        rule,
        ndarray::Array2::zeros((3, 3)),
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap();
    let x = ndarray::Array2::from_shape_fn((3, 3), |(i, j)| (3 * i + j) as f64);
    field.reset(x.t()).unwrap();
    assert_eq!(field.state(), x.t());
    let mut bad = x.clone();
    bad[(2, 1)] = f64::NAN;
    assert!(matches!(
        field.reset(bad.t()),
        Err(CoreError::NonFiniteValue { cell, .. }) if cell == vec![1, 2]
    ));
    assert_eq!(field.state(), x.t(), "a refused state changes nothing");
}
