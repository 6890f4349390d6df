//! Runs a cellular automaton from a Golly RLE file on a bounded grid.
//!
//! ```text
//! cargo run --release --example life -- --generations N FILE.rle [--rule RULE] [--torus WxH | --plane WxH] [--every K] [--out FILE.rle]
//! ```
//!
//! The grid comes from the rule's suffix (`:T64,64` or `:P64,64`) unless `--torus` or
//! `--plane` says otherwise. The last line printed is `generation N population P`; with
//! `--every K` the same line is printed every K generations too. `--out` writes the final
//! state as RLE, whole or not at all.

use cnn::life::Board;
use cnn::templates::{Pattern, Rule, Topology};
use std::process::ExitCode;

const USAGE: &str = "usage: life --generations N FILE.rle [--rule RULE] [--torus WxH | --plane WxH] [--every K] [--out FILE.rle]";

fn size(flag: &str, v: &str) -> Result<(usize, usize), String> {
    let (w, h) = v
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{flag} {v:?}: expected WxH, such as 64x64"))?;
    let parse = |s: &str| {
        s.trim()
            .parse::<usize>()
            .ok()
            .filter(|&n| n > 0 && n <= 1 << 14)
    };
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!(
            "{flag} {v:?}: expected WxH with sides from 1 to 16384"
        )),
    }
}

fn run() -> Result<(), String> {
    let mut it = std::env::args().skip(1);
    let (mut generations, mut file, mut rule, mut topology, mut every, mut out) =
        (None, None, None, None, None, None);
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .ok_or_else(|| format!("{name} needs a value; {USAGE}"))
        };
        match a.as_str() {
            "--generations" => {
                let v = value("--generations")?;
                generations = Some(
                    v.parse::<usize>()
                        .map_err(|_| format!("--generations {v:?}: expected a whole number"))?,
                );
            }
            "--rule" => {
                let v = value("--rule")?;
                rule = Some(Rule::parse(&v).map_err(|e| e.to_string())?);
            }
            "--torus" => {
                let (width, height) = size("--torus", &value("--torus")?)?;
                topology = Some(Topology::Torus { width, height });
            }
            "--plane" => {
                let (width, height) = size("--plane", &value("--plane")?)?;
                topology = Some(Topology::Plane { width, height });
            }
            "--every" => {
                let v = value("--every")?;
                every =
                    Some(v.parse::<usize>().ok().filter(|&k| k > 0).ok_or_else(|| {
                        format!("--every {v:?}: expected a positive whole number")
                    })?);
            }
            "--out" => out = Some(std::path::PathBuf::from(value("--out")?)),
            "-h" | "--help" => return Err(USAGE.to_string()),
            other if other.starts_with("--") => {
                return Err(format!("unknown option {other}; {USAGE}"));
            }
            other if file.is_none() => file = Some(other.to_string()),
            other => return Err(format!("unexpected argument {other:?}; {USAGE}")),
        }
    }
    let generations = generations.ok_or_else(|| format!("--generations N is required; {USAGE}"))?;
    let file = file.ok_or_else(|| format!("FILE.rle is required; {USAGE}"))?;
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{file}: {e}"))?;
    let pattern = Pattern::parse(&text).map_err(|e| format!("{file}: {e}"))?;
    let rule = match (rule, &pattern.rule) {
        (Some(r), _) => r,
        (None, Some(r)) => Rule::parse(r).map_err(|e| format!("{file}: {e}"))?,
        (None, None) => Rule::parse("B3/S23").map_err(|e| e.to_string())?,
    };
    let topology = topology.or(pattern.topology).ok_or_else(|| {
        format!("{file} has no bounded grid: add --torus WxH or --plane WxH, or a suffix such as :T64,64 to its rule")
    })?;
    let mut board = Board::new(&pattern, rule, topology, cnn::Execution::Parallel)
        .map_err(|e| e.to_string())?;
    let report = |b: &Board| {
        println!(
            "generation {} population {}",
            b.generation(),
            b.population()
        )
    };
    for g in 1..=generations {
        board.step();
        if every.is_some_and(|k| g % k == 0) && g != generations {
            report(&board);
        }
    }
    if let Some(path) = out {
        cnn::render::write_atomically(&path, |out| {
            std::io::Write::write_all(out, board.pattern().write().as_bytes())
        })
        .map_err(|e| e.to_string())?;
    }
    report(&board);
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("life: {e}");
            ExitCode::from(2)
        }
    }
}
