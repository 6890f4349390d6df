//! A convergence kit: checks that say *why* a run must settle, and observers that watch it
//! happen.
//!
//! - **Chua–Yang networks.** [`Energy`] is the Lyapunov function of Chua and Yang (1988) for
//!   one layer, on any lattice and boundary: `E = −½ Σ y_c (A⊛y)_c + Σ ∫₀^{y_c} f⁻¹ − Σ w_c y_c`.
//!   When the coupling the cells actually see (template *and* boundary) is symmetric, `E`
//!   never increases along a continuous-time trajectory; [`EnergyWatch`] checks that step by
//!   step. [`complete_stability`] and [`binary_outputs`] state the theorem's two conditions
//!   (a symmetric coupling; a self-feedback `a₀₀ > 1`) and return the first cell or tap that
//!   breaks them.
//! - **(max, +) diffusion.** [`diffusion_bound`] checks that a [`crate::MaxPlusRule`] is monotone and
//!   gives the number of synchronous steps within which it settles; [`MonotoneWatch`] checks
//!   that the outputs never fall and that the run stays within the bound.
//! - **Outcomes.** [`symmetric`] checks a template, [`check_binary`] an output.
//!
//! Every check returns `Result<_, NoGuarantee>`: the error names the tap, cell or step that
//! breaks the guarantee, so that a failing property test says what went wrong.
//!
//! ```
//! use cnn_core::verify::{binary_outputs, check_binary, Energy};
//! use cnn_core::{Boundaries, Boundary, ChuaYang, CloningTemplate, Execution, Integrator, Moore, Output, StepperExt, Stop};
//! use ndarray::Array2;
//!
//! let a = CloningTemplate::from_fn(Moore(1).offsets(2)?, |o| if o == [0, 0] { 2.0 } else { 0.25 });
//! let b = CloningTemplate::centre(2, 1.0)?;
//! let u = Array2::from_shape_fn((6, 6), |(i, j)| if (i + j) % 3 == 0 { 1.0 } else { -0.5 });
//! let net = ChuaYang { a, b, z: 0.1 }.network(u.view(), Array2::zeros((6, 6)),
//!     Boundaries::both(Boundary::Periodic), Output::Saturation, Execution::Serial)?;
//! binary_outputs(&net, 0)?; // the theorem applies: symmetric, a00 = 2 > 1
//!
//! let mut watch = Energy::of(&net, 0)?.watch(1e-9);
//! let mut sim = net.continuous(Integrator::Rk4, 0.1)?;
//! sim.run_observed(&Stop::new(1e-7, 100_000)?, |s, _| watch.observe(s))?;
//! watch.finish()?; // the energy never rose
//! check_binary(sim.output(0).unwrap().view(), 1e-6)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod diffusion;
mod energy;

pub use diffusion::{DiffusionBound, MonotoneWatch, diffusion_bound};
pub use energy::{Energy, EnergyWatch, binary_outputs, complete_stability};

use crate::cell::Cell;
use crate::error::CoreError;
use crate::output::Output;
use crate::template::{Template, Weights};
use ndarray::{ArrayView, Dimension};

/// Why a convergence guarantee does not hold, or why a run broke it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NoGuarantee {
    /// A template weight differs from its mirror image: `a(k) ≠ a(−k)`.
    #[error(
        "the template is not symmetric: a{offset:?} = {weight} but a{mirror:?} = {mirror_weight}"
    )]
    Asymmetric {
        /// The tap's offset.
        offset: Vec<isize>,
        /// Its weight.
        weight: f64,
        /// The mirrored offset.
        mirror: Vec<isize>,
        /// The weight there (0 when the template has no such tap).
        mirror_weight: f64,
    },
    /// A space-variant or gated tap: symmetry depends on the lattice, so check the network.
    #[error(
        "tap {offset:?} is not a cloning weight; check the network's coupling with Energy::symmetric"
    )]
    NotCloning {
        /// The tap's offset.
        offset: Vec<isize>,
    },
    /// The coupling the cells see, boundary included, is not symmetric between two cells.
    #[error(
        "the coupling is not symmetric: cell {from:?} reads cell {to:?} with weight {forward}, but {to:?} reads {from:?} with {backward} (boundary {boundary})"
    )]
    AsymmetricCoupling {
        /// The reading cell.
        from: Vec<usize>,
        /// The cell it reads.
        to: Vec<usize>,
        /// The total weight with which `from` reads `to`.
        forward: f64,
        /// The total weight with which `to` reads `from`.
        backward: f64,
        /// The state boundary, which folds taps onto edge cells.
        boundary: String,
    },
    /// The layer is fed by another layer: no single-layer energy exists.
    #[error(
        "layer {layer} reads layer {from}: the energy is defined for a layer that reads only itself"
    )]
    CrossLayer {
        /// The layer.
        layer: usize,
        /// The other layer it reads.
        from: usize,
    },
    /// The layer has nonlinear interactions or delayed feedback, which the Chua–Yang energy
    /// does not cover.
    #[error(
        "layer {layer} has nonlinear or delayed terms: the energy covers linear, undelayed coupling only"
    )]
    Nonlinear {
        /// The layer.
        layer: usize,
    },
    /// The output function does not admit the guarantee.
    #[error("output {output:?}: {needs}")]
    Output {
        /// The output function.
        output: Output,
        /// What the guarantee needs.
        needs: &'static str,
    },
    /// A cell's self-feedback is at most 1, so its output need not saturate.
    #[error("self-feedback a00 = {a00} at cell {cell:?} is not > 1")]
    WeakSelfFeedback {
        /// The cell.
        cell: Vec<usize>,
        /// Its total self-feedback.
        a00: f64,
    },
    /// An output that is not ±1.
    #[error("output {value} at cell {cell:?} is not binary (±1)")]
    NotBinary {
        /// The cell (layer first for multi-layer views).
        cell: Vec<usize>,
        /// The output there.
        value: f64,
    },
    /// A (max, +) rule that is not monotone.
    #[error("the rule is not monotone: {what} = {value}")]
    NotMonotone {
        /// The offending setting.
        what: &'static str,
        /// Its value (NaN when it has none).
        value: f64,
    },
    /// The energy rose during a step.
    #[error("the energy rose at step {step}: {before} -> {after}")]
    EnergyRose {
        /// The step (1-based).
        step: usize,
        /// The energy before it.
        before: f64,
        /// The energy after it.
        after: f64,
    },
    /// An output of a monotone diffusion fell during a step.
    #[error("the output of cell {cell:?} fell at step {step}: {before} -> {after}")]
    Fell {
        /// The step (1-based).
        step: usize,
        /// The cell (layer first).
        cell: Vec<usize>,
        /// The output before the step.
        before: f64,
        /// The output after it.
        after: f64,
    },
    /// The run took more steps than the bound allows.
    #[error("the run was still going at step {steps}, beyond its bound of {bound} steps")]
    Overran {
        /// The step the run reached.
        steps: usize,
        /// The bound.
        bound: usize,
    },
    /// The network or rule could not be read (a missing layer, for example).
    #[error(transparent)]
    Core(#[from] CoreError),
}

