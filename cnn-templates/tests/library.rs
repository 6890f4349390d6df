//! Every template of the classic library, tested by what it does on varied images, against
//! oracles written from the definitions (morphology, flood fill, truth tables).

use cnn_core::{Boundaries, Boundary};
use cnn_templates::{Initial, LIBRARY, Recipe, RunOptions, TemplateError};
use cnn_testkit::Rng;
use ndarray::{Array2, s};
use proptest::prelude::*;

const B: f64 = 1.0;
const W: f64 = -1.0;

/// A binary image from rows of `#` (black) and `.` (white).
fn image(rows: &[&str]) -> Array2<f64> {
    let cols = rows[0].len();
    Array2::from_shape_fn((rows.len(), cols), |(i, j)| {
        if rows[i].as_bytes()[j] == b'#' { B } else { W }
    })
}

fn black(out: &Array2<f64>) -> Array2<bool> {
    out.mapv(|v| v > 0.0)
}

fn run(name: &str, input: &Array2<f64>, second: Option<&Array2<f64>>) -> Array2<f64> {
    let r = Recipe::lookup(name).unwrap();
    let out = r.run(input.view(), second.map(|s| s.view())).unwrap();
    out.output
}

/// Settled outputs of the binary templates are binary.
fn assert_binary(name: &str, out: &Array2<f64>) {
    for (c, &v) in out.indexed_iter() {
        assert!(
            v.abs() > 0.99,
            "{name}: pixel {c:?} = {v} is not black or white"
        );
    }
}

/// Random binary images with blobs: a coarse random pattern refined by noise.
fn arbitrary_image(max: usize) -> impl Strategy<Value = Array2<f64>> {
    (3..=max, 3..=max, 1usize..4, any::<u64>()).prop_map(|(rows, cols, scale, seed)| {
        let mut rng = Rng::new(seed);
        let coarse: Vec<bool> = (0..(rows / scale + 1) * (cols / scale + 1))
            .map(|_| rng.below(2) == 0)
            .collect();
        Array2::from_shape_fn((rows, cols), |(i, j)| {
            let c = coarse[(i / scale) * (cols / scale + 1) + j / scale];
            let noise = rng.below(10) == 0;
            if c ^ noise { B } else { W }
        })
    })
}

/// The 8-neighbourhood of a pixel under zero flux (edge pixels replicated).
fn replicate(img: &Array2<f64>, i: usize, j: usize, di: isize, dj: isize) -> f64 {
    let (r, c) = img.dim();
    let p = (i as isize + di).clamp(0, r as isize - 1) as usize;
    let q = (j as isize + dj).clamp(0, c as isize - 1) as usize;
    img[(p, q)]
}

fn ring() -> impl Iterator<Item = (isize, isize)> {
    (-1isize..=1)
        .flat_map(|di| (-1isize..=1).map(move |dj| (di, dj)))
        .filter(|&d| d != (0, 0))
}

