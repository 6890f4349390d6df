//! Output functions against their textbook definitions, and the parallel twin of the
//! continuous-time integrator.

use cnn_core::{
    Boundaries, Boundary, ChuaYang, CloningTemplate, Execution, Integrator, Moore, Output, Stepper,
};
use ndarray::Array2;
use proptest::prelude::*;

proptest! {
    #[test]
    fn output_functions_match_their_definitions(x in -10.0f64..10.0, gain in 0.1f64..5.0) {
        prop_assert!((Output::Saturation.apply(x) - 0.5 * ((x + 1.0).abs() - (x - 1.0).abs())).abs() <= 1e-15);
        prop_assert!(Output::Saturation.apply(x).abs() <= 1.0);
        prop_assert_eq!(Output::Identity.apply(x), x);
        prop_assert_eq!(Output::Abs.apply(x), x.abs());
        prop_assert_eq!(Output::Sign.apply(x), if x > 0.0 { 1.0 } else if x < 0.0 { -1.0 } else { 0.0 });
        prop_assert_eq!(Output::Step.apply(x), if x >= 0.0 { 1.0 } else { -1.0 });
        let sigmoid = Output::Sigmoid { gain }.apply(x);
        prop_assert!((sigmoid - (gain * x / 2.0).tanh()).abs() < 1e-12);
        let tanh = Output::Tanh { gain }.apply(x);
        prop_assert!((tanh - (gain * x).tanh()).abs() < 1e-15);
        let xf = x as f32;
        prop_assert!((Output::Saturation.apply(xf) - 0.5 * ((xf + 1.0).abs() - (xf - 1.0).abs())).abs() <= 1e-6);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn parallel_integration_equals_serial_bit_for_bit(
        a in prop::collection::vec(-1.0f64..2.0, 9),
        b in prop::collection::vec(-1.0f64..1.0, 9),
        z in -1.0f64..1.0,
        rows in 1usize..40,
        cols in 3usize..40,
        seed in prop::collection::vec(-1.0f64..1.0, 1600),
        rk4 in any::<bool>(),
        periodic in any::<bool>(),
    ) {
        let template = ChuaYang {
            a: CloningTemplate::new(Moore(1).offsets(2).unwrap(), a).unwrap(),
            b: CloningTemplate::new(Moore(1).offsets(2).unwrap(), b).unwrap(),
            z,
        };
        let u = Array2::from_shape_fn((rows, cols), |(i, j)| seed[i * cols + j]);
        let boundaries = if periodic && rows >= 3 {
            Boundaries::both(Boundary::Periodic)
        } else {
            Boundaries { state: Boundary::ZeroFlux, input: Boundary::Fixed(-1.0) }
        };
        let integrator = if rk4 { Integrator::Rk4 } else { Integrator::Euler };
        let run = |exec| {
            let net = template.network(u.view(), u.clone(), boundaries, Output::Saturation, exec).unwrap();
            let mut sim = net.continuous(integrator, 0.05).unwrap();
            let residuals: Vec<u64> = (0..20).map(|_| sim.step().to_bits()).collect();
            (sim.view().iter().map(|v| v.to_bits()).collect::<Vec<_>>(), residuals)
        };
        prop_assert_eq!(run(Execution::Serial), run(Execution::Parallel));
    }
}
