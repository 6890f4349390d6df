//! Nonlinear interactions and delayed feedback laid out on a network's halos.

use super::Link;
use crate::cell::{Real, real};
use crate::execution::Execution;
use crate::grid::Halo;
use crate::nonlinear::{Argument, Interaction, Operand, Piecewise};
use std::collections::VecDeque;

/// The halos an interaction reads: every layer's outputs, the states some interaction reads
/// (with their layers), and the images.
pub(super) struct Sources<'a, T> {
    pub(super) outputs: &'a [Halo<T>],
    pub(super) states: &'a [(usize, Halo<T>)],
    pub(super) inputs: &'a [Halo<T>],
}

/// Where an operand's halo is in [`Sources`]: resolved when the network is built, so that
/// every slot names a halo that exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Slot {
    Output(usize),
    /// An index into `Sources::states`.
    State(usize),
    Input(usize),
}

impl<'a, T> Sources<'a, T> {
    pub(super) fn halo(&self, slot: Slot) -> &'a Halo<T> {
        match slot {
            Slot::Output(m) => &self.outputs[m],
            Slot::State(k) => &self.states[k].1,
            Slot::Input(i) => &self.inputs[i],
        }
    }

    /// The slot of `op` (its layer's state halo is the one the builder made for it), or the
    /// operand back when there is none.
    pub(super) fn slot(&self, op: Operand) -> Result<Slot, Operand> {
        let slot = match op {
            Operand::Output(m) => (m < self.outputs.len()).then_some(Slot::Output(m)),
            Operand::State(m) => self
                .states
                .iter()
                .position(|(layer, _)| *layer == m)
                .map(Slot::State),
            Operand::Input(i) => (i < self.inputs.len()).then_some(Slot::Input(i)),
        };
        slot.ok_or(op)
    }
}

/// A neighbour read: the halo and the padded offset of each tap.
#[derive(Debug, Clone)]
pub(super) struct Read {
    slot: Slot,
    taps: Vec<isize>,
}

#[derive(Debug, Clone)]
pub(super) enum CompiledArgument {
    Value(Read),
    Difference(Slot, Read),
}

/// An [`Interaction`] laid out on the network's halos.
#[derive(Debug, Clone)]
pub(super) struct Compiled<T> {
    functions: Vec<Piecewise<T>>,
    argument: CompiledArgument,
    factor: Option<CompiledArgument>,
}

impl CompiledArgument {
    /// The operand back when it has no halo in `sources`.
    fn new<T>(
        argument: Argument,
        offsets: &[Vec<isize>],
        sources: &Sources<'_, T>,
    ) -> Result<Self, Operand> {
        let read = |op: Operand| {
            let slot = sources.slot(op)?;
            let geom = &sources.halo(slot).geom;
            Ok(Read {
                slot,
                taps: offsets.iter().map(|o| geom.tap_offset(o)).collect(),
            })
        };
        Ok(match argument {
            Argument::Value(q) => CompiledArgument::Value(read(q)?),
            Argument::Difference { centre, neighbour } => {
                CompiledArgument::Difference(sources.slot(centre)?, read(neighbour)?)
            }
        })
    }
}

impl<T: Real> Compiled<T> {
    /// The interaction laid out on `sources`, or the first operand that has no halo there
    /// (the builder makes one for every operand first).
    pub(super) fn new(
        interaction: &Interaction<T>,
        sources: &Sources<'_, T>,
    ) -> Result<Self, Operand> {
        let offsets: Vec<Vec<isize>> = interaction.taps().iter().map(|(o, _)| o.clone()).collect();
        Ok(Compiled {
            functions: interaction.taps().iter().map(|(_, f)| f.clone()).collect(),
            argument: CompiledArgument::new(interaction.argument(), &offsets, sources)?,
            factor: match interaction.factor() {
                Some(f) => Some(CompiledArgument::new(f, &offsets, sources)?),
                None => None,
            },
        })
    }

