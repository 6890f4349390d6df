//! The `mapf` example on the MAPF benchmark, checked from outside: its CSV is read back and
//! replayed against the map and the scen file by a checker that shares no code with the
//! planner (its own map and scen readers), and its sum of costs is compared with a plain PIBT
//! written independently (`benches/common/pibt.rs`).
//!
//! A workspace test: it runs the example binary that `cargo test` builds beside this test, on
//! the maps of `../shared/data/movingai/mapf`.
//!
//! Left out of the published package (`exclude` in Cargo.toml): it needs the workspace.

mod common;

use common::{example, refused, text};
#[path = "../benches/common/pibt.rs"]
mod pibt;

use std::path::PathBuf;

type Cell = (usize, usize);

fn data(name: &str) -> String {
    let p = format!(
        "{}/../shared/data/movingai/mapf/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    assert!(PathBuf::from(&p).exists(), "{p} is missing");
    p
}

/// The map as `(free, rows, cols)`, read here: `.`, `G` and `S` are passable.
fn read_map(path: &str) -> (Vec<bool>, usize, usize) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let (mut rows, mut cols) = (0, 0);
    for line in lines.by_ref() {
        let mut f = line.split_whitespace();
        match (f.next(), f.next()) {
            (Some("height"), Some(v)) => rows = v.parse().unwrap(),
            (Some("width"), Some(v)) => cols = v.parse().unwrap(),
            (Some("map"), None) => break,
            _ => {}
        }
    }
    let free: Vec<bool> = lines
        .take(rows)
        .flat_map(|l| l.chars().take(cols).map(|c| matches!(c, '.' | 'G' | 'S')))
        .collect();
    assert_eq!(free.len(), rows * cols);
    (free, rows, cols)
}

/// The first `n` (start, goal) pairs of a scen file, as (row, col).
fn read_scen(path: &str, n: usize) -> Vec<(Cell, Cell)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .take(n)
        .map(|l| {
            let f: Vec<usize> = l
                .split('\t')
                .skip(4)
                .take(4)
                .map(|v| v.parse().unwrap())
                .collect();
            ((f[1], f[0]), (f[3], f[2]))
        })
        .collect()
}

/// Replays the CSV: tick 0 at the starts, 4-connected moves or waits onto free cells, no
/// vertex or edge conflict, everyone on the goal at the end. Returns (makespan, sum of costs).
fn check(csv: &str, free: &[bool], cols: usize, pairs: &[(Cell, Cell)]) -> (usize, usize) {
    let (makespan, soc, _) = replay(csv, free, cols, pairs);
    (makespan, soc)
}

