//! Building a network layer by layer.

use super::terms::{Compiled, DelayLine, Sources};
use super::{Layer, Link, Network};
use crate::boundary::Boundary;
use crate::cell::Real;
use crate::correlate::bias_map;
use crate::error::CoreError;
use crate::execution::{Execution, for_each_row};
use crate::grid::{Halo, cell_count};
use crate::kernel::Kernel;
use crate::neighbourhood::Offsets;
use crate::nonlinear::{Interaction, Operand};
use crate::output::Output;
use crate::rule::{per_cell, per_cell_owned};
use crate::semiring::SumProduct;
use crate::template::Template;
use ndarray::{Array, ArrayView, Dimension};
use std::collections::VecDeque;

/// Builds a [`Network`] layer by layer.
///
/// ```
/// use cnn_core::{Boundary, CloningTemplate, Execution, Integrator, NetworkBuilder, Output, Stepper, StepperExt, Stop};
/// use ndarray::Array2;
/// // One uncoupled layer: dx/dt = −x + 0.5, so x → 0.5.
/// let mut b = NetworkBuilder::new(ndarray::Ix2(4, 4), Execution::Serial)?;
/// let l = b.layer(Array2::zeros((4, 4)), Output::Saturation, Boundary::Fixed(0.0))?;
/// b.bias(l, 0.5)?;
/// let mut sim = b.build()?.continuous(Integrator::Rk4, 0.1)?;
/// sim.run_until_stable(&Stop::new(1e-9, 10_000)?)?;
/// assert!((sim.state(0).unwrap()[(2, 2)] - 0.5f64).abs() < 1e-8);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct NetworkBuilder<T, D> {
    dim: D,
    n: usize,
    layers: Vec<Layer<T>>,
    /// (to, from, compiled kernel) until the halo radii are known.
    pending: Vec<(usize, usize, Kernel<T>)>,
    /// Static images the interactions read, with their boundaries.
    inputs: Vec<(Vec<T>, Boundary<T>)>,
    /// (to, interaction, its validated offsets).
    interactions: Vec<(usize, Interaction<T>, Offsets)>,
    /// (to, from, kernel, delay).
    delayed: Vec<(usize, usize, Kernel<T>, f64)>,
    exec: Execution,
}

impl<T: Real, D: Dimension> NetworkBuilder<T, D> {
    /// Starts a network on a lattice of shape `dim`.
    ///
    /// # Errors
    /// [`CoreError::EmptyLattice`] or [`CoreError::TooLarge`].
    pub fn new(dim: D, exec: Execution) -> Result<Self, CoreError> {
        let n = cell_count(dim.slice())?;
        Ok(NetworkBuilder {
            dim,
            n,
            layers: Vec::new(),
            pending: Vec::new(),
            inputs: Vec::new(),
            interactions: Vec::new(),
            delayed: Vec::new(),
            exec,
        })
    }

    /// Adds a layer with initial state `initial`, output function `output` and state/output
    /// boundary `boundary`, and returns its index. Its bias starts at 0.
    ///
    /// # Errors
    /// [`CoreError::ShapeMismatch`] or [`CoreError::NonFiniteValue`] for `initial`.
    pub fn layer(
        &mut self,
        initial: Array<T, D>,
        output: Output,
        boundary: Boundary<T>,
    ) -> Result<usize, CoreError> {
        let initial = per_cell_owned("initial state", self.dim.slice(), initial)?;
        output.check()?;
        boundary.check()?;
        self.layers.push(Layer {
            links: Vec::new(),
            interactions: Vec::new(),
            nonlinear: false,
            bias: vec![T::zero(); self.n],
            output,
            boundary,
            fixed: None,
            initial,
        });
        Ok(self.layers.len() - 1)
    }

    /// Replaces the initial state of layer `to` by `initial`, taken without a copy when it
    /// is in standard order. A caller whose x(0) is also the image the control terms read
    /// can add the layer with [`Array::zeros`] (whose pages the allocator hands out
    /// untouched), read the image for the control terms, and move it in here last: then the
    /// image and a copy of it are never held together.
    ///
    /// # Errors
    /// [`CoreError::NoSuchLayer`]; [`CoreError::ShapeMismatch`] or
    /// [`CoreError::NonFiniteValue`] for `initial`.
    pub fn initial(&mut self, to: usize, initial: Array<T, D>) -> Result<&mut Self, CoreError> {
        self.check_layer(to)?;
        self.layers[to].initial = per_cell_owned("initial state", self.dim.slice(), initial)?;
        Ok(self)
    }

