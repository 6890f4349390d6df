//! Runs a CNN template on an image (PNG, JPEG, TIFF, BMP or PGM): until stable, or to a time.
//!
//! ```text
//! cargo run --release --example apply -- --template NAME INPUT.png OUTPUT.tif
//! cargo run --release --example apply -- --tem FILE.tem INPUT.jpg OUTPUT.png
//! cargo run --release --example apply -- --list
//! cargo run --release --example apply -- --template EDGE --show
//! ```
//!
//! `--help` lists every option. Images: black = +1, white = −1, grays (luminance, 16 bits
//! kept) linear in between; the output's format follows its extension. It
//! prints the steps and the simulated time, and exits with code 2 and a one-line message on
//! any error; a run that does not settle writes nothing unless `--time` or `--max-steps`
//! asked for the state at a time.
//!
//! Memory: before the run, the program runs a few steps on two small images while an
//! allocator counts every byte, and the bytes a pixel it takes (40 for EDGE, up to about
//! 800 for the widest CANDY files) give the whole image's need, with the outputs a delayed
//! link keeps (`delay / dt + 2` images of 8 bytes a pixel). A run that would pass
//! `--memory-limit` (default 2 GiB) is refused then, with that figure (exit code 2), instead
//! of failing part way. stderr ends with the peak memory of the process (on Linux).

mod common;
#[path = "common/memory.rs"]
mod memory;

use clap::Parser;
use cnn::templates::{
    Delay, Initial, LIBRARY, Outcome, PixelMode, Program, Recipe, RunOptions, Sequence, TemFile,
    TemplateError, Until, read_image, side_by_side, tem::parse_boundary, write_image,
};
use cnn::{Boundaries, Boundary, Ended, Integrator};
use ndarray::{CowArray, Ix2};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Runs a Cellular Neural Network template on an image (PNG, JPEG, TIFF, BMP or PGM): until
/// stable, or to a time. Images: black = +1, white = −1, grays linear in between.
#[derive(Parser)]
#[command(
    name = "apply",
    override_usage = "apply (--template NAME | --tem FILE.tem) [INPUT OUTPUT] [OPTIONS] | --list"
)]
#[command(group(clap::ArgGroup::new("source").args(["template", "tem"])))]
struct Cli {
    /// A template of the library (--list shows them).
    #[arg(long, value_name = "NAME")]
    template: Option<String>,
    /// A CANDY template file: linear, nonlinear, difference-controlled, delayed, multi-layer,
    /// or a sequence of templates.
    #[arg(long, value_name = "FILE.tem")]
    tem: Option<PathBuf>,
    /// The input image: PNG, JPEG, TIFF, BMP or PGM, found from its content.
    #[arg(value_name = "INPUT")]
    input: Option<PathBuf>,
    /// Where the output goes, in the format its extension names (.png, .jpg, .tif, .bmp,
    /// .pgm).
    #[arg(value_name = "OUTPUT", requires = "input")]
    output: Option<PathBuf>,
    /// The initial state x(0): the second image of the logic operations, the marker of
    /// CONNECTIVITY and FIGREC; for any other template it replaces the template's own x(0)
    /// (a note says so).
    #[arg(long, value_name = "IMAGE")]
    initial: Option<PathBuf>,
    /// The boundary of state and input: fixed:V, zero-flux or periodic.
    #[arg(long, value_name = "B", value_parser = boundary, conflicts_with_all = ["state_boundary", "input_boundary"])]
    boundary: Option<Boundary<f64>>,
    /// The state's boundary alone.
    #[arg(long, value_name = "B", value_parser = boundary)]
    state_boundary: Option<Boundary<f64>>,
    /// The input's boundary alone.
    #[arg(long, value_name = "B", value_parser = boundary)]
    input_boundary: Option<Boundary<f64>>,
    /// The time step (default 0.1 for the library's templates; for a file, from its
    /// feedback: min(0.1, 0.3 / rho); --show prints it).
    #[arg(long, value_name = "DT", value_parser = positive)]
    dt: Option<f64>,
    /// The integrator: rk4 (the default), euler, or dopri5. With --dt 1, euler is the
    /// discrete map x(k+1) = the sum of the terms (PARITY and HISTOGR need it).
    #[arg(long, value_name = "NAME", value_parser = integrator)]
    integrator: Option<Integrator>,
    /// Stop when max |dx/dt| <= TOL (default 1e-4).
    #[arg(long, value_name = "TOL", value_parser = positive, conflicts_with = "time")]
    tolerance: Option<f64>,
    /// Write the state at time T instead of running until stable (with --until output:W,
    /// at time T or once the output holds for W, whichever comes first).
    #[arg(long, value_name = "T", value_parser = positive)]
    time: Option<f64>,
    /// The stop rule: settled (max |dx/dt| <= TOL), or output:W (settled, or no pixel's
    /// black-or-white output changed for W time units). By default the template's own:
    /// output:5 for templates whose state chatters for ever (MEDIAN), settled for the
    /// others; --show prints it.
    #[arg(long, value_name = "RULE", value_parser = until)]
    until: Option<Until>,
    /// The step limit; a run that reaches it writes the state then.
    #[arg(long, value_name = "N", value_parser = steps, conflicts_with = "time")]
    max_steps: Option<usize>,
    /// The threshold of THRESHOLD (black where the input > T).
    #[arg(long, value_name = "T", value_parser = finite, allow_negative_numbers = true)]
    threshold: Option<f64>,
    /// The layer of a multi-layer file to write (1-based; by default the file's active
    /// layer, or its last).
    #[arg(long, value_name = "K", value_parser = steps)]
    layer: Option<usize>,
    /// Write the output in grays instead of thresholding it at 0.
    #[arg(long)]
    gray: bool,
    /// Also write input | output side by side.
    #[arg(long, value_name = "IMAGE")]
    compare: Option<PathBuf>,
    /// Clamp input values outside [-1, 1] into it instead of refusing them.
    #[arg(long)]
    clamp: bool,
    /// Print A, B, z, x(0), the boundaries and the time step used.
    #[arg(long)]
    show: bool,
    /// The library's templates, one a line.
    #[arg(long)]
    list: bool,
    /// The most memory the run may take: bytes, or a number with K, M, G or T.
    #[arg(long, value_name = "BYTES", value_parser = common::memory_limit, default_value = "2G")]
    memory_limit: cnn::MemoryLimit,
}