/// [`check`], with the plan's sum of loss too (for each tick and robot, 1 unless the robot is
/// on its goal before and after the tick).
fn replay(csv: &str, free: &[bool], cols: usize, pairs: &[(Cell, Cell)]) -> (usize, usize, usize) {
    let n = pairs.len();
    let mut ticks: Vec<Vec<Option<Cell>>> = Vec::new();
    for line in csv.lines().skip(1) {
        let f: Vec<usize> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let (t, k) = (f[0], f[1]);
        if ticks.len() <= t {
            ticks.resize(t + 1, vec![None; n]);
        }
        assert!(ticks[t][k].is_none(), "robot {k} twice at tick {t}");
        ticks[t][k] = Some((f[2], f[3]));
    }
    let configs: Vec<Vec<Cell>> = ticks
        .into_iter()
        .enumerate()
        .map(|(t, c)| {
            c.into_iter()
                .enumerate()
                .map(|(k, p)| p.unwrap_or_else(|| panic!("robot {k} missing at tick {t}")))
                .collect()
        })
        .collect();
    for (k, &(start, _)) in pairs.iter().enumerate() {
        assert_eq!(
            configs[0][k], start,
            "robot {k} does not start on the scen file's start"
        );
    }
    for (t, w) in configs.windows(2).enumerate() {
        let mut seen = std::collections::HashMap::new();
        for (k, (&a, &b)) in w[0].iter().zip(&w[1]).enumerate() {
            let step = a.0.abs_diff(b.0) + a.1.abs_diff(b.1);
            assert!(
                step <= 1,
                "robot {k} jumps {a:?} -> {b:?} at tick {}",
                t + 1
            );
            assert!(
                free[b.0 * cols + b.1],
                "robot {k} on an obstacle {b:?} at tick {}",
                t + 1
            );
            if let Some(j) = seen.insert(b, k) {
                panic!("robots {j} and {k} both on {b:?} at tick {}", t + 1);
            }
        }
        let from: std::collections::HashMap<Cell, usize> = (0..n).map(|k| (w[0][k], k)).collect();
        for k in 0..n {
            if let Some(&j) = from.get(&w[1][k]) {
                assert!(
                    !(j != k && w[1][j] == w[0][k]),
                    "robots {j} and {k} swap at tick {}",
                    t + 1
                );
            }
        }
    }
    let last = configs.last().unwrap();
    for (k, &(_, goal)) in pairs.iter().enumerate() {
        assert_eq!(last[k], goal, "robot {k} does not end on its goal");
    }
    let goals: Vec<Cell> = pairs.iter().map(|p| p.1).collect();
    let (soc, makespan) = pibt::sum_of_costs(&configs, &goals);
    let loss = configs
        .windows(2)
        .map(|w| {
            (0..n)
                .filter(|&k| w[0][k] != goals[k] || w[1][k] != goals[k])
                .count()
        })
        .sum();
    (makespan, soc, loss)
}

/// The shared benchmark instances, with the plain-PIBT peer beside them: after a second of
/// refinement, every sum of costs is at most the peer's.
#[test]
fn every_benchmark_instance_is_solved_validly_and_no_worse_than_plain_pibt() {
    let dir = cnn_testkit::Scratch::new("mapf-test");
    let instances = [
        (
            "random-32-32-10",
            "random-32-32-10-random-1",
            [50, 100, 200, 400].as_slice(),
        ),
        ("random-32-32-20", "random-32-32-20-random-1", &[100]),
        ("maze-32-32-2", "maze-32-32-2-even-1", &[30, 60]),
        (
            "warehouse-10-20-10-2-1",
            "warehouse-10-20-10-2-1-even-1",
            &[50, 100],
        ),
    ];
    let mut peer_failed = Vec::new();
    for (map, scen, counts) in instances {
        let (map_path, scen_path) = (data(&format!("{map}.map")), data(&format!("{scen}.scen")));
        let (free, _, cols) = read_map(&map_path);
        for &n in counts {
            let csv = dir.join(format!("{map}-{n}.csv"));
            let out = example("mapf")
                .args([
                    &map_path,
                    &scen_path,
                    "--agents",
                    &n.to_string(),
                    "--csv",
                    csv.to_str().unwrap(),
                    // A second of refinement, as a user runs it: the first solution alone
                    // is no match for every random tie-break of the peer.
                    "--time-limit",
                    "1",
                ])
                .output()
                .unwrap();
            assert!(out.status.success(), "{map} {n}: {}", text(&out.stderr));
            let pairs = read_scen(&scen_path, n);
            let (makespan, soc) =
                check(&std::fs::read_to_string(&csv).unwrap(), &free, cols, &pairs);
            let stdout = text(&out.stdout);
            assert_eq!(
                stdout.lines().last().unwrap(),
                format!("agents {n}, solved {n}/{n}, makespan {makespan}, sum of costs {soc}"),
                "{map} {n}"
            );
            let starts: Vec<Cell> = pairs.iter().map(|p| p.0).collect();
            let goals: Vec<Cell> = pairs.iter().map(|p| p.1).collect();
            let peer = pibt::plain_pibt(&free, cols, &starts, &goals, 2000, 1);
            if peer.solved {
                let (peer_soc, _) = pibt::sum_of_costs(&peer.configs, &goals);
                assert!(
                    soc <= peer_soc,
                    "{map} {n}: sum of costs {soc} > plain PIBT's {peer_soc}"
                );
            } else {
                peer_failed.push(format!("{map} {n}"));
            }
        }
    }
    eprintln!("plain PIBT did not finish within 2000 ticks on: {peer_failed:?}");
}