fn inside(img: &Array2<f64>, i: isize, j: isize) -> Option<f64> {
    let (r, c) = img.dim();
    (i >= 0 && j >= 0 && (i as usize) < r && (j as usize) < c)
        .then(|| img[(i as usize, j as usize)])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn edge_keeps_black_pixels_with_a_white_neighbour(img in arbitrary_image(20)) {
        let out = run("EDGE", &img, None);
        assert_binary("EDGE", &out);
        for ((i, j), &y) in out.indexed_iter() {
            let expected = img[(i, j)] > 0.0 && ring().any(|(di, dj)| replicate(&img, i, j, di, dj) < 0.0);
            prop_assert_eq!(y > 0.0, expected, "pixel {:?}", (i, j));
        }
    }

    #[test]
    fn corner_keeps_black_pixels_with_at_most_three_black_neighbours(img in arbitrary_image(20)) {
        let out = run("CORNER", &img, None);
        assert_binary("CORNER", &out);
        for ((i, j), &y) in out.indexed_iter() {
            // White outside the image.
            let blacks = ring().filter(|&(di, dj)| inside(&img, i as isize + di, j as isize + dj).is_some_and(|v| v > 0.0)).count();
            let expected = img[(i, j)] > 0.0 && blacks <= 3;
            prop_assert_eq!(y > 0.0, expected, "pixel {:?}", (i, j));
        }
    }

    #[test]
    fn hole_fills_exactly_the_white_regions_cut_off_from_the_border(img in arbitrary_image(18)) {
        let out = run("HOLE", &img, None);
        assert_binary("HOLE", &out);
        // Oracle: white pixels 4-connected to the border stay white; all others turn black.
        let (r, c) = img.dim();
        let mut outside = Array2::from_elem((r, c), false);
        let mut stack: Vec<(usize, usize)> = (0..r).flat_map(|i| [(i, 0), (i, c - 1)]).chain((0..c).flat_map(|j| [(0, j), (r - 1, j)])).filter(|&p| img[p] < 0.0).collect();
        while let Some((i, j)) = stack.pop() {
            if outside[(i, j)] { continue; }
            outside[(i, j)] = true;
            for (di, dj) in [(-1isize, 0isize), (1, 0), (0, -1), (0, 1)] {
                if let Some(v) = inside(&img, i as isize + di, j as isize + dj) {
                    let p = ((i as isize + di) as usize, (j as isize + dj) as usize);
                    if v < 0.0 && !outside[p] { stack.push(p); }
                }
            }
        }
        for ((i, j), &y) in out.indexed_iter() {
            prop_assert_eq!(y > 0.0, !outside[(i, j)], "pixel {:?}", (i, j));
        }
    }

    #[test]
    fn shadow_is_the_left_shadow(img in arbitrary_image(20)) {
        let out = run("SHADOW", &img, None);
        assert_binary("SHADOW", &out);
        for ((i, j), &y) in out.indexed_iter() {
            let expected = (j..img.ncols()).any(|q| img[(i, q)] > 0.0);
            prop_assert_eq!(y > 0.0, expected, "pixel {:?}", (i, j));
        }
    }

    #[test]
    fn shadsim_blackens_every_column_with_a_black_pixel(img in arbitrary_image(16)) {
        let out = run("SHADSIM", &img, None);
        assert_binary("SHADSIM", &out);
        for ((i, j), &y) in out.indexed_iter() {
            let expected = (0..img.nrows()).any(|p| img[(p, j)] > 0.0);
            prop_assert_eq!(y > 0.0, expected, "pixel {:?}", (i, j));
        }
    }

    #[test]
    fn dilation_and_erosion_are_morphology_with_the_plus(img in arbitrary_image(20)) {
        let plus = [(0isize, 0isize), (-1, 0), (1, 0), (0, -1), (0, 1)];
        let dil = run("DILATION", &img, None);
        let ero = run("EROSION", &img, None);
        assert_binary("DILATION", &dil);
        assert_binary("EROSION", &ero);
        for (i, j) in (0..img.nrows()).flat_map(|i| (0..img.ncols()).map(move |j| (i, j))) {
            // White outside the image (input boundary Fixed(−1)).
            let at = |di: isize, dj: isize| inside(&img, i as isize + di, j as isize + dj).unwrap_or(W) > 0.0;
            prop_assert_eq!(dil[(i, j)] > 0.0, plus.iter().any(|&(di, dj)| at(di, dj)), "dilation {:?}", (i, j));
            prop_assert_eq!(ero[(i, j)] > 0.0, plus.iter().all(|&(di, dj)| at(di, dj)), "erosion {:?}", (i, j));
        }
    }

    #[test]
    fn figdel_keeps_only_isolated_pixels(img in arbitrary_image(20)) {
        let out = run("FIGDEL", &img, None);
        assert_binary("FIGDEL", &out);
        for ((i, j), &y) in out.indexed_iter() {
            let isolated = img[(i, j)] > 0.0 && ring().all(|(di, dj)| inside(&img, i as isize + di, j as isize + dj).is_none_or(|v| v < 0.0));
            prop_assert_eq!(y > 0.0, isolated, "pixel {:?}", (i, j));
        }
    }

    #[test]
    fn logic_follows_the_truth_tables(p1 in arbitrary_image(12), seed in any::<u64>()) {
        let mut rng = Rng::new(seed);
        let p2 = p1.mapv(|_| if rng.below(2) == 0 { B } else { W });
        let not = run("LOGNOT", &p1, None);
        let and = run("LOGAND", &p1, Some(&p2));
        let or = run("LOGOR", &p1, Some(&p2));
        for c in (0..p1.nrows()).flat_map(|i| (0..p1.ncols()).map(move |j| (i, j))) {
            let (a, b) = (p1[c] > 0.0, p2[c] > 0.0);
            prop_assert_eq!(not[c] > 0.0, !a);
            prop_assert_eq!(and[c] > 0.0, a && b);
            prop_assert_eq!(or[c] > 0.0, a || b);
        }
    }

    #[test]
    fn threshold_blackens_gray_levels_above_t(values in prop::collection::vec(-1.0f64..1.0, 36), t in -0.8f64..0.8) {
        let img = Array2::from_shape_vec((6, 6), values).unwrap();
        prop_assume!(img.iter().all(|v| (v - t).abs() > 1e-3));
        let out = Recipe::threshold(t).unwrap().run(img.view(), None).unwrap().output;
        for (c, &y) in out.indexed_iter() {
            prop_assert_eq!(y > 0.0, img[c] > t, "pixel {:?}: {} vs t {}", c, img[c], t);
        }
    }
}

