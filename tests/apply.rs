//! The `apply` example as a user steers it: help, the list, what is shown, runs to a time,
//! thresholds, x(0) replaced with a note, separate boundaries, conflicting options refused,
//! and a run that does not settle writing nothing.
//!
//! A workspace test: it runs the example binary that `cargo test` builds beside this test.
//!
//! Left out of the published package (`exclude` in Cargo.toml): it needs the workspace.

mod common;

use cnn_testkit::Scratch;
use common::{example, refused, text};
use std::path::{Path, PathBuf};

fn dir(test: &str) -> Scratch {
    Scratch::new(&format!("apply-{test}"))
}

/// A 12 × 12 image: a black square on white, and a mid-gray stripe.
fn image(dir: &Path) -> PathBuf {
    let mut img = ndarray::Array2::from_elem((12, 12), -1.0);
    img.slice_mut(ndarray::s![3..8, 3..8]).fill(1.0);
    img.slice_mut(ndarray::s![10, ..]).fill(0.2);
    let path = dir.join("in.png");
    cnn::templates::write_png(&path, img.view(), cnn::templates::PixelMode::Gray).unwrap();
    path
}

#[test]
fn help_list_and_show() {
    let out = example("apply").arg("--help").output().unwrap();
    assert!(out.status.success());
    assert!(text(&out.stdout).contains("--state-boundary"));
    let out = example("apply").arg("--list").output().unwrap();
    assert!(out.status.success());
    let list = text(&out.stdout);
    assert_eq!(list.lines().count(), cnn::templates::LIBRARY.len());
    assert!(list.lines().any(|l| l.starts_with("EDGE ")));
    let out = example("apply")
        .args(["--template", "EDGE", "--show"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let shown = text(&out.stdout);
    for want in [
        "A =",
        "B =",
        "z = -1",
        "x(0) =",
        "state boundary",
        "dt = 0.1",
    ] {
        assert!(shown.contains(want), "{want:?} in {shown}");
    }
    assert!(shown.contains("  8.000"), "EDGE's centre 8 in B: {shown}");
}

#[test]
fn runs_to_a_time_with_a_threshold_and_boundaries() {
    let d = dir("runs");
    let input = image(d.path());
    let out_png = d.join("out.png");
    let run = |extra: &[&str]| {
        example("apply")
            .args(["--template", "THRESHOLD"])
            .arg(&input)
            .arg(&out_png)
            .args(extra)
            .output()
            .unwrap()
    };
    // Black where the input > 0.5: the stripe (0.2) stays white; with 0.0 it turns black.
    let out = run(&["--threshold", "0.5"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let y = cnn::templates::read_png(&out_png).unwrap();
    assert!(y[(10, 5)] < 0.0 && y[(5, 5)] > 0.0);
    let out = run(&["--threshold", "0.0"]);
    assert!(out.status.success());
    assert!(cnn::templates::read_png(&out_png).unwrap()[(10, 5)] > 0.0);
    // The state at a time, not settled.
    let out = run(&["--time", "0.3", "--gray"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("the state at time 0.3"),
        "{}",
        text(&out.stdout)
    );
    // Separate boundaries are shown as given.
    let out = run(&[
        "--state-boundary",
        "fixed:-1",
        "--input-boundary",
        "zero-flux",
        "--show",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("state boundary Fixed(-1.0), input boundary ZeroFlux"));
}

#[test]
fn initial_is_never_silently_ignored() {
    let d = dir("initial");
    let input = image(d.path());
    let out = example("apply")
        .args(["--template", "EDGE"])
        .arg(&input)
        .arg(d.join("out.png"))
        .arg("--initial")
        .arg(&input)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("--initial replaces it"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn conflicts_and_runs_that_do_not_settle() {
    let d = dir("conflicts");
    let input = image(d.path());
    let out_png = d.join("out.png");
    let with = |extra: &[&str]| {
        example("apply")
            .args(["--template", "EDGE"])
            .arg(&input)
            .arg(&out_png)
            .args(extra)
            .output()
            .unwrap()
    };
    refused(
        &with(&["--dt", "0.1", "--dt", "0.2"]),
        "'--dt <DT>' cannot be used multiple times",
    );
    refused(
        &with(&["--boundary", "periodic", "--state-boundary", "zero-flux"]),
        "'--boundary <B>' cannot be used with '--state-boundary <B>'",
    );
    refused(
        &with(&["--time", "1", "--tolerance", "1e-3"]),
        "cannot be used with",
    );
    refused(&with(&["--threshold", "0.5"]), "EDGE has no threshold");
    refused(
        &with(&["--tem", "x.tem"]),
        "'--template <NAME>' cannot be used with '--tem <FILE.tem>'",
    );
    // PROP1's wave takes longer than 3 steps: without --max-steps nothing is written...
    let prop = |extra: &[&str]| {
        example("apply")
            .args(["--template", "PROP1"])
            .arg(&input)
            .arg(&out_png)
            .args(extra)
            .output()
            .unwrap()
    };
    let _ = std::fs::remove_file(&out_png);
    let out = prop(&["--max-steps", "3", "--tolerance", "1e-12"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("not settled"),
        "{}",
        text(&out.stdout)
    );
    assert!(out_png.exists(), "--max-steps asked for the state then");
    std::fs::remove_file(&out_png).unwrap();
}

fn candy(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/candy")
        .join(name)
}

/// The kinds of file the first reader refused: a difference-controlled template run to a
/// time, a sequence of templates, and a multi-layer file with a layer picked.
#[test]
fn nonlinear_sequenced_and_multi_layer_files() {
    let d = dir("nonlinear");
    let out_png = d.join("out.png");
    // An impulse on a white field: MEDIAN removes it.
    let mut img = ndarray::Array2::from_elem((9, 9), -1.0);
    img[(4, 4)] = 1.0;
    let input = d.join("impulse.png");
    cnn::templates::write_png(&input, img.view(), cnn::templates::PixelMode::Gray).unwrap();
    let run = |file: &str, extra: &[&str]| {
        example("apply")
            .arg("--tem")
            .arg(candy(file))
            .arg(&input)
            .arg(&out_png)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run("MEDIAN.tem", &["--time", "3", "--dt", "0.02", "--show"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let shown = text(&out.stdout);
    assert!(
        shown.contains("arg = x_ij − u_kl")
            && shown.contains("step through (0.01, 0.5) (2.5, -0.5)"),
        "{shown}"
    );
    let y = cnn::templates::read_png(&out_png).unwrap();
    assert!(y.iter().all(|&v| v < 0.0), "the impulse is gone: {y}");
    // CENTER: eight templates, each for one time unit, looped nine times.
    let out = run("CENTER.tem", &["--show"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let shown = text(&out.stdout);
    assert!(shown.contains("a sequence of 8 templates"), "{shown}");
    assert!(shown.contains("template 8 (for time 1)"), "{shown}");
    refused(
        &run("CENTER.tem", &["--time", "2"]),
        "sequence of templates",
    );
    // LIFE_1: two layers; layer 1 is black where at most 3 neighbours live.
    let out = run("LIFE_1.tem", &["--layer", "1"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let y = cnn::templates::read_png(&out_png).unwrap();
    assert!(
        y.iter().all(|&v| v > 0.0),
        "one live cell has ≤ 3 live neighbours: {y}"
    );
    refused(&run("LIFE_1.tem", &["--layer", "3"]), "has 2 layers");
    // A file whose setting has no input but whose control reads one says so.
    let out = run("CENTER1.tem", &[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("says Input:- but has a control template"),
        "{}",
        text(&out.stderr)
    );
    refused(
        &run("LIFE_1.tem", &["--layer", "0"]),
        "invalid value '0' for '--layer <K>'",
    );
    // HISTOGR as the discrete map (Euler, dt = 1): each row's black pixels move to its left.
    let rows =
        ndarray::Array2::from_shape_fn(
            (16, 4),
            |(r, j)| {
                if (r >> (3 - j)) & 1 == 1 { 1.0 } else { -1.0 }
            },
        );
    let rows_png = d.join("rows.png");
    cnn::templates::write_png(&rows_png, rows.view(), cnn::templates::PixelMode::Gray).unwrap();
    let out = example("apply")
        .arg("--tem")
        .arg(candy("HISTOGR.tem"))
        .arg(&rows_png)
        .arg(&out_png)
        .args(["--integrator", "euler", "--dt", "1"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let y = cnn::templates::read_png(&out_png).unwrap();
    for (r, row) in rows.rows().into_iter().enumerate() {
        let blacks = row.iter().filter(|&&v| v > 0.0).count();
        let packed: Vec<bool> = (0..4).map(|j| y[(r, j)] > 0.0).collect();
        assert_eq!(
            packed,
            (0..4).map(|j| j < blacks).collect::<Vec<_>>(),
            "row {r}"
        );
    }
    refused(
        &run("HISTOGR.tem", &["--integrator", "heun"]),
        "expected euler, rk4 or dopri5",
    );
}

/// MEDIAN with no options at all: the state chatters for ever, so the run ends when the
/// picture holds, and the picture is the median of each pixel's 8 neighbours (zero flux
/// beyond the edge), computed here by sorting.
#[test]
fn median_writes_the_filtered_image_by_default() {
    let d = dir("median");
    let mut rng = cnn_testkit::Rng::new(5);
    let noisy = ndarray::Array2::from_shape_fn((20, 24), |(r, c)| match rng.unit() {
        p if p < 0.08 => 1.0,
        p if p < 0.16 => -1.0,
        _ => (r as f64 - c as f64) / 30.0,
    });
    let (input, output) = (d.join("noisy.png"), d.join("median.png"));
    cnn::templates::write_png(&input, noisy.view(), cnn::templates::PixelMode::Gray).unwrap();
    // The image as the PNG holds it (8 bits a pixel).
    let noisy = cnn::templates::read_png(&input).unwrap();
    let out = example("apply")
        .arg("--tem")
        .arg(candy("MEDIAN.tem"))
        .args([&input, &output])
        .arg("--gray")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("output stable since time"),
        "{}",
        text(&out.stdout)
    );
    // --show names the rule the file needs; asked to settle, it cannot, and says how.
    let shown = example("apply")
        .arg("--tem")
        .arg(candy("MEDIAN.tem"))
        .arg("--show")
        .output()
        .unwrap();
    assert!(
        text(&shown.stdout).contains("stop: settled, or the output unchanged for 5 time units"),
        "{}",
        text(&shown.stdout)
    );
    let settled = example("apply")
        .arg("--tem")
        .arg(candy("MEDIAN.tem"))
        .args([&input, &d.join("none.png")])
        .args(["--until", "settled", "--max-steps", "50"])
        .output()
        .unwrap();
    assert!(settled.status.success(), "{}", text(&settled.stderr));
    assert!(
        text(&settled.stdout).contains("not settled"),
        "{}",
        text(&settled.stdout)
    );
    refused(
        &example("apply")
            .args(["--template", "EDGE", "--until", "output:x"])
            .output()
            .unwrap(),
        "expected a positive number",
    );
    let y = cnn::templates::read_png(&output).unwrap();
    let (h, w) = noisy.dim();
    let at = |r: isize, c: isize| {
        noisy[(
            r.clamp(0, h as isize - 1) as usize,
            c.clamp(0, w as isize - 1) as usize,
        )]
    };
    // The chatter of dt = 0.02 (about twice the step) and the 8-bit output.
    let slack = 2.5 * 0.02 + 2.0 / 255.0;
    for r in 0..h as isize {
        for c in 0..w as isize {
            let mut n: Vec<f64> = (-1..=1)
                .flat_map(|dr| (-1..=1).map(move |dc| (dr, dc)))
                .filter(|&d| d != (0, 0))
                .map(|(dr, dc)| at(r + dr, c + dc))
                .collect();
            n.sort_by(f64::total_cmp);
            let v = y[(r as usize, c as usize)];
            assert!(
                v >= n[3] - slack && v <= n[4] + slack,
                "({r}, {c}) = {v}, not within [{}, {}]",
                n[3],
                n[4]
            );
        }
    }
}

/// A JPEG goes in and a TIFF comes out; values outside [−1, 1] given as a lattice are refused
/// by name unless clamped.
#[test]
fn a_jpeg_in_a_tiff_out_and_raw_values_refused() {
    let d = dir("formats");
    let mut img = ndarray::Array2::from_elem((12, 12), -1.0);
    img.slice_mut(ndarray::s![3..8, 3..8]).fill(1.0);
    let jpeg = d.join("in.jpg");
    cnn::templates::write_image(&jpeg, img.view(), cnn::templates::PixelMode::Threshold).unwrap();
    let tiff = d.join("out.tif");
    let out = example("apply")
        .args(["--template", "EDGE"])
        .args([&jpeg, &tiff])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let edge = cnn::templates::read_image(&tiff).unwrap();
    // EDGE keeps the square's outline black and clears its inside and the background.
    assert!(
        edge[(3, 5)] > 0.0 && edge[(5, 5)] < 0.0 && edge[(0, 0)] < 0.0,
        "{edge}"
    );
    refused(
        &example("apply")
            .args(["--template", "EDGE"])
            .args([&jpeg, &d.join("out.xyz")])
            .output()
            .unwrap(),
        "unknown image format",
    );
    // A lattice of raw values.
    let recipe = cnn::templates::Recipe::lookup("EDGE").unwrap();
    let raw = ndarray::Array2::from_elem((4, 4), 1e6);
    let e = recipe.run(raw.view(), None).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("EDGE: the input holds 1000000 at row 0, column 0, outside [-1, 1]"),
        "{e}"
    );
    let clamped = cnn::templates::RunOptions::default().with_clamp(true);
    let y = recipe.run_with(raw.view(), None, &clamped).unwrap();
    let ones = ndarray::Array2::from_elem((4, 4), 1.0);
    assert_eq!(y.output, recipe.run(ones.view(), None).unwrap().output);
}
