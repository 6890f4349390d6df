//! The `plan` example as a user runs it: its last line, its CSV, and its answers to bad
//! arguments (one line on stderr, exit code 2, no panic, no file left behind).
//!
//! A workspace test: it runs the example binary that `cargo test` builds beside this test, on
//! a map from `../shared/data/movingai`.
//!
//! Left out of the published package (`exclude` in Cargo.toml): it needs the workspace.

mod common;

use common::{example, refused, text};
use std::path::PathBuf;

fn map() -> String {
    let p = format!(
        "{}/../shared/data/movingai/mapf/random-64-64-20.map",
        env!("CARGO_MANIFEST_DIR")
    );
    assert!(PathBuf::from(&p).exists(), "{p} is missing");
    p
}

#[test]
fn help_goes_to_stdout() {
    let out = example("plan").arg("--help").output().unwrap();
    assert!(out.status.success());
    assert!(text(&out.stdout).contains("Usage: plan MAP.map"));
}

#[test]
fn a_run_ends_with_its_summary_line_and_writes_every_tick() {
    let dir = cnn_testkit::Scratch::new("plan-test");
    let csv = dir.join("run.csv");
    let out = example("plan")
        .args([
            &map(),
            "--robots",
            "20",
            "--seed",
            "4",
            "--behaviour",
            "chain",
            "--csv",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    let last = stdout.lines().last().unwrap();
    let fields: Vec<&str> = last.split(", ").collect();
    assert_eq!(fields.len(), 3, "{last}");
    let ticks: usize = fields[0].strip_prefix("ticks ").unwrap().parse().unwrap();
    let (reached, of) = fields[1]
        .strip_prefix("reached ")
        .unwrap()
        .split_once('/')
        .unwrap();
    assert_eq!(of, "20");
    assert!(reached.parse::<usize>().unwrap() <= 20);
    assert_eq!(fields[2], "collisions 0");
    let lines = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(lines.lines().next(), Some("tick,robot,row,col"));
    assert_eq!(lines.lines().count(), 1 + 20 * (ticks + 1));
}

/// Exit code 0 when every robot reached its aim, 1 when some did not, with what became of them
/// on stderr; the reached count read from the last line decides which.
#[test]
fn the_exit_code_says_whether_every_robot_reached_its_aim() {
    for (behaviour, robots, code) in [("goal", "10", 0), ("line", "30", 1)] {
        let out = example("plan")
            .args([
                &map(),
                "--robots",
                robots,
                "--seed",
                "4",
                "--behaviour",
                behaviour,
            ])
            .output()
            .unwrap();
        let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
        let last = stdout.lines().last().unwrap();
        let reached = last
            .split(", ")
            .nth(1)
            .unwrap()
            .strip_prefix("reached ")
            .unwrap();
        let (r, n) = reached.split_once('/').unwrap();
        let all = r == n;
        assert_eq!(all, code == 0, "{behaviour}: {last}");
        assert_eq!(out.status.code(), Some(code), "{behaviour}: {stderr}");
        assert!(
            stderr.contains(&format!("plan: robots: {r} reached")),
            "{stderr}"
        );
        if behaviour == "line" {
            assert!(stderr.contains("plan: followers: "), "{stderr}");
        }
    }
}

#[test]
fn robots_can_start_on_a_scenario_files_starts() {
    let scen = format!(
        "{}/../shared/data/movingai/mapf/random-64-64-20-even-1.scen",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = example("plan")
        .args([
            &map(),
            "--robots",
            "12",
            "--behaviour",
            "swarm",
            "--scen",
            &scen,
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    let last = stdout.lines().last().unwrap();
    assert!(
        last.starts_with("ticks ") && last.ends_with(", collisions 0"),
        "{last}"
    );
    assert!(last.contains("/12,"), "{last}");
}

#[test]
fn bad_arguments_and_files_get_one_line_and_exit_2() {
    refused(&example("plan").output().unwrap(), "<MAP.map>");
    for reach in ["0", "-1", "nan"] {
        refused(
            &example("plan")
                .args([&map(), "--behaviour", "line", "--reach", reach])
                .output()
                .unwrap(),
            "--reach",
        );
    }
    refused(
        &example("plan")
            .args([&map(), "--behaviour", "goal", "--reach", "5"])
            .output()
            .unwrap(),
        "--reach",
    );
    refused(
        &example("plan").arg("no-such.map").output().unwrap(),
        "no-such.map",
    );
    refused(
        &example("plan")
            .args([&map(), "--behaviour", "dance"])
            .output()
            .unwrap(),
        "--behaviour",
    );
    refused(
        &example("plan")
            .args([&map(), "--robots", "-3"])
            .output()
            .unwrap(),
        "--robots",
    );
    refused(
        &example("plan")
            .args([&map(), "--robots", "0"])
            .output()
            .unwrap(),
        "--robots",
    );
    refused(
        &example("plan")
            .args([&map(), "--goal", "1;2"])
            .output()
            .unwrap(),
        "--goal",
    );
    refused(
        &example("plan")
            .args([&map(), "--goal", "999,999"])
            .output()
            .unwrap(),
        "outside",
    );
    refused(
        &example("plan")
            .args([&map(), "--rule", "fast"])
            .output()
            .unwrap(),
        "--rule",
    );
    refused(
        &example("plan")
            .args([&map(), "--max-ticks", "0"])
            .output()
            .unwrap(),
        "--max-ticks",
    );
    refused(
        &example("plan")
            .args([&map(), "--robots", "100000"])
            .output()
            .unwrap(),
        "cannot place",
    );
    refused(
        &example("plan")
            .args([&map(), "--frobnicate"])
            .output()
            .unwrap(),
        "unexpected argument '--frobnicate'",
    );
    // A CSV that cannot be written: the error names it, and nothing is left behind.
    let missing = std::env::temp_dir().join("cnn-no-such-dir").join("out.csv");
    let out = example("plan")
        .args([&map(), "--robots", "3", "--csv"])
        .arg(&missing)
        .output()
        .unwrap();
    refused(&out, "out.csv");
    assert!(!missing.exists());
}
