//! The step bound of the (max, +) diffusion, and an observer that holds a run to it.

use super::NoGuarantee;
use crate::cell::{Cell, Real};
use crate::error::CoreError;
use crate::output::Output;
use crate::rule::MaxPlusRule;
use crate::run::Stepper;
use std::ops::ControlFlow;

/// How long a monotone (max, +) diffusion can take: see [`diffusion_bound`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffusionBound {
    changeable: usize,
    max_steps: usize,
    output: Output,
}

impl DiffusionBound {
    /// The cells whose value can change: open (gain ≠ 0) and not fixed.
    pub fn changeable(&self) -> usize {
        self.changeable
    }

    /// The most synchronous steps a run until stable (tolerance 0) takes, the confirming step
    /// included: [`DiffusionBound::changeable`] + 2.
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// A watch that holds a run to this bound.
    pub fn watch<T>(self) -> MonotoneWatch<T> {
        MonotoneWatch {
            bound: self,
            last: None,
            seen: 0,
            broken: None,
        }
    }
}

/// Checks that a (max, +) rule is monotone and bounds its synchronous run.
///
/// The rule must be the one the [`crate::Ordered`] schedule accepts: `f` the identity or
/// `|·|`, gains in {0, 1} (or −1 with `|·|`), every weight ≤ 0 and a centre tap of weight 0.
/// Then, from any initial state, the outputs `f(x)` never fall after the first step (the
/// centre tap keeps each cell's own value in its maximum; only closed cells drop to 0 in
/// step 1), and the state is final once every optimal path has been walked: a path runs
/// through distinct changeable cells, so after at most `N + 1` steps, `N` the number of
/// changeable cells, nothing moves, and step `N + 2` confirms it with a residual of 0.
/// The active-set schedule takes exactly the same steps.
///
/// ```
/// use cnn_core::{CloningTemplate, Execution, MaxPlusRule, Moore, Synchronous, StepperExt, Stop, Boundary};
/// use cnn_core::verify::diffusion_bound;
/// use ndarray::Array2;
/// let a = CloningTemplate::from_fn(Moore(1).offsets(2)?, |o| -((o[0] * o[0] + o[1] * o[1]) as f64).sqrt());
/// let mut goal = Array2::from_elem((8, 8), false);
/// goal[(0, 0)] = true;
/// let rule = MaxPlusRule::new(&a, ndarray::Ix2(8, 8))?.with_fixed(goal.view())?;
/// let bound = diffusion_bound(&rule)?;
/// let mut watch = bound.watch();
/// let mut x0 = Array2::zeros((8, 8));
/// x0[(0, 0)] = 100.0;
/// let mut sim = Synchronous::new(rule, x0, Boundary::Fixed(0.0), Execution::Serial)?;
/// sim.run_observed(&Stop::new(0.0, bound.max_steps())?, |s, _| watch.observe(s))?;
/// assert!(watch.finish()? <= bound.max_steps());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`NoGuarantee::NotMonotone`] naming the first setting that breaks monotonicity.
pub fn diffusion_bound<T: Real>(rule: &MaxPlusRule<T>) -> Result<DiffusionBound, NoGuarantee> {
    crate::ordered::check_monotone(rule).map_err(|e| match e {
        CoreError::NotMonotone { what, value } => NoGuarantee::NotMonotone { what, value },
        other => NoGuarantee::Core(other),
    })?;
    let n: usize = rule.shape().iter().product();
    let changeable = (0..n)
        .filter(|&c| {
            let open = rule.gain.as_ref().is_none_or(|g| g[c] != T::zero());
            let fixed = rule.fixed.as_ref().is_some_and(|f| f[c]);
            open && !fixed
        })
        .count();
    Ok(DiffusionBound {
        changeable,
        max_steps: changeable + 2,
        output: rule.output(),
    })
}

/// Watches a diffusion run: its outputs never fall after the first step, and it stays within
/// its [`DiffusionBound`]. Feed it to [`crate::StepperExt::run_observed`].
#[derive(Debug, Clone)]
pub struct MonotoneWatch<T> {
    bound: DiffusionBound,
    last: Option<Vec<T>>,
    seen: usize,
    broken: Option<NoGuarantee>,
}

impl<T: Real> MonotoneWatch<T> {
    /// Checks the state of `sim` after a step, and breaks the run at the first violation.
    pub fn observe<S: Stepper<Cell = T> + ?Sized>(&mut self, sim: &S) -> ControlFlow<()> {
        let step = sim.steps();
        self.seen = step;
        if step > self.bound.max_steps {
            self.broken = Some(NoGuarantee::Overran {
                steps: step,
                bound: self.bound.max_steps,
            });
            return ControlFlow::Break(());
        }
        let view = sim.view();
        let y: Vec<T> = view.iter().map(|&x| self.bound.output.apply(x)).collect();
        if let Some(last) = &self.last
            && let Some(i) =
                (0..y.len()).find(|&i| y[i].partial_cmp(&last[i]).is_none_or(|o| o.is_lt()))
        {
            let mut cell = crate::grid::unravel(i, view.shape());
            cell.remove(0); // the layer axis
            self.broken = Some(NoGuarantee::Fell {
                step,
                cell,
                before: Cell::to_f64(last[i]),
                after: Cell::to_f64(y[i]),
            });
            return ControlFlow::Break(());
        }
        self.last = Some(y);
        ControlFlow::Continue(())
    }

    /// The verdict: the steps seen, if the run kept to its bound and never fell.
    ///
    /// # Errors
    /// [`NoGuarantee::Fell`] or [`NoGuarantee::Overran`].
    pub fn finish(self) -> Result<usize, NoGuarantee> {
        match self.broken {
            Some(e) => Err(e),
            None => Ok(self.seen),
        }
    }
}