/// Checks that a cloning template is symmetric, `a(k) = a(−k)` for every tap: the condition of
/// Chua and Yang's convergence theorem on the template. (The coupling the cells actually see
/// also depends on the boundary: [`Energy::symmetric`] checks that.)
///
/// ```
/// use cnn_core::{CloningTemplate, verify::{symmetric, NoGuarantee}};
/// use ndarray::arr2;
/// let a = CloningTemplate::from_dense(arr2(&[[0.0, 1.0, 0.0], [0.5, 2.0, 0.5], [0.0, 1.0, 0.0]]).view())?;
/// assert!(symmetric(&a).is_ok());
/// let b = CloningTemplate::from_dense(arr2(&[[0.0, 1.0, 0.0], [0.5, 2.0, 0.0], [0.0, 0.0, 0.0]]).view())?;
/// assert!(matches!(symmetric(&b), Err(NoGuarantee::Asymmetric { .. })));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`NoGuarantee::Asymmetric`] naming the first tap whose mirror differs, or
/// [`NoGuarantee::NotCloning`] for a space-variant or gated tap.
pub fn symmetric<T: Cell>(template: &impl Template<T>) -> Result<(), NoGuarantee> {
    let offsets = template.offsets();
    let weight = |k: usize| match template.weights(k) {
        Weights::Cloning(w) => Ok(w.to_f64()),
        _ => Err(NoGuarantee::NotCloning {
            offset: offsets.get(k).to_vec(),
        }),
    };
    for (k, offset) in offsets.iter().enumerate() {
        let w = weight(k)?;
        let mirror: Vec<isize> = offset.iter().map(|o| -o).collect();
        let m = match offsets.iter().position(|o| o == mirror.as_slice()) {
            Some(j) => weight(j)?,
            None => 0.0,
        };
        if w != m {
            return Err(NoGuarantee::Asymmetric {
                offset: offset.to_vec(),
                weight: w,
                mirror,
                mirror_weight: m,
            });
        }
    }
    Ok(())
}

/// Checks that every value of `y` is ±1 within `tolerance`: the binary output the
/// stability theorem promises when `a₀₀ > 1`.
///
/// # Errors
/// [`NoGuarantee::NotBinary`] naming the first cell that is not.
pub fn check_binary<T: Cell, D: Dimension>(
    y: ArrayView<'_, T, D>,
    tolerance: f64,
) -> Result<(), NoGuarantee> {
    match y.indexed_iter().find(|(_, v)| {
        let off = (v.to_f64().abs() - 1.0).abs();
        off.is_nan() || off > tolerance
    }) {
        Some((index, v)) => Err(NoGuarantee::NotBinary {
            cell: index.into_pattern_vec(),
            value: v.to_f64(),
        }),
        None => Ok(()),
    }
}

/// Coordinates of an ndarray index pattern as a `Vec`.
trait PatternVec {
    fn into_pattern_vec(self) -> Vec<usize>;
}

impl<P: ndarray::IntoDimension> PatternVec for P {
    fn into_pattern_vec(self) -> Vec<usize> {
        self.into_dimension().slice().to_vec()
    }
}
