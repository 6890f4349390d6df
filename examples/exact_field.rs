//! The exact diffusion field of one goal on a large seeded random map, for measuring time and
//! peak memory:
//!
//! ```text
//! cargo build --release --example exact_field
//! /usr/bin/time -v target/release/examples/exact_field 4096
//! ```
//!
//! The map has 20% random obstacles and the goal at the centre; the field is the paper's eq. 6
//! under the Moving AI diagonal rule (a template gated by u), in `f32`, solved by cnn-core's
//! ordered exact schedule. It prints the time and the field's value range.

mod common;

use cnn::{
    Boundary, CloningTemplate, Execution, GatedTemplate, MaxPlusRule, Moore, Ordered, Stepper,
};
use ndarray::{Array2, Ix2};
use std::process::ExitCode;
use std::time::Instant;

/// The exact diffusion field of one goal on an N × N seeded random map (20 % obstacles).
#[derive(clap::Parser)]
#[command(name = "exact_field")]
struct Args {
    /// The side of the map.
    #[arg(value_name = "N", default_value_t = 4096,
          value_parser = clap::value_parser!(u64).range(3..=16_384))]
    n: u64,
}

fn main() -> ExitCode {
    let args = match common::parse_args::<Args>("exact_field") {
        Ok(args) => args,
        Err(code) => return code,
    };
    match run(args.n as usize) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("exact_field: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(n: usize) -> Result<(), Box<dyn std::error::Error>> {
    let started = Instant::now();
    let mut rng = cnn_testkit::Rng::new(0x2026_1213);
    let goal = (n / 2, n / 2);
    let mut free = Array2::from_shape_fn((n, n), |_| rng.below(100) >= 20);
    free[goal] = true;
    let base = CloningTemplate::from_fn(Moore(1).offsets(2)?, |o| {
        -((o[0] * o[0] + o[1] * o[1]) as f32).sqrt()
    });
    // The gates live only until the rule is compiled (one bit per cell and diagonal after).
    let rule = {
        let gated = GatedTemplate::box_free(base, free.view())?;
        let u = free.mapv(|f| if f { 1.0f32 } else { 0.0 });
        let mut held = Array2::from_elem((n, n), false);
        held[goal] = true;
        MaxPlusRule::new(&gated, Ix2(n, n))?
            .with_gain(u.view())?
            .with_fixed(held.view())?
    };
    drop(free);
    let g = 4.0 * n as f32;
    let mut x0 = Array2::zeros((n, n));
    x0[goal] = g;
    let mut solver = Ordered::new(rule, x0, Boundary::Fixed(0.0), Execution::Parallel)?;
    let setup = started.elapsed();
    let t = Instant::now();
    solver.step();
    let solve = t.elapsed();
    let x = solver.state();
    let reached = x.iter().filter(|&&v| v > 0.0).count();
    let far = x.iter().copied().filter(|&v| v > 0.0).fold(g, f32::min);
    println!(
        "{n} × {n}: set-up {:.2} s, solve {:.3} s; {reached} cells reach the goal, the farthest at {:.1}",
        setup.as_secs_f64(),
        solve.as_secs_f64(),
        g - far
    );
    Ok(())
}
