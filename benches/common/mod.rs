//! Shared bench helpers: seeded maps, the paper's rules on them, and `pathfinding` oracles.
#![allow(dead_code)]

use cnn::planning::GridMap;
use cnn::{CloningTemplate, GatedTemplate, MaxPlusRule, Moore};
use ndarray::{Array2, Ix2};
use std::cmp::Ordering;
use std::ops::Add;

/// The test kit's seeded generator: the same seed, the same map in every sitting.
pub use cnn_testkit::Rng;

/// A `rows × cols` map with `percent`% random obstacles, the centre kept free.
pub fn random_map(rows: usize, cols: usize, percent: u64, seed: u64) -> Array2<bool> {
    let mut rng = Rng::new(seed);
    let mut free = Array2::from_shape_fn((rows, cols), |_| rng.below(100) >= percent);
    free[(rows / 2, cols / 2)] = true;
    free
}

/// Reads a Moving AI map from `../shared/data/movingai`.
pub fn movingai(path: &str) -> GridMap {
    let full = format!(
        "{}/../shared/data/movingai/{path}",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&full).unwrap_or_else(|e| panic!("{full}: {e}"));
    GridMap::parse_movingai(&text).unwrap()
}

/// The first free cell in reading order from the centre row.
pub fn central_free_cell(free: &Array2<bool>) -> (usize, usize) {
    let (rows, cols) = free.dim();
    (rows / 2..rows)
        .chain(0..rows / 2)
        .flat_map(|i| (0..cols).map(move |j| (i, j)))
        .find(|&c| free[c])
        .unwrap()
}

/// eq. 6 under the Moving AI rule: weights −dist, diagonals gated by u, the goal held at G.
pub fn diffusion_rule<T: cnn::Real>(free: &Array2<bool>, goal: (usize, usize)) -> MaxPlusRule<T> {
    let (rows, cols) = free.dim();
    let base = CloningTemplate::from_fn(Moore(1).offsets(2).unwrap(), |o| {
        T::from_f64(-((o[0] * o[0] + o[1] * o[1]) as f64).sqrt()).unwrap()
    });
    let gated = GatedTemplate::box_free(base, free.view()).unwrap();
    let u = free.mapv(|f| if f { T::one() } else { T::zero() });
    let mut held = Array2::from_elem((rows, cols), false);
    held[goal] = true;
    MaxPlusRule::new(&gated, Ix2(rows, cols))
        .unwrap()
        .with_gain(u.view())
        .unwrap()
        .with_fixed(held.view())
        .unwrap()
}

/// x(0) of eq. 4.
pub fn initial<T: cnn::Real>(free: &Array2<bool>, goal: (usize, usize), g: T) -> Array2<T> {
    let mut x = Array2::from_elem(free.raw_dim(), T::zero());
    x[goal] = g;
    x
}

/// The 8 moves under the Moving AI rule, without allocating: what a careful `pathfinding`
/// user writes.
pub fn moves(
    free: &Array2<bool>,
    (i, j): (usize, usize),
) -> impl Iterator<Item = ((usize, usize), bool)> + '_ {
    let (rows, cols) = free.dim();
    let ok = move |i: isize, j: isize| {
        i >= 0
            && j >= 0
            && (i as usize) < rows
            && (j as usize) < cols
            && free[(i as usize, j as usize)]
    };
    const D: [(isize, isize); 8] = [
        (-1, -1),
        (-1, 0),
        (-1, 1),
        (0, -1),
        (0, 1),
        (1, -1),
        (1, 0),
        (1, 1),
    ];
    D.into_iter().filter_map(move |(di, dj)| {
        let (a, b) = (i as isize + di, j as isize + dj);
        let diagonal = di != 0 && dj != 0;
        if !ok(a, b)
            || (diagonal && !(ok(i as isize + di, j as isize) && ok(i as isize, j as isize + dj)))
        {
            return None;
        }
        Some(((a as usize, b as usize), diagonal))
    })
}

