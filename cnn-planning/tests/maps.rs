//! Map and scenario files: every shared file parses, and bad input names its line.
//!
//! A workspace test: it reads `../shared/data/movingai` beside the checkout, and is left out
//! of the published package.

use cnn_planning::{AsciiMap, GridMap, MapError, parse_scenarios};
use std::path::Path;

fn data() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/movingai"
    ))
}

#[test]
fn every_shared_map_and_scenario_parses() {
    let mut maps = 0;
    let mut rows = 0;
    for dir in ["dao", "mapf", "maze", "rooms"] {
        for entry in std::fs::read_dir(data().join(dir)).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            if name.ends_with(".map") {
                let map = GridMap::parse_movingai(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
                assert!(map.free_count() > 0, "{name}");
                maps += 1;
            } else if name.contains(".scen") {
                let scen = parse_scenarios(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
                assert!(!scen.is_empty());
                rows += scen.len();
            }
        }
    }
    assert_eq!(maps, 17);
    assert_eq!(rows, 13_162);
}

#[test]
fn arena_has_the_published_size_and_first_row() {
    let map =
        GridMap::parse_movingai(&std::fs::read_to_string(data().join("dao/arena.map")).unwrap())
            .unwrap();
    assert_eq!((map.rows(), map.cols()), (49, 49));
    let scen =
        parse_scenarios(&std::fs::read_to_string(data().join("dao/arena.map.scen")).unwrap())
            .unwrap();
    assert_eq!(scen.len(), 160);
    for row in &scen {
        assert!(map.is_free(row.start) && map.is_free(row.goal));
        assert_eq!(row.bucket, (row.optimal / 4.0).floor() as usize);
    }
}

const GOOD: &str = "type octile\nheight 2\nwidth 3\nmap\n.@.\nGTS\n";

#[test]
fn bad_maps_name_the_line() {
    assert_eq!(
        GridMap::parse_movingai("type octile\nheight 2\nwidth 3\nmap\n.@.\n.X.\n"),
        Err(MapError::UnknownCharacter {
            line: 6,
            column: 2,
            found: 'X'
        })
    );
    assert_eq!(
        GridMap::parse_movingai("type octile\nheight 2\nwidth 3\nmap\n.@.\n..\n"),
        Err(MapError::WrongWidth {
            line: 6,
            expected: 3,
            found: 2
        })
    );
    assert_eq!(
        GridMap::parse_movingai("type octile\nheight 3\nwidth 3\nmap\n.@.\n...\n"),
        Err(MapError::Truncated {
            line: 7,
            expected: 3,
            found: 2
        })
    );
    assert!(matches!(
        GridMap::parse_movingai("type octile\nheight x\nwidth 3\nmap\n"),
        Err(MapError::Header { line: 2, .. })
    ));
    assert!(matches!(
        GridMap::parse_movingai("type octile\nheight 1\nwidth 1\nmup\n."),
        Err(MapError::Header { line: 4, .. })
    ));
    assert!(matches!(
        GridMap::parse_movingai(""),
        Err(MapError::Header { .. })
    ));
    assert!(matches!(
        GridMap::parse_movingai("type octile\nheight 0\nwidth 3\nmap\n"),
        Err(MapError::Size { .. })
    ));
    assert!(matches!(
        GridMap::parse_movingai("type octile\nheight 999999999\nwidth 999999999\nmap\n"),
        Err(MapError::Size { .. })
    ));
    assert_eq!(
        GridMap::parse_movingai(&format!("{GOOD}...\n")),
        Err(MapError::TrailingText { line: 7 })
    );
    let map = GridMap::parse_movingai(&GOOD.replace('\n', "\r\n")).unwrap();
    assert_eq!(map.free_count(), 4);
    let message = MapError::UnknownCharacter {
        line: 6,
        column: 2,
        found: 'X',
    }
    .to_string();
    assert!(message.contains("line 6") && message.contains("'X'"));
}

#[test]
fn bad_scenarios_name_the_line() {
    let ok = "version 1\n0\tm.map\t3\t2\t0\t0\t2\t1\t2.41421356\n";
    let rows = parse_scenarios(ok).unwrap();
    assert_eq!(rows[0].start, (0, 0));
    assert_eq!(rows[0].goal, (1, 2));
    assert!(matches!(
        parse_scenarios("0\tm.map\t3\t2\t0\t0\t2\t1\t2.4\n"),
        Err(MapError::Header { line: 1, .. })
    ));
    assert!(matches!(
        parse_scenarios("version 1\n0\tm.map\t3\t2\t0\t0\t2\t1\n"),
        Err(MapError::Scenario { line: 2, .. })
    ));
    assert!(matches!(
        parse_scenarios("version 1\n0\tm.map\t3\t2\tx\t0\t2\t1\t2.4\n"),
        Err(MapError::Scenario { line: 2, .. })
    ));
    assert!(matches!(
        parse_scenarios("version 1\n0\tm.map\t3\t2\t0\t0\t2\t1\tNaN\n"),
        Err(MapError::Scenario { line: 2, .. })
    ));
    let outside = parse_scenarios("version 1\n\n0\tm.map\t3\t2\t0\t0\t3\t1\t2.4\n").unwrap_err();
    assert!(
        matches!(outside, MapError::Scenario { line: 3, .. }),
        "{outside}"
    );
}

#[test]
fn ascii_maps_read_markers_and_name_bad_lines() {
    let world = AsciiMap::parse("\n  1.#\n  0#G\n").unwrap();
    assert_eq!(world.robots, vec![(1, 0), (0, 0)]);
    assert_eq!(world.goal, Some((1, 2)));
    assert!(!world.map.is_free((1, 1)));
    assert_eq!(
        AsciiMap::parse("..\n.x\n"),
        Err(MapError::UnknownCharacter {
            line: 2,
            column: 2,
            found: 'x'
        })
    );
    assert_eq!(
        AsciiMap::parse("..\n...\n"),
        Err(MapError::WrongWidth {
            line: 2,
            expected: 2,
            found: 3
        })
    );
    assert_eq!(
        AsciiMap::parse("G.\n.G\n"),
        Err(MapError::Marker {
            marker: 'G',
            count: 2
        })
    );
    assert!(matches!(
        AsciiMap::parse("\n\n"),
        Err(MapError::Size { .. })
    ));
}

/// The first five of `random_starts(random-32-32-10, 50, seed 9, columns < 16)`, computed
/// outside the crate: SplitMix64 and the partial Fisher–Yates shuffle written again in
/// Python over the map file's free cells, in row-major order.
const GOLDEN_STARTS: [(usize, usize); 5] = [(22, 3), (24, 4), (8, 8), (25, 6), (0, 2)];

/// Where robots start: a `.scen` file's first rows, or seeded random cells.
#[test]
fn robots_start_from_scenarios_or_from_a_seed() {
    use cnn_planning::{MapOrigin, PlanningError, random_starts, read_scenarios, scenario_starts};
    let map = GridMap::from_file(data().join("mapf/random-32-32-10.map")).unwrap();
    assert_eq!(map.origin(), MapOrigin::MovingAi);
    let rows = read_scenarios(data().join("mapf/random-32-32-10-random-1.scen")).unwrap();
    let starts = scenario_starts(&rows, 20).unwrap();
    // The file's own columns, read here without the parser: `x y` of the start are the
    // fifth and sixth fields, and a cell is (row, col) = (y, x).
    let text = std::fs::read_to_string(data().join("mapf/random-32-32-10-random-1.scen")).unwrap();
    let from_text: Vec<(usize, usize)> = text
        .lines()
        .skip(1)
        .take(20)
        .map(|line| {
            let f: Vec<usize> = line
                .split('\t')
                .skip(4)
                .take(2)
                .map(|v| v.parse().unwrap())
                .collect();
            (f[1], f[0])
        })
        .collect();
    assert_eq!(starts, from_text);
    assert_eq!(starts[0], (6, 11));
    assert!(starts.iter().all(|&c| map.is_free(c)));
    assert!(matches!(
        scenario_starts(&rows, rows.len() + 1),
        Err(PlanningError::TooFewCells { .. })
    ));
    let mut twice = rows[..3].to_vec();
    twice.push(rows[1].clone());
    assert!(matches!(
        scenario_starts(&twice, 4),
        Err(PlanningError::SharedStart {
            first: 1,
            second: 3,
            ..
        })
    ));
    // The same seed gives the same distinct free cells, all accepted; another seed others.
    let left = |c: (usize, usize)| c.1 < 16;
    let a = random_starts(&map, 50, 9, left).unwrap();
    // Pinned: the same cells on every machine and in every release (SplitMix64 and a partial
    // Fisher–Yates shuffle are defined bit for bit).
    assert_eq!(a[..5], GOLDEN_STARTS);
    assert_eq!(a, random_starts(&map, 50, 9, left).unwrap());
    assert_ne!(a, random_starts(&map, 50, 10, left).unwrap());
    let distinct: std::collections::HashSet<_> = a.iter().collect();
    assert_eq!(distinct.len(), 50);
    assert!(a.iter().all(|&c| map.is_free(c) && left(c)));
    assert!(matches!(
        random_starts(&map, 10_000, 9, left),
        Err(PlanningError::TooFewCells { wanted: 10_000, .. })
    ));
    // A file that is not there names itself.
    match GridMap::from_file(data().join("no-such.map")) {
        Err(MapError::Io { path, .. }) => assert!(path.ends_with("no-such.map")),
        other => panic!("{other:?}"),
    }
}
