//! Cellular automata against Golly: seeded soups over several rules, densities, sizes, tori
//! and planes, with bgolly's population after every generation recorded in `tests/golly/`
//! (`tests/golly/regenerate.sh` remakes them with `bgolly`). Plus facts everyone knows:
//! still lifes, oscillator periods, the glider, the Gosper gun.

use cnn::Execution;
use cnn::life::Board;
use cnn::templates::{Pattern, Rule, Topology};
use std::path::Path;

fn golly_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golly"))
}

#[test]
fn populations_match_bgolly_generation_by_generation() {
    let mut cases = 0;
    for entry in std::fs::read_dir(golly_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "rle") {
            continue;
        }
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let pattern = Pattern::parse(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let rule = Rule::parse(pattern.rule.as_deref().unwrap()).unwrap();
        let topology = pattern.topology.unwrap();
        let expected: Vec<(usize, usize)> = std::fs::read_to_string(path.with_extension("pop"))
            .unwrap()
            .lines()
            .map(|l| {
                let (g, p) = l.split_once(": ").unwrap();
                (g.parse().unwrap(), p.parse().unwrap())
            })
            .collect();
        assert!(expected.len() > 50, "{name}: fixture too short");
        for exec in [Execution::Serial, Execution::Parallel] {
            let mut board = Board::new(&pattern, rule.clone(), topology, exec).unwrap();
            for &(generation, population) in &expected {
                while board.generation() < generation {
                    board.step();
                }
                assert_eq!(
                    board.population(),
                    population,
                    "{name}: generation {generation} ({exec:?})"
                );
            }
        }
        cases += 1;
    }
    assert_eq!(cases, 14);
}

fn board(rle: &str, torus: bool, w: usize, h: usize) -> Board {
    let p = Pattern::parse(rle).unwrap();
    let topology = if torus {
        Topology::Torus {
            width: w,
            height: h,
        }
    } else {
        Topology::Plane {
            width: w,
            height: h,
        }
    };
    Board::new(
        &p,
        Rule::parse("B3/S23").unwrap(),
        topology,
        Execution::Parallel,
    )
    .unwrap()
}

#[test]
fn still_lifes_stay_still() {
    for rle in [
        "x = 2, y = 2\n2o$2o!",
        "x = 4, y = 3\nb2o$o2bo$b2o!",
        "x = 3, y = 3\n2o$obo$bo!",
        "x = 4, y = 4\nb2o$o2bo$bobo$2bo!",
    ] {
        let mut b = board(rle, false, 12, 12);
        let start = b.cells().to_owned();
        for _ in 0..10 {
            b.step();
            assert_eq!(b.cells(), start.view(), "{rle}");
        }
    }
}

#[test]
fn oscillators_keep_their_periods() {
    let blinker = "x = 3, y = 1\n3o!";
    let pulsar = "x = 13, y = 13\n2b3o3b3o2$o4bobo4bo$o4bobo4bo$o4bobo4bo$2b3o3b3o2$2b3o3b3o$o4bobo4bo$o4bobo4bo$o4bobo4bo2$2b3o3b3o!";
    for (rle, period) in [(blinker, 2), (pulsar, 3)] {
        let mut b = board(rle, false, 21, 21);
        let start = b.cells().to_owned();
        for g in 1..=3 * period {
            b.step();
            assert_eq!(
                b.cells() == start.view(),
                g % period == 0,
                "period {period}, generation {g}"
            );
        }
    }
}

#[test]
fn a_glider_moves_one_one_every_four_generations() {
    let mut b = board("x = 3, y = 3\nbo$2bo$3o!", true, 20, 20);
    let start = b.cells().to_owned();
    for lap in 1..=5 {
        for _ in 0..4 {
            b.step();
        }
        let moved = ndarray::Array2::from_shape_fn((20, 20), |(i, j)| {
            start[((i + 20 - lap) % 20, (j + 20 - lap) % 20)]
        });
        assert_eq!(b.cells(), moved.view(), "after {} generations", 4 * lap);
    }
}

#[test]
fn the_gosper_gun_emits_a_glider_every_30_generations() {
    let gun = "x = 36, y = 9, rule = B3/S23
24bo$22bobo$12b2o6b2o12b2o$11bo3bo4b2o12b2o$2o8bo5bo3b2o$2o8bo3bob2o4bobo$10bo5bo7bo$11bo3bo$12b2o!";
    // On a plane large enough that no glider reaches the edge in 210 generations, the
    // population grows by one glider (5 cells) every 30 generations.
    let mut b = board(gun, false, 160, 160);
    let mut at = Vec::new();
    for g in 1..=210 {
        b.step();
        if g % 30 == 0 {
            at.push(b.population());
        }
    }
    for w in at.windows(2) {
        assert_eq!(w[1] - w[0], 5, "populations every 30 generations: {at:?}");
    }
}

#[test]
fn life_dt_of_the_engine_and_the_rule_data_agree() {
    // The rule as data (cnn-templates) against a closure written from B3/S23.
    let soup =
        Pattern::parse(&std::fs::read_to_string(golly_dir().join("life_torus_40x30.rle")).unwrap())
            .unwrap();
    let mut b = Board::new(
        &soup,
        Rule::parse("B3/S23").unwrap(),
        Topology::Torus {
            width: 40,
            height: 30,
        },
        Execution::Serial,
    )
    .unwrap();
    let by_hand = cnn::FnRule::new(
        cnn::Moore(1).offsets(2).unwrap(),
        |c: u8, w: &cnn::Window<'_, u8>| {
            let n = w.iter().map(u32::from).sum::<u32>() - u32::from(c);
            u8::from(n == 3 || (c == 1 && n == 2))
        },
    );
    let mut other = cnn::Synchronous::new(
        by_hand,
        b.cells().to_owned(),
        cnn::Boundary::Periodic,
        Execution::Serial,
    )
    .unwrap();
    for _ in 0..50 {
        b.step();
        cnn::Stepper::step(&mut other);
        assert_eq!(b.cells(), other.state());
    }
}
