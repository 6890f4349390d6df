//! Independent oracles and proptest generators shared by the tests of the `cnn` crates: an
//! exact octile Dijkstra over `pathfinding` (costs kept as integer pairs, so that the oracle
//! shares no floating-point arithmetic with the engine), Conway's Life in plain loops, random
//! occupancy maps, lattice shapes and lattices, and an allocator that counts bytes
//! ([`counting`]). A dev-dependency only; nothing here is part of the engine.
#![deny(unsafe_code)]
#![allow(missing_docs, clippy::unwrap_used)]

#[allow(unsafe_code)]
pub mod counting;

use ndarray::{Array2, ArrayD, IxDyn};
use proptest::prelude::*;
use rand_xoshiro::SplitMix64;
use rand_xoshiro::rand_core::{RngCore, SeedableRng};
use std::cmp::Ordering;
use std::ops::Add;

/// A random lattice shape with 1 to 3 axes, each of extent 1..=max.
pub fn arbitrary_shape(max_ndim: usize, max_extent: usize) -> impl Strategy<Value = Vec<usize>> {
    prop::collection::vec(1..=max_extent, 1..=max_ndim)
}

/// A random f64 lattice of the given shape with values in `lo..hi`.
pub fn arbitrary_lattice(
    shape: Vec<usize>,
    lo: f64,
    hi: f64,
) -> impl Strategy<Value = ArrayD<f64>> {
    let n: usize = shape.iter().product();
    prop::collection::vec(lo..hi, n)
        .prop_map(move |v| ArrayD::from_shape_vec(IxDyn(&shape), v).unwrap())
}

/// The seeded generator of test and bench data: rand_xoshiro's SplitMix64 (Steele, Lea and
/// Flood, 2014), the same generator as the planner's. A seed gives the same sequence on
/// every machine, so that a bench measures the same map in every sitting and a failing test
/// can be replayed.
#[derive(Debug, Clone)]
pub struct Rng(SplitMix64);

impl Rng {
    /// The generator seeded with `seed` (its state).
    pub fn new(seed: u64) -> Self {
        Rng(SplitMix64::seed_from_u64(seed))
    }

