//! Validates the diffusion field against the Moving AI benchmarks: for every scenario row,
//! `G − x` at the start must equal the published optimal length (relative error ≤ 1e-4).
//!
//! ```text
//! cargo run --release --example movingai -- MAP SCEN [--serial]
//! ```
//!
//! One field is computed per distinct goal (the exact ordered schedule of cnn-core, under the
//! Moving AI rule: no corner cutting), as far as that goal's starts: the solve stops once they
//! hold their final values, which are those of the whole field bit for bit. The goals are
//! solved in parallel, one reusable solver per thread (`--serial`: one after another, the same
//! results). The last line is `N passed, M failed`; the exit code is non-zero if M > 0.

mod common;

use cnn::planning::{Diagonals, Diffusion, GridMap, parse_scenarios};
use cnn::templates::{CellSize, DistanceTemplate, Metric};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::process::ExitCode;

/// Solves every row of a Moving AI scenario with the engine's diffusion field and compares
/// each length with the published optimum.
#[derive(clap::Parser)]
#[command(name = "movingai")]
struct Args {
    /// The map (Moving AI format).
    #[arg(value_name = "MAP")]
    map: String,
    /// The scenario.
    #[arg(value_name = "SCEN")]
    scen: String,
    /// Solve the goals one after another instead of in parallel (the same results).
    #[arg(long)]
    serial: bool,
}

fn main() -> ExitCode {
    let args = match common::parse_args::<Args>("movingai") {
        Ok(args) => args,
        Err(code) => return code,
    };
    match run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("movingai: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(args: Args) -> Result<ExitCode, Box<dyn std::error::Error>> {
    let (map_path, scen_path, serial) = (&args.map, &args.scen, args.serial);
    let read = |p: &str| std::fs::read_to_string(p).map_err(|e| format!("cannot read {p}: {e}"));
    let map = GridMap::parse_movingai(&read(map_path)?).map_err(|e| format!("{map_path}: {e}"))?;
    let rows = parse_scenarios(&read(scen_path)?).map_err(|e| format!("{scen_path}: {e}"))?;
    let distances = DistanceTemplate::new(cnn::Moore(1), Metric::Octile, CellSize::UNIT)?;
    // Each field is solved serially; the goals are spread over the threads.
    let diffusion = Diffusion::new(&map, distances, Diagonals::NoCornerCutting)?
        .with_execution(cnn::Execution::Serial);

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
    let goals: Vec<(&(usize, usize), &Vec<usize>)> = by_goal.iter().collect();
    // Every row's field length, by goal: the same whether the goals run in parallel or not.
    let solve = |fields: &mut cnn::planning::GoalDistances<'_>,
                 (goal, indices): &(&(usize, usize), &Vec<usize>)|
     -> Result<Vec<(usize, Option<f64>)>, cnn::planning::PlanningError> {
        let starts: Vec<(usize, usize)> = indices.iter().map(|&k| rows[k].start).collect();
        let lengths = fields.path_lengths(**goal, &starts)?;
        Ok(indices.iter().copied().zip(lengths).collect())
    };
    let lengths: Vec<Vec<(usize, Option<f64>)>> = if serial {
        let mut fields = diffusion.goal_distances()?;
        goals
            .iter()
            .map(|g| solve(&mut fields, g))
            .collect::<Result<_, _>>()?
    } else {
        goals
            .par_iter()
            .map_init(
                || diffusion.goal_distances(),
                |fields, g| match fields {
                    Ok(f) => solve(f, g),
                    Err(e) => Err(e.clone()),
                },
            )
            .collect::<Result<_, _>>()?
    };
    for (k, length) in lengths.into_iter().flatten() {
        let row = &rows[k];
        let ok = match length {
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