/// Runs of black pixels along each line of `img` (rows, columns or south-east diagonals).
fn runs(line: &[f64]) -> usize {
    line.iter()
        .enumerate()
        .filter(|&(k, &v)| v > 0.0 && (k == 0 || line[k - 1] < 0.0))
        .count()
}

/// The packed form of a line with `k` runs: black at the last, third-from-last, … cells.
fn packed(len: usize, k: usize) -> Vec<bool> {
    (0..len)
        .map(|p| {
            let from_end = len - 1 - p;
            from_end.is_multiple_of(2) && from_end / 2 < k
        })
        .collect()
}

#[test]
fn ccd_packs_one_pixel_per_component_towards_the_documented_edge() {
    let img = image(&[
        "##.#..##.#",
        "..........",
        "#########.",
        ".#.#.#.#.#",
        "...##.....",
        "#.........",
    ]);
    let (r, c) = img.dim();
    let hor = black(&run("CCD_HOR", &img, None));
    for i in 0..r {
        let line: Vec<f64> = img.row(i).to_vec();
        assert_eq!(
            hor.row(i).to_vec(),
            packed(c, runs(&line)),
            "CCD_HOR row {i}: components pack east"
        );
    }
    let vert = black(&run("CCD_VERT", &img, None));
    for j in 0..c {
        let line: Vec<f64> = img.column(j).to_vec();
        assert_eq!(
            vert.column(j).to_vec(),
            packed(r, runs(&line)),
            "CCD_VERT column {j}: components pack south"
        );
    }
    let diag = black(&run("CCD_DIAG", &img, None));
    // Diagonals running to the south-east, each from its north-west end.
    let starts: Vec<(usize, usize)> = (0..r)
        .rev()
        .map(|i| (i, 0))
        .chain((1..c).map(|j| (0, j)))
        .collect();
    for (i0, j0) in starts {
        let cells: Vec<(usize, usize)> = (0..)
            .map(|k| (i0 + k, j0 + k))
            .take_while(|&(i, j)| i < r && j < c)
            .collect();
        let line: Vec<f64> = cells.iter().map(|&p| img[p]).collect();
        let got: Vec<bool> = cells.iter().map(|&p| diag[p]).collect();
        assert_eq!(
            got,
            packed(cells.len(), runs(&line)),
            "CCD_DIAG diagonal from {:?}: components pack south-east",
            (i0, j0)
        );
    }
}

