//! Every CANDY file runs, and the nonlinear, multi-layer and delayed ones do what their
//! comments say, checked against references computed here: order statistics (MEDIAN,
//! D_MEDIAN), the global maximum (GLOBMAX), strict local maxima (MAXLOC), Conway's Life
//! from the automaton engine (LIFE_1, LIFE_1L, LIFE_DT), each row's parity (PARITY) and
//! black-pixel count (HISTOGR) on all 256 rows of 8 pixels, and the delay-free steady state
//! (HERRING).
//!
//! Also the parser and the settings on the whole library, and the step CONCCONT is given.
//!
//! A workspace test: it reads the library from `../shared/data/candy` beside the checkout,
//! and is left out of the published package (`exclude` in Cargo.toml); the format's own
//! tests, which need no files, are in tem.rs and ship with the crate.

use cnn_core::{Boundaries, Boundary, Ended, Execution, Integrator, Output, Stepper};
use cnn_templates::tem::{Block, Entry, MatrixBlock};
use cnn_templates::{Initial, Program, Recipe, RunOptions, TemFile, Until, run_file};
use cnn_testkit::{Edge, Rng};
use ndarray::{Array2, ArrayView2};
use proptest::prelude::*;
use std::path::Path;

fn candy_dir() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/candy"
    ))
}

fn read(name: &str) -> TemFile {
    let path = candy_dir().join(name);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    TemFile::parse_lenient(&TemFile::text(&bytes))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .0
}

fn program(name: &str) -> Program {
    read(name)
        .program()
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A random ±1 image: each pixel black (+1) with probability `p`.
fn binary(rng: &mut Rng, rows: usize, cols: usize, p: f64) -> Array2<f64> {
    Array2::from_shape_fn((rows, cols), |_| if rng.unit() < p { 1.0 } else { -1.0 })
}

/// The value at `(r, c)` under a boundary, as a template reads it (the test kit's reading).
fn at(a: ArrayView2<'_, f64>, r: isize, c: isize, boundary: Boundary<f64>) -> f64 {
    let edge = match boundary {
        Boundary::Fixed(v) => Edge::Fixed(v),
        Boundary::ZeroFlux => Edge::Clamp,
        _ => Edge::Wrap,
    };
    cnn_testkit::at(a, r, c, edge)
}

fn ring() -> impl Iterator<Item = (isize, isize)> {
    (-1..=1)
        .flat_map(|r| (-1..=1).map(move |c| (r, c)))
        .filter(|&o| o != (0, 0))
}

/// `generations` of Conway's Life from the black cells of `board` (the test kit's plain
/// loops, dead beyond the edge).
fn life(board: &Array2<f64>, generations: usize) -> Array2<bool> {
    cnn_testkit::life(board.mapv(|v| v > 0.0).view(), generations)
}

#[test]
fn every_file_of_the_library_runs() {
    let dir = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/candy"
    ));
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.to_ascii_lowercase().ends_with(".tem"))
        .collect();
    names.sort();
    assert_eq!(names.len(), 165);
    let mut rng = Rng::new(7);
    let input = Array2::from_shape_fn((10, 11), |_| rng.uniform(-1.0, 1.0));
    let second = binary(&mut rng, 10, 11, 0.4);
    let options = RunOptions::default()
        .with_max_steps(200)
        .with_execution(Execution::Serial);
    let (mut nonlinear, mut delayed, mut multi, mut sequences) = (0, 0, 0, 0);
    for name in &names {
        let file = read(name);
        let sequence = file
            .sequence()
            .unwrap_or_else(|e| panic!("{name} is refused: {e}"));
        let outcome = if sequence.stages.len() > 1 {
            sequences += 1;
            sequence.run(input.view(), None, &options)
        } else {
            let p = &sequence.stages[0].0;
            nonlinear += usize::from(p.layers().iter().any(|l| !l.interactions.is_empty()));
            delayed += usize::from(p.layers().iter().any(|l| !l.delayed.is_empty()));
            multi += usize::from(p.layers().len() > 1);
            let options = options.with_dt(p.suggested_dt()).with_partial(true);
            let second = p.needs_second().then_some(second.view());
            p.run(input.view(), second, &options)
        }
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            outcome.state.iter().all(|v| v.is_finite()),
            "{name}: a non-finite state"
        );
    }
    // The CANDY files the first reader refused, and more: 21 single-layer nonlinear files (16
    // by their functions, 5 difference-controlled) and 4 retina models with a nonlinear
    // layer; 2 with a delayed feedback (LOGDIFNF's is all zero, MOTDEPEN has a delayed
    // control only); 11 multi-layer; 1 sequence (CENTER).
    assert_eq!((nonlinear, delayed, multi, sequences), (25, 2, 11, 1));
}