    /// The next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// A value in `0..n` (by remainder; `n` must be > 0).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    /// A value in [0, 1) from the top 53 bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A value in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// A value in [lo, hi) in `f32`, from the top 24 bits.
    pub fn uniform_f32(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A random occupancy map: `true` = free, with the given obstacle density in percent.
pub fn arbitrary_map(max_rows: usize, max_cols: usize) -> impl Strategy<Value = Array2<bool>> {
    (1..=max_rows, 1..=max_cols, 0u32..45).prop_flat_map(|(r, c, density)| {
        prop::collection::vec(prop::bool::weighted(f64::from(density) / 100.0), r * c)
            .prop_map(move |blocked| Array2::from_shape_fn((r, c), |(i, j)| !blocked[i * c + j]))
    })
}

/// A path cost `straight + diagonal·√2`, kept exact as a pair of counts so that the oracle
/// does not share the engine's floating-point arithmetic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Octile {
    pub straight: u32,
    pub diagonal: u32,
}

impl Octile {
    pub fn value(self) -> f64 {
        f64::from(self.straight) + f64::from(self.diagonal) * std::f64::consts::SQRT_2
    }
}

impl Add for Octile {
    type Output = Octile;
    fn add(self, o: Octile) -> Octile {
        Octile {
            straight: self.straight + o.straight,
            diagonal: self.diagonal + o.diagonal,
        }
    }
}

impl num_traits::Zero for Octile {
    fn zero() -> Self {
        Octile::default()
    }
    fn is_zero(&self) -> bool {
        *self == Octile::default()
    }
}

impl Ord for Octile {
    fn cmp(&self, o: &Self) -> Ordering {
        self.value()
            .total_cmp(&o.value())
            .then((self.straight, self.diagonal).cmp(&(o.straight, o.diagonal)))
    }
}

impl PartialOrd for Octile {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Distances from `goal` to every free cell by `pathfinding`'s Dijkstra, 8-connected, with
/// straight steps 1 and diagonal steps √2. With `corner_cutting == false` a diagonal step
/// needs both orthogonal cells beside it free (the Moving AI rule).
pub fn dijkstra(
    free: &Array2<bool>,
    goal: (usize, usize),
    corner_cutting: bool,
) -> Array2<Option<f64>> {
    let (rows, cols) = free.dim();
    let ok = |i: isize, j: isize| {
        i >= 0
            && j >= 0
            && (i as usize) < rows
            && (j as usize) < cols
            && free[(i as usize, j as usize)]
    };
    let successors = |&(i, j): &(usize, usize)| {
        let mut out = Vec::new();
        for di in -1isize..=1 {
            for dj in -1isize..=1 {
                if di == 0 && dj == 0 {
                    continue;
                }
                let (ni, nj) = (i as isize + di, j as isize + dj);
                if !ok(ni, nj) {
                    continue;
                }
                let diagonal = di != 0 && dj != 0;
                if diagonal
                    && !corner_cutting
                    && !(ok(i as isize + di, j as isize) && ok(i as isize, j as isize + dj))
                {
                    continue;
                }
                let cost = if diagonal {
                    Octile {
                        straight: 0,
                        diagonal: 1,
                    }
                } else {
                    Octile {
                        straight: 1,
                        diagonal: 0,
                    }
                };
                out.push(((ni as usize, nj as usize), cost));
            }
        }
        out
    };
    let reached = pathfinding::prelude::dijkstra_all(&goal, successors);
    let mut out = Array2::from_elem((rows, cols), None);
    out[goal] = Some(0.0);
    for (cell, (_, cost)) in reached {
        out[cell] = Some(cost.value());
    }
    out
}

/// What lies beyond the edge of a lattice, for the oracles below: written here, apart from
/// the engine's `Boundary`, so that the tests compare the engine with an independent reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Edge {
    /// A constant value.
    Fixed(f64),
    /// The nearest edge cell (zero flux).
    Clamp,
    /// The opposite side (a torus).
    Wrap,
}

/// The value of `a` at `(r, c)`, or what `edge` puts there when the cell is outside.
pub fn at(a: ndarray::ArrayView2<'_, f64>, r: isize, c: isize, edge: Edge) -> f64 {
    let (h, w) = (a.nrows() as isize, a.ncols() as isize);
    if (0..h).contains(&r) && (0..w).contains(&c) {
        return a[(r as usize, c as usize)];
    }
    match edge {
        Edge::Fixed(v) => v,
        Edge::Clamp => a[(r.clamp(0, h - 1) as usize, c.clamp(0, w - 1) as usize)],
        Edge::Wrap => a[(r.rem_euclid(h) as usize, c.rem_euclid(w) as usize)],
    }
}

/// One generation of Conway's Life (B3/S23) on `board`, every cell beyond the edge dead:
/// plain loops over the eight neighbours, independent of the engine's automata.
pub fn life_generation(board: ndarray::ArrayView2<'_, bool>) -> Array2<bool> {
    let (h, w) = (board.nrows() as isize, board.ncols() as isize);
    Array2::from_shape_fn(board.raw_dim(), |(r, c)| {
        let mut n = 0;
        for dr in -1..=1isize {
            for dc in -1..=1isize {
                let (rr, cc) = (r as isize + dr, c as isize + dc);
                if (dr, dc) != (0, 0)
                    && (0..h).contains(&rr)
                    && (0..w).contains(&cc)
                    && board[(rr as usize, cc as usize)]
                {
                    n += 1;
                }
            }
        }
        n == 3 || (board[(r, c)] && n == 2)
    })
}

/// `generations` generations of [`life_generation`].
pub fn life(board: ndarray::ArrayView2<'_, bool>, generations: usize) -> Array2<bool> {
    let mut board = board.to_owned();
    for _ in 0..generations {
        board = life_generation(board.view());
    }
    board
}

/// A directory of a test's own under the system's temporary directory,
/// `cnn-{label}-{process id}`, made empty and removed when dropped, so that tests running at
/// once never see each other's files and none are left behind. A test that panics keeps its
/// directory for inspection and says where it is.
#[derive(Debug)]
pub struct Scratch(std::path::PathBuf);

impl Scratch {
    pub fn new(label: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("cnn-{label}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    /// The directory.
    pub fn path(&self) -> &std::path::Path {
        &self.0
    }

    /// A path inside the directory.
    pub fn join(&self, name: impl AsRef<std::path::Path>) -> std::path::PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept the failed test's files in {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