/// Integer-scaled costs for `pathfinding`: 2²⁰ per straight step, round(√2·2²⁰) per diagonal.
pub const SCALE: f64 = 1_048_576.0;
pub const STRAIGHT: u64 = 1_048_576;
pub const DIAGONAL: u64 = 1_482_910;

/// `pathfinding::dijkstra_all` with integer-scaled costs: the timed competitor.
pub fn dijkstra_scaled(
    free: &Array2<bool>,
    goal: (usize, usize),
) -> std::collections::HashMap<(usize, usize), ((usize, usize), u64)> {
    pathfinding::prelude::dijkstra_all(&goal, |&c| {
        moves(free, c).map(|(to, d)| (to, if d { DIAGONAL } else { STRAIGHT }))
    })
}

/// A plain binary-heap Dijkstra over a `Vec` (no hash map), the same integer-scaled costs and
/// Moving AI moves: the fairer peer a performance-minded user writes. Returns the cost of
/// every cell, `u64::MAX` where unreachable.
pub fn binary_heap_dijkstra(free: &Array2<bool>, goal: (usize, usize)) -> Vec<u64> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let cols = free.ncols();
    let mut dist = vec![u64::MAX; free.len()];
    let mut heap = BinaryHeap::new();
    dist[goal.0 * cols + goal.1] = 0;
    heap.push(Reverse((0u64, goal.0 * cols + goal.1)));
    while let Some(Reverse((d, v))) = heap.pop() {
        if d > dist[v] {
            continue;
        }
        for (to, diagonal) in moves(free, (v / cols, v % cols)) {
            let u = to.0 * cols + to.1;
            let nd = d + if diagonal { DIAGONAL } else { STRAIGHT };
            if nd < dist[u] {
                dist[u] = nd;
                heap.push(Reverse((nd, u)));
            }
        }
    }
    dist
}

/// A path cost `straight + diagonal·√2` kept exact as counts: the oracle's cost type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Octile(u32, u32);

impl Octile {
    pub fn value(self) -> f64 {
        f64::from(self.0) + f64::from(self.1) * std::f64::consts::SQRT_2
    }
}

impl Add for Octile {
    type Output = Octile;
    fn add(self, o: Octile) -> Octile {
        Octile(self.0 + o.0, self.1 + o.1)
    }
}

impl num_traits::Zero for Octile {
    fn zero() -> Self {
        Octile(0, 0)
    }
    fn is_zero(&self) -> bool {
        *self == Octile(0, 0)
    }
}

impl Ord for Octile {
    fn cmp(&self, o: &Self) -> Ordering {
        self.value()
            .total_cmp(&o.value())
            .then((self.0, self.1).cmp(&(o.0, o.1)))
    }
}

impl PartialOrd for Octile {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// The exact distances to `goal` (`None` where unreachable), by `pathfinding` over exact costs.
pub fn oracle(free: &Array2<bool>, goal: (usize, usize)) -> Array2<Option<f64>> {
    let reached = pathfinding::prelude::dijkstra_all(&goal, |&c| {
        moves(free, c).map(|(to, d)| (to, if d { Octile(0, 1) } else { Octile(1, 0) }))
    });
    let mut out = Array2::from_elem(free.raw_dim(), None);
    out[goal] = Some(0.0);
    for (cell, (_, cost)) in reached {
        out[cell] = Some(cost.value());
    }
    out
}

/// Asserts that `distance(cell)` matches the oracle everywhere, within `tolerance`.
pub fn assert_matches(
    what: &str,
    oracle: &Array2<Option<f64>>,
    tolerance: f64,
    distance: impl Fn((usize, usize)) -> Option<f64>,
) {
    for (cell, expected) in oracle.indexed_iter() {
        let got = distance(cell);
        match (expected, got) {
            (Some(e), Some(g)) => assert!(
                (e - g).abs() <= tolerance,
                "{what}: cell {cell:?}: {g} but Dijkstra says {e}"
            ),
            (None, None) => {}
            _ => panic!("{what}: cell {cell:?}: reachability differs ({got:?} vs {expected:?})"),
        }
    }
}