/// A ramp (black from column 40 on) with 6 % white and 6 % black impulses.
fn noisy_ramp(seed: u64, h: usize, w: usize) -> (Array2<f64>, Array2<f64>) {
    let mut rng = Rng::new(seed);
    let clean = Array2::from_shape_fn((h, w), |(r, c)| ((r + 2 * c) as f64 / 40.0 - 0.6).min(1.0));
    let noisy = clean.mapv(|v| match rng.unit() {
        p if p < 0.06 => 1.0,
        p if p < 0.12 => -1.0,
        _ => v,
    });
    (clean, noisy)
}

/// How far each cell of `state` lies outside the interval between the 4th and the 5th
/// smallest of its 8 neighbours in `input` (zero-flux beyond the edge), at worst.
fn beyond_middle_order_statistics(input: ArrayView2<'_, f64>, state: ArrayView2<'_, f64>) -> f64 {
    let (h, w) = input.dim();
    let mut worst: f64 = 0.0;
    for r in 0..h {
        for c in 0..w {
            let mut n: Vec<f64> = ring()
                .map(|(dr, dc)| at(input, r as isize + dr, c as isize + dc, Boundary::ZeroFlux))
                .collect();
            n.sort_by(f64::total_cmp);
            let v = state[(r, c)];
            worst = worst.max(n[3] - v).max(v - n[4]);
        }
    }
    worst
}

/// MEDIAN and D_MEDIAN: `d(x_ij − u_kl)` over the 8 neighbours, +½ below 0.01 and −½ above.
/// A cell settles where as many neighbours lie above it as below: within a step's chatter of
/// the interval between the 4th and the 5th smallest of its 8 neighbours (plus the 0.01 the
/// function's breakpoint shifts it by).
#[test]
fn median_files_settle_between_the_middle_order_statistics() {
    let (clean, noisy) = noisy_ramp(11, 14, 16);
    for name in ["MEDIAN.tem", "D_MEDIAN.tem"] {
        let p = program(name);
        assert!(!p.is_linear());
        let dt = 0.002;
        let options = RunOptions::default()
            .with_dt(dt)
            .with_integrator(cnn_core::Integrator::Euler)
            .with_execution(Execution::Serial);
        let out = p.run_to(noisy.view(), None, &options, 5.0).unwrap();
        let beyond = beyond_middle_order_statistics(noisy.view(), out.state.view());
        assert!(beyond <= 4.0 * dt + 0.01 + 1e-9, "{name}: {beyond}");
        // The impulses are gone: no output is further from the clean ramp than its
        // neighbourhood's spread.
        let worst = out
            .output
            .iter()
            .zip(&clean)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.2, "{name}: an impulse survived ({worst})");
    }
}

/// The call a user makes first, with the default options, ends by the output-stable rule
/// with the filtered image, not with "did not settle": the state chatters about the median
/// for ever, and the picture holds.
#[test]
fn median_files_give_their_output_by_default() {
    let (_, noisy) = noisy_ramp(12, 30, 34);
    for name in ["MEDIAN.tem", "D_MEDIAN.tem"] {
        let file = TemFile::from_file(candy_dir().join(name)).unwrap();
        let p = file.program().unwrap();
        assert!(matches!(p.until(Until::Auto), Until::OutputStable { .. }));
        let dt = p.suggested_dt();
        assert_eq!(dt, cnn_templates::CHATTER_DT);
        let options = RunOptions::default().with_dt(dt);
        let out = run_file(&file, noisy.view(), None, &options).unwrap();
        assert_eq!(out.report.ended, Ended::OutputStable, "{name}");
        assert!(!out.report.converged && out.report.residual > 0.1);
        assert!(out.report.time < 20.0, "{name}: {}", out.report.time);
        let beyond = beyond_middle_order_statistics(noisy.view(), out.state.view());
        // Against the independent median, within the chatter (about twice the step).
        assert!(beyond <= 2.5 * dt, "{name}: {beyond}");
        // Asked to settle, it says it did not, names the file's program and the way out.
        let settled = RunOptions::default()
            .with_until(Until::Settled)
            .with_max_steps(300);
        let err = run_file(&file, noisy.view(), None, &settled).unwrap_err();
        let text = err.to_string();
        let shown = if name == "MEDIAN.tem" {
            "MedianFilter"
        } else {
            name
        };
        assert!(
            text.starts_with(&format!("{shown} did not settle within 300 steps")),
            "{text}"
        );
        assert!(text.contains("--until output:W"), "{text}");
    }
}

