//! Rules and RLE patterns as data.

use cnn_core::{ActiveSet, Boundary, Execution, Stepper, Synchronous};
use cnn_templates::{Elementary, Generations, LifeLike, Pattern, RleError, Rule, Topology};
use ndarray::{Array1, Array2};
use proptest::prelude::*;

#[test]
fn rules_parse_in_both_notations_and_errors_point_at_the_bad_character() {
    let life = LifeLike::parse("B3/S23").unwrap();
    for same in ["b3/s23", "B3S23", "23/3", " B3/S23 "] {
        assert_eq!(LifeLike::parse(same).unwrap(), life, "{same}");
    }
    assert_eq!(LifeLike::parse("B36/S23").unwrap().notation(), "B36/S23");
    assert_eq!(
        LifeLike::parse("B3678/S34678").unwrap().notation(),
        "B3678/S34678"
    );
    assert_eq!(LifeLike::parse("B2/S").unwrap().notation(), "B2/S");
    assert_eq!(LifeLike::parse("/2").unwrap().notation(), "B2/S");
    let e = LifeLike::parse("B3/S2x3").unwrap_err();
    assert_eq!(e.position, 6);
    assert!(e.to_string().contains("'x'"), "{e}");
    assert_eq!(LifeLike::parse("B39/S23").unwrap_err().position, 3);
    assert_eq!(LifeLike::parse("B3/T23").unwrap_err().position, 4);
    assert!(LifeLike::parse("23").is_err());
    let brain = Generations::parse("B2/S/C3").unwrap();
    assert_eq!((brain.states(), brain.notation().as_str()), (3, "B2/S/C3"));
    assert_eq!(Generations::parse("B2/S/C1").unwrap_err().position, 7);
    assert!(matches!(
        Rule::parse("B2/S/C3").unwrap(),
        Rule::Generations(_)
    ));
}

#[test]
fn brians_brain_cells_fire_then_rest_then_die() {
    // Two live cells side by side: each has one live neighbour, so they die (no S) and rest;
    // the four cells that see both fire (B2).
    let rule = Rule::parse("B2/S/C3").unwrap();
    let mut board = Array2::<u8>::zeros((6, 6));
    board[(2, 2)] = 1;
    board[(2, 3)] = 1;
    let mut sim = Synchronous::new(rule, board, Boundary::Fixed(0), Execution::Serial).unwrap();
    sim.step();
    let s = sim.state();
    assert_eq!((s[(2, 2)], s[(2, 3)]), (2, 2), "firing cells start to rest");
    assert_eq!(
        (s[(1, 2)], s[(1, 3)], s[(3, 2)], s[(3, 3)]),
        (1, 1, 1, 1),
        "cells seeing two fire"
    );
    sim.step();
    assert_eq!(sim.state()[(2, 2)], 0, "a resting cell dies");
}

#[test]
fn rule_90_from_one_cell_has_two_to_the_popcount_live_cells() {
    let n = 130;
    let mut start = Array1::<u8>::zeros(2 * n + 3);
    start[n + 1] = 1;
    let mut sim = ActiveSet::new(Elementary::new(90).unwrap(), start, Boundary::Fixed(0)).unwrap();
    for g in 1..=n {
        sim.step();
        assert_eq!(
            sim.state().iter().filter(|&&c| c == 1).count(),
            1 << (g as u32).count_ones(),
            "generation {g}"
        );
    }
}

#[test]
fn rle_reads_headers_comments_runs_and_bounded_grids() {
    let text = "#N Glider\n#C  two\nx = 3, y = 3, rule = B3/S23:T10,12\nbo$\n2bo$3o\n!\n";
    let p = Pattern::parse(text).unwrap();
    assert_eq!(
        p.comments,
        vec!["N Glider".to_string(), "C  two".to_string()]
    );
    assert_eq!(p.rule.as_deref(), Some("B3/S23"));
    assert_eq!(
        p.topology,
        Some(Topology::Torus {
            width: 10,
            height: 12
        })
    );
    assert_eq!(p.population(), 5);
    assert_eq!(p.cells.row(2).to_vec(), vec![1, 1, 1]);
    let p = Pattern::parse("x = 4, y = 3, rule = B36/S23:P20,20\n2o2$3bo!").unwrap();
    assert_eq!(
        p.topology,
        Some(Topology::Plane {
            width: 20,
            height: 20
        })
    );
    assert_eq!(p.cells.row(1).to_vec(), vec![0; 4]);
    assert_eq!(p.cells[(2, 3)], 1);
    let p = Pattern::parse("x = 2, y = 1\n.A!").unwrap();
    assert_eq!(p.cells.row(0).to_vec(), vec![0, 1]);
    assert_eq!(p.rule, None);
}

#[test]
fn rle_errors_give_line_and_column() {
    let e = |t: &str| Pattern::parse(t).unwrap_err();
    assert_eq!(
        e("x = 3, y = 3\nbo$2bz!"),
        RleError {
            line: 2,
            column: 6,
            problem: "unexpected 'z' in the pattern body".into()
        }
    );
    assert_eq!(e("x = 3, y = 1\n4o!").line, 2);
    assert!(e("x = 3, y = 1\n3o").problem.contains("'!'"));
    assert_eq!(e("bo$2bo!").line, 1);
    assert!(
        e("x = 3, y = 3, rule = B3/S23:Q4,4\nbo!")
            .problem
            .contains("bounded grid")
    );
    assert!(e("x = 4000000000, y = 3\nbo!").problem.contains("size"));
    assert!(
        e("x = 3, z = 3\nbo!")
            .problem
            .contains("unknown header key")
    );
    assert!(e("x = 3\nbo!").problem.contains("both x and y"));
}

