//! Every float a user can hand the framework, fed NaN, +∞ and −∞ from outside: each is
//! refused with an error whose message names the argument, and nothing runs on it.

use cnn::ndarray::{Array2, arr2};
use cnn::planning::{
    AsciiMap, CommonGoal, Diagonals, Diffusion, Formation, InFormation, SimConfig, Simulator,
};
use cnn::templates::{CellSize, DistanceTemplate, Metric, Recipe, RunOptions};
use cnn::{
    Boundary, CloningTemplate, Execution, Integrator, MaxPlusRule, Moore, NetworkBuilder, Ordered,
    Output, Stop, Synchronous,
};

const BAD: [f64; 3] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

/// The error's message names `name`.
#[track_caller]
fn named<T: std::fmt::Debug, E: std::fmt::Display>(result: Result<T, E>, name: &str) {
    match result {
        Ok(v) => panic!("{name}: accepted, gave {v:?}"),
        Err(e) => assert!(
            e.to_string().contains(name),
            "{name}: the message is {e:?}",
            e = e.to_string()
        ),
    }
}

/// A builder with one 3 × 3 layer of zeros, and that layer's index.
fn builder() -> (NetworkBuilder<f64, cnn::ndarray::Ix2>, usize) {
    let mut b = NetworkBuilder::new(cnn::ndarray::Ix2(3, 3), Execution::Serial).unwrap();
    let l = b
        .layer(
            Array2::zeros((3, 3)),
            Output::Saturation,
            Boundary::Fixed(0.0),
        )
        .unwrap();
    (b, l)
}

fn network() -> cnn::Network<f64, cnn::ndarray::Ix2> {
    let (mut b, l) = builder();
    b.bias(l, 0.5).unwrap();
    b.build().unwrap()
}

#[test]
fn engine_settings() {
    for bad in BAD {
        named(Stop::new(bad, 10), "tolerance");
        named(network().continuous(Integrator::Rk4, bad), "dt");
        named(
            network()
                .continuous(Integrator::Dopri5, 0.1)
                .unwrap()
                .with_tolerance(bad),
            "integration tolerance",
        );
        named(
            network()
                .continuous(Integrator::Dopri5, 0.1)
                .unwrap()
                .with_max_step(bad),
            "max_step",
        );
        named(
            network()
                .continuous(Integrator::Rk4, 0.1)
                .unwrap()
                .advance_to(bad),
            "t_end",
        );
        let mut b = NetworkBuilder::new(cnn::ndarray::Ix2(3, 3), Execution::Serial).unwrap();
        named(
            b.layer(
                Array2::zeros((3, 3)),
                Output::Tanh { gain: bad },
                Boundary::Fixed(0.0),
            ),
            "output gain",
        );
        named(
            b.layer(
                Array2::zeros((3, 3)),
                Output::Sigmoid { gain: bad },
                Boundary::Fixed(0.0),
            ),
            "output gain",
        );
        named(
            b.layer(
                Array2::from_elem((3, 3), bad),
                Output::Saturation,
                Boundary::Fixed(0.0),
            ),
            "initial state",
        );
        let l = b
            .layer(
                Array2::zeros((3, 3)),
                Output::Saturation,
                Boundary::Fixed(0.0),
            )
            .unwrap();
        named(b.bias(l, bad).map(|_| ()), "bias z");
        named(
            b.bias_map(l, Array2::from_elem((3, 3), bad).view())
                .map(|_| ()),
            "bias map",
        );
        if bad == f64::NEG_INFINITY {
            // −∞ is the (max, +) "no link": a (+, ×) network refuses it when it compiles.
            let t = CloningTemplate::from_dense(arr2(&[[bad]]).view()).unwrap();
            named(b.feedback(l, l, &t).map(|_| ()), "weight");
        } else {
            named(CloningTemplate::from_dense(arr2(&[[bad]]).view()), "weight");
            // −∞ is also "nothing outside" for a (max, +) schedule.
            named(
                b.layer(
                    Array2::zeros((3, 3)),
                    Output::Saturation,
                    Boundary::Fixed(bad),
                ),
                "fixed boundary value",
            );
            let t = CloningTemplate::new(Moore(1).offsets(2).unwrap(), vec![bad; 9]).unwrap();
            named(MaxPlusRule::new(&t, cnn::ndarray::Ix2(3, 3)), "weight");
        }
        let a = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
            if o == [0, 0] { 0.0 } else { -1.0 }
        });
        let rule = MaxPlusRule::new(&a, cnn::ndarray::Ix2(3, 3)).unwrap();
        named(
            rule.clone()
                .with_gain(Array2::from_elem((3, 3), bad).view()),
            "gain u",
        );
        named(
            rule.clone()
                .with_floor(Array2::from_elem((3, 3), bad).view()),
            "floor v",
        );
        let mut s = Synchronous::new(
            rule.clone(),
            Array2::zeros((3, 3)),
            Boundary::Fixed(0.0),
            Execution::Serial,
        )
        .unwrap();
        named(s.set_cell((1, 1), bad), "cell value");
        named(
            Synchronous::new(
                rule.clone(),
                Array2::from_elem((3, 3), bad),
                Boundary::Fixed(0.0),
                Execution::Serial,
            ),
            "initial state",
        );
        let mut o = Ordered::new(
            rule,
            Array2::zeros((3, 3)),
            Boundary::Fixed(0.0),
            Execution::Serial,
        )
        .unwrap();
        named(o.set_cell((1, 1), bad), "cell value");
        named(o.set_gain((1, 1), bad), "gain");
        if bad != f64::NEG_INFINITY {
            named(o.set_floor((1, 1), bad), "floor"); // −∞ is "no floor"
        }
        named(o.set_held((1, 1), Some(bad)), "held");
    }
}