#[test]
fn globmax_fills_the_image_with_the_global_maximum() {
    let mut rng = Rng::new(3);
    let image = Array2::from_shape_fn((9, 12), |_| rng.uniform(-0.8, 0.8));
    let max = image.iter().copied().fold(f64::MIN, f64::max);
    let out = program("GLOBMAX.tem")
        .run(
            image.view(),
            None,
            &RunOptions::default().with_tolerance(1e-7),
        )
        .unwrap();
    for v in &out.output {
        assert!((v - max).abs() < 1e-4, "{v} is not the maximum {max}");
    }
}

/// MAXLOC: black exactly where every neighbour is smaller by more than 0.001 (the edge reads
/// 0, the file's fixed boundary).
#[test]
fn maxloc_marks_the_strict_local_maxima() {
    let mut rng = Rng::new(5);
    let image = Array2::from_shape_fn((11, 13), |_| (rng.unit() * 8.0).floor() / 4.0 - 1.0);
    let p = program("MAXLOC.tem");
    let out = p.run(image.view(), None, &RunOptions::default()).unwrap();
    for ((r, c), &u) in image.indexed_iter() {
        let maximum = ring().all(|(dr, dc)| {
            u - at(
                image.view(),
                r as isize + dr,
                c as isize + dc,
                Boundary::Fixed(0.0),
            ) >= 0.001
        });
        assert_eq!(out.output[(r, c)] > 0.0, maximum, "({r}, {c}) of {image}");
    }
}

/// LIFE_1 computes two partial results in one CT run: layer 1 is black where at most 3
/// neighbours are alive, layer 2 where at most 2 cells of the 3 × 3 block are; a cell lives
/// in the next generation where layer 1 is black and layer 2 white.
#[test]
fn life_1_gives_the_next_generation_in_two_layers() {
    let mut rng = Rng::new(17);
    for _ in 0..4 {
        let board = binary(&mut rng, 9, 10, 0.35);
        let p = program("LIFE_1.tem");
        let out = p.run(board.view(), None, &RunOptions::default()).unwrap();
        let next =
            out.layer(0).unwrap().mapv(|y| y > 0.0) & out.layer(1).unwrap().mapv(|y| y <= 0.0);
        assert_eq!(next, life(&board, 1), "{board}");
        // Both layers are there, the result layer's output once, as `output`.
        assert_eq!(out.layers(), 2);
        assert_eq!(out.layer(p.result_layer()).unwrap(), out.output);
        assert_eq!(out.layer(2), None);
        let f = p.output();
        assert_eq!(
            out.output,
            out.state.mapv(|x| f.apply(x)),
            "the output is f(state)"
        );
    }
}

/// LIFE_1L: one generation every two discrete steps, the functions reading graded outputs.
#[test]
fn life_1l_plays_life_every_second_step() {
    let mut rng = Rng::new(19);
    let board = binary(&mut rng, 12, 13, 0.35);
    let p = program("LIFE_1L.tem");
    assert!(p.is_discrete());
    for generations in 1..=6 {
        let out = p
            .run_to(
                board.view(),
                None,
                &RunOptions::default(),
                2.0 * generations as f64,
            )
            .unwrap();
        assert_eq!(
            out.output.mapv(|y| y > 0.0),
            life(&board, generations),
            "generation {generations}"
        );
    }
}

/// LIFE_DT through `TemFile::program`: layer 3 holds generation k after 2k steps.
#[test]
fn life_dt_plays_life_in_its_third_layer() {
    let mut rng = Rng::new(23);
    let board = binary(&mut rng, 11, 9, 0.35);
    let p = program("LIFE_DT.tem").with_initial(Initial::Input);
    let options = RunOptions::default().with_boundaries(cnn_core::Boundaries {
        state: Boundary::Fixed(-1.0),
        input: Boundary::Fixed(0.0),
    });
    for generations in 1..=5 {
        let out = p
            .run_to(board.view(), None, &options, 2.0 * generations as f64)
            .unwrap();
        assert_eq!(out.output.mapv(|y| y > 0.0), life(&board, generations));
    }
}