fn arbitrary_pattern() -> impl Strategy<Value = Pattern> {
    (
        1usize..40,
        1usize..20,
        1u8..4,
        prop::option::of(prop::bool::ANY),
    )
        .prop_flat_map(|(w, h, states, grid)| {
            prop::collection::vec(prop_oneof![3 => Just(0u8), 2 => 1u8..=states], w * h).prop_map(
                move |cells| Pattern {
                    comments: vec!["C made by proptest".into()],
                    rule: Some(if states > 1 {
                        format!("B2/S/C{}", states + 1)
                    } else {
                        "B3/S23".into()
                    }),
                    topology: grid.map(|t| {
                        if t {
                            Topology::Torus {
                                width: w + 5,
                                height: h + 5,
                            }
                        } else {
                            Topology::Plane {
                                width: w,
                                height: h,
                            }
                        }
                    }),
                    cells: Array2::from_shape_vec((h, w), cells).unwrap(),
                },
            )
        })
}

proptest! {
    #[test]
    fn rle_round_trips(p in arbitrary_pattern()) {
        let text = p.write();
        prop_assert!(text.lines().all(|l| l.len() <= 70 || l.starts_with('#') || l.starts_with('x')), "{}", text);
        prop_assert_eq!(Pattern::parse(&text).unwrap(), p);
    }
}

/// A cell that is not a state of the rule (a 2 on a Life board, a 3 under C3) is refused by
/// every engine, naming the first such cell, instead of blinking under one and dying under
/// another.
#[test]
fn every_engine_refuses_cells_that_are_not_states_of_its_rule() {
    use cnn_core::{BitElementary, BitGenerations, BitLife, CoreError};
    let mut board = Array2::<u8>::zeros((6, 7));
    board[(2, 2)] = 1;
    board[(2, 3)] = 1;
    board[(3, 4)] = 2;
    let named = |r: Result<(), CoreError>, cell: Vec<usize>, value: f64, rule: &str| match r {
        Err(e @ CoreError::InvalidState { .. }) => {
            let CoreError::InvalidState {
                cell: c,
                value: v,
                rule: states,
            } = &e
            else {
                unreachable!()
            };
            assert_eq!((c, *v, states.as_str()), (&cell, value, rule), "{e}");
            assert!(e.to_string().contains(&format!("it must be {rule}")), "{e}");
        }
        other => panic!("expected InvalidState, got {other:?}"),
    };
    let life = LifeLike::conway();
    let fixed = Boundary::Fixed(0);
    let serial = Execution::Serial;
    named(
        Synchronous::new(life.clone(), board.clone(), fixed, serial).map(drop),
        vec![3, 4],
        2.0,
        "0 or 1",
    );
    named(
        ActiveSet::new(life.clone(), board.clone(), fixed).map(drop),
        vec![3, 4],
        2.0,
        "0 or 1",
    );
    named(
        Synchronous::new(Rule::Life(life.clone()), board.clone(), fixed, serial).map(drop),
        vec![3, 4],
        2.0,
        "0 or 1",
    );
    named(
        BitLife::new(board.view(), 1 << 3, (1 << 2) | (1 << 3), fixed, serial).map(drop),
        vec![3, 4],
        2.0,
        "0 or 1",
    );
    // The same board is fine for Brian's Brain (three states), a 3 is not.
    let brain = Generations::parse("B2/S/C3").unwrap();
    assert!(Synchronous::new(brain.clone(), board.clone(), fixed, serial).is_ok());
    assert!(BitGenerations::new(board.view(), 1 << 2, 0, 3, fixed, serial).is_ok());
    board[(5, 6)] = 3;
    named(
        Synchronous::new(brain, board.clone(), fixed, serial).map(drop),
        vec![5, 6],
        3.0,
        "0 to 2",
    );
    named(
        BitGenerations::new(board.view(), 1 << 2, 0, 3, fixed, serial).map(drop),
        vec![5, 6],
        3.0,
        "0 to 2",
    );
    // One dimension: the elementary rules.
    let mut row = Array1::<u8>::zeros(9);
    row[4] = 1;
    row[7] = 5;
    named(
        Synchronous::new(Elementary::new(90).unwrap(), row.clone(), fixed, serial).map(drop),
        vec![7],
        5.0,
        "0 or 1",
    );
    named(
        BitElementary::new(row.view(), 90, fixed, serial).map(drop),
        vec![0, 7],
        5.0,
        "0 or 1",
    );
    // set_cell is checked the same way, and leaves the state as it was.
    row[7] = 0;
    let mut sim = Synchronous::new(
        LifeLike::conway(),
        Array2::<u8>::zeros((4, 4)),
        fixed,
        serial,
    )
    .unwrap();
    named(sim.set_cell((1, 2), 7), vec![1, 2], 7.0, "0 or 1");
    assert_eq!(sim.view().sum(), 0);
}
