//! The vectorised row kernels against their scalar twins.
//!
//! With the `simd` feature every row kernel runs through [`crate::execution::vectorised`],
//! compiled twice more, for AVX2 and for AVX-512, and chosen at run time. Rust does not
//! contract or reorder floating-point operations, so the wide code must give the scalar
//! code's results bit for bit. These tests run each path three times on one thread (the
//! widest copy, the AVX2 copy, the scalar copy) and compare every value and residual. They
//! run serially: the override is per thread, and the parallel paths are tied to the serial
//! ones by their own tests.

use crate::execution::{LEVEL, Level};
use crate::{
    Boundary, Cell, CloningTemplate, DtCnnRule, Execution, GatedTemplate, Integrator, MaxPlusRule,
    Moore, NetworkBuilder, Offsets, Ordered, Output, Stepper, SumProduct, Synchronous, correlate,
};
use ndarray::Array2;
use proptest::prelude::*;

/// Sets which copy of the kernels runs on this thread until dropped, so that a failing case
/// cannot leave it set for the cases proptest runs next.
struct LevelOverride(Level);

impl LevelOverride {
    fn set(level: Level) -> Self {
        LevelOverride(LEVEL.replace(level))
    }
}

impl Drop for LevelOverride {
    fn drop(&mut self) {
        LEVEL.set(self.0);
    }
}

/// Runs `f` with each compiled copy of the kernels, the widest this CPU has and the AVX2 one
/// (the same copy where AVX2 is the widest), and checks that each gives what the scalar copy
/// gives.
fn twins<R: PartialEq + std::fmt::Debug>(f: impl Fn() -> R) -> Result<(), TestCaseError> {
    let run = |level| {
        let _level = LevelOverride::set(level);
        f()
    };
    let scalar = run(Level::Scalar);
    for level in [Level::Widest, Level::Avx2] {
        prop_assert_eq!(&run(level), &scalar, "the {:?} copy", level);
    }
    Ok(())
}

/// The widest copy the CPU can run is the one taken (AVX-512 where the CPU has pulp's x86-v4
/// set, else AVX2 with FMA), so that the comparisons below compare different compilations
/// (on a CPU with neither, every copy is scalar, and this says so).
#[test]
fn the_widest_copy_is_taken_where_the_cpu_has_it() {
    #[cfg(target_arch = "x86_64")]
    {
        use std::is_x86_feature_detected as has;
        let avx2 = has!("avx2") && has!("fma");
        let avx512 = avx2
            && has!("avx512f")
            && has!("avx512bw")
            && has!("avx512cd")
            && has!("avx512dq")
            && has!("avx512vl");
        let arch = pulp::Arch::new();
        if avx512 {
            assert!(matches!(arch, pulp::Arch::V4(_)), "{arch:?}");
        } else if avx2 {
            assert!(matches!(arch, pulp::Arch::V3(_)), "{arch:?}");
        } else {
            eprintln!("no AVX2 here: the twin tests compare scalar code with itself");
        }
        if !avx512 {
            eprintln!("no AVX-512 here: the widest copy compared is the AVX2 one");
        }
    }
}

/// `steps` steps of `stepper`: the states after each, as bits (an f32 widens to f64
/// exactly), and the residuals.
fn trace<S: Stepper>(mut stepper: S, steps: usize) -> (Vec<Vec<u64>>, Vec<u64>) {
    let mut states = Vec::new();
    let mut residuals = Vec::new();
    for _ in 0..steps {
        residuals.push(stepper.step().to_bits());
        states.push(
            stepper
                .view()
                .iter()
                .map(|v| v.to_f64().to_bits())
                .collect(),
        );
    }
    (states, residuals)
}

fn template(weights: &[f32], offset: usize) -> CloningTemplate<f32> {
    let mut k = offset;
    CloningTemplate::from_fn(Offsets::moore_3x3(), |_| {
        k += 1;
        weights[k % weights.len()]
    })
}

