//! Running RLE patterns on bounded grids as Golly does (used by `examples/life.rs` and the
//! Golly comparison tests).

use crate::templates::{Pattern, Rule, Topology};
use crate::{BitGenerations, BitLife, Boundary, CoreError, Execution};
use ndarray::Array2;

/// How a board steps: as bits, 64 cells a word (Generations rules as bit-planes).
enum Engine {
    Bits(BitLife),
    Planes(BitGenerations),
}

/// A pattern placed on its bounded grid, ready to step.
pub struct Board {
    engine: Engine,
    topology: Topology,
    rule: Rule,
}

/// Golly's `#CXRLE Pos=x,y` comment: where the pattern's top-left cell is.
fn position(p: &Pattern) -> Option<(i64, i64)> {
    p.comments.iter().find_map(|c| {
        let rest = c.trim().strip_prefix("CXRLE")?;
        let pos = rest
            .split_whitespace()
            .find_map(|w| w.strip_prefix("Pos="))?;
        let (x, y) = pos.split_once(',')?;
        Some((x.trim().parse().ok()?, y.trim().parse().ok()?))
    })
}

impl Board {
    /// Places `pattern` on `topology` the way Golly does: the pattern's top-left cell at its
    /// `#CXRLE Pos=` position, or else the pattern centred on the origin, and the grid's
    /// origin at its centre. Cells that fall outside the grid are dropped (a plane) or wrapped
    /// (a torus).
    ///
    /// # Errors
    /// [`CoreError`] for a torus narrower than 3 cells.
    pub fn new(
        pattern: &Pattern,
        rule: Rule,
        topology: Topology,
        exec: Execution,
    ) -> Result<Self, CoreError> {
        let (w, h) = topology.size();
        let (ph, pw) = pattern.cells.dim();
        let (px, py) = position(pattern).unwrap_or((-(pw as i64 / 2), -(ph as i64 / 2)));
        let mut board = Array2::<u8>::zeros((h, w));
        let torus = matches!(topology, Topology::Torus { .. });
        for ((i, j), &c) in pattern.cells.indexed_iter() {
            if c == 0 {
                continue;
            }
            let (mut r, mut q) = (
                py + i as i64 + (h / 2) as i64,
                px + j as i64 + (w / 2) as i64,
            );
            if torus {
                r = r.rem_euclid(h as i64);
                q = q.rem_euclid(w as i64);
            }
            if (0..h as i64).contains(&r) && (0..w as i64).contains(&q) {
                board[(r as usize, q as usize)] = c.min(rule.states() - 1);
            }
        }
        let boundary = if torus {
            Boundary::Periodic
        } else {
            Boundary::Fixed(0)
        };
        let engine = match &rule {
            Rule::Life(life) => Engine::Bits(BitLife::new(
                board.view(),
                life.birth_mask(),
                life.survive_mask(),
                boundary,
                exec,
            )?),
            Rule::Generations(g) => Engine::Planes(BitGenerations::new(
                board.view(),
                g.life().birth_mask(),
                g.life().survive_mask(),
                g.states(),
                boundary,
                exec,
            )?),
        };
        Ok(Board {
            engine,
            topology,
            rule,
        })
    }

    /// One generation.
    pub fn step(&mut self) {
        match &mut self.engine {
            Engine::Bits(b) => {
                b.step();
            }
            Engine::Planes(p) => {
                p.step();
            }
        }
    }

    /// Generations so far.
    pub fn generation(&self) -> usize {
        match &self.engine {
            Engine::Bits(b) => b.generation(),
            Engine::Planes(p) => p.generation(),
        }
    }

    /// Live cells (state 1).
    pub fn population(&self) -> usize {
        match &self.engine {
            Engine::Bits(b) => b.population(),
            Engine::Planes(p) => p.population(),
        }
    }

    /// The board as an RLE pattern of the whole grid, with the rule and grid suffix.
    pub fn pattern(&self) -> Pattern {
        Pattern {
            comments: vec![format!("C generation {}", self.generation())],
            rule: Some(self.rule.notation()),
            topology: Some(self.topology),
            cells: self.cells(),
        }
    }

    /// The cells, unpacked from their bits.
    pub fn cells(&self) -> Array2<u8> {
        match &self.engine {
            Engine::Bits(b) => b.cells(),
            Engine::Planes(p) => p.cells(),
        }
    }
}
