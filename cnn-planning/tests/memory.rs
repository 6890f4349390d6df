//! Memory limits checked from outside: an allocator that counts every byte the test thread
//! holds, against the limit a run was given and the peak it says it held.

use cnn_core::{Execution, MemoryLimit};
use cnn_planning::mapf::{Mapf, MapfConfig, MapfOutcome, Moves, Search};
use cnn_planning::strategy::map_with_free_cells;
use cnn_planning::{AsciiMap, CommonGoal, Ending, PlanningError, SimConfig, Simulator};
use cnn_testkit::counting::measured;
use proptest::prelude::*;

#[global_allocator]
static COUNTING: cnn_testkit::counting::Counting = cnn_testkit::counting::Counting;

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]

    /// Every run ends with an outcome, whatever its limits; what it holds, counted by the
    /// allocator, stays within its memory limit (beyond the instance's own tables and the
    /// plan's frame) and within the peak it reports; a plan it calls solved ends on the goals.
    #[test]
    fn every_run_ends_within_its_memory_limit(
        (map, cells) in map_with_free_cells(4..9, 4..9, 0.15, 10),
        robots in 1usize..=5,
        local in any::<bool>(),
        max_ticks in 1usize..60,
        max_nodes in prop_oneof![1usize..20, 1usize..3000],
        limit in prop_oneof![0u64..4_000, 0u64..400_000],
        seed in any::<u64>(),
    ) {
        let (starts, goals) = (&cells[..robots], &cells[5..5 + robots]);
        let Ok(mapf) = Mapf::new(&map, starts, goals, Moves::Four, Execution::Serial) else {
            return Ok(());
        };
        let search = if local { Search::Local } else { Search::Lacam };
        let config = MapfConfig::default()
            .with_search(search)
            .with_max_ticks(max_ticks)
            .with_max_nodes(max_nodes)
            .with_seed(seed)
            .with_memory_limit(MemoryLimit::bytes(mapf.bytes() as u64 + limit));
        let (plan, held) = measured(|| mapf.solve(&config, |_| {}));
        let frame = 16 * robots + 48;
        prop_assert!(
            held as u64 <= limit.max(frame as u64),
            "{:?}: held {} bytes, limit {} beyond the tables", plan.outcome, held, limit
        );
        prop_assert!(
            plan.memory >= mapf.bytes() as u64 + held as u64 - frame as u64,
            "reported {} < counted {} + tables {}", plan.memory, held, mapf.bytes()
        );
        prop_assert!(plan.memory <= config.memory.get().max((mapf.bytes() + frame) as u64));
        // What filled the limit is named exactly when the run ended there.
        prop_assert_eq!(plan.exceeded.is_some(), plan.outcome == MapfOutcome::MemoryLimit);
        match plan.outcome {
            MapfOutcome::Solved => {
                prop_assert_eq!(plan.positions(plan.ticks()).unwrap(), goals.to_vec());
                prop_assert_eq!(plan.solved(), robots);
            }
            MapfOutcome::TickLimit | MapfOutcome::NodeBudget | MapfOutcome::Impossible
            | MapfOutcome::MemoryLimit => {
                prop_assert!(plan.makespan().is_none() || plan.solved() == robots);
            }
            other => prop_assert!(false, "an outcome this test does not know: {:?}", other),
        }
    }
}

