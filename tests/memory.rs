//! The examples under a 4 GB address-space limit (`ulimit -v`), on inputs chosen to grow:
//! MAPF on a small crowded maze with small and large tick limits, 10 000 agents on a
//! warehouse, a 4096² image, an 8192² one, and a simulation whose trajectories fill a small
//! limit. Each run ends with exit code 0, 1 or 2, never on a signal, says what ended it and
//! reports its peak, which stays within 2 GiB.
//!
//! A workspace test: it reads the maps from `../shared/data` beside the checkout.

mod common;

use cnn::planning::GridMap;
use cnn_testkit::{Rng, Scratch};
use common::text;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn data(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(path)
}

/// A directory of the test's own, removed when it passes.
fn scratch(test: &str) -> Scratch {
    Scratch::new(&format!("memory-{test}"))
}

/// `example` with `args`, in a shell whose address space is limited to 4 GB.
fn limited(example: &str, args: &[&str]) -> Output {
    let bin = common::example(example).get_program().to_owned();
    Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 4000000 && exec \"$0\" \"$@\"")
        .arg(bin)
        .args(args)
        .output()
        .unwrap()
}

/// The run ended by itself with `code`, printed its peak on stderr, and held at most 2 GiB.
fn ended(out: &Output, code: i32) -> String {
    let err = text(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(code),
        "{:?}\nstdout: {}\nstderr: {err}",
        out.status,
        text(&out.stdout)
    );
    assert!(!err.contains("panicked"), "{err}");
    let bytes = peak(&err);
    assert!(bytes <= cnn::MemoryLimit::gib(2), "peak memory {bytes}");
    err
}

/// The peak a run printed on stderr.
fn peak(err: &str) -> cnn::MemoryLimit {
    err.lines()
        .find_map(|l| l.split_once("peak memory ").map(|(_, p)| p.to_string()))
        .unwrap_or_else(|| panic!("no peak on stderr: {err}"))
        .parse()
        .unwrap()
}

/// A scen file of `n` distinct random starts and distinct random goals in the largest
/// 4-connected component of `map`.
fn random_scen(map: &str, n: usize, seed: u64, out: &Path) {
    let grid = GridMap::from_file(data(map)).unwrap();
    let (rows, cols) = (grid.rows(), grid.cols());
    let mut component = vec![usize::MAX; rows * cols];
    let mut largest: Vec<(usize, usize)> = Vec::new();
    for start in 0..rows * cols {
        let cell = (start / cols, start % cols);
        if component[start] != usize::MAX || !grid.is_free(cell) {
            continue;
        }
        let mut members = vec![cell];
        let mut queue = VecDeque::from([cell]);
        component[start] = start;
        while let Some((r, c)) = queue.pop_front() {
            let near = [
                (r.wrapping_sub(1), c),
                (r + 1, c),
                (r, c.wrapping_sub(1)),
                (r, c + 1),
            ];
            for (p, q) in near {
                if p < rows
                    && q < cols
                    && grid.is_free((p, q))
                    && component[p * cols + q] == usize::MAX
                {
                    component[p * cols + q] = start;
                    members.push((p, q));
                    queue.push_back((p, q));
                }
            }
        }
        if members.len() > largest.len() {
            largest = members;
        }
    }
    assert!(largest.len() >= n, "{map}: {} cells", largest.len());
    let mut rng = Rng::new(seed);
    let mut pick = |cells: &mut Vec<(usize, usize)>| {
        for k in 0..n {
            let j = k + rng.below((cells.len() - k) as u64) as usize;
            cells.swap(k, j);
        }
        cells[..n].to_vec()
    };
    let starts = pick(&mut largest.clone());
    let goals = pick(&mut largest);
    let name = Path::new(map).file_name().unwrap().to_string_lossy();
    let mut scen = String::from("version 1\n");
    for (s, g) in starts.iter().zip(&goals) {
        scen += &format!(
            "0\t{name}\t{cols}\t{rows}\t{}\t{}\t{}\t{}\t0\n",
            s.1, s.0, g.1, g.0
        );
    }
    std::fs::write(out, scen).unwrap();
}

/// maze-32-32-4 with 100 random agents: with any tick limit the search ends by itself (its
/// configurations bounded in number and in bytes), exits 0 or 1 and says why.
#[test]
fn a_crowded_maze_ends_with_every_tick_limit() {
    let dir = scratch("maze");
    let scen = dir.join("maze-100.scen");
    random_scen("movingai/mapf/maze-32-32-4.map", 100, 7, &scen);
    let map = data("movingai/mapf/maze-32-32-4.map");
    let run = |more: &[&str]| {
        let args = [
            map.to_str().unwrap(),
            scen.to_str().unwrap(),
            "--agents",
            "100",
        ];
        limited("mapf", &[&args[..], more].concat())
    };
    for ticks in ["50", "100", "10000"] {
        let out = run(&["--max-ticks", ticks]);
        let stdout = text(&out.stdout);
        let code = if stdout.contains("solved 100/100") {
            0
        } else {
            1
        };
        ended(&out, code);
        let lines: Vec<&str> = stdout.lines().collect();
        let [.., why, last] = lines.as_slice() else {
            panic!("{stdout}");
        };
        assert!(last.starts_with("agents 100, solved "), "{stdout}");
        assert!(why.contains(" held at most"), "{stdout}");
    }
    // A limit the search fills (no plan of 50 ticks exists, so it searches on): it ends
    // there and names it.
    let out = run(&["--max-ticks", "50", "--memory-limit", "8M"]);
    ended(&out, 1);
    assert!(
        text(&out.stdout).contains("reached its memory limit of 8 MiB"),
        "{}",
        text(&out.stdout)
    );
}

