//! One diffusion field of a behaviour, built once per simulator and kept from tick to tick.

use crate::error::{Coord, PlanningError};
use crate::field::{Diffusion, Field, FieldMode};
use cnn_core::{ActiveSet, MaxPlusRule, Ordered, Repair, Stepper};
use ndarray::Ix2;

/// At most this many cells opening or closing in a tick are repaired rather than solved
/// afresh as far as they are read.
const FEW_CLOSED: usize = 4;

/// How an exact field follows a tick ([`Layer::exact_step`]).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Step {
    FromScratch,
    Bounded(f64),
    Keep,
    Repair,
}

/// Which input an override sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Gain,
    Floor,
    Held,
}

/// How a layer follows its inputs.
#[derive(Debug, Clone)]
enum Solver {
    /// The least fixed point, repaired after every change (the paper's eq. 7).
    Exact(Box<Ordered<f64, Ix2>>),
    /// The paper's dynamic environment: `steps` synchronous steps per tick.
    Continual {
        sim: Box<ActiveSet<f64, Ix2, MaxPlusRule<f64>>>,
        steps: usize,
    },
}

/// How far a field is read: robots ascend it where their own value is at least `level`,
/// and ascend layer `fallback` elsewhere (see [`Inputs::reach`](crate::Inputs::reach)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// The lowest value read.
    pub level: f64,
    /// The layer robots below it ascend.
    pub fallback: usize,
}

/// The inputs a layer is brought to: the overrides a behaviour wrote ([`crate::Inputs`]),
/// as `(cell, value)` in the order written, and the reach.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Wanted<'a> {
    pub(crate) gain: &'a [(Coord, f64)],
    pub(crate) floor: &'a [(Coord, f64)],
    pub(crate) held: &'a [(Coord, f64)],
    pub(crate) reach: Option<Reach>,
}

/// What one update of a layer did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LayerUpdate {
    /// The exact field's repair (zero for a continual field).
    pub repair: Repair,
    /// Whether any value changed.
    pub changed: bool,
}

/// A field and the inputs it holds now, as overrides of eq. 5's u (1 free, 0 obstacle) and of
/// v = 0, sorted by cell.
#[derive(Debug, Clone)]
pub(crate) struct Layer {
    solver: Solver,
    /// Solve every field from nothing every tick (the reference).
    from_scratch: bool,
    /// The last update was a bounded solve, settling `settled` only.
    bounded: bool,
    settled: Vec<usize>,
    /// `settled` as coordinates, for the engine.
    settle_at: Vec<Coord>,
    /// Floors or held cells edited since the last update.
    sources_moved: bool,
    /// Cells opened or closed since the last update.
    closed: usize,
    /// No update yet.
    first: bool,
    cols: usize,
    gain: Vec<(usize, f64)>,
    floor: Vec<(usize, f64)>,
    held: Vec<(usize, f64)>,
    scratch: Vec<(usize, f64)>,
    edits: Vec<(usize, f64, f64)>,
    /// Inputs edited since the last update.
    dirty: bool,
    /// Where the field is read, as the behaviour last set it.
    reach: Option<Reach>,
    /// The reach's level changed since the last update.
    level_moved: bool,
    /// Cells whose inputs were edited since the last update (with repeats).
    touched: Vec<usize>,
    /// The template's offsets, `(row, col)`: a cell reads these neighbours.
    offsets: Vec<(isize, isize)>,
    rows: usize,
}

