//! Any template with a recipe's conveniences, against morphology: a radius-r dilation built
//! by hand as (A, B, z) is the binary dilation by a (2r+1)² square.

use cnn_core::{Boundaries, Boundary, ChuaYang, CloningTemplate, Ended, Moore};
use cnn_templates::{Initial, PixelMode, Program, Recipe, RunOptions, TemplateError, read_png};
use ndarray::Array2;
use proptest::prelude::*;

fn dilation(r: usize) -> Program {
    let taps = (2 * r + 1).pow(2) as f64;
    Program::new(ChuaYang {
        a: CloningTemplate::centre(2, 1.0).unwrap(),
        b: CloningTemplate::from_fn(Moore(r).offsets(2).unwrap(), |_| 1.0),
        z: taps - 1.0,
    })
    .with_name(format!("DILATION{r}"))
    .with_initial(Initial::Constant(0.0))
    .with_boundaries(Boundaries {
        state: Boundary::Fixed(0.0),
        input: Boundary::Fixed(-1.0),
    })
}

/// Black where a black pixel lies within Chebyshev distance r: the morphological dilation.
fn dilate(image: &Array2<f64>, r: usize) -> Array2<f64> {
    let (h, w) = image.dim();
    Array2::from_shape_fn((h, w), |(i, j)| {
        let rows = i.saturating_sub(r)..(i + r + 1).min(h);
        let hit = rows
            .into_iter()
            .any(|p| (j.saturating_sub(r)..(j + r + 1).min(w)).any(|q| image[(p, q)] > 0.0));
        if hit { 1.0 } else { -1.0 }
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn a_hand_made_dilation_of_any_radius_is_morphological_dilation(
        r in 1usize..=3,
        image in cnn_core::strategy::binary_grid(4..20, 4..20),
    ) {
        let program = dilation(r);
        prop_assert_eq!(program.radius(), r);
        let out = program.run(image.view(), None, &RunOptions::default()).unwrap();
        prop_assert_eq!(out.report.ended, Ended::Tolerance);
        prop_assert_eq!(out.output.mapv(|y| if y > 0.0 { 1.0 } else { -1.0 }), dilate(&image, r));
    }
}

#[test]
fn the_step_limit_follows_the_radius_and_the_options() {
    let options = RunOptions::default();
    // (200 + 40·(10 + 10)/r) / 0.1
    assert_eq!(dilation(1).step_limit(10, 10, &options), 10_000);
    assert_eq!(dilation(2).step_limit(10, 10, &options), 6_000);
    assert_eq!(dilation(2).discrete(true).step_limit(10, 10, &options), 600);
    let fixed = options.with_max_steps(7);
    assert_eq!(dilation(3).step_limit(10, 10, &fixed), 7);
    // A limit that is reached is an error carrying the report, not an outcome.
    let image = Array2::from_elem((8, 8), -1.0);
    match dilation(1)
        .with_name("DILATION")
        .run(image.view(), None, &fixed)
    {
        Err(e @ TemplateError::NotSettled { .. }) => {
            let text = e.to_string();
            assert!(
                text.starts_with("DILATION did not settle within 7 steps"),
                "{text}"
            );
            assert!(text.contains("apply --time T"), "{text}");
            let TemplateError::NotSettled { report, .. } = e else {
                unreachable!()
            };
            assert_eq!((report.steps, report.ended), (7, Ended::StepLimit));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_recipe_is_a_program() {
    let mut image = Array2::from_elem((9, 9), -1.0);
    image.slice_mut(ndarray::s![2..6, 3..7]).fill(1.0);
    for name in ["EDGE", "CORNER", "HOLE", "SHADOW"] {
        let recipe = Recipe::lookup(name).unwrap();
        let by_recipe = recipe.run(image.view(), None).unwrap();
        let program = recipe.program().unwrap();
        assert_eq!(program.name(), name);
        let by_program = program
            .run(image.view(), None, &RunOptions::default())
            .unwrap();
        assert_eq!(by_recipe, by_program, "{name}");
    }
    let logand = Recipe::lookup("LOGAND").unwrap().program().unwrap();
    let e = logand
        .run(image.view(), None, &RunOptions::default())
        .unwrap_err();
    assert!(e.to_string().contains("LOGAND"), "{e}");
}

#[test]
fn the_outcome_writes_a_thresholded_png() {
    let mut image = Array2::from_elem((12, 10), -1.0);
    image[(5, 4)] = 1.0;
    let out = dilation(2)
        .run(image.view(), None, &RunOptions::default())
        .unwrap();
    let dir = cnn_testkit::Scratch::new("program");
    let path = dir.join("dilated.png");
    out.write_png(&path, PixelMode::Threshold).unwrap();
    let back = read_png(&path).unwrap();
    assert_eq!(back, dilate(&image, 2));
}

/// The outputs above 0, packed here 64 to a word, the first cell in the lowest bit.
fn black_bits(outputs: &ndarray::ArrayD<f64>) -> Vec<u64> {
    let cells: Vec<f64> = outputs.iter().copied().collect();
    cells
        .chunks(64)
        .map(|c| c.iter().rev().fold(0, |w, &y| w << 1 | u64::from(y > 0.0)))
        .collect()
}

/// Under every schedule HOLE and EDGE run with, the outputs an observer is shown are the
/// saturation of the states it is shown, step after step (the wavefront copies them from its
/// halo), and its bits of the black pixels are those of the outputs.
#[test]
fn an_observer_sees_the_outputs_of_the_states() {
    use cnn_templates::Schedule;
    let edge = Recipe::lookup("EDGE").unwrap().program().unwrap();
    let noisy = Array2::from_shape_fn(
        (13, 70),
        |(i, j)| if (i * j + i) % 7 < 3 { 1.0 } else { -1.0 },
    );
    let hole = Recipe::lookup("HOLE").unwrap().program().unwrap();
    let image = Array2::from_shape_fn((12, 11), |(i, j)| {
        if (3..9).contains(&i) && (3..8).contains(&j) && !(i == 5 && j == 5) {
            1.0
        } else {
            -1.0
        }
    });
    // The least number of steps each run shows: the uncoupled integrator shows a block of
    // 32 steps at a time.
    for (program, input, schedule, least) in [
        (&edge, &noisy, Schedule::Dense, 10),
        (&edge, &noisy, Schedule::Uncoupled, 2),
        (&hole, &image, Schedule::Dense, 10),
        (&hole, &image, Schedule::Wavefront, 10),
    ] {
        let options = RunOptions::default().with_schedule(schedule);
        let mut shown = 0;
        program
            .run_observed(input.view(), None, &options, |p| {
                let outputs = p.outputs();
                let saturated = p.states().mapv(|x| x.clamp(-1.0, 1.0));
                assert_eq!(outputs, saturated, "{}, {schedule:?}", program.name());
                assert_eq!(p.positive(), black_bits(&outputs), "{schedule:?}");
                shown += 1;
                std::ops::ControlFlow::Continue(())
            })
            .unwrap();
        assert!(shown >= least, "{schedule:?}: {shown} steps shown");
    }
}

/// The observer of a program's run sees every step in order, with the simulated time and the
/// states, and can end the run, which the outcome then says.
#[test]
fn an_observed_run_shows_every_step_and_can_be_ended() {
    let edge = Recipe::lookup("EDGE").unwrap().program().unwrap();
    let image = Array2::from_shape_fn((6, 7), |(i, j)| if (i + j) % 3 == 0 { 1.0 } else { -1.0 });
    let options = RunOptions::default()
        .with_execution(cnn_core::Execution::Serial)
        .with_schedule(cnn_templates::Schedule::Dense);
    let mut seen = Vec::new();
    let out = edge
        .run_observed(image.view(), None, &options, |p| {
            assert_eq!(p.states().shape(), &[1, 6, 7]);
            assert_eq!(p.outputs(), p.states().mapv(|x| x.clamp(-1.0, 1.0)));
            seen.push((p.steps, p.time));
            if p.steps == 5 {
                std::ops::ControlFlow::Break(())
            } else {
                std::ops::ControlFlow::Continue(())
            }
        })
        .unwrap();
    assert_eq!(out.report.ended, cnn_core::Ended::Observer);
    assert_eq!(out.steps, 5);
    let expected: Vec<(usize, f64)> = (1..=5).map(|k| (k, k as f64 * 0.1)).collect();
    for ((s, t), (es, et)) in seen.iter().zip(&expected) {
        assert_eq!(s, es);
        assert!((t - et).abs() < 1e-12);
    }
    assert_eq!(seen.len(), 5);
    // Unobserved, the same run goes on to settle, and its first five steps are the same.
    let full = edge.run(image.view(), None, &options).unwrap();
    assert_eq!(full.report.ended, cnn_core::Ended::Tolerance);
    let five = edge
        .run(
            image.view(),
            None,
            &options.with_max_steps(5).with_partial(true),
        )
        .unwrap();
    assert_eq!(five.state, out.state);
    // EDGE's cells read no neighbour: by default they are taken through blocks of steps, and
    // the observer sees the end of each block, where it can end the run.
    let mut blocks = Vec::new();
    let options = RunOptions::default().with_execution(cnn_core::Execution::Serial);
    let out = edge
        .run_observed(image.view(), None, &options, |p| {
            blocks.push(p.steps);
            std::ops::ControlFlow::Break(())
        })
        .unwrap();
    assert_eq!(blocks, [32]);
    assert_eq!(
        (out.report.ended, out.steps),
        (cnn_core::Ended::Observer, 32)
    );
    let dense = edge
        .run(
            image.view(),
            None,
            &options
                .with_schedule(cnn_templates::Schedule::Dense)
                .with_max_steps(32)
                .with_partial(true),
        )
        .unwrap();
    for (p, q) in out.state.iter().zip(&dense.state) {
        assert!((p - q).abs() <= 1e-12 * q.abs().max(1.0), "{p} against {q}");
    }
}