// The parser and the settings on the whole library (moved from tem.rs, which tests the
// format alone and ships with the crate).

fn candy() -> Vec<(String, String)> {
    let dir = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/candy"
    ));
    let mut files: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("tem")))
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (
                p.file_name().unwrap().to_string_lossy().to_string(),
                TemFile::text(&bytes),
            )
        })
        .collect();
    files.sort();
    files
}

#[test]
fn all_165_candy_files_parse_and_round_trip() {
    let files = candy();
    assert_eq!(files.len(), 165);
    let (mut linear, mut multi) = (0, 0);
    let mut defective = Vec::new();
    for (name, text) in &files {
        let (t, warnings) = TemFile::parse_lenient(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        // A few files have defects: the strict reader names the first line, the lenient one
        // reads on and reports each.
        if warnings.is_empty() {
            assert_eq!(TemFile::parse(text).unwrap(), t);
        } else {
            defective.push((
                name.clone(),
                warnings.iter().map(|w| w.line).collect::<Vec<_>>(),
            ));
            assert_eq!(
                TemFile::parse(text).unwrap_err().line,
                warnings[0].line,
                "{name}"
            );
        }
        assert!(!t.blocks.is_empty(), "{name}: no blocks");
        let again = TemFile::parse_lenient(&t.write())
            .unwrap_or_else(|e| panic!("{name} written back: {e}"))
            .0;
        assert_eq!(again, t, "{name}: round trip");
        if let Ok(layers) = t.linear_layers() {
            linear += 1;
            if layers.len() > 1 {
                multi += 1;
            }
        }
    }
    let expected: Vec<(String, Vec<usize>)> = vec![
        ("ADCONT.tem".into(), vec![56]),
        ("ADCONTC.tem".into(), vec![56, 74]),
        ("EDGEA.tem".into(), vec![21, 28, 31]),
    ];
    assert_eq!(defective, expected);
    // MULLER's comment is Latin-1: read as such, not replaced.
    let muller = &files.iter().find(|(n, _)| n == "MULLER.tem").unwrap().1;
    assert!(muller.contains("Müller-Lyer"), "{}", &muller[..80]);
    // EDGEA's `0.0  0 0  0.15 0.0  0.0` is a split decimal: its control is symmetric.
    let edgea = &files.iter().find(|(n, _)| n == "EDGEA.tem").unwrap().1;
    let (t, warnings) = TemFile::parse_lenient(edgea).unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.to_string().contains("read \"0 0\" as the decimal 0.0")),
        "{warnings:?}"
    );
    let layers = t.linear_layers().unwrap();
    let b = &layers[0].control[0].1;
    assert_eq!(
        b,
        &b.slice(ndarray::s![..;-1, ..;-1]).to_owned(),
        "control {b:?}"
    );
    assert_eq!(b[(3, 2)], 0.15);
    // Most of the library is linear (tests/candy.rs runs every file, linear or not).
    assert!(linear > 100, "{linear} linear files");
    assert!(multi >= 2, "{multi} linear multi-layer files");
}

#[test]
fn settings_and_models_are_read() {
    let files = candy();
    let edge = files.iter().find(|(n, _)| n == "EDGE.tem").unwrap();
    let t = TemFile::parse(&edge.1).unwrap();
    let s = t.setting().unwrap();
    assert_eq!(
        (s.input.as_str(), s.initial.as_str()),
        ("P", "Arbitrary(0)")
    );
    assert_eq!(s.boundary(), Some(Boundary::ZeroFlux));
    assert_eq!(t.model(), Some("Single-layer, CT-CNN"));
    let layers = t.linear_layers().unwrap();
    let recipe = Recipe::lookup("EDGE").unwrap();
    assert_eq!(layers[0].current, recipe.z);
    assert_eq!(layers[0].feedback[0].1, ndarray::arr2(&recipe.a));
    assert_eq!(layers[0].control[0].1, ndarray::arr2(&recipe.b));
    let life = files.iter().find(|(n, _)| n == "LIFE_DT.tem").unwrap();
    let t = TemFile::parse(&life.1).unwrap();
    assert!(t.is_discrete());
    assert_eq!(t.linear_layers().unwrap().len(), 3);
    let shadow = TemFile::parse(&files.iter().find(|(n, _)| n == "SHADOW.tem").unwrap().1).unwrap();
    assert_eq!(
        shadow.setting().unwrap().boundary(),
        Some(Boundary::Fixed(0.0))
    );
}