    /// `acc[j] += Σ_k f_k(arg_k) · m_k` over lattice row `row`, tap by tap, so that each
    /// tap reads contiguous slices of the halos. Inlined, so that it is compiled for the
    /// vector unit the row's caller dispatched to.
    #[inline(always)]
    pub(super) fn accumulate(&self, sources: &Sources<'_, T>, row: usize, acc: &mut [T]) {
        let argument = RowReader::new(&self.argument, sources, row);
        let factor = self
            .factor
            .as_ref()
            .map(|f| RowReader::new(f, sources, row));
        let cols = acc.len();
        // A chunk of arguments and of function values at a time, on the stack.
        const CHUNK: usize = 64;
        let (mut args, mut values) = ([T::zero(); CHUNK], [T::zero(); CHUNK]);
        for (k, f) in self.functions.iter().enumerate() {
            let (centre, neighbour) = argument.tap(k, cols);
            let weight = factor.as_ref().map(|m| m.tap(k, cols));
            for start in (0..cols).step_by(CHUNK) {
                let end = (start + CHUNK).min(cols);
                let (args, values) = (&mut args[..end - start], &mut values[..end - start]);
                match centre {
                    None => args.copy_from_slice(&neighbour[start..end]),
                    Some(p) => {
                        for ((a, &p), &q) in args
                            .iter_mut()
                            .zip(&p[start..end])
                            .zip(&neighbour[start..end])
                        {
                            *a = p - q;
                        }
                    }
                }
                f.eval_into(args, values);
                let acc = &mut acc[start..end];
                match weight {
                    None => {
                        for (a, &v) in acc.iter_mut().zip(values.iter()) {
                            *a = *a + v;
                        }
                    }
                    Some((mc, mn)) => {
                        for (j, (a, &v)) in acc.iter_mut().zip(values.iter()).enumerate() {
                            let w = mc.map_or(mn[start + j], |p| p[start + j] - mn[start + j]);
                            *a = *a + v * w;
                        }
                    }
                }
            }
        }
    }
}

/// A [`CompiledArgument`] bound to the halos of one lattice row.
pub(super) struct RowReader<'a, T> {
    /// The centre operand's halo and the padded index of the row's first cell.
    centre: Option<(&'a [T], usize)>,
    data: &'a [T],
    base: usize,
    taps: &'a [isize],
}

impl<'a, T: Real> RowReader<'a, T> {
    fn new(argument: &'a CompiledArgument, sources: &Sources<'a, T>, row: usize) -> Self {
        let (centre, read) = match argument {
            CompiledArgument::Value(r) => (None, r),
            CompiledArgument::Difference(p, r) => (Some(*p), r),
        };
        let bind = |slot: Slot| {
            let h = sources.halo(slot);
            (&h.data[..], h.geom.row_base(row))
        };
        let (data, base) = bind(read.slot);
        RowReader {
            centre: centre.map(bind),
            data,
            base,
            taps: &read.taps,
        }
    }

    /// The row's centre values (for a difference) and its values at tap `k`.
    #[inline]
    fn tap(&self, k: usize, cols: usize) -> (Option<&'a [T]>, &'a [T]) {
        let start = (self.base as isize + self.taps[k]) as usize;
        (
            self.centre.map(|(p, base)| &p[base..base + cols]),
            &self.data[start..start + cols],
        )
    }
}

/// A feedback link that reads a layer's outputs `delay` time units ago, from a history of
/// the outputs after each step, linearly interpolated.
#[derive(Debug, Clone)]
pub(super) struct DelayLine<T> {
    pub(super) to: usize,
    pub(super) delay: f64,
    pub(super) link: Link<T>,
    pub(super) halo: Halo<T>,
    pub(super) history: VecDeque<(f64, Vec<T>)>,
    pub(super) scratch: Vec<T>,
}

impl<T: Real> DelayLine<T> {
    /// Fills the halo with the outputs at `time − delay`: the first record for earlier
    /// times, the last for later ones (a delay shorter than the step), and the straight
    /// line between the two records around it otherwise.
    pub(super) fn fill(&mut self, time: f64, exec: Execution) {
        let s = time - self.delay;
        let h = &self.history;
        let Some(first) = h.front() else {
            return;
        };
        let i = h.partition_point(|(t, _)| *t <= s);
        if i == 0 || i == h.len() {
            let record = if i == 0 { first } else { &h[h.len() - 1] };
            self.halo
                .fill_from(&record.1, |v, out| out.copy_from_slice(v), exec);
            return;
        }
        let ((t0, y0), (t1, y1)) = (&h[i - 1], &h[i]);
        let w: T = real((s - t0) / (t1 - t0));
        self.scratch.resize(y0.len(), T::zero());
        for ((o, &a), &b) in self.scratch.iter_mut().zip(y0).zip(y1) {
            *o = a + w * (b - a);
        }
        self.halo
            .fill_from(&self.scratch, |v, out| out.copy_from_slice(v), exec);
    }
}