#[test]
fn connectivity_deletes_and_figrec_keeps_the_marked_objects() {
    let mask = image(&[
        "..........",
        ".###...##.",
        ".###...##.",
        "........#.",
        ".##.......",
        ".##....###",
    ]);
    // Mark the top-left square and the bottom-right bar, each at one pixel. FIGREC's marker
    // holds the marks in black; CONNECTIVITY's is the mask with the marks turned white.
    let mut marker = Array2::from_elem(mask.raw_dim(), W);
    marker[(1, 1)] = B;
    marker[(5, 8)] = B;
    let mut erased = mask.clone();
    erased[(1, 1)] = W;
    erased[(5, 8)] = W;
    let deleted = black(&run("CONNECTIVITY", &mask, Some(&erased)));
    let kept = black(&run("FIGREC", &mask, Some(&marker)));
    let marked = |i: usize, j: usize| (i <= 2 && j <= 3) || (i == 5 && j >= 7);
    for ((i, j), &m) in mask.indexed_iter() {
        let object = m > 0.0;
        assert_eq!(
            deleted[(i, j)],
            object && !marked(i, j),
            "CONNECTIVITY at {:?}",
            (i, j)
        );
        assert_eq!(
            kept[(i, j)],
            object && marked(i, j),
            "FIGREC at {:?}",
            (i, j)
        );
    }
}

#[test]
fn hole_and_ccd_need_white_outside() {
    // With CANDY's Fixed(0) the white wave cannot start at the border, so a bay open to the
    // border is wrongly filled, and a run at the west edge does not slide east.
    let fixed = RunOptions::default().with_boundaries(Boundaries::both(Boundary::Fixed(0.0)));
    let bay = image(&["######", "#.....", "######"]);
    let hole = Recipe::lookup("HOLE").unwrap();
    assert!(!black(&hole.run(bay.view(), None).unwrap().output)[(1, 3)]);
    assert!(black(&hole.run_with(bay.view(), None, &fixed).unwrap().output)[(1, 3)]);
    let run_at_edge = image(&["#........."]);
    let ccd = Recipe::lookup("CCD_HOR").unwrap();
    assert_eq!(
        black(&ccd.run(run_at_edge.view(), None).unwrap().output)
            .row(0)
            .to_vec(),
        packed(10, 1)
    );
    assert_ne!(
        black(
            &ccd.run_with(run_at_edge.view(), None, &fixed)
                .unwrap()
                .output
        )
        .row(0)
        .to_vec(),
        packed(10, 1)
    );
}

#[test]
fn figrec_needs_a_white_output_boundary() {
    // An object touching the border, unmarked: with Fixed(0) it wrongly comes back.
    let mask = image(&["##....", "##....", "......", "....##"]);
    let mut marker = Array2::from_elem(mask.raw_dim(), W);
    marker[(3, 5)] = B;
    let r = Recipe::lookup("FIGREC").unwrap();
    let right = black(&r.run(mask.view(), Some(marker.view())).unwrap().output);
    assert!(!right[(0, 0)] && right[(3, 5)] && right[(3, 4)]);
    let options = RunOptions::default().with_boundaries(Boundaries::both(Boundary::Fixed(0.0)));
    let wrong = black(
        &r.run_with(mask.view(), Some(marker.view()), &options)
            .unwrap()
            .output,
    );
    assert!(
        wrong[(0, 0)],
        "with Fixed(0) the border object revives, as the reference notes"
    );
}

#[test]
fn edge_under_fixed_zero_differs_from_zero_flux_at_the_border() {
    let img = image(&["####", "####", "####"]);
    let r = Recipe::lookup("EDGE").unwrap();
    let flux = black(&r.run(img.view(), None).unwrap().output);
    assert!(
        flux.iter().all(|&b| !b),
        "zero flux: a full image has no white neighbour anywhere"
    );
    let options = RunOptions::default().with_boundaries(Boundaries::both(Boundary::Fixed(0.0)));
    let fixed = black(&r.run_with(img.view(), None, &options).unwrap().output);
    // Fixed(0): outside pixels are gray, which is enough to make the border an edge.
    assert!(
        fixed[(0, 0)] && fixed[(0, 2)] && !fixed[(1, 1)],
        "{fixed:?}"
    );
}

#[test]
fn average_removes_isolated_pixels_and_keeps_regions() {
    let mut img = image(&[
        "........", "........", "...#....", "........", "######..", "######..", "######..",
        "######..",
    ]);
    img[(7, 7)] = W;
    let out = black(&run("AVERAGE", &img, None));
    assert!(!out[(2, 3)], "an isolated black pixel turns white");
    assert!(
        out.slice(s![5..8, 0..5]).iter().all(|&b| b),
        "a black block stays black"
    );
    assert!(
        out.slice(s![0..2, ..]).iter().all(|&b| !b),
        "white stays white"
    );
}