    fn check_layer(&self, index: usize) -> Result<(), CoreError> {
        if index < self.layers.len() {
            Ok(())
        } else {
            Err(CoreError::NoSuchLayer {
                index,
                layers: self.layers.len(),
            })
        }
    }

    /// Feedback from layer `from` into layer `to` through template `a`: adds `A ⊛ f(x_from)`.
    ///
    /// # Errors
    /// [`CoreError::NoSuchLayer`], or the template's errors.
    pub fn feedback(
        &mut self,
        to: usize,
        from: usize,
        a: &impl Template<T>,
    ) -> Result<&mut Self, CoreError> {
        self.check_layer(to)?;
        self.check_layer(from)?;
        let kernel = Kernel::compile::<SumProduct>(a, self.dim.slice())?;
        self.pending.push((to, from, kernel));
        Ok(self)
    }

    /// Control of layer `to` by input `u` through template `b`, reading `input_boundary` beyond
    /// the edge: adds `B ⊛ u` to the layer's bias map, once.
    ///
    /// # Errors
    /// [`CoreError::NoSuchLayer`], shape errors, or the template's errors.
    pub fn control(
        &mut self,
        to: usize,
        b: &impl Template<T>,
        u: ArrayView<'_, T, D>,
        input_boundary: Boundary<T>,
    ) -> Result<&mut Self, CoreError> {
        self.check_layer(to)?;
        if u.shape() != self.dim.slice() {
            return Err(CoreError::ShapeMismatch {
                what: "input u",
                expected: self.dim.slice().to_vec(),
                found: u.shape().to_vec(),
            });
        }
        let w = bias_map(b, u, T::zero(), input_boundary, self.exec)?;
        let bias = &mut self.layers[to].bias;
        if bias.iter().all(|b| *b == T::zero()) {
            // The first term of the bias: the map itself, with no second pass.
            *bias = w.into_raw_vec_and_offset().0;
        } else {
            for (acc, &v) in bias.iter_mut().zip(w.iter()) {
                *acc = *acc + v;
            }
        }
        Ok(self)
    }

    /// Registers a static image for [`Operand::Input`], read with `boundary` beyond the
    /// edge, and returns its index.
    ///
    /// # Errors
    /// Shape or non-finite errors for `u`, or a non-finite fixed boundary.
    pub fn input(
        &mut self,
        u: ArrayView<'_, T, D>,
        boundary: Boundary<T>,
    ) -> Result<usize, CoreError> {
        let u = per_cell("input u", self.dim.slice(), u)?;
        boundary.check()?;
        self.inputs.push((u, boundary));
        Ok(self.inputs.len() - 1)
    }

    /// Adds the nonlinear `interaction` to layer `to` (see [`Interaction`]). One that reads
    /// only inputs is constant and is added to the bias map once; the others are evaluated
    /// with every derivative.
    ///
    /// # Errors
    /// [`CoreError::NoSuchLayer`] or [`CoreError::NoSuchInput`] for an operand that does not
    /// exist, [`CoreError::EmptyTemplate`] without taps, [`CoreError::DimensionMismatch`]
    /// for an offset with the wrong number of coordinates.
    pub fn interaction(
        &mut self,
        to: usize,
        interaction: Interaction<T>,
    ) -> Result<&mut Self, CoreError> {
        self.check_layer(to)?;
        for op in interaction.operands() {
            match op {
                Operand::State(m) | Operand::Output(m) => self.check_layer(m)?,
                Operand::Input(i) if i >= self.inputs.len() => {
                    return Err(CoreError::NoSuchInput {
                        index: i,
                        inputs: self.inputs.len(),
                    });
                }
                Operand::Input(_) => {}
            }
        }
        let offsets = Offsets::new(
            self.dim.ndim(),
            interaction.taps().iter().map(|(o, _)| o.as_slice()),
        )?;
        self.interactions.push((to, interaction, offsets));
        Ok(self)
    }

