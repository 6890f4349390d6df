//! Multi-agent path finding on the MAPF benchmark: every robot its own goal.
//!
//! ```text
//! cargo run --release --example mapf -- MAP.map SCEN.scen --agents N --csv OUT.csv \
//!     [--moves 4|8] [--max-ticks T] [--search lacam|local] [--time-limit S] \
//!     [--refiner lns|lacam] [--memory-limit BYTES] [--no-swap] [--gif OUT.gif]
//! ```
//!
//! Agent k takes row k of the scen file (k < N). One diffusion field per goal comes from the
//! engine; PIBT moves the robots on those fields, inside LaCAM's search over configurations
//! (`--search local` runs PIBT alone). The CSV holds `tick,robot,row,col` for every robot at
//! every tick, tick 0 the scen file's starts. The last stdout line is exactly
//! `agents N, solved S/N, makespan M, sum of costs C`, with `-` for the makespan and the sum of
//! costs when not every agent reached its goal; the line before says what ended the run.
//! stderr ends with the peak memory of the process (on Linux).
//!
//! `--time-limit S` makes the search anytime: it keeps its first solution and refines it
//! until S seconds have passed since the run began, the fields' time included, as LaCAM3
//! counts its limit. `--refiner lns`, the default: guide paths that spread the agents out and
//! LaCAM again along them (the cheaper plan is kept), then large-neighbourhood search, groups
//! of agents planned again by SIPP, A* over safe intervals. `--refiner lacam`: LaCAM*, the
//! search continued. `--time-limit 0`, the default, returns the first solution. Each better
//! plan prints a progress line on stderr with the elapsed time, its sum of costs and the
//! lower bound; the line before the last says whether the plan was proved optimal (in the
//! sum of loss) before the time ran out, or that the memory limit cut its refinement short.
//!
//! `--memory-limit` (default 2 GiB; `512M`, `4G`, …) bounds what the goals' tables and the
//! search hold together: a run that would pass it before its first solution ends and says
//! so, with exit code 1; a refinement that would pass it is cut short, and the solved run
//! says so and exits 0. It never aborts for want of memory.
//!
//! Exit codes: 0 when every agent reached its goal, 1 when not (the search ran out of its
//! budget or its ticks, or proved that no plan exists), 2 for bad arguments or files (one line
//! on stderr; no output file is left half-written). A scen file made for another map (another
//! name or size) is a bad file.

mod common;

use clap::Parser;
use cnn::planning::mapf::{Mapf, MapfConfig, MapfOutcome, MapfPlan, Moves, Refiner, Search};
use cnn::planning::{Coord, GridMap, PlanningError, check_scenario_map, read_scenarios};
use cnn::render;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Plans paths for N robots with goals of their own (multi-agent path finding) on a map of
/// the MAPF benchmark. The last line of the output is
/// `agents N, solved S/N, makespan M, sum of costs C`.
#[derive(Parser)]
#[command(
    name = "mapf",
    override_usage = "mapf MAP.map SCEN.scen --agents N [--csv OUT.csv] [--moves 4|8] \
[--max-ticks T] [--search lacam|local] [--time-limit S] [--refiner lns|lacam] \
[--memory-limit BYTES] [--no-swap] [--gif OUT.gif]"
)]
struct Args {
    /// The map (Moving AI format).
    #[arg(value_name = "MAP.map")]
    map: PathBuf,
    /// The scenario: agent k takes row k.
    #[arg(value_name = "SCEN.scen")]
    scen: PathBuf,
    /// How many agents (at most the scen file's rows).
    #[arg(long, value_name = "N", value_parser = positive)]
    agents: usize,
    /// Every robot's cell at every tick: tick,robot,row,col.
    #[arg(long, value_name = "OUT.csv")]
    csv: Option<PathBuf>,
    /// An animation of the plan (at most about 200 frames).
    #[arg(long, value_name = "OUT.gif")]
    gif: Option<PathBuf>,
    /// 4-connected moves (the benchmark's) or 8 (the paper's).
    #[arg(long, value_name = "4|8", value_parser = moves, default_value = "4")]
    moves: Moves,
    /// The longest plan, in ticks.
    #[arg(long, value_name = "T", value_parser = positive, default_value_t = 10_000)]
    max_ticks: usize,
    /// lacam (complete) or local (PIBT alone).
    #[arg(long, value_name = "S", value_parser = search, default_value = "lacam")]
    search: Search,
    /// The most memory the tables and the search hold together: bytes, or a number with K,
    /// M, G or T.
    #[arg(long, value_name = "BYTES", value_parser = common::memory_limit, default_value = "2G")]
    memory_limit: cnn::MemoryLimit,
    /// The run's time in seconds, the fields' included: what is left after the first
    /// solution refines it; 0 returns the first solution.
    #[arg(long, value_name = "S", value_parser = seconds, default_value = "0")]
    time_limit: Duration,
    /// How the time limit refines the first solution: lns (guide paths, then groups of
    /// agents planned again) or lacam (LaCAM*, the search continued).
    #[arg(long, value_name = "R", value_parser = refiner, default_value = "lns")]
    refiner: Refiner,
    /// PIBT without the swap (agents facing each other in a corridor only push).
    #[arg(long)]
    no_swap: bool,
}