enum Source {
    Named(String),
    File(PathBuf),
}

struct Args {
    source: Option<Source>,
    positional: Vec<PathBuf>,
    initial: Option<PathBuf>,
    boundary: Option<Boundary<f64>>,
    state_boundary: Option<Boundary<f64>>,
    input_boundary: Option<Boundary<f64>>,
    dt: Option<f64>,
    integrator: Option<Integrator>,
    tolerance: Option<f64>,
    time: Option<f64>,
    until: Option<Until>,
    max_steps: Option<usize>,
    threshold: Option<f64>,
    layer: Option<usize>,
    gray: bool,
    compare: Option<PathBuf>,
    clamp: bool,
    show: bool,
    list: bool,
    memory_limit: cnn::MemoryLimit,
}

impl From<Cli> for Args {
    fn from(c: Cli) -> Self {
        let source = match (c.template, c.tem) {
            (Some(name), _) => Some(Source::Named(name)),
            (None, Some(path)) => Some(Source::File(path)),
            (None, None) => None,
        };
        Args {
            source,
            positional: c.input.into_iter().chain(c.output).collect(),
            initial: c.initial,
            boundary: c.boundary,
            state_boundary: c.state_boundary,
            input_boundary: c.input_boundary,
            dt: c.dt,
            integrator: c.integrator,
            tolerance: c.tolerance,
            time: c.time,
            until: c.until,
            max_steps: c.max_steps,
            threshold: c.threshold,
            layer: c.layer,
            gray: c.gray,
            compare: c.compare,
            clamp: c.clamp,
            show: c.show,
            list: c.list,
            memory_limit: c.memory_limit,
        }
    }
}