impl Layer {
    pub(crate) fn new(diffusion: &Diffusion, mode: FieldMode) -> Result<Self, PlanningError> {
        let solver = match mode {
            FieldMode::Converge | FieldMode::FromScratch => {
                Solver::Exact(Box::new(diffusion.exact_solver()?))
            }
            FieldMode::Continual { steps_per_move } => Solver::Continual {
                sim: Box::new(diffusion.continual_solver()?),
                steps: steps_per_move,
            },
        };
        Ok(Layer {
            solver,
            from_scratch: mode == FieldMode::FromScratch,
            bounded: false,
            settled: Vec::new(),
            settle_at: Vec::new(),
            sources_moved: false,
            closed: 0,
            first: true,
            cols: diffusion.map().cols(),
            gain: Vec::new(),
            floor: Vec::new(),
            held: Vec::new(),
            scratch: Vec::new(),
            edits: Vec::new(),
            dirty: true,
            reach: None,
            level_moved: false,
            touched: Vec::new(),
            offsets: diffusion
                .distances()
                .offsets()
                .iter()
                .map(|o| (o[0], o[1]))
                .collect(),
            rows: diffusion.map().rows(),
        })
    }

    /// Brings the solver's inputs to `wanted`, editing only the cells that differ.
    pub(crate) fn apply(
        &mut self,
        wanted: Wanted<'_>,
        diffusion: &Diffusion,
    ) -> Result<(), PlanningError> {
        let map = diffusion.map();
        let cols = self.cols;
        let free = |q: usize| {
            if map.is_free((q / cols, q % cols)) {
                1.0
            } else {
                0.0
            }
        };
        let mut edits = std::mem::take(&mut self.edits);
        for kind in [Kind::Gain, Kind::Floor, Kind::Held] {
            edits.clear();
            let (wanted, old) = match kind {
                Kind::Gain => (wanted.gain, &mut self.gain),
                Kind::Floor => (wanted.floor, &mut self.floor),
                Kind::Held => (wanted.held, &mut self.held),
            };
            // What a cell without an override holds: the map's u, v = 0, not held (−∞).
            let base = |q: usize| match kind {
                Kind::Gain => free(q),
                Kind::Floor => 0.0,
                Kind::Held => f64::NEG_INFINITY,
            };
            let new = &mut self.scratch;
            new.clear();
            new.extend(wanted.iter().map(|&((i, j), v)| (i * cols + j, v)));
            // Stable: for a cell written twice, the later write comes last and wins.
            new.sort_by_key(|&(q, _)| q);
            new.dedup_by(|later, kept| {
                let same = later.0 == kept.0;
                if same {
                    kept.1 = later.1;
                }
                same
            });
            diff(old, new, base, &mut edits);
            std::mem::swap(old, new);
            self.dirty |= !edits.is_empty();
            // Moved sources change the field wherever they reach; cells that open or close (a
            // robot as an obstacle) wherever their shadow falls. A −1 that moves only flips
            // signs.
            if kind == Kind::Gain {
                self.closed += edits
                    .iter()
                    .filter(|&&(_, was, now)| was == 0.0 || now == 0.0)
                    .count();
            } else {
                self.sources_moved |= !edits.is_empty();
            }
            for &(q, _, v) in &edits {
                self.edit(q, v, kind)?;
                self.touched.push(q);
            }
        }
        self.edits = edits;
        let reach = wanted.reach;
        if reach.map(|r| r.level) != self.reach.map(|r| r.level) {
            // A lower level needs cells the last bounded solve did not settle.
            self.level_moved = true;
            self.dirty = true;
        }
        self.reach = reach;
        Ok(())
    }

    /// Whether every cell edited since the last update lies below `level` and away from the
    /// cells at or above it: then the values at or above `level` and the cells that hold
    /// them stay as they are. (A path that gives a cell its value runs through cells at
    /// least as high, from a source; an edited cell below `level` with no neighbour at or
    /// above it is on no such path, and cannot start one: its floor and held value are below
    /// `level` too.)
    fn edits_below(&self, level: f64) -> bool {
        let state = self.state();
        let input = |list: &[(usize, f64)], q: usize| {
            list.binary_search_by_key(&q, |&(c, _)| c)
                .map_or(f64::NEG_INFINITY, |k| list[k].1)
        };
        self.touched.iter().all(|&q| {
            let (i, j) = (q / self.cols, q % self.cols);
            input(&self.floor, q) < level
                && input(&self.held, q) < level
                && self.offsets.iter().all(|&(di, dj)| {
                    let (r, c) = (i.wrapping_add_signed(di), j.wrapping_add_signed(dj));
                    r >= self.rows || c >= self.cols || state[(r, c)].abs() < level
                })
        })
    }