fn lattice() -> impl Strategy<Value = Array2<f32>> {
    (1usize..20, 1usize..90).prop_flat_map(|(r, c)| {
        prop::collection::vec(-2.0f32..2.0, r * c)
            .prop_map(move |v| Array2::from_shape_vec((r, c), v).unwrap_or_default())
    })
}

fn boundary() -> impl Strategy<Value = Boundary<f32>> {
    prop_oneof![
        Just(Boundary::ZeroFlux),
        Just(Boundary::Periodic),
        (-1.0f32..1.0).prop_map(Boundary::Fixed),
    ]
}

fn output() -> impl Strategy<Value = Output> {
    prop_oneof![
        Just(Output::Saturation),
        Just(Output::Identity),
        Just(Output::Abs),
        Just(Output::Sign),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn continuous_and_discrete_steps_match_their_scalar_twins(
        u in lattice(),
        weights in prop::collection::vec(-1.5f32..1.5, 18),
        z in -1.0f32..1.0,
        boundary in boundary(),
        output in output(),
    ) {
        // Periodic axes must be at least as wide as the template.
        prop_assume!(boundary != Boundary::Periodic || u.nrows() >= 3 && u.ncols() >= 3);
        let net = || {
            let mut b = NetworkBuilder::new(u.raw_dim(), Execution::Serial).unwrap();
            let layer = b.layer(u.mapv(|v| 0.5 * v), output, boundary).unwrap();
            b.feedback(layer, layer, &template(&weights, 0)).unwrap();
            b.control(layer, &template(&weights, 9), u.view(), boundary).unwrap();
            b.bias(layer, z).unwrap();
            b.build().unwrap()
        };
        for integrator in [Integrator::Euler, Integrator::Rk4, Integrator::Dopri5] {
            twins(|| (integrator, trace(net().continuous(integrator, 0.05).unwrap(), 4)))?;
        }
        // RK4 runs banded here; its stage-by-stage twin as well.
        twins(|| {
            trace(net().continuous(Integrator::Rk4, 0.05).unwrap().unbanded(), 4)
        })?;
        twins(|| trace(net().discrete(), 4))?;
    }

    #[test]
    fn synchronous_rules_and_correlation_match_their_scalar_twins(
        x in lattice(),
        weights in prop::collection::vec(-1.5f32..1.5, 18),
        boundary in boundary(),
    ) {
        prop_assume!(boundary != Boundary::Periodic || x.nrows() >= 3 && x.ncols() >= 3);
        let a = template(&weights, 0);
        // As bits, so that NaN compares equal to NaN.
        twins(|| {
            correlate::<SumProduct, _, _>(&a, x.view(), boundary, Execution::Serial)
                .unwrap()
                .mapv(f32::to_bits)
        })?;

        let dt = DtCnnRule::new(&a, x.view(), Output::Saturation).unwrap();
        twins(|| {
            trace(Synchronous::new(dt.clone(), x.clone(), boundary, Execution::Serial).unwrap(), 4)
        })?;

        let mut k = 0;
        let gated = GatedTemplate::from_fn(a.clone(), x.raw_dim(), |_, _| {
            k += 1;
            k % 3 != 0
        })
        .unwrap();
        let gain = x.mapv(|v| if v > 1.5 { -1.0 } else { 0.0 });
        let rule = MaxPlusRule::new(&gated, x.raw_dim()).unwrap().with_gain(gain.view()).unwrap();
        twins(|| {
            trace(Synchronous::new(rule.clone(), x.clone(), boundary, Execution::Serial).unwrap(), 4)
        })?;

        // A cloning template takes the register-blocked kernel and its fused finish: gains
        // mostly 1 (some 0 and 0.5), a floor and fixed cells.
        let gain = x.mapv(|v| if v > 1.6 { 0.0 } else if v < -1.6 { 0.5 } else { 1.0 });
        let floor = x.mapv(|v| v - 0.25);
        let fixed = x.mapv(|v| v.abs() < 0.05);
        let rule = MaxPlusRule::new(&a, x.raw_dim()).unwrap()
            .with_gain(gain.view()).unwrap()
            .with_floor(floor.view()).unwrap()
            .with_fixed(fixed.view()).unwrap();
        twins(|| {
            trace(Synchronous::new(rule.clone(), x.clone(), boundary, Execution::Serial).unwrap(), 4)
        })?;
    }

    /// The exact schedule's whole-lattice passes (the first step's keys, the way back from y
    /// to x) are widened too: a solve and a query on robots (u = −1), closed cells, floors and
    /// held cells, with costs and without.
    #[test]
    fn the_exact_solve_and_its_queries_match_their_scalar_twins(
        x in lattice(),
        costs in prop::collection::vec(0.0f32..1.5, 9),
        boundary in boundary(),
        picks in prop::collection::vec(any::<prop::sample::Index>(), 0..6),
    ) {
        prop_assume!(boundary != Boundary::Periodic || x.nrows() >= 3 && x.ncols() >= 3);
        let mut k = 0;
        let a = CloningTemplate::from_fn(Offsets::moore_3x3(), |o| {
            k += 1;
            if o == [0, 0] { 0.0 } else { -costs[k % costs.len()] }
        });
        let gain = x.mapv(|v| if v > 1.5 { -1.0 } else if v < -1.7 { 0.0 } else { 1.0 });
        let floor = x.mapv(|v| if v > 1.2 { 4.0 * v } else { f32::NEG_INFINITY });
        let fixed = x.mapv(|v| v.abs() < 0.05);
        let mut rule = MaxPlusRule::new(&a, x.raw_dim()).unwrap()
            .with_output(Output::Abs)
            .with_gain(gain.view()).unwrap()
            .with_fixed(fixed.view()).unwrap();
        for ((i, j), &v) in floor.indexed_iter() {
            rule.set_floor([i, j], v).unwrap();
        }
        let cells: Vec<(usize, usize)> = picks
            .iter()
            .map(|p| {
                let q = p.index(x.len());
                (q / x.ncols(), q % x.ncols())
            })
            .collect();
        twins(|| {
            let mut exact =
                Ordered::new(rule.clone(), x.clone(), boundary, Execution::Serial).unwrap();
            let queried: Vec<u32> =
                exact.fixed_point_at(&cells).unwrap().iter().map(|v| v.to_bits()).collect();
            (queried, trace(exact, 2))
        })?;
    }

    #[test]
    fn f64_and_three_axis_lattices_match_their_scalar_twins(
        (shape, values) in (1usize..5, 1usize..6, 1usize..40).prop_flat_map(|(p, r, c)| {
            (Just((p, r, c)), prop::collection::vec(-2.0f64..2.0, p * r * c))
        }),
        weights in prop::collection::vec(-1.5f64..1.5, 27),
    ) {
        let x = ndarray::Array3::from_shape_vec(shape, values).unwrap();
        let mut k = 0;
        let a = CloningTemplate::from_fn(Moore(1).offsets(3).unwrap(), |_| {
            k += 1;
            weights[k % weights.len()]
        });
        // Several rows to a slab of the resident halo.
        let rule = MaxPlusRule::new(&a, x.raw_dim()).unwrap();
        twins(|| {
            trace(Synchronous::new(rule.clone(), x.clone(), Boundary::ZeroFlux, Execution::Serial).unwrap(), 3)
        })?;
        twins(|| {
            let mut b = NetworkBuilder::new(x.raw_dim(), Execution::Serial).unwrap();
            let layer = b.layer(x.mapv(|v| 0.5 * v), Output::Saturation, Boundary::ZeroFlux).unwrap();
            b.feedback(layer, layer, &a).unwrap();
            b.control(layer, &a, x.view(), Boundary::ZeroFlux).unwrap();
            b.bias(layer, 0.1).unwrap();
            trace(b.build().unwrap().continuous(Integrator::Rk4, 0.05).unwrap(), 3)
        })?;
    }
}
