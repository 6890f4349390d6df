//! Cellular automata on the engine: known facts of Life and of elementary rule 90.

use cnn_core::{
    ActiveSet, Boundary, Execution, FnRule, LocalRule, Moore, Stepper, Synchronous, Window,
};
use ndarray::{Array1, Array2, s};

/// Conway's Life (B3/S23) as a closure rule; tap 4 of the 3×3 Moore window is the centre.
fn life() -> impl LocalRule<bool> + Clone {
    FnRule::new(
        Moore(1).offsets(2).unwrap(),
        |alive: bool, w: &Window<'_, bool>| {
            let n = w.iter().filter(|&b| b).count() - usize::from(alive);
            n == 3 || (alive && n == 2)
        },
    )
}

fn board(rows: usize, cols: usize, live: &[(usize, usize)]) -> Array2<bool> {
    let mut b = Array2::from_elem((rows, cols), false);
    for &c in live {
        b[c] = true;
    }
    b
}

#[test]
fn blinker_has_period_two() {
    let start = board(5, 5, &[(2, 1), (2, 2), (2, 3)]);
    let mut sim = Synchronous::new(
        life(),
        start.clone(),
        Boundary::Fixed(false),
        Execution::Serial,
    )
    .unwrap();
    sim.step();
    assert_eq!(sim.state(), board(5, 5, &[(1, 2), (2, 2), (3, 2)]).view());
    sim.step();
    assert_eq!(sim.state(), start.view());
}

#[test]
fn block_is_still() {
    let start = board(4, 4, &[(1, 1), (1, 2), (2, 1), (2, 2)]);
    let mut sim = ActiveSet::new(life(), start.clone(), Boundary::Fixed(false)).unwrap();
    assert_eq!(sim.step(), 0.0);
    assert_eq!(sim.state(), start.view());
}

#[test]
fn glider_moves_one_one_every_four_generations_on_a_torus() {
    // The glider that travels south-east.
    let glider = [(0, 1), (1, 2), (2, 0), (2, 1), (2, 2)];
    let start = board(8, 8, &glider);
    for exec in [Execution::Serial, Execution::Parallel] {
        let mut sim = Synchronous::new(life(), start.clone(), Boundary::Periodic, exec).unwrap();
        for lap in 1..=8 {
            for _ in 0..4 {
                sim.step();
            }
            let moved: Vec<_> = glider
                .iter()
                .map(|&(i, j)| ((i + lap) % 8, (j + lap) % 8))
                .collect();
            assert_eq!(
                sim.state(),
                board(8, 8, &moved).view(),
                "after {} generations",
                4 * lap
            );
        }
        // Eight laps of (1, 1) bring it home on an 8×8 torus.
        assert_eq!(sim.state(), start.view());
    }
}

/// An elementary automaton by Wolfram number, over the 1-D window (left, centre, right).
fn elementary(number: u8) -> impl LocalRule<bool> + Clone {
    FnRule::new(
        Moore(1).offsets(1).unwrap(),
        move |_: bool, w: &Window<'_, bool>| {
            let index = (u8::from(w.get(0)) << 2) | (u8::from(w.get(1)) << 1) | u8::from(w.get(2));
            (number >> index) & 1 == 1
        },
    )
}

#[test]
fn rule_90_from_one_cell_has_two_to_the_popcount_live_cells() {
    let generations = 100;
    let width = 2 * generations + 3;
    let mut start = Array1::from_elem(width, false);
    start[width / 2] = true;
    let mut sim = ActiveSet::new(elementary(90), start, Boundary::Fixed(false)).unwrap();
    for n in 1..=generations {
        sim.step();
        let population = sim.state().iter().filter(|&&b| b).count();
        assert_eq!(population, 1 << (n as u32).count_ones(), "generation {n}");
    }
    // Sierpiński: generation 2^k is exactly two cells, 2^k away from the seed on each side.
    let mut sim = Synchronous::new(
        elementary(90),
        Array1::from_iter((0..width).map(|i| i == width / 2)),
        Boundary::Fixed(false),
        Execution::Serial,
    )
    .unwrap();
    for _ in 0..64 {
        sim.step();
    }
    let live: Vec<usize> = sim
        .state()
        .iter()
        .enumerate()
        .filter(|p| *p.1)
        .map(|p| p.0)
        .collect();
    assert_eq!(live, vec![width / 2 - 64, width / 2 + 64]);
    assert!(sim.state().slice(s![..width / 2 - 64]).iter().all(|&b| !b));
}