fn boundary(v: &str) -> Result<Boundary<f64>, String> {
    let text = match v.strip_prefix("fixed:") {
        Some(value) => format!("fixed({value})"),
        None => v.to_string(),
    };
    parse_boundary(&text)
        .ok_or_else(|| format!("expected fixed:V, zero-flux or periodic, not {v:?}"))
}

fn integrator(v: &str) -> Result<Integrator, String> {
    match v {
        "euler" => Ok(Integrator::Euler),
        "rk4" => Ok(Integrator::Rk4),
        "dopri5" => Ok(Integrator::Dopri5),
        _ => Err(format!("expected euler, rk4 or dopri5, not {v:?}")),
    }
}

fn until(v: &str) -> Result<Until, String> {
    match v.split_once(':') {
        None if v == "settled" => Ok(Until::Settled),
        Some(("output", w)) => Ok(Until::OutputStable {
            window: positive(w)?,
            by: None,
        }),
        _ => Err(format!("expected settled or output:W, not {v:?}")),
    }
}

fn finite(v: &str) -> Result<f64, String> {
    v.parse::<f64>()
        .ok()
        .filter(|d| d.is_finite())
        .ok_or_else(|| format!("expected a number, not {v:?}"))
}

fn positive(v: &str) -> Result<f64, String> {
    finite(v)
        .ok()
        .filter(|&d| d > 0.0)
        .ok_or_else(|| format!("expected a positive number, not {v:?}"))
}

fn steps(v: &str) -> Result<usize, String> {
    v.parse::<usize>()
        .ok()
        .filter(|&n| n > 0)
        .ok_or_else(|| format!("expected a positive whole number, not {v:?}"))
}

/// What a run runs: one program, or a file's sequence of templates.
enum Job {
    One(Program),
    Sequence(Sequence),
}

impl Job {
    fn programs(&self) -> Vec<&Program> {
        match self {
            Job::One(p) => vec![p],
            Job::Sequence(s) => s.stages.iter().map(|(p, _)| p).collect(),
        }
    }

    /// Applies `f` to every program.
    fn map(self, f: impl Fn(Program) -> Result<Program, String>) -> Result<Job, String> {
        Ok(match self {
            Job::One(p) => Job::One(f(p)?),
            Job::Sequence(mut s) => {
                for stage in &mut s.stages {
                    stage.0 = f(stage.0.clone())?;
                }
                Job::Sequence(s)
            }
        })
    }

    fn first(&self) -> &Program {
        match self {
            Job::One(p) => p,
            Job::Sequence(s) => &s.stages[0].0,
        }
    }
}

/// The program to run, and a name for messages.
fn program(args: &Args) -> Result<(String, Job), String> {
    match args
        .source
        .as_ref()
        .ok_or("give --template NAME or --tem FILE (--help lists the options)".to_string())?
    {
        Source::Named(name) => {
            let recipe = match args.threshold {
                Some(t) if name.eq_ignore_ascii_case("THRESHOLD") => {
                    Recipe::threshold(t).map_err(|e| e.to_string())?
                }
                Some(_) => {
                    return Err(format!(
                        "--threshold: {name} has no threshold (only THRESHOLD has)"
                    ));
                }
                None => Recipe::lookup(name).map_err(|e| e.to_string())?.clone(),
            };
            if args.layer.is_some() {
                return Err(format!("--layer: {} has one layer", recipe.name));
            }
            let program = recipe.program().map_err(|e| e.to_string())?;
            Ok((recipe.name.to_string(), Job::One(program)))
        }
        Source::File(path) => {
            if args.threshold.is_some() {
                return Err(
                    "--threshold is for the THRESHOLD template; a file carries its own z".into(),
                );
            }
            let (file, warnings) = TemFile::from_file_lenient(path).map_err(|e| e.to_string())?;
            for w in warnings {
                eprintln!("apply: warning: {}: {w}", path.display());
            }
            // A setting without an input beside a control template: say which input it reads.
            let no_input = file.setting().is_some_and(|s| s.input.trim() == "-");
            let control = file.blocks.iter().any(|b| {
                matches!(b, cnn::templates::tem::Block::Matrix(m)
                if m.kind.contains("control")
                    && m.rows.iter().flatten().any(|e| {
                        !matches!(e, cnn::templates::tem::Entry::Number(v) if *v == 0.0)
                    }))
            });
            if no_input && control {
                eprintln!(
                    "apply: note: {} says Input:- but has a control template; it reads INPUT as its input",
                    path.display()
                );
            }
            let mut sequence = file
                .sequence()
                .map_err(|e| format!("{}: {e}", path.display()))?;
            let name = path.display().to_string();
            for stage in &mut sequence.stages {
                stage.0 = stage.0.clone().with_name(name.clone());
            }
            let job = match sequence.stages.as_slice() {
                [(p, None)] => Job::One(p.clone()),
                _ => Job::Sequence(sequence),
            };
            let job = match args.layer {
                Some(k) => job.map(|p| {
                    let layers = p.layers().len();
                    p.with_result_layer(k - 1)
                        .map_err(|_| format!("--layer {k}: {name} has {layers} layers"))
                })?,
                None => job,
            };
            Ok((name, job))
        }
    }
}

