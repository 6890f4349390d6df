//! The planner on a map of your own: robots, a behaviour, a goal, and every robot's cell at
//! every tick written out.
//!
//! ```text
//! cargo run --release --example plan -- MAP.map --robots N --seed S \
//!     --behaviour goal|swarm|surround|chain|triangle|diamond|line --goal ROW,COL \
//!     --rule moving-ai|paper --csv OUT.csv [--gif OUT.gif] [--max-ticks T] [--scen FILE.scen] \
//!     [--reach STEPS] [--memory-limit BYTES]
//! ```
//!
//! Robots start on random free cells from which the goal can be reached (`--seed`), or on the
//! starts of the first N rows of a `.scen` file (`--scen`). The run shows its progress on
//! stderr, and at the end what became of the robots that did not reach their aim (and, for a
//! formation, of every follower); its last stdout line is exactly
//! `ticks T, reached R/N, collisions C`, the collisions counted from the trajectories.
//! stderr ends with the peak memory of the process (on Linux). `--memory-limit` (default
//! 2 GiB) bounds the trajectories kept, 16 bytes a robot a tick: a run that would pass it
//! ends there, says so, and exits 1.
//!
//! Exit codes: 0 when every robot reached its aim, 1 when some did not (the files are still
//! written), 2 for bad arguments or files (one line on stderr; no output file is left
//! half-written).

mod common;

use clap::Parser;
use cnn::planning::{
    Behaviour, CommonGoal, Coord, Diffusion, Ending, FollowerFate, Formation, GoalMotion, GridMap,
    InFormation, RunReport, SimConfig, Simulator, Surround, Swarm, check_scenario_map,
    count_collisions, random_starts, read_scenarios, scenario_starts,
};
use cnn::render;
use cnn::templates::{CellSize, DistanceTemplate, Metric};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Runs the planner of "Coordinating the motion of mobile robots using Cellular Neural
/// Network" on a Moving AI map. The last line of the output is
/// `ticks T, reached R/N, collisions C`.
#[derive(Parser)]
#[command(
    name = "plan",
    override_usage = "plan MAP.map [--robots N] [--seed S] \
[--behaviour goal|swarm|surround|chain|triangle|diamond|line] [--goal ROW,COL] \
[--rule moving-ai|paper] [--csv OUT.csv] [--gif OUT.gif] [--max-ticks T] [--scen FILE.scen] \
[--reach STEPS]"
)]
struct Args {
    /// The map (Moving AI format).
    #[arg(value_name = "MAP.map")]
    map: PathBuf,
    /// How many robots.
    #[arg(long, value_name = "N", default_value_t = 10, value_parser = at_least_one, allow_negative_numbers = true)]
    robots: usize,
    /// Seed of their random starts.
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
    /// Start them on the first N rows' starts of a scenario file instead.
    #[arg(long, value_name = "FILE.scen")]
    scen: Option<PathBuf>,
    /// goal, swarm, surround (an evading goal), or a formation: chain, triangle, diamond, line.
    #[arg(long, value_name = "B", default_value = "goal", value_parser = [
        "goal", "swarm", "surround", "chain", "triangle", "diamond", "line",
    ])]
    behaviour: String,
    /// The goal (default: the free cell nearest the centre).
    #[arg(long, value_name = "ROW,COL", value_parser = coord)]
    goal: Option<Coord>,
    /// moving-ai (default for .map files: no corner cutting) or paper (every diagonal).
    #[arg(long, value_name = "R", value_parser = ["moving-ai", "paper"])]
    rule: Option<String>,
    /// Every robot's cell at every tick: tick,robot,row,col.
    #[arg(long, value_name = "OUT.csv")]
    csv: Option<PathBuf>,
    /// An animation of the run (at most about 200 frames).
    #[arg(long, value_name = "OUT.gif")]
    gif: Option<PathBuf>,
    /// The longest run (default: one tick per free cell, at least 1000).
    #[arg(long, value_name = "T", value_parser = at_least_one, allow_negative_numbers = true)]
    max_ticks: Option<usize>,
    /// swarm, surround and formations: how far from the moving field's sources, in steps,
    /// robots ascend it; farther away they gather on a static field (default 32; `inf` for
    /// the paper's rule everywhere, which solves the field out to the farthest robot every
    /// tick).
    #[arg(long, value_name = "STEPS", allow_negative_numbers = true)]
    reach: Option<f64>,
    /// The most memory the trajectories may hold: bytes, or a number with K, M, G or T.
    #[arg(long, value_name = "BYTES", value_parser = common::memory_limit, default_value = "2G")]
    memory_limit: cnn::MemoryLimit,
}

