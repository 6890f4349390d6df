//! Reproduces the figures of "Coordinating the motion of mobile robots using Cellular Neural
//! Network" on built-in maps that resemble them, and writes a PNG for every figure or stage and
//! a GIF for every scenario.
//!
//! ```text
//! cargo run --release --example paper [-- --out DIR]
//! ```
//!
//! The default DIR is `out/`. One line of progress is printed per scenario, then a summary.

mod common;

use cnn::planning::{
    AsciiMap, CommonGoal, Diagonals, Formation, GoalMotion, InFormation, RunReport, SimConfig,
    Simulator, Surround, Swarm,
};
use cnn::render::{self, Animation, Canvas};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Fig. 3: one robot, obstacles, a goal.
const FIG3: &str = "
    ........................
    ........................
    ...####.........####....
    ...####.........####....
    ...####....######.......
    ...........######.......
    ...........######....G..
    ..0.....................
    .......####.............
    .......####......####...
    .......####......####...
    ........................
";

/// Fig. 4: a team, a common goal in a room with grey obstacles.
const FIG4: &str = "
    0.........................
    ..........................
    1.......####..............
    ........####.......###....
    2.......####.......###....
    ...................###....
    3.............G...........
    ...........#####..........
    4..........#####..........
    ..........................
    5.......................6.
";

/// Fig. 5: a swarm forming behind its leader.
const FIG5: &str = "
    ............................
    .0.1........................
    ..2.3.......######..........
    .5..........######..........
    ......4.....######..........
    ............................
    ............................
    ....................####....
    ....................####..G.
    ............................
";

/// Figs. 6 and the other formations: open ground with a few blocks.
const OPEN: &str = "
    ................................
    .0.1............................
    ..2.3......####.................
    .5..............................
    ...........####.................
    ................................
    ................................
    ................................
    ................................
    ................................
    ........................G.......
    ................................
    ................................
    ................................
";

/// Fig. 7: a triangle that must squeeze through a narrow passage.
const FIG7: &str = "
    ..........................
    ..0.1.....................
    ...2.3....................
    ..5.......................
    ##########..##############
    ##########..##############
    ..........................
    ..........................
    ..........................
    ..........................
    ..........................
    ............G.............
    ..........................
    ..........................
";

/// A moving goal chased by the team.
const MOVING: &str = "
    0.........................
    ..........................
    1.........####............
    ..........####............
    2.........................
    ..........................
    3............G............
    ..........................
    ..................####....
    4.................####....
    ..........................
";

struct Summary {
    scenario: &'static str,
    robots: usize,
    report: RunReport,
}

/// Reproduces the paper's figures and scenarios, writes their pictures and animations, and
/// prints one summary line for each.
#[derive(clap::Parser)]
#[command(name = "paper")]
struct Args {
    /// Where the pictures go.
    #[arg(long, value_name = "DIR", default_value = "out")]
    out: PathBuf,
}

