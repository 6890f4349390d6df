//! Validates the diffusion field against the Moving AI benchmarks: for every scenario row,
//! `G − x` at the start must equal the published optimal length (relative error ≤ 1e-4).
//!
//! ```text
//! cargo run --release --example movingai -- MAP SCEN
//! ```
//!
//! One field is computed per distinct goal (the exact ordered schedule of cnn-core, under the
//! Moving AI rule: no corner cutting) and reused for that goal's rows. The last line is
//! `N passed, M failed`; the exit code is non-zero if M > 0.

use cnn::planning::{Diagonals, Diffusion, GridMap, parse_scenarios};
use cnn::templates::{CellSize, DistanceTemplate, Metric};
use std::collections::BTreeMap;
use std::process::ExitCode;

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("movingai: {e}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<ExitCode, Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [map_path, scen_path] = args.as_slice() else {
        return Err("usage: movingai MAP SCEN".into());
    };
    let read = |p: &str| std::fs::read_to_string(p).map_err(|e| format!("cannot read {p}: {e}"));
    let map = GridMap::parse_movingai(&read(map_path)?).map_err(|e| format!("{map_path}: {e}"))?;
    let rows = parse_scenarios(&read(scen_path)?).map_err(|e| format!("{scen_path}: {e}"))?;
    let distances = DistanceTemplate::new(cnn::Moore(1), Metric::Octile, CellSize::UNIT)?;
    let diffusion = Diffusion::new(&map, distances, Diagonals::NoCornerCutting)?;

    let mut by_goal: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for (k, row) in rows.iter().enumerate() {
        if (row.height, row.width) != (map.rows(), map.cols()) {
            return Err(format!(
                "scenario row {} is for a {} × {} map but {map_path} is {} × {}",
                k + 1,
                row.width,
                row.height,
                map.cols(),
                map.rows()
            )
            .into());
        }
        by_goal.entry(row.goal).or_default().push(k);
    }
    let (mut passed, mut failed, mut worst) = (0usize, 0usize, 0.0f64);
    let started = std::time::Instant::now();
    let mut field = diffusion.goal_fields()?;
    for (goal, indices) in &by_goal {
        field.solve(*goal)?;
        for &k in indices {
            let row = &rows[k];
            let ok = match field.path_length(row.start) {
                Some(length) => {
                    let error = if row.optimal == 0.0 {
                        length.abs()
                    } else {
                        (length - row.optimal).abs() / row.optimal
                    };
                    worst = worst.max(error);
                    if error > 1e-4 {
                        eprintln!(
                            "row {}: start {:?} goal {:?}: field says {length}, optimal is {}",
                            k + 2,
                            row.start,
                            row.goal,
                            row.optimal
                        );
                    }
                    error <= 1e-4
                }
                None => {
                    eprintln!(
                        "row {}: start {:?} cannot reach goal {:?}",
                        k + 2,
                        row.start,
                        row.goal
                    );
                    false
                }
            };
            if ok {
                passed += 1;
            } else {
                failed += 1;
            }
        }
    }
    println!(
        "{}: {} rows, {} distinct goals, worst relative error {:.3e}, {:.2} s",
        scen_path,
        rows.len(),
        by_goal.len(),
        worst,
        started.elapsed().as_secs_f64()
    );
    println!("{passed} passed, {failed} failed");
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
