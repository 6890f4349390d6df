//! Formations (the paper's §5): the slot set S around the leader, constraint (16), and the
//! formation error under the best assignment of robots to slots.

use crate::error::{Coord, PlanningError};
use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;

/// A formation shape, as offsets from the leader for a leader heading north (towards row −1):
/// `(rows behind, cols to the right)`.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Formation {
    /// Single file behind the leader (fig. 6).
    Chain,
    /// A wedge with the leader at its apex: row k behind holds k + 1 robots, two columns apart
    /// (fig. 7).
    Triangle,
    /// Diamonds with the leader at the front corner: 3 followers on the smallest, then the
    /// border of the next larger one.
    Diamond,
    /// An extended line abreast of the leader, alternating right and left.
    Line,
    /// Any offsets, nearest first.
    Custom(Vec<(isize, isize)>),
}

impl Formation {
    /// The offsets of `followers` slots, heading north, nearest to the leader first.
    pub fn offsets(&self, followers: usize) -> Vec<(isize, isize)> {
        let mut out: Vec<(isize, isize)> = match self {
            Formation::Chain => (1..=followers as isize).map(|k| (k, 0)).collect(),
            Formation::Line => (1..=followers as isize)
                .map(|k| (0, if k % 2 == 1 { (k + 1) / 2 } else { -(k / 2) }))
                .collect(),
            Formation::Triangle => {
                let mut v = Vec::new();
                let mut k = 1;
                while v.len() < followers {
                    v.extend((0..=k).map(|m| (k, -k + 2 * m)));
                    k += 1;
                }
                v
            }
            Formation::Diamond => {
                let mut v = Vec::new();
                let mut m = 1isize;
                while v.len() < followers {
                    // The border of the diamond of radius m centred m rows behind the leader,
                    // on the same parity as the leader so that robots are one diagonal apart.
                    for r in 0..=2 * m {
                        for c in -m..=m {
                            if (r - m).abs() + c.abs() == m
                                && (r + c) % 2 == 0
                                && (r, c) != (0, 0)
                                && !v.contains(&(r, c))
                            {
                                v.push((r, c));
                            }
                        }
                    }
                    m += 1;
                }
                v.sort_by(|a, b| dist(*a).total_cmp(&dist(*b)).then(a.cmp(b)));
                v
            }
            Formation::Custom(offsets) => offsets.clone(),
        };
        out.truncate(followers);
        out
    }

    /// The slot cells for a leader at `leader` heading `heading` (one of the four unit
    /// directions; anything else counts as north), with `followers` slots; slots that fall
    /// outside a `rows × cols` map are dropped.
    pub fn slots(
        &self,
        leader: Coord,
        heading: (isize, isize),
        followers: usize,
        rows: usize,
        cols: usize,
    ) -> Vec<(Coord, f64)> {
        self.ideal_slots(leader, heading, followers)
            .into_iter()
            .filter(|&((i, j), _)| i >= 0 && j >= 0 && (i as usize) < rows && (j as usize) < cols)
            .map(|((i, j), d)| ((i as usize, j as usize), d))
            .collect()
    }

    /// The slot positions and their distances to the leader, on an unbounded grid (some may
    /// lie outside the map).
    pub fn ideal_slots(
        &self,
        leader: Coord,
        heading: (isize, isize),
        followers: usize,
    ) -> Vec<((isize, isize), f64)> {
        let (hr, hc) = match heading {
            (1, 0) | (-1, 0) | (0, 1) | (0, -1) => heading,
            _ => (-1, 0),
        };
        // Behind is −heading; right is heading turned clockwise.
        let (br, bc) = (-hr, -hc);
        let (rr, rc) = (hc, -hr);
        self.offsets(followers)
            .into_iter()
            .map(|(b, r)| {
                let i = leader.0 as isize + b * br + r * rr;
                let j = leader.1 as isize + b * bc + r * rc;
                ((i, j), dist((b, r)))
            })
            .collect()
    }
}

fn dist((r, c): (isize, isize)) -> f64 {
    ((r * r + c * c) as f64).sqrt()
}

/// Checks constraint (16), `ε · dist_ij ≪ a_ij^kl` for every slot: ε times the largest slot
/// distance must stay below the smallest step cost, so that no robot ever trades a step of
/// path for a slot nearer the leader.
///
/// # Errors
/// [`PlanningError::Epsilon`] naming the three values, or [`PlanningError::Setting`] for an ε
/// that is not finite and positive.
pub fn check_epsilon(epsilon: f64, max_dist: f64, min_step: f64) -> Result<(), PlanningError> {
    if !(epsilon.is_finite() && epsilon > 0.0) {
        return Err(PlanningError::Setting {
            what: "epsilon",
            value: epsilon,
            why: "must be finite and > 0",
        });
    }
    if epsilon * max_dist >= min_step {
        return Err(PlanningError::Epsilon {
            epsilon,
            max_dist,
            min_step,
        });
    }
    Ok(())
}

/// The least total Euclidean distance between `robots` and `slots` under the best one-to-one
/// assignment. Extra robots or slots stay unassigned.
///
/// The assignment is pathfinding's Kuhn–Munkres (the Hungarian algorithm, O(n³)) on the
/// distances scaled to integers (2⁵² over the largest possible sum, well inside `i64` for the
/// algorithm's potentials, and a resolution far below any difference that matters); the
/// total is then summed in `f64` over the pairs it chose.
pub fn assignment_error(robots: &[(isize, isize)], slots: &[(isize, isize)]) -> f64 {
    // Kuhn–Munkres wants no more rows than columns: the smaller side is the rows.
    let (rows, cols) = if robots.len() <= slots.len() {
        (robots, slots)
    } else {
        (slots, robots)
    };
    if rows.is_empty() {
        return 0.0;
    }
    let cost = |i: usize, j: usize| euclid(rows[i], cols[j]);
    let largest = (0..rows.len())
        .flat_map(|i| (0..cols.len()).map(move |j| (i, j)))
        .map(|(i, j)| cost(i, j))
        .fold(0.0, f64::max);
    let scale = if largest > 0.0 {
        (1u64 << 52) as f64 / (largest * rows.len() as f64)
    } else {
        1.0
    };
    let weights = Matrix::from_fn(rows.len(), cols.len(), |(i, j)| {
        (cost(i, j) * scale).round() as i64
    });
    let (_, chosen) = kuhn_munkres_min(&weights);
    chosen.iter().enumerate().map(|(i, &j)| cost(i, j)).sum()
}

fn euclid(a: (isize, isize), b: (isize, isize)) -> f64 {
    let dr = a.0 as f64 - b.0 as f64;
    let dc = a.1 as f64 - b.1 as f64;
    dr.hypot(dc)
}