/// The memory limit decides the run: at the peak a run reports, the same run ends the same
/// way; a byte below it, it ends as `MemoryLimit`, with no figures.
#[test]
fn a_run_that_would_pass_its_limit_ends_with_a_named_outcome() {
    let world = AsciiMap::parse(
        "
        ..........
        .########.
        ..........
        .########.
        ..........
        ",
    )
    .unwrap();
    let starts: Vec<_> = (0..5).map(|k| (2 * (k % 3), k)).collect();
    let goals: Vec<_> = (0..5).map(|k| (2 * (2 - k % 3), 9 - k)).collect();
    let mapf = Mapf::new(&world.map, &starts, &goals, Moves::Four, Execution::Serial).unwrap();
    for search in [Search::Lacam, Search::Local] {
        let config = MapfConfig::default()
            .with_search(search)
            .with_max_ticks(500);
        let roomy = mapf.solve(&config, |_| {});
        let peak = MemoryLimit::bytes(roomy.memory);
        let exact = mapf.solve(&config.with_memory_limit(peak), |_| {});
        assert_eq!(exact, roomy, "{search:?}");
        let tight = MemoryLimit::bytes(roomy.memory - 1);
        let plan = mapf.solve(&config.with_memory_limit(tight), |_| {});
        assert_eq!(plan.outcome, MapfOutcome::MemoryLimit, "{search:?}");
        assert!(plan.memory <= tight.get(), "{search:?}: {}", plan.memory);
        assert_eq!((plan.makespan(), plan.sum_of_costs()), (None, None));
        let full = plan.exceeded.as_ref().unwrap();
        assert!(full.used + full.wanted > full.limit.get(), "{full:?}");
        assert!(full.to_string().contains(full.what), "{full}");
    }
    let solved = mapf.solve(&MapfConfig::default(), |_| {});
    assert_eq!(solved.outcome, MapfOutcome::Solved);
}

/// Tables that would pass the limit are refused before they are built, with the figures.
#[test]
fn tables_beyond_the_limit_are_refused_before_they_are_built() {
    let world = AsciiMap::parse("..........\n..........").unwrap();
    let (starts, goals) = ([(0, 0), (1, 0)], [(0, 9), (1, 9)]);
    let build = |limit| {
        Mapf::within(
            &world.map,
            &starts,
            &goals,
            Moves::Four,
            Execution::Serial,
            limit,
        )
    };
    // Two tables of 20 cells, 2 bytes a cell.
    assert!(build(MemoryLimit::bytes(80)).is_ok());
    let (refused, held) = measured(|| build(MemoryLimit::bytes(79)));
    let Err(e @ PlanningError::MemoryLimit { needed: 80, .. }) = refused else {
        panic!("{refused:?}");
    };
    assert!(
        e.to_string()
            .contains("2 goal fields of 20 free cells (2 × 10)"),
        "{e}"
    );
    assert!(held < 1000, "{held} bytes held to refuse");
}

/// A simulation whose trajectories would pass its limit stops before the tick that would,
/// and `step` past it is an error that changes nothing.
#[test]
fn a_simulation_stops_at_its_memory_limit() {
    let world = AsciiMap::parse(&format!("R{}G", ".".repeat(200))).unwrap();
    let goal = world.goal.unwrap();
    let limit = MemoryLimit::bytes(1000);
    let mut sim = Simulator::new(
        &world.map,
        &world.robots,
        CommonGoal::new(goal),
        SimConfig::default().with_memory_limit(limit),
    )
    .unwrap();
    let report = sim.run().unwrap();
    assert_eq!(report.outcome, Ending::MemoryLimit);
    // One robot and the goal's track, 16 bytes a tick each: the lists double from 1 to 16
    // cells (16 + 32 cells, held at once while they grow, would be 1 536 bytes).
    let ticks = sim.trajectories()[0].len();
    assert_eq!(ticks, 16);
    assert_eq!(report.steps + 1, ticks);
    let e = sim.step().unwrap_err();
    assert!(matches!(e, PlanningError::MemoryLimit { .. }), "{e}");
    assert_eq!(sim.tick(), report.steps);
    let roomy = Simulator::new(
        &world.map,
        &world.robots,
        CommonGoal::new(goal),
        SimConfig::default(),
    )
    .unwrap()
    .run()
    .unwrap();
    assert_eq!(roomy.outcome, Ending::Settled);
    assert_eq!(roomy.reached(), 1);
}