    /// Where the field is read ([`Inputs::reach`](crate::Inputs::reach)), `None` for everywhere.
    pub(crate) fn reach(&self) -> Option<Reach> {
        self.reach
    }

    fn edit(&mut self, q: usize, v: f64, kind: Kind) -> Result<(), PlanningError> {
        let held = (v != f64::NEG_INFINITY).then_some(v);
        let at = (q / self.cols, q % self.cols);
        match &mut self.solver {
            Solver::Exact(o) => match kind {
                Kind::Gain => o.set_gain(at, v)?,
                Kind::Floor => o.set_floor(at, v)?,
                Kind::Held => o.set_held(at, held)?,
            },
            Solver::Continual { sim, .. } => {
                let rule = sim.rule_mut();
                let index = [at.0, at.1];
                match kind {
                    Kind::Gain => rule.set_gain(index, v)?,
                    Kind::Floor => rule.set_floor(index, v)?,
                    Kind::Held => rule.set_fixed(index, held.is_some())?,
                }
                if let Some(v) = held.filter(|_| kind == Kind::Held) {
                    sim.set_cell(at, v)?;
                }
                sim.touch(at)?;
            }
        }
        Ok(())
    }

    /// Brings the field up to date: the continual field takes its steps; the exact field is
    /// repaired where only signs flipped (eq. 9's robots moving), or, in a tick where sources
    /// moved or cells opened or closed (robots as obstacles, eq. 14), solved afresh but only
    /// until every cell of `settle` (sorted flat positions on the map: the cells the robots
    /// read), and every cell at or above the reach's level, holds its final value. A moving
    /// obstacle changes the field in its whole shadow, which a repair would have to follow;
    /// the robots only read the cells near them.
    ///
    /// # Errors
    /// Engine errors, which cells of the map never cause.
    pub(crate) fn update(&mut self, settle: &[usize]) -> Result<LayerUpdate, PlanningError> {
        let dirty = std::mem::take(&mut self.dirty);
        let closed = std::mem::take(&mut self.closed);
        // A few cells that close or open (a robot that stops working) are repaired, so that
        // the field stays exact everywhere; many (robots as obstacles, every tick) are solved
        // afresh as far as they are read.
        let sources_moved = std::mem::take(&mut self.sources_moved) || closed > FEW_CLOSED;
        let level_moved = std::mem::take(&mut self.level_moved);
        let step = self.exact_step(settle, dirty, sources_moved, level_moved);
        match &mut self.solver {
            Solver::Exact(o) => {
                let repair = match step {
                    Step::FromScratch => {
                        o.rule_mut();
                        o.repair()
                    }
                    Step::Bounded(level) => {
                        let cols = self.cols;
                        self.settle_at.clear();
                        self.settle_at
                            .extend(settle.iter().map(|&q| (q / cols, q % cols)));
                        // Solved first, so that an error leaves the records as they were.
                        let repair = match o.repair_until(&self.settle_at, level) {
                            Ok(repair) => repair,
                            Err(e) => {
                                (self.dirty, self.sources_moved, self.level_moved) =
                                    (dirty, sources_moved, level_moved);
                                self.closed = closed;
                                return Err(e.into());
                            }
                        };
                        self.bounded = true;
                        self.settled.clear();
                        self.settled.extend_from_slice(settle);
                        repair
                    }
                    Step::Keep => Repair::default(),
                    Step::Repair => {
                        // After a bounded solve this solves once from scratch, then repairs.
                        self.bounded = false;
                        o.repair()
                    }
                };
                self.first = false;
                // Kept until a solve succeeds: a failed one leaves the records as they were.
                self.touched.clear();
                Ok(LayerUpdate {
                    repair,
                    changed: dirty,
                })
            }
            Solver::Continual { sim, steps } => {
                self.touched.clear();
                let mut changed = false;
                for _ in 0..*steps {
                    changed |= sim.step() != 0.0;
                }
                Ok(LayerUpdate {
                    repair: Repair::default(),
                    changed: changed || dirty,
                })
            }
        }
    }