/// 10 000 agents on a warehouse: the tables (2 bytes a cell each) and the search fit the
/// default limit, and every agent arrives; a limit below the tables is refused before they
/// are built.
#[test]
fn ten_thousand_agents_fit_the_default_limit() {
    let dir = scratch("warehouse");
    let scen = dir.join("warehouse-10000.scen");
    let map = data("movingai/mapf/warehouse-20-40-10-2-2.map");
    random_scen("movingai/mapf/warehouse-20-40-10-2-2.map", 10_000, 3, &scen);
    let args = [
        map.to_str().unwrap(),
        scen.to_str().unwrap(),
        "--agents",
        "10000",
    ];
    let out = limited("mapf", &args);
    ended(&out, 0);
    let stdout = text(&out.stdout);
    let last = stdout.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("agents 10000, solved 10000/10000, makespan "),
        "{stdout}"
    );
    let out = limited("mapf", &[&args[..], &["--memory-limit", "512M"]].concat());
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(
            "10000 goal fields of 38756 free cells (164 × 340) would take 739.21 MiB, above the memory limit of 512 MiB"
        ),
        "{err}"
    );
}

/// A binary graymap of `n × n` pixels: black disks on white.
fn disks(n: usize, path: &Path) {
    let mut pixels = vec![255u8; n * n];
    for (k, p) in pixels.iter_mut().enumerate() {
        let (r, c) = (k / n % 64, k % n % 64);
        if (r as i64 - 32).pow(2) + (c as i64 - 32).pow(2) < 400 {
            *p = 0;
        }
    }
    let mut file = format!("P5\n{n} {n}\n255\n").into_bytes();
    file.extend(pixels);
    std::fs::write(path, file).unwrap();
}

/// EDGE on a 4096² image runs within the limit; an 8192² one would take more than the
/// default 2 GiB, and is refused before the run with the figure.
#[test]
fn large_images_run_or_are_refused_before_the_run() {
    let dir = scratch("images");
    let (big, huge, out_png) = (
        dir.join("4096.pgm"),
        dir.join("8192.pgm"),
        dir.join("out.png"),
    );
    disks(4096, &big);
    let run = |image: &Path| {
        limited(
            "apply",
            &[
                "--template",
                "EDGE",
                image.to_str().unwrap(),
                out_png.to_str().unwrap(),
                "--max-steps",
                "2",
            ],
        )
    };
    let out = run(&big);
    ended(&out, 0);
    assert!(
        text(&out.stdout).contains("4096 × 4096 image, 2 steps"),
        "{}",
        text(&out.stdout)
    );
    std::fs::remove_file(&big).ok();
    disks(8192, &huge);
    let out = run(&huge);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("on 8192 × 8192 pixels would take about")
            && err.contains("above the memory limit of 2 GiB: raise --memory-limit"),
        "{err}"
    );
}

/// The image programs BENCHMARKS.md measures at 4096² hold at most 24 bytes a pixel at
/// their peak, as the counting allocator sees it, on a 2048² image: EDGE (the uncoupled
/// integrator), HOLE (the wavefront one, its bias kept as a table of values) and DIAG.tem (a
/// radius-2 control template, x(0) the input, which is moved into the state, not copied).
#[test]
fn image_programs_hold_at_most_24_bytes_a_pixel() {
    let dir = scratch("bytes-a-pixel");
    let (image, out_png) = (dir.join("2048.pgm"), dir.join("out.png"));
    let n = 2048;
    disks(n, &image);
    let diag = data("candy/DIAG.tem");
    for program in [
        ["--template", "EDGE"],
        ["--template", "HOLE"],
        ["--tem", diag.to_str().unwrap()],
    ] {
        let mut args = program.to_vec();
        args.extend([
            image.to_str().unwrap(),
            out_png.to_str().unwrap(),
            "--max-steps",
            "3",
        ]);
        let out = limited("apply", &args);
        // The state after the step limit is the output: exit 0.
        let per_pixel = peak(&ended(&out, 0)).get() as f64 / (n * n) as f64;
        assert!(
            per_pixel <= 24.0,
            "{program:?}: {per_pixel:.1} bytes a pixel"
        );
    }
}

/// A simulation whose trajectories fill the limit stops there, says so and exits 1.
#[test]
fn a_simulation_stops_at_its_memory_limit() {
    let map = data("movingai/maze/maze512-32-9.map");
    let out = limited(
        "plan",
        &[
            map.to_str().unwrap(),
            "--robots",
            "50",
            "--seed",
            "1",
            "--behaviour",
            "goal",
            "--memory-limit",
            "100K",
        ],
    );
    let err = ended(&out, 1);
    assert!(
        err.contains("filled the memory limit (100 KiB) with robots still moving: raise it with --memory-limit"),
        "{err}"
    );
    assert!(text(&out.stdout).contains("stopped at the memory limit (100 KiB)"));
}
