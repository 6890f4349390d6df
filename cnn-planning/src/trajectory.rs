//! Runs in and out: where robots start (a `.scen` file's starts, or seeded at random), and
//! every robot's cell at every tick as CSV, so that anyone can check a run without trusting
//! the simulator.

use crate::error::{Coord, PlanningError};
use crate::map::{GridMap, ScenarioRow};
use std::io::Write;

/// Writes trajectories as CSV: the header `tick,robot,row,col`, then one line per robot per
/// tick, tick by tick, robots in order. Tick 0 is the start. Every trajectory must have the
/// same length (the simulator's do); extra ticks of a longer one are not written.
///
/// ```
/// let mut out = Vec::new();
/// cnn_planning::write_trajectories(&mut out, &[vec![(0, 0), (0, 1)], vec![(2, 2), (2, 2)]])?;
/// assert_eq!(String::from_utf8(out).unwrap(), "tick,robot,row,col\n0,0,0,0\n0,1,2,2\n1,0,0,1\n1,1,2,2\n");
/// # Ok::<(), std::io::Error>(())
/// ```
///
/// # Errors
/// The writer's I/O error.
pub fn write_trajectories(mut out: impl Write, trajectories: &[Vec<Coord>]) -> std::io::Result<()> {
    let ticks = trajectories.iter().map(Vec::len).min().unwrap_or(0);
    let mut buf = std::io::BufWriter::new(&mut out);
    writeln!(buf, "tick,robot,row,col")?;
    for t in 0..ticks {
        for (r, tr) in trajectories.iter().enumerate() {
            let (i, j) = tr[t];
            writeln!(buf, "{t},{r},{i},{j}")?;
        }
    }
    buf.flush()
}

/// The starts of the first `n` rows of a `.scen` file, as the MAPF benchmark takes them
/// (agent k takes row k).
///
/// # Errors
/// [`PlanningError::TooFewCells`] when the file has fewer than `n` rows, or
/// [`PlanningError::SharedStart`] when two of those rows start on one cell.
pub fn scenario_starts(rows: &[ScenarioRow], n: usize) -> Result<Vec<Coord>, PlanningError> {
    if rows.len() < n {
        return Err(PlanningError::TooFewCells {
            wanted: n,
            available: rows.len(),
            what: "scenario rows",
        });
    }
    let starts: Vec<Coord> = rows[..n].iter().map(|r| r.start).collect();
    for (i, s) in starts.iter().enumerate() {
        if let Some(j) = starts[..i].iter().position(|t| t == s) {
            return Err(PlanningError::SharedStart {
                first: j,
                second: i,
                cell: *s,
            });
        }
    }
    Ok(starts)
}

/// `n` distinct free cells of `map` for which `accept` holds, drawn at random from `seed`
/// (the same seed gives the same cells on every machine: SplitMix64, then a partial
/// Fisher–Yates shuffle).
///
/// # Errors
/// [`PlanningError::TooFewCells`] when fewer than `n` cells qualify.
pub fn random_starts(
    map: &GridMap,
    n: usize,
    seed: u64,
    accept: impl Fn(Coord) -> bool,
) -> Result<Vec<Coord>, PlanningError> {
    let mut cells: Vec<Coord> = map
        .free()
        .indexed_iter()
        .filter(|&(c, &f)| f && accept(c))
        .map(|(c, _)| c)
        .collect();
    if cells.len() < n {
        return Err(PlanningError::TooFewCells {
            wanted: n,
            available: cells.len(),
            what: "free cells qualify",
        });
    }
    for k in 0..n {
        // The (k + 1)-th SplitMix64 output; multiply-shift makes it an unbiased-enough index
        // in k..len without division.
        let span = (cells.len() - k) as u128;
        let draw = crate::random::mix(seed, k as u64 + 1);
        let pick = k + ((u128::from(draw) * span) >> 64) as usize;
        cells.swap(k, pick);
    }
    cells.truncate(n);
    Ok(cells)
}