fn show(job: &Job, options: &RunOptions, size: Option<(usize, usize)>) {
    if let Job::Sequence(s) = job {
        let order: Vec<String> = s.order().iter().map(|i| (i + 1).to_string()).collect();
        println!(
            "a sequence of {} templates, run in the order {}",
            s.stages.len(),
            order.join(" ")
        );
    }
    for (i, program) in job.programs().into_iter().enumerate() {
        if let Job::Sequence(s) = job {
            match s.stages[i].1 {
                Some(t) => println!("template {} (for time {t}):", i + 1),
                None => println!("template {} (until stable):", i + 1),
            }
        }
        // The boundaries actually used: the options' when given.
        let shown = match options.boundaries {
            Some(b) => program.clone().with_boundaries(b),
            None => program.clone(),
        };
        println!("{shown}");
    }
    let program = job.first();
    println!(
        "  dt = {} ({:?}), tolerance {}",
        options.dt, options.integrator, options.tolerance
    );
    match size.map(|(rows, cols)| (rows, cols, program.stop(rows, cols, options))) {
        Some((rows, cols, Ok(stop))) => println!("  stop: {stop} on this {cols} × {rows} image"),
        _ => println!("  stop: {}", program.until(options.until)),
    }
}

/// The bytes a pixel the histories of a job's delayed links reach: each keeps the outputs of
/// the steps within its delay, `delay / dt + 2` lattices of f64 (the largest stage's, for a
/// sequence).
fn history_per_pixel(job: &Job, dt: f64) -> f64 {
    job.programs()
        .iter()
        .map(|p| {
            p.layers()
                .iter()
                .flat_map(|l| &l.delayed)
                .map(|(_, _, delay)| {
                    let steps = match *delay {
                        Delay::Time(t) if !p.is_discrete() => t / dt,
                        Delay::Time(t) | Delay::Steps(t) => t,
                        // A kind of delay this example does not know: as long as the run.
                        _ => f64::INFINITY,
                    };
                    (steps.ceil() + 2.0) * 8.0
                })
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

fn run(args: Args) -> Result<(), String> {
    if args.list {
        for r in LIBRARY.iter() {
            println!("{:<14} {}", r.name, r.summary);
        }
        return Ok(());
    }
    let (name, mut job) = program(&args)?;
    if matches!(job, Job::Sequence(_)) && (args.time.is_some() || args.max_steps.is_some()) {
        return Err(format!(
            "{name} is a sequence of templates, each run for its own time: --time and --max-steps do not apply"
        ));
    }
    let boundaries = match (args.boundary, args.state_boundary, args.input_boundary) {
        (Some(b), _, _) => Some(Boundaries::both(b)),
        (None, None, None) => None,
        (None, s, i) => Some(Boundaries {
            state: s.unwrap_or(job.first().boundaries().state),
            input: i.unwrap_or(job.first().boundaries().input),
        }),
    };
    // A file's step comes from its template unless --dt says otherwise; the library's
    // recipes keep the 0.1 they were tested with.
    let dt = match (&args.source, args.dt) {
        (_, Some(dt)) => dt,
        (Some(Source::File(_)), None) => job
            .programs()
            .iter()
            .map(|p| p.suggested_dt())
            .fold(0.1, f64::min),
        _ => 0.1,
    };
    let mut options = RunOptions::default()
        .with_dt(dt)
        .with_tolerance(args.tolerance.unwrap_or(1e-4));
    if let Some(integrator) = args.integrator {
        options = options.with_integrator(integrator);
    }
    if let Some(n) = args.max_steps {
        options = options.with_max_steps(n);
    }
    if let Some(until) = args.until {
        options = options.with_until(until);
    }
    options = options.with_clamp(args.clamp);
    if let Some(b) = boundaries {
        options = options.with_boundaries(b);
    }
    let paths = match args.positional.as_slice() {
        [] if args.show => None,
        [input, output] => Some((input.clone(), output.clone())),
        _ => return Err("expected INPUT and OUTPUT (--help lists the options)".into()),
    };
    let Some((input_path, output_path)) = paths else {
        show(&job, &options, None);
        return Ok(());
    };
    let input = read_image(&input_path).map_err(|e| e.to_string())?;
    let initial = args
        .initial
        .as_ref()
        .map(|p| read_image(p))
        .transpose()
        .map_err(|e| e.to_string())?;
    if let Some(init) = &initial {
        if init.dim() != input.dim() {
            return Err(format!(
                "--initial is {} × {} but the input is {} × {}",
                init.ncols(),
                init.nrows(),
                input.ncols(),
                input.nrows()
            ));
        }
        let first = job.first().initial();
        if first != Initial::Second {
            eprintln!(
                "apply: note: {name} starts from {}; --initial replaces it",
                match first {
                    Initial::Constant(c) => format!("x(0) = {c}"),
                    _ => "x(0) = the input".to_string(),
                }
            );
            job = match job {
                Job::One(p) => Job::One(p.with_initial(Initial::Second)),
                Job::Sequence(mut s) => {
                    s.stages[0].0 = s.stages[0].0.clone().with_initial(Initial::Second);
                    Job::Sequence(s)
                }
            };
        }
    }
    if args.show {
        show(&job, &options, Some(input.dim()));
    }
    let (rows, cols) = input.dim();
    let mut need = memory::need(rows, cols, |n| {
        // A few steps on an n × n image that is half black, half white, and its second.
        let image = ndarray::Array2::from_shape_fn((n, n), |(i, j)| {
            if (i * 7 + j * 3) % 5 < 2 { 1.0 } else { -1.0 }
        });
        let few = options.with_max_steps(3);
        // Given as the run below is given it: a single program's input handed over.
        let _ = match (&job, initial.is_some()) {
            (Job::Sequence(s), true) => s.run(image.view(), Some(image.view()), &few).map(drop),
            (Job::Sequence(s), false) => s.run(image, None, &few).map(drop),
            (Job::One(p), true) => p
                .run(image.view(), Some(image.view()), &few.with_partial(true))
                .map(drop),
            (Job::One(p), false) => p.run(image, None, &few.with_partial(true)).map(drop),
        };
    });
    // The delayed links' histories grow until the run passes their delay, which the small
    // runs do not reach.
    let history = history_per_pixel(&job, options.dt);
    // (An unbounded history saturates the figure, and is refused.)
    need.total = need
        .total
        .saturating_add((history * (rows * cols) as f64) as u64);
    need.per_pixel += history;
    if need.total > args.memory_limit.get() {
        return Err(format!(
            "{name} on {cols} × {rows} pixels would take about {} ({:.0} bytes a pixel, \
             measured on small images), above the memory limit of {}: raise --memory-limit, \
             or give a smaller image",
            cnn::show_bytes(need.total),
            need.per_pixel,
            args.memory_limit
        ));
    }
    if args.show {
        println!(
            "  memory: about {} ({:.0} bytes a pixel, measured on small images)",
            cnn::show_bytes(need.total),
            need.per_pixel
        );
    }
    let second = initial.as_ref().map(|i| i.view());
    let mut progress = Progress::new();
    let mut observe = |p: &cnn::templates::Progress<'_>| progress.observe(p);
    // The input is handed over: a program drops it before its run, a sequence before its
    // last stage's. --compare reads it again.
    let input: CowArray<'_, f64, Ix2> = input.into();
    let outcome: Result<Outcome, TemplateError> = match (&job, args.time, args.max_steps) {
        (Job::Sequence(s), _, _) => s.run(input, second, &options),
        (Job::One(p), Some(t), _) => p.run_to(input, second, &options, t),
        (Job::One(p), None, limit) => p.run_observed(
            input,
            second,
            &options.with_partial(limit.is_some()),
            &mut observe,
        ),
    };
    let outcome = outcome.map_err(|e| format!("{name}: {e}"))?;
    let mode = if args.gray {
        PixelMode::Gray
    } else {
        PixelMode::Threshold
    };
    write_image(&output_path, outcome.output.view(), mode).map_err(|e| e.to_string())?;
    if let Some(path) = &args.compare {
        let input = read_image(&input_path).map_err(|e| e.to_string())?;
        write_image(
            path,
            side_by_side(input.view(), outcome.output.view(), 4).view(),
            mode,
        )
        .map_err(|e| e.to_string())?;
    }
    let report = &outcome.report;
    let how = match report.ended {
        _ if matches!(job, Job::Sequence(_)) => {
            "the state after the sequence's last template".to_string()
        }
        Ended::Tolerance => "settled".to_string(),
        Ended::OutputStable => format!(
            "output stable since time {:.2} (the state still moves: residual {:.2e})",
            report.output_changed.unwrap_or(0.0),
            report.residual
        ),
        Ended::Time => format!("the state at time {:.2}", report.time),
        _ => format!(
            "not settled (residual {:.2e}), the state after the step limit",
            report.residual
        ),
    };
    println!(
        "{name}: {} × {} image, {} steps, simulated time {:.2}, {how}, wrote {}",
        cols,
        rows,
        outcome.steps,
        outcome.time,
        output_path.display()
    );
    Ok(())
}

/// Progress on stderr for a run longer than a second, once a second: the simulated time,
/// the steps, the residual, how many pixels changed their black-or-white output since the
/// last line, and the elapsed time.
struct Progress {
    start: Instant,
    last: Instant,
    /// Each pixel's output (black, above 0) at the last line, bit-packed.
    outputs: Vec<u64>,
}

impl Progress {
    fn new() -> Self {
        let now = Instant::now();
        Progress {
            start: now,
            last: now,
            outputs: Vec::new(),
        }
    }

    fn observe(&mut self, p: &cnn::templates::Progress<'_>) -> ControlFlow<()> {
        if self.last.elapsed() < Duration::from_secs(1) {
            return ControlFlow::Continue(());
        }
        self.last = Instant::now();
        // One bit a pixel, never a copy of the outputs (on a large image that copy was the
        // run's peak memory).
        let now = p.positive();
        let first = self.outputs.is_empty();
        let changed: u32 = if first {
            0
        } else {
            self.outputs
                .iter()
                .zip(&now)
                .map(|(a, b)| (a ^ b).count_ones())
                .sum()
        };
        self.outputs = now;
        let changed = if first {
            String::new()
        } else {
            format!(", {changed} pixels changed output")
        };
        eprintln!(
            "apply: time {:.2} ({} steps), residual {:.2e}{changed}, {:.1} s",
            p.time,
            p.steps,
            p.residual,
            self.start.elapsed().as_secs_f64()
        );
        ControlFlow::Continue(())
    }
}

fn main() -> ExitCode {
    let args = match common::parse_args::<Cli>("apply") {
        Ok(cli) => Args::from(cli),
        Err(code) => return code,
    };
    let code = match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("apply: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(peak) = common::peak_memory() {
        eprintln!("apply: {peak}");
    }
    code
}
