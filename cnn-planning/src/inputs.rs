//! The inputs a behaviour writes for one field and one tick: the gain u, the floor v and
//! the held cells of the paper's equations.

use crate::error::{Coord, PlanningError};
use crate::layer::{Reach, Wanted};
use crate::map::GridMap;
use crate::world::World;
use ndarray::Array2;

/// What a cell holds in u (the paper's eqs. 5, 9, 12, 14).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Occupancy {
    /// u = 1: the diffusion passes (the map's own value on a free cell).
    Free,
    /// u = 0: the cell holds 0 and passes nothing (an obstacle, or a robot in eq. 14).
    Obstacle,
    /// u = −1: a robot in eq. 9: the cell passes the field on but holds its negative, so that
    /// no other robot is drawn to it.
    Robot,
}

impl Occupancy {
    fn gain(self) -> f64 {
        match self {
            Occupancy::Free => 1.0,
            Occupancy::Obstacle => 0.0,
            Occupancy::Robot => -1.0,
        }
    }
}

/// The inputs of one field for one tick, written by a behaviour: the cells where u differs
/// from eq. 5 (1 free, 0 obstacle), the cells where v differs from 0, and the cells held at a
/// value (eqs. 4 and 6).
///
/// A later write to the same cell wins. The simulator compares the inputs with the previous
/// tick's and edits only the cells that changed, so a behaviour simply writes what holds now.
#[derive(Debug, Clone)]
pub struct Inputs {
    rows: usize,
    cols: usize,
    free: Array2<bool>,
    gain: Vec<(Coord, f64)>,
    floor: Vec<(Coord, f64)>,
    held: Vec<(Coord, f64)>,
    reach: Option<Reach>,
    watched: Vec<Coord>,
}

impl Inputs {
    pub(crate) fn new(map: &GridMap) -> Self {
        Inputs {
            rows: map.rows(),
            cols: map.cols(),
            free: map.free().clone(),
            gain: Vec::new(),
            floor: Vec::new(),
            held: Vec::new(),
            reach: None,
            watched: Vec::new(),
        }
    }

    pub(crate) fn clear(&mut self) {
        self.gain.clear();
        self.floor.clear();
        self.held.clear();
        self.reach = None;
        self.watched.clear();
    }

