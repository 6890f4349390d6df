//! What a behaviour is shown of the world each time it is asked: the map, the robots and
//! the fields as they stand.

use crate::error::Coord;
use crate::field::Diffusion;
use crate::layer::Layer;
use crate::map::GridMap;
use ndarray::Array2;

/// What a behaviour is told of the world: the map, the robots and the fields.
///
/// Fields are numbered as the behaviour numbers them ("layers"). While the simulator asks for
/// the inputs of layer `k`, the layers below `k` are already up to date for this tick and the
/// others still hold the previous tick's values.
#[derive(Debug, Clone, Copy)]
pub struct World<'a> {
    pub(crate) diffusion: &'a Diffusion,
    pub(crate) robots: &'a [Coord],
    pub(crate) working: &'a [bool],
    pub(crate) occupancy: &'a Array2<u32>,
    pub(crate) tick: usize,
    pub(crate) layers: &'a [Layer],
}

impl<'a> World<'a> {
    /// The diffusion: the (dilated) map, the distance template of eq. 3, G, the moves.
    pub fn diffusion(&self) -> &'a Diffusion {
        self.diffusion
    }

    /// The map the robots plan on (obstacles dilated by the robots' width).
    pub fn map(&self) -> &'a GridMap {
        self.diffusion.map()
    }

    /// G, the goal's value (eq. 4).
    pub fn g(&self) -> f64 {
        self.diffusion.g()
    }

    /// Every robot's cell.
    pub fn robots(&self) -> &'a [Coord] {
        self.robots
    }

    /// Whether robot `i` still works (`false` for a robot that does not exist).
    pub fn working(&self, i: usize) -> bool {
        self.working.get(i).copied().unwrap_or(false)
    }

    /// The robot on `cell`, if any.
    pub fn robot_at(&self, cell: Coord) -> Option<usize> {
        match self.occupancy.get(cell) {
            Some(&k) if k > 0 => Some(k as usize - 1),
            _ => None,
        }
    }

    /// The tick: 0 while the simulator is being set up, then 1, 2, …
    pub fn tick(&self) -> usize {
        self.tick
    }

    /// x of field `layer` at `cell` (0 outside the map or for a layer that does not exist).
    pub fn value(&self, layer: usize, cell: Coord) -> f64 {
        self.layers.get(layer).map_or(0.0, |l| l.value(cell))
    }

    /// `G − |x|` of field `layer` at `cell`: the length of the shortest path from `cell` to
    /// the field's sources, or `None` when they cannot be reached from it.
    pub fn path_length(&self, layer: usize, cell: Coord) -> Option<f64> {
        let y = self.value(layer, cell).abs();
        (y > 0.0).then(|| self.g() - y)
    }

    /// The path of greedy ascent from `from` in field `layer`, ignoring robots, at most
    /// `limit` moves long: each move goes to the neighbour with the largest value if it is
    /// larger than `|x|` of the cell the path is on.
    pub fn ascent(&self, layer: usize, from: Coord, limit: usize) -> Vec<Coord> {
        self.diffusion
            .ascent_by(|c| self.value(layer, c), from, limit)
    }

    /// For every robot, whether it is joined, through 8-adjacent working robots, to a working
    /// robot whose cell satisfies `anchor`.
    pub fn joined(&self, anchor: impl Fn(Coord) -> bool) -> Vec<bool> {
        let n = self.robots.len();
        let mut seen = vec![false; n];
        let mut stack: Vec<usize> = (0..n)
            .filter(|&i| self.working(i) && anchor(self.robots[i]))
            .collect();
        for &i in &stack {
            seen[i] = true;
        }
        while let Some(k) = stack.pop() {
            let (r, c) = self.robots[k];
            for dr in -1isize..=1 {
                for dc in -1isize..=1 {
                    let cell = (r.wrapping_add_signed(dr), c.wrapping_add_signed(dc));
                    if let Some(j) = self.robot_at(cell)
                        && !seen[j]
                        && self.working(j)
                    {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        seen
    }
}