    /// Feedback from the outputs of layer `from` `delay` time units ago into layer `to`
    /// through template `a`: adds `A ⊛ f(x_from(t − delay))`. Before the start the outputs
    /// are those of the initial state. In continuous time the outputs between two steps are
    /// interpolated linearly, and a delay shorter than the step reads the last step; in
    /// discrete time `delay` counts steps.
    ///
    /// Memory: the link keeps the outputs of every step within `delay` of the present, so a
    /// run holds up to `(delay / dt + 2) × cells × size_of::<T>()` bytes for it (with a step
    /// `dt`; Dormand–Prince's smallest step decides), reached once the run passes `delay`.
    ///
    /// # Errors
    /// [`CoreError::NoSuchLayer`], [`CoreError::InvalidTolerance`] naming `delay` unless it
    /// is finite and > 0, or the template's errors.
    pub fn delayed_feedback(
        &mut self,
        to: usize,
        from: usize,
        a: &impl Template<T>,
        delay: f64,
    ) -> Result<&mut Self, CoreError> {
        self.check_layer(to)?;
        self.check_layer(from)?;
        if !(delay.is_finite() && delay > 0.0) {
            return Err(CoreError::InvalidTolerance {
                what: "delay",
                value: delay,
                rule: "finite and > 0",
            });
        }
        let kernel = Kernel::compile::<SumProduct>(a, self.dim.slice())?;
        self.delayed.push((to, from, kernel, delay));
        Ok(self)
    }

    /// Adds the constant bias `z` (the current I) to layer `to`.
    ///
    /// # Errors
    /// [`CoreError::NoSuchLayer`], or [`CoreError::NonFiniteValue`] for a NaN or infinite `z`.
    pub fn bias(&mut self, to: usize, z: T) -> Result<&mut Self, CoreError> {
        self.check_layer(to)?;
        if !crate::Cell::is_finite(z) {
            return Err(CoreError::NonFiniteSetting {
                what: "bias z",
                value: z.to_f64(),
            });
        }
        self.layers[to].bias.iter_mut().for_each(|b| *b = *b + z);
        Ok(self)
    }

    /// Adds a whole bias map to layer `to`.
    ///
    /// # Errors
    /// [`CoreError::NoSuchLayer`], shape or non-finite errors.
    pub fn bias_map(&mut self, to: usize, w: ArrayView<'_, T, D>) -> Result<&mut Self, CoreError> {
        self.check_layer(to)?;
        let w = per_cell("bias map", self.dim.slice(), w)?;
        for (acc, v) in self.layers[to].bias.iter_mut().zip(w) {
            *acc = *acc + v;
        }
        Ok(self)
    }

    /// The fixed-state mask of layer `to`: cells where it is `true` keep their initial state.
    ///
    /// # Errors
    /// [`CoreError::NoSuchLayer`] or a shape error.
    pub fn fixed(
        &mut self,
        to: usize,
        mask: ArrayView<'_, bool, D>,
    ) -> Result<&mut Self, CoreError> {
        self.check_layer(to)?;
        self.layers[to].fixed = Some(per_cell("fixed mask", self.dim.slice(), mask)?);
        Ok(self)
    }