    /// What the layer is brought to: the overrides as written, and the reach.
    pub(crate) fn wanted(&self) -> Wanted<'_> {
        Wanted {
            gain: &self.gain,
            floor: &self.floor,
            held: &self.held,
            reach: self.reach,
        }
    }

    /// The cells the behaviour reads beyond the robots' own ([`Inputs::watch`]).
    pub(crate) fn watched(&self) -> &[Coord] {
        &self.watched
    }

    fn inside(&self, what: &str, cell: Coord) -> Result<(), PlanningError> {
        if cell.0 < self.rows && cell.1 < self.cols {
            Ok(())
        } else {
            Err(PlanningError::OutsideMap {
                what: what.to_string(),
                cell,
                rows: self.rows,
                cols: self.cols,
            })
        }
    }

    /// Sets u at `cell`.
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`], or [`PlanningError::OnObstacle`] for a map obstacle set
    /// to anything but [`Occupancy::Obstacle`]: a behaviour cannot open a wall.
    pub fn occupy(&mut self, cell: Coord, what: Occupancy) -> Result<(), PlanningError> {
        self.inside("input u", cell)?;
        let free = self.free[cell];
        if !free && what != Occupancy::Obstacle {
            return Err(PlanningError::OnObstacle {
                what: format!("input u = {}", what.gain()),
                cell,
            });
        }
        self.gain.push((cell, what.gain()));
        Ok(())
    }

    /// Sets v at `cell` (eqs. 8, 11, 13, 15).
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`], or [`PlanningError::Setting`] for a v that is not finite
    /// and ≥ 0.
    pub fn floor(&mut self, cell: Coord, v: f64) -> Result<(), PlanningError> {
        self.inside("input v", cell)?;
        if !(v.is_finite() && v >= 0.0) {
            return Err(PlanningError::Setting {
                what: "input v",
                value: v,
                why: "v must be finite and >= 0",
            });
        }
        self.floor.push((cell, v));
        Ok(())
    }

    /// Holds `cell` at `value`: the goal of eqs. 4 and 6, held at G while the diffusion runs
    /// (`x = u·G if x = G`). A held cell is also where x(0) differs from 0: the fields start
    /// from the basal state, held cells at their values and every other cell at 0 (eq. 4).
    ///
    /// # Errors
    /// [`PlanningError::OutsideMap`], [`PlanningError::OnObstacle`], or
    /// [`PlanningError::Setting`] for a value that is not finite and ≥ 0.
    pub fn hold(&mut self, cell: Coord, value: f64) -> Result<(), PlanningError> {
        self.inside("held cell", cell)?;
        if !self.free[cell] {
            return Err(PlanningError::OnObstacle {
                what: "held cell".to_string(),
                cell,
            });
        }
        if !(value.is_finite() && value >= 0.0) {
            return Err(PlanningError::Setting {
                what: "held value",
                value,
                why: "a held value must be finite and >= 0",
            });
        }
        self.held.push((cell, value));
        Ok(())
    }

    /// Limits where the field is read: a robot ascends it only where its own value (what the
    /// engine's rule gives its cell) is at least `level`; a robot below `level` ascends layer
    /// `fallback` instead, which must be another layer, read everywhere (one without a reach
    /// of its own). The rule is the behaviour's: it holds alike in every
    /// [`crate::FieldMode`].
    ///
    /// What it buys is speed. A field whose sources move every tick (a formation's slots, a
    /// moving goal) is then solved each tick only down to `level`
    /// ([`cnn_core::Ordered::repair_until`] with a level): the cells near its sources, not the
    /// whole region out to the farthest robot, and not at all in a tick whose edits all lie below
    /// `level` with no neighbour above it. Every value at or above `level` is exact, every
    /// value below it stays below it, and a robot's own value is at or above `level` in the
    /// bounded field exactly when it is in the exact one, so the runs are identical to
    /// [`crate::FieldMode::FromScratch`]'s.
    ///
    /// # Errors
    /// [`PlanningError::Setting`] for a `level` that is NaN.
    pub fn reach(&mut self, level: f64, fallback: usize) -> Result<(), PlanningError> {
        if level.is_nan() {
            return Err(PlanningError::Setting {
                what: "reach level",
                value: level,
                why: "the level of a reach must be a number",
            });
        }
        self.reach = Some(Reach { level, fallback });
        Ok(())
    }

    /// Marks `cell` as read by the behaviour beyond the robots' own cells: its value and its
    /// neighbours' in this field are then exact after the tick's update, also where the
    /// field's sources move (an evading goal reads its field beside it). Cells off the map
    /// are ignored.
    pub fn watch(&mut self, cell: Coord) {
        self.watched.push(cell);
    }

    /// u of eq. 9 for every robot: −1 for a working robot, 0 for one that stopped (it is an
    /// obstacle now).
    ///
    /// # Errors
    /// As for [`Inputs::occupy`].
    pub fn robots_as_minus_one(&mut self, world: &World<'_>) -> Result<(), PlanningError> {
        for (i, &p) in world.robots().iter().enumerate() {
            let what = if world.working(i) {
                Occupancy::Robot
            } else {
                Occupancy::Obstacle
            };
            self.occupy(p, what)?;
        }
        Ok(())
    }

    /// u of eq. 14 for every robot: 0, every robot is an obstacle.
    ///
    /// # Errors
    /// As for [`Inputs::occupy`].
    pub fn robots_as_obstacles(&mut self, world: &World<'_>) -> Result<(), PlanningError> {
        for &p in world.robots() {
            self.occupy(p, Occupancy::Obstacle)?;
        }
        Ok(())
    }
}