/// `--time-limit` refines the first solution within its time: the CSV replays validly, the
/// sum of costs is lower than the first solution's, and stderr follows the progress. Bad
/// values are refused.
#[test]
fn a_time_limit_refines_the_plan() {
    let dir = cnn_testkit::Scratch::new("mapf-anytime");
    let (map_path, scen_path) = (
        data("random-32-32-10.map"),
        data("random-32-32-10-random-1.scen"),
    );
    let (free, _, cols) = read_map(&map_path);
    let pairs = read_scen(&scen_path, 200);
    let mut first = None;
    for (limit, refiner) in [("0", "lns"), ("1", "lns"), ("1", "lacam")] {
        let csv = dir.join(format!("anytime-{limit}-{refiner}.csv"));
        let started = std::time::Instant::now();
        let out = example("mapf")
            .args([&map_path, &scen_path, "--agents", "200", "--csv"])
            .arg(&csv)
            .args(["--time-limit", limit, "--refiner", refiner])
            .output()
            .unwrap();
        let took = started.elapsed().as_secs_f64();
        assert!(
            out.status.success(),
            "{limit} {refiner}: {}",
            text(&out.stderr)
        );
        let (makespan, soc, loss) =
            replay(&std::fs::read_to_string(&csv).unwrap(), &free, cols, &pairs);
        let stdout = text(&out.stdout);
        assert_eq!(
            stdout.lines().last().unwrap(),
            format!("agents 200, solved 200/200, makespan {makespan}, sum of costs {soc}")
        );
        let stderr = text(&out.stderr);
        assert!(
            stderr.contains(&format!("sum of costs {soc}, lower bound")),
            "{limit} {refiner}: {stderr}"
        );
        // Each refiner lowers what it optimises: LNS the sum of costs, LaCAM* the sum of loss.
        match first {
            None => first = Some((soc, loss)),
            Some((f, _)) if refiner == "lns" => {
                assert!(soc < f, "lns: {soc} against the first solution's {f}");
                assert!(
                    took >= 1.0,
                    "lns ended after {took} s, before its time limit"
                );
            }
            Some((_, f)) => assert!(loss <= f, "lacam: loss {loss} against {f}"),
        }
    }
    for (flag, bad) in [
        ("--time-limit", "-1"),
        ("--time-limit", "soon"),
        ("--refiner", "cbs"),
    ] {
        let out = example("mapf")
            .args([&map_path, &scen_path, "--agents", "5", flag, bad])
            .output()
            .unwrap();
        refused(&out, bad);
    }
}