#[test]
fn template_and_image_settings() {
    for bad in BAD {
        named(CellSize::new(bad, 1.0), "cell");
        named(CellSize::new(1.0, bad), "cell");
        named(Recipe::threshold(bad), "threshold");
        let image = Array2::from_elem((4, 4), -1.0);
        let edge = Recipe::lookup("EDGE").unwrap();
        named(
            edge.run_with(image.view(), None, &RunOptions::default().with_dt(bad)),
            "dt",
        );
        named(
            edge.run_with(
                image.view(),
                None,
                &RunOptions::default().with_tolerance(bad),
            ),
            "tolerance",
        );
        named(
            edge.run(Array2::from_elem((4, 4), bad).view(), None),
            "input u",
        );
    }
}

#[test]
fn planning_settings() {
    let world = AsciiMap::parse("0....\n.....\n1...G\n").unwrap();
    let goal = world.goal.unwrap();
    let unit = DistanceTemplate::new(Moore(1), Metric::Euclidean, CellSize::UNIT).unwrap();
    for bad in BAD {
        named(
            Diffusion::new(&world.map, unit.clone(), Diagonals::All)
                .unwrap()
                .with_g(bad),
            "G",
        );
        named(
            Simulator::new(
                &world.map,
                &world.robots,
                InFormation::new(goal, Formation::Chain, bad),
                SimConfig::default(),
            ),
            "epsilon",
        );
    }
    let _ = CommonGoal::new(goal);
}

/// The nonlinear and delayed terms, and programs of several layers.
#[test]
fn nonlinear_delayed_and_layered_settings() {
    use cnn::templates::{Layer, Program};
    use cnn::{Argument, Interaction, Interpolation, Operand, Piecewise};
    for bad in BAD {
        for kind in [Interpolation::Linear, Interpolation::Step] {
            named(
                Piecewise::<f64>::new(kind, &[(0.0, 1.0), (bad, 2.0)]),
                "point 1",
            );
            named(Piecewise::<f64>::new(kind, &[(bad, 0.0)]), "point 0");
            named(Piecewise::<f64>::new(kind, &[(0.0, bad)]), "point 0");
        }
        let (mut b, l) = builder();
        named(
            b.delayed_feedback(l, l, &CloningTemplate::centre(2, 1.0).unwrap(), bad),
            "delay",
        );
        let mut image = Array2::zeros((3, 3));
        image[(2, 1)] = bad;
        named(b.input(image.view(), Boundary::Fixed(0.0)), "[2, 1]");
        named(
            b.input(Array2::zeros((3, 3)).view(), Boundary::Fixed(bad)),
            "fixed boundary",
        );
        // A program's layer bias, and its run options.
        let layer = |z: f64| {
            let mut l = Layer::default();
            l.z = z;
            l.interactions.push(Interaction::new(
                Argument::difference(Operand::Output(0)),
                [(vec![0, 1], Piecewise::constant(0.5))],
            ));
            l
        };
        let u = Array2::zeros((4, 4));
        let program = Program::from_layers(vec![layer(bad)]).unwrap();
        named(
            program.run(u.view(), None, &RunOptions::default()),
            "bias z",
        );
        let program = Program::from_layers(vec![layer(0.0)]).unwrap();
        named(
            program.run(u.view(), None, &RunOptions::default().with_dt(bad)),
            "dt",
        );
        named(
            program.run(u.view(), None, &RunOptions::default().with_tolerance(bad)),
            "tolerance",
        );
        named(
            program.run_to(u.view(), None, &RunOptions::default(), bad),
            "time t",
        );
    }
}