    /// Finishes the network.
    ///
    /// # Errors
    /// [`CoreError::NoLayers`] with no layers; [`CoreError::NeighbourhoodTooWide`] when a
    /// periodic layer is narrower than a template that reads it.
    pub fn build(self) -> Result<Network<T, D>, CoreError> {
        if self.layers.is_empty() {
            return Err(CoreError::NoLayers);
        }
        let shape = self.dim.slice();
        let ndim = shape.len();
        let mut layers = self.layers;
        let grow = |radius: &mut Vec<usize>, need: Vec<usize>| {
            for (r, n) in radius.iter_mut().zip(need) {
                *r = (*r).max(n);
            }
        };
        // The halo radius of every layer's outputs and states, and of every input.
        let mut radius = vec![vec![0; ndim]; layers.len()];
        let mut state_radius: Vec<Option<Vec<usize>>> = vec![None; layers.len()];
        let mut input_radius = vec![vec![0; ndim]; self.inputs.len()];
        for (_, from, kernel) in &self.pending {
            grow(&mut radius[*from], kernel.offsets.radius());
        }
        for (_, interaction, offsets) in &self.interactions {
            let need = offsets.radius();
            for op in interaction.operands() {
                match op {
                    Operand::Output(m) => grow(&mut radius[m], need.clone()),
                    Operand::State(m) => {
                        grow(
                            state_radius[m].get_or_insert_with(|| vec![0; ndim]),
                            need.clone(),
                        );
                    }
                    Operand::Input(i) => grow(&mut input_radius[i], need.clone()),
                }
            }
        }
        let halos = layers
            .iter()
            .zip(&radius)
            .map(|(l, r)| Halo::new(shape, r, l.boundary, T::zero()))
            .collect::<Result<Vec<_>, _>>()?;
        let mut state_halos = Vec::new();
        for (m, (l, r)) in layers.iter().zip(&state_radius).enumerate() {
            if let Some(r) = r {
                state_halos.push((m, Halo::new(shape, r, l.boundary, T::zero())?));
            }
        }
        let mut inputs = Vec::with_capacity(self.inputs.len());
        for ((u, boundary), r) in self.inputs.iter().zip(&input_radius) {
            let mut halo = Halo::new(shape, r, *boundary, T::zero())?;
            halo.fill_from(u, |v, out| out.copy_from_slice(v), self.exec);
            inputs.push(halo);
        }
        for (to, from, kernel) in self.pending {
            let taps = kernel
                .offsets
                .iter()
                .map(|o| halos[from].geom.tap_offset(o))
                .collect();
            layers[to].links.push(Link { from, kernel, taps });
        }
        // Interactions: those that read only inputs go into the bias now.
        for (to, interaction, _) in &self.interactions {
            let constant = interaction
                .operands()
                .all(|op| matches!(op, Operand::Input(_)));
            let sources = Sources {
                outputs: &halos,
                states: &state_halos,
                inputs: &inputs,
            };
            let compiled = Compiled::new(interaction, &sources).map_err(|op| match op {
                Operand::Input(index) => CoreError::NoSuchInput {
                    index,
                    inputs: inputs.len(),
                },
                Operand::State(index) | Operand::Output(index) => CoreError::NoSuchLayer {
                    index,
                    layers: halos.len(),
                },
            })?;
            let layer = &mut layers[*to];
            if constant {
                let cols = halos[*to].geom.cols;
                for_each_row(
                    self.exec,
                    &mut layer.bias,
                    cols,
                    #[inline(always)]
                    |row, acc| {
                        compiled.accumulate(&sources, row, acc);
                        0.0
                    },
                );
            } else {
                layer.interactions.push(compiled);
                layer.nonlinear = true;
            }
        }
        let mut delays = Vec::with_capacity(self.delayed.len());
        for (to, from, kernel, delay) in self.delayed {
            let boundary = layers[from].boundary;
            let halo = Halo::new(shape, &kernel.offsets.radius(), boundary, T::zero())?;
            let taps = kernel
                .offsets
                .iter()
                .map(|o| halo.geom.tap_offset(o))
                .collect();
            layers[to].nonlinear = true;
            delays.push(DelayLine {
                to,
                delay,
                link: Link { from, kernel, taps },
                halo,
                history: VecDeque::new(),
                scratch: Vec::new(),
            });
        }
        let mut net = Network {
            dim: self.dim,
            n: self.n,
            layers,
            halos,
            state_halos,
            inputs,
            delays,
            exec: self.exec,
        };
        if !net.delays.is_empty() {
            let x0: Vec<T> = net
                .layers
                .iter()
                .flat_map(|l| l.initial.iter().copied())
                .collect();
            net.record(0.0, &x0);
        }
        Ok(net)
    }
}

#[cfg(test)]
mod tests {
    use super::NetworkBuilder;
    use crate::{Boundary, CoreError, Execution, Output};
    use ndarray::Array2;

    /// `initial` replaces a layer's x(0), and names what is wrong with a bad one.
    #[test]
    fn initial_replaces_the_state_a_layer_starts_from() {
        let mut b = NetworkBuilder::new(ndarray::Ix2(2, 3), Execution::Serial).unwrap();
        let l = b
            .layer(
                Array2::zeros((2, 3)),
                Output::Saturation,
                Boundary::Fixed(0.0),
            )
            .unwrap();
        let x0 = Array2::from_shape_fn((2, 3), |(i, j)| (i * 3 + j) as f64 / 10.0);
        b.initial(l, x0.clone()).unwrap();
        assert!(matches!(
            b.initial(1, x0.clone()),
            Err(CoreError::NoSuchLayer {
                index: 1,
                layers: 1
            })
        ));
        assert!(matches!(
            b.initial(l, Array2::zeros((3, 2))),
            Err(CoreError::ShapeMismatch { .. })
        ));
        assert!(matches!(
            b.initial(l, Array2::from_elem((2, 3), f64::NAN)),
            Err(CoreError::NonFiniteValue { .. })
        ));
        // The failed calls left the state that was set.
        assert_eq!(
            b.build().unwrap().layers[0].initial,
            x0.into_raw_vec_and_offset().0
        );
    }
}
