//! The four property tests a user writes to verify convergence, with the kit of the `cnn`
//! facade (`features = ["proptest"]`): each fits in a few lines.

use cnn::planning::strategy::map_with_free_cells;
use cnn::planning::{Diagonals, Diffusion};
use cnn::strategy::{binary_grid, boundary, free_mask, symmetric_template};
use cnn::templates::strategy::life_like;
use cnn::templates::{CellSize, DistanceTemplate, Metric};
use cnn::verify::{binary_outputs, check_binary};
use cnn::{
    ActiveSet, Boundaries, Boundary, ChuaYang, CloningTemplate, Execution, Integrator, MaxPlusRule,
    Moore, Ordered, Output, StepperExt, Stop, Synchronous,
};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Chua–Yang: a symmetric A with a00 > 1 settles to a binary output; the energy never rises.
    #[test]
    fn chua_yang_theorem(a in symmetric_template(2, 1..=2, -0.5..=0.5, 1.2..=3.0), u in binary_grid(5..10, 5..10)) {
        let template = ChuaYang { a, b: CloningTemplate::centre(2, 1.0)?, z: 0.0 };
        let net = template.network(u.view(), u.clone() * 0.5, Boundaries::both(Boundary::Periodic),
                                   Output::Saturation, Execution::Parallel)?;
        let mut watch = binary_outputs(&net, 0)?.watch(1e-9);
        let mut sim = net.continuous(Integrator::Rk4, 0.1)?;
        sim.run_observed(&Stop::new(1e-7, 100_000)?, |s, _| watch.observe(s))?;
        watch.finish()?;
        check_binary(sim.output(0).unwrap().view(), 1e-6)?;
    }

    /// The planner's field holds G minus the shortest-path length (king moves, unit cost).
    #[test]
    fn the_field_equals_dijkstra((map, cells) in map_with_free_cells(2..20, 2..20, 0.3, 1)) {
        let unit = DistanceTemplate::new(Moore(1), Metric::Chebyshev, CellSize::UNIT)?;
        let field = Diffusion::new(&map, unit, Diagonals::All)?.solve_goal(cells[0])?;
        let next = |&(i, j): &(usize, usize)| (0..9).map(move |k| ((i + k / 3).wrapping_sub(1), (j + k % 3).wrapping_sub(1)))
            .filter(|&c| map.contains(c) && map.is_free(c)).map(|c| (c, 1u32)).collect::<Vec<_>>();
        let dist = pathfinding::prelude::dijkstra_all(&cells[0], next);
        for (c, _) in map.free().indexed_iter().filter(|&(c, &f)| f && c != cells[0]) {
            prop_assert_eq!(field.path_length(c), dist.get(&c).map(|&(_, d)| f64::from(d)), "cell {:?}", c);
        }
    }

    /// Life-like automata are deterministic: serial, parallel and active-set runs agree.
    #[test]
    fn life_is_deterministic(rule in life_like(), soup in free_mask(3..32, 3..32, 0.5)) {
        let soup = soup.mapv(u8::from);
        let run = |exec| -> Result<_, cnn::RunError> {
            let mut sim = Synchronous::new(&rule, soup.clone(), Boundary::Periodic, exec)?;
            sim.run_for(30, |_, _| {})?;
            Ok(sim.state().to_owned())
        };
        let mut active = ActiveSet::new(&rule, soup.clone(), Boundary::Periodic)?;
        active.run_for(30, |_, _| {})?;
        let serial = run(Execution::Serial)?;
        prop_assert_eq!(&serial, &run(Execution::Parallel)?);
        prop_assert_eq!(active.state(), serial.view());
    }

    /// The dense, active-set and ordered schedules reach the same (max, +) fixed point.
    #[test]
    fn schedules_agree(free in free_mask(3..24, 3..24, 0.25), w in prop::collection::vec(-3.0..-0.1f64, 9), b in boundary(-5.0..=0.0)) {
        let a = CloningTemplate::new(Moore(1).offsets(2)?, w.iter().enumerate().map(|(k, &w)| if k == 4 { 0.0 } else { w }).collect())?;
        let x0 = cnn::ndarray::Array2::from_shape_fn(free.raw_dim(), |c| if c == (1, 1) { 50.0 } else { 0.0 });
        let rule = MaxPlusRule::new(&a, free.raw_dim())?.with_gain(free.mapv(f64::from).view())?.with_fixed(x0.mapv(|v| v > 0.0).view())?;
        let stop = Stop::new(0.0, 10_000)?;
        let mut dense = Synchronous::new(rule.clone(), x0.clone(), b, Execution::Parallel)?;
        let mut active = ActiveSet::new(rule.clone(), x0.clone(), b)?;
        let mut ordered = Ordered::new(rule, x0, b, Execution::Serial)?;
        dense.run_until_stable(&stop)?;
        active.run_until_stable(&stop)?;
        ordered.run_until_stable(&stop)?;
        prop_assert_eq!(dense.state(), active.state());
        prop_assert_eq!(dense.state(), ordered.state());
    }
}