#[test]
fn diffus_spreads_heat_symmetrically_and_loses_it_at_the_border() {
    let mut img = Array2::zeros((9, 9));
    img[(4, 4)] = 0.8;
    let r = Recipe::lookup("DIFFUS").unwrap();
    let options = RunOptions::default().with_max_steps(20).with_tolerance(0.0);
    let err = r.run_with(img.view(), None, &options).unwrap_err();
    assert!(
        matches!(&err, TemplateError::NotSettled { template, .. } if template == "DIFFUS"),
        "20 steps do not settle the heat equation: {err}"
    );
    let out = r.run(img.view(), None).unwrap();
    // Settled: the heat has flowed out through the cold border.
    assert!(out.output.iter().all(|v| v.abs() < 1e-2));
    // Early on, the spot spreads evenly to its neighbours.
    let short = RunOptions::default().with_max_steps(5).with_tolerance(1e9);
    let early = r.run_with(img.view(), None, &short).unwrap().state;
    assert!(early[(4, 4)] < 0.8 && early[(4, 5)] > 0.0);
    assert!(
        (early[(3, 4)] - early[(5, 4)]).abs() < 1e-12
            && (early[(4, 3)] - early[(3, 4)]).abs() < 1e-12
    );
    assert!(early[(3, 3)] > 0.0 && early[(3, 3)] < early[(3, 4)]);
}

#[test]
fn prop1_grows_black_regions_until_all_is_black() {
    let mut img = Array2::from_elem((10, 12), W);
    let white = black(&run("PROP1", &img, None));
    assert!(
        white.iter().all(|&b| !b),
        "with no black seed nothing starts"
    );
    img[(7, 2)] = B;
    let grown = black(&run("PROP1", &img, None));
    assert!(grown.iter().all(|&b| b), "one seed blackens the image");
}

#[test]
fn edgegray_finds_the_edges_of_a_gray_step() {
    let img = Array2::from_shape_fn((8, 8), |(_, j)| if j < 4 { 0.6 } else { -0.6 });
    let out = black(&run("EDGEGRAY", &img, None));
    for i in 0..8 {
        assert!(out[(i, 3)], "the dark side of the step is an edge");
        assert!(!out[(i, 0)] && !out[(i, 6)], "flat gray is no edge");
    }
}

#[test]
fn every_recipe_is_found_by_name_and_documented() {
    assert_eq!(LIBRARY.len(), 21);
    for r in LIBRARY {
        assert_eq!(Recipe::lookup(&r.name.to_lowercase()).unwrap().name, r.name);
        assert!(!r.summary.is_empty() && !r.source.is_empty());
        r.template().unwrap();
    }
    match Recipe::lookup("NOPE") {
        Err(TemplateError::UnknownTemplate { name, known }) => {
            assert_eq!(name, "NOPE");
            assert!(known.contains("EDGE") && known.contains("PROP1"));
        }
        other => panic!("{other:?}"),
    }
    let needs = Recipe::lookup("LOGAND").unwrap();
    assert_eq!(needs.initial, Initial::Second);
    assert!(matches!(
        needs.run(Array2::zeros((3, 3)).view(), None),
        Err(TemplateError::MissingSecondImage { template }) if template == "LOGAND"
    ));
    assert!(matches!(
        Recipe::threshold(f64::NAN),
        Err(TemplateError::NonFinite { .. })
    ));
}