#[test]
fn nonlinear_files_keep_their_symbols_and_functions() {
    let files = candy();
    let t = TemFile::parse(&files.iter().find(|(n, _)| n == "LIFE_1L.tem").unwrap().1).unwrap();
    let Some(Block::Matrix(MatrixBlock {
        kind,
        rows,
        functions,
        ..
    })) = t.blocks.iter().find(|b| matches!(b, Block::Matrix(_)))
    else {
        panic!("no matrix")
    };
    assert_eq!(kind, "nonlin_feedback");
    assert_eq!(rows[1][1], Entry::Symbol("b0".into()));
    assert_eq!(functions.len(), 2);
    assert!(functions[0].starts_with("a 0 2"));
    assert!(t.linear_layers().is_err());
}

/// The 3-layer DT-CNN of LIFE_DT.tem, built from the file alone: x(0) = the board in every
/// layer (the file has no setting), dead cells beyond the edge.
fn life_dt(board: &Array2<bool>) -> cnn_core::Discrete<f64, ndarray::Ix2> {
    let text = candy()
        .into_iter()
        .find(|(n, _)| n == "LIFE_DT.tem")
        .unwrap()
        .1;
    let program = TemFile::parse(&text).unwrap().program().unwrap();
    assert!(program.is_discrete() && program.output() == Output::Step);
    assert_eq!(program.result_layer(), 2);
    let options = RunOptions::default().with_boundaries(Boundaries {
        state: Boundary::Fixed(-1.0),
        input: Boundary::Fixed(0.0),
    });
    let u = board.mapv(|b| if b { 1.0 } else { -1.0 });
    program
        .network(u.view(), None, &options)
        .unwrap()
        .discrete()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn life_dt_agrees_with_b3_s23_generation_by_generation(
        (rows, cols, cells) in (3usize..24, 3usize..24).prop_flat_map(|(r, c)| (Just(r), Just(c), prop::collection::vec(prop::bool::weighted(0.35), r * c)))
    ) {
        let board = Array2::from_shape_vec((rows, cols), cells).unwrap();
        let mut cnn = life_dt(&board);
        let mut expected = board;
        for generation in 1..=15 {
            cnn.step();
            cnn.step();
            expected = cnn_testkit::life_generation(expected.view());
            let board = cnn.output(2).unwrap().mapv(|y| y > 0.0);
            prop_assert_eq!(board, expected.clone(), "generation {}", generation);
        }
    }

}

/// CONCCONT's strong feedback gets a smaller step, and with it the result of a much finer
/// step; EDGE keeps 0.1.
#[test]
fn the_suggested_step_follows_the_feedback() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/candy/CONCCONT.tem"
    );
    let text = cnn_templates::TemFile::text(&std::fs::read(path).unwrap());
    let program = cnn_templates::TemFile::parse(&text)
        .unwrap()
        .program()
        .unwrap();
    let dt = program.suggested_dt();
    assert!((dt - 0.3 / 6.5).abs() < 1e-12, "{dt}");
    assert_eq!(
        Recipe::lookup("EDGE")
            .unwrap()
            .program()
            .unwrap()
            .suggested_dt(),
        0.1
    );
    // A ragged blob: the suggested step and a step five times finer agree pixel for pixel.
    let image = Array2::from_shape_fn((24, 24), |(i, j)| {
        let (y, x) = (i as f64 - 11.5, j as f64 - 11.5);
        let r = (x * x + y * y).sqrt() + 2.0 * ((3.0 * x.atan2(y)).sin());
        if r < 8.0 { 1.0 } else { -1.0 }
    });
    let at = |dt: f64| {
        let options = RunOptions::default().with_dt(dt);
        program
            .run(image.view(), None, &options)
            .unwrap()
            .output
            .mapv(|y| y > 0.0)
    };
    assert_eq!(at(dt), at(dt / 5.0));
}