fn at_least_one(v: &str) -> Result<usize, String> {
    v.parse::<usize>()
        .ok()
        .filter(|&n| n >= 1)
        .ok_or_else(|| format!("must be a whole number, at least 1, not {v:?}"))
}

fn coord(v: &str) -> Result<Coord, String> {
    v.split_once(',')
        .and_then(|(r, c)| Some((r.trim().parse().ok()?, c.trim().parse().ok()?)))
        .ok_or_else(|| format!("takes ROW,COL, not {v:?}"))
}

fn main() -> ExitCode {
    let args = match common::parse_args::<Args>("plan") {
        Ok(args) => args,
        Err(code) => return code,
    };
    let code = match run(&args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("plan: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(peak) = common::peak_memory() {
        eprintln!("plan: {peak}");
    }
    code
}

/// Runs the planner; whether every robot reached its aim.
fn run(args: &Args) -> Result<bool, String> {
    common::check_outputs(&[("--csv", &args.csv), ("--gif", &args.gif)])?;
    let map = GridMap::from_file(&args.map).map_err(|e| e.to_string())?;
    let mut config = match args.rule.as_deref() {
        None => SimConfig::for_map(&map),
        Some("moving-ai") => SimConfig::moving_ai(&map),
        Some("paper") => SimConfig::paper().with_max_ticks(SimConfig::moving_ai(&map).max_ticks),
        Some(other) => return Err(format!("--rule is moving-ai or paper, not {other:?}")),
    };
    if let Some(t) = args.max_ticks {
        config.max_ticks = t;
    }
    config.memory = args.memory_limit;
    let goal = match args.goal {
        Some(g) => g,
        None => central_free_cell(&map).ok_or("the map has no free cell")?,
    };
    // The goal's field under the chosen rule tells which cells can reach it.
    let distances = DistanceTemplate::new(cnn::Moore(1), Metric::Euclidean, CellSize::UNIT)
        .map_err(|e| e.to_string())?;
    let diffusion = Diffusion::new(&map, distances, config.diagonals).map_err(|e| e.to_string())?;
    let field = diffusion
        .solve_goal(goal)
        .map_err(|e| format!("--goal {},{}: {e}", goal.0, goal.1))?;
    let robots = match &args.scen {
        Some(path) => {
            let rows = read_scenarios(path).map_err(|e| e.to_string())?;
            let n = args.robots.min(rows.len());
            check_scenario_map(&rows[..n], &args.map, &map)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            scenario_starts(&rows, args.robots).map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => random_starts(&map, args.robots, args.seed, |c| {
            c != goal && field.path_length(c).is_some()
        })
        .map_err(|e| format!("--robots {}: {e}", args.robots))?,
    };
    let followers = args.robots.saturating_sub(1) as f64;
    let epsilon = 0.5 / (followers + 1.0);
    if args.reach.is_some() && args.behaviour == "goal" {
        return Err("--reach is for swarm, surround and the formations, not goal".into());
    }
    if let Some(r) = args.reach.filter(|r| r.is_nan() || *r <= 0.0) {
        return Err(format!(
            "--reach {r}: must be > 0 (inf for the paper's rule everywhere)"
        ));
    }
    let formation = |shape: Formation| {
        let f = InFormation::new(goal, shape, epsilon);
        Box::new(match args.reach {
            Some(r) => f.with_reach(r),
            None => f,
        })
    };
    let behaviour: Box<dyn Behaviour> = match args.behaviour.as_str() {
        "goal" => Box::new(CommonGoal::new(goal)),
        "swarm" => {
            let s = Swarm::new(goal, 3);
            Box::new(match args.reach {
                Some(r) => s.with_reach(r),
                None => s,
            })
        }
        "surround" => {
            // N_r must have room for the team: the smallest r with (2r + 1)² − 1 ≥ N.
            let radius = (1..)
                .find(|r| (2 * r + 1) * (2 * r + 1) > args.robots)
                .unwrap_or(1);
            let s = Surround::new(goal, GoalMotion::Evading { every: 2 }, radius);
            Box::new(match args.reach {
                Some(r) => s.with_reach(r),
                None => s,
            })
        }
        "chain" => formation(Formation::Chain),
        "triangle" => formation(Formation::Triangle),
        "diamond" => formation(Formation::Diamond),
        "line" => formation(Formation::Line),
        other => {
            return Err(format!(
                "--behaviour is goal, swarm, surround, chain, triangle, diamond or line, not {other:?}"
            ));
        }
    };
    let started = Instant::now();
    let mut sim = Simulator::new(&map, &robots, behaviour, config).map_err(|e| e.to_string())?;
    eprintln!(
        "plan: {} × {} map, {} robots, {}, goal {:?}, set up in {:.2} s",
        map.rows(),
        map.cols(),
        robots.len(),
        args.behaviour,
        goal,
        started.elapsed().as_secs_f64()
    );
    let mut last = Instant::now();
    let report = sim
        .run_with(|s| {
            if last.elapsed() > Duration::from_secs(1) {
                last = Instant::now();
                eprintln!(
                    "plan: tick {}, {} robots moved, {:.1} s",
                    s.tick(),
                    s.last_tick().moved,
                    started.elapsed().as_secs_f64()
                );
            }
            ControlFlow::Continue(())
        })
        .map_err(|e| e.to_string())?;
    let elapsed = started.elapsed().as_secs_f64();
    let outcome = match report.outcome {
        Ending::Settled => "settled".to_string(),
        Ending::TickLimit => format!("stopped at the tick limit ({})", sim.config().max_ticks),
        Ending::Stopped => "stopped".into(),
        Ending::Running => "running".into(),
        Ending::MemoryLimit => format!(
            "stopped at the memory limit ({}) of the trajectories",
            args.memory_limit
        ),
        _ => "stopped".into(),
    };
    println!(
        "{} after {} ticks in {:.2} s ({:.1} µs a tick)",
        outcome,
        report.steps,
        elapsed,
        1e6 * elapsed / report.steps.max(1) as f64
    );
    if report.outcome == Ending::MemoryLimit {
        eprintln!(
            "plan: the trajectories of {} robots over {} ticks filled the memory limit ({}) \
             with robots still moving: raise it with --memory-limit",
            robots.len(),
            report.steps,
            args.memory_limit
        );
    }
    if report.outcome == Ending::TickLimit {
        eprintln!(
            "plan: the run reached its tick limit ({}) with robots still moving: raise it with \
             --max-ticks",
            sim.config().max_ticks
        );
    }
    print_fates(&report);
    if let Some(path) = &args.csv {
        render::write_atomically(path, |out| sim.write_csv(out)).map_err(|e| e.to_string())?;
    }
    if let Some(path) = &args.gif {
        animate(&sim, path)?;
    }
    // Recounted from the trajectories, not taken from the simulator's report.
    let (vertex, swap) = count_collisions(sim.trajectories());
    println!(
        "ticks {}, reached {}/{}, collisions {}",
        report.steps,
        report.reached(),
        robots.len(),
        vertex + swap
    );
    Ok(report.reached() == robots.len())
}

/// What became of the robots, on stderr: how many reached their aim and why the others did
/// not; for a formation, the slots and every follower's fate.
fn print_fates(report: &RunReport) {
    // Why each robot that did not reach its aim did not, in this order: unreachable, walled
    // off, failed, or still waiting (stuck, or timed out); and of those waiting, how many
    // were beyond the reach.
    let (mut unreachable, mut walled, mut failed, mut waiting, mut beyond) = (0, 0, 0, 0, 0);
    for r in report.robots.iter().filter(|r| !r.reached) {
        if r.unreachable {
            unreachable += 1;
        } else if r.walled_off {
            walled += 1;
        } else if r.failed {
            failed += 1;
        } else {
            waiting += 1;
            beyond += usize::from(r.beyond_reach);
        }
    }
    let timed_out = matches!(report.outcome, Ending::TickLimit | Ending::MemoryLimit);
    eprintln!(
        "plan: robots: {} reached; not reached: {unreachable} unreachable, {walled} walled off \
         by other robots, {failed} failed, {waiting} {} ({beyond} of them beyond the reach)",
        report.reached(),
        if timed_out { "timed out" } else { "stuck" },
    );
    if beyond > 0 {
        eprintln!(
            "plan: robots beyond the reach gather on a static field and may wait behind others; \
             a larger --reach (inf: the paper's rule everywhere) lets them find the way round"
        );
    }
    let Some(f) = &report.formation else { return };
    let placed = f.slots.iter().filter(|s| s.cell.is_some()).count();
    let moved = f
        .slots
        .iter()
        .filter(|s| s.problem.is_some() && s.cell.is_some())
        .count();
    let fate =
        |want: fn(&FollowerFate) -> bool| f.followers.iter().filter(|(_, x)| want(x)).count();
    let replaced = f
        .followers
        .iter()
        .filter(
            |(_, x)| matches!(x, FollowerFate::InSlot { slot } if f.slots[*slot].problem.is_some()),
        )
        .count();
    eprintln!(
        "plan: formation: {} slots, {} moved off their ideal cell, {} dropped; error {:.3}",
        f.slots.len(),
        moved,
        f.slots.len() - placed,
        report.formation_error.unwrap_or(f64::NAN)
    );
    eprintln!(
        "plan: followers: {} in slot, {} re-placed, {} no slot, {} unreachable, {} walled off, \
         {} timed out, {} stuck, {} failed",
        fate(|x| matches!(x, FollowerFate::InSlot { .. })) - replaced,
        replaced,
        fate(|x| *x == FollowerFate::NoSlot),
        fate(|x| *x == FollowerFate::Unreachable),
        fate(|x| *x == FollowerFate::WalledOff),
        fate(|x| *x == FollowerFate::TimedOut),
        fate(|x| *x == FollowerFate::Stuck),
        fate(|x| *x == FollowerFate::Failed),
    );
    if let Some(t) = report.time_to_form {
        eprintln!("plan: formed from tick {t} on");
    }
    let mut took: Vec<usize> = f.regroupings.iter().filter_map(|r| r.ticks()).collect();
    took.sort_unstable();
    if !f.regroupings.is_empty() {
        eprintln!(
            "plan: after it first stood the formation broke {} times and formed again after \
             {} ticks at the median, {} at the most{}",
            f.regroupings.len(),
            took.get(took.len() / 2)
                .map_or("-".into(), |t| t.to_string()),
            took.last().map_or("-".into(), |t| t.to_string()),
            if took.len() < f.regroupings.len() {
                "; it was broken at the end"
            } else {
                ""
            }
        );
    }
}

/// The free cell nearest the centre of the map (Euclidean; ties by row, then column).
fn central_free_cell(map: &GridMap) -> Option<Coord> {
    let (ci, cj) = (map.rows() as f64 / 2.0, map.cols() as f64 / 2.0);
    map.free()
        .indexed_iter()
        .filter(|&(_, &f)| f)
        .map(|(c, _)| c)
        .min_by(|a, b| {
            let d = |c: &Coord| (c.0 as f64 - ci).powi(2) + (c.1 as f64 - cj).powi(2);
            d(a).total_cmp(&d(b)).then(a.cmp(b))
        })
}

fn animate(sim: &Simulator, path: &std::path::Path) -> Result<(), String> {
    let map = sim.diffusion().map();
    let cell = render::cell_size(map, 640);
    let ticks = sim.tick();
    let every = ticks.div_ceil(200).max(1);
    let first = render::snapshot(sim, 0, "t = 0", cell, false);
    let mut gif = render::Animation::new(first.width(), first.height());
    for t in (0..=ticks).step_by(every).chain([ticks]) {
        let frame = render::snapshot(sim, t, &format!("t = {t}"), cell, false);
        gif.push(&frame, 8);
    }
    gif.save_gif(path).map_err(|e| e.to_string())
}