/// Every recipe the wavefront and uncoupled integrators run gives the dense integrator's
/// output on random images, pixel for pixel; the others are refused by name (or run the
/// dense way by default).
#[test]
fn the_sparse_schedules_give_the_dense_output_for_every_recipe() {
    use cnn_templates::Schedule;
    for schedule in [Schedule::Wavefront, Schedule::Uncoupled] {
        let mut rng = cnn_testkit::Rng::new(3);
        let mut ran = Vec::new();
        for recipe in cnn_templates::LIBRARY {
            for _ in 0..3 {
                let u =
                    Array2::from_shape_fn((17, 19), |_| if rng.unit() < 0.45 { 1.0 } else { -1.0 });
                let second =
                    Array2::from_shape_fn((17, 19), |_| if rng.unit() < 0.1 { 1.0 } else { -1.0 });
                let second = recipe
                    .program()
                    .unwrap()
                    .needs_second()
                    .then_some(second.view());
                let options = RunOptions::default().with_execution(cnn_core::Execution::Serial);
                let dense =
                    recipe.run_with(u.view(), second, &options.with_schedule(Schedule::Dense));
                let sparse = recipe.run_with(u.view(), second, &options.with_schedule(schedule));
                let (dense, sparse) = match (dense, sparse) {
                    (_, Err(TemplateError::Core(cnn_core::CoreError::Unsupported { .. }))) => {
                        break;
                    }
                    (Ok(d), Ok(w)) => (d, w),
                    (Err(_), Err(_)) => continue,
                    (d, w) => panic!(
                        "{} {schedule:?}: dense {:?}, sparse {:?}",
                        recipe.name,
                        d.err(),
                        w.err()
                    ),
                };
                assert_eq!(
                    dense.output.mapv(|v| v > 0.0),
                    sparse.output.mapv(|v| v > 0.0),
                    "{} {schedule:?}",
                    recipe.name
                );
                // The wavefront bounds its sleepers' residual from above, and may settle a
                // few steps later; the uncoupled integrator has their residual in closed
                // form, within rounding of the dense one's.
                let late = if schedule == Schedule::Wavefront {
                    5
                } else {
                    1
                };
                assert!(
                    sparse.steps + 1 >= dense.steps && sparse.steps <= dense.steps + late,
                    "{} {schedule:?}: {} steps against {}",
                    recipe.name,
                    sparse.steps,
                    dense.steps
                );
                ran.push(recipe.name);
            }
        }
        ran.dedup();
        let expected = if schedule == Schedule::Wavefront {
            "HOLE"
        } else {
            "EDGE"
        };
        assert!(ran.contains(&expected), "{schedule:?}: {ran:?}");
        assert!(ran.len() >= 5, "{schedule:?}: {ran:?}");
    }
}

/// HOLE against morphology: the black of its output is the input's black with every white
/// region that no 4-connected path of white joins to the edge filled in (what scipy's
/// `binary_fill_holes` computes), here by a breadth-first search; on the wavefront schedule
/// that `Schedule::Auto` picks for it, and on the dense one.
#[test]
fn hole_fills_exactly_the_holes_by_breadth_first_search() {
    use cnn_templates::Schedule;
    let hole = Recipe::lookup("HOLE").unwrap();
    let mut rng = Rng::new(21);
    for case in 0..6 {
        let (h, w) = (12 + case * 3, 15 + case * 2);
        let u = Array2::from_shape_fn((h, w), |_| if rng.unit() < 0.5 { 1.0 } else { -1.0 });
        // The white cells reached from the edge through white, 4-connected.
        let mut outside = Array2::from_elem((h, w), false);
        let mut queue: std::collections::VecDeque<(usize, usize)> = (0..h)
            .flat_map(|i| (0..w).map(move |j| (i, j)))
            .filter(|&(i, j)| (i == 0 || j == 0 || i == h - 1 || j == w - 1) && u[(i, j)] < 0.0)
            .collect();
        for &(i, j) in &queue {
            outside[(i, j)] = true;
        }
        while let Some((i, j)) = queue.pop_front() {
            let near = [
                (i.wrapping_sub(1), j),
                (i + 1, j),
                (i, j.wrapping_sub(1)),
                (i, j + 1),
            ];
            for (p, q) in near {
                if p < h && q < w && u[(p, q)] < 0.0 && !outside[(p, q)] {
                    outside[(p, q)] = true;
                    queue.push_back((p, q));
                }
            }
        }
        for schedule in [Schedule::Auto, Schedule::Dense] {
            let options = RunOptions::default().with_schedule(schedule);
            let y = hole.run_with(u.view(), None, &options).unwrap().output;
            for ((i, j), &v) in y.indexed_iter() {
                assert_eq!(
                    v > 0.0,
                    !outside[(i, j)],
                    "case {case} {schedule:?} ({i}, {j})"
                );
            }
        }
    }
}