fn main() -> ExitCode {
    let args = match common::parse_args::<Args>("paper") {
        Ok(args) => args,
        Err(code) => return code,
    };
    match run(args.out) {
        Ok(summaries) => {
            let collisions: usize = summaries.iter().map(|s| s.report.collisions()).sum();
            print_summary(&summaries);
            if collisions == 0 {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        Err(e) => {
            eprintln!("paper: {e}");
            ExitCode::from(2)
        }
    }
}

type Result<T, E = Box<dyn std::error::Error>> = std::result::Result<T, E>;

fn run(out: PathBuf) -> Result<Vec<Summary>> {
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let started = Instant::now();
    let mut summaries = Vec::new();
    let paper = SimConfig::default()
        .with_diagonals(Diagonals::All)
        .with_max_ticks(400);

    // Fig. 3: the field of one robot, and its path.
    let t = Instant::now();
    let w = AsciiMap::parse(FIG3)?;
    let goal = w.goal.ok_or("fig. 3 has no goal")?;
    let mut sim = Simulator::new(&w.map, &w.robots, CommonGoal::new(goal), paper.clone())?;
    let frames = record(&mut sim, "Fig. 3: a single robot", 24)?;
    let field = sim.diffusion().solve_goal(goal)?;
    let cell = 24;
    let (mut plan, layout) =
        render::field_picture(&w.map, &field, "Fig. 3b: the diffusion field", cell);
    render::draw_trails(&mut plan, &layout, sim.trajectories(), sim.tick());
    render::draw_robots(&mut plan, &layout, &[w.robots[0]], &[false]);
    render::draw_goal(&mut plan, &layout, goal);
    let map_only = {
        let (mut c, l) = render::frame(&w.map, cell, "Fig. 3a: the map", 0);
        render::draw_map(&mut c, &l, &w.map);
        render::draw_robots(&mut c, &l, &[w.robots[0]], &[false]);
        render::draw_goal(&mut c, &l, goal);
        c
    };
    save(&map_only, &out, "fig3a_map.png")?;
    save(&plan, &out, "fig3b_field.png")?;
    save(
        &render::surface(&w.map, &field, "Fig. 3b: the field as a surface", 720),
        &out,
        "fig3b_surface.png",
    )?;
    save_gif(&frames, &out, "fig3_single.gif")?;
    summaries.push(done("fig. 3 single robot", &sim, t)?);

    // Fig. 4: a team with a common goal, before and after.
    let t = Instant::now();
    let w = AsciiMap::parse(FIG4)?;
    let goal = w.goal.ok_or("fig. 4 has no goal")?;
    let mut sim = Simulator::new(&w.map, &w.robots, CommonGoal::new(goal), paper.clone())?;
    let before = planned_paths(&sim, "Fig. 4a: a team, before", cell, false)?;
    let frames = record(&mut sim, "Fig. 4: a team, common goal", cell)?;
    save(&before, &out, "fig4a_team_before.png")?;
    save(
        &render::snapshot(&sim, sim.tick(), "Fig. 4b: a team, after", cell, false),
        &out,
        "fig4b_team_after.png",
    )?;
    save_gif(&frames, &out, "fig4_team.gif")?;
    summaries.push(done("fig. 4 team, common goal", &sim, t)?);

    // Fig. 5: a swarm behind its leader.
    let t = Instant::now();
    let w = AsciiMap::parse(FIG5)?;
    let goal = w.goal.ok_or("fig. 5 has no goal")?;
    let mut sim = Simulator::new(&w.map, &w.robots, Swarm::new(goal, 3), paper.clone())?;
    let start = planned_paths(&sim, "Fig. 5a: a swarm, the leader's path", cell, true)?;
    let frames = record(&mut sim, "Fig. 5: a swarm behind its leader", cell)?;
    stages(&frames, &out, "fig5", &["a", "b", "c"])?;
    save(&start, &out, "fig5a.png")?;
    save_gif(&frames, &out, "fig5_swarm.gif")?;
    summaries.push(done("fig. 5 swarm behind a leader", &sim, t)?);

    // Fig. 6: a chain formation.
    let w = AsciiMap::parse(OPEN)?;
    let goal = w.goal.ok_or("the open map has no goal")?;
    for (name, label, file, formation) in [
        (
            "fig. 6 chain formation",
            "Fig. 6: chain formation",
            "fig6",
            Formation::Chain,
        ),
        (
            "diamond formation",
            "Diamond formation",
            "diamond",
            Formation::Diamond,
        ),
        (
            "extended line formation",
            "Line formation",
            "line",
            Formation::Line,
        ),
    ] {
        let t = Instant::now();
        let behaviour = InFormation::new(goal, formation, 0.01);
        let mut sim = Simulator::new(&w.map, &w.robots, behaviour, paper.clone())?;
        let frames = record(&mut sim, label, cell)?;
        stages(&frames, &out, file, &["a", "b", "c", "d"])?;
        save_gif(&frames, &out, &format!("{file}.gif"))?;
        summaries.push(done(name, &sim, t)?);
    }

    // Fig. 7: a triangle through a narrow passage, forming again afterwards.
    let t = Instant::now();
    let w = AsciiMap::parse(FIG7)?;
    let goal = w.goal.ok_or("fig. 7 has no goal")?;
    let behaviour = InFormation::new(goal, Formation::Triangle, 0.01);
    let mut sim = Simulator::new(&w.map, &w.robots, behaviour, paper.clone())?;
    let frames = record(&mut sim, "Fig. 7: triangle formation", cell)?;
    stages(&frames, &out, "fig7", &["a", "b", "c", "d"])?;
    save_gif(&frames, &out, "fig7_triangle.gif")?;
    summaries.push(done("fig. 7 triangle, narrow passage", &sim, t)?);

    // A moving goal that the robots surround.
    let t = Instant::now();
    let w = AsciiMap::parse(MOVING)?;
    let start = w.goal.ok_or("the moving-goal map has no goal")?;
    let path: Vec<_> = (start.1 + 1..start.1 + 5)
        .map(|j| (start.0, j))
        .chain((start.0 + 1..start.0 + 4).map(|i| (i, start.1 + 4)))
        .collect();
    let behaviour = Surround::new(start, GoalMotion::Scripted { path, every: 2 }, 1);
    let mut sim = Simulator::new(&w.map, &w.robots, behaviour, paper.clone())?;
    let frames = record(&mut sim, "Surrounding a moving goal", cell)?;
    stages(&frames, &out, "moving_goal", &["a", "b", "c"])?;
    save_gif(&frames, &out, "moving_goal.gif")?;
    summaries.push(done("moving goal, surrounded", &sim, t)?);

    // One robot stops working; the others still form the chain.
    let t = Instant::now();
    let w = AsciiMap::parse(OPEN)?;
    let goal = w.goal.ok_or("the open map has no goal")?;
    let behaviour = InFormation::new(goal, Formation::Chain, 0.01);
    let mut sim = Simulator::new(&w.map, &w.robots, behaviour, paper.clone())?;
    sim.fail(2, 4)?;
    let frames = record(&mut sim, "Chain, one robot fails", cell)?;
    stages(&frames, &out, "failure", &["a", "b", "c"])?;
    save_gif(&frames, &out, "failure.gif")?;
    summaries.push(done("chain, one robot stops working", &sim, t)?);

    println!(
        "wrote the figures to {} in {:.1} s",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(summaries)
}

/// Runs the simulation to the end, keeping a frame for every tick.
fn record(sim: &mut Simulator, title: &str, cell: i64) -> Result<Vec<Canvas>> {
    let mut frames = vec![render::snapshot(
        sim,
        0,
        &format!("{title}, t = 0"),
        cell,
        false,
    )];
    loop {
        sim.step()?;
        frames.push(render::snapshot(
            sim,
            sim.tick(),
            &format!("{title}, t = {}", sim.tick()),
            cell,
            false,
        ));
        let report = sim.report();
        if report.settled() || report.steps >= 400 {
            return Ok(frames);
        }
    }
}

/// The start, with the paths planned on the common field (dotted): every robot's (fig. 4a),
/// or only the leader's (fig. 5a).
fn planned_paths(sim: &Simulator, title: &str, cell: i64, leader_only: bool) -> Result<Canvas> {
    let field = sim.goal_field().ok_or("no field")?;
    let plans: Vec<Vec<_>> = sim
        .positions()
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            if leader_only && Some(i) != sim.leader() {
                vec![p]
            } else {
                sim.diffusion().ascent(&field, p, 1000)
            }
        })
        .collect();
    let map = sim.diffusion().map();
    let (mut canvas, layout) = render::frame(map, cell, title, 0);
    render::draw_map(&mut canvas, &layout, map);
    render::draw_trails(&mut canvas, &layout, &plans, usize::MAX);
    render::draw_robots(&mut canvas, &layout, sim.positions(), &[]);
    render::draw_goal(&mut canvas, &layout, sim.goal());
    Ok(canvas)
}

/// Writes evenly spaced stages of a run (first and last included) as `{stem}{letter}.png`.
fn stages(frames: &[Canvas], out: &Path, stem: &str, letters: &[&str]) -> Result<()> {
    let last = frames.len() - 1;
    for (k, letter) in letters.iter().enumerate() {
        let tick = if letters.len() == 1 {
            last
        } else {
            k * last / (letters.len() - 1)
        };
        save(&frames[tick], out, &format!("{stem}{letter}.png"))?;
    }
    Ok(())
}

fn save(canvas: &Canvas, out: &Path, name: &str) -> Result<()> {
    canvas.save_png(&out.join(name))?;
    Ok(())
}

fn save_gif(frames: &[Canvas], out: &Path, name: &str) -> Result<()> {
    let (w, h) = frames
        .iter()
        .fold((0, 0), |(w, h), f| (w.max(f.width()), h.max(f.height())));
    let mut animation = Animation::new(w, h);
    for (k, f) in frames.iter().enumerate() {
        let last = k + 1 == frames.len();
        animation.push(f, if last { 200 } else { 25 });
    }
    animation.save_gif(&out.join(name))?;
    Ok(())
}

fn done(scenario: &'static str, sim: &Simulator, started: Instant) -> Result<Summary> {
    let report = sim.report();
    println!(
        "{scenario}: {} robots, {} steps, {} collisions, {} reached ({:.2} s)",
        report.robots.len(),
        report.steps,
        report.collisions(),
        report.reached(),
        started.elapsed().as_secs_f64()
    );
    Ok(Summary {
        scenario,
        robots: report.robots.len(),
        report,
    })
}

fn print_summary(rows: &[Summary]) {
    println!();
    println!(
        "{:<34} {:>6} {:>6} {:>10} {:>8} {:>15}",
        "scenario", "robots", "steps", "collisions", "reached", "formation error"
    );
    for s in rows {
        let error = s
            .report
            .formation_error
            .map_or("-".to_string(), |e| format!("{e:.3}"));
        println!(
            "{:<34} {:>6} {:>6} {:>10} {:>8} {:>15}",
            s.scenario,
            s.robots,
            s.report.steps,
            s.report.collisions(),
            format!("{}/{}", s.report.reached(), s.robots),
            error
        );
    }
}