fn positive(v: &str) -> Result<usize, String> {
    v.parse::<usize>()
        .ok()
        .filter(|&n| n > 0)
        .ok_or_else(|| format!("takes a positive integer, not {v:?}"))
}

fn seconds(v: &str) -> Result<Duration, String> {
    v.parse::<f64>()
        .ok()
        .and_then(|s| Duration::try_from_secs_f64(s).ok())
        .ok_or_else(|| format!("takes a number of seconds, 0 or more, not {v:?}"))
}

fn refiner(v: &str) -> Result<Refiner, String> {
    match v {
        "lns" => Ok(Refiner::Lns),
        "lacam" => Ok(Refiner::Lacam),
        other => Err(format!("--refiner is lns or lacam, not {other:?}")),
    }
}

fn moves(v: &str) -> Result<Moves, String> {
    match v {
        "4" => Ok(Moves::Four),
        "8" => Ok(Moves::Eight),
        other => Err(format!("--moves is 4 or 8, not {other:?}")),
    }
}

fn search(v: &str) -> Result<Search, String> {
    match v {
        "lacam" => Ok(Search::Lacam),
        "local" => Ok(Search::Local),
        other => Err(format!("--search is lacam or local, not {other:?}")),
    }
}

fn main() -> ExitCode {
    let args = match common::parse_args::<Args>("mapf") {
        Ok(args) => args,
        Err(code) => return code,
    };
    let code = match run(&args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("mapf: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(peak) = common::peak_memory() {
        eprintln!("mapf: {peak}");
    }
    code
}

/// Runs the planner; whether every agent reached its goal.
fn run(args: &Args) -> Result<bool, String> {
    common::check_outputs(&[("--csv", &args.csv), ("--gif", &args.gif)])?;
    let map = GridMap::from_file(&args.map).map_err(|e| e.to_string())?;
    let rows = read_scenarios(&args.scen).map_err(|e| e.to_string())?;
    if rows.len() < args.agents {
        return Err(format!(
            "--agents {}: {} has only {} rows",
            args.agents,
            args.scen.display(),
            rows.len()
        ));
    }
    let rows = &rows[..args.agents];
    check_scenario_map(rows, &args.map, &map)
        .map_err(|e| format!("{}: {e}", args.scen.display()))?;
    let starts: Vec<Coord> = rows.iter().map(|r| r.start).collect();
    let goals: Vec<Coord> = rows.iter().map(|r| r.goal).collect();
    let started = Instant::now();
    let mapf = Mapf::within(
        &map,
        &starts,
        &goals,
        args.moves,
        cnn::Execution::Parallel,
        args.memory_limit,
    )
    .map_err(|e| match e {
        PlanningError::MemoryLimit { .. } => format!("{e} (--memory-limit)"),
        e => format!("{}: {e}", args.scen.display()),
    })?;
    let (tables, bytes) = mapf.tables();
    eprintln!(
        "mapf: {} × {} map, {} agents, {} fields ({:.1} MiB) in {:.2} s",
        map.rows(),
        map.cols(),
        args.agents,
        tables,
        bytes as f64 / (1 << 20) as f64,
        started.elapsed().as_secs_f64()
    );
    let config = MapfConfig::default()
        .with_search(args.search)
        .with_max_ticks(args.max_ticks)
        .with_memory_limit(args.memory_limit)
        .with_swap(!args.no_swap)
        .with_time_limit(args.time_limit.saturating_sub(started.elapsed()))
        .with_refiner(args.refiner);
    let mut last = Instant::now();
    let mut best = None;
    let unit = match args.search {
        Search::Local => "ticks",
        _ => "configurations",
    };
    let plan = mapf.solve(&config, |p| {
        let better = p.sum_of_costs.is_some() && p.sum_of_costs != best;
        if better || last.elapsed() > Duration::from_secs(1) {
            last = Instant::now();
            best = p.sum_of_costs;
            let soc = p
                .sum_of_costs
                .map_or(String::new(), |c| format!(", sum of costs {c}"));
            eprintln!(
                "mapf: {:.2} s, {} {unit}{soc}, lower bound {}",
                p.elapsed.as_secs_f64(),
                p.work,
                p.lower_bound
            );
        }
    });
    let filled = plan.exceeded.as_ref().map_or("-".to_string(), |e| {
        format!(
            "{} held {} and asked for {} more",
            e.what,
            cnn::show_bytes(e.used),
            cnn::show_bytes(e.wanted)
        )
    });
    let outcome = match plan.outcome {
        MapfOutcome::Solved => "solved".to_string(),
        MapfOutcome::TickLimit => format!("no plan within {} ticks", args.max_ticks),
        MapfOutcome::NodeBudget => format!(
            "the search ran out of configurations ({}) without a plan",
            config.max_nodes
        ),
        MapfOutcome::Impossible => {
            "the search tried every reachable configuration: no plan exists".to_string()
        }
        MapfOutcome::MemoryLimit => format!(
            "the run reached its memory limit of {} without a plan: {} (raise \
             --memory-limit{})",
            args.memory_limit,
            filled,
            match args.search {
                Search::Local => ", or lower --max-ticks",
                _ => "",
            }
        ),
        _ => "stopped".to_string(),
    };
    let outcome = match (plan.optimal, args.time_limit.is_zero()) {
        (true, _) => format!("{outcome}, proved optimal in the sum of loss"),
        (false, false) if plan.outcome == MapfOutcome::Solved && plan.exceeded.is_none() => {
            format!(
                "{outcome}, refined for {:.1} s",
                args.time_limit.as_secs_f64()
            )
        }
        _ => outcome,
    };
    // A refinement cut short by the memory limit is said, with the way out.
    let outcome = match (plan.outcome, &plan.exceeded) {
        (MapfOutcome::Solved, Some(_)) => format!(
            "{outcome}, its refinement cut short by the memory limit of {}: {filled} \
             (raise --memory-limit)",
            args.memory_limit
        ),
        _ => outcome,
    };
    println!(
        "{outcome} in {:.3} s; lower bound of the sum of costs {}; {} held at most",
        started.elapsed().as_secs_f64(),
        mapf.lower_bound(),
        cnn::show_bytes(plan.memory)
    );
    if let Some(path) = &args.csv {
        render::write_atomically(path, |out| plan.write_csv(out)).map_err(|e| e.to_string())?;
    }
    if let Some(path) = &args.gif {
        animate(&map, &plan, path)?;
    }
    let figure = |f: Option<usize>| f.map_or("-".to_string(), |v| v.to_string());
    println!(
        "agents {}, solved {}/{}, makespan {}, sum of costs {}",
        args.agents,
        plan.solved(),
        args.agents,
        figure(plan.makespan()),
        figure(plan.sum_of_costs())
    );
    Ok(plan.solved() == args.agents)
}

fn animate(map: &GridMap, plan: &MapfPlan, path: &std::path::Path) -> Result<(), String> {
    let cell = render::cell_size(map, 640);
    let ticks = plan.ticks();
    let every = ticks.div_ceil(200).max(1);
    let frame = |t: usize| {
        let (mut canvas, layout) = render::frame(map, cell, &format!("t = {t}"), 0);
        render::draw_map(&mut canvas, &layout, map);
        let positions = plan.positions(t).unwrap_or_default();
        render::draw_robots(
            &mut canvas,
            &layout,
            &positions,
            &vec![false; positions.len()],
        );
        canvas
    };
    let first = frame(0);
    let mut gif = render::Animation::new(first.width(), first.height());
    for t in (0..=ticks).step_by(every).chain([ticks]) {
        gif.push(&frame(t), 8);
    }
    gif.save_gif(path).map_err(|e| e.to_string())
}