/// One serial step of `rule` from a zero lattice of `shape`, dead (0) beyond the edge.
fn one_step(rule: impl LocalRule<f64>, shape: (usize, usize)) -> Array2<f64> {
    let mut sim = Synchronous::new(
        rule,
        Array2::zeros(shape),
        Boundary::Fixed(0.0),
        Execution::Serial,
    )
    .unwrap();
    sim.step();
    sim.state().to_owned()
}

/// A space-variant rule reads its own map through `Window::read`, whatever the map's
/// layout: each cell becomes its entry of the map, checked against the map by coordinates.
#[test]
fn a_rule_reads_its_space_variant_map_in_any_layout() {
    let rows = 3;
    let cols = 5;
    let map = Array2::from_shape_fn((rows, cols), |(i, j)| (10 * i + j) as f64);
    // The same values stored column-major: a transposed buffer, not standard layout.
    let stored = Array2::from_shape_fn((cols, rows), |(j, i)| (10 * i + j) as f64);
    let transposed = stored.t();
    assert!(transposed.as_slice().is_none());
    for view in [map.view(), transposed] {
        let rule = FnRule::new(
            Moore(1).offsets(2).unwrap(),
            |_: f64, w: &Window<'_, f64>| w.read(&view).unwrap_or(f64::NAN),
        );
        let state = one_step(rule, (rows, cols));
        for ((i, j), &v) in state.indexed_iter() {
            assert_eq!(v, (10 * i + j) as f64, "cell {:?}", (i, j));
        }
        // The window knows its cell's coordinates as well.
        let rule = FnRule::new(
            Moore(1).offsets(2).unwrap(),
            |_: f64, w: &Window<'_, f64>| {
                let index = w.index();
                (10 * index[0] + index[1]) as f64
            },
        );
        assert_eq!(one_step(rule, (rows, cols)), state);
    }
    // A map of another shape is not read, not even where a cell's position would fit it.
    let small = Array2::<f64>::zeros((2, 2));
    let rule = FnRule::new(
        Moore(1).offsets(2).unwrap(),
        |_: f64, w: &Window<'_, f64>| w.read(&small.view()).map_or(-1.0, |_| 1.0),
    );
    let state = one_step(rule, (rows, cols));
    assert!(state.iter().all(|&v| v == -1.0), "{state}");
}

/// A row rule sees the lattice's shape and each row's coordinates: every cell becomes the
/// number of its row, written a row at a time.
#[test]
fn a_row_rule_knows_where_its_row_is() {
    struct RowNumber(cnn_core::Offsets);
    impl LocalRule<f64> for RowNumber {
        fn neighbourhood(&self) -> &cnn_core::Offsets {
            &self.0
        }
        fn next(&self, _: f64, w: &Window<'_, f64>) -> f64 {
            w.index()[0] as f64
        }
        fn next_row(&self, _: &[f64], row: &cnn_core::RowWindow<'_, f64>, out: &mut [f64]) {
            assert_eq!(row.shape(), &[4, 6]);
            assert_eq!(row.len(), 6);
            let index = row.cell(0).index();
            assert_eq!(index[1], 0);
            out.fill(index[0] as f64);
        }
    }
    let state = one_step(RowNumber(cnn_core::Offsets::moore_3x3()), (4, 6));
    assert_eq!(state, Array2::from_shape_fn((4, 6), |(i, _)| i as f64));
}
