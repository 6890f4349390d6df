//! The bit-sliced automaton against the byte-per-cell engine: any outer-totalistic rule, any
//! width (words filled or not), torus and dead boundary, serial and parallel, bit for bit.

use cnn_core::strategy::free_mask;
use cnn_core::{
    BitGrid, BitLife, Boundary, CoreError, Execution, FnRule, Moore, Stepper, Synchronous, Window,
};
use ndarray::Array2;
use proptest::prelude::*;

fn bytes(birth: u16, survive: u16) -> impl Fn(u8, &Window<'_, u8>) -> u8 + Sync {
    move |c: u8, w: &Window<'_, u8>| {
        let n = w.iter().map(u32::from).sum::<u32>() - u32::from(c);
        let mask = if c == 1 { survive } else { birth };
        u8::from((mask >> n) & 1 == 1)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn bits_agree_with_bytes(
        soup in free_mask(3..40, 3..150, 0.6),
        birth in 0u16..512,
        survive in 0u16..512,
        torus in any::<bool>(),
        generations in 1usize..12,
    ) {
        let cells = soup.mapv(u8::from);
        let boundary = if torus { Boundary::Periodic } else { Boundary::Fixed(0) };
        let rule = FnRule::new(Moore(1).offsets(2).unwrap(), bytes(birth, survive));
        let mut reference = Synchronous::new(&rule, cells.clone(), boundary, Execution::Serial).unwrap();
        let mut serial = BitLife::new(cells.view(), birth, survive, boundary, Execution::Serial).unwrap();
        let mut parallel = BitLife::new(cells.view(), birth, survive, boundary, Execution::Parallel).unwrap();
        for g in 1..=generations {
            let before = reference.state().to_owned();
            reference.step();
            let changed = serial.step();
            parallel.step();
            prop_assert_eq!(changed, before != reference.state(), "generation {}", g);
            prop_assert_eq!(&serial.cells(), &reference.state().to_owned(), "generation {}", g);
            prop_assert_eq!(serial.grid(), parallel.grid());
        }
        prop_assert_eq!(serial.population(), reference.state().iter().filter(|&&c| c == 1).count());
        prop_assert_eq!(serial.generation(), generations);
    }
}

#[test]
fn the_grid_packs_and_unpacks() {
    let cells = Array2::from_shape_fn((3, 130), |(i, j)| u8::from((i * 7 + j) % 3 == 0));
    let grid = BitGrid::from_cells(cells.view()).unwrap();
    assert_eq!(
        (grid.rows(), grid.cols(), grid.words_per_row()),
        (3, 130, 3)
    );
    assert_eq!(grid.to_cells(), cells);
    assert_eq!(grid.population(), cells.iter().filter(|&&c| c == 1).count());
    assert!(!grid.get(3, 0) && !grid.get(0, 130));
    // Padding bits stay 0.
    assert_eq!(grid.words()[2] >> 2, 0);
}

