//! Runs a CNN template on a PNG image until stable.
//!
//! ```text
//! cargo run --release --example apply -- --template NAME INPUT.png OUTPUT.png
//! cargo run --release --example apply -- --tem FILE.tem INPUT.png OUTPUT.png
//! ```
//!
//! Options:
//! - `--initial FILE.png`: x(0), or the second image P2 of the logic operations and the marker
//!   image of CONNECTIVITY and FIGREC;
//! - `--boundary fixed:V|zero-flux|periodic`: replaces the template's boundary (state and input);
//! - `--dt DT` and `--max-steps N`: the integration;
//! - `--gray`: write the raw output as grays instead of thresholding it at 0;
//! - `--compare FILE.png`: also write input | output side by side.
//!
//! Images: black = +1, white = −1, grays linear in between. It prints the steps and the
//! simulated time, and exits non-zero with a one-line message on any error.

use cnn::templates::{
    PixelMode, Recipe, RunOptions, TemFile, parse_boundary, read_png, run_file, side_by_side,
    write_png,
};
use cnn::{Boundaries, Boundary};
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: apply (--template NAME | --tem FILE.tem) INPUT.png OUTPUT.png [--initial FILE.png] [--boundary fixed:V|zero-flux|periodic] [--dt DT] [--max-steps N] [--gray] [--compare FILE.png]";

enum Source {
    Named(String),
    File(PathBuf),
}

struct Args {
    source: Source,
    input: PathBuf,
    output: PathBuf,
    initial: Option<PathBuf>,
    boundary: Option<Boundary<f64>>,
    dt: f64,
    max_steps: Option<usize>,
    gray: bool,
    compare: Option<PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let (mut source, mut positional) = (None, Vec::new());
    let (mut initial, mut boundary, mut dt, mut max_steps, mut gray, mut compare) =
        (None, None, 0.1, None, false, None);
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .ok_or_else(|| format!("{name} needs a value; {USAGE}"))
        };
        match a.as_str() {
            "--template" => source = Some(Source::Named(value("--template")?)),
            "--tem" => source = Some(Source::File(PathBuf::from(value("--tem")?))),
            "--initial" => initial = Some(PathBuf::from(value("--initial")?)),
            "--boundary" => {
                let v = value("--boundary")?;
                let text = if let Some(value) = v.strip_prefix("fixed:") {
                    format!("fixed({value})")
                } else {
                    v.clone()
                };
                boundary = Some(parse_boundary(&text).ok_or_else(|| {
                    format!("--boundary {v:?}: expected fixed:V, zero-flux or periodic")
                })?);
            }
            "--dt" => {
                let v = value("--dt")?;
                dt = v
                    .parse::<f64>()
                    .ok()
                    .filter(|d| d.is_finite() && *d > 0.0)
                    .ok_or_else(|| format!("--dt {v:?}: expected a positive number"))?;
            }
            "--max-steps" => {
                let v = value("--max-steps")?;
                max_steps = Some(v.parse::<usize>().ok().filter(|&n| n > 0).ok_or_else(|| {
                    format!("--max-steps {v:?}: expected a positive whole number")
                })?);
            }
            "--gray" => gray = true,
            "--compare" => compare = Some(PathBuf::from(value("--compare")?)),
            "-h" | "--help" => return Err(USAGE.to_string()),
            other if other.starts_with("--") => {
                return Err(format!("unknown option {other}; {USAGE}"));
            }
            other => positional.push(PathBuf::from(other)),
        }
    }
    let source = source.ok_or_else(|| format!("give --template NAME or --tem FILE; {USAGE}"))?;
    let [input, output]: [PathBuf; 2] = positional
        .try_into()
        .map_err(|_| format!("expected INPUT.png and OUTPUT.png; {USAGE}"))?;
    Ok(Args {
        source,
        input,
        output,
        initial,
        boundary,
        dt,
        max_steps,
        gray,
        compare,
    })
}

fn run() -> Result<(), String> {
    let args = parse_args()?;
    let input = read_png(&args.input).map_err(|e| e.to_string())?;
    let initial = args
        .initial
        .as_ref()
        .map(|p| read_png(p))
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
    }
    let options = RunOptions {
        dt: args.dt,
        max_steps: args.max_steps,
        boundaries: args.boundary.map(Boundaries::both),
        ..RunOptions::default()
    };
    let (name, outcome) = match &args.source {
        Source::Named(name) => {
            let recipe = Recipe::lookup(name).map_err(|e| e.to_string())?;
            (
                recipe.name.to_string(),
                recipe
                    .run_with(input.view(), initial.as_ref().map(|i| i.view()), &options)
                    .map_err(|e| e.to_string())?,
            )
        }
        Source::File(path) => {
            let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
            let text = TemFile::text(&bytes);
            let (file, warnings) =
                TemFile::parse_lenient(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            for w in warnings {
                eprintln!("apply: warning: {}: {w}", path.display());
            }
            let outcome = run_file(
                &file,
                input.view(),
                initial.as_ref().map(|i| i.view()),
                &options,
            )
            .map_err(|e| format!("{}: {e}", path.display()))?;
            (path.display().to_string(), outcome)
        }
    };
    let mode = if args.gray {
        PixelMode::Gray
    } else {
        PixelMode::Threshold
    };
    write_png(&args.output, outcome.output.view(), mode).map_err(|e| e.to_string())?;
    if let Some(path) = &args.compare {
        write_png(
            path,
            side_by_side(input.view(), outcome.output.view(), 4).view(),
            mode,
        )
        .map_err(|e| e.to_string())?;
    }
    println!(
        "{name}: {} × {} image, {} steps, simulated time {:.2}, wrote {}",
        input.ncols(),
        input.nrows(),
        outcome.steps,
        outcome.time,
        args.output.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("apply: {e}");
            ExitCode::from(2)
        }
    }
}