/// A refinement that the memory limit cuts short is said, with the way out: the run is
/// still solved (exit 0), its plan replays validly, and it does not claim to have refined
/// for the whole time.
#[test]
fn a_refinement_cut_short_by_the_memory_limit_says_so() {
    let (map_path, scen_path) = (
        data("random-32-32-10.map"),
        data("random-32-32-10-random-1.scen"),
    );
    let (free, _, cols) = read_map(&map_path);
    let pairs = read_scen(&scen_path, 200);
    let dir = cnn_testkit::Scratch::new("mapf-cut");
    let csv = dir.join("cut.csv");
    let out = example("mapf")
        .args([&map_path, &scen_path, "--agents", "200", "--csv"])
        .arg(&csv)
        .args(["--time-limit", "1", "--memory-limit", "4M"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (makespan, soc, _) = replay(&std::fs::read_to_string(&csv).unwrap(), &free, cols, &pairs);
    let stdout = text(&out.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    let said = lines[lines.len() - 2];
    assert!(
        said.starts_with("solved, its refinement cut short by the memory limit of 4 MiB: "),
        "{said}"
    );
    assert!(said.contains("(raise --memory-limit)"), "{said}");
    assert!(!said.contains("refined for"), "{said}");
    assert_eq!(
        lines[lines.len() - 1],
        format!("agents 200, solved 200/200, makespan {makespan}, sum of costs {soc}")
    );
}

/// A run that does not bring every agent to its goal exits 1, says what ended it, and gives
/// no makespan or sum of costs.
#[test]
fn a_failed_run_exits_1_with_no_figures() {
    let out = example("mapf")
        .args([
            &data("random-32-32-10.map"),
            &data("random-32-32-10-random-1.scen"),
            "--agents",
            "50",
            "--max-ticks",
            "2",
            "--search",
            "local",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert!(
        lines[lines.len() - 2].starts_with("no plan within 2 ticks"),
        "{stdout}"
    );
    let last = lines[lines.len() - 1];
    assert!(last.starts_with("agents 50, solved "), "{last}");
    assert!(last.ends_with(", makespan -, sum of costs -"), "{last}");
    assert!(!last.contains("solved 50/50"), "{last}");
}

#[test]
fn help_and_bad_arguments() {
    let out = example("mapf").arg("--help").output().unwrap();
    assert!(out.status.success());
    assert!(text(&out.stdout).contains("Usage: mapf MAP.map SCEN.scen"));
    let map = data("random-32-32-10.map");
    let scen = data("random-32-32-10-random-1.scen");
    refused(
        &example("mapf").args([&map, &scen]).output().unwrap(),
        "required arguments were not provided: --agents <N>",
    );
    refused(
        &example("mapf")
            .args([&map, &scen, "--agents", "0"])
            .output()
            .unwrap(),
        "positive integer",
    );
    refused(
        &example("mapf")
            .args([&map, &scen, "--agents", "100000"])
            .output()
            .unwrap(),
        "has only",
    );
    refused(
        &example("mapf")
            .args([&map, &scen, "--agents", "5", "--moves", "6"])
            .output()
            .unwrap(),
        "--moves is 4 or 8",
    );
    refused(
        &example("mapf")
            .args([&map, "/nonexistent.scen", "--agents", "5"])
            .output()
            .unwrap(),
        "nonexistent",
    );
    refused(
        &example("mapf")
            .args([
                &data("maze-32-32-2.map"),
                &data("warehouse-10-20-10-2-1-even-1.scen"),
                "--agents",
                "5",
            ])
            .output()
            .unwrap(),
        "map",
    );
    // A scen file of another map of the same size: its rows name that map.
    refused(
        &example("mapf")
            .args([
                &map,
                &data("random-32-32-20-random-1.scen"),
                "--agents",
                "5",
            ])
            .output()
            .unwrap(),
        "is for random-32-32-20.map (32 × 32), not for",
    );
    refused(
        &example("mapf")
            .args([
                &map,
                &scen,
                "--agents",
                "5",
                "--csv",
                "/nonexistent/dir/out.csv",
            ])
            .output()
            .unwrap(),
        "no such directory",
    );
}

#[test]
fn the_paper_rule_and_an_animation() {
    let dir = cnn_testkit::Scratch::new("mapf-gif");
    let gif = dir.join("run.gif");
    let out = example("mapf")
        .args([
            &data("maze-32-32-2.map"),
            &data("maze-32-32-2-even-1.scen"),
            "--agents",
            "20",
            "--moves",
            "8",
            "--gif",
            gif.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout)
            .lines()
            .last()
            .unwrap()
            .starts_with("agents 20, solved 20/20, makespan ")
    );
    let bytes = std::fs::read(&gif).unwrap();
    assert!(bytes.starts_with(b"GIF89a") && bytes.len() > 1000);
}
