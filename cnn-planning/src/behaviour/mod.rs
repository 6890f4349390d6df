//! Behaviours as data: each equation group of the paper is one type that writes, every tick,
//! the inputs of the diffusion — the gain u, the floor v — from the world it is shown.
//!
//! The simulator owns the loop: it asks the behaviour for the inputs of each of its fields,
//! brings the fields up to date (repairing only what changed), and moves the robots by the
//! paper's readout rule.

mod common;
mod formation;
mod goal;
mod surround;
mod swarm;

pub use formation::InFormation;
pub use goal::CommonGoal;
pub use surround::{GoalMotion, Surround};
pub use swarm::Swarm;

use crate::Result;
use crate::error::{Coord, PlanningError};
use crate::inputs::Inputs;
use crate::report::{Ending, FormationReport};
use crate::world::World;

/// A behaviour of the robots: for each of its fields, the inputs of every tick.
///
/// Required: [`Behaviour::goal`], [`Behaviour::inputs`] and [`Behaviour::reached`]. That is
/// a whole behaviour of one field that every robot ascends, as the example below is. The
/// rest is optional, each part a small capability of its own:
///
/// - [`Behaviour::check`]: settings checked against the world before the first tick;
/// - [`Behaviour::layers`]: more than one field, who ascends which, and a leader
///   ([`Layers`]);
/// - [`Behaviour::motion`]: state that follows the robots' moves, and a goal that moves by
///   itself ([`Motion`]);
/// - [`Behaviour::extras`]: what the run's report says beyond the robots' moves
///   ([`Extras`]);
/// - [`Behaviour::marks`]: cells that pictures mark.
///
/// Layer 0 is, by convention, the field towards the goal: the report's `unreachable` flags and
/// the pictures read it ([`Layers::goal_layer`] names another).
///
/// A behaviour of your own is a type that implements this trait; the simulator needs nothing
/// else:
///
/// ```
/// use cnn_planning::{AsciiMap, Behaviour, Inputs, PlanningError, SimConfig, Simulator, World};
///
/// /// Every robot heads for the nearer of two goals: two sources in one field.
/// #[derive(Debug)]
/// struct NearerOf([(usize, usize); 2]);
///
/// impl Behaviour for NearerOf {
///     fn goal(&self) -> (usize, usize) {
///         self.0[0]
///     }
///     fn inputs(&mut self, _layer: usize, world: &World<'_>, inputs: &mut Inputs) -> Result<(), PlanningError> {
///         inputs.robots_as_minus_one(world)?; // eq. 9
///         for goal in self.0 {
///             inputs.floor(goal, world.g())?; // eq. 8, twice
///         }
///         Ok(())
///     }
///     fn reached(&self, world: &World<'_>) -> Vec<bool> {
///         world.robots().iter().map(|p| self.0.contains(p)).collect()
///     }
/// }
///
/// let world = AsciiMap::parse("...0....1...")?;
/// let goals = [(0, 0), (0, 11)];
/// let mut sim = Simulator::new(&world.map, &world.robots, NearerOf(goals), SimConfig::default())?;
/// let report = sim.run()?;
/// assert_eq!(sim.positions(), &[(0, 0), (0, 11)]);
/// assert_eq!(report.reached(), 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait Behaviour: std::fmt::Debug {
    /// The goal now.
    fn goal(&self) -> Coord;

    /// Writes the inputs of field `layer` for this tick. A behaviour whose goal moves by
    /// itself moves it here, at ticks ≥ 1, in the call for the first layer that depends on
    /// the goal ([`Surround`]: its main field, eqs. 13–14, after the evading goal has read
    /// its own field). Cells the behaviour reads beyond the robots' own are marked with
    /// [`Inputs::watch`].
    ///
    /// # Errors
    /// A [`PlanningError`] from [`Inputs`].
    fn inputs(&mut self, layer: usize, world: &World<'_>, inputs: &mut Inputs) -> Result<()>;

    /// For every robot, whether it has reached what the behaviour asks of it.
    fn reached(&self, world: &World<'_>) -> Vec<bool>;

    /// Checks the behaviour against the world before the first tick (cells on the map,
    /// settings in range). By default nothing is checked.
    ///
    /// # Errors
    /// A [`PlanningError`] naming what is wrong.
    fn check(&self, world: &World<'_>) -> Result<(), PlanningError> {
        let _ = world;
        Ok(())
    }

    /// The behaviour's fields, when it has more than one or a leader: `Some(self)` for a
    /// behaviour that implements [`Layers`]. By default one field, which every robot
    /// ascends.
    fn layers(&self) -> Option<&dyn Layers> {
        None
    }

    /// The behaviour's motion, when its state follows the robots' moves or its goal moves
    /// by itself: `Some(self)` for a behaviour that implements [`Motion`]. By default none.
    fn motion(&mut self) -> Option<&mut dyn Motion> {
        None
    }

    /// What the report of a run that ended with `outcome` says beyond the robots' moves
    /// (the walls that keep robots from their aims, a formation's slots). By default
    /// nothing.
    fn extras(&self, world: &World<'_>, outcome: Ending) -> Extras {
        let _ = (world, outcome);
        Extras::default()
    }

    /// The cells to mark in pictures (a formation's slots). By default none.
    fn marks(&self) -> Vec<Coord> {
        Vec::new()
    }
}

impl<B: Behaviour + ?Sized> Behaviour for Box<B> {
    fn goal(&self) -> Coord {
        (**self).goal()
    }
    fn inputs(&mut self, layer: usize, world: &World<'_>, inputs: &mut Inputs) -> Result<()> {
        (**self).inputs(layer, world, inputs)
    }
    fn reached(&self, world: &World<'_>) -> Vec<bool> {
        (**self).reached(world)
    }
    fn check(&self, world: &World<'_>) -> Result<(), PlanningError> {
        (**self).check(world)
    }
    fn layers(&self) -> Option<&dyn Layers> {
        (**self).layers()
    }
    fn motion(&mut self) -> Option<&mut dyn Motion> {
        (**self).motion()
    }
    fn extras(&self, world: &World<'_>, outcome: Ending) -> Extras {
        (**self).extras(world, outcome)
    }
    fn marks(&self) -> Vec<Coord> {
        (**self).marks()
    }
}

/// A behaviour of several fields ([`Behaviour::layers`]): how many, which leads to the goal,
/// and which robot ascends which; and the leader, who moves first.
pub trait Layers {
    /// How many fields the behaviour diffuses each tick (at least 1).
    fn count(&self) -> usize;

    /// The field robot `robot` ascends, or `None` if it stays where it is.
    fn layer_of(&self, robot: usize, world: &World<'_>) -> Option<usize>;

    /// The field towards the goal, read for the report's `unreachable` flags and for
    /// pictures. Defaults to layer 0.
    fn goal_layer(&self) -> usize {
        0
    }

    /// The robot that moves first, before the others, if the behaviour has a leader (the
    /// report names it).
    fn leader(&self) -> Option<usize> {
        None
    }
}

/// A behaviour whose state follows the robots ([`Behaviour::motion`]): told of every move
/// and of the end of every tick, and at rest or not.
pub trait Motion {
    /// Told of every move as it happens.
    fn moved(&mut self, robot: usize, from: Coord, to: Coord) {
        let _ = (robot, from, to);
    }

    /// Told when a tick's moves are done.
    fn end_tick(&mut self, world: &World<'_>) {
        let _ = world;
    }

    /// Whether the behaviour itself is at rest (a moving goal that has stopped). A run
    /// settles only when no robot moves, no field changes and the behaviour is at rest.
    fn at_rest(&self) -> bool {
        true
    }
}

/// What a behaviour adds to a run's report ([`Behaviour::extras`]): the simulator copies
/// these into the [`RunReport`](crate::RunReport). Start from [`Extras::default`], which adds nothing.
#[derive(Debug, Clone, Default, PartialEq)]
#[non_exhaustive]
pub struct Extras {
    /// Per robot, whether it is walled off from its aim ([`crate::RobotReport::walled_off`]);
    /// empty for none.
    pub walled_off: Vec<bool>,
    /// For formations: [`RunReport::formation_error`](crate::RunReport::formation_error).
    pub formation_error: Option<f64>,
    /// For formations: [`RunReport::time_to_form`](crate::RunReport::time_to_form).
    pub time_to_form: Option<usize>,
    /// For formations: [`RunReport::formation`](crate::RunReport::formation).
    pub formation: Option<FormationReport>,
}