    /// How the exact field follows this tick's edits: solved from nothing (the reference),
    /// solved down to a level (the reach's, or +∞ for the settle cells only), kept as it is,
    /// or repaired.
    fn exact_step(
        &self,
        settle: &[usize],
        dirty: bool,
        sources_moved: bool,
        level_moved: bool,
    ) -> Step {
        if self.from_scratch {
            return Step::FromScratch;
        }
        let same_reads = self.bounded && self.settled == settle;
        match self.reach.map(|r| r.level).filter(|_| !self.first) {
            // A field with a reach: solved down to its level, and only when an edit comes near
            // what is read.
            Some(level)
                if same_reads && !level_moved && settle.is_empty() && self.edits_below(level) =>
            {
                Step::Keep
            }
            Some(level) => Step::Bounded(level),
            None if sources_moved && !self.first => Step::Bounded(f64::INFINITY),
            None if same_reads && !dirty => Step::Keep,
            None => Step::Repair,
        }
    }

    /// The state x as it stands.
    fn state(&self) -> ndarray::ArrayView2<'_, f64> {
        match &self.solver {
            Solver::Exact(o) => o.state(),
            Solver::Continual { sim, .. } => sim.state(),
        }
    }

    /// x at `cell` (0 outside the map).
    pub(crate) fn value(&self, cell: Coord) -> f64 {
        self.state().get(cell).copied().unwrap_or(0.0)
    }

    /// What the engine's rule gives `cell` if it were open: the value of a robot standing
    /// there, whether its input is −1 (eq. 9) or 0 (eq. 14); on a held cell, its held value.
    /// 0 outside the map.
    pub(crate) fn open_value(&mut self, cell: Coord) -> f64 {
        if cell.1 >= self.cols {
            return 0.0;
        }
        match &mut self.solver {
            Solver::Exact(o) => o.open_value(cell),
            Solver::Continual { sim, .. } => sim.open_value(cell),
        }
        .unwrap_or(0.0)
    }

    /// The field as it stands, copied out.
    pub(crate) fn field(&self, g: f64) -> Field {
        Field::new(self.state().to_owned(), g)
    }
}

/// The edits that turn the overrides `old` into `new` (both sorted by cell, one entry a
/// cell), as `(cell, value before, value after)`: cells only in `old` go back to `base`,
/// cells new or changed take their new value.
fn diff(
    old: &[(usize, f64)],
    new: &[(usize, f64)],
    base: impl Fn(usize) -> f64,
    edits: &mut Vec<(usize, f64, f64)>,
) {
    let (mut a, mut b) = (0, 0);
    loop {
        match (old.get(a), new.get(b)) {
            (Some(&(qo, vo)), Some(&(qn, vn))) if qo == qn => {
                if vo != vn {
                    edits.push((qn, vo, vn));
                }
                a += 1;
                b += 1;
            }
            (Some(&(qo, vo)), Some(&(qn, _))) if qo < qn => {
                edits.push((qo, vo, base(qo)));
                a += 1;
            }
            (Some(&(qo, vo)), None) => {
                edits.push((qo, vo, base(qo)));
                a += 1;
            }
            (_, Some(&(qn, vn))) => {
                edits.push((qn, base(qn), vn));
                b += 1;
            }
            (None, None) => break,
        }
    }
}