#[test]
fn bad_lattices_and_boundaries_are_refused() {
    let small = Array2::<u8>::zeros((2, 8));
    assert!(matches!(
        BitLife::new(small.view(), 8, 12, Boundary::Periodic, Execution::Serial),
        Err(CoreError::NeighbourhoodTooWide {
            axis: 0,
            extent: 2,
            ..
        })
    ));
    BitLife::new(small.view(), 8, 12, Boundary::Fixed(0), Execution::Serial).unwrap();
    let e = BitLife::new(small.view(), 8, 12, Boundary::ZeroFlux, Execution::Serial).unwrap_err();
    assert!(matches!(e, CoreError::UnsupportedBoundary { .. }), "{e}");
    assert!(e.to_string().contains("ZeroFlux"));
    assert!(matches!(
        BitLife::new(
            Array2::<u8>::zeros((0, 4)).view(),
            8,
            12,
            Boundary::Fixed(0),
            Execution::Serial
        ),
        Err(CoreError::EmptyLattice { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// B3/S23 takes its own formula: it too agrees with the bytes.
    #[test]
    fn conway_agrees_with_bytes(soup in free_mask(3..70, 3..200, 0.6), torus in any::<bool>()) {
        let (birth, survive) = (1 << 3, 1 << 2 | 1 << 3);
        let cells = soup.mapv(u8::from);
        let boundary = if torus { Boundary::Periodic } else { Boundary::Fixed(0) };
        let rule = FnRule::new(Moore(1).offsets(2).unwrap(), bytes(birth, survive));
        let mut reference = Synchronous::new(&rule, cells.clone(), boundary, Execution::Serial).unwrap();
        let mut bits = BitLife::new(cells.view(), birth, survive, boundary, Execution::Parallel).unwrap();
        for _ in 0..8 {
            reference.step();
            bits.step();
        }
        prop_assert_eq!(bits.cells(), reference.state().to_owned());
    }
}

fn wolfram(number: u8) -> impl Fn(u8, &Window<'_, u8>) -> u8 + Sync {
    move |_: u8, w: &Window<'_, u8>| {
        let index = ((w.get(0) & 1) << 2) | ((w.get(1) & 1) << 1) | (w.get(2) & 1);
        (number >> index) & 1
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Every elementary rule as bits agrees with the byte engine, on rings and bounded lines
    /// of any length, serially and in parallel.
    #[test]
    fn elementary_bits_agree_with_bytes(
        line in prop::collection::vec(any::<bool>(), 3..3000),
        number in any::<u8>(),
        ring in any::<bool>(),
    ) {
        let cells = ndarray::Array1::from_iter(line.iter().map(|&b| u8::from(b)));
        let boundary = if ring { Boundary::Periodic } else { Boundary::Fixed(0) };
        let rule = FnRule::new(Moore(1).offsets(1).unwrap(), wolfram(number));
        let mut reference = Synchronous::new(&rule, cells.clone(), boundary, Execution::Serial).unwrap();
        let mut serial = cnn_core::BitElementary::new(cells.view(), number, boundary, Execution::Serial).unwrap();
        let mut parallel = cnn_core::BitElementary::new(cells.view(), number, boundary, Execution::Parallel).unwrap();
        for _ in 0..10 {
            reference.step();
            serial.step();
            parallel.step();
            prop_assert_eq!(serial.cells(), reference.state().to_owned());
            prop_assert_eq!(parallel.cells(), serial.cells());
        }
    }
}

/// A Generations rule written out a byte a cell: 0 dead, 1 alive, 2.. dying.
fn generations(birth: u16, survive: u16, states: u8) -> impl Fn(u8, &Window<'_, u8>) -> u8 + Sync {
    move |c: u8, w: &Window<'_, u8>| {
        let n = w.iter().filter(|&v| v == 1).count() - usize::from(c == 1);
        match c {
            0 => u8::from((birth >> n) & 1 == 1),
            1 if (survive >> n) & 1 == 1 => 1,
            1 if states > 2 => 2,
            1 => 0,
            k if k + 1 < states => k + 1,
            _ => 0,
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Every Generations rule as bit-planes agrees with the byte engine, serial and parallel.
    #[test]
    fn generations_bits_agree_with_bytes(
        soup in prop::collection::vec(any::<u8>(), 3 * 3..40 * 90),
        cols in 3usize..90,
        birth in 0u16..512,
        survive in 0u16..512,
        states in 2u8..20,
        torus in any::<bool>(),
    ) {
        let rows = (soup.len() / cols).max(3);
        prop_assume!(rows * cols <= soup.len());
        let cells = Array2::from_shape_fn((rows, cols), |(i, j)| soup[i * cols + j] % states);
        let boundary = if torus { Boundary::Periodic } else { Boundary::Fixed(0) };
        let rule = FnRule::new(Moore(1).offsets(2).unwrap(), generations(birth, survive, states));
        let mut reference = Synchronous::new(&rule, cells.clone(), boundary, Execution::Serial).unwrap();
        let mut serial = cnn_core::BitGenerations::new(cells.view(), birth, survive, states, boundary, Execution::Serial).unwrap();
        let mut parallel = cnn_core::BitGenerations::new(cells.view(), birth, survive, states, boundary, Execution::Parallel).unwrap();
        prop_assert_eq!(serial.cells(), cells.clone());
        for g in 1..=8 {
            reference.step();
            serial.step();
            parallel.step();
            prop_assert_eq!(&serial.cells(), &reference.state().to_owned(), "generation {}", g);
            prop_assert_eq!(parallel.cells(), serial.cells());
        }
        prop_assert_eq!(serial.population(), reference.state().iter().filter(|&&c| c == 1).count());
    }
}