/// Every row of `width` binary pixels, one row each: black (+1) where bit `width − 1 − j` of
/// the row's number is set.
fn all_rows(width: usize) -> Array2<f64> {
    Array2::from_shape_fn((1 << width, width), |(r, j)| {
        if (r >> (width - 1 - j)) & 1 == 1 {
            1.0
        } else {
            -1.0
        }
    })
}

/// Forward Euler with dt = 1: x(k + 1) = the sum of the terms, the discrete map under which
/// PARITY and HISTOGR do what their comments say (at small steps their switching stalls).
fn discrete_map() -> RunOptions {
    RunOptions::default()
        .with_integrator(Integrator::Euler)
        .with_dt(1.0)
}

/// PARITY ("determines the parity of a row") as a wave from the right end: each cell ends
/// black where the pixels from it to the end of its row hold an odd number of black ones, so
/// the first column is the row's parity. It needs the cells to start waiting (x(0) = −0.5)
/// and a fixed 0 beyond the right end; from the file's own setting (x(0) = P, zero flux)
/// every cell is already at rest, the centre term ±2 outweighing the others.
#[test]
fn parity_leaves_each_rows_parity_in_its_first_column() {
    let image = all_rows(8);
    let p = program("PARITY.tem");
    let out = p
        .clone()
        .with_initial(Initial::Constant(-0.5))
        .with_boundaries(Boundaries::both(Boundary::Fixed(0.0)))
        .run(image.view(), None, &discrete_map())
        .unwrap();
    for (r, j) in image.indexed_iter().map(|(at, _)| at) {
        let blacks = image.row(r).iter().skip(j).filter(|&&v| v > 0.0).count();
        assert_eq!(
            out.output[(r, j)] > 0.0,
            blacks % 2 == 1,
            "row {r}, column {j}"
        );
    }
    // From the file's setting the output never leaves the input.
    let header = p.run(image.view(), None, &discrete_map()).unwrap();
    assert_eq!(header.output, image);
}

/// HISTOGR ("all black pixels are shifted to the left"): each row ends with its black pixels
/// first, as many as it had.
#[test]
fn histogr_shifts_every_rows_black_pixels_to_the_left() {
    let image = all_rows(8);
    let out = program("HISTOGR.tem")
        .run(image.view(), None, &discrete_map())
        .unwrap();
    for (r, row) in image.rows().into_iter().enumerate() {
        let blacks = row.iter().filter(|&&v| v > 0.0).count();
        for j in 0..row.len() {
            assert_eq!(out.output[(r, j)] > 0.0, j < blacks, "row {r} = {row}");
        }
    }
}

/// HERRING's delayed inhibition, its delay read as steps, settles; and a steady state of a
/// delay equation is one of the same equation without the delay, so it must equal the
/// result of the template with the delayed matrix moved into the feedback. The grid of black
/// squares comes out with gray patches at the street crossings (the Hermann-grid illusion):
/// lighter there than along the streets between them.
#[test]
fn herring_settles_to_its_undelayed_steady_state_with_gray_crossings() {
    // Black squares of 12 pixels, white streets of 4, period 16.
    let image = Array2::from_shape_fn((36, 36), |(r, c)| {
        if r % 16 >= 4 && c % 16 >= 4 {
            1.0
        } else {
            -1.0
        }
    });
    let delayed = program("HERRING.tem");
    assert!(delayed.layers().iter().any(|l| !l.delayed.is_empty()));
    let mut layers = delayed.layers().to_vec();
    for l in &mut layers {
        let moved = std::mem::take(&mut l.delayed);
        l.feedback.extend(moved.into_iter().map(|(m, a, _)| (m, a)));
    }
    let undelayed = Program::from_layers(layers)
        .unwrap()
        .with_boundaries(delayed.boundaries())
        .with_output(delayed.output());
    let options = RunOptions::default().with_tolerance(1e-6);
    let a = delayed.run(image.view(), None, &options).unwrap();
    let b = undelayed.run(image.view(), None, &options).unwrap();
    for (x, y) in a.output.iter().zip(&b.output) {
        assert!((x - y).abs() < 1e-3, "{x} against {y}");
    }
    // A crossing of two streets against the middle of a street between two squares.
    let (crossing, street) = (a.output[(17, 17)], a.output[(17, 25)]);
    assert!(
        crossing > street + 0.2,
        "crossing {crossing}, street {street}"
    );
}
